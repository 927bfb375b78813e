# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The soak's pure helpers, without ROS: file checks, retention tally, drop accounting, plan.

A split bag with retention is written from the sample bag's messages (`io.bagsplit`), so
every count is checked against the messages given to the writer, an independent number.
"""

import shutil

import numpy as np
import pytest

from ruamel.yaml import YAML
from test_bagsplit import INFO
from test_bagsplit import messages  # noqa: F401  (a fixture)
from test_bagsplit import open_writer

from rotor_crack_monitor import paths
from rotor_crack_monitor.benchmarks import soak
from rotor_crack_monitor.io import bagsplit


def write_retained(path, msgs, max_files, poll_every):
    """Write `msgs` split by size, keeping `max_files`; poll a BagTally every `poll_every`."""
    policy = bagsplit.SplitPolicy(max_bag_size=bagsplit.MIN_BAG_SIZE, max_files=max_files)
    tally = soak.BagTally(path)
    data, topics = msgs
    writer = open_writer(path, policy, topics)
    for i, (topic, _msgtype, t_ns, raw) in enumerate(data):
        writer.write_raw(topic, raw, t_ns)
        if i % poll_every == 0:
            writer.flush()
            writer.apply_retention()
            tally.poll()
    writer.close()
    tally.poll()
    return writer, tally


def source_counts(data):
    """Return {topic: messages} given to the writer."""
    out = {}
    for topic, _m, _t, _raw in data:
        out[topic] = out.get(topic, 0) + 1
    return out


def test_every_message_is_on_a_kept_or_a_deleted_file(tmp_path, messages):  # noqa: F811
    """Kept files read to the end + deleted ones seen while listed = every message written."""
    path = tmp_path / 'bag'
    writer, tally = write_retained(path, messages, max_files=3, poll_every=10)
    kept, problems = soak.check_bag(path)
    assert problems == []
    assert len(kept) == 3 and writer.status.files_deleted >= 2
    deleted = tally.deleted(kept)
    assert len(deleted) == writer.status.files_deleted
    assert tally.unseen_deleted(kept) == []
    recorded = soak.topic_totals(kept, deleted)
    given = source_counts(messages[0])
    n_files = len(kept) + len(deleted)
    assert recorded[INFO] == n_files          # the latched description: once in every file
    assert {t: n for t, n in recorded.items() if t != INFO} == \
        {t: n for t, n in given.items() if t != INFO}
    expected = {t: n for t, n in given.items() if t != INFO}
    missing, unaccounted = soak.drop_accounting(recorded, expected, len(messages[0]))
    assert set(missing.values()) == {0} and unaccounted == 0
    print(f'{n_files} files, {len(deleted)} deleted, {sum(recorded.values())} messages')


def test_a_file_deleted_between_polls_is_named(tmp_path, messages):  # noqa: F811
    """Never polled while listed: the deleted files are named by their missing indices."""
    path = tmp_path / 'bag'
    writer, tally = write_retained(path, messages, max_files=2, poll_every=10**9)
    kept, problems = soak.check_bag(path)
    assert problems == []
    unseen = tally.unseen_deleted(kept)
    first_kept = min(bagsplit._file_index(n) for n in kept)
    tally.seen = {}               # as if never polled
    assert tally.deleted(kept) == {}
    assert soak.BagTally(path).unseen_deleted(kept) == [
        bagsplit.file_name(path, i) for i in range(first_kept)]
    assert len(unseen) + len(tally.deleted(kept)) <= writer.status.files_deleted


def test_check_bag_names_every_kind_of_damage(tmp_path, messages):  # noqa: F811
    """Not listed, listed and missing, truncated, a flipped byte, counts off: each named."""
    path = tmp_path / 'bag'
    write_retained(path, messages, max_files=0, poll_every=10**9)
    files = sorted(path.glob('*.mcap'), key=lambda p: bagsplit._file_index(p.name))
    assert len(files) >= 4
    shutil.copy(files[0], path / 'stray.mcap')
    files[1].unlink()
    data = bytearray(files[2].read_bytes())
    files[2].write_bytes(bytes(data[:len(data) // 2]))
    data = bytearray(files[3].read_bytes())
    data[200] ^= 0xFF                      # inside the first chunk's records
    files[3].write_bytes(bytes(data))
    _counts, problems = soak.check_bag(path)
    text = '\n'.join(problems)
    assert 'stray.mcap: on disk, not listed' in text
    assert f'{files[1].name}: listed in metadata.yaml, not on disk' in text
    assert f'{files[2].name}: unreadable' in text
    assert f'{files[3].name}: unreadable' in text
    assert 'does not open as a bag' in text or 'messages read in the listed files' in text


def test_check_bag_compares_the_metadata_counts(tmp_path, messages):  # noqa: F811
    """A metadata.yaml whose file count is off by one: named, with both numbers."""
    path = tmp_path / 'bag'
    write_retained(path, messages, max_files=0, poll_every=10**9)
    yaml = YAML(typ='safe')
    meta = yaml.load((path / 'metadata.yaml').read_text())
    entry = meta['rosbag2_bagfile_information']['files'][0]
    true_count = entry['message_count']
    entry['message_count'] = true_count + 1
    with open(path / 'metadata.yaml', 'w') as fh:
        yaml.dump(meta, fh)
    _counts, problems = soak.check_bag(path)
    assert (f'{entry["path"]}: {true_count} messages read, metadata.yaml says '
            f'{true_count + 1}') in problems
    shutil.rmtree(path)
    path.mkdir()
    assert soak.check_bag(path)[1] == [f'{path}: no metadata.yaml']


def test_drop_accounting_counts_what_is_missing():
    """Independent counts minus recorded; the recorder's count minus the files, latched once."""
    recorded = {'/a': 10, '/b': 7, '/rig/info': 4}
    missing, unaccounted = soak.drop_accounting(recorded, {'/a': 10, '/b': 9, '/c': 2}, 18)
    assert missing == {'/a': 0, '/b': 2, '/c': 2}
    assert unaccounted == 18 - (10 + 7 + 1)
    assert soak.drop_accounting(recorded, {'/a': 10})[1] == 0


