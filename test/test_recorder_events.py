# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Event capture of the recorder on a real ROS graph: raw waveforms around triggers.

A player replays a synthetic record (distinct values per sample) at rate 1; the recorder
records the rig streams continuously and keeps them in its ring buffer for events. The test
triggers through the `recorder/capture` service, again inside the post-trigger window (the
same event extended), and later by a WARN of the localiser's status on /diagnostics published
from the test's node. Each event bag is compared with two references: the continuous bag
(the same receive times: exactly the blocks received in [first trigger - pre, last trigger +
post]) and the source record (a contiguous stretch, sample for sample, whose ends lie within
one block, 50 ms, plus 10 ms of delivery jitter of the rig times the receive window maps to).
A replay with a speed run-up triggers through the speed-transient rule.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from graph_helpers import NodeProcess
import numpy as np
import pytest
from ruamel.yaml import YAML
from std_srvs.srv import Trigger
from test_recorder_player import synthetic_record
from test_recorder_split import recorder_status
from test_recorder_split import RIG_TOPICS
from test_recorder_split import stamped_listener

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.nodes import recorder as recorder_mod

pytestmark = pytest.mark.ros

PRE_S, POST_S = 1.0, 1.0     # pre- and post-trigger windows [s]
BLOCK_S = 0.05               # one block of 50 samples at 1 kHz [s]
SLACK_S = BLOCK_S + 0.01     # receive-time granularity: one block, plus delivery jitter [s]
PRE_NS, POST_NS = int(PRE_S * 1e9), int(POST_S * 1e9)    # the windows [ns]


def received_blocks(path):
    """Return {topic: [(receive time [ns], first sample time [s], last [s])]} of a bag."""
    out = {t: [] for t in RIG_TOPICS}
    for topic, log_ns, block, _ch in bagio.read_blocks(path, list(RIG_TOPICS)):
        out[topic].append((log_ns, float(block[0, 0]), float(block[-1, 0])))
    return out


def custom_data(path):
    """Return the custom_data of a bag's metadata.yaml."""
    meta = YAML(typ='safe').load((path / 'metadata.yaml').read_text())
    return meta['rosbag2_bagfile_information']['custom_data']


def call_capture(listener, client, procs):
    """Call recorder/capture; return (success, message)."""
    future = client.call_async(Trigger.Request())
    listener.spin_until(future.done, 20.0, 'the capture service answer', procs)
    response = future.result()
    return response.success, response.message


def assert_event(event, main, record, first_ns, last_ns):
    """Assert event bag `event` holds the trigger window [first_ns, last_ns] of receive time."""
    got_blocks, main_blocks = received_blocks(event), received_blocks(main)
    for topic in RIG_TOPICS:   # exactly what the recorder received in the window
        expected = [b for b in main_blocks[topic] if first_ns <= b[0] <= last_ns]
        assert got_blocks[topic] == expected, topic
    # the rig time at a receive time: the last block received by then (continuous bag)
    probes = main_blocks['/rig/probes']

    def rig_at(t_ns):
        return max(b[2] for b in probes if b[0] <= t_ns)

    t_first, t_last = rig_at(first_ns + PRE_NS) - PRE_S, rig_at(last_ns - POST_NS)
    got = bagio.read_rig_record(event)
    start = int(np.searchsorted(record.t_s, got.t_s[0]))
    stop = start + len(got)
    np.testing.assert_array_equal(got.t_s, record.t_s[start:stop])   # contiguous
    np.testing.assert_array_equal(got.probes_m, record.probes_m[start:stop])
    np.testing.assert_array_equal(got.amb_force_n, record.amb_force_n[start:stop])
    np.testing.assert_array_equal(got.shaft_angle_rad, record.shaft_angle_rad[start:stop])
    begin_error = got.t_s[0] - t_first
    end_error = got.t_s[-1] - (t_last + POST_S)
    assert abs(begin_error) <= SLACK_S and abs(end_error) <= SLACK_S, (begin_error, end_error)
    assert bagio.read_rig_info(event) == {'case': 'events'}
    return got, begin_error, end_error


