# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
rosbag2 (MCAP storage, metadata version 9) writing and reading on ``rosbags`` (no rclpy).

Bags written here are rosbag2 directories (``metadata.yaml`` + one ``.mcap``) that
``rosbags``, ``mcap_ros2`` and rclpy's deserialiser all read. Block streams follow
:mod:`rotor_crack_monitor.io.contract`; run metadata (rig config, crack, seed) travels as
JSON in ``std_msgs/msg/String`` on the latched ``/rig/info`` topic, like on the live graph.
"""

import itertools
import json
import math
import pathlib

import numpy as np
from rosbags.interfaces import Qos
from rosbags.interfaces import QosDurability
from rosbags.interfaces import QosHistory
from rosbags.interfaces import QosLiveliness
from rosbags.interfaces import QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import Reader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from rotor_crack_monitor import __version__
from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model.config import MAX_CONFIG_BYTES
from rotor_crack_monitor.core.model.config import parse_yaml
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io.contract import AMB_FORCE
from rotor_crack_monitor.io.contract import amb_force_spec
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.io.contract import BlockSpec
from rotor_crack_monitor.io.contract import check_block
from rotor_crack_monitor.io.contract import decode_multiarray
from rotor_crack_monitor.io.contract import fill_multiarray
from rotor_crack_monitor.io.contract import FLOAT64_MULTIARRAY
from rotor_crack_monitor.io.contract import layout_hint
from rotor_crack_monitor.io.contract import PROBES
from rotor_crack_monitor.io.contract import probes_spec
from rotor_crack_monitor.io.contract import QOS_BLOCK_STREAM
from rotor_crack_monitor.io.contract import QOS_LATCHED
from rotor_crack_monitor.io.contract import resolve_name
from rotor_crack_monitor.io.contract import RIG_INFO_NAME
from rotor_crack_monitor.io.contract import RIG_INFO_TOPIC
from rotor_crack_monitor.io.contract import rig_namespace as contract_rig_namespace
from rotor_crack_monitor.io.contract import rig_record_blocks
from rotor_crack_monitor.io.contract import rig_streams
from rotor_crack_monitor.io.contract import SHAFT
from rotor_crack_monitor.io.contract import StreamLayout
from rotor_crack_monitor.io.contract import STRING

#: rosbag2 metadata format written (Jazzy writes 9).
BAG_VERSION = 9

_TYPESTORE = None
_CONTRACT_TYPESTORE = None

#: The message types the rig contract writes and reads (`contract_typestore`).
CONTRACT_TYPES = (FLOAT64_MULTIARRAY, 'std_msgs/msg/MultiArrayLayout',
                  'std_msgs/msg/MultiArrayDimension', STRING)


def typestore():
    """Return the (cached) rosbags type store for ROS 2 Jazzy: every type it ships."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def contract_typestore():
    """
    Return the (cached) rosbags type store of `CONTRACT_TYPES` only, as Jazzy defines them.

    What the rig streams and ``/rig/info`` are written and read with. Building it costs
    about 3 ms of CPU; `typestore` imports the type modules of every ROS 2 distribution
    rosbags knows (eloquent .. jazzy: 0.06-0.1 s), for types no contract stream uses. The
    field definitions are Jazzy's (``std_msgs``, the same from Dashing to Jazzy), so the
    serialised bytes, the message definitions written in a bag and the RIHS01 type hashes
    are those of the Jazzy store (test_bag checks them against it).
    """
    global _CONTRACT_TYPESTORE
    if _CONTRACT_TYPESTORE is None:
        from rosbags.interfaces import Nodetype
        from rosbags.typesys.store import Typestore

        name, base, seq = Nodetype.NAME, Nodetype.BASE, Nodetype.SEQUENCE
        layout, dim = CONTRACT_TYPES[1:3]
        store = Typestore()
        store.register({
            FLOAT64_MULTIARRAY: ([], [('layout', (name, layout)),
                                      ('data', (seq, ((base, ('float64', 0)), 0)))]),
            layout: ([], [('dim', (seq, ((name, dim), 0))),
                          ('data_offset', (base, ('uint32', 0)))]),
            dim: ([], [('label', (base, ('string', 0))), ('size', (base, ('uint32', 0))),
                       ('stride', (base, ('uint32', 0)))]),
            STRING: ([], [('data', (base, ('string', 0)))]),
        })
        _CONTRACT_TYPESTORE = store
    return _CONTRACT_TYPESTORE


def typestore_of(msgtype: str):
    """Return `contract_typestore` for one of `CONTRACT_TYPES`, else the Jazzy `typestore`."""
    return contract_typestore() if msgtype in CONTRACT_TYPES else typestore()


class BagError(ValueError):
    """A bag cannot be written or read; the message names the path and the cause."""


def qos_to_rosbags(qos):
    """
    Convert a contract QoS dict (see ``contract.QOS_*``) to a ``rosbags`` ``Qos``.

    Durations (deadline, lifespan, lease) are written as 0 s, i.e. the RMW default
    (infinite).
    """
    zero = QosTime(0, 0)
    try:
        return Qos(
            history=QosHistory[qos['history'].upper()],
            depth=int(qos['depth']),
            reliability=QosReliability[qos['reliability'].upper()],
            durability=QosDurability[qos['durability'].upper()],
            deadline=zero,
            lifespan=zero,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=zero,
            avoid_ros_namespace_conventions=False,
        )
    except KeyError as exc:
        raise ValueError(f'bad QoS description {qos!r}: {exc}') from None


