# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The simulated rig: crack, loads, harmonic balance, integration, speed profile, simulator."""
