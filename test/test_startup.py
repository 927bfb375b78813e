# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Commands load only the heavy modules they use (issue 23: start-up CPU).

Deterministic stand-in for the timing (`bench startup` measures it; no timing is asserted,
machines are noisy): each command runs in a fresh interpreter and the test reads
``sys.modules`` at its end. `simulate` without nuisances loads no scipy.signal (1.9 s of CPU
with the scipy.stats it pulls in), no scipy.stats and no matplotlib; with the nuisances' 1/f
noise it does (the check can tell); `info` loads not even numpy. None loads rosbags' type
modules of every ROS 2 distribution (the rig streams have a type store of their own), and an
`analyze` or `calibrate` refused before any window is judged no scipy.special.
"""

import json
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

_LOADED = """
import json, sys
from rotor_crack_monitor import cli
try:
    code = cli.main(sys.argv[2:])
except SystemExit as exc:
    code = exc.code
with open(sys.argv[1], 'w') as fh:
    json.dump({'exit': code, 'modules': sorted(sys.modules)}, fh)
"""

HEAVY = ('scipy.signal', 'scipy.stats', 'scipy.interpolate', 'matplotlib', 'rclpy')

#: rosbags' type modules of the ROS 2 distributions (the Jazzy store imports them all, 0.06 s):
#: the rig streams are written and read with a store of their own four types.
TYPE_STORES = ('rosbags.typesys.stores.ros2_dashing', 'rosbags.typesys.stores.ros2_jazzy')


def _loaded(tmp_path, *args, stdout=None):
    """
    Return (exit code, set of module names loaded) of one command in a fresh interpreter.

    Given `stdout` (a path), what the command printed is written there.
    """
    out = tmp_path / 'loaded.json'
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, '-c', _LOADED, str(out), *map(str, args)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert out.is_file(), done.stderr[-3000:]
    if stdout is not None:
        stdout.write_text(done.stdout)
    result = json.loads(out.read_text())
    return result['exit'], set(result['modules'])


def test_info_loads_no_numpy(tmp_path):
    code, modules = _loaded(tmp_path, 'info')
    assert code == 0
    assert 'numpy' not in modules and not modules & set(HEAVY)


@pytest.mark.parametrize('nuisances', ['none', 'typical'])
def test_simulate_loads_scipy_signal_only_for_nuisances(tmp_path, nuisances):
    code, modules = _loaded(tmp_path, 'simulate', '--duration', '0.05', '--out',
                            tmp_path / 'bag', '--nuisances', nuisances)
    assert code == 0
    assert {'numpy', 'numba', 'rosbags', 'mcap'} <= modules     # what it does use
    assert not modules & set(TYPE_STORES), modules & set(TYPE_STORES)
    assert ('scipy.signal' in modules) == (nuisances == 'typical')
    if nuisances == 'none':
        assert not modules & set(HEAVY), modules & set(HEAVY)


def test_analyze_and_calibrate_load_no_plotting_and_no_ros(tmp_path):
    code, _ = _loaded(tmp_path, 'simulate', '--duration', '0.05', '--out', tmp_path / 'bag')
    assert code == 0
    analyze = ['analyze', tmp_path / 'bag', '--json']
    # the first run may place the poles (scipy.signal, which loads scipy.special); the next
    # ones find them in the cache (conftest: one per test run)
    for run, args in enumerate((analyze,
                                ['calibrate', tmp_path / 'bag', '--out', tmp_path / 'b.json'],
                                analyze)):
        code, modules = _loaded(tmp_path, *args)
        assert code == 2   # too short to judge or learn from: refused after the imports
        assert 'rotor_crack_monitor.core.monitor.bank' in modules   # got as far as the bank
        assert 'rosbags.rosbag2' in modules   # read the bag
        assert not modules & {'matplotlib', 'rclpy'}, args
        assert not modules & set(TYPE_STORES), args
        if run:   # thresholds (scipy.special's quantiles) are for windows: there is none
            assert not modules & {'scipy.signal', 'scipy.special'}, args


def test_analyze_with_designs_memoised_loads_no_scipy_signal_and_judges_the_same(tmp_path):
    """
    A second analyze of a rig reuses the pole placements (`core.memo`) and gives the same JSON.

    The first run (empty cache) places the poles with scipy.signal; the second one loads none
    of scipy.signal, stats, optimize, interpolate, and its verdict, statistics and location are
    those of the first, number for number.
    """
    bag = ROOT / 'bags' / 'crack_e16_mu040'
    cache = tmp_path / 'cache'
    os.environ['ROTOR_CRACK_MONITOR_CACHE_DIR'] = str(cache)
    try:
        results = []
        for run in ('cold', 'warm'):
            out = tmp_path / f'{run}.json'
            code, modules = _loaded(tmp_path, 'analyze', bag, '--json', stdout=out)
            assert code == 0
            results.append((json.loads(out.read_text()), modules))
    finally:
        del os.environ['ROTOR_CRACK_MONITOR_CACHE_DIR']
    (cold, cold_modules), (warm, warm_modules) = results
    assert 'scipy.signal' in cold_modules   # the check can tell
    assert not warm_modules & {'scipy.signal', 'scipy.stats', 'scipy.optimize',
                               'scipy.interpolate'}, warm_modules & set(HEAVY)
    assert len(list((cache / 'place_poles').glob('*.npz'))) == len(cold['bank_candidates'])
    assert warm == cold
    assert 'scipy.special' in warm_modules   # the check can tell: windows were judged
    assert not warm_modules & set(TYPE_STORES)
