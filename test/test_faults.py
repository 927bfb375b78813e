# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Process faults on a live graph (real processes, real ROS graph, SIGKILL as a crash).

One run of rig -> (bank of q08, q16 | observer q24) -> localiser, recorded:

- kill -9 the observer of q24: the localiser reports q24 STALE and publishes no location from
  the incomplete bank; restarted, the observer's windows line up with the bank's again (window
  ends on the rig clock's hop_s grid) and the location resumes, the same as before;
- kill -9 the recorder: the bag lacks metadata.yaml; `reindex` makes it readable and it holds
  every sample up to at most `flush_period_s` (+ delivery) before the kill; a recorder
  restarted on the same bag name refuses and leaves the bag untouched, one restarted with an
  automatic name records a new bag;
- kill -9 the rig: every observer and the localiser go STALE; no location is published from
  partial data.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor import cli
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos
from rotor_crack_monitor.nodes.common import stream_subscriber_qos
from rotor_crack_monitor.nodes.recorder import new_bag_path

STALE = 3
RATE = 2.0             # rig time per wall time [-]
FLUSH_PERIOD_S = 1.0   # the recorder's default flush period [s]


class Graph:
    """What the test process sees of the graph: locations, diagnostics, rig time."""

    def __init__(self):
        """Subscribe to the location, /diagnostics and the probe stream."""
        self.listener = Listener('faults_test')
        self.locations = []     # rows (t_end, detected, element, ...)
        self.diags = []         # (wall time, name, level, message)
        self.rig_t = None       # last probe sample time received [s]
        node = self.listener.node
        node.create_subscription(Float64MultiArray, contract.LOCATION_TOPIC,
                                 self._on_location, status_qos())
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, status_qos())
        node.create_subscription(Float64MultiArray, contract.PROBES.topic, self._on_probes,
                                 stream_subscriber_qos())

    def _on_location(self, msg):
        self.locations.append(contract.decode_multiarray(msg)[0][0])

    def _on_diag(self, msg):
        for s in msg.status:
            self.diags.append((time.monotonic(), s.name, s.level[0], s.message))

    def _on_probes(self, msg):
        self.rig_t = float(contract.decode_multiarray(msg)[0][-1, 0])

    def wait(self, condition, timeout, what, procs):
        """Spin until condition() holds (fails with the logs of `procs`)."""
        self.listener.spin_until(condition, timeout, what, procs)

    def status_since(self, t0, name, level, text=''):
        """Return True if `name` reported `level` (with `text`) after wall time t0."""
        return any(t >= t0 and n == name and lvl == level and text in m
                   for t, n, lvl, m in self.diags)


@pytest.mark.ros
@pytest.mark.slow
def test_kill_observer_recorder_and_rig(tmp_path):
    """SIGKILL of an observer, the recorder and the rig: STALE, bounded loss, recovery."""
    g = Graph()
    bags = tmp_path / 'bags'
    rec_params = {'output_dir': str(bags), 'bag_name': 'run', 'topics': ['/rig/*']}
    recorder = NodeProcess('recorder', rec_params, tmp_path)
    localiser = NodeProcess('localiser', {'candidates': [8, 16, 24], 'stale_timeout_s': 2.0},
                            tmp_path)
    bank = NodeProcess('observer_bank', {'candidates': [8, 16]}, tmp_path)
    q24 = NodeProcess('observer', {'candidate': 24}, tmp_path, node_name='q24_first')
    # the bank (one subscription per stream for its two observers) + q24 + recorder
    rig = NodeProcess('rig', {'rate': RATE, 'wait_for_subscribers': 3}, tmp_path)
    procs = [recorder, localiser, bank, q24, rig]
    others = []
    try:
        g.wait(lambda: len(g.locations) >= 2, 120.0, 'two locations', procs)
        before = np.array(g.locations)
        assert (before[:, 1] == 1.0).all()   # the 40 % crack is detected

        # -- kill -9 the observer of q24 and the recorder -----------------------------------
        q24.kill()
        recorder.kill()
        killed_at, rig_t_at_kill = time.monotonic(), g.rig_t
        procs = [localiser, bank, rig]
        g.wait(lambda: g.status_since(killed_at, 'localiser', STALE, 'candidates [24]'), 20.0,
               'localiser STALE naming q24', procs)
        n_stale = len(g.locations)
        t_stale = time.monotonic()
        g.wait(lambda: time.monotonic() > t_stale + 2.0, 5.0, 'a while', procs)
        assert len(g.locations) == n_stale   # nothing located from the incomplete bank

        # The killed recorder's bag: reindexed, every sample up to the bound is there.
        run = bags / 'run'
        assert not (run / 'metadata.yaml').exists()
        snapshot = sorted((p.name, p.stat().st_size) for p in run.iterdir())
        again = NodeProcess('recorder', rec_params, tmp_path, node_name='recorder_again')
        assert again.wait(60.0) != 0 and 'already exists' in again.log()
        again.stop()
        assert sorted((p.name, p.stat().st_size) for p in run.iterdir()) == snapshot
        fresh = NodeProcess('recorder', dict(rec_params, bag_name=''), tmp_path,
                            node_name='recorder_fresh')
        others.append(fresh)
        assert cli.main(['reindex', str(run)]) == 0
        rec = bagio.read_rig_record(run)
        assert rec.t_s[0] == 0.0 and (np.diff(rec.t_s) > 0).all()
        lost_s = rig_t_at_kill - rec.t_s[-1]
        print(f'recorder kill: {rec.t_s.size} samples recovered, {lost_s:.3f} s of rig time '
              'lost (rig time seen by this process at the kill minus the last recovered)')
        assert lost_s <= FLUSH_PERIOD_S * 1.0 + 0.3, lost_s   # the documented bound

        # -- restart q24: windows line up again, the location resumes unchanged ------------
        q24_again = NodeProcess('observer', {'candidate': 24}, tmp_path, node_name='q24_again')
        procs = [localiser, bank, rig, q24_again]
        restarted_rig_t = g.rig_t
        g.wait(lambda: len(g.locations) > n_stale and g.locations[-1][0] > restarted_rig_t,
               60.0, 'location after the restart', procs)
        recovered_at = time.monotonic()
        g.wait(lambda: any(t > recovered_at and n == 'localiser' and lvl != STALE
                           for t, n, lvl, _m in g.diags), 10.0, 'localiser not STALE', procs)
        after = g.locations[-1]
        assert after[1] == 1.0 and after[2] == before[-1][2]   # detected, same element
        ends = np.array([row[0] for row in g.locations])
        assert np.allclose(ends - np.round(ends), -1e-3, atol=1e-9)   # on the 1 s grid

        # -- kill -9 the rig: everything STALE, nothing located -----------------------------
        rig.kill()
        rig_killed = time.monotonic()
        n_before = len(g.locations)
        procs = [localiser, bank, q24_again]
        for name in ('observer_q08', 'observer_q16', 'observer'):
            g.wait(lambda: g.status_since(rig_killed, name, STALE, 'no rig data'), 20.0,
                   f'{name} STALE', procs)
        g.wait(lambda: g.status_since(rig_killed, 'localiser', STALE, 'candidates [8, 16, 24]'),
               20.0, 'localiser STALE naming every candidate', procs)
        assert len(g.locations) <= n_before + 1   # at most the window in flight at the kill
        for p in procs + others:
            assert p.stop() == 0, p.log()
        new_bags = [p for p in bags.iterdir() if p.name.startswith('run_')]
        assert len(new_bags) == 1 and bagio.bag_topics(new_bags[0])   # a new, readable bag
    finally:
        for p in [recorder, localiser, bank, q24, rig] + others:
            p.kill()
        g.listener.close()