def seconds_to_ns(t):
    """
    Convert a rig time in s to an integer log time in ns (rounded to nearest).

    :raises ValueError: for negative or non-finite times (bag log times are unsigned).
    """
    if not math.isfinite(t) or t < 0:
        raise ValueError(f'cannot use rig time {t!r} s as a bag log time (need finite, >= 0)')
    return int(round(t * 1e9))


class _McapStorage:
    """
    rosbags' MCAP storage-writer interface on the ``mcap`` library's writer.

    rosbags' own MCAP writer stores 0 as every chunk CRC ("none"), so a damaged chunk reads
    back silently; ``mcap.writer.Writer`` computes the CRC-32 of every chunk (and of the
    summary). rosbags still writes ``metadata.yaml`` and hands the serialised metadata to
    :meth:`close`, which stores it as the ``rosbag2`` metadata record rosbag2 writes.
    """

    def __init__(self, path, compression, *, chunk_bytes=None):
        """Create ``path/<name>.mcap`` (path: the bag directory rosbags just made)."""
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        from rosbags.rosbag2.enums import CompressionMode

        if compression == CompressionMode.FILE:
            raise BagError(f'{path}: file compression is not supported')
        self.path = path / f'{path.name}.mcap'
        self._file = self.path.open('xb')
        self._mcap = McapWriter(
            self._file, chunk_size=int(chunk_bytes or 2**20), enable_crcs=True,
            compression=(CompressionType.ZSTD if compression == CompressionMode.STORAGE
                         else CompressionType.NONE))
        self._mcap.start(profile='ros2', library=f'rotor_crack_monitor-{__version__}')
        self._schemas = {}
        self._channels = {}

    def add_msgtype(self, connection):
        """Register the schema (message definition) of a connection's type."""
        from rosbags.interfaces import MessageDefinitionFormat

        msgdef = connection.msgdef
        encoding = 'ros2msg' if msgdef.format == MessageDefinitionFormat.MSG else 'ros2idl'
        self._schemas[connection.msgtype] = self._mcap.register_schema(
            connection.msgtype, encoding, msgdef.data.encode())

    def add_connection(self, connection, offered_qos_profiles):
        """Register a connection as an MCAP channel with its offered QoS profiles."""
        self._channels[connection.id] = self._mcap.register_channel(
            connection.topic, connection.ext.serialization_format,
            self._schemas[connection.msgtype],
            {'offered_qos_profiles': offered_qos_profiles})

    def write(self, connection, timestamp, data):
        """Write one serialised message with log (and publish) time ``timestamp`` [ns]."""
        self._mcap.add_message(self._channels[connection.id], int(timestamp), bytes(data),
                               int(timestamp))

    def flush(self):
        """Write the pending chunk (with its CRC and message index) and flush the file."""
        self._mcap.flush()

    def close(self, version, metadata):
        """Write the rosbag2 metadata record, the summary and the footer; close the file."""
        del version
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': metadata})
        self._mcap.finish()
        self._file.close()

    def abort(self):
        """Close the file without summary and footer (what was flushed stays readable)."""
        self._file.close()


class _Rosbag2Writer(Writer):
    """rosbags' rosbag2 writer with the MCAP storage on the ``mcap`` library (chunk CRCs)."""

    def __init__(self, path, *, chunk_bytes=None, **kwargs):
        """As ``rosbags.rosbag2.Writer``; ``chunk_bytes``: chunk size [B] (None: 1 MiB)."""
        super().__init__(path, **kwargs)
        self.STORAGE_PLUGINS = {
            **Writer.STORAGE_PLUGINS,
            StoragePlugin.MCAP: lambda p, c: _McapStorage(p, c, chunk_bytes=chunk_bytes)}


