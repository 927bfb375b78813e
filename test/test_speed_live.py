# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Observers valid over a speed range, live: rig (speed profile) -> observer_bank -> localiser.

A small monitor config (three candidates, `schedule.speed_range_hz: [20, 30]`, a coarse grid)
so that the scheduled bank is designed in seconds:

- a ramp inside the range, order-domain windows: no off-speed block or window, no restart,
  every sample processed, windows of 27 revolutions published throughout and every one
  located;
- a speed step (a CSV profile jumping 25 -> 28 Hz in one sample), then a ramp out of the
  range: WARN naming the step and a restart at it, then WARN naming the measured speed and the
  range, off-speed blocks counted, estimates and windows still published, windows outside
  the range not located; every sample processed, no process dies.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

WARN = 1
OBSERVERS = ('observer_q08', 'observer_q16', 'observer_q24')
INDICATORS_Q16 = f'{contract.candidate_namespace(16)}/indicators'
MONITOR = """monitor:
  candidates: [8, 16, 24]
  schedule:
    speed_range_hz: [20.0, 30.0]
    speed_grid_step_hz: 5.0
  indicators:
    window_revolutions: {revolutions}
    hop_revolutions: 27.0
"""


class Watch:
    """What the test process sees: statuses by node name, q16's windows, the locations."""

    def __init__(self):
        """Subscribe to /diagnostics, q16's indicators and the location."""
        self.listener = Listener('speed_live_test')
        self.statuses = {}   # name -> [(level, message, values)]
        self.windows = []    # q16 indicator rows
        self.locations = []  # location rows
        node = self.listener.node
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, status_qos())
        node.create_subscription(Float64MultiArray, INDICATORS_Q16, self._on_window,
                                 status_qos())
        node.create_subscription(Float64MultiArray, contract.LOCATION_TOPIC, self._on_location,
                                 status_qos())
        self.window_names = None

    def _on_diag(self, msg):
        for s in msg.status:
            self.statuses.setdefault(s.name, []).append(
                (s.level[0], s.message + ' ' + next(
                    (kv.value for kv in s.values if kv.key == 'problems this period'), ''),
                 {kv.key: kv.value for kv in s.values}))

    def _on_window(self, msg):
        rows, channels = contract.decode_multiarray(msg)
        self.window_names = [c.name for c in channels]
        self.windows.extend(rows.copy())

    def _on_location(self, msg):
        self.locations.extend(contract.decode_multiarray(msg)[0].copy())

    def last(self, name, key):
        """Return the latest value of `key` in `name`'s status."""
        return self.statuses[name][-1][2][key]

    def said(self, name, level, *words):
        """Return True if `name` reported `level` or above with all `words` (message, problems)."""
        return any(lvl >= level and all(w in text for w in words)
                   for lvl, text, _v in self.statuses.get(name, []))

    def column(self, name):
        """Return one column of q16's window rows."""
        return np.array([r[self.window_names.index(name)] for r in self.windows])


def _run(tmp_path, profile, duration_s, revolutions, record=False):
    """Run the graph on `profile` for `duration_s` of rig time; return the Watch."""
    cfg = tmp_path / 'monitor.yaml'
    cfg.write_text(MONITOR.format(revolutions=revolutions))
    watch = Watch()
    bank = NodeProcess('observer_bank', {'monitor_config': str(cfg)}, tmp_path)
    localiser = NodeProcess('localiser', {'monitor_config': str(cfg), 'danger_windows': 1,
                                          'stale_timeout_s': 60.0}, tmp_path)
    procs = [bank, localiser]
    # the rig waits for the bank only: start it once the localiser hears the windows too (a
    # late subscription lost the first window when the fresh-clone suite ran under load)
    watch.listener.spin_until(
        lambda: watch.listener.node.count_subscribers(INDICATORS_Q16) >= 2, 60.0,
        'the localiser subscribed to the windows', procs)
    if record:   # the recorder's subscription counts too: the rig waits for it
        topics = ['/rig/*', '/' + INDICATORS_Q16.lstrip('/'), contract.LOCATION_TOPIC]
        procs.append(NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'run',
                                              'topics': topics}, tmp_path))
    rig = NodeProcess('rig', {'speed_profile': profile, 'duration_s': duration_s, 'rate': 2.0,
                              'wait_for_subscribers': 1 + record}, tmp_path)   # the bank
    procs.append(rig)
    n = int(round(duration_s * 1000))
    try:
        watch.listener.spin_until(
            lambda: all(name in watch.statuses and int(watch.last(name, 'samples processed'))
                        >= n for name in OBSERVERS), 180.0, 'every sample processed', procs)
        watch.listener.spin_until(lambda: rig.proc.poll() is not None, 30.0, 'the rig to end',
                                  procs)
        end = time.monotonic() + 2.5   # the last windows and statuses
        watch.listener.spin_until(lambda: time.monotonic() > end, 10.0, 'a while', procs)
        assert bank.proc.poll() is None and localiser.proc.poll() is None
    finally:
        for p in procs:
            assert p.stop() == 0, p.log()
        watch.listener.close()
    return watch


