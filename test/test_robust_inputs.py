# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bad input to a live observer and localiser (separate processes), on a real ROS graph.

The test process plays the rig: it publishes the three rig streams (a synthetic 27 Hz orbit,
not physics) and, between stretches of good data, each kind of bad input. After each one the
node must (1) say what is wrong on `/diagnostics` (WARN, naming the problem; STALE when the
rig is silent), (2) keep running, and (3) be OK again, processing samples, once good data
returns. The localiser gets malformed and off-speed indicator messages the same way.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension

from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import block_message
from rotor_crack_monitor.nodes.common import status_qos
from rotor_crack_monitor.nodes.common import stream_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DT = 1e-3                    # sample period [s]
BLOCK = 50                   # samples per block [-]
SPEED = 2 * math.pi * 27.0   # the design speed [rad/s]
OK, WARN, STALE = 0, 1, 3
PACE_S = 0.01               # wall time between published blocks: 5x real time [s]
STREAMS = (contract.PROBES, contract.AMB_FORCE, contract.SHAFT)


class Rig:
    """The test's stand-in rig: publishes blocks of a synthetic orbit, good or bad."""

    def __init__(self, listener):
        """Create the three stream publishers on the listener's node."""
        self.listener = listener
        self.pubs = {s.topic: listener.node.create_publisher(Float64MultiArray, s.topic,
                                                             stream_qos()) for s in STREAMS}
        self.k = 0           # first sample of the next block [-]
        self.speed = SPEED   # shaft speed of the next blocks [rad/s]
        self.sent_t = []     # times of the good samples sent [s]
        self._last_send = 0.0

    def pace(self):
        """
        Wait (spinning) so that blocks go out at most every PACE_S.

        A burst would overrun the publisher's keep-last-50 history before the subscriber
        acknowledges it.
        """
        while time.monotonic() - self._last_send < PACE_S:
            self.listener.executor.spin_once(timeout_sec=0.002)
        self._last_send = time.monotonic()

    def blocks(self, k=None):
        """Return {topic: (50, c) array} of the block starting at sample k."""
        k = self.k if k is None else k
        t = (k + np.arange(BLOCK)) * DT
        ph = self.speed * t
        orbit = [1e-5 * np.cos(ph + j) for j in range(6)]
        return {contract.PROBES.topic: np.column_stack([t] + orbit),
                contract.AMB_FORCE.topic: np.column_stack([t, 0 * t, 0 * t]),
                contract.SHAFT.topic: np.column_stack([t, ph, np.full(BLOCK, self.speed)])}

    def publish(self, topic, array, channels=None):
        """Publish one block (n, c) with the given channel labels (default: the stream's)."""
        channels = channels or contract.RIG_STREAMS[topic].channels
        self.pubs[topic].publish(block_message(array, channels))

    def good(self, n_blocks=1, topics=None):
        """Send the next n_blocks good blocks on `topics` (default all three)."""
        for _ in range(n_blocks):
            self.pace()
            for topic, arr in self.blocks().items():
                if topics is None or topic in topics:
                    self.publish(topic, arr)
            if topics is None:
                self.sent_t.append(self.blocks()[contract.PROBES.topic][:, 0])
            self.k += BLOCK


class Diagnostics:
    """The latest /diagnostics statuses of one node name, as (level, message, values)."""

    def __init__(self, listener):
        """Subscribe to /diagnostics."""
        self.statuses = {}
        listener.node.create_subscription(DiagnosticArray, '/diagnostics', self._on,
                                          status_qos())

    def _on(self, msg):
        for s in msg.status:
            self.statuses.setdefault(s.name, []).append(
                (s.level[0], s.message, {kv.key: kv.value for kv in s.values}))

    def since(self, name, start):
        """Statuses of `name` received after index `start`."""
        return self.statuses.get(name, [])[start:]

    def count(self, name):
        """Return the number of statuses of `name` received so far."""
        return len(self.statuses.get(name, []))


def _await(listener, rig, diags, name, level, words=(), feed=True, timeout=15.0, procs=()):
    """Feed good data (if `feed`) until `name` reports `level` with all `words`; return it."""
    start = diags.count(name)
    found = []

    def seen():
        for lvl, message, values in diags.since(name, start):
            text = message + ' ' + values.get('problems this period', '')
            if lvl == level and all(w in text for w in words):
                found.append((lvl, message, values))
                return True
        if feed:
            rig.good(1)
        return False

    listener.spin_until(seen, timeout, f'{name}: level {level} with {words}', procs)
    return found[0]


