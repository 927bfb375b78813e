# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The event ring buffer and window (`io.events.EventCapture`) without ROS, against a source bag.

A synthetic record is written as a bag; its raw messages are fed in log-time order with the
log time as receive time, so the expected event is exact: every block whose log time (its
last sample's rig time) lies in [trigger - pre, end], sample for sample as in the source.
"""

import pathlib

import numpy as np
import pytest
from test_recorder_player import synthetic_record

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io import events

BLOCK = 50          # samples per block [-] (50 ms at 1 kHz)
MS = 1_000_000      # ns per ms


def source_messages(tmp_path, n=4000):
    """Return (record, [(topic, msgtype, log time [ns], raw)]) of a synthetic source bag."""
    record = synthetic_record(n)
    bagio.write_rig_record(tmp_path / 'source', record, BLOCK, info={'case': 'events'})
    return record, list(bagio.read_raw(tmp_path / 'source'))


def feed(capture, messages, triggers=(), until_ns=None):
    """Register the topics, feed `messages`, trigger at (time [ns], reason) on the way."""
    for topic, msgtype, _t, _raw in messages:
        capture.add_topic(topic, msgtype, contract.QOS_BLOCK_STREAM,
                          latched=topic == contract.RIG_INFO_TOPIC)
    pending = sorted(triggers)
    results = []
    for topic, _msgtype, t_ns, raw in messages:
        while pending and pending[0][0] <= t_ns:
            results.append(capture.trigger(*pending.pop(0)))
        if until_ns is not None and t_ns > until_ns:
            break
        capture.add(topic, raw, t_ns)
        capture.poll(t_ns)
    return results


def expected_slice(record, first_ns, last_ns):
    """Return the sample range of the blocks whose last sample time is in [first, last] [ns]."""
    t_last = bagio.seconds_to_ns(0.0) + np.round(
        record.t_s[BLOCK - 1::BLOCK] * 1e9).astype(np.int64)
    blocks = np.flatnonzero((t_last >= first_ns) & (t_last <= last_ns))
    return blocks[0] * BLOCK, (blocks[-1] + 1) * BLOCK


def assert_event_equals(path, record, start, stop):
    """Assert the event bag holds samples [start, stop) of `record`, exactly."""
    got = bagio.read_rig_record(path)
    np.testing.assert_array_equal(got.t_s, record.t_s[start:stop])
    np.testing.assert_array_equal(got.probes_m, record.probes_m[start:stop])
    np.testing.assert_array_equal(got.amb_force_n, record.amb_force_n[start:stop])
    np.testing.assert_array_equal(got.shaft_angle_rad, record.shaft_angle_rad[start:stop])
    assert bagio.read_rig_info(path) == {'case': 'events'}


def test_event_holds_pre_and_post_trigger_window(tmp_path):
    """One trigger at 1.5 s, pre 0.4 s, post 0.6 s: blocks ending in [1.1, 2.1] s, exactly."""
    record, messages = source_messages(tmp_path)
    capture = events.EventCapture(tmp_path / 'ev', 0.4, 0.6, 10**8)
    t = 1500 * MS + 7 * MS
    assert feed(capture, messages, [(t, 'request')]) == ['opened']
    assert capture.status.events_captured == 1 and capture.current == ''
    (path,) = sorted((tmp_path / 'ev').iterdir())
    assert path.name.endswith('_request') and path.name.startswith('19700101_000001_507')
    start, stop = expected_slice(record, t - 400 * MS, t + 600 * MS)
    assert (start, stop) == (1100, 2100)      # blocks ending 1.149 .. 2.099 s
    assert_event_equals(path, record, start, stop)


def test_trigger_inside_post_window_extends_the_event(tmp_path):
    """A second trigger 0.3 s after the first: one bag, up to the second trigger + post."""
    record, messages = source_messages(tmp_path)
    capture = events.EventCapture(tmp_path / 'ev', 0.5, 0.5, 10**8)
    t1, t2 = 1000 * MS, 1300 * MS
    assert feed(capture, messages, [(t1, 'a'), (t2, 'b')]) == ['opened', 'extended']
    assert capture.status.events_captured == 1 and capture.status.extensions == 1
    (path,) = sorted((tmp_path / 'ev').iterdir())
    start, stop = expected_slice(record, t1 - 500 * MS, t2 + 500 * MS)
    assert_event_equals(path, record, start, stop)
    assert stop - start == 1300                # 0.5 + 0.3 + 0.5 s
    # a trigger after the end: a second event, its own pre window from the ring buffer
    capture = events.EventCapture(tmp_path / 'ev2', 0.5, 0.2, 10**8)
    assert feed(capture, messages, [(t1, 'a'), (3000 * MS, 'b')]) == ['opened', 'opened']
    first, second = sorted((tmp_path / 'ev2').iterdir())
    assert_event_equals(first, record, *expected_slice(record, t1 - 500 * MS, t1 + 200 * MS))
    assert_event_equals(second, record, *expected_slice(record, 2500 * MS, 3200 * MS))


def test_ring_buffer_is_bounded_by_time_and_bytes(tmp_path):
    """The buffer holds pre_s of messages (109 kB/s of rig streams), and never max_bytes more."""
    _record, messages = source_messages(tmp_path)
    capture = events.EventCapture(tmp_path / 'ev', 1.0, 0.5, 10**8)
    feed(capture, messages)
    status = capture.status
    rig = [m for m in messages if m[0] != contract.RIG_INFO_TOPIC]
    per_s = sum(len(m[3]) for m in rig) / (len(rig) / 3 * BLOCK / 1000.0)
    assert 3 * 20 <= status.buffered_messages <= 3 * 21      # 1 s of 20 blocks a second
    assert status.buffered_bytes <= 1.06 * per_s
    print(f'ring buffer: {status.buffered_bytes} B, {status.buffered_messages} messages for '
          f'1 s of the rig streams at 1 kHz ({per_s:.0f} B/s of CDR)')
    assert not (tmp_path / 'ev').exists()     # no trigger, no bag
    small = events.EventCapture(tmp_path / 'ev', 1.0, 0.5, 5000)
    feed(small, messages)
    assert small.status.buffered_bytes <= 5000 < small.status.buffered_bytes + len(rig[0][3])


def test_event_bag_is_truncated_at_max_bytes(tmp_path):
    """An event longer than max_bytes is closed there: complete, shorter, counted."""
    record, messages = source_messages(tmp_path)
    size = sum(len(m[3]) for m in messages[1:4])     # one block of the three streams [B]
    capture = events.EventCapture(tmp_path / 'ev', 0.0, 2.0, 10 * size)
    feed(capture, messages, [(1000 * MS, 'long')])
    assert capture.status.truncated == 1 and capture.status.events_captured == 1
    (path,) = sorted((tmp_path / 'ev').iterdir())
    got = bagio.read_rig_record(path)
    assert 8 * BLOCK <= len(got) <= 10 * BLOCK
    start = int(np.searchsorted(record.t_s, got.t_s[0]))
    np.testing.assert_array_equal(got.probes_m, record.probes_m[start:start + len(got)])


def test_invalid_windows_are_refused(tmp_path):
    """Negative or infinite windows, or no memory: ValueError naming the value."""
    for args in ((-1.0, 1.0, 1), (1.0, float('inf'), 1), (1.0, 1.0, 0)):
        with pytest.raises(ValueError, match='must be'):
            events.EventCapture(tmp_path, *args)


def test_event_bag_of_the_crack_bag_is_analyzed(tmp_path):
    """An event of 8 s around the middle of the sample crack bag: a bag `analyze` judges."""
    from rotor_crack_monitor import api

    source = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'crack_e16_mu040'
    messages = list(bagio.read_raw(source))
    middle = (messages[0][2] + messages[-1][2]) // 2
    capture = events.EventCapture(tmp_path / 'ev', 4.0, 4.0, 10**8)
    assert feed(capture, messages, [(middle, 'request')]) == ['opened']
    (path,) = sorted((tmp_path / 'ev').iterdir())
    whole, event = bagio.read_rig_record(source), bagio.read_rig_record(path)
    assert 7.9 <= event.t_s[-1] - event.t_s[0] <= 8.0 < whole.t_s[-1] - whole.t_s[0]
    start = int(np.searchsorted(whole.t_s, event.t_s[0]))
    np.testing.assert_array_equal(event.probes_m, whole.probes_m[start:start + len(event)])
    result = api.analyze(path).to_dict()
    assert result['located_element'] == 16, result['status']


def test_speed_transient_triggers_once_on_a_run_up():
    """Constant 27 Hz, then a 5 rad/s^2 ramp for 3 s, then constant: one trigger, in the ramp."""
    t = np.arange(8000) / 1000.0
    speed = 2 * np.pi * 27 + 5.0 * np.clip(t - 3.0, 0.0, 3.0)
    detector = events.SpeedTransient(2.0, 1.0)
    fired = [float(t[i + BLOCK - 1]) for i in range(0, len(t), BLOCK)
             if detector.add(t[i:i + BLOCK], speed[i:i + BLOCK])]
    assert len(fired) == 1 and 3.0 < fired[0] < 3.6, fired     # 2/5 of the 1 s span
    quiet = events.SpeedTransient(6.0, 1.0)      # the ramp is below 6 rad/s^2
    assert not any(quiet.add(t[i:i + BLOCK], speed[i:i + BLOCK])
                   for i in range(0, len(t), BLOCK))
    with pytest.raises(ValueError, match='must be > 0'):
        events.SpeedTransient(0.0)
