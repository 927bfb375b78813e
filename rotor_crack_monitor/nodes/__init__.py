# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Thin rclpy nodes around the numerical core (one module per executable)."""
