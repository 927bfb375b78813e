# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The graph over test hosts with a Fast DDS discovery server and no multicast (issue 25).

Host 1 runs the discovery server; every node is its client (``ROS_DISCOVERY_SERVER``) on a
host whose multicast route is deleted, so simple (multicast) discovery cannot work there. Two
machines (ROS namespaces) replay the sample crack bag, each with its bank and localiser on the
other machine's player host; recorders on host 4 collect both locations.
"""

import pathlib
import signal
import time

import netns
import pytest

from rotor_crack_monitor.io import bag as bagio

pytestmark = pytest.mark.ros

SAMPLE_BAG = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'crack_e16_mu040'
MACHINES = {'/machine_a': (2, 3), '/machine_b': (3, 2)}  # namespace: (player host, bank host)
#: Candidates around the crack: two banks of 31 observers, two players and the recorders are
#: too much for 2 shared cores; the localisers expect the same subset.
CANDIDATES = list(range(12, 21))
#: The 12 s bag in 48 s, so that the server's outage and the late recorder fit in the replay.
RATE = 0.25
#: Longer than the 20 s participant lease of Fast DDS 2.14: the clients drop the dead server
#: and meet the restarted one afresh. A server back within the lease is not enough for
#: late participants (measured, docs/multihost.md "Discovery server").
OUTAGE_S = 25.0

hosts = netns.hosts_fixture(4)


def _ns(namespace):
    return ('--ros-args', '-r', f'__ns:={namespace}')


def _location_topic(namespace):
    return f'{namespace}/crack_monitor/location'


def _no_multicast(hosts):
    for host in hosts.hosts:
        hosts.remove_multicast_route(host)
        assert not hosts.multicast_routable(host)


def _locations(bag, namespace):
    """Return [(receive time [s], {channel: value} of the last row)] of a machine's locations."""
    out = []
    for _topic, t_ns, block, channels in bagio.read_blocks(bag, [_location_topic(namespace)]):
        out.append((t_ns / 1e9, dict(zip((c.name for c in channels), block[-1]))))
    return out


def _location_recorder(hosts, tmp_path, name, env):
    # The recorder finds its topics in the graph: a plain client learns only the endpoints
    # that match its own (none yet), a super client everything the server knows.
    return hosts.start_on(4, 'recorder', {'output_dir': str(tmp_path), 'bag_name': name,
                                          'topics': [_location_topic(ns) for ns in MACHINES],
                                          'discovery_period_s': 0.2},
                          node_name=name, env={**env, 'ROS_SUPER_CLIENT': 'TRUE'})


def _assert_located(locations, what):
    assert locations, f'no location in {what}'
    last = locations[-1][1]
    assert last['detected'] == 1.0, (what, last)
    assert abs(last['element'] - 16) <= 1, (what, last['element'])


