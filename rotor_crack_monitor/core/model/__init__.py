# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The rotor model: FE elements, assembly, analyses, layout, modal reduction."""