def test_observer_survives_bad_input(tmp_path):
    """Every kind of bad rig input: WARN (or STALE) naming it, then OK again on good data."""
    listener = Listener('robust_observer_test')
    rig = Rig(listener)
    diags = Diagnostics(listener)
    listener.subscribe(Float64MultiArray, '/crack_monitor/q16/estimates')
    obs = NodeProcess('observer', {'candidate': 16, 'stale_timeout_s': 1.5}, tmp_path)
    procs = [obs]
    name = 'observer'

    def warn_then_ok(words, bad):
        bad()
        warned = int(_await(listener, rig, diags, name, WARN, words, procs=procs)[2][
            'samples processed'])
        ok = _await(listener, rig, diags, name, OK, procs=procs)
        assert int(ok[2]['samples processed']) > warned   # processing good data again

    try:
        listener.spin_until(lambda: all(p.get_subscription_count() >= 1
                                        for p in rig.pubs.values()), 60.0, 'observer', procs)
        listener.spin_until(lambda: diags.count(name) >= 1, 30.0, 'first diagnostics', procs)
        rig.good(10)
        _await(listener, rig, diags, name, OK, ['running'], procs=procs)

        def nan_probe():
            b = rig.blocks()
            b[contract.PROBES.topic][7, 3] = np.nan
            for topic, arr in b.items():
                rig.publish(topic, arr)
            rig.k += BLOCK
        warn_then_ok(['/rig/probes', 'non-finite', 'nan'], nan_probe)

        def inf_shaft():
            b = rig.blocks()
            b[contract.SHAFT.topic][0, 2] = np.inf
            for topic, arr in b.items():
                rig.publish(topic, arr)
            rig.k += BLOCK
        warn_then_ok(['/rig/shaft', 'non-finite', 'inf'], inf_shaft)

        def wrong_count():   # five probe columns, labelled consistently
            rig.publish(contract.PROBES.topic, rig.blocks()[contract.PROBES.topic][:, :5],
                        contract.PROBES.channels[:5])
        warn_then_ok(['/rig/probes', 'channels', 'expected'], wrong_count)

        def wrong_layout():   # right count, y1 and y2 swapped
            ch = list(contract.PROBES.channels)
            ch[1], ch[2] = ch[2], ch[1]
            rig.publish(contract.PROBES.topic, rig.blocks()[contract.PROBES.topic], ch)
        warn_then_ok(['/rig/probes', 'channels', 'y2[m],y1[m]'], wrong_layout)

        def zero_samples():
            msg = Float64MultiArray()
            msg.layout.dim = [MultiArrayDimension(label='sample', size=0, stride=0),
                              MultiArrayDimension(label=contract.AMB_FORCE.label, size=3,
                                                  stride=3)]
            rig.pubs[contract.AMB_FORCE.topic].publish(msg)
        warn_then_ok(['/rig/amb_force', 'empty block'], zero_samples)

        def duplicate():   # the last block again, then one from further back
            for k in (rig.k - BLOCK, rig.k - 5 * BLOCK):
                rig.publish(contract.PROBES.topic, rig.blocks(k)[contract.PROBES.topic])
        warn_then_ok(['/rig/probes', 'duplicate or out of order'], duplicate)

        def repeated_sample():   # a block whose samples repeat a time stamp
            b = rig.blocks()[contract.SHAFT.topic]
            b[10, 0] = b[9, 0]
            rig.publish(contract.SHAFT.topic, b)
        warn_then_ok(['/rig/shaft', 'repeats or precedes'], repeated_sample)

        def gap():
            rig.k += 10 * BLOCK
        warn_then_ok(['observer restarted: gap of 0.5 s'], gap)

        def amb_missing():   # more blocks than the assembler waits for
            rig.good(60, topics=[contract.PROBES.topic, contract.SHAFT.topic])
        warn_then_ok(['incomplete blocks dropped', '/rig/amb_force'], amb_missing)

        def shaft_missing():
            rig.good(60, topics=[contract.PROBES.topic, contract.AMB_FORCE.topic])
        warn_then_ok(['incomplete blocks dropped', '/rig/shaft'], shaft_missing)

        def off_speed():
            rig.speed = 1.3 * SPEED
            rig.good(10)
            rig.speed = SPEED
        warn_then_ok(['departs from the design speed', '35.100 Hz'], off_speed)

        def absurd_values():   # finite, but the estimates overflow
            b = rig.blocks()
            b[contract.PROBES.topic][:, 1:] = 1e306
            for topic, arr in b.items():
                rig.publish(topic, arr)
            rig.k += BLOCK
        warn_then_ok(['estimates not finite'], absurd_values)

        # A late topic (AMB 10 blocks behind) loses nothing and raises nothing.
        before = int(_await(listener, rig, diags, name, OK, procs=procs)[2][
            'samples processed'])
        k0 = rig.k
        rig.good(10, topics=[contract.PROBES.topic, contract.SHAFT.topic])
        for k in range(k0, rig.k, BLOCK):
            rig.publish(contract.AMB_FORCE.topic, rig.blocks(k)[contract.AMB_FORCE.topic])
        late_t = np.arange(k0, rig.k) * DT
        status = _await(listener, rig, diags, name, OK, feed=False, procs=procs)
        start = diags.count(name)
        listener.spin_until(lambda: int(diags.since(name, 0)[-1][2]['samples processed'])
                            >= before + 500, 10.0, 'the late samples', procs)
        assert all(lvl == OK for lvl, _m, _v in diags.since(name, start)), status

        # The rig goes silent: STALE; then a new run from t = 0: OK again.
        _await(listener, rig, diags, name, STALE, ['no rig data'], feed=False, procs=procs)
        rig.k = 0
        _await(listener, rig, diags, name, WARN, ['rig data resumed'], procs=procs)
        _await(listener, rig, diags, name, OK, ['running'], procs=procs)
        assert obs.proc.poll() is None, obs.log()
    finally:
        assert obs.stop() == 0, obs.log()
        estimates = [contract.decode_multiarray(m)[0]
                     for m in listener.messages['/crack_monitor/q16/estimates']]
        listener.close()
    est = np.vstack(estimates)
    assert np.isfinite(est).all()                     # no bad value ever came out
    t_est = np.round(est[:, 0] / DT).astype(int)
    assert set(np.round(late_t / DT).astype(int)) <= set(t_est)   # nothing lost of late data


