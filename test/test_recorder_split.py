# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder splitting a live replay (rosbag2's max_bag_size) and riding out a full disk.

Player and recorder are separate processes on a real ROS graph. The full disk is
RLIMIT_FSIZE lowered on the running recorder (`resource.prlimit`, no root needed for one's
own processes) with SIGXFSZ ignored: every write past the limit then fails with EFBIG, as
on a full disk it fails with ENOSPC (the same `os.write` error path); raising the limit again
is the space coming back. Every check is against what was published and the files' own bytes.
"""

import resource
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
from test_bagsplit import listed
from test_bagsplit import mcap_files
from test_bagsplit import summary_start
from test_recorder_player import synthetic_record

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import bagsplit

pytestmark = pytest.mark.ros

RIG_TOPICS = ('/rig/probes', '/rig/amb_force', '/rig/shaft')


def recorder_status(listener):
    """Return the recorder's statuses seen so far: [(wall time [s], level, message, values)]."""
    return [(t, s.level[0], s.message, {kv.key: kv.value for kv in s.values})
            for t, msg in listener.messages['/diagnostics'] for s in msg.status
            if s.name == 'recorder']


def stamped_listener():
    """Return a Listener on the rig streams and /diagnostics (arrival time kept for the latter)."""
    listener = Listener()
    for topic in RIG_TOPICS:
        listener.subscribe(Float64MultiArray, topic)
    listener.messages['/diagnostics'] = []
    listener.node.create_subscription(
        DiagnosticArray, '/diagnostics',
        lambda m: listener.messages['/diagnostics'].append((time.monotonic(), m)), 50)
    return listener


def assert_recorded_equals(path, record):
    """Assert the bag at `path` holds exactly the record's samples, every file complete."""
    for p in mcap_files(path):
        assert bagio._scan_mcap(p) == ([], ''), p
    assert listed(path) == [p.name for p in mcap_files(path)]
    got = bagio.read_rig_record(path)
    np.testing.assert_array_equal(got.t_s, record.t_s)
    np.testing.assert_array_equal(got.probes_m, record.probes_m)
    np.testing.assert_array_equal(got.amb_force_n, record.amb_force_n)
    np.testing.assert_array_equal(got.shaft_angle_rad, record.shaft_angle_rad)


def test_recorder_splits_a_replay_by_size(tmp_path):
    """Files <bag>_<i>.mcap within the size limit; together every published sample."""
    record = synthetic_record(6000)
    source = tmp_path / 'source'
    bagio.write_rig_record(source, record, block_size=50, info={'case': 'split'})
    size = bagsplit.MIN_BAG_SIZE
    listener = stamped_listener()
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'rec',
                                        'topics': ['/rig/*'], 'max_bag_size': size}, tmp_path)
    player = NodeProcess('player', {'bag': str(source), 'rate': 4.0,
                                    'wait_for_subscribers': 2}, tmp_path)
    try:
        listener.spin_until(lambda: all(len(listener.messages[t]) == 120 for t in RIG_TOPICS),
                            120.0, 'all 120 blocks of every stream', [recorder, player])
        assert player.wait(60.0) == 0
        listener.spin_until(lambda: any(int(v['files finished']) >= 3
                                        for _t, _l, _m, v in recorder_status(listener)),
                            30.0, 'the recorder reporting its finished files', [recorder])
    finally:
        player.stop()
        assert recorder.stop() == 0
        listener.close()
    path = tmp_path / 'rec'
    files = mcap_files(path)
    assert [p.name for p in files] == [f'rec_{i}.mcap' for i in range(len(files))]
    assert len(files) >= 5
    print(f'split replay: {len(files)} files, bytes ' + ', '.join(
        str(p.stat().st_size) for p in files) + f' (max_bag_size {size} B)')
    for p in files[:-1]:
        assert p.stat().st_size >= size
        assert summary_start(p) < size + bagsplit.SplitPolicy(max_bag_size=size).chunk_bytes \
            + 16384
    counts = bagio._count_messages(path)
    assert all(counts[t] == 120 for t in RIG_TOPICS)          # as published
    assert counts['/rig/info'] == len(files)                   # once per file
    assert bagio.read_rig_info(path) == {'case': 'split'}
    assert_recorded_equals(path, record)
    assert all(level == 0 for _t, level, _m, _v in recorder_status(listener))


