# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The monitoring graph across processes on a real ROS graph (no mocks).

Live: rig -> observer_bank (31 observers) -> localiser, recorded by the recorder. Replay: the
recorded bag -> player -> a fresh bank and localiser. Offline: `analyze` on the same bag. The
three must give the same detector statistics and localiser scores (to 1e-9 relative), and
the 40 % crack in element 16 must be detected and located within one element (the default
matched localiser; the paper's does not find it on this rig, docs/observer_design.md).
"""

import dataclasses

from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor.offline import analyze_record
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

N_CANDIDATES = 31
DURATION_S = 4.0   # 1 s settling, windows of 2 s every 1 s: windows ending at 3 s and 4 s


INDICATORS_Q16 = f'{contract.candidate_namespace(16)}/indicators'


def _rows(listener, topic):
    rows = [contract.decode_multiarray(m) for m in listener.messages[topic]]
    return np.vstack([r[0] for r in rows]), rows[0][1]


def _locations(listener):
    return _rows(listener, contract.LOCATION_TOPIC)


def _run_bank_and_localiser(tmp_path, tag, source, listener, extra):
    """
    Start a bank and a localiser, then the source; wait for both windows' results.

    A location comes after the indicators it is made of, but the listener may receive it
    first (another connection): the wait is for both windows' locations and q16 indicators.
    """
    bank = NodeProcess('observer_bank', {}, tmp_path, node_name=f'bank_{tag}')
    # danger_windows 1: the location of every detected window (the run has two)
    localiser = NodeProcess('localiser', {'danger_windows': 1}, tmp_path,
                            node_name=f'localiser_{tag}')
    src = NodeProcess(*source, tmp_path, node_name=f'{source[0]}_{tag}')
    procs = [bank, localiser, src] + extra
    try:
        listener.spin_until(lambda: min(len(listener.messages[contract.LOCATION_TOPIC]),
                                        len(listener.messages[INDICATORS_Q16])) >= 2,
                            180.0, f'{tag}: two location updates and q16 windows', procs)
    finally:
        for p in (src, bank, localiser):
            assert p.stop() == 0, p.log()
    return _locations(listener)


def test_live_replay_and_analyze_agree(tmp_path):
    """Live graph, its replay and offline analyze give the same numbers; crack detected."""
    listener = Listener('graph_test_listener')
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(Float64MultiArray, INDICATORS_Q16, status_qos())
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'live',
                                        'topics': ['/rig/*']}, tmp_path)
    try:
        live, channels = _run_bank_and_localiser(
            tmp_path, 'live', ('rig', {'duration_s': DURATION_S, 'rate': 1.0,
                                       'wait_for_subscribers': 2}),   # bank, recorder
            listener, [recorder])
    finally:
        assert recorder.stop() == 0
    names = [c.name for c in channels]
    assert live[-1, names.index('detected')] == 1.0          # a 40 % crack is detected
    assert live[-1, names.index('statistic_max')] > 10 * live[-1, names.index('threshold')]
    assert abs(live[-1, names.index('element')] - 16) <= 1

    live_q16, q16_channels = _rows(listener, INDICATORS_Q16)
    listener.messages[contract.LOCATION_TOPIC].clear()
    listener.messages[INDICATORS_Q16].clear()
    replay, _ = _run_bank_and_localiser(
        tmp_path, 'replay', ('player', {'bag': str(tmp_path / 'live'), 'rate': 1.0,
                                        'wait_for_subscribers': 1}),   # the bank
        listener, [])
    replay_q16, _ = _rows(listener, INDICATORS_Q16)
    listener.close()
    np.testing.assert_allclose(replay[:2], live[:2], rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(replay_q16[:2], live_q16[:2], rtol=1e-9, atol=0.0)

    # judged as the localiser above was (danger_windows 1): the same code, the same verdict
    monitor = load_monitor()
    monitor = dataclasses.replace(monitor, judge=dataclasses.replace(monitor.judge,
                                                                     danger_windows=1))
    offline = analyze_record(bagio.read_rig_record(tmp_path / 'live'), monitor,
                             load_rig()).to_dict()
    last = live[1]
    scores = last[names.index('score_01'):]
    np.testing.assert_allclose(scores, offline['scores'], rtol=1e-9)
    np.testing.assert_allclose(last[names.index('statistic_max')], max(offline['statistic']),
                               rtol=1e-9)
    assert int(last[names.index('element')]) == offline['located_element']
    # the indicator values themselves, candidate 16 (index 15), last window
    q16 = dict(zip((c.name for c in q16_channels), live_q16[1]))
    for name in ('abs_mean_x', 'std_x', 'abs_mean_v', 'std_v'):
        np.testing.assert_allclose(q16[name], offline['indicators'][name][15], rtol=1e-9)