def _indicator_row(t_end, speed=SPEED, n_harmonics=4):
    channels = contract.indicator_channels(n_harmonics)
    row = np.zeros(len(channels))
    names = [c.name for c in channels]
    row[0], row[names.index('t_start')] = t_end, t_end - 1.999
    row[names.index('speed')], row[names.index('n_samples')] = speed, 2000
    row[names.index('std_x')] = 1e-9
    return row, channels


def test_localiser_survives_bad_indicators(tmp_path):
    """Malformed and off-speed indicator messages: WARN naming them; good windows located."""
    listener = Listener('robust_localiser_test')
    diags = Diagnostics(listener)
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    candidates = [8, 16]
    pubs = {q: listener.node.create_publisher(
        Float64MultiArray, f'{contract.candidate_namespace(q)}/indicators', status_qos())
        for q in candidates}
    loc = NodeProcess('localiser', {'candidates': candidates, 'stale_timeout_s': 30.0},
                      tmp_path)
    procs = [loc]
    name = 'localiser'
    t = [3.0]

    def window(speed=SPEED):
        for q in candidates:
            row, channels = _indicator_row(t[0], speed)
            pubs[q].publish(block_message(row[None, :], channels))
        t[0] += 1.0

    def wait(level, words):
        start = diags.count(name)

        def seen():
            return any(lvl == level and all(w in m + v['problems this period'] for w in words)
                       for lvl, m, v in diags.since(name, start))
        listener.spin_until(seen, 15.0, f'localiser {level} {words}', procs)

    try:
        listener.spin_until(lambda: all(p.get_subscription_count() >= 1
                                        for p in pubs.values()), 60.0, 'localiser', procs)
        window()
        listener.spin_until(lambda: len(listener.messages[contract.LOCATION_TOPIC]) == 1,
                            15.0, 'first location', procs)
        wait(OK, ['no crack detected'])

        row, channels = _indicator_row(t[0])
        pubs[8].publish(block_message(row[None, :-3], channels[:-3]))   # a harmonic short
        wait(WARN, ['q08: rejected indicators', 'channels'])
        row[0] = np.nan
        pubs[16].publish(block_message(row[None, :], channels))
        wait(WARN, ['q16: rejected indicators', 'non-finite window time'])
        window(speed=0.5 * SPEED)
        wait(WARN, ['not located', 'departs from the design speed'])
        n = len(listener.messages[contract.LOCATION_TOPIC])
        assert n == 1                                 # the off-speed window was not located
        window()
        listener.spin_until(lambda: len(listener.messages[contract.LOCATION_TOPIC]) == 2,
                            15.0, 'location after bad input', procs)
        wait(OK, ['no crack detected'])
        assert loc.proc.poll() is None, loc.log()
    finally:
        assert loc.stop() == 0, loc.log()
        listener.close()
