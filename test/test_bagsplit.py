# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Split bags (`io.bagsplit.SplitBagWriter`) without ROS.

Sizes, names, metadata after every split, retention, a killed writer, a full disk (a tmpfs
filled up in a mount namespace of its own: ENOSPC; RLIMIT_FSIZE: writes fail with EFBIG).

The input is the sample bag's messages (`bags/crack_e16_mu040`), written with their own log
times; every check is against numbers taken independently: the input messages, the files'
own sizes and MCAP footers, rosbags' reader.
"""

import os
import pathlib
import resource
import signal

import numpy as np
import pytest

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import bagsplit
from rotor_crack_monitor.io import contract

SAMPLE = pathlib.Path(__file__).resolve().parents[1] / 'bags' / 'crack_e16_mu040'
INFO = contract.RIG_INFO_TOPIC


@pytest.fixture(scope='module')
def messages():
    """Return the sample bag's messages [(topic, msgtype, log time ns, bytes)] and topics."""
    return list(bagio.read_raw(SAMPLE)), bagio.bag_topics(SAMPLE)


def open_writer(path, policy, topics):
    """Return an entered SplitBagWriter with the sample bag's topics registered."""
    writer = bagsplit.SplitBagWriter(path, policy).__enter__()
    for topic, msgtype in topics.items():
        latched = topic == INFO
        writer.add_raw_connection(topic, msgtype, contract.QOS_LATCHED if latched
                                  else contract.QOS_BLOCK_STREAM, latched=latched)
    return writer


def mcap_files(path):
    """Return the .mcap files of a directory, in split order."""
    return sorted(pathlib.Path(path).glob('*.mcap'), key=lambda p: bagsplit._file_index(p.name))


def summary_start(mcap_path):
    """Return the byte offset of an MCAP file's summary, from its footer (file end - 8 - 20)."""
    data = mcap_path.read_bytes()
    assert data[-8:] == b'\x89MCAP0\r\n'
    footer = data[-8 - 20:-8]   # summary_start u64, summary_offset_start u64, crc u32
    return int.from_bytes(footer[:8], 'little')


def listed(path):
    """Return the files metadata.yaml lists."""
    return bagio._listed_files(path)


def test_split_by_size_names_sizes_and_contents(tmp_path, messages):
    """Files <bag>_0.., each >= max_bag_size and within one chunk + message + summary above."""
    msgs, topics = messages
    policy = bagsplit.SplitPolicy(max_bag_size=bagsplit.MIN_BAG_SIZE)
    path = tmp_path / 'run'
    with open_writer(path, policy, topics) as writer:
        seen_finished = 0
        for topic, _type, t_ns, raw in msgs:
            writer.write_raw(topic, raw, t_ns)
            if len(writer.files) > seen_finished:   # a split: metadata lists exactly these
                seen_finished = len(writer.files)
                assert listed(path) == [f.name for f in writer.files]
                counts = bagio._count_messages(path)   # readable as a bag, every file
                assert sum(counts.values()) == sum(f.message_count for f in writer.files)
    files = mcap_files(path)
    assert [p.name for p in files] == [f'run_{i}.mcap' for i in range(len(files))]
    assert len(files) >= 10 and listed(path) == [p.name for p in files]
    largest = max(len(raw) for *_x, raw in msgs)
    for p in files[:-1]:
        data_end = summary_start(p)
        size = p.stat().st_size
        assert size >= policy.max_bag_size
        # before its last message the file held < max_bag_size; then at most one chunk (and
        # that message) and the rosbag2 metadata record were added, then the summary
        meta_record = len((path / 'metadata.yaml').read_bytes()) + 1024
        assert data_end < policy.max_bag_size + policy.chunk_bytes + 2 * largest + meta_record
        assert bagio._scan_mcap(p) == ([], '')    # complete, every chunk's CRC right
    # contents: every input message once, in order, plus /rig/info repeated once per new file
    out = list(bagio.read_raw(path))
    assert [m for m in out if m[0] != INFO] == [m for m in msgs if m[0] != INFO]
    infos = [m for m in out if m[0] == INFO]
    assert len(infos) == len(files) and {m[3] for m in infos} == {
        m[3] for m in msgs if m[0] == INFO}
    for a, b in zip(bagio.read_rig_record(path).probes_m, bagio.read_rig_record(SAMPLE).probes_m):
        np.testing.assert_array_equal(a, b)


