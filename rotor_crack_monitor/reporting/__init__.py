# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Reports of recorded runs for condition-monitoring engineers (HTML, figures)."""
