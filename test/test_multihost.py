# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The ROS graph across test hosts (network namespaces joined by veth links to one switch).

Every node runs on a host of its own, with default (subnet, multicast) discovery and UDP only
(see netns.py); the bytes on each host's veth0 prove that the data went over the links, and a
host whose cable is unplugged sees nothing.
"""

import json
import os
import subprocess
import time

import netns
import numpy as np
import pytest

from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio

pytestmark = pytest.mark.ros

RIG_TOPICS = ('/rig/probes', '/rig/amb_force', '/rig/shaft')

hosts = netns.hosts_fixture(3)


def synthetic_record(n=2000, rate_hz=1000.0):
    """
    Return a rig record with distinct values in every channel (data, not physics).

    2000 samples in 100-sample blocks: about 0.2 MB of CDR, eight times the discovery traffic
    between two hosts (about 25 kB, measured), so the byte counters tell them apart.
    """
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(11)
    return RigRecord(t_s=t, probes_m=rng.normal(size=(n, 6)) * 1e-5,
                     amb_force_n=rng.normal(size=(n, 2)), shaft_angle_rad=2 * np.pi * 27 * t,
                     shaft_speed_rad_s=np.full(n, 2 * np.pi * 27))


def payload_bytes(bag, topics):
    """Return the total CDR size [bytes] of the messages of `topics` in `bag`."""
    return sum(len(raw) for _topic, _type, _t, raw in bagio.read_raw(bag, topics))


def test_replay_on_one_host_is_recorded_on_two_others(hosts, tmp_path):
    """
    A player on host 1, recorders on hosts 2 and 3: every sample arrives, over the veth links.

    The player starts when it has two /rig/probes subscribers. The second recorder (host 3,
    /rig/probes only) is started after the first has subscribed to all three rig topics, so
    the replay cannot begin before host 2 listens on every topic.
    """
    source = tmp_path / 'source_bag'
    record = synthetic_record()
    bagio.write_rig_record(source, record, block_size=100, info={'case': 'multihost'})
    before = hosts.all_counters()
    loop_before = hosts.counters(2, 'lo')

    full = hosts.start_on(2, 'recorder', {'output_dir': str(tmp_path), 'bag_name': 'on_h2',
                                          'topics': ['/rig/*']})
    player = hosts.start_on(1, 'player', {'bag': str(source), 'rate': 4.0,
                                          'wait_for_subscribers': 2})
    for topic in RIG_TOPICS:
        full.wait_for_output(f'recording {topic} ', 20.0)
    probes_only = hosts.start_on(3, 'recorder', {'output_dir': str(tmp_path),
                                                 'bag_name': 'on_h3',
                                                 'topics': ['/rig/*']},
                                 node_name='probes_recorder')
    assert player.wait(30.0) == 0, player.log()
    assert full.stop() == 0, full.log()
    assert probes_only.stop() == 0, probes_only.log()
    grown = {i: c - before[i] for i, c in hosts.all_counters().items()}
    loop_grown = hosts.counters(2, 'lo') - loop_before

    on_h2 = bagio.read_rig_record(tmp_path / 'on_h2')
    np.testing.assert_array_equal(on_h2.t_s, record.t_s)
    np.testing.assert_array_equal(on_h2.probes_m, record.probes_m)
    np.testing.assert_array_equal(on_h2.amb_force_n, record.amb_force_n)
    np.testing.assert_array_equal(on_h2.shaft_angle_rad, record.shaft_angle_rad)
    np.testing.assert_array_equal(on_h2.shaft_speed_rad_s, record.shaft_speed_rad_s)
    assert bagio.read_rig_info(tmp_path / 'on_h2') == {'case': 'multihost'}
    assert [raw for *_, raw in bagio.read_raw(tmp_path / 'on_h3', ['/rig/probes'])] == \
        [raw for *_, raw in bagio.read_raw(source, ['/rig/probes'])]

    # Each recorder's host received at least the CDR of what it recorded (plus RTPS headers
    # and discovery) on veth0: the data crossed the links, not loopback or shared memory.
    to_h2 = payload_bytes(source, list(RIG_TOPICS))
    to_h3 = payload_bytes(source, ['/rig/probes'])
    print(f'payload to h2 {to_h2} B, to h3 {to_h3} B; veth0 growth {grown}; h2 lo {loop_grown}')
    assert grown[2].rx_bytes >= to_h2
    assert grown[3].rx_bytes >= to_h3
    assert grown[1].tx_bytes >= to_h2 + to_h3  # user data is unicast to each reader
    assert loop_grown.rx_bytes < to_h2 / 4


def test_isolated_host_sees_nothing_until_connected(hosts, tmp_path):
    """
    With host 2's switch port out of the bridge the graph is split; reconnecting joins it.

    This shows that the veth link is the only path between the hosts (no loopback or shared
    memory shortcut for discovery), so the test above exercises the links.
    """
    source = tmp_path / 'source_bag'
    bagio.write_rig_record(source, synthetic_record(200), block_size=100)
    hosts.set_switch_port(2, connected=False)
    recorder = hosts.start_on(2, 'recorder', {'output_dir': str(tmp_path), 'bag_name': 'rec',
                                              'topics': ['/rig/*'],
                                              'discovery_period_s': 0.2})
    player = hosts.start_on(1, 'player', {'bag': str(source), 'rate': 4.0,
                                          'wait_for_subscribers': 1})
    recorder.wait_for_output('recording to ', 20.0)
    player.wait_for_output('messages on 3 topics', 20.0)
    rx_unplugged = hosts.counters(2).rx_bytes
    # Discovery announces a participant at once and again about every 3 s; wait past that.
    with pytest.raises(AssertionError, match='did not finish'):
        player.wait(4.0)
    assert 'recording /rig/' not in recorder.log()
    assert hosts.counters(2).rx_bytes == rx_unplugged

    hosts.set_switch_port(2, connected=True)
    recorder.wait_for_output('recording /rig/probes ', 20.0)
    assert player.wait(30.0) == 0, player.log()
    assert 'replay done: 6 messages' in player.log()
    assert recorder.stop() == 0, recorder.log()
    assert len(list(bagio.read_raw(tmp_path / 'rec', ['/rig/probes']))) == 2


def _root_links():
    """Return the interface names of the root network namespace."""
    out = subprocess.run(['ip', '-j', 'link', 'show'], capture_output=True, text=True,
                         check=True, timeout=30).stdout
    return sorted(link['ifname'] for link in json.loads(out))


def _dead_pid():
    """Return the PID of a process that has just exited."""
    proc = subprocess.Popen(['true'])
    proc.wait()
    return proc.pid


def test_harness_leaves_root_namespace_alone_and_always_cleans_up(tmp_path):
    """Hosts live only in their own namespaces; they go on error, and stale ones go too."""
    stale = f'{netns.PREFIX}{_dead_pid()}x1-h1'  # as left by a crashed run
    alive = f'{netns.PREFIX}{os.getpid()}x999-h1'  # a concurrent run's (this PID is alive)
    subprocess.run(['ip', 'netns', 'add', stale], check=True, timeout=30)
    subprocess.run(['ip', 'netns', 'add', alive], check=True, timeout=30)
    root_before = _root_links()
    try:
        with pytest.raises(RuntimeError, match='inside the with block'):
            with netns.TestHosts(2, workdir=tmp_path) as hosts:
                assert stale in hosts.stale_removed
                assert alive not in hosts.stale_removed
                names = set(netns.list_namespaces())
                assert {hosts.switch_ns, hosts.hosts[0].ns, hosts.hosts[1].ns} <= names
                assert stale not in names
                assert _root_links() == root_before
                sleeper = hosts.start_command(1, ['sleep', '60'], 'sleeper')
                raise RuntimeError('failure inside the with block')
        assert sleeper.proc.poll() is not None
        left = [ns for ns in netns.list_namespaces() if ns.startswith(hosts.base + '-')]
        assert left == []
        assert alive in netns.list_namespaces()
    finally:
        subprocess.run(['ip', 'netns', 'delete', alive], timeout=30)


def test_bank_split_over_two_hosts_locates_the_crack(hosts, tmp_path):
    """
    Two observer banks on hosts 1 and 2 split the 31 candidates; rig and localiser on host 3.

    The localiser must receive every candidate's indicators over the links and locate the
    40 % crack of element 16 within one element; hosts 1 and 2 must have received the rig
    streams on their veth0 (about 20 kB/s of rig data each at 1 kHz).
    """
    before = hosts.all_counters()
    procs = [
        hosts.start_on(1, 'observer_bank', {'candidates': list(range(1, 17))},
                       node_name='bank_a'),
        hosts.start_on(2, 'observer_bank', {'candidates': list(range(17, 32))},
                       node_name='bank_b'),
        hosts.start_on(3, 'localiser', {'danger_windows': 1}),
        hosts.start_on(3, 'recorder', {'output_dir': str(tmp_path), 'bag_name': 'location',
                                       'topics': ['/crack_monitor/location']}),
    ]
    rig = hosts.start_on(3, 'rig', {'duration_s': 4.0, 'rate': 2.0,
                                    'wait_for_subscribers': 2})   # the two banks
    assert rig.wait(120.0) == 0, rig.log()
    procs[3].wait_for_output('recording /crack_monitor/location', 20.0)
    time.sleep(2.0)  # the last window's location
    for p in procs:
        assert p.stop() == 0, p.log()
    grown = {i: c - before[i] for i, c in hosts.all_counters().items()}
    located = list(bagio.read_blocks(tmp_path / 'location', ['/crack_monitor/location']))
    assert located, 'no location reached the recorder'
    _topic, _t, last_block, channels = located[-1]
    names = [c.name for c in channels]
    last = last_block[-1]
    assert last[names.index('detected')] == 1.0
    assert abs(last[names.index('element')] - 16) <= 1
    rig_bytes = 4.0 * 1000 * 8 * (7 + 3 + 3)  # samples x bytes x channels, all three streams
    for host in (1, 2):
        assert grown[host].rx_bytes > rig_bytes, (host, grown[host])