def test_split_by_duration(tmp_path, messages):
    """Each file spans at most max_bag_duration of log time; the next starts beyond it."""
    msgs, topics = messages
    duration = 1.5
    path = tmp_path / 'run'
    with open_writer(path, bagsplit.SplitPolicy(max_bag_duration_s=duration), topics) as w:
        for topic, _type, t_ns, raw in msgs:
            w.write_raw(topic, raw, t_ns)
    files = w.files
    starts = [msgs[0][2]]   # rosbag2's rule on the log times: a new file past the duration
    for _topic, _type, t_ns, _raw in msgs:
        if t_ns - starts[-1] > duration * 1e9:
            starts.append(t_ns)
    assert [f.start_ns for f in files] == starts and len(files) >= 7
    for a, b in zip(files, files[1:]):
        assert a.end_ns - a.start_ns <= duration * 1e9
        assert b.start_ns - a.start_ns > duration * 1e9   # split only once past the limit
    assert sum(f.message_count for f in files) == len(msgs) + len(files) - 1


@pytest.mark.parametrize('budget', ['bytes', 'files'])
def test_retention_deletes_oldest_never_current(tmp_path, messages, budget):
    """The bag stays within its budget, oldest files go first, metadata = files on disk."""
    msgs, topics = messages
    size = bagsplit.MIN_BAG_SIZE
    policy = bagsplit.SplitPolicy(max_bag_size=size, **(
        {'max_total_bytes': 4 * size} if budget == 'bytes' else {'max_files': 3}))
    path = tmp_path / 'run'
    with open_writer(path, policy, topics) as writer:
        for k, (topic, _type, t_ns, raw) in enumerate(msgs):
            writer.write_raw(topic, raw, t_ns)
            if k % 20 == 0:
                writer.flush()
                writer.apply_retention()
                on_disk = mcap_files(path)
                assert on_disk[-1].name == writer.current_file   # never the current one
                finished = [p.name for p in on_disk[:-1]]
                assert listed(path) == (finished or None)   # no metadata before a split
                indices = [bagsplit._file_index(p.name) for p in on_disk]
                assert indices == list(range(indices[0], indices[-1] + 1))   # oldest gone
                if budget == 'bytes':
                    assert sum(p.stat().st_size for p in on_disk) <= 4 * size
                else:
                    assert len(on_disk) <= 3
    deleted = writer.status.files_deleted
    assert deleted >= 5
    kept = mcap_files(path)
    assert listed(path) == [p.name for p in kept]
    assert bagsplit._file_index(kept[0].name) == deleted
    # what is kept reads as a bag and is the input's tail, the rig description in its first
    out = list(bagio.read_raw(path))
    assert out[0][0] == INFO
    tail = [m for m in out if m[0] != INFO]
    assert tail == [m for m in msgs if m[0] != INFO][-len(tail):]


def test_killed_writer_loses_at_most_the_unflushed_part(tmp_path, messages):
    """SIGKILL-like death: finished files listed and complete; reindex recovers the flushed."""
    msgs, topics = messages
    path = tmp_path / 'run'
    n_flushed = 520   # the file being written then holds flushed messages
    pid = os.fork()
    if pid == 0:   # dies without closing, as kill -9 leaves it
        try:
            writer = open_writer(path, bagsplit.SplitPolicy(max_bag_size=bagsplit.MIN_BAG_SIZE),
                                 topics)
            for topic, _type, t_ns, raw in msgs[:n_flushed]:
                writer.write_raw(topic, raw, t_ns)
            writer.flush()
            for topic, _type, t_ns, raw in msgs[n_flushed:n_flushed + 10]:
                writer.write_raw(topic, raw, t_ns)
        finally:
            os._exit(0)
    os.waitpid(pid, 0)
    files = mcap_files(path)
    assert listed(path) == [p.name for p in files[:-1]]   # the one being written: not listed
    before = {p.name: p.read_bytes() for p in files[:-1]}
    res = bagio.reindex(path)
    assert res['status'] == 'reindexed'
    after = {p.name: p.read_bytes() for p in mcap_files(path)}
    assert {name: after[name] for name in before} == before   # finished files untouched
    assert listed(path) == [p.name for p in mcap_files(path)]
    assert files[-1].name in after   # the flushed part of the file being written: complete
    assert bagio._scan_mcap(path / files[-1].name) == ([], '')
    out = [m for m in bagio.read_raw(path) if m[0] != INFO]
    # everything flushed, and no more than was written: chunks completed after the flush
    # reached the file as they completed (the writer writes through)
    stream = [m for m in msgs[:n_flushed + 10] if m[0] != INFO]
    assert len(out) >= len([m for m in msgs[:n_flushed] if m[0] != INFO])
    assert out == stream[:len(out)]


