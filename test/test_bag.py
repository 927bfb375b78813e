# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Bag I/O: round trips through rosbags, mcap, mcap_ros2 and rclpy; error handling."""

import json

from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
import numpy as np
import pytest
import yaml

from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.bag import BagError


def _rig_record(n=1000, dt=1e-4, seed=1):
    rng = np.random.default_rng(seed)
    t = 3.0 + np.arange(n) * dt
    return RigRecord(t_s=t, probes_m=rng.standard_normal((n, 6)) * 1e-5,
                     amb_force_n=rng.standard_normal((n, 2)),
                     shaft_angle_rad=100.0 * (t - 3.0), shaft_speed_rad_s=np.full(n, 100.0))


def _blocks(spec, n_blocks=5, n=100, seed=2):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_blocks):
        block = rng.standard_normal((n, spec.n_channels))
        block[:, 0] = (k * n + np.arange(n)) * 1e-4
        out.append(block)
    return out


@pytest.fixture
def probes_bag(tmp_path):
    path = tmp_path / 'probes'
    blocks = _blocks(contract.PROBES)
    with bag.BagWriter(path) as writer:
        writer.add_stream(contract.PROBES)
        for block in blocks:
            writer.write_block(contract.PROBES.topic, block)
    return path, blocks


def test_block_round_trip_is_byte_exact(probes_bag):
    path, blocks = probes_bag
    got = list(bag.read_blocks(path))
    assert [g[0] for g in got] == [contract.PROBES.topic] * len(blocks)
    for (_topic, log_time, block, channels), ref in zip(got, blocks):
        assert block.tobytes() == ref.tobytes()
        assert channels == list(contract.PROBES.channels)
        assert log_time == bag.seconds_to_ns(ref[-1, 0])  # log time = last sample's t


def test_mcap_file_structure(probes_bag):
    path, blocks = probes_bag
    (mcap_file,) = path.glob('*.mcap')
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        n = sum(1 for _ in reader.iter_messages())
    assert header.profile == 'ros2'
    assert n == len(blocks)
    (schema,) = summary.schemas.values()
    assert schema.name == contract.FLOAT64_MULTIARRAY
    assert schema.encoding == 'ros2msg'
    (channel,) = summary.channels.values()
    assert channel.topic == contract.PROBES.topic
    assert channel.message_encoding == 'cdr'
    qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
    assert qos[0]['reliability'] == 'reliable' and qos[0]['depth'] == 50


def test_metadata_yaml(probes_bag):
    path, blocks = probes_bag
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == len(blocks)
    assert meta['custom_data']['rotor_crack_monitor.version']
    (topic,) = meta['topics_with_message_count']
    assert topic['topic_metadata']['offered_qos_profiles'][0]['durability'] == 'volatile'
    assert topic['topic_metadata']['type_description_hash'].startswith('RIHS01_')


def test_mcap_ros2_reader_decodes_identically(probes_bag):
    path, blocks = probes_bag
    (mcap_file,) = path.glob('*.mcap')
    got = list(read_ros2_messages(str(mcap_file)))
    assert len(got) == len(blocks)
    for m, ref in zip(got, blocks):
        block, channels = contract.decode_multiarray(m.ros_msg)
        assert m.channel.topic == contract.PROBES.topic
        assert block.tobytes() == ref.tobytes()
        assert m.log_time_ns == bag.seconds_to_ns(ref[-1, 0])


def test_rclpy_deserialises_bag_bytes_identically(probes_bag):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    path, blocks = probes_bag
    raws = list(bag.read_raw(path))
    assert len(raws) == len(blocks)
    for (_topic, msgtype, _t, raw), ref in zip(raws, blocks):
        assert msgtype == 'std_msgs/msg/Float64MultiArray'
        msg = deserialize_message(raw, Float64MultiArray)
        block, _ = contract.decode_multiarray(msg)
        assert block.tobytes() == ref.tobytes()


