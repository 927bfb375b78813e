# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Property-based tests (hypothesis): no input makes decoding, assembly or bag reading crash or hang.

"Crash" means any exception other than the documented ones: `BlockDecodeError` from
`decode_multiarray`, `ValueError` from `check_stream_block` and `RigBlockAssembler.add`,
`BagError` from the bag readers and `reindex`. "Hang" is caught by an alarm: every example
must finish within a few seconds. Valid streams delivered in any interleaving of the three
topics (each topic in order, as reliable QoS delivers it) must assemble every sample exactly
once: nothing lost, nothing duplicated.
"""

import array
import pathlib
import shutil
import tempfile
from types import SimpleNamespace

from hang import no_hang
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pytest

from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.io.sync import RigBlockAssembler
from rotor_crack_monitor.io.sync import TOPICS

HANG_S = 10  # an example taking longer than this is a hang [s]


# -- message decoding ---------------------------------------------------------------------
labels = st.one_of(
    st.sampled_from([contract.PROBES.label, contract.SHAFT.label, contract.AMB_FORCE.label,
                     't[s]', 't[s],x[m]', 'sample', '', 't[s],t[s]', 'x[m],t[s]', 't[s]x[m]']),
    st.text(max_size=30))
sizes = st.one_of(st.integers(-3, 12), st.integers(-2**40, 2**40))
floats = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def fake_messages(draw):
    """Float64MultiArray-shaped objects with arbitrary layouts and data (no ROS type)."""
    n_dims = draw(st.integers(0, 3))
    dims = [SimpleNamespace(label=draw(st.one_of(st.just('sample'), labels)),
                            size=draw(sizes), stride=draw(sizes)) for _ in range(n_dims)]
    if n_dims == 2 and draw(st.booleans()):   # often make the layout consistent
        n, c = draw(st.integers(0, 6)), draw(st.integers(1, 4))
        dims[0].size, dims[0].stride = n, n * c
        dims[1].size, dims[1].stride = c, c
    values = draw(st.lists(floats, max_size=40))
    data = draw(st.sampled_from(['list', 'array', 'bytes', 'ndarray', 'junk']))
    if data == 'array':
        values = array.array('d', values)
    elif data == 'bytes':
        values = draw(st.binary(max_size=100))
    elif data == 'ndarray':
        values = np.asarray(values)
    elif data == 'junk':
        values = draw(st.lists(st.one_of(st.text(max_size=3), floats), max_size=5))
    offset = draw(st.one_of(st.just(0), st.integers(-5, 5)))
    return SimpleNamespace(layout=SimpleNamespace(dim=dims, data_offset=offset), data=values)


@settings(max_examples=400, deadline=None)
@given(fake_messages())
def test_decode_multiarray_only_raises_block_decode_error(msg):
    """Any message decodes to a consistent (n, c) block or raises BlockDecodeError."""
    with no_hang(HANG_S):
        try:
            block, channels = contract.decode_multiarray(msg)
        except BlockDecodeError:
            return
    assert block.ndim == 2 and block.shape[1] == len(channels) and block.shape[0] >= 1


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 5), st.integers(0, 9), st.lists(floats, min_size=0, max_size=60),
       st.sampled_from(list(contract.RIG_STREAMS.values())), st.booleans())
def test_check_stream_block_only_raises_value_error(n, c, values, spec, right_layout):
    """Arbitrary arrays against a rig stream: accepted only when valid, else ValueError."""
    c = spec.n_channels if right_layout else c
    arr = np.resize(np.asarray(values or [0.0]), n * c).reshape(n, c)
    channels = spec.channels if right_layout else contract.parse_channel_label('t[s],x[m]')
    with no_hang(HANG_S):
        try:
            contract.check_stream_block(arr, channels, spec, 1e-3)
        except ValueError:
            return
    assert np.isfinite(arr).all() and arr.shape == (n, spec.n_channels)
    assert np.allclose(np.diff(arr[:, 0]), 1e-3, rtol=1e-3, atol=0)


# -- block assembly -----------------------------------------------------------------------
def _stream_blocks(n_blocks, block, t0=0.0, dt=1e-3):
    """Blocks {topic: [(n, c), ...]} of a valid rig stream with distinct values."""
    out = {t: [] for t in TOPICS}
    for b in range(n_blocks):
        t = t0 + (np.arange(block) + b * block) * dt
        for topic in TOPICS:
            c = contract.RIG_STREAMS[topic].n_channels
            out[topic].append(np.column_stack([t] + [t * (j + 1) + b for j in range(c - 1)]))
    return out


@settings(max_examples=150, deadline=None)
@given(st.integers(1, 20), st.integers(1, 8), st.data())
def test_any_interleaving_assembles_every_sample_once(n_blocks, block, data):
    """Topics in any relative order (each in order): every sample once, in time order."""
    streams = _stream_blocks(n_blocks, block)
    order = data.draw(st.permutations([t for t in TOPICS for _ in range(n_blocks)]))
    asm = RigBlockAssembler()
    nxt = dict.fromkeys(TOPICS, 0)
    records = []
    with no_hang(HANG_S):
        for topic in order:
            records += asm.add(topic, streams[topic][nxt[topic]])
            nxt[topic] += 1
    t = np.concatenate([r.t_s for r in records])
    np.testing.assert_array_equal(t, np.concatenate([b[:, 0] for b in streams[TOPICS[0]]]))
    assert asm.dropped == 0 and asm.n_pending == 0


@st.composite
def block_events(draw):
    """Draw an arbitrary (topic, block): any shape, times, NaN, duplicates."""
    topic = draw(st.sampled_from(TOPICS + ('/rig/other',)))
    n = draw(st.integers(0, 6))
    c = draw(st.sampled_from([contract.RIG_STREAMS.get(topic, contract.PROBES).n_channels,
                              draw(st.integers(0, 8))]))
    t0 = draw(st.one_of(st.integers(0, 30).map(lambda k: k * 0.004), floats))
    t = t0 + np.arange(n) * 1e-3
    vals = draw(st.lists(floats, min_size=1, max_size=8))
    arr = np.column_stack([t] + [np.resize(vals, n)] * max(c - 1, 0)) if c else np.empty((n, 0))
    if draw(st.booleans()):
        arr = arr.reshape(-1)   # wrong rank
    return topic, arr


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(block_events(), max_size=60), st.integers(1, 5))
def test_assembler_never_crashes_and_stays_bounded(events, max_pending):
    """Any sequence: ValueError or records in strictly increasing time; bounded memory."""
    asm = RigBlockAssembler(max_pending=max_pending)
    last = -np.inf
    with no_hang(HANG_S):
        for topic, block in events:
            try:
                records = asm.add(topic, block)
            except ValueError:
                continue
            for r in records:
                assert isinstance(r, RigRecord)
                assert r.t_s[0] > last and (np.diff(r.t_s) > 0).all() or r.t_s.size == 1
                assert r.probes_m.shape == (r.t_s.size, 6) and r.amb_force_n.shape[1] == 2
                last = r.t_s[-1]
            assert asm.n_pending <= max_pending + 1


# -- bag reading --------------------------------------------------------------------------
@pytest.fixture(scope='module')
def good_bag(tmp_path_factory):
    """Write a small valid rig bag (several MCAP chunks); return it and its record."""
    path = tmp_path_factory.mktemp('prop') / 'good'
    n = 600
    t = np.arange(n) * 1e-3
    rng = np.random.default_rng(3)
    record = RigRecord(t_s=t, probes_m=rng.normal(size=(n, 6)) * 1e-5,
                       amb_force_n=rng.normal(size=(n, 2)), shaft_angle_rad=170 * t,
                       shaft_speed_rad_s=np.full(n, 170.0))
    with bagio.BagWriter(path, chunk_bytes=4096) as bag:
        for spec in (contract.PROBES, contract.AMB_FORCE, contract.SHAFT):
            bag.add_stream(spec)
        bag.write_info({'case': 'property'})
        blocks = contract.rig_record_blocks(record)
        for start in range(0, n, 50):
            for topic in TOPICS:
                bag.write_block(topic, blocks[topic][start:start + 50])
    return path, record


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.data())
def test_damaged_bags_read_or_raise_bag_error(good_bag, data):
    """Truncated, overwritten or emptied .mcap/metadata: BagError or a valid record."""
    src, record = good_bag
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / 'bag'
        shutil.copytree(src, path)
        mcap = path / 'bag.mcap'
        (path / 'good.mcap').rename(mcap)
        meta = path / 'metadata.yaml'
        meta.write_text(meta.read_text().replace('good.mcap', 'bag.mcap'))
        raw = bytearray(mcap.read_bytes())
        kind = data.draw(st.sampled_from(['truncate', 'overwrite', 'empty', 'no_metadata',
                                          'metadata_garbage']))
        if kind == 'truncate':
            raw = raw[:data.draw(st.integers(0, len(raw) - 1))]
        elif kind == 'overwrite':
            at = data.draw(st.integers(0, len(raw) - 1))
            junk = data.draw(st.binary(min_size=1, max_size=64))
            raw[at:at + len(junk)] = junk
        elif kind == 'empty':
            raw = bytearray()
        elif kind == 'no_metadata':
            meta.unlink()
        else:
            meta.write_text(data.draw(st.text(max_size=200)))
        mcap.write_bytes(bytes(raw))
        with no_hang(HANG_S):
            try:
                got = bagio.read_rig_record(path)
            except bagio.BagError:
                got = None
            # rosbags writes MCAP chunks without CRC: an overwritten payload byte can pass
            # undetected (docs/robustness.md), so only the other kinds must keep the data exact
            exact = kind != 'overwrite'
            if got is not None and exact:
                n = got.t_s.size
                np.testing.assert_array_equal(got.t_s, record.t_s[:n])
                np.testing.assert_array_equal(got.probes_m, record.probes_m[:n])
            try:
                res = bagio.reindex(path)
            except bagio.BagError:
                return
            assert res['status'] in ('readable', 'reindexed')
            try:   # after reindex the bag opens; what it holds is a prefix of the original
                rec = bagio.read_rig_record(path)
            except bagio.BagError:
                assert kind == 'overwrite' or not (path / 'metadata.yaml').exists() \
                    or res['messages'].get(contract.SHAFT.topic, 0) == 0
                return
        if not exact:
            return
        n = rec.t_s.size
        np.testing.assert_array_equal(rec.t_s, record.t_s[:n])
        np.testing.assert_array_equal(rec.probes_m, record.probes_m[:n])