@pytest.mark.ros
@pytest.mark.parametrize('sigint_ignored', [False, True])
def test_rig_waiting_for_subscribers_stops_cleanly_on_sigint(tmp_path, sigint_ignored):
    """
    SIGINT while the rig waits for subscribers: exit 0, no traceback.

    Its fast timer (1-sample blocks at 100x) asks for the subscriber count all the time, so the
    stop lands on a running callback; started with SIGINT ignored (a shell's `rig &`), the
    node's handler (`common.StopRequest`, installed after rclpy.init) still sees it.
    """
    rig = NodeProcess('rig', {'wait_for_subscribers': 5, 'block_size': 1, 'rate': 100.0},
                      tmp_path, sigint_ignored=sigint_ignored)
    try:
        rig.wait_for_output('blocks of', 120.0)
        time.sleep(0.5)
        code = rig.stop()
    finally:
        rig.kill()
    assert code == 0, rig.log()
    assert 'Traceback' not in rig.log(), rig.log()


def test_new_bag_path_never_reuses(tmp_path):
    """An automatic name that exists (a restart in the same second) gets a free suffix."""
    now = time.time()
    for dt in (0.0, 1.0):   # this second and the next, in case the clock ticks meanwhile
        name = time.strftime('run_%Y%m%d_%H%M%S', time.gmtime(now + dt))
        (tmp_path / name).mkdir()
        (tmp_path / f'{name}_1').mkdir()
    path = new_bag_path(tmp_path)
    assert not path.exists() and path.name.startswith('run_')
    assert path.name.endswith('_2') or path.name.count('_') == 2
    assert new_bag_path(tmp_path, 'explicit') == tmp_path / 'explicit'


def test_restarted_accumulator_windows_line_up():
    """Windows of an accumulator started mid-run end at the same rig times as the bank's."""
    from rotor_crack_monitor.core.monitor.bank import BankOutput
    from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator

    def output(t):
        x = np.sin(170.0 * t)[:, None]
        return BankOutput(t_s=t, aux_displacement=x, aux_velocity=x, shaft_angle_rad=170.0 * t,
                          shaft_speed_rad_s=np.full(t.size, 170.0))

    t = np.arange(12000) * 1e-3
    full = IndicatorAccumulator()   # defaults: settle 1 s, windows of 2 s every 1 s
    late = IndicatorAccumulator()
    ends_full = [w.indicators.t_end_s for b in range(0, t.size, 50)
                 for w in full.update(output(t[b:b + 50]))]
    ends_late = [w.indicators.t_end_s for b in range(3217, t.size, 50)
                 for w in late.update(output(t[b:b + 50]))]
    assert ends_full[0] == t[2999]
    assert ends_late and ends_late[0] == t[6999]   # settled at 4.217 s, grid start 5.0 s
    assert set(ends_late) <= set(ends_full)