def test_recorder_received_reads_the_closing_line():
    """The count of the recorder's closing log line; none: ValueError."""
    log = ('[INFO] [recorder]: recording to /tmp/x/soak\n'
           '[INFO] [recorder]: closed /tmp/x/soak: 12935 messages, 10 files\n')
    assert soak.recorder_received(log) == 12935
    try:
        soak.recorder_received('[INFO] [recorder]: recording to /tmp/x/soak\n')
    except ValueError as exc:
        assert 'closing line' in str(exc)
    else:
        raise AssertionError('no ValueError')


def test_run_plan_hours_rate_and_split():
    """--hours 10: 36000 s of rig time at 10 x, an hour of wall time, 30 files of 120 s."""
    assert soak.run_plan(600.0) == (600.0, 1.0, 600.0, 20.0)
    assert soak.run_plan(600.0, hours=10.0) == (36000.0, 10.0, 3600.0, 3600.0 / soak.SPLITS)
    assert soak.run_plan(600.0, hours=0.05, rate=2.0) == (180.0, 2.0, 90.0, 3.0)
    assert soak.run_plan(60.0, rate=10.0)[3] == soak.MIN_SPLIT_S
    assert soak.run_plan(60.0, max_bag_duration_s=7.5)[3] == 7.5
    for bad in ({'rate': 0.0}, {'rate': 101.0}, {'max_bag_duration_s': 0.0}):
        try:
            soak.run_plan(600.0, **bad)
        except ValueError:
            continue
        raise AssertionError(f'{bad}: no ValueError')