class BagWriter:
    """
    Write a rosbag2 directory (MCAP storage, metadata version 9). Use as a context manager.

    Block streams are registered with :meth:`add_stream` and written with
    :meth:`write_block`; pre-serialised CDR of any type (for a recorder) with
    :meth:`add_raw_connection` and :meth:`write_raw`. The offered QoS profile of every
    connection is stored in the metadata and the MCAP channel.
    """

    def __init__(self, path, *, custom_data=None, chunk_bytes=None):
        """
        Prepare a writer; nothing is created until the context is entered.

        :param path: bag directory to create; must not exist.
        :param custom_data: optional ``dict[str, str]`` stored in ``metadata.yaml``.
        :param chunk_bytes: close an MCAP chunk (write it to the file, with its CRC-32) once
            it holds this many bytes [B]; None: 1 MiB. A smaller chunk bounds what a killed
            writer loses (see :meth:`flush`).
        :raises BagError: when ``path`` already exists.
        """
        self.path = pathlib.Path(path)
        self._chunk_bytes = chunk_bytes
        if self.path.exists():
            raise BagError(f'{self.path}: already exists; refusing to overwrite a bag')
        self._custom = {'rotor_crack_monitor.version': __version__}
        self._custom.update(custom_data or {})
        self._writer = None
        self._connections = {}
        self._specs = {}
        self._last_t = {}
        ts = contract_typestore()
        self._msg_cls = ts.types[FLOAT64_MULTIARRAY]
        self._layout_cls = ts.types['std_msgs/msg/MultiArrayLayout']
        self._dim_cls = ts.types['std_msgs/msg/MultiArrayDimension']
        self._string_cls = ts.types[STRING]

    def __enter__(self):
        """Create the bag directory and open the MCAP file."""
        try:
            self._writer = _Rosbag2Writer(self.path, version=BAG_VERSION,
                                          storage_plugin=StoragePlugin.MCAP,
                                          chunk_bytes=self._chunk_bytes)
            for key, value in self._custom.items():
                self._writer.set_custom_data(str(key), str(value))
            self._writer.open()
        except Exception as exc:
            self._writer = None
            raise BagError(f'{self.path}: cannot create bag: {exc}') from exc
        return self

    def __exit__(self, exc_type, exc, tb):
        """Close the bag (writes metadata.yaml), or abort it when an exception is raised."""
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.__exit__(exc_type, exc, tb)
        return False

    def _require_open(self):
        if self._writer is None:
            raise BagError(f'{self.path}: bag is not open (use BagWriter as a context manager)')
        return self._writer

    def add_raw_connection(self, topic, msgtype, qos=None, *, msgdef=None, rihs01=None,
                           profiles=None):
        """
        Register a topic whose messages are written as pre-serialised CDR.

        :param topic: topic name, e.g. ``/rig/probes``.
        :param msgtype: e.g. ``std_msgs/msg/Float64MultiArray``; types outside the Jazzy
            type store need ``msgdef`` (ros2msg text) and ``rihs01`` (type hash).
        :param qos: contract QoS dict of the publisher (offered profile), or None.
        :param profiles: rosbags ``Qos`` list, instead of ``qos`` (copying a bag).
        """
        writer = self._require_open()
        if topic in self._connections:
            raise BagError(f'{self.path}: topic {topic} is already registered')
        if profiles is None:
            profiles = [qos_to_rosbags(qos)] if qos is not None else []
        kwargs = ({'msgdef': msgdef, 'rihs01': rihs01} if msgdef
                  else {'typestore': typestore_of(msgtype)})
        try:
            conn = writer.add_connection(topic, msgtype, offered_qos_profiles=profiles,
                                         **kwargs)
        except Exception as exc:
            raise BagError(f'{self.path}: cannot add {topic} ({msgtype}): {exc}') from exc
        self._connections[topic] = conn
        return conn

    def write_raw(self, topic, cdr_bytes, log_time_ns):
        """
        Write one pre-serialised CDR message (e.g. bytes from a raw subscription).

        :param log_time_ns: log time in ns (int, >= 0).
        """
        writer = self._require_open()
        try:
            conn = self._connections[topic]
        except KeyError:
            raise BagError(f'{self.path}: topic {topic} was not registered') from None
        writer.write(conn, int(log_time_ns), cdr_bytes)

    def flush(self):
        """
        Write the pending MCAP chunk and flush the file to the operating system.

        The MCAP writer keeps messages in memory until a chunk is full, and the summary and
        ``metadata.yaml`` are written only at close. After :meth:`flush`, every message
        written so far is in the ``.mcap`` file as a complete chunk (with its CRC-32) and its
        message index, so a process
        killed later loses at most what it wrote since (and :func:`reindex` rebuilds
        ``metadata.yaml``). A killed process does not lose data the OS already has; a power
        cut may (no fsync: it would stall the recorder on slow disks).
        """
        self._require_open().storage.flush()

    def add_stream(self, spec, qos=None):
        """
        Register a block stream (Float64MultiArray) for :meth:`write_block`.

        :param spec: :class:`~rotor_crack_monitor.io.contract.BlockSpec`.
        :param qos: offered QoS dict; defaults to ``contract.QOS_BLOCK_STREAM``.
        """
        if not isinstance(spec, BlockSpec):
            raise TypeError(f'spec must be a BlockSpec, got {type(spec).__name__}')
        self.add_raw_connection(spec.topic, FLOAT64_MULTIARRAY,
                                QOS_BLOCK_STREAM if qos is None else qos)
        self._specs[spec.topic] = spec

    def serialize_block(self, spec, block):
        """Return the CDR bytes of ``block`` as a Float64MultiArray following ``spec``."""
        msg = self._msg_cls(layout=self._layout_cls(dim=[], data_offset=0),
                            data=np.empty(0))
        fill_multiarray(msg, block, spec.channels, self._dim_cls, as_ndarray=True)
        return bytes(contract_typestore().serialize_cdr(msg, FLOAT64_MULTIARRAY))

    def write_block(self, topic, block, log_time_ns=None):
        """
        Validate and write one block of a registered stream.

        :param topic: a topic registered with :meth:`add_stream`.
        :param block: array (n_samples, n_channels), column 0 rig time in s.
        :param log_time_ns: log time in ns; default: the block's last sample time in ns.
        :raises ValueError: when the block breaks the contract (shape, non-finite, time
            going backwards within or across blocks).
        """
        try:
            spec = self._specs[topic]
        except KeyError:
            raise BagError(f'{self.path}: {topic} was not registered with add_stream') from None
        arr = np.ascontiguousarray(block, dtype=np.float64)
        check_block(arr, spec, previous_t=self._last_t.get(topic))
        if log_time_ns is None:
            log_time_ns = seconds_to_ns(float(arr[-1, 0]))
        self.write_raw(topic, self.serialize_block(spec, arr), log_time_ns)
        self._last_t[topic] = float(arr[-1, 0])

    def write_info(self, info, log_time_ns=0, qos=None):
        """
        Write run metadata as JSON on ``/rig/info`` (``std_msgs/msg/String``, latched QoS).

        :param info: JSON-serialisable dict (rig config, crack element/depth, seed, ...),
            written as strict JSON (`core.jsonsafe`: numpy as plain numbers, non-finite
            numbers as null).
        """
        if RIG_INFO_TOPIC not in self._connections:
            self.add_raw_connection(RIG_INFO_TOPIC, STRING, QOS_LATCHED if qos is None else qos)
        text = jsonsafe.dumps(info, sort_keys=True)
        raw = contract_typestore().serialize_cdr(self._string_cls(data=text), STRING)
        self.write_raw(RIG_INFO_TOPIC, bytes(raw), log_time_ns)


