# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
One verdict: a bag replayed live alarms as `analyze` says, when and where it says.

Replayed through player -> observer_bank -> localiser, the bag raises the same alarm, at
the same time and at the same element, as `analyze` on it offline.

The live side is a real ROS graph across processes (no mocks); the offline side is the
``analyze --json`` command. Live, the localiser publishes the element only at ERROR
(judge.danger_windows consecutive detected windows): its first published element must
come within one hop (1 s) of analyze's ``first_alarm_t_s``, and its last element must be
analyze's ``located_element``.
"""

import json
import pathlib
import subprocess
import sys

from graph_helpers import Listener
from graph_helpers import replay_through_monitor
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BAG = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'crack_e16_mu040'
HOP_S = 1.0            # monitor.yaml indicators.hop_s


def _analyze(*args):
    proc = subprocess.run([sys.executable, '-m', 'rotor_crack_monitor.cli', 'analyze',
                           str(BAG), '--json', *args], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_replayed_bag_alarms_live_as_analyze_says(tmp_path):
    """First published element within one hop of first_alarm_t_s; the same element at the end."""
    offline = _analyze()
    assert offline['detected'] and offline['located_element'] == 16   # the bag's crack
    n_windows = offline['n_windows']
    listener = Listener('one_verdict_listener')
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    rows, names = replay_through_monitor(tmp_path, BAG, listener, n_windows, 'verdict')
    t, element = rows[:, names.index('t')], rows[:, names.index('element')]
    # every window of the bag judged live, in the order analyze judged them
    np.testing.assert_allclose(t, [w['t_end_s'] for w in offline['windows']], atol=1e-6)
    np.testing.assert_array_equal(rows[:, names.index('detected')],
                                  [float(w['detected']) for w in offline['windows']])
    published = np.flatnonzero(element > 0)
    assert published.size, 'the live localiser published no element'
    assert abs(t[published[0]] - offline['first_alarm_t_s']) <= HOP_S
    assert int(element[published[-1]]) == offline['located_element']
    # and the levels: an element exactly in the windows analyze grades ERROR
    np.testing.assert_array_equal(element > 0, [w['level'] == 'ERROR'
                                                for w in offline['windows']])
