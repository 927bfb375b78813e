# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Channel health live (issue 26): garbage on a channel never becomes a location.

Records replayed through player -> observer_bank -> localiser on a real ROS graph:

- a 24 s healthy record with, one after the other and good data between, a 0.1 s burst of
  1e30 m on every probe, 1 s of zeros on every probe, the shaft angle frozen for 1 s while the
  speed says 27 Hz, one dead probe pair (y3, y4) and one clipped probe (y1): the localiser
  judges exactly the windows `analyze` judges on the same bag (the indicator rows carry the
  NOT OK channels) and publishes no element; the observers' /diagnostics name each fault's
  channels and NOT OK while it lasts (WARN), and every channel OK once good data resumes;
- the 0.4 crack at element 16 with the probe pair y3, y4 dead throughout: never located at
  another element (with the checks, nothing is judged and the localiser says why).
"""

from dataclasses import replace
import pathlib
import re

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import replay_through_monitor
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor import api
from rotor_crack_monitor import cli
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

BAGS = pathlib.Path(__file__).resolve().parents[1] / 'bags'
OBSERVER = 'observer_q16'
OK, WARN = 0, 1

# the faults of the healthy stream: (start, end) [s], what `/diagnostics` must name
FAULTS = (
    ((3.0, 3.1), r'channels y1, y2, y3, y4, y5, y6 NOT OK: [^|]*outside the linear range'),
    ((7.0, 8.0), r'channels y1, y2, y3, y4, y5, y6 NOT OK: [^|]*dead \(flat\)'),
    ((11.0, 12.0), r'channel angle NOT OK: [^|]*shaft angle frozen'),
    ((15.0, 16.0), r'channels y3, y4 NOT OK: dead \(flat\)'),
    ((19.0, 20.0), r'channel y1 NOT OK: clipped'),
)


def _write(path, read, **arrays):
    """Write `read`'s record with `arrays` replaced (RigRecord fields) as a rig bag."""
    bagio.write_rig_record(path, replace(read.record, **arrays), 50, read.info)
    return path


def _faulty_stream(tmp_path):
    """Simulate 24 s of the healthy rig and write it with the FAULTS; return the bag."""
    healthy = tmp_path / 'healthy24'
    assert cli.main(['simulate', '--crack-depth', '0', '--duration', '24',
                     '--out', str(healthy)]) == 0
    read = api.read_bag(healthy)
    t = read.record.t_s
    probes = read.record.probes_m.copy()
    angle = read.record.shaft_angle_rad.copy()
    spans = [(t >= a) & (t < b) for (a, b), _ in FAULTS]
    probes[spans[0]] = 1e30
    probes[spans[1]] = 0.0
    angle[spans[2]] = 0.0
    probes[spans[3], 2:4] = 0.0
    clip = 0.8 * np.abs(probes[spans[4], 0]).max()   # a saturated DAQ input
    probes[spans[4], 0] = np.clip(probes[spans[4], 0], -clip, clip)
    return _write(tmp_path / 'faults', read, probes_m=probes, shaft_angle_rad=angle)


def _observer_statuses(listener):
    """Return [(level, message, values)] of one observer's /diagnostics, in order."""
    return [(s.level[0], s.message, {kv.key: kv.value for kv in s.values})
            for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status
            if s.name == OBSERVER]


def _listener(name):
    listener = Listener(name)
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, status_qos())
    return listener


def test_faults_on_a_healthy_stream_are_never_located(tmp_path):
    """No element; the judged windows are analyze's; each fault NOT OK, then all OK."""
    bag = _faulty_stream(tmp_path)
    offline = api.analyze(bag).to_dict()
    assert offline['located_element'] is None and offline['status'] == 'no crack'
    assert len(offline['not_judged']) >= len(FAULTS)   # every fault costs windows
    judged_t = [w['t_end_s'] for w in offline['windows'] if w['judged']]
    listener = _listener('health_live_faults')
    rows, names = replay_through_monitor(tmp_path, bag, listener, len(judged_t), 'faults',
                                         linger_s=2.5)   # the last statuses
    # the windows judged live are those analyze judged; none published an element
    np.testing.assert_allclose(rows[:, names.index('t')], judged_t, atol=1e-6)
    assert not (rows[:, names.index('element')] > 0).any()
    observer = _observer_statuses(listener)
    for (start, end), named in FAULTS:
        hits = [i for i, (lvl, _m, values) in enumerate(observer)
                if lvl == WARN and re.search(named, values['problems this period'])]
        assert hits, f'/diagnostics never said {named!r} for the fault at {start}..{end} s'
    burst = next(v for _l, _m, v in observer
                 if v.get('channel y1', '').startswith('NOT OK: outside'))
    assert burst['channels NOT OK'] == 'y1,y2,y3,y4,y5,y6' and burst['channel angle'] == 'OK'
    last_bad = max(i for i, (_l, _m, v) in enumerate(observer)
                   if v.get('channels NOT OK'))
    after = observer[last_bad + 1:]
    assert after and all(v == 'OK' for k, v in after[-1][2].items() if k.startswith('channel '))
    assert any(lvl == OK for lvl, _m, _v in after), 'not OK again once good data resumed'
    said = ' '.join(kv.value for m in listener.messages[contract.DIAGNOSTICS_TOPIC]
                    for s in m.status if s.name == 'localiser'
                    for kv in s.values if kv.key == 'problems this period')
    for channels in ('y1, y2, y3, y4, y5, y6', 'y3, y4', 'angle', 'y1'):
        assert re.search(rf'not located: channels? {channels} NOT OK', said), channels


def test_crack_with_a_dead_pair_is_never_located_elsewhere(tmp_path):
    """The 0.4 crack at element 16, y3, y4 dead: no element but 16 (here: none, said why)."""
    read = api.read_bag(BAGS / 'crack_e16_mu040')
    probes = read.record.probes_m.copy()
    probes[:, 2:4] = 0.0
    bag = _write(tmp_path / 'dead_pair', read, probes_m=probes)
    offline = api.analyze(bag).to_dict()
    assert offline['status'] == 'not judged' and offline['located_element'] is None
    listener = _listener('health_live_dead_pair')

    def localiser_saw_every_window():
        """Say whether the localiser counted each of analyze's windows as over NOT OK data."""
        return any(kv.key == 'windows over NOT OK channels'
                   and int(kv.value) >= offline['n_windows']
                   for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status
                   if s.name == 'localiser' for kv in s.values)

    rows, names = replay_through_monitor(tmp_path, bag, listener, 0, 'dead_pair',
                                         until=localiser_saw_every_window)
    located = rows[:, names.index('element')] if len(rows) else np.zeros(0)
    assert set(located[located > 0].astype(int)) <= {16}
    assert _observer_statuses(listener)[-1][2]['channels NOT OK'] == 'y3,y4'