def test_recorder_full_disk_error_then_resumes(tmp_path):
    """Writes refused: ERROR on /diagnostics, finished files intact; space back: OK, no loss."""
    record = synthetic_record(40000)      # 40 s of rig time, replayed in 20 s
    source = tmp_path / 'source'
    bagio.write_rig_record(source, record, block_size=50)
    listener = stamped_listener()
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'rec',
                                        'topics': ['/rig/*'],
                                        'max_bag_size': bagsplit.MIN_BAG_SIZE,
                                        'flush_period_s': 0.2, 'diagnostics_period_s': 0.2},
                           tmp_path, ignored_signals=(signal.SIGXFSZ,))
    player = NodeProcess('player', {'bag': str(source), 'rate': 2.0,
                                    'wait_for_subscribers': 2}, tmp_path)
    path = tmp_path / 'rec'
    hard = resource.prlimit(recorder.proc.pid, resource.RLIMIT_FSIZE)[1]
    procs = [recorder, player]
    try:
        # a finished file, and the recorder's /diagnostics already matched: under the limit
        # DDS cannot create the shared-memory files a new match needs
        listener.spin_until(lambda: listed(path) is not None and len(listed(path)) >= 1
                            and recorder_status(listener), 120.0,
                            'a finished file and a recorder status', procs)
        finished = {p.name: p.read_bytes() for p in mcap_files(path)
                    if p.name in listed(path)}
        resource.prlimit(recorder.proc.pid, resource.RLIMIT_FSIZE, (1, hard))   # disk full
        full_at = time.monotonic()
        listener.spin_until(lambda: any(t > full_at and level == 2 and 'File too large' in m
                                        for t, level, m, _v in recorder_status(listener)),
                            60.0, 'the recorder reporting ERROR', procs)
        error_at = time.monotonic()
        # stay full across several splits (files finished in memory, waiting for the disk)
        listener.spin_until(lambda: any(level == 2 and int(v['bytes waiting for the disk (B)'])
                                        > 3 * bagsplit.MIN_BAG_SIZE
                                        for _t, level, _m, v in recorder_status(listener)),
                            60.0, 'three files waiting for the disk', procs)
        assert {p.name: p.read_bytes() for p in mcap_files(path) if p.name in finished} \
            == finished                                       # finished files untouched
        resource.prlimit(recorder.proc.pid, resource.RLIMIT_FSIZE, (hard, hard))  # space back
        back_at = time.monotonic()
        listener.spin_until(lambda: any(t > back_at and level == 0
                                        for t, level, _m, _v in recorder_status(listener)),
                            60.0, 'the recorder OK again', procs)
        ok_at = time.monotonic()
        listener.spin_until(lambda: all(len(listener.messages[t]) == 800 for t in RIG_TOPICS),
                            120.0, 'all 800 blocks of every stream', procs)
        assert player.wait(60.0) == 0
    finally:
        player.stop()
        assert recorder.stop() == 0
        listener.close()
    last = recorder_status(listener)[-1][3]
    waiting = max(int(v['bytes waiting for the disk (B)'])
                  for _t, _l, _m, v in recorder_status(listener))
    print(f'full disk: ERROR {error_at - full_at:.2f} s after the limit, OK {ok_at - back_at:.2f}'
          f' s after it was lifted; at most {waiting} B waited in memory; disk errors '
          f'{last["disk errors"]}; {len(mcap_files(path))} files, all complete')
    assert last['messages dropped (disk full)'] == '0' and int(last['disk errors']) >= 1
    assert_recorded_equals(path, record)


def test_recorder_splits_by_duration_and_keeps_its_budget(tmp_path):
    """max_bag_duration 0.5 s and max_files 3: spans within it, three files, the stream's tail."""
    record = synthetic_record(8000)
    source = tmp_path / 'source'
    bagio.write_rig_record(source, record, block_size=50, info={'case': 'retention'})
    listener = stamped_listener()
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'rec',
                                        'topics': ['/rig/*'], 'max_bag_duration': 0.5,
                                        'max_files': 3, 'flush_period_s': 0.2}, tmp_path)
    player = NodeProcess('player', {'bag': str(source), 'rate': 2.0,
                                    'wait_for_subscribers': 2}, tmp_path)
    try:
        listener.spin_until(lambda: all(len(listener.messages[t]) == 160 for t in RIG_TOPICS),
                            120.0, 'all 160 blocks of every stream', [recorder, player])
        assert player.wait(60.0) == 0
    finally:
        player.stop()
        assert recorder.stop() == 0
        listener.close()
    path = tmp_path / 'rec'
    files = mcap_files(path)
    assert len(files) == 3 and listed(path) == [p.name for p in files]
    first = bagsplit._file_index(files[0].name)
    assert first >= 3 and [p.name for p in files] == [f'rec_{i}.mcap' for i in
                                                      range(first, first + 3)]
    for p in files:
        assert bagio._scan_mcap(p) == ([], '')
        info = bagsplit._file_info(p, set(RIG_TOPICS) | {'/rig/info'})
        assert info.end_ns - info.start_ns <= 0.5e9   # rosbag2's rule on the log times
    assert bagio.read_rig_info(path) == {'case': 'retention'}   # kept in every file
    kept = bagio.read_rig_record(path)   # the tail of the stream, sample for sample
    start = int(np.searchsorted(record.t_s, kept.t_s[0]))
    assert 0 < start and kept.t_s[-1] == record.t_s[-1]
    np.testing.assert_array_equal(kept.probes_m, record.probes_m[start:])
    print(f'duration split: {first + 3} files made, {first} deleted, kept '
          f'{kept.t_s[0]:.3f}..{kept.t_s[-1]:.3f} s of rig time')


def test_recorder_refuses_impossible_split_parameters(tmp_path):
    """A size below rosbag2's minimum, or a budget without splitting: exit 2, one line."""
    for params, text in (({'max_bag_size': 1000}, 'at least 86016 B'),
                         ({'max_total_bytes': 10**9}, 'needs splitting')):
        recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), **params}, tmp_path)
        assert recorder.wait(60.0) == 2
        recorder.stop()
        assert text in recorder.log()
    assert not any(tmp_path.glob('run_*'))   # nothing created
