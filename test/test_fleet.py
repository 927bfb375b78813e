# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A fleet on one host (issue 25, item 1): machines in one `monitor_host`, looped players.

Unit tests of the looped replay (`io.replay`: the rig clock runs on from pass to pass) and of
`bench fleet`'s helpers; and a real graph (marker ``ros``): one `monitor_host` process with two
machines and one `player` process replaying the crack bag into both namespaces in a loop,
each machine located at element 16 on its own topics, each with its own diagnostics.
"""

import pathlib
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.benchmarks import _process_graph as pg
from rotor_crack_monitor.benchmarks import fleet
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.replay import LoopedReplay
from rotor_crack_monitor.io.sync import RigBlockAssembler
from rotor_crack_monitor.nodes.common import status_qos
from rotor_crack_monitor.nodes.player import replay_names

SAMPLE_BAG = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'crack_e16_mu040'
MACHINES = ['/m01', '/m02']
RATE = 2.0   # replay speed [-]: two passes of the 12 s bag in 12 s


def _replay():
    messages = list(bagio.read_raw(SAMPLE_BAG))
    return LoopedReplay(messages, replay_names({m[0] for m in messages}))


def _block(raw):
    msg = bagio.typestore().deserialize_cdr(raw, contract.FLOAT64_MULTIARRAY)
    return np.asarray(msg.data).reshape(msg.layout.dim[0].size, msg.layout.dim[1].size)


def test_looped_replay_runs_the_rig_clock_on():
    """Pass 1 follows pass 0 at one sample period, the angle continues, rig/info once."""
    replay = _replay()
    record = bagio.read_rig_record(SAMPLE_BAG)
    dt = float(record.t_s[1] - record.t_s[0])
    assert replay.period_s == pytest.approx(record.t_s[-1] - record.t_s[0] + dt)
    assert replay.period_ns == round(replay.period_s * 1e9)
    by_topic = {}
    for k in (0, 1, 2):
        for i in range(len(replay)):
            got = replay.message(k, i)
            topic, msgtype, t_ns, raw = replay.messages[i]
            if topic == contract.RIG_INFO_TOPIC:
                assert (got is None) == (k > 0)   # latched: the first pass only
                continue
            assert got[1] == t_ns + k * replay.period_ns
            if k == 0:
                assert got[2] == raw   # the recorded bytes, untouched
            by_topic.setdefault(topic, []).append(_block(got[2]))
    for topic, blocks in by_topic.items():
        stream = np.concatenate(blocks)
        steps = np.diff(stream[:, 0])
        np.testing.assert_allclose(steps, dt, rtol=1e-6)   # no gap, no repeat at the joints
        one = stream.shape[0] // 3
        np.testing.assert_array_equal(stream[one:2 * one, 1:] if topic != contract.SHAFT.topic
                                      else stream[one:2 * one, 2:],
                                      stream[:one, 1:] if topic != contract.SHAFT.topic
                                      else stream[:one, 2:])   # the same signals again
    shaft = np.concatenate(by_topic[contract.SHAFT.topic])
    advance = np.diff(shaft[:, 1])
    np.testing.assert_allclose(advance, shaft[1:, 2] * dt, rtol=1e-6)   # continuous angle
    # three passes assemble without a rejected or dropped block
    assembler = RigBlockAssembler()
    n = 0
    for blocks in zip(*(by_topic[t] for t in fleet_topics())):
        for topic, block in zip(fleet_topics(), blocks):
            n += sum(len(r) for r in assembler.add(topic, block))
    assert n == 3 * len(record) and assembler.dropped == 0


def fleet_topics():
    """Return the rig block topics in the bag's order."""
    return (contract.PROBES.topic, contract.AMB_FORCE.topic, contract.SHAFT.topic)


def test_looped_replay_refuses_a_damaged_block():
    """A rig block it cannot read is refused naming the topic, not replayed unpatched."""
    topic, msgtype, t_ns, raw = next(m for m in bagio.read_raw(SAMPLE_BAG)
                                     if m[0] == contract.PROBES.topic)
    with pytest.raises(ValueError, match='rig/probes: not a readable'):
        LoopedReplay([(topic, msgtype, t_ns, raw + b'\0' * 8)], {topic: 'rig/probes'})


