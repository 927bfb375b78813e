# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Subcommands of ``rotor-crack-monitor``.

Each module exposes ``add_arguments(parser)`` and ``run(args) -> int`` and is registered in
``rotor_crack_monitor.cli.COMMANDS``. Import heavy dependencies inside ``run``.
"""