def _open_reader(path):
    """Open a rosbags Reader on a rosbag2 directory, mapping failures to BagError."""
    path = pathlib.Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if not path.is_dir():
        raise BagError(f'{path}: not a rosbag2 directory (expected metadata.yaml + .mcap)')
    meta = path / 'metadata.yaml'
    if meta.is_file() and meta.stat().st_size > MAX_CONFIG_BYTES:   # a few kB when real
        raise BagError(f'{path}: metadata.yaml has {meta.stat().st_size} bytes, more than a '
                       f'configuration file may have ({MAX_CONFIG_BYTES}); refused unread')
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:
        hint = ''
        if any(path.glob('*.mcap')):
            hint = (f' (if the recording was interrupted: rotor-crack-monitor reindex {path}'
                    ' recovers what the .mcap holds)')
        raise BagError(f'{path}: cannot open bag: {exc}{hint}') from exc
    return reader


def bag_topics(path):
    """
    Return ``{topic: msgtype}`` of a bag.

    :raises BagError: when the bag cannot be opened.
    """
    reader = _open_reader(path)
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def read_raw(path, topics=None):
    """
    Yield every message of a bag as raw CDR, in log-time order.

    :param path: rosbag2 directory.
    :param topics: optional iterable of topic names to keep.
    :return: generator of ``(topic, msgtype, log_time_ns, bytes)``.
    :raises BagError: unreadable, corrupt or truncated bag, or a requested topic missing.
    """
    path = pathlib.Path(path)
    reader = _open_reader(path)
    try:
        conns = reader.connections
        if topics is not None:
            wanted = set(topics)
            present = {c.topic for c in conns}
            if missing := sorted(wanted - present):
                raise BagError(
                    f'{path}: topic(s) {", ".join(missing)} not in bag '
                    f'(has {", ".join(sorted(present)) or "no topics"})')
            conns = [c for c in conns if c.topic in wanted]
        if not conns:
            return
        for conn, log_time, raw in reader.messages(connections=conns):
            yield conn.topic, conn.msgtype, log_time, bytes(raw)
    except BagError:
        raise
    except Exception as exc:
        damaged = _chunk_damage(path)
        if damaged:
            raise BagError(f'{path}: corrupt bag: {"; ".join(damaged)}: the messages of that '
                           f'time range cannot be trusted (rotor-crack-monitor reindex {path} '
                           'keeps the other chunks)') from exc
        raise BagError(f'{path}: corrupt or truncated bag: {type(exc).__name__}: {exc}') \
            from exc
    finally:
        try:
            reader.close()
        except Exception:  # noqa: S110 - closing a broken reader must not mask the error
            pass


def read_blocks(path, topics=None, *, require_time=True):
    """
    Yield the blocks of every Float64MultiArray topic of a bag, in log-time order.

    :param path: rosbag2 directory.
    :param topics: optional iterable of topic names (all must exist and be block streams).
    :param require_time: require column 0 to be ``t[s]``.
    :return: generator of ``(topic, log_time_ns, block, channels)``; ``block`` is a
        read-only float64 view (n_samples, n_channels).
    :raises BagError: as :func:`read_raw`, plus blocks that break the contract.
    """
    path = pathlib.Path(path)
    ts = contract_typestore()   # only Float64MultiArray blocks are decoded
    if topics is None:
        selected = None
    else:
        selected = list(topics)
    for topic, msgtype, log_time, raw in read_raw(path, selected):
        if msgtype != FLOAT64_MULTIARRAY:
            if selected is not None:
                raise BagError(f'{path}: {topic} is {msgtype}, not {FLOAT64_MULTIARRAY}')
            continue
        try:
            msg = ts.deserialize_cdr(raw, msgtype)
            block, channels = decode_multiarray(msg, require_time=require_time)
        except BlockDecodeError as exc:
            raise BagError(f'{path}: {topic} at log time {log_time} ns: {exc}') from exc
        except Exception as exc:
            raise BagError(f'{path}: {topic} at log time {log_time} ns: cannot decode '
                           f'CDR: {type(exc).__name__}: {exc}') from exc
        yield topic, log_time, block, channels


def write_rig_record(path, record, block_size, info=None):
    """
    Write a rig record as a bag of ``block_size``-sample blocks on the three rig topics.

    ``/rig/amb_force`` has a [Fx, Fy] pair per exciter of the record
    (`contract.amb_force_spec`; ``t[s],fx[N],fy[N]`` for one).

    Each block's log time is its last sample's rig time in ns (a replay publishes a block
    when its last sample has "happened"). ``info`` (run metadata) goes to ``/rig/info`` with
    the first sample's time as log time.

    :param path: bag directory to create (must not exist).
    :param record: :class:`rotor_crack_monitor.core.records.RigRecord`.
    :param block_size: samples per block (the last block may be shorter).
    :param info: optional JSON-serialisable dict of run metadata (rig config, crack, seed).
    """
    return write_rig_records(path, [record], block_size, info)


