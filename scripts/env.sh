# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
#
# Environment for running rotor_crack_monitor from this source tree. Sourced by the other
# scripts; can also be sourced by hand:  source scripts/env.sh
# Safe to source more than once.

RCM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RCM_VENV="${RCM_ROOT}/.venv"
export RCM_ROOT RCM_VENV

# Threaded BLAS is many times slower on the small (tens of states) matrices used here.
export OPENBLAS_NUM_THREADS=1

# Keep DDS discovery on the loopback interface: nothing leaves the machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

# The rclpy wheels register their packages in the venv's ament index, but nothing sets
# AMENT_PREFIX_PATH for them.
case ":${AMENT_PREFIX_PATH:-}:" in
    *":${RCM_VENV}:"*) ;;
    *) export AMENT_PREFIX_PATH="${RCM_VENV}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}" ;;
esac

# A per-run DDS domain (1..100, from the PID) so parallel runs do not see each other.
# An explicitly set ROS_DOMAIN_ID is kept.
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
    export ROS_DOMAIN_ID=$(( $$ % 100 + 1 ))
fi
