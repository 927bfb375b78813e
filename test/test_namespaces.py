# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Several machines on one ROS domain, one namespace each (issue 14, item 2).

Every topic name is relative, so ``--ros-args -r __ns:=/machine_a`` moves a node's topics
under ``/machine_a``; ``/diagnostics`` stays absolute and the statuses name the machine. Real
node processes on a real graph: two rigs with cracks in different elements, two banks, two
localisers on one domain, each crack located on its own ``<ns>/crack_monitor/location``.
"""

import pathlib

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import String

from rotor_crack_monitor import launcher
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

N_CANDIDATES = 31
DURATION_S = 4.0   # windows ending at 3 s and 4 s (as test_graph.py)
SAMPLE_BAG = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'crack_e16_mu040'
#: Two banks of 31 observers need about 0.85 of a core at real time; the machine is shared,
#: and a bank that falls 50 blocks behind loses samples (keep-last-50), so half real time.
RIG_RATE = 0.5


def _ns_args(namespace):
    return ('--ros-args', '-r', f'__ns:={namespace}')


class NsNode(NodeProcess):
    """A node process in a namespace: `-r __ns:=` before the params file's --ros-args."""

    def __init__(self, module, params, tmp_path, namespace, node_name):
        """Start `module` in `namespace`."""
        super().__init__(module, params, tmp_path, node_name=node_name,
                         extra_args=_ns_args(namespace))


def test_relative_names_resolve_in_a_namespace():
    """Contract names are relative; resolve/strip/rig_namespace handle namespaces."""
    assert contract.PROBES.name == 'rig/probes'
    assert contract.LOCATION_NAME == 'crack_monitor/location'
    assert contract.candidate_namespace(7) == 'crack_monitor/q07'
    assert contract.resolve_name('rig/probes', '/a') == '/a/rig/probes'
    assert contract.resolve_name('rig/probes', '/') == '/rig/probes'
    assert contract.resolve_name('/diagnostics', '/a') == '/diagnostics'
    assert contract.strip_namespace('/a/rig/probes', '/a') == 'rig/probes'
    assert contract.strip_namespace('/diagnostics', '/a') == '/diagnostics'
    assert contract.rig_namespace(['/a/b/rig/probes', '/diagnostics']) == '/a/b'
    assert contract.rig_namespace(['/rig/probes']) == '/'
    with pytest.raises(ValueError, match='several'):
        contract.rig_namespace(['/a/rig/probes', '/b/rig/probes'])
    assert launcher.check_namespace('machine_a') == '/machine_a'
    assert launcher.check_namespace('') == '/'
    with pytest.raises(ValueError, match='not a valid ROS name'):
        launcher.check_namespace('/2bad')


def test_recorder_patterns_resolve_in_its_namespace():
    """A relative pattern matches under the recorder's namespace only; absolute ones as is."""
    from rotor_crack_monitor.nodes.recorder import topic_matches
    patterns = ['rig/*', '/diagnostics']
    assert topic_matches('/a/rig/probes', patterns, '/a')
    assert not topic_matches('/b/rig/probes', patterns, '/a')
    assert not topic_matches('/rig/probes', patterns, '/a')
    assert topic_matches('/diagnostics', patterns, '/a')
    assert topic_matches('/rig/probes', patterns)          # root namespace, as before
    assert topic_matches('/b/rig/probes', ['/*/rig/*'], '/a')


def test_player_and_bridge_names_drop_the_recorded_namespace():
    """A bag of /a replays as relative names; the bridge serves /a topics without /a."""
    from rotor_crack_monitor.nodes.bridge import channel_topic
    from rotor_crack_monitor.nodes.player import replay_names
    names = replay_names({'/a/rig/probes', '/a/rig/info', '/a/crack_monitor/location',
                          '/diagnostics', '/other/x'})
    assert names == {'/a/rig/probes': 'rig/probes', '/a/rig/info': 'rig/info',
                     '/a/crack_monitor/location': 'crack_monitor/location',
                     '/diagnostics': '/diagnostics', '/other/x': '/other/x'}
    assert replay_names({'/rig/probes', '/diagnostics'}) == {
        '/rig/probes': 'rig/probes', '/diagnostics': '/diagnostics'}
    assert channel_topic('/a/rig/probes', '/a') == '/rig/probes'
    assert channel_topic('/diagnostics', '/a') == '/diagnostics'
    assert channel_topic('/rig/probes', '/') == '/rig/probes'


