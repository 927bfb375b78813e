# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Restart without loss on a live graph (issue 25 item 4): SIGKILL the localiser, then the bank.

rig (the 0.4 crack at element 16, real time) -> observer_bank (31 observers) -> localiser
with a ``state_file``, every node its own process:

- the localiser raises ERROR at element 16 and is killed with SIGKILL, twice; restarted with
  the same state file it resumes it (`/diagnostics` says so) and its first location row is ERROR at
  element 16 again: within one window, not after ``danger_windows`` new ones;
- the bank is killed with SIGKILL and restarted: fresh observers settle (``settle_s`` +
  ``window_s`` of rig time, the bank's warm start is a re-settling: no observer state is
  persisted) and the first window after it is ERROR at element 16 again, the localiser's
  streak having survived the outage;
- the state file reads whole after every kill; at the end it is a state of this run;
- a localiser killed while learning the baseline online (``learn_baseline_s``) goes on from
  the windows it had: the restarted one's state holds them, and new ones after them;
- a state file of another machine is refused: WARN saying why, the file kept aside.
"""

import json
import re
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.monitor import persist
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ELEMENT = 16
STALE = 3


class Graph:
    """Location rows (with the wall time they came) and the localiser's statuses."""

    def __init__(self):
        """Subscribe to the location and /diagnostics."""
        self.listener = Listener('restart_live')
        self.rows = []        # (wall time, t_end, detected, element)
        self.statuses = []    # (wall time, level, message, values)
        node = self.listener.node
        node.create_subscription(Float64MultiArray, contract.LOCATION_TOPIC, self._on_row,
                                 status_qos())
        node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, self._on_diag,
                                 status_qos())

    def _on_row(self, msg):
        rows, channels = contract.decode_multiarray(msg)
        names = [c.name for c in channels]
        for r in rows:
            self.rows.append((time.monotonic(), float(r[0]), bool(r[names.index('detected')]),
                              int(r[names.index('element')])))

    def _on_diag(self, msg):
        for s in msg.status:
            if s.name == 'localiser':
                self.statuses.append((time.monotonic(), s.level[0], s.message,
                                      {kv.key: kv.value for kv in s.values}))

    def rows_since(self, t0):
        """Return the location rows received after wall time t0."""
        return [r for r in self.rows if r[0] > t0]

    def wait(self, condition, timeout, what, procs):
        """Spin until condition() holds (fails with the logs of `procs`)."""
        self.listener.spin_until(condition, timeout, what, procs)


def _error_rows(g, t0):
    return [r for r in g.rows_since(t0) if r[3] == ELEMENT]


def _drain(g, procs, seconds=1.0):
    """Spin `seconds` [s]: messages in flight at a kill arrive before the restart."""
    end = time.monotonic() + seconds
    g.wait(lambda: time.monotonic() > end, seconds + 30.0, 'a while', procs)


def _ready_at(proc, text):
    """Return the ROS log stamp [s] (UNIX) of the first line of `proc` holding `text`."""
    line = next(ln for ln in proc.log().splitlines() if text in ln)
    return float(re.search(r'\[(\d+\.\d+)\]', line).group(1))


def _readable(path, ident):
    """Return the judge state of the state file (it must read whole)."""
    return persist.load_state(path, ident, 3600.0, time.time()).judge


@pytest.mark.ros
@pytest.mark.slow
def test_localiser_and_bank_killed_mid_run_resume_the_alarm(tmp_path):
    """SIGKILL localiser (twice) and bank: ERROR at element 16 back at the first window."""
    monitor = load_monitor()
    danger = monitor.judge.danger_windows
    settling_s = monitor.indicators.settle_s + monitor.indicators.window_s   # rig time [s]
    state = tmp_path / 'localiser_state.json'
    loc_params = {'state_file': str(state), 'stale_timeout_s': 3.0}
    g = Graph()
    localiser = NodeProcess('localiser', loc_params, tmp_path, node_name='localiser_1')
    bank = NodeProcess('observer_bank', {}, tmp_path, node_name='bank_1')
    rig = NodeProcess('rig', {'rate': 1.0, 'wait_for_subscribers': 1}, tmp_path)
    procs = [localiser, bank, rig]
    started = []
    try:
        g.wait(lambda: _error_rows(g, 0.0), 240.0, 'ERROR at element 16', procs)
        first = g.rows
        assert sum(r[2] for r in first) >= danger and first[-1][3] == ELEMENT
        # -- SIGKILL the localiser, twice -------------------------------------------------
        for attempt in (1, 2):
            localiser.kill()
            killed = time.monotonic()
            written = json.loads(state.read_text())   # whole, of the killed run
            assert written['judge']['streak'] >= danger
            _drain(g, procs[1:])
            localiser = NodeProcess('localiser', loc_params, tmp_path,
                                    node_name=f'localiser_{attempt + 1}')
            started.append(localiser)
            procs = [localiser, bank, rig]
            after = time.monotonic()   # rows in flight at the kill are drained
            g.wait(lambda: g.rows_since(after), 240.0, 'a location after the restart', procs)
            row = g.rows_since(after)[0]
            lost = [r[1] for r in g.rows if r[0] <= killed][-1]
            ready = _ready_at(localiser, 'resumed from') - (time.time() - time.monotonic())
            print(f'localiser kill {attempt}: first location {row[0] - killed:.1f} s after the '
                  f'SIGKILL, {row[0] - ready:.1f} s after the node resumed (built and read '
                  f'the state): element {row[3]}; window ends {lost:.0f} -> {row[1]:.0f} s')
            assert row[2] and row[3] == ELEMENT   # ERROR at its first window
            g.wait(lambda: any(s[0] > killed and 'resumed from' in s[3].get('state', '')
                               for s in g.statuses), 30.0, '/diagnostics saying resumed',
                   procs)
            assert 'resumed' in localiser.log()
        # -- SIGKILL the bank: STALE, then ERROR after its settling -----------------------
        bank.kill()
        killed = time.monotonic()
        procs = [localiser, rig]
        g.wait(lambda: any(s[0] > killed and s[1] == STALE for s in g.statuses), 30.0,
               'localiser STALE', procs)
        n_before = len(g.rows)
        bank = NodeProcess('observer_bank', {}, tmp_path, node_name='bank_2')
        restarted = time.monotonic()
        procs = [localiser, bank, rig]
        g.wait(lambda: g.rows_since(restarted), 240.0, 'a location after the bank restart',
               procs)
        row = g.rows_since(restarted)[0]
        built = _ready_at(bank, 'observers: candidates') - (time.time() - time.monotonic())
        print(f'bank kill: first location {row[0] - restarted:.1f} s after the restart, '
              f'{row[0] - built:.1f} s after the bank was built (settling: settle_s + '
              f'window_s = {settling_s:g} s of rig time): element {row[3]}')
        assert len(g.rows) > n_before
        assert row[2] and row[3] == ELEMENT   # the streak survived the outage
        g.wait(lambda: any(s[0] > row[0] and s[1] != STALE for s in g.statuses), 30.0,
               'localiser no longer STALE', procs)
        for p in (rig, bank, localiser):
            assert p.stop() == 0, p.log()
        final = _readable(state, json.loads(state.read_text())['identity'])
        assert final['streak'] >= danger and final['mode'] == 'absolute'
        assert not list(tmp_path.glob('.localiser_state.json.*.tmp'))
    finally:
        for p in [localiser, bank, rig] + started:
            p.kill()
        g.listener.close()