def test_recorder_captures_events_around_triggers(tmp_path):
    """Service trigger, extension inside the post window, WARN trigger: two exact event bags."""
    began = time.monotonic()
    record = synthetic_record(11000)          # 11 s of rig time, replayed at rate 1
    source = tmp_path / 'source'
    bagio.write_rig_record(source, record, block_size=50, info={'case': 'events'})
    listener = stamped_listener()
    client = listener.node.create_client(Trigger, '/recorder/capture')
    warn_pub = listener.node.create_publisher(DiagnosticArray, '/diagnostics', 10)
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'rec',
                                        'topics': ['/rig/*'], 'event_topics': ['rig/*'],
                                        'pre_trigger_s': PRE_S, 'post_trigger_s': POST_S,
                                        'flush_period_s': 0.2, 'diagnostics_period_s': 0.2},
                           tmp_path)
    player = NodeProcess('player', {'bag': str(source), 'rate': 1.0,
                                    'wait_for_subscribers': 2}, tmp_path)
    procs = [recorder, player]
    probes = listener.messages['/rig/probes']
    try:
        assert client.wait_for_service(timeout_sec=30.0)
        listener.spin_until(lambda: len(probes) >= 60, 60.0, '3 s of the replay', procs)
        ok1, answer1 = call_capture(listener, client, procs)
        listener.spin_until(lambda: len(probes) >= 70, 30.0, '0.5 s more', procs)
        ok2, answer2 = call_capture(listener, client, procs)
        listener.spin_until(lambda: any(v.get('events captured') == '1'
                                        for _t, _l, _m, v in recorder_status(listener)),
                            30.0, 'the first event closed', procs)
        listener.spin_until(lambda: len(probes) >= 150, 60.0, '7.5 s of the replay', procs)
        warn = DiagnosticArray()
        warn.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name='localiser',
                                        message='test warning')]
        warned_wall_ns = time.time_ns()
        warn_pub.publish(warn)
        listener.spin_until(lambda: any(v.get('events captured') == '2'
                                        for _t, _l, _m, v in recorder_status(listener)),
                            30.0, 'the WARN event closed', procs)
        listener.spin_until(lambda: all(len(listener.messages[t]) == 220 for t in RIG_TOPICS),
                            60.0, 'all 220 blocks of every stream', procs)
        assert player.wait(30.0) == 0
    finally:
        player.stop()
        assert recorder.stop() == 0
        listener.close()
    assert ok1 and answer1.startswith('opened '), answer1
    assert ok2 and answer2.startswith('extended '), answer2
    t1 = int(answer1.split(' at ')[1].split(' ns')[0])
    t2 = int(answer2.split(' at ')[1].split(' ns')[0])
    assert 0.3e9 < t2 - t1 < POST_NS
    main = tmp_path / 'rec'
    first, second = sorted((tmp_path / 'rec_events').iterdir())   # UTC names sort by time
    assert first.name.endswith('_request') and second.name.endswith('_warn_localiser')
    meta1, meta2 = custom_data(first), custom_data(second)
    assert meta1['rotor_crack_monitor.event.reasons'] == 'request,request'
    assert int(meta1['rotor_crack_monitor.event.start_ns']) == t1 - PRE_NS
    assert int(meta1['rotor_crack_monitor.event.end_ns']) == t2 + POST_NS
    got1, b1, e1 = assert_event(first, main, record, t1 - PRE_NS, t2 + POST_NS)
    assert abs(len(got1) / 1000.0 - (PRE_S + (t2 - t1) / 1e9 + POST_S)) <= 2 * SLACK_S
    t3 = int(meta2['rotor_crack_monitor.event.start_ns']) + PRE_NS
    assert 0 <= t3 - warned_wall_ns < 1e9       # the recorder's clock: wall time
    got2, b2, e2 = assert_event(second, main, record, t3 - PRE_NS, t3 + POST_NS)
    statuses = recorder_status(listener)
    assert any(v.get('event being written') == str(first) for _t, _l, _m, v in statuses)
    assert statuses[-1][3]['events captured'] == '2'
    ring = max(int(v['event ring buffer (B)']) for _t, _l, _m, v in statuses)
    print(f'events: {first.name} {got1.t_s[0]:.3f}..{got1.t_s[-1]:.3f} s rig time (ends off '
          f'by {b1 * 1e3:+.1f}, {e1 * 1e3:+.1f} ms), {second.name} {got2.t_s[0]:.3f}..'
          f'{got2.t_s[-1]:.3f} s ({b2 * 1e3:+.1f}, {e2 * 1e3:+.1f} ms); ring buffer at most '
          f'{ring} B for {PRE_S} s; test {time.monotonic() - began:.1f} s')


