# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bag integrity: every MCAP chunk carries a CRC-32, and a damaged chunk is found and named.

A byte flipped inside one chunk of a written bag: `read_rig_record`, `read_raw` (the player's
reader) and ``analyze`` fail with an error naming the chunk, its byte offset and its log-time
range; ``reindex`` drops that chunk, says so, and keeps every other chunk's messages.
"""

import json

from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import Message
from mcap.stream_reader import breakup_chunk
from mcap.stream_reader import StreamReader
import numpy as np
import pytest

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract


def _record(duration_s=4.0):
    n = int(round(duration_s * 1000))
    t = np.arange(n) * 1e-3
    angle = 2 * np.pi * 27.0 * t
    probes = np.column_stack([1e-5 * np.cos(angle + j) for j in range(6)])
    return RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                     shaft_angle_rad=angle, shaft_speed_rad_s=np.full(n, 2 * np.pi * 27.0))


def _chunks(mcap_path):
    """Return [(offset, Chunk, [(topic, log_time, data)])] of an undamaged MCAP file."""
    out, topics = [], {}
    with open(mcap_path, 'rb') as fh:
        offset = 8
        for record in StreamReader(fh, emit_chunks=True).records:
            if isinstance(record, Chunk):
                inner = breakup_chunk(record, validate_crc=True)
                topics.update({r.id: r.topic for r in inner if isinstance(r, Channel)})
                out.append((offset, record, [(r.channel_id, r.log_time, bytes(r.data))
                                             for r in inner if isinstance(r, Message)]))
            offset = fh.tell()
    return [(o, c, [(topics[cid], t, d) for cid, t, d in msgs]) for o, c, msgs in out]


@pytest.fixture
def chunked(tmp_path):
    """Write a 4 s rig bag in 8 KiB chunks; return (path, its .mcap, chunks)."""
    path = tmp_path / 'chunked'
    blocks = contract.rig_record_blocks(_record())
    with bagio.BagWriter(path, chunk_bytes=8192) as bag:
        for spec in contract.RIG_STREAMS.values():
            bag.add_stream(spec)
        bag.write_info({'source': 'test_bag_integrity'})
        for start in range(0, 4000, 50):
            for spec in contract.RIG_STREAMS.values():
                bag.write_block(spec.topic, blocks[spec.topic][start:start + 50])
    mcap = next(path.glob('*.mcap'))
    return path, mcap, _chunks(mcap)


def _flip(mcap, offset, chunk):
    """Flip one byte in the middle of the records of the chunk starting at `offset`."""
    raw = bytearray(mcap.read_bytes())
    # chunk record: opcode, length (8), start, end, size (8 each), crc (4), compression, data
    data_start = offset + 9 + 28 + 4 + len(chunk.compression) + 8
    pos = data_start + len(chunk.data) // 2
    raw[pos] ^= 0x01
    mcap.write_bytes(bytes(raw))


def test_written_chunks_carry_crcs(chunked):
    """Every chunk of a bag written by BagWriter (recorder, simulate, reindex) has a CRC-32."""
    _path, _mcap, chunks = chunked
    assert len(chunks) > 5
    assert all(chunk.uncompressed_crc != 0 for _o, chunk, _m in chunks)


def test_flipped_byte_is_detected_on_read(chunked, capsys):
    """read_rig_record, read_raw and analyze: an error naming the chunk, offset and times."""
    path, mcap, chunks = chunked
    offset, chunk, _msgs = chunks[3]
    _flip(mcap, offset, chunk)
    t0, t1 = chunk.message_start_time, chunk.message_end_time
    assert t0 % 1_000_000 == 0 and t1 % 1_000_000 == 0      # whole ms of rig time
    words = ['chunk 4', f'at byte {offset}', f'log time {t0 / 1e9:g}..{t1 / 1e9:g} s', 'CRC',
             'reindex']
    with pytest.raises(bagio.BagError) as exc:
        bagio.read_rig_record(path)
    for word in words:
        assert word in str(exc.value), (word, str(exc.value))
    with pytest.raises(bagio.BagError, match='chunk 4'):
        list(bagio.read_raw(path))               # what the player reads
    assert cli.main(['analyze', str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and 'chunk 4' in err and 'Traceback' not in err


def test_reindex_drops_the_corrupt_chunk_and_keeps_the_others(chunked, capsys):
    """Reindex names the dropped chunk; every other chunk's messages are kept, unchanged."""
    path, mcap, chunks = chunked
    offset, chunk, _msgs = chunks[3]
    _flip(mcap, offset, chunk)
    assert cli.main(['reindex', str(path), '--json']) == 0
    res = json.loads(capsys.readouterr().out)
    assert res['status'] == 'reindexed'
    dropped = [p for p in res['problems'] if 'dropped' in p]
    assert len(dropped) == 1 and 'chunk 4' in dropped[0] and f'at byte {offset}' in dropped[0]
    expected = sorted(m for i, (_o, _c, msgs) in enumerate(chunks) if i != 3 for m in msgs)
    got = sorted((topic, t, raw) for topic, _type, t, raw in bagio.read_raw(path))
    assert got == expected
    counts = {}
    for topic, _t, _raw in expected:
        counts[topic] = counts.get(topic, 0) + 1
    assert res['messages'] == counts
    assert cli.main(['reindex', str(path)]) == 0
    assert 'already readable' in capsys.readouterr().out
