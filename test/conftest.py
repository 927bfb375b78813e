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

It also holds the one fixture several test modules share, `paper_monitor`: the paper rig's
model, offline monitor and matched localiser, built once per session (it takes seconds).
"""

import atexit
import os
import shutil
import sys
import tempfile

import pytest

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


@pytest.fixture(scope='session')
def paper_monitor():
    """(rig, monitor settings, model, offline monitor, matched localiser) of the paper rig."""
    # Imported here: the environment above must be set before numpy is imported.
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
    from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    rig, mon = load_rig(), load_monitor()
    model = build_model(rig)
    offline = OfflineMonitor.build(model, mon)
    matched = MatchedLocaliser(model, offline.bank.designs,
                               window_samples=offline.window_samples)
    return rig, mon, model, offline, matched