def write_rig_records(path, records, block_size, info=None):
    """
    Write consecutive rig records as one bag, each as it comes (`write_rig_record`'s form).

    The records (an iterable, e.g. a generator simulating one part at a time) are written
    and released one by one, so memory holds one of them however long the bag. Every record
    but the last should have a multiple of ``block_size`` samples: each is cut into blocks
    of its own. On a failure the bag is aborted (`BagWriter`); the caller removes it.

    :return: ``(samples written, last sample time [s])``.
    """
    block_size = int(block_size)
    if block_size < 1:
        raise ValueError(f'block_size must be >= 1, got {block_size}')
    records = iter(records)
    first = next(records, None)
    if first is None or len(first) < 1:
        raise ValueError('cannot write an empty RigRecord')
    specs = (probes_spec(first.n_probe_pairs), amb_force_spec(first.n_force_pairs), SHAFT)
    written, last_t = 0, None
    with BagWriter(path) as bag:
        for spec in specs:
            bag.add_stream(spec)
        if info:
            bag.write_info(info, seconds_to_ns(float(first.t_s[0])))
        for record in itertools.chain([first], records):
            streams = rig_record_blocks(record)
            n = streams[PROBES.topic].shape[0]
            for start in range(0, n, block_size):
                for spec in specs:
                    bag.write_block(spec.topic, streams[spec.topic][start:start + block_size])
            if n:
                written, last_t = written + n, float(record.t_s[-1])
    return written, last_t


def info_force_pairs(info) -> int:
    """
    Return the force pairs of the rig described in run metadata (``/rig/info``), 1 if none.

    max(1, number of ``rig.exciters``); a rig of the first form (``amb``) or none: 1.
    """
    rig = info.get('rig') if isinstance(info, dict) else None
    exciters = rig.get('exciters') if isinstance(rig, dict) else None
    return max(1, len(exciters)) if isinstance(exciters, list) else 1


def info_probe_pairs(info) -> int:
    """
    Return the probe pairs of the rig described in run metadata (``/rig/info``), 3 if none.

    The number of ``rig.probes`` (>= 1); no rig or no probe list: the paper rig's three.
    """
    rig = info.get('rig') if isinstance(info, dict) else None
    probes = rig.get('probes') if isinstance(rig, dict) else None
    return len(probes) if isinstance(probes, list) and probes else 3


def read_rig_record(path, rig=None):
    """
    Read the rig streams of a bag into one ``RigRecord`` (see :func:`read_rig_info`).

    :param path: rosbag2 directory holding ``/rig/probes``, ``/rig/amb_force`` and
        ``/rig/shaft`` (and optionally ``/rig/info``).
    :param rig: the rig config whose exciters and probe pairs fix the force and probe
        channels (`contract.amb_force_spec`, `contract.probes_spec`); a number: the force
        pairs of a rig with three probe pairs; None: the rig of the bag's ``/rig/info``
        (`info_force_pairs`, `info_probe_pairs`), one force and three probe pairs without one.
    :return: :class:`rotor_crack_monitor.core.records.RigRecord`, blocks concatenated in
        time order, over the time span all three streams cover (a live recording may begin or
        end with whole blocks that only some streams hold).
    :raises BagError: missing topics, empty streams, channels that differ from the
        contract, non-finite samples, or time bases that do not line up sample for sample.
    """
    path = pathlib.Path(path)
    if rig is None:
        try:
            info = read_rig_info(path)
            rig = StreamLayout(info_probe_pairs(info), info_force_pairs(info))
        except BagError:   # unreadable metadata: the streams are still the record
            rig = StreamLayout()
    probes, force, shaft = rig_streams(rig).values()
    specs = (probes, force, shaft)
    namespace = rig_namespace(path)
    in_bag = {resolve_name(spec.name, namespace): spec.topic for spec in specs}
    blocks = {spec.topic: [] for spec in specs}
    for topic, _log_time, block, channels in read_blocks(path, list(in_bag)):
        spec = next(s for s in specs if s.topic == in_bag[topic])
        if tuple(channels) != spec.channels:
            raise BagError(f'{path}: {topic} has channels {spec.label!r} expected, got '
                           f'{",".join(c.label for c in channels)!r}'
                           f'{layout_hint(channels, spec)}')
        blocks[spec.topic].append(block)
    data = {}
    for spec in specs:
        parts = blocks[spec.topic]
        if not parts:
            raise BagError(f'{path}: {spec.topic} has no messages')
        # Order by first sample time (log times may be receive times in a live recording).
        parts.sort(key=lambda b: b[0, 0])
        arr = np.concatenate(parts, axis=0)
        finite = np.isfinite(arr)
        if not finite.all():
            row, col = np.argwhere(~finite)[0]
            raise BagError(f'{path}: {spec.topic} has a non-finite value '
                           f'({float(arr[row, col])}) in channel {spec.channels[col].label} '
                           f'at t = {float(arr[row, 0])!r} s')
        if (np.diff(arr[:, 0]) <= 0).any():
            bad = int(np.argmax(np.diff(arr[:, 0]) <= 0)) + 1
            raise BagError(f'{path}: {spec.topic} sample times not increasing at sample '
                           f'{bad} (t = {arr[bad, 0]!r} s): overlapping or duplicate blocks')
        data[spec.topic] = arr
    # A live recording may start or end with whole blocks of one stream that the others lack
    # (a recorder started after the rig, or killed mid-block-set): keep the samples common to
    # all three, but only when that cuts at block boundaries of every stream (anything else
    # is a misalignment, reported below).
    lo = max(arr[0, 0] for arr in data.values())
    hi = min(arr[-1, 0] for arr in data.values())
    cuts_whole_blocks = all(any(b[0, 0] == lo for b in blocks[k])
                            and any(b[-1, 0] == hi for b in blocks[k]) for k in data)
    if lo <= hi and cuts_whole_blocks:
        data = {k: arr[(arr[:, 0] >= lo) & (arr[:, 0] <= hi)] for k, arr in data.items()}
    t = data[PROBES.topic][:, 0]
    for spec in (force, SHAFT):
        other = data[spec.topic][:, 0]
        if other.shape != t.shape or not np.array_equal(other, t):
            raise BagError(
                f'{path}: {spec.topic} ({other.size} samples, t {other[0]!r}..{other[-1]!r} s) '
                f'is not aligned with {PROBES.topic} ({t.size} samples, '
                f't {t[0]!r}..{t[-1]!r} s)')
    return RigRecord(
        t_s=t.copy(),
        probes_m=np.ascontiguousarray(data[PROBES.topic][:, 1:]),
        amb_force_n=np.ascontiguousarray(data[AMB_FORCE.topic][:, 1:]),
        shaft_angle_rad=np.ascontiguousarray(data[SHAFT.topic][:, 1]),
        shaft_speed_rad_s=np.ascontiguousarray(data[SHAFT.topic][:, 2]),
    )