def test_rclpy_serialised_bytes_written_raw_read_back(tmp_path):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray
    from std_msgs.msg import MultiArrayDimension

    blocks = _blocks(contract.AMB_FORCE, n_blocks=3, n=50)
    path = tmp_path / 'raw'
    with bag.BagWriter(path) as writer:
        writer.add_raw_connection(contract.AMB_FORCE.topic, contract.FLOAT64_MULTIARRAY,
                                  contract.QOS_BLOCK_STREAM)
        for k, block in enumerate(blocks):
            msg = contract.fill_multiarray(Float64MultiArray(), block,
                                           contract.AMB_FORCE.channels, MultiArrayDimension)
            writer.write_raw(contract.AMB_FORCE.topic, serialize_message(msg), 1000 + k)
    got = list(bag.read_blocks(path))
    assert [g[1] for g in got] == [1000, 1001, 1002]
    for (_, _, block, _), ref in zip(got, blocks):
        assert block.tobytes() == ref.tobytes()


def test_rig_record_round_trip_with_info(tmp_path):
    record = _rig_record(n=1234)
    info = {'crack': {'element': 7, 'depth_ratio': 0.3}, 'seed': 42, 'rig': {'n_elements': 31}}
    path = tmp_path / 'rig'
    bag.write_rig_record(path, record, block_size=100, info=info)
    topics = bag.bag_topics(path)
    assert topics == {
        '/rig/probes': contract.FLOAT64_MULTIARRAY,
        '/rig/amb_force': contract.FLOAT64_MULTIARRAY,
        '/rig/shaft': contract.FLOAT64_MULTIARRAY,
        '/rig/info': 'std_msgs/msg/String',
    }
    back = bag.read_rig_record(path)
    for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
        assert getattr(back, name).tobytes() == getattr(record, name).tobytes(), name
    assert bag.read_rig_info(path) == info
    sizes = [b.shape[0] for topic, _, b, _ in bag.read_blocks(path, ['/rig/shaft'])]
    assert sizes == [100] * 12 + [34]
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    by_topic = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert by_topic['/rig/info']['topic_metadata']['offered_qos_profiles'][0]['durability'] \
        == 'transient_local'
    (m,) = [m for m in read_ros2_messages(str(next(path.glob('*.mcap'))))
            if m.channel.topic == '/rig/info']
    assert json.loads(m.ros_msg.data) == info


def test_info_is_optional(tmp_path):
    path = tmp_path / 'noinfo'
    bag.write_rig_record(path, _rig_record(n=10), block_size=4)
    assert bag.read_rig_info(path) == {}


def test_refuses_to_overwrite(probes_bag, tmp_path):
    path, _ = probes_bag
    with pytest.raises(BagError, match='refusing to overwrite'):
        bag.BagWriter(path)
    with pytest.raises(BagError, match='refusing to overwrite'):
        bag.write_rig_record(path, _rig_record(n=10), block_size=5)
    other = tmp_path / 'somefile'
    other.write_text('x')
    with pytest.raises(BagError, match='already exists'):
        bag.BagWriter(other)


def test_truncated_bag_gives_bag_error(tmp_path):
    path = tmp_path / 'trunc'
    bag.write_rig_record(path, _rig_record(n=5000), block_size=100)
    (mcap_file,) = path.glob('*.mcap')
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match=str(path)):
        bag.read_rig_record(path)
    with pytest.raises(BagError):
        list(bag.read_raw(path))


def test_garbage_and_missing_bags_give_bag_error(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        bag.read_rig_record(tmp_path / 'nope')
    path = tmp_path / 'garbage'
    bag.write_rig_record(path, _rig_record(n=10), block_size=5)
    (mcap_file,) = path.glob('*.mcap')
    mcap_file.write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 100)
    with pytest.raises(BagError):
        bag.read_rig_record(path)
    (path / 'metadata.yaml').write_text('{{{ not yaml')
    with pytest.raises(BagError, match='cannot open bag'):
        bag.read_rig_record(path)
    with pytest.raises(BagError, match='not a rosbag2 directory'):
        list(bag.read_blocks(mcap_file))


def test_missing_topic(tmp_path, probes_bag):
    path, _ = probes_bag
    with pytest.raises(BagError, match='/rig/amb_force, /rig/shaft not in bag'):
        bag.read_rig_record(path)
    with pytest.raises(BagError, match='/nope not in bag'):
        list(bag.read_blocks(path, ['/nope']))


def test_empty_stream(tmp_path):
    path = tmp_path / 'empty'
    with bag.BagWriter(path) as writer:
        for spec in contract.RIG_STREAMS.values():
            writer.add_stream(spec)
    with pytest.raises(BagError, match='/rig/probes has no messages'):
        bag.read_rig_record(path)