def test_bag_of_a_namespace_reads_offline(tmp_path):
    """read_rig_record / read_rig_info find the rig streams under the recorded namespace."""
    path = tmp_path / 'ns_bag'
    _copy_bag_into_namespace(SAMPLE_BAG, path, '/machine_a')
    assert bagio.rig_namespace(path) == '/machine_a'
    ours = bagio.read_rig_record(path)
    ref = bagio.read_rig_record(SAMPLE_BAG)
    np.testing.assert_array_equal(ours.probes_m, ref.probes_m)
    assert bagio.read_rig_info(path) == bagio.read_rig_info(SAMPLE_BAG)


def _copy_bag_into_namespace(src, dst, namespace):
    """Copy every message of bag `src` to a new bag `dst` with topics under `namespace`."""
    with bagio.BagWriter(dst) as out:
        seen = set()
        for topic, msgtype, t_ns, raw in bagio.read_raw(src):
            name = namespace + topic
            if name not in seen:
                qos = contract.QOS_LATCHED if topic == contract.RIG_INFO_TOPIC else None
                out.add_raw_connection(name, msgtype, qos or contract.QOS_BLOCK_STREAM)
                seen.add(name)
            out.write_raw(name, raw, t_ns)


@pytest.mark.ros
def test_player_replays_a_bag_of_a_into_its_namespace_b(tmp_path):
    """A bag recorded under /a, replayed by a player in /b, is published under /b only."""
    bag = tmp_path / 'recorded_in_a'
    _copy_bag_into_namespace(SAMPLE_BAG, bag, '/a')
    n_blocks = sum(1 for _ in bagio.read_raw(bag, ['/a/rig/probes']))
    listener = Listener('ns_player_listener')
    for topic in ('/b/rig/probes', '/b/rig/amb_force', '/b/rig/shaft', '/a/rig/probes',
                  '/rig/probes'):
        listener.subscribe(Float64MultiArray, topic)
    listener.subscribe(String, '/b/rig/info', _latched())
    player = NsNode('player', {'bag': str(bag), 'rate': 5.0, 'wait_for_subscribers': 1,
                               'publish_clock': False}, tmp_path, '/b', 'player_b')
    try:
        listener.spin_until(lambda: len(listener.messages['/b/rig/probes']) >= n_blocks,
                            60.0, 'the whole bag on /b/rig/probes', [player])
        listener.spin_until(lambda: listener.messages['/b/rig/info'], 10.0, '/b/rig/info',
                            [player])
        assert player.wait(30.0) == 0, player.log()
    finally:
        player.stop()
        listener.close()
    assert not listener.messages['/a/rig/probes'] and not listener.messages['/rig/probes']
    first, channels = contract.decode_multiarray(listener.messages['/b/rig/probes'][0])
    ref = bagio.read_rig_record(SAMPLE_BAG)
    np.testing.assert_array_equal(first[:, 1:], ref.probes_m[:first.shape[0]])


def _latched():
    from rotor_crack_monitor.nodes.common import latched_qos
    return latched_qos()


