# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Online crack detection for rotating machinery (after Kulesza and Sawicki 2011).

Architecture (imports only point downwards in this list):

``rotor_crack_monitor.core``
    Pure numerics: FE rotor model, breathing crack, time integration, observers and the
    localiser maths. Imports numpy/scipy/control only; never ROS, never ``io`` or ``nodes``.
``rotor_crack_monitor.io``
    The topic contract (how sample blocks travel in ``std_msgs/msg/Float64MultiArray``) and
    bag I/O on ``rosbags``. Imports no ``rclpy``, so bags can be written and analysed
    without a ROS graph.
``rotor_crack_monitor.nodes``
    Thin rclpy nodes that wire ``core`` to topics through ``io``.
``rotor_crack_monitor.cli``
    The ``rotor-crack-monitor`` command; its subcommands live in
    ``rotor_crack_monitor.commands`` and are imported lazily.

All quantities are SI (m, N, s, rad, rad/s) unless a name says otherwise.
"""

import os

# Must run before anything imports numpy: OpenBLAS reads this once at load time. Threaded
# BLAS is many times slower on the small (tens of states) matrices this package uses, and
# the nodes share a couple of cores. setdefault keeps an explicit user choice.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

__version__ = '0.1.0'

__all__ = ['__version__']