def test_ramp_inside_the_range_order_domain_windows(tmp_path):
    """Ramp 21 -> 29 Hz: valid throughout, 27-revolution windows published and located."""
    watch = _run(tmp_path, 'ramp:21:29:8', 8.0, 27.0)
    for name in OBSERVERS:
        values = watch.statuses[name][-1][2]
        assert values['samples processed'] == '8000', values
        assert values['valid speed range (Hz)'] == '20.0000..30.0000'
        for key in ('off-speed blocks', 'speed steps', 'restarts', 'rejected blocks',
                    'incomplete blocks dropped'):
            assert values[key] == '0', (name, key, values)
        assert not watch.said(name, WARN, 'outside the speed range')
    # 27-revolution windows from the first 27-revolution angle after settling, to the end
    revs = watch.column('n_samples')
    speeds = watch.column('speed') / (2 * np.pi)
    ends = watch.column('t')
    assert len(watch.windows) >= 5, watch.windows
    assert (np.diff(speeds) > 0).all() and 21.0 < speeds[0] < speeds[-1] < 29.0
    assert ends[0] < 3.0 and ends[-1] > 7.0
    np.testing.assert_allclose(revs * speeds * 1e-3, 27.0, rtol=0.02)   # samples x rev/sample
    # every window located (in range), none refused
    assert watch.last('localiser', 'off-speed windows') == '0'
    np.testing.assert_array_equal(np.array(watch.locations)[:, 0], ends)


def test_speed_step_then_out_of_range(tmp_path):
    """A step: WARN, restart, nothing lost (recorded too); out of the range: WARN, not located."""
    profile = tmp_path / 'step.csv'
    profile.write_text('t_s,speed_hz\n0,25\n2.5,25\n2.501,28\n4.5,28\n7.0,33\n')
    watch = _run(tmp_path, str(profile), 7.0, 0.0, record=True)
    # nothing recorded is lost: every rig sample through the step, every window published
    recorded = bagio.read_rig_record(tmp_path / 'run')
    np.testing.assert_allclose(recorded.t_s, np.arange(7000) * 1e-3, atol=1e-9)
    assert (np.diff(recorded.shaft_speed_rad_s) > 0).sum() > 0   # the step and the ramp
    topic = '/' + INDICATORS_Q16.lstrip('/')
    rows = [b for _t, _ns, b, _c in bagio.read_blocks(tmp_path / 'run', [topic])]
    np.testing.assert_array_equal(np.concatenate(rows), np.array(watch.windows))
    for name in OBSERVERS:
        values = watch.statuses[name][-1][2]
        assert values['samples processed'] == '7000', values   # every sample, step or not
        assert values['speed steps'] == '1' and values['restarts'] == '1', values
        assert values['rejected blocks'] == values['incomplete blocks dropped'] == '0'
        assert int(values['off-speed blocks']) > 0   # above 30 Hz from t = 5.5 s
        assert watch.said(name, WARN, 'observer restarted: speed step of 3 Hz at t = 2.5010 s',
                          '25.000 -> 28.000 Hz')
        assert watch.said(name, WARN, 'outside the speed range 20.0000..30.0000 Hz')
    # windows again after the restart (settling from 2.501 s, then the 1 s grid)
    ends = watch.column('t')
    speeds = watch.column('speed') / (2 * np.pi)
    assert ends.tolist() == pytest.approx([5.999, 6.999])
    assert speeds[0] < 30.0 < speeds[1]
    # the window outside the range is not located, the other is (its level: WARN, or ERROR
    # when the crack is detected)
    assert np.array(watch.locations)[:, 0].tolist() == pytest.approx([5.999])
    assert watch.last('localiser', 'off-speed windows') == '1'
    assert watch.said('localiser', WARN, 'window ending at 6.999 s not located',
                      'outside the speed range 20.0000..30.0000 Hz')