@pytest.mark.ros
def test_a_state_of_another_machine_is_refused_and_kept(tmp_path):
    """A state of another namespace: WARN saying why, kept aside, the node starts fresh."""
    state = tmp_path / 'state.json'
    persist.save_state(state, {'machine': 'rotor_crack_monitor/other'}, {}, time.time())
    g = Graph()
    localiser = NodeProcess('localiser', {'state_file': str(state), 'candidates': [8, 16, 24]},
                            tmp_path)
    try:
        g.wait(lambda: any('state not resumed' in s[2] for s in g.statuses), 240.0,
               'the refusal on /diagnostics', [localiser])
        level, message, values = next(s[1:] for s in g.statuses if 'state not resumed' in s[2])
        assert level >= 1 and 'another machine' in message and 'machine' in values['state']
        assert 'state not resumed' in localiser.log()
        aside = list(tmp_path.glob('state.json.refused-*'))
        assert len(aside) == 1 and json.loads(aside[0].read_text())['identity'] == {
            'machine': 'rotor_crack_monitor/other'}
        assert localiser.stop() == 0
    finally:
        localiser.kill()
        g.listener.close()


def _learned_s(status):
    """Return the seconds learned a localiser's learning status says [s] (None: not one)."""
    found = re.search(r'learning the baseline: (\d+) of', status[3].get('baseline', ''))
    return None if found is None else float(found.group(1))


@pytest.mark.ros
@pytest.mark.slow
def test_localiser_killed_while_learning_goes_on_from_where_it_was(tmp_path):
    """SIGKILL while learning online: the restart keeps the windows and seconds it had."""
    state = tmp_path / 'learning_state.json'
    params = {'state_file': str(state), 'learn_baseline_s': 600.0,
              'baseline_out': str(tmp_path / 'learned.json')}
    g = Graph()
    localiser = NodeProcess('localiser', params, tmp_path, node_name='learner_1')
    bank = NodeProcess('observer_bank', {}, tmp_path, node_name='learning_bank')
    rig = NodeProcess('rig', {'rate': 1.0, 'wait_for_subscribers': 1, 'crack_depth': 0.0},
                      tmp_path, node_name='learning_rig')
    procs = [localiser, bank, rig]
    again = None
    try:
        g.wait(lambda: any((_learned_s(s) or 0) >= 6 for s in g.statuses), 240.0,
               '6 s learned', procs)
        localiser.kill()
        killed = time.monotonic()
        had = persist.load_state(state, json.loads(state.read_text())['identity'], 3600.0,
                                 time.time()).judge
        had_s = had['learning']['t_s'] - had['learning']['t0_s'] + 1.0   # + one hop [s]
        assert had['mode'] == 'learning' and had_s >= 6.0
        _drain(g, [bank, rig])
        again = NodeProcess('localiser', params, tmp_path, node_name='learner_2')
        procs = [again, bank, rig]
        g.wait(lambda: any(s[0] > killed and _learned_s(s) is not None for s in g.statuses),
               240.0, 'a learning status after the restart', procs)
        first = next(s for s in g.statuses if s[0] > killed and _learned_s(s) is not None)
        print(f'killed having learned {had_s:.0f} s; restarted at {_learned_s(first):.0f} s')
        assert _learned_s(first) >= had_s   # not from the start
        assert 'resumed from' in first[3]['state']

        def grown():
            now = json.loads(state.read_text())['judge']['learning']['y']
            return len(now) > len(had['learning']['y']) and now
        g.wait(grown, 60.0, 'a state write with new learning windows', procs)
        assert grown()[:len(had['learning']['y'])] == had['learning']['y']   # none lost
        for p in (rig, bank, again):
            assert p.stop() == 0, p.log()
    finally:
        for p in [localiser, bank, rig] + ([again] if again else []):
            p.kill()
        g.listener.close()