def rig_namespace(path) -> str:
    """
    Return the namespace the rig streams of a bag were recorded under (``/`` or ``/a``).

    A bag recorded by a recorder in ``/compressor_a`` holds ``/compressor_a/rig/probes``; a
    bag without any probe stream, or with the root one, gives ``/`` (the missing topic is then
    reported by the reader that needs it).

    :raises BagError: unreadable bag, or probe streams of several namespaces.
    """
    topics = bag_topics(path)
    if PROBES.topic in topics:
        return '/'
    try:
        return contract_rig_namespace(topics)
    except ValueError as exc:
        if any(t.endswith(PROBES.topic) for t in topics):
            raise BagError(f'{path}: {exc}') from None
        return '/'


def read_rig_info(path):
    """
    Return the run metadata stored on ``/rig/info`` (the last message), or ``{}``.

    :param path: rosbag2 directory.
    :return: dict decoded from the JSON string.
    :raises BagError: unreadable bag, or a ``/rig/info`` message that is not a JSON object.
    """
    path = pathlib.Path(path)
    info = {}
    topic = resolve_name(RIG_INFO_NAME, rig_namespace(path))
    if topic not in bag_topics(path):
        return info
    for _topic, msgtype, _log_time, raw in read_raw(path, [topic]):
        try:
            info = json.loads(typestore_of(msgtype).deserialize_cdr(raw, msgtype).data)
        except Exception as exc:
            raise BagError(f'{path}: {topic} is not valid JSON: {exc}') from exc
        if not isinstance(info, dict):
            raise BagError(f'{path}: {topic} holds {type(info).__name__}, not an object')
    return info


def _ns_as_s(ns):
    """Format an integer time in ns as seconds, exactly (``59000000`` -> ``'0.059'``)."""
    return f'{ns // 10**9}.{ns % 10**9:09d}'.rstrip('0').rstrip('.')


def _describe_chunk(mcap_path, index, offset, chunk):
    """Name a chunk of an MCAP file: number, byte offset and the log times it holds."""
    return (f'{mcap_path.name}: chunk {index} at byte {offset} (log time '
            f'{_ns_as_s(chunk.message_start_time)}..{_ns_as_s(chunk.message_end_time)} s)')


def _scan_mcap(mcap_path, on_records=None):
    """
    Read an MCAP file record by record (no summary needed), checking every chunk's CRC-32.

    :param on_records: called with each readable top-level record and with every record of
        each chunk whose CRC matches (or that has none).
    :return: ``(damaged, problem)``: damaged chunks (list of str naming the chunk, its byte
        offset and log-time range); ``problem`` is '' for a complete file, else where and why
        reading stopped (a damaged record structure ends the readable part).
    """
    from mcap.records import Chunk
    from mcap.records import Footer
    from mcap.stream_reader import breakup_chunk
    from mcap.stream_reader import CRCValidationError
    from mcap.stream_reader import StreamReader

    damaged, problem, complete = [], '', False
    size = mcap_path.stat().st_size
    with open(mcap_path, 'rb') as fh:
        reader = StreamReader(fh, emit_chunks=True, record_size_limit=max(size, 1))
        n_chunks, offset = 0, 8  # after the magic
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    n_chunks += 1
                    try:
                        records = breakup_chunk(record, validate_crc=True)
                    except CRCValidationError as exc:
                        damaged.append(f'{_describe_chunk(mcap_path, n_chunks, offset, record)}'
                                       f' fails its CRC check (CRC-32 recorded '
                                       f'{exc.expected:#010x}, computed {exc.actual:#010x})')
                        records = []
                    except Exception as exc:  # noqa: B902 - undecodable content: damaged too
                        damaged.append(f'{_describe_chunk(mcap_path, n_chunks, offset, record)}'
                                       f' cannot be decoded ({type(exc).__name__}: {exc})')
                        records = []
                    if on_records is not None:
                        for inner in records:
                            on_records(inner)
                elif on_records is not None:
                    on_records(record)
                if isinstance(record, Footer):
                    complete = True
                offset = fh.tell()
        except Exception as exc:  # noqa: B902 - any damage ends the readable part
            problem = (f'{mcap_path.name}: readable up to byte {fh.tell()} of {size} '
                       f'({type(exc).__name__}: {str(exc) or "end of file"})')
    if not complete and not problem:
        problem = f'{mcap_path.name}: no MCAP footer'
    return damaged, problem