def test_status_patterns_resolve_in_the_namespace():
    """'localiser' in /compressor_a is that machine's localiser only; [''] matches nothing."""
    match = recorder_mod.status_matches
    assert match('localiser', ['localiser']) and not match('b/localiser', ['localiser'])
    assert match('compressor_a/localiser', ['localiser'], '/compressor_a')
    assert not match('compressor_b/localiser', ['localiser'], '/compressor_a')
    assert match('compressor_b/localiser', ['/*/localiser'], '/compressor_a')
    assert not match('localiser', [''])
    assert recorder_mod.events_dir('/x/run_1') == recorder_mod.pathlib.Path('/x/run_1_events')


def test_recorder_refuses_impossible_event_windows(tmp_path):
    """A negative pre-trigger or a post-trigger beyond 600 s: exit 2 naming the parameter."""
    for params in ({'pre_trigger_s': -1.0}, {'post_trigger_s': 601.0}):
        recorder = NodeProcess('recorder', {'output_dir': str(tmp_path),
                                            'event_topics': ['rig/*'], **params}, tmp_path)
        assert recorder.wait(60.0) == 2
        recorder.stop()
        assert next(iter(params)) in recorder.log()
    assert not any(tmp_path.glob('run_*'))   # nothing created


def test_recorder_captures_a_speed_transient(tmp_path):
    """A 5 rad/s^2 run-up from 3 s (threshold 2 rad/s^2 over 1 s): one event bag, 'speed'."""
    record = synthetic_record(7000)
    t = record.t_s
    record.shaft_speed_rad_s[:] = 2 * np.pi * 27 + 5.0 * np.clip(t - 3.0, 0.0, 3.0)
    source = tmp_path / 'source'
    bagio.write_rig_record(source, record, block_size=50, info={'case': 'events'})
    listener = stamped_listener()
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'rec',
                                        'topics': ['/rig/*'], 'event_topics': ['rig/*'],
                                        'event_statuses': [''],
                                        'pre_trigger_s': PRE_S, 'post_trigger_s': POST_S,
                                        'speed_transient_rad_s2': 2.0,
                                        'flush_period_s': 0.2, 'diagnostics_period_s': 0.2},
                           tmp_path)
    player = NodeProcess('player', {'bag': str(source), 'rate': 1.0,
                                    'wait_for_subscribers': 2}, tmp_path)
    procs = [recorder, player]
    try:
        listener.spin_until(lambda: all(len(listener.messages[t]) == 140 for t in RIG_TOPICS),
                            60.0, 'all 140 blocks of every stream', procs)
        assert player.wait(30.0) == 0
        listener.spin_until(lambda: any(v.get('events captured') == '1'
                                        for _t, _l, _m, v in recorder_status(listener)),
                            30.0, 'the speed event closed', procs)
    finally:
        player.stop()
        assert recorder.stop() == 0
        listener.close()
    (event,) = sorted((tmp_path / 'rec_events').iterdir())
    assert event.name.endswith('_speed')
    meta = custom_data(event)
    assert meta['rotor_crack_monitor.event.reasons'] == 'speed'
    t_trigger = int(meta['rotor_crack_monitor.event.start_ns']) + PRE_NS
    got, b, e = assert_event(event, tmp_path / 'rec', record, t_trigger - PRE_NS,
                             t_trigger + POST_NS)
    rig_trigger = got.t_s[0] + PRE_S - b        # rig time of the trigger [s]
    assert 3.2 < rig_trigger < 3.7, rig_trigger    # 2/5 of the span into the ramp
    print(f'speed event: {event.name} {got.t_s[0]:.3f}..{got.t_s[-1]:.3f} s rig time, '
          f'triggered at {rig_trigger:.3f} s ({b * 1e3:+.1f}, {e * 1e3:+.1f} ms)')