@pytest.mark.slow
@pytest.mark.ros
def test_two_machines_on_one_domain_each_located_in_its_namespace(tmp_path):
    """Cracks in elements 12 (/machine_a) and 22 (/machine_b), each located on its own topic."""
    machines = {'/machine_a': 12, '/machine_b': 22}
    listener = Listener('ns_graph_listener')
    loc = {ns: f'{ns}/crack_monitor/location' for ns in machines}
    for topic in loc.values():
        listener.subscribe(Float64MultiArray, topic, status_qos())
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(DiagnosticArray, '/diagnostics', status_qos())
    procs = []
    try:
        recorder = NsNode('recorder', {'output_dir': str(tmp_path), 'bag_name': 'a',
                                       'topics': ['rig/*', 'crack_monitor/location']},
                          tmp_path, '/machine_a', 'recorder_a')
        procs.append(recorder)
        for ns, element in machines.items():
            tag = ns.strip('/')
            procs.append(NsNode('observer_bank', {}, tmp_path, ns, f'bank_{tag}'))
            procs.append(NsNode('localiser', {'danger_windows': 1}, tmp_path, ns,
                                f'localiser_{tag}'))
        # The rigs start once both banks spin: a bank still building its 31 nodes on a loaded
        # machine has matched the rig before it reads, and keep-last-50 loses the first blocks.
        for p in procs:
            if p.module == 'observer_bank':
                p.wait_for_output('observers: candidates', 180.0)
        for ns, element in machines.items():
            procs.append(NsNode('rig', {'duration_s': DURATION_S, 'rate': RIG_RATE,
                                        'crack_element': element,
                                        # the bank (and a's recorder)
                                        'wait_for_subscribers': 1 + (ns == '/machine_a')},
                                tmp_path, ns, f'rig_{ns.strip("/")}'))
        listener.spin_until(
            lambda: all(len(listener.messages[t]) >= 2 for t in loc.values()), 240.0,
            'two location updates per machine', procs)
    finally:
        codes = {p.log_path.name: p.stop() for p in reversed(procs)}
        listener.close()
    assert all(c == 0 for c in codes.values()), codes
    for ns, element in machines.items():
        rows = [contract.decode_multiarray(m) for m in listener.messages[loc[ns]]]
        row, channels = rows[-1][0][-1], rows[-1][1]
        values = dict(zip((c.name for c in channels), row))
        assert values['detected'] == 1.0, (ns, values)
        assert abs(values['element'] - element) <= 1, (ns, values['element'], element)
    assert not listener.messages[contract.LOCATION_TOPIC]   # nothing in the root namespace
    statuses = [s for m in listener.messages['/diagnostics'] for s in m.status]
    by_name = {(s.hardware_id, s.name) for s in statuses}
    for ns in machines:
        tag = ns.strip('/')
        assert (f'rotor_crack_monitor/{tag}', f'{tag}/localiser') in by_name, by_name
        assert (f'rotor_crack_monitor/{tag}', f'{tag}/observer_q16') in by_name, by_name
        assert (f'rotor_crack_monitor/{tag}', f'{tag}/rig') in by_name, by_name
    # The recorder of machine a recorded machine a, under the names it had on the graph.
    topics = bagio.bag_topics(tmp_path / 'a')
    assert set(topics) == {'/machine_a/rig/probes', '/machine_a/rig/amb_force',
                           '/machine_a/rig/shaft', '/machine_a/rig/info',
                           '/machine_a/crack_monitor/location'}, topics
    record = bagio.read_rig_record(tmp_path / 'a')
    assert record.t_s.size > 0
    assert bagio.read_rig_info(tmp_path / 'a')['crack']['element'] == 12


def test_graph_params_file_reaches_nodes_in_any_namespace():
    """config/graph.yaml's node keys are '/**/<node>': a plain 'rig:' matches /rig only."""
    import yaml

    from rotor_crack_monitor.paths import config_path
    keys = list(yaml.safe_load(config_path('graph.yaml').read_text()))
    assert keys and all(k.startswith('/**/') for k in keys), keys


@pytest.mark.slow
@pytest.mark.ros
def test_demo_in_a_namespace_locates_and_records_there(tmp_path):
    """`demo --namespace /machine_c`: located on /machine_c's topic, bag names under it."""
    import re
    import subprocess
    import sys
    run = subprocess.run(
        [sys.executable, '-m', 'rotor_crack_monitor.cli', 'demo', '--crack-element', '20',
         '--duration', '8', '--rate', '1', '--out', str(tmp_path), '--namespace',
         '/machine_c'], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    found = re.search(r'CRACK DETECTED, located at element (\d+)', run.stdout)
    assert found, run.stdout
    assert abs(int(found.group(1)) - 20) <= 1, run.stdout
    bag = re.search(r'demo: recorded (\S+)', run.stdout).group(1)
    topics = bagio.bag_topics(bag)
    assert '/machine_c/rig/probes' in topics and '/machine_c/crack_monitor/location' in topics
    assert not [t for t in topics if t.startswith('/rig') or t.startswith('/crack_monitor')]
    assert len(bagio.read_rig_record(bag)) == 8000
    assert bagio.read_rig_info(bag)['crack']['element'] == 20
