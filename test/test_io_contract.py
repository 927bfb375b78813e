# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The block topic contract: labels, layout, encoding and decoding, validation."""

import array
from types import SimpleNamespace

from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pytest

from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.io.contract import Channel


def _dim(label, size, stride):
    return SimpleNamespace(label=label, size=size, stride=stride)


def _msg(dims, data, offset=0):
    return SimpleNamespace(layout=SimpleNamespace(dim=list(dims), data_offset=offset), data=data)


def _block(n, c, seed=0):
    rng = np.random.default_rng(seed)
    block = rng.standard_normal((n, c))
    block[:, 0] = np.arange(n) * 1e-4 + 12.5
    return block


def test_rig_specs_are_the_documented_contract():
    assert contract.PROBES.topic == '/rig/probes'
    assert contract.PROBES.label == 't[s],y1[m],y2[m],y3[m],y4[m],y5[m],y6[m]'
    assert contract.AMB_FORCE.label == 't[s],fx[N],fy[N]'
    assert contract.SHAFT.label == 't[s],angle[rad],speed[rad/s]'
    assert set(contract.RIG_STREAMS) == {'/rig/probes', '/rig/amb_force', '/rig/shaft'}
    for spec in contract.RIG_STREAMS.values():
        assert spec.channels[0] == contract.TIME
        assert contract.parse_channel_label(spec.label) == list(spec.channels)


_names = st.from_regex(r'[A-Za-z_][A-Za-z0-9_]{0,8}', fullmatch=True)
_units = st.from_regex(r'[A-Za-z0-9_/^.*+-]{1,8}', fullmatch=True)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(_names, _units), min_size=1, max_size=12,
                unique_by=lambda nu: nu[0]))
def test_label_round_trip(pairs):
    channels = [Channel(n, u) for n, u in pairs]
    label = contract.format_channel_label(channels)
    assert contract.parse_channel_label(label) == channels


@pytest.mark.parametrize('label', [
    '', 'y1', 'y1[]', '[m]', 'y1[m],', ',y1[m]', 'y1[m],,y2[m]', ' y1[m]', 'y1[m] ',
    'y1 [m]', 'y1[m],y1[m]', '1y[m]', 'y1[m]]', 'y1[[m]', 'y1[m m]', 'y1[m,s]', 'y-1[m]',
    None, 3,
])
def test_malformed_labels_are_rejected(label):
    with pytest.raises(ValueError):
        contract.parse_channel_label(label)


def test_channel_and_spec_validation():
    with pytest.raises(ValueError):
        Channel('y 1', 'm')
    with pytest.raises(ValueError):
        Channel('y1', '')
    with pytest.raises(ValueError, match='column 0'):
        contract.BlockSpec('/x', (Channel('y', 'm'),))
    with pytest.raises(ValueError, match='duplicate'):
        contract.BlockSpec('/x', (contract.TIME, Channel('y', 'm'), Channel('y', 'N')))


def test_block_to_fields_layout():
    block = _block(5, 3)
    dims, data = contract.block_to_fields(block, contract.AMB_FORCE.channels)
    assert dims == (('sample', 5, 15), ('t[s],fx[N],fy[N]', 3, 3))
    assert isinstance(data, array.array) and data.typecode == 'd'
    assert np.frombuffer(data).tobytes() == block.tobytes()


def test_fill_and_decode_round_trip_is_bit_exact():
    block = _block(100, 7)
    block[3, 2] = -0.0
    block[4, 3] = 5e-324  # subnormal
    msg = _msg([], None, offset=7)
    contract.fill_multiarray(msg, block, contract.PROBES.channels, _dim)
    assert msg.layout.data_offset == 0
    out, channels = contract.decode_multiarray(msg)
    assert channels == list(contract.PROBES.channels)
    assert out.shape == (100, 7)
    assert out.tobytes() == block.tobytes()


def test_decoded_rig_streams_carry_the_specs_own_channels():
    """The live check compares a block's channels with its spec's by identity first."""
    for spec in contract.RIG_STREAMS.values():
        msg = _msg([], None)
        contract.fill_multiarray(msg, _block(3, spec.n_channels), spec.channels, _dim)
        block, channels = contract.decode_multiarray(msg)
        assert all(a is b for a, b in zip(channels, spec.channels, strict=True))
        contract.check_stream_block(block, channels, spec)   # a good block passes
    other = (contract.TIME,) + tuple(Channel(f'z{i}', 'm') for i in range(1, 7))
    with pytest.raises(ValueError, match='channels'):   # same count, other names
        contract.check_stream_block(_block(3, 7), other, contract.PROBES)


def test_decode_is_zero_copy_for_array_data():
    msg = _msg([], None)
    contract.fill_multiarray(msg, _block(4, 3), contract.SHAFT.channels, _dim)
    out, _ = contract.decode_multiarray(msg)
    msg.data[0] = 42.0
    assert out[0, 0] == 42.0  # a view of msg.data, not a copy