def _chunk_damage(path):
    """Return the damaged chunks of every ``.mcap`` of a bag directory (list of str)."""
    damaged = []
    for mcap_path in sorted(pathlib.Path(path).glob('*.mcap')):
        try:
            damaged += _scan_mcap(mcap_path)[0]
        except OSError:
            pass
    return damaged


def _recover_mcap(mcap_path):
    """
    Read what an MCAP file holds, up to the first damaged record (no summary needed).

    Chunks whose CRC-32 does not match are dropped (named in ``problems``); the other
    chunks' messages are kept.

    :return: ``(schemas {id: name}, channels {id: (topic, schema_id, metadata)}, messages
        [(channel_id, log_time_ns, bytes)], problems)``; ``problems`` (list of str) is empty
        for a complete, undamaged file, else names each damaged chunk and where and why
        reading stopped.
    """
    from mcap.records import Channel
    from mcap.records import Message
    from mcap.records import Schema

    schemas, channels, messages = {}, {}, []

    def keep(record):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, record.schema_id, record.metadata)
        elif isinstance(record, Message):
            messages.append((record.channel_id, record.log_time, bytes(record.data)))

    damaged, problem = _scan_mcap(mcap_path, keep)
    problems = [f'{d}: dropped (its messages are lost; the other chunks are kept)'
                for d in damaged]
    return schemas, channels, messages, problems + ([problem] if problem else [])


def reindex(path):
    """
    Make an interrupted or damaged recording readable again; keep the original files.

    A recorder killed before closing its bag leaves a ``.mcap`` without summary and footer and
    no ``metadata.yaml`` (rosbags writes both at close). This reads every complete chunk of
    the ``.mcap`` files in ``path`` (the MCAP records are self-describing: schemas, channels
    and messages precede any index), writes them as a new ``.mcap`` with ``metadata.yaml``,
    and keeps the originals as ``*.orig``. A chunk whose CRC-32 does not match (a damaged
    file) is dropped and named in ``problems`` (number, byte offset, log-time range); every
    other chunk's messages are kept. A bag that reads without error is left alone.

    :param path: rosbag2 directory.
    :return: dict: ``status`` ('readable' or 'reindexed'), ``messages`` per topic,
        ``problems`` (list of str: damage found, topics not recovered).
    :raises BagError: no such directory, no ``.mcap`` file, or nothing recoverable.
    """
    path = pathlib.Path(path)
    if not path.is_dir():
        raise BagError(f'{path}: no such bag directory')
    listed = _listed_files(path)
    unlisted = [p.name for p in path.glob('*.mcap') if listed is not None and p.name not in listed]
    if listed and unlisted and not any(path.glob('*.orig')):
        # a split bag (io.bagsplit): the finished files are listed, the one being written not
        from rotor_crack_monitor.io.bagsplit import reindex_split
        try:
            _count_messages(path)
        except BagError:
            pass
        else:
            return reindex_split(path, listed)
    try:
        if not unlisted:
            return {'status': 'readable', 'messages': _count_messages(path), 'problems': []}
    except BagError:
        pass
    sources = sorted(p for p in path.glob('*.mcap'))
    if not sources:
        raise BagError(f'{path}: no .mcap file to reindex')
    if any(path.glob('*.orig')):
        raise BagError(f'{path}: holds *.orig files of an earlier reindex; move them away first')
    problems, recovered = [], []
    for source in sources:
        schemas, channels, messages, found = _recover_mcap(source)
        problems += found
        recovered.append((schemas, channels, messages))
    if not any(messages for _s, _c, messages in recovered):
        raise BagError(f'{path}: no complete message in {", ".join(p.name for p in sources)}'
                       + (f' ({"; ".join(problems)})' if problems else ''))
    from rosbags.rosbag2.metadata import parse_qos

    tmp = path / 'reindex_tmp'
    if tmp.exists():
        raise BagError(f'{tmp}: exists (an interrupted reindex?); remove it first')
    tmp.mkdir()
    out_dir = tmp / path.name
    counts = {}
    ts = typestore()
    with BagWriter(out_dir) as out:
        for schemas, channels, messages in recovered:
            usable = {}
            for cid, (topic, schema_id, metadata) in channels.items():
                msgtype = schemas.get(schema_id, '')
                if msgtype not in ts.types:
                    problems.append(f'{topic}: type {msgtype or "unknown"!r} is not in the '
                                    'Jazzy type store; not recovered (kept in *.orig)')
                    continue
                if topic not in out._connections:
                    try:
                        profiles = parse_qos(metadata.get('offered_qos_profiles', '') or [])
                    except Exception:  # noqa: B902 - a damaged QoS string loses only the QoS
                        profiles = []
                    out.add_raw_connection(topic, msgtype, profiles=profiles)
                usable[cid] = topic
            for cid, log_time, data in sorted(messages, key=lambda m: m[1]):
                if cid in usable:
                    out.write_raw(usable[cid], data, log_time)
                    counts[usable[cid]] = counts.get(usable[cid], 0) + 1
    for source in sources:
        source.rename(source.with_name(source.name + '.orig'))
    old_meta = path / 'metadata.yaml'
    if old_meta.exists():
        old_meta.rename(path / 'metadata.yaml.orig')
    for produced in out_dir.iterdir():
        produced.rename(path / produced.name)
    out_dir.rmdir()
    tmp.rmdir()
    return {'status': 'reindexed', 'messages': counts, 'problems': problems}