def test_full_disk_efbig_then_resumes(tmp_path, messages):
    """
    Writes refused (EFBIG from RLIMIT_FSIZE) mid-file: status says so, finished files stay.

    RLIMIT_FSIZE makes every write past the limit fail as a full disk does (the kernel
    appends what fits, then refuses with EFBIG instead of ENOSPC), on the same code path
    (os.write raising OSError); raising the limit again is space coming back.
    """
    msgs, topics = messages
    path = tmp_path / 'run'
    report = tmp_path / 'report.txt'
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            writer = open_writer(path, bagsplit.SplitPolicy(max_bag_size=bagsplit.MIN_BAG_SIZE),
                                 topics)
            lines = []
            half = len(msgs) // 2
            for topic, _type, t_ns, raw in msgs[:half]:
                writer.write_raw(topic, raw, t_ns)
            writer.flush()
            finished = {p.name: p.read_bytes() for p in mcap_files(path)[:-1]}
            current = path / writer.current_file
            limit = current.stat().st_size + 5000   # the file being written hits it soon
            hard = resource.getrlimit(resource.RLIMIT_FSIZE)[1]
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
            errors = 0
            for k, (topic, _type, t_ns, raw) in enumerate(msgs[half:half + 200]):
                writer.write_raw(topic, raw, t_ns)
                if k % 10 == 0:
                    errors += writer.flush() is not None
            lines.append(f'errors {errors} status {writer.status.disk_error!r}')
            lines.append(f'pending {writer.status.pending_bytes}')
            lines.append('finished untouched ' + str(all(
                (path / n).read_bytes() == b for n, b in finished.items())))
            lines.append(f'current size {current.stat().st_size} limit {limit}')
            resource.setrlimit(resource.RLIMIT_FSIZE, (hard, hard))   # space is back
            for topic, _type, t_ns, raw in msgs[half + 200:]:
                writer.write_raw(topic, raw, t_ns)
            lines.append(f'after {writer.flush()!r} {writer.status.disk_error!r}')
            writer.close()
            lines.append(f'dropped {writer.status.messages_dropped}')
            report.write_text('\n'.join(lines))
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    lines = report.read_text().splitlines()
    errors = int(lines[0].split()[1])
    assert errors >= 3 and 'File too large (EFBIG)' in lines[0], lines
    assert int(lines[1].split()[1]) > 0, lines            # bytes held in memory meanwhile
    assert lines[2] == 'finished untouched True'
    size, limit = int(lines[3].split()[2]), int(lines[3].split()[4])
    assert size == limit                                  # written up to the limit, no further
    assert lines[4] == "after None ''" and lines[5] == 'dropped 0'
    # nothing lost, every file complete
    for p in mcap_files(path):
        assert bagio._scan_mcap(p) == ([], ''), p
    out = [m for m in bagio.read_raw(path) if m[0] != INFO]
    assert out == [m for m in msgs if m[0] != INFO]


def test_full_disk_memory_bound_drops_and_counts(tmp_path, messages):
    """Past max_pending_bytes the messages are dropped and counted, the rest is kept."""
    msgs, topics = messages
    path = tmp_path / 'run'
    report = tmp_path / 'report.txt'
    bound = 2**20
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            writer = open_writer(path, bagsplit.SplitPolicy(max_pending_bytes=bound), topics)
            hard = resource.getrlimit(resource.RLIMIT_FSIZE)[1]
            resource.setrlimit(resource.RLIMIT_FSIZE, (10000, hard))
            for topic, _type, t_ns, raw in msgs:
                writer.write_raw(topic, raw, t_ns)
                writer.flush()
            st = writer.status
            report.write_text(f'{st.messages_written} {st.messages_dropped} {st.pending_bytes}')
            resource.setrlimit(resource.RLIMIT_FSIZE, (hard, hard))
            writer.close()
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    written, dropped, pending = map(int, report.read_text().split())
    assert dropped > 0 and written + dropped == len(msgs)
    assert bound <= pending < bound + 2 * bagsplit.DEFAULT_CHUNK_BYTES
    out = list(bagio.read_raw(path))
    assert len(out) == written and out == [(t, ty, ns, raw) for t, ty, ns, raw in msgs[:written]]