def test_two_machines_located_through_a_discovery_server_that_restarts(hosts, tmp_path):
    """
    Both machines' cracks (element 16) are located with discovery through the server only.

    The server is SIGKILLed mid-replay and restarted on the same address 25 s later: the
    running graph keeps its data paths (the first recorder gets locations during the outage),
    and a recorder started after the restart discovers both localisers through the new server.
    """
    _no_multicast(hosts)
    env = hosts.discovery_client_env(1)
    server = hosts.start_discovery_server(1)
    server.wait_for_output('Server is running', 10.0)
    first = _location_recorder(hosts, tmp_path, 'before', env)
    procs = [first]
    banks = []
    for ns, (_player_host, bank_host) in MACHINES.items():
        tag = ns.strip('/')
        banks.append(hosts.start_on(bank_host, 'observer_bank', {'candidates': CANDIDATES},
                                    f'bank_{tag}', _ns(ns), env))
        procs += [banks[-1], hosts.start_on(bank_host, 'localiser',
                                            {'candidates': CANDIDATES, 'danger_windows': 1},
                                            f'localiser_{tag}', _ns(ns), env)]
    for bank in banks:
        bank.wait_for_output('observers: candidates', 60.0)
    t_players = time.monotonic()
    # Each player starts when the bank on the other host has matched its probes topic.
    players = [hosts.start_on(player_host, 'player',
                              {'bag': str(SAMPLE_BAG), 'rate': RATE, 'publish_clock': False,
                               'wait_for_subscribers': 1},
                              f'player_{ns.strip("/")}', _ns(ns), env)
               for ns, (player_host, _bank_host) in MACHINES.items()]
    procs += players
    for p in players:
        p.wait_for_output('starting: 1 subscriber(s) matched', 30.0)
    matched_s = time.monotonic() - t_players
    for ns in MACHINES:
        first.wait_for_output(f'recording {_location_topic(ns)} ', 30.0)
    time.sleep(2.0)  # the server relays the recorder's new readers to the localisers

    server.proc.send_signal(signal.SIGKILL)
    assert server.wait(10.0) == -signal.SIGKILL
    killed = time.time()
    time.sleep(OUTAGE_S)
    restarted = time.time()
    server = hosts.start_discovery_server(1, name='discovery_server_restarted')
    server.wait_for_output('Server is running', 10.0)
    late = _location_recorder(hosts, tmp_path, 'after', env)
    procs.append(late)
    for ns in MACHINES:
        late.wait_for_output(f'recording {_location_topic(ns)} ', 30.0)
    rediscovered_s = time.time() - restarted
    for p in players:
        assert p.wait(60.0) == 0, p.log()
    time.sleep(2.0)  # the last window's location
    codes = {p.log_path.name: p.stop() for p in reversed(procs)}
    assert all(c == 0 for c in codes.values()), codes

    for ns in MACHINES:
        before = _locations(tmp_path / 'before', ns)
        after = _locations(tmp_path / 'after', ns)
        _assert_located(before, f'{ns} before the restart')
        _assert_located(after, f'{ns}, recorder started after the restart')
        during = [t for t, _ in before if killed < t < restarted]
        print(f'{ns}: players matched {matched_s:.1f} s after start; locations: '
              f'{len(before)} to the first recorder, {len(during)} of them while the server '
              f'was down; {len(after)} to the late recorder, which found the topics '
              f'{rediscovered_s:.1f} s after the restart, first location '
              f'{after[0][0] - restarted:.1f} s after it')
        assert len(during) >= 4, (ns, before, killed, restarted)  # a window every 4 s
        # The late recorder gets every location from its discovery to the end.
        assert len(after) >= 1 + sum(1 for t, _ in before if t > after[0][0] + 0.5)


def test_clients_of_a_wrong_server_address_discover_nothing(hosts, tmp_path):
    """
    Without multicast, clients of a server address nobody serves do not find each other.

    The negative control of the test above: the same player and bank, on hosts 2 and 3, are
    clients of host 1's port 11812 while the server listens on 11811. The player waits for
    its subscriber in vain; with the right address it starts (as above).
    """
    _no_multicast(hosts)
    server = hosts.start_discovery_server(1)
    server.wait_for_output('Server is running', 10.0)
    wrong = hosts.discovery_client_env(1, port=netns.DISCOVERY_PORT + 1)
    bank = hosts.start_on(3, 'observer_bank', {'candidates': [16]}, env=wrong)
    bank.wait_for_output('observers: candidates', 60.0)
    player = hosts.start_on(2, 'player', {'bag': str(SAMPLE_BAG), 'publish_clock': False,
                                          'wait_for_subscribers': 1}, env=wrong)
    player.wait_for_output('messages on', 30.0)
    with pytest.raises(AssertionError, match='did not print'):
        player.wait_for_output('starting:', 8.0)   # several 3 s announcement periods
    assert bank.stop() == 0, bank.log()
    assert player.stop() == 0, player.log()

    right = hosts.discovery_client_env(1)
    bank = hosts.start_on(3, 'observer_bank', {'candidates': [16]}, 'bank_right', env=right)
    bank.wait_for_output('observers: candidates', 60.0)
    player = hosts.start_on(2, 'player', {'bag': str(SAMPLE_BAG), 'publish_clock': False,
                                          'wait_for_subscribers': 1},
                            'player_right', env=right)
    player.wait_for_output('starting: 1 subscriber(s) matched', 30.0)
    assert player.stop() == 0, player.log()
    assert bank.stop() == 0, bank.log()