def _listed_files(path):
    """Return the file names ``metadata.yaml`` lists, or None (no or unreadable metadata)."""
    try:
        meta = parse_yaml(pathlib.Path(path) / 'metadata.yaml', 'bag metadata')
        return [pathlib.PurePath(p).name
                for p in meta['rosbag2_bagfile_information']['relative_file_paths']]
    except Exception:  # noqa: B902 - any unreadable metadata: reindex rebuilds it
        return None


def _count_messages(path):
    """Return {topic: message count} of a readable bag (reads every message)."""
    counts = {}
    for topic, _msgtype, _t, _raw in read_raw(path):
        counts[topic] = counts.get(topic, 0) + 1
    return counts


def is_bag_directory(path) -> bool:
    """Return True if `path` is a rosbag2 directory (``metadata.yaml`` or a ``.mcap`` in it)."""
    path = pathlib.Path(path)
    return path.is_dir() and ((path / 'metadata.yaml').is_file()
                              or any(path.glob('*.mcap')))


def bag_parts(bags) -> list:
    """
    Return the bag directories that make one record (a list of pathlib.Path).

    A bag (one file or split), a folder of bags (its bag subdirectories, by name), or a list
    of either (in the order given).

    :raises BagError: no bag, or a bag given twice.
    """
    items = [bags] if isinstance(bags, (str, pathlib.PurePath)) else list(bags)
    parts = []
    for item in items:
        path = pathlib.Path(item)
        if not path.is_dir() or is_bag_directory(path):
            parts.append(path)   # a bag, or a path the reader will name as missing
            continue
        # a folder of bags; a directory holding none is left to the reader to name
        parts += sorted(p for p in path.iterdir() if is_bag_directory(p)) or [path]
    if not parts:
        raise BagError('no bag given')
    if len({p.resolve() for p in parts}) < len(parts):
        dup = next(p for i, p in enumerate(parts)
                   if p.resolve() in {q.resolve() for q in parts[:i]})
        raise BagError(f'{dup}: given twice in one record')
    return parts


def record_label(bags) -> str:
    """Return how messages name a record of one or several bags (``a + b`` for several)."""
    return ' + '.join(str(p) for p in bag_parts(bags))


def join_records(parts, gap_factor: float):
    """
    Return the records `parts` [(name, RigRecord)] as one, in time order of their samples.

    Refused (BagError naming both bags and the times): two records that overlap, or with a
    gap between them larger than the monitor's gap rule (``gap_factor`` sample periods,
    `core.monitor.settings.StreamSettings.gap_factor`), or of different channels.
    """
    parts = sorted(parts, key=lambda p: float(p[1].t_s[0]))
    for (name_a, a), (name_b, b) in zip(parts, parts[1:]):
        dt = a.sample_period_s if len(a) > 1 else b.sample_period_s
        a0, a1, b0, b1 = (float(x) for x in (a.t_s[0], a.t_s[-1], b.t_s[0], b.t_s[-1]))
        step = b0 - a1
        if step <= 0:
            raise BagError(f'{name_b} (t {b0:.9g}..{b1:.9g} s) overlaps {name_a} '
                           f'(t {a0:.9g}..{a1:.9g} s): not parts of one record')
        if not step <= gap_factor * dt:
            raise BagError(f'{name_b} starts {step:.6g} s after {name_a} ends (t = '
                           f'{a1:.9g} s), more than the gap rule allows ({gap_factor:g} '
                           f'sample periods of {dt:.6g} s): not one record; analyse them '
                           'separately')
        if a.probes_m.shape[1] != b.probes_m.shape[1] or \
                a.amb_force_n.shape[1] != b.amb_force_n.shape[1]:
            raise BagError(f'{name_b} has other channels than {name_a}: not one record')
    records = [r for _name, r in parts]
    if len(records) == 1:
        return records[0]
    return RigRecord(*(np.concatenate([getattr(r, f) for r in records]) for f in (
        't_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s')))


def read_rig_records(bags, rig=None, gap_factor: float = 1.5):
    """
    Read one record from a bag, a split bag, a folder of bags or a list (`bag_parts`).

    Each bag is read with `read_rig_record`, the records joined by `join_records`.
    """
    return join_records([(str(p), read_rig_record(p, rig)) for p in bag_parts(bags)],
                        gap_factor)


def read_records_info(bags):
    """
    Return the run metadata of a record of one or several bags (`read_rig_info` of each).

    The first bag's that describes its rig (``rig`` key), after checking that every bag
    that does describes the same rig.

    :raises BagError: the bags were recorded on different rigs.
    """
    parts = bag_parts(bags)
    infos = [read_rig_info(p) for p in parts]
    described = [(part, info) for part, info in zip(parts, infos) if info.get('rig') is not None]
    for part, info in described[1:]:
        if info['rig'] != described[0][1]['rig']:
            raise BagError(f'{part}: recorded on another rig than {described[0][0]} (their '
                           '/rig/info rig descriptions differ): not one record')
    return described[0][1] if described else infos[0]