def test_recorder_params_trend_and_full(tmp_path):
    """trend: the packaged params file, no raw topic continuous; full: the rig streams too."""
    params_file, params = soak.recorder_params('trend', tmp_path, 'soak', 12.0, 5)
    assert params_file == paths.config_path('recorder_trend.yaml')
    assert params == {'output_dir': str(tmp_path), 'bag_name': 'soak',
                      'max_bag_duration': 12.0, 'max_files': 5}
    trend = YAML(typ='safe').load(params_file.read_text())['/**/recorder']['ros__parameters']
    assert not any(t.startswith(('rig/p', 'rig/a', 'rig/s', 'rig/*', '/rig/*'))
                   for t in trend['topics'])
    assert trend['event_topics'] == ['rig/*']
    params_file, params = soak.recorder_params('full', tmp_path, 'soak', 12.0, 5)
    assert params_file is None and '/rig/*' in params['topics']


def test_lag_report_and_achieved_rate():
    """Lag after warm-up only: median, max, share above WARN; rate from first to last block."""
    w = soak.WARMUP_S
    lags = [(0.0, 50.0), (w, 0.0), (w + 1, 0.1), (w + 2, 12.0), (w + 3, 0.2)]
    assert soak.lag_report(lags, 10.0) == {'median': pytest.approx(0.15), 'max': 12.0,
                                           'warn_fraction': 0.25}
    assert soak.lag_report([(0.0, 5.0)], 10.0)['max'] == 0.0
    assert soak.achieved_rate([(0.05, 100.0), (360.0, 136.0)]) == pytest.approx(
        (360.0 - 0.05) / 36.0)
    assert soak.achieved_rate([(0.05, 100.0)]) == 0.0


def test_command_line_of_the_ten_hour_soak():
    """`bench soak --hours 10 --rate 10`: ten hours of rig time in one hour, trend, 10 files."""
    import argparse

    parser = argparse.ArgumentParser()
    soak.add_arguments(parser)
    args = parser.parse_args(['--hours', '10', '--rate', '10'])
    assert soak.run_plan(args.duration, args.hours, args.rate, args.max_bag_duration) == \
        (36000.0, 10.0, 3600.0, 120.0)
    assert args.record == 'trend' and args.max_files == 10
    args = parser.parse_args(['--hours', '10'])          # 10 x by default with --hours
    assert soak.run_plan(args.duration, args.hours, args.rate)[1] == soak.HOURS_RATE == 10.0
    args = parser.parse_args([])                         # as before: 600 s at real time
    assert soak.run_plan(args.duration, args.hours, args.rate)[:2] == (600.0, 1.0)


def test_memory_flat_allows_a_bounded_buffers_step_not_a_leak():
    """A step up to the buffers' high-water mark is flat; steady growth past it is not."""
    t = np.arange(0.0, 3600.0, 5.0)
    base = 100e6
    step = np.where(t > 1800.0, 8e6, 0.0)        # an 8 MB buffer peak half-way through
    growth, slope, flat = soak.memory_report(t, base + step)
    assert growth == pytest.approx(8.0) and not flat           # over the 3 MB margin alone
    assert soak.memory_report(t, base + step, buffers_b=10e6)[2]   # within the peak
    leak = base + 5e6 * t / 3600.0 * 10          # 50 MB/h, steadily
    growth, slope, flat = soak.memory_report(t, leak, buffers_b=10e6)
    assert not flat and slope == pytest.approx(50.0, rel=0.01)


def test_location_ends_names_the_windows_of_a_file(tmp_path):
    """The window ends read back from a bag's location rows are those written."""
    from rotor_crack_monitor.io import bag as bagio
    from rotor_crack_monitor.io import contract

    channels = contract.location_channels([15, 16, 17])
    ends = [2.0, 3.0, 5.0]   # a window missing (4.0): what the soak names
    path = tmp_path / 'loc'
    with bagio.BagWriter(path) as writer:
        writer.add_stream(contract.BlockSpec(contract.LOCATION_TOPIC, channels))
        for t in ends:
            row = np.zeros((1, len(channels)))
            row[0, 0] = t
            writer.write_block(contract.LOCATION_TOPIC, row, int(t * 1e9))
    (mcap,) = sorted(path.glob('*.mcap'))
    assert soak.location_ends(mcap) == set(ends)