@pytest.mark.parametrize('data', [
    lambda b: b.reshape(-1).copy(),
    lambda b: b.tobytes(),
    lambda b: b.reshape(-1).tolist(),
    lambda b: memoryview(b.tobytes()),
])
def test_decode_accepts_all_data_containers(data):
    block = _block(6, 3)
    dims, _ = contract.block_to_fields(block, contract.SHAFT.channels)
    out, _ = contract.decode_multiarray(_msg([_dim(*d) for d in dims], data(block)))
    assert out.tobytes() == block.tobytes()


_FXY = 't[s],fx[N],fy[N]'


def _good_dims(n=4, c=3, label=_FXY):
    return [_dim('sample', n, n * c), _dim(label, c, c)]


@pytest.mark.parametrize('dims, data, offset, match', [
    (_good_dims()[:1], np.zeros(12), 0, '2 layout dims'),
    (_good_dims() + [_dim('x', 1, 1)], np.zeros(12), 0, '2 layout dims'),
    ([_dim('samples', 4, 12), _dim(_FXY, 3, 3)], np.zeros(12), 0, 'dim\\[0\\].label'),
    ([_dim('sample', 4, 13), _dim(_FXY, 3, 3)], np.zeros(12), 0, 'dim\\[0\\].stride'),
    ([_dim('sample', 4, 12), _dim(_FXY, 3, 4)], np.zeros(12), 0, 'dim\\[1\\].stride'),
    (_good_dims(), np.zeros(11), 0, 'len\\(data\\)'),
    (_good_dims(), np.zeros(13), 0, 'len\\(data\\)'),
    (_good_dims(), np.zeros(12), 1, 'data_offset'),
    (_good_dims(label='t[s],fx[N]'), np.zeros(12), 0, 'lists 2 channels'),
    (_good_dims(label='t[s],fx[N],fy'), np.zeros(12), 0, 'dim\\[1\\].label'),
    (_good_dims(label='x[s],fx[N],fy[N]'), np.zeros(12), 0, 'column 0'),
    ([_dim('sample', 0, 0), _dim('t[s],fx[N],fy[N]', 3, 3)], np.zeros(0), 0, 'empty'),
    (_good_dims(), b'\0' * 95, 0, 'float64-sized'),
    (_good_dims(), array.array('f', [0.0] * 12), 0, 'typecode'),
    (_good_dims(), ['a'] * 12, 0, 'float64 sequence'),
])
def test_decode_rejects_bad_layouts(dims, data, offset, match):
    with pytest.raises(BlockDecodeError, match=match):
        contract.decode_multiarray(_msg(dims, data, offset))


def test_decode_rejects_non_messages():
    with pytest.raises(BlockDecodeError, match='Float64MultiArray'):
        contract.decode_multiarray(object())


def test_encode_rejects_wrong_shapes():
    with pytest.raises(ValueError, match='columns'):
        contract.block_to_fields(np.zeros((3, 4)), contract.AMB_FORCE.channels)
    with pytest.raises(ValueError, match='2-D'):
        contract.block_to_fields(np.zeros(3), contract.AMB_FORCE.channels)
    with pytest.raises(ValueError, match='no samples'):
        contract.block_to_fields(np.zeros((0, 3)), contract.AMB_FORCE.channels)


def test_check_block():
    good = _block(10, 3)
    contract.check_block(good, contract.SHAFT)
    contract.check_block(good, contract.SHAFT, previous_t=good[0, 0])
    with pytest.raises(ValueError, match='before the previous block'):
        contract.check_block(good, contract.SHAFT, previous_t=good[0, 0] + 1e-9)
    bad = good.copy()
    bad[4, 2] = np.nan
    with pytest.raises(ValueError, match='non-finite value nan at sample 4, channel speed'):
        contract.check_block(bad, contract.SHAFT)
    bad = good.copy()
    bad[6, 0] = bad[5, 0] - 1e-6
    with pytest.raises(ValueError, match='backwards at sample 6'):
        contract.check_block(bad, contract.SHAFT)
    with pytest.raises(ValueError, match='shape'):
        contract.check_block(good[:, :2], contract.SHAFT)
    repeated = good.copy()
    repeated[1, 0] = repeated[0, 0]
    contract.check_block(repeated, contract.SHAFT)  # non-decreasing is allowed


def test_qos_descriptions_are_plain_data():
    for qos in (contract.QOS_BLOCK_STREAM, contract.QOS_BLOCK_SUBSCRIBER,
                contract.QOS_BLOCK_SUBSCRIBER_ANY, contract.QOS_LATCHED):
        assert set(qos) == {'reliability', 'history', 'depth', 'durability'}
        assert isinstance(qos['depth'], int) and qos['depth'] >= 1
    assert contract.QOS_BLOCK_STREAM['reliability'] == 'reliable'
    assert contract.QOS_LATCHED['durability'] == 'transient_local'
