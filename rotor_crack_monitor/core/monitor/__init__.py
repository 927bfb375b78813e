# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The monitor: observers, bank, indicators, detection, localisation."""