def test_misaligned_streams(tmp_path):
    record = _rig_record(n=200)
    path = tmp_path / 'misaligned'
    with bag.BagWriter(path) as writer:
        for spec in contract.RIG_STREAMS.values():
            writer.add_stream(spec)
        streams = contract.rig_record_blocks(record)
        for topic, block in streams.items():
            if topic == '/rig/shaft':
                block = block[:150]  # a lost block
            writer.write_block(topic, block)
    with pytest.raises(BagError, match='/rig/shaft .150 samples.* not aligned'):
        bag.read_rig_record(path)


def test_write_block_validates(tmp_path):
    with bag.BagWriter(tmp_path / 'v') as writer:
        writer.add_stream(contract.SHAFT)
        block = _blocks(contract.SHAFT, n_blocks=1)[0]
        writer.write_block('/rig/shaft', block)
        with pytest.raises(ValueError, match='before the previous block'):
            writer.write_block('/rig/shaft', block)
        bad = block.copy()
        bad[0, 1] = np.inf
        with pytest.raises(ValueError, match='non-finite'):
            writer.write_block('/rig/shaft', bad + 1.0)
        with pytest.raises(BagError, match='not registered'):
            writer.write_block('/rig/probes', block)
        with pytest.raises(BagError, match='already registered'):
            writer.add_stream(contract.SHAFT)
    with pytest.raises(BagError, match='not open'):
        writer.write_raw('/rig/shaft', b'', 0)


def test_channel_mismatch_is_reported(tmp_path):
    path = tmp_path / 'wrongchan'
    wrong = contract.BlockSpec('/rig/shaft', (contract.TIME, contract.Channel('angle', 'deg'),
                                              contract.Channel('speed', 'rpm')))
    record = _rig_record(n=10)
    streams = contract.rig_record_blocks(record)
    with bag.BagWriter(path) as writer:
        for spec in (contract.PROBES, contract.AMB_FORCE, wrong):
            writer.add_stream(spec)
            writer.write_block(spec.topic, streams[spec.topic])
    with pytest.raises(BagError, match='angle\\[deg\\]'):
        bag.read_rig_record(path)


def test_seconds_to_ns():
    assert bag.seconds_to_ns(1.5) == 1_500_000_000
    assert bag.seconds_to_ns(3600.0001) == 3_600_000_100_000
    for bad in (-1e-9, float('nan'), float('inf')):
        with pytest.raises(ValueError):
            bag.seconds_to_ns(bad)


def test_contract_typestore_is_the_jazzy_stores_for_its_types():
    """
    The store the rig streams are written and read with defines its types as Jazzy's does.

    Same field definitions, the same message definition text a bag stores, the same RIHS01
    hash, the same CDR bytes for one message of each type; the store of everything else
    (`typestore`) stays the whole Jazzy one.
    """
    small, jazzy = bag.contract_typestore(), bag.typestore()
    assert set(small.types) == set(bag.CONTRACT_TYPES)
    for msgtype in bag.CONTRACT_TYPES:
        assert small.fielddefs[msgtype] == jazzy.fielddefs[msgtype], msgtype
        assert small.generate_msgdef(msgtype, ros_version=2) == jazzy.generate_msgdef(
            msgtype, ros_version=2), msgtype
        assert small.hash_rihs01(msgtype) == jazzy.hash_rihs01(msgtype), msgtype
    raw = []
    for store in (small, jazzy):
        types = store.types
        dim = types['std_msgs/msg/MultiArrayDimension'](label='t[s]', size=3, stride=3)
        msg = types[contract.FLOAT64_MULTIARRAY](
            layout=types['std_msgs/msg/MultiArrayLayout'](dim=[dim], data_offset=0),
            data=np.array([1.0, -2.5, 3e-9]))
        text = types[contract.STRING](data='{"rig": "paper"}')
        raw.append((bytes(store.serialize_cdr(msg, contract.FLOAT64_MULTIARRAY)),
                    bytes(store.serialize_cdr(text, contract.STRING))))
    assert raw[0] == raw[1]
    assert bag.typestore_of(contract.STRING) is small
    assert bag.typestore_of('sensor_msgs/msg/Imu') is jazzy
    assert 'sensor_msgs/msg/Imu' in jazzy.types