@pytest.mark.parametrize('kwargs, text', [
    ({'max_bag_size': 1000}, 'at least 86016 B'),
    ({'max_bag_duration_s': float('nan')}, 'max_bag_duration_s nan'),
    ({'max_bag_size': 100000, 'max_total_bytes': 150000}, 'at least 2 x max_bag_size'),
    ({'max_files': 3}, 'needs splitting'),
    ({'max_bag_size': 100000, 'max_files': 1}, 'max_files 1'),
])
def test_bad_policy_is_refused(kwargs, text):
    """An impossible combination is one ValueError naming the rule."""
    with pytest.raises(ValueError, match=text):
        bagsplit.SplitPolicy(**kwargs)


TMPFS_CHILD = r"""
import json, pathlib, pickle, shutil, subprocess, sys
sys.path.insert(0, sys.argv[2])
from test_bagsplit import mcap_files, open_writer
from rotor_crack_monitor.io import bagsplit
root = pathlib.Path(sys.argv[1])
disk = root / 'disk'
disk.mkdir()
subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=8m', 'rcm_full_disk', str(disk)],
               check=True)
msgs, topics = pickle.loads((root / 'messages.pickle').read_bytes())
path = disk / 'run'
writer = open_writer(path, bagsplit.SplitPolicy(max_bag_size=bagsplit.MIN_BAG_SIZE), topics)
report = {}
half = len(msgs) // 2
for topic, _type, t_ns, raw in msgs[:half]:
    writer.write_raw(topic, raw, t_ns)
writer.flush()
finished = {p.name: p.read_bytes() for p in mcap_files(path)[:-1]}
with open(disk / 'filler', 'wb', buffering=0) as filler:   # the disk fills up: ENOSPC on
    try:
        while True:
            filler.write(b'\0' * 4096)
    except OSError as exc:
        report['filler'] = exc.strerror
errors = 0
for k, (topic, _type, t_ns, raw) in enumerate(msgs[half:half + 200]):
    writer.write_raw(topic, raw, t_ns)
    if k % 10 == 0:
        errors += writer.flush() is not None
report.update(errors=errors, disk_error=writer.status.disk_error,
              pending=writer.status.pending_bytes,
              finished_untouched=all((path / n).read_bytes() == b for n, b in finished.items()))
(disk / 'filler').unlink()   # space is back
for topic, _type, t_ns, raw in msgs[half + 200:]:
    writer.write_raw(topic, raw, t_ns)
report['after'] = [writer.flush(), writer.status.disk_error]
writer.close()
report['dropped'] = writer.status.messages_dropped
shutil.copytree(path, root / 'run')
(root / 'report.json').write_text(json.dumps(report))
"""


def test_full_disk_on_a_tmpfs_enospc_then_resumes(tmp_path, messages):
    """
    A real full disk: an 8 MiB tmpfs filled up (ENOSPC) mid-run, then space freed.

    The writer runs in its own user and mount namespace (``unshare -rm``: the tmpfs is
    mounted there only and goes with it, no root needed where user namespaces are allowed),
    on the sample bag's messages: a file filling the tmpfs to its last block makes every
    write fail with ENOSPC; the status says so, the refused bytes wait in memory, finished
    files are untouched; deleting the filler is the space coming back. Every message is on
    the files afterwards, every file complete (its own MCAP index, rosbags' reader).
    """
    import json
    import pickle
    import subprocess
    import sys
    (tmp_path / 'messages.pickle').write_bytes(pickle.dumps(messages))
    run = subprocess.run(['unshare', '-rm', '--propagation', 'private', sys.executable,
                          '-c', TMPFS_CHILD, str(tmp_path), str(pathlib.Path(__file__).parent)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['filler'] == 'No space left on device'
    assert report['errors'] >= 3 and 'No space left on device (ENOSPC)' in report['disk_error']
    assert report['pending'] > 0 and report['finished_untouched'], report
    assert report['after'] == [None, ''] and report['dropped'] == 0, report
    msgs, _topics = messages
    path = tmp_path / 'run'
    for p in mcap_files(path):
        assert bagio._scan_mcap(p) == ([], ''), p
    out = [m for m in bagio.read_raw(path) if m[0] != INFO]
    assert out == [m for m in msgs if m[0] != INFO]
