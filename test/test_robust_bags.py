# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bad bags for `analyze`, `reindex` and the `player` node: a clear error (exit 2), never a traceback.

Truncated, corrupt and empty bags, a bag without the rig streams, non-finite samples, a gap in
the samples, an interrupted recording (no metadata.yaml: `reindex` makes it readable with
every complete chunk), and a bag spliced from two speeds (`analyze` warns, naming the speed).
"""

import json
import os
import pathlib

from graph_helpers import NodeProcess
import numpy as np
import pytest

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract

HEALTHY = pathlib.Path(__file__).parent.parent / 'bags' / 'healthy_27hz'
SPEED = 2 * np.pi * 27.0


def record(duration_s=4.0, speeds_hz=(27.0,)):
    """Return a synthetic 1 kHz rig record; the speed steps through `speeds_hz` evenly."""
    n = int(round(duration_s * 1000))
    t = np.arange(n) * 1e-3
    speed = 2 * np.pi * np.repeat(speeds_hz, -(-n // len(speeds_hz)))[:n]
    angle = np.concatenate([[0.0], np.cumsum(speed[:-1]) * 1e-3])
    probes = np.column_stack([1e-5 * np.cos(angle + j) for j in range(6)])
    return RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                     shaft_angle_rad=angle, shaft_speed_rad_s=speed)


def analyze(capsys, path, *extra):
    """Run `analyze` through the CLI; return (exit code, stdout, stderr)."""
    code = cli.main(['analyze', str(path), *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


def _write_raw_blocks(path, rec, skip_block=None, poison=None):
    """Write `rec` in 50-sample blocks without validation (to make invalid bags)."""
    blocks = contract.rig_record_blocks(rec)
    with bagio.BagWriter(path) as bag:
        for spec in contract.RIG_STREAMS.values():
            bag.add_stream(spec)
        for i, start in enumerate(range(0, len(rec), 50)):
            if i == skip_block:
                continue
            for spec in contract.RIG_STREAMS.values():
                arr = blocks[spec.topic][start:start + 50].copy()
                if poison is not None and i == poison[0] and spec.topic == poison[1]:
                    arr[3, 1] = np.nan
                bag.write_raw(spec.topic, bag.serialize_block(spec, arr),
                              bagio.seconds_to_ns(arr[-1, 0]))


@pytest.fixture
def good(tmp_path):
    """Write a valid 4 s rig bag; return its path."""
    path = tmp_path / 'good'
    bagio.write_rig_record(path, record(), 50)
    return path


def test_truncated_bag(tmp_path, good, capsys):
    """A .mcap cut short: error naming the bag and the damage."""
    mcap = next(good.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:mcap.stat().st_size // 2])
    code, _out, err = analyze(capsys, good)
    assert code == 2 and err.startswith('error: ') and str(good) in err
    assert 'reindex' in err                   # and how to recover what is left


def test_corrupt_bag(tmp_path, good, capsys):
    """Garbage over the first chunk: error, no traceback."""
    mcap = next(good.glob('*.mcap'))
    raw = bytearray(mcap.read_bytes())
    raw[40:4000] = b'\xff' * 3960
    mcap.write_bytes(bytes(raw))
    code, _out, err = analyze(capsys, good)
    assert code == 2 and err.startswith('error: ') and str(good) in err


def test_empty_bags(tmp_path, capsys):
    """An empty directory, an empty .mcap, and a bag with topics but no messages."""
    empty_dir = tmp_path / 'empty_dir'
    empty_dir.mkdir()
    code, _out, err = analyze(capsys, empty_dir)
    assert code == 2 and 'cannot open bag' in err
    empty_file = tmp_path / 'empty_file'
    empty_file.mkdir()
    (empty_file / 'empty_file.mcap').write_bytes(b'')
    code, _out, err = analyze(capsys, empty_file)
    assert code == 2 and 'cannot open bag' in err
    assert cli.main(['reindex', str(empty_file)]) == 2
    assert 'no complete message' in capsys.readouterr().err
    no_messages = tmp_path / 'no_messages'
    with bagio.BagWriter(no_messages) as bag:
        for spec in contract.RIG_STREAMS.values():
            bag.add_stream(spec)
    code, _out, err = analyze(capsys, no_messages)
    assert code == 2 and '/rig/probes has no messages' in err


def test_bag_without_rig_topics(tmp_path, capsys):
    """Only /rig/info: error naming the missing rig streams."""
    path = tmp_path / 'info_only'
    with bagio.BagWriter(path) as bag:
        bag.write_info({'case': 'no streams'})
    code, _out, err = analyze(capsys, path)
    assert code == 2 and '/rig/probes' in err and 'not in bag' in err


def test_non_finite_samples_and_gaps(tmp_path, capsys):
    """A NaN sample and a missing block: errors naming the topic, channel and time."""
    nan_bag = tmp_path / 'nan'
    _write_raw_blocks(nan_bag, record(), poison=(10, contract.PROBES.topic))
    code, _out, err = analyze(capsys, nan_bag)
    assert code == 2 and 'non-finite' in err and 'y1[m]' in err and 't = 0.503' in err
    gap_bag = tmp_path / 'gap'
    _write_raw_blocks(gap_bag, record(), skip_block=20)
    code, _out, err = analyze(capsys, gap_bag)
    assert code == 2 and 'gap' in err and 't = 0.999' in err


def test_speed_change_is_flagged(tmp_path, capsys):
    """A bag spliced from 27 Hz and 35 Hz: analyze warns naming the speeds; 27 Hz does not."""
    spliced = tmp_path / 'spliced'
    bagio.write_rig_record(spliced, record(6.0, (27.0, 35.0)), 50)
    code, out, err = analyze(capsys, spliced, '--json')
    assert code == 0
    res = json.loads(out)
    # the step restarts the observers (as live), and the windows at 35 Hz are not judged
    speed = [w for w in res['warnings'] if 'not judged: shaft speed 35.000 Hz departs' in w]
    assert len(speed) == 1 and 'from the design speed 27.000 Hz' in speed[0]
    assert 'windows not judged: shaft speed' in err and 'speed step of 8 Hz' in err
    assert res['judged_windows'] < res['n_windows']
    assert all(w['element'] is None for w in res['windows'] if not w['judged'])
    code, out, err = analyze(capsys, HEALTHY, '--json')
    # at 27 Hz the only warning is that there is no learned baseline
    assert code == 0 and [w[:12] for w in json.loads(out)['warnings']] == ['no baseline:']
    assert 'shaft speed' not in err


def test_interrupted_recording_is_reindexed(tmp_path, capsys):
    """A writer killed after flushing: no metadata.yaml; reindex recovers every flushed block."""
    path = tmp_path / 'killed'
    rec = record(4.0)
    blocks = contract.rig_record_blocks(rec)
    pid = os.fork()
    if pid == 0:   # the child dies without closing the bag, as kill -9 would leave it
        try:
            bag = bagio.BagWriter(path, chunk_bytes=8192).__enter__()
            for spec in contract.RIG_STREAMS.values():
                bag.add_stream(spec)
            for start in range(0, 3000, 50):      # 60 blocks, then flushed
                for spec in contract.RIG_STREAMS.values():
                    bag.write_block(spec.topic, blocks[spec.topic][start:start + 50])
            bag.flush()
            for start in range(3000, 3100, 50):   # 2 more blocks, never flushed
                for spec in contract.RIG_STREAMS.values():
                    bag.write_block(spec.topic, blocks[spec.topic][start:start + 50])
        finally:
            os._exit(0)
    os.waitpid(pid, 0)
    assert not (path / 'metadata.yaml').exists()
    code, _out, err = analyze(capsys, path)
    assert code == 2 and f'rotor-crack-monitor reindex {path}' in err
    assert cli.main(['reindex', str(path), '--json']) == 0
    res = json.loads(capsys.readouterr().out)
    assert res['status'] == 'reindexed'
    assert res['messages'][contract.PROBES.topic] >= 60     # every flushed block
    assert (path / 'killed.mcap.orig').exists()              # the original is kept
    got = bagio.read_rig_record(path)
    n = got.t_s.size
    assert n >= 3000
    np.testing.assert_array_equal(got.probes_m, rec.probes_m[:n])
    assert cli.main(['reindex', str(path)]) == 0              # readable now: left alone
    assert 'already readable' in capsys.readouterr().out


@pytest.mark.ros
@pytest.mark.parametrize('case', ['truncated', 'no_rig_topics', 'missing'])
def test_player_rejects_bad_bags(tmp_path, good, case):
    """The player exits 2 with a message naming the problem, without a traceback."""
    if case == 'truncated':
        mcap = next(good.glob('*.mcap'))
        mcap.write_bytes(mcap.read_bytes()[:1000])
        path, words = good, ['cannot open bag', 'reindex']
    elif case == 'no_rig_topics':
        path = tmp_path / 'info_only'
        with bagio.BagWriter(path) as bag:
            bag.write_info({'case': 'no streams'})
        words = ['no rig streams', '/rig/info', 'topics']
    else:
        path, words = tmp_path / 'nowhere', ['no such bag']
    player = NodeProcess('player', {'bag': str(path)}, tmp_path)
    code = player.wait(60.0)
    log = player.log()
    player.stop()
    assert code == 2 and 'Traceback' not in log, log
    for word in words:
        assert word in log, (word, log)