def test_fleet_helpers():
    """Namespaces, process groups, latency sample, start delays, log and location parsing."""
    assert fleet.int_list('4, 8,16') == [4, 8, 16]
    with pytest.raises(ValueError):
        fleet.int_list('4,x')
    names = fleet.namespaces(16)
    assert names[0] == '/m01' and names[-1] == '/m16' and len(set(names)) == 16
    assert fleet.namespaces(100)[0] == '/m001'
    assert fleet.groups(names, 8) == [names[:8], names[8:]]
    assert fleet.groups(names[:3], 0) == [[n] for n in names[:3]]
    five = names[:5]
    assert fleet.groups(five, 2) == [five[:2], five[2:4], five[4:]]
    assert fleet.latency_sample(names, 4) == ['/m01', '/m06', '/m11', '/m16']
    assert fleet.latency_sample(names[:3], 4) == names[:3]
    assert fleet.start_delays(4, 1.0, True) == [1.0, 1.25, 1.5, 1.75]
    assert fleet.start_delays(3, 1.0, False) == [1.0, 1.0, 1.0]
    log = ('[INFO] [1.0] [m01.player]: stopped: 2163 messages, 36000 rig samples published, '
           '2 passes completed\n[INFO] [1.1] [a.b.player]: stopped: 7 messages, 50 rig '
           'samples published, 0 passes completed\n[INFO] [1.2] [player]: stopped: 1 '
           'messages, 0 rig samples published, 0 passes completed\n')
    assert fleet.published_samples(log) == {'/m01': 36000, '/a/b': 50, '/': 0}
    channels = ['t_end', 'detected', 'element']
    rows = [[1.0, 1.0, 0.0], [2.0, 1.0, 16.0], [3.0, 1.0, 15.0]]
    assert fleet.judged(rows, channels, 16) == (2, 1)
    assert fleet.judged([], channels, 16) == (0, 0)
    assert pg.machine_of('m01/observer_q16') == '/m01'
    assert pg.machine_of('observer_q16') == '/'


@pytest.mark.ros
def test_two_machines_in_one_monitor_host_each_located_on_its_own_topics(tmp_path):
    """
    One monitor_host process, two machines, one player process looping the bag into both.

    Each machine's location (its own topic) is element 16 in the second pass of the bag (the
    looped rig clock is one run to the bank: no rejected block, no gap), its nodes are in its
    namespace, and its observers' and localiser's statuses carry its namespace.
    """
    listener = Listener('fleet_listener')
    for ns in MACHINES:
        listener.subscribe(Float64MultiArray, f'{ns}/{contract.LOCATION_NAME}', status_qos())
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, status_qos())
    host = NodeProcess('monitor_host', {'namespaces': MACHINES}, tmp_path)
    procs = [host]
    try:
        host.wait_for_output('2 machines: /m01, /m02', 60.0)
        player = NodeProcess('player', {'bag': str(SAMPLE_BAG), 'loop': True, 'rate': RATE,
                                        'publish_clock': False, 'wait_for_subscribers': 1,
                                        'namespaces': MACHINES}, tmp_path)
        procs.append(player)

        def second_pass_located(ns):
            rows = [contract.decode_multiarray(m)[0][-1]
                    for m in listener.messages[f'{ns}/{contract.LOCATION_NAME}']]
            return [r for r in rows if r[0] > 14.0 and r[2] > 0]

        listener.spin_until(lambda: all(len(second_pass_located(ns)) >= 2 for ns in MACHINES),
                            50.0, 'both machines located in the second pass', procs)
        end = time.monotonic() + 1.5   # one more diagnostics period
        while time.monotonic() < end:
            listener.executor.spin_once(timeout_sec=0.05)
        nodes = set(listener.node.get_node_names_and_namespaces())
        topics = {name for name, _types in listener.node.get_topic_names_and_types()}
    finally:
        codes = [p.stop() for p in reversed(procs)]
        listener.close()
    assert codes == [0] * len(procs), [p.log() for p in procs]
    sent = fleet.published_samples(player.log())
    assert set(sent) == set(MACHINES) and min(sent.values()) > 12000   # beyond one pass
    statuses = {}
    for msg in listener.messages[contract.DIAGNOSTICS_TOPIC]:
        for status in msg.status:
            statuses[status.name] = status
    for ns in MACHINES:
        tag = ns.strip('/')
        elements = {int(r[2]) for r in second_pass_located(ns)}
        assert elements == {16}, (ns, elements)
        assert ('observer_bank', ns) in nodes and ('localiser', ns) in nodes
        assert ('observer_q16', ns) in nodes
        assert f'{ns}/crack_monitor/q16/indicators' in topics
        assert f'{ns}/crack_monitor/location' in topics
        observers = [s for name, s in statuses.items() if name.startswith(f'{tag}/observer_q')]
        assert len(observers) == 31, sorted(statuses)
        for status in observers:
            values = {kv.key: kv.value for kv in status.values}
            assert status.hardware_id == f'rotor_crack_monitor/{tag}'
            assert values['rejected blocks'] == '0' and values['gaps'] == '0', values
            assert values['incomplete blocks dropped'] == '0', values
        localiser = statuses[f'{tag}/localiser']
        assert localiser.hardware_id == f'rotor_crack_monitor/{tag}'
        assert 'element 16' in localiser.message, localiser.message
