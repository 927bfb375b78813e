# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Channel health live (issue 26): a burst of 1e30 m probe values never becomes a location.

A healthy sample bag with 2 s of 1e30 m on every probe (5..7 s), replayed through player ->
observer_bank -> localiser on a real ROS graph: the localiser judges exactly the windows
`analyze` judges on the same bag (the windows over the burst are not judged: the indicator
rows carry the NOT OK channels) and publishes no element; the observers' /diagnostics name
the probes NOT OK during the burst (WARN, a value per channel) and OK again after it.
"""

import pathlib

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import replay_through_monitor
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor import api
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HEALTHY = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'healthy_27hz'
OBSERVER = 'observer_q16'
WARN = 1


def _burst_bag(path):
    """Write the healthy bag's record with 1e30 m on every probe over 5..7 s; return it."""
    read = api.read_bag(HEALTHY)
    record = read.record
    probes = record.probes_m.copy()
    probes[(record.t_s >= 5.0) & (record.t_s < 7.0)] = 1e30
    bad = type(record)(record.t_s, probes, record.amb_force_n, record.shaft_angle_rad,
                       record.shaft_speed_rad_s)
    bagio.write_rig_record(path, bad, 50, read.info)
    return path


def test_burst_replayed_live_is_never_located(tmp_path):
    """No element; the judged windows are analyze's; /diagnostics: NOT OK, then OK."""
    bag = _burst_bag(tmp_path / 'burst')
    offline = api.analyze(bag).to_dict()
    assert offline['located_element'] is None and offline['judged_windows'] < offline[
        'n_windows']
    judged_t = [w['t_end_s'] for w in offline['windows'] if w['judged']]
    listener = Listener('health_live_listener')
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, status_qos())
    rows, names = replay_through_monitor(tmp_path, bag, listener, len(judged_t), 'health',
                                         linger_s=2.5)   # the last statuses
    # the windows judged live are those analyze judged; none published an element
    np.testing.assert_allclose(rows[:, names.index('t')], judged_t, atol=1e-6)
    assert not (rows[:, names.index('element')] > 0).any()
    statuses = [s for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status]
    observer = [(s.level[0], s.message, {kv.key: kv.value for kv in s.values})
                for s in statuses if s.name == OBSERVER]
    bad = [i for i, (_lvl, _msg, values) in enumerate(observer)
           if values.get('channel y1', '').startswith('NOT OK')]
    assert bad, 'the observer never reported y1 NOT OK'
    level, message, values = observer[bad[0]]
    assert level == WARN and 'channels y1, y2, y3, y4, y5, y6 NOT OK' in (
        message + values['problems this period'])
    assert 'outside the linear range' in values['channel y1']
    assert values['channels NOT OK'] == 'y1,y2,y3,y4,y5,y6' and values['channel angle'] == 'OK'
    after = observer[bad[-1] + 1:]
    assert after and after[-1][2]['channel y1'] == 'OK' and after[-1][2]['channels NOT OK'] == ''
    assert any(lvl == 0 for lvl, _m, _v in after), 'never OK again after the burst'
    localiser_said = ' '.join(kv.value for s in statuses if s.name == 'localiser'
                              for kv in s.values if kv.key == 'problems this period')
    assert 'not located: channels y1, y2, y3, y4, y5, y6 NOT OK' in localiser_said
