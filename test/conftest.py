# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Test-session environment, set before any test module imports numpy or rclpy.

* ``OPENBLAS_NUM_THREADS=1``: threaded BLAS is slow on small matrices and the machine is
  shared.
* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: DDS discovery stays on loopback.
* ``ROS_DOMAIN_ID``: per run (1..100, from the PID) unless already set, so parallel runs on
  one machine do not see each other's topics.
* ``ROTOR_CRACK_MONITOR_CACHE_DIR``: a directory of this run (removed at its end) unless
  already set, so tests neither read nor fill the user's cache of pole placements
  (`core.memo`); the test processes and the nodes they start share it.
* ``AMENT_PREFIX_PATH``: includes the interpreter's prefix (the venv), where the ROS wheels
  register their packages.
"""

import atexit
import os
import shutil
import sys
import tempfile

os.environ['OPENBLAS_NUM_THREADS'] = '1'
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))
if 'ROTOR_CRACK_MONITOR_CACHE_DIR' not in os.environ:
    _cache = tempfile.mkdtemp(prefix='rcm_test_cache_')
    os.environ['ROTOR_CRACK_MONITOR_CACHE_DIR'] = _cache
    atexit.register(shutil.rmtree, _cache, True)
_prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
if sys.prefix not in _prefixes:
    os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join([sys.prefix] + _prefixes)
