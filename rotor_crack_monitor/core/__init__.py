# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The pure numerical core: model, crack, integration, reduction, observers (no ROS import)."""
