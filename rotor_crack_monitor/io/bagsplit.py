# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Recording for months: a rosbag2 directory split into several MCAP files, with retention.

`SplitBagWriter` writes what ``ros2 bag record --max-bag-size B --max-bag-duration S``
writes: one rosbag2 directory ``<name>/`` whose ``metadata.yaml`` lists the files
``<name>_0.mcap``, ``<name>_1.mcap``, ... (rosbag2's ``SequentialWriter::format_storage_uri``
naming, the index counting every file ever opened). rosbags' own `Writer` writes one file
only, so the files are written here with the ``mcap`` library (chunk CRC-32s, as
`io.bag.BagWriter`) and the metadata is composed with rosbags' QoS dump, in the form
rosbags' Writer writes (version 9), which rosbags' `Reader` reads across files.

rosbag2's rules, kept:

- size: before a message is written, the file is closed and the next opened when the file
  already holds ``max_bag_size`` bytes or more (``storage->get_bagfile_size() >=
  max_bagfile_size``); a file therefore ends at most one MCAP chunk, one message and its
  summary above the limit. The chunk size is min(`io.bag` default, ``max_bag_size`` / 8), so
  that overshoot is bounded by the limit;
- duration: the file is closed when the message's log time is more than
  ``max_bag_duration_s`` after the file's first message (rosbag2: ``(t - file start) >
  max_duration``), so each file spans at most that much log time;
- the message that triggers the split goes into the new file.

Beyond rosbag2 (which writes ``metadata.yaml`` only at close):

- ``metadata.yaml`` is rewritten (a temporary file, then an atomic rename) every time a file is
  finished, listing the finished files only: at any time the directory is a readable bag of
  every finished file, and a crash loses at most the file being written (``reindex`` recovers
  its flushed chunks too: `io.bag.reindex`);
- latched (transient-local) topics, ``/rig/info``: their last message is written again at the
  start of every new file, so every file names the rig it was recorded on and retention never
  deletes the rig description;
- retention: ``max_total_bytes`` and/or ``max_files`` bound what the directory keeps; the
  oldest finished files are taken out of ``metadata.yaml`` first and deleted after, never the
  file being written;
- a full disk: the MCAP bytes go to the file as they are finished and, from a refused write
  on, wait in memory (`_Spool`), so a write that fails (ENOSPC, EFBIG) leaves the file a
  valid prefix of the MCAP stream, a finished file is never touched again, and the bytes not
  written wait in memory (at most ``max_pending_bytes``; messages beyond are dropped and
  counted) until a later `flush` succeeds. `status` says which.
"""

import collections
from dataclasses import dataclass
from dataclasses import field
import errno
import io
import os
import pathlib

from rotor_crack_monitor import __version__
from rotor_crack_monitor.io.bag import BAG_VERSION
from rotor_crack_monitor.io.bag import BagError
from rotor_crack_monitor.io.bag import qos_to_rosbags
from rotor_crack_monitor.io.bag import typestore

#: Smallest ``max_bag_size`` [B]: rosbag2's minimum split size (86016 B, its sqlite3 plugin's).
MIN_BAG_SIZE = 86016
#: Default chunk size [B] of a split file (the recorder's, `nodes.recorder.CHUNK_BYTES`).
DEFAULT_CHUNK_BYTES = 64 * 1024


@dataclass(frozen=True)
class SplitPolicy:
    """
    When to split and what to keep; 0 switches a rule off (rosbag2's convention).

    ``max_bag_size`` [B], ``max_bag_duration_s`` [s], ``max_total_bytes`` [B] (every file of
    the bag together), ``max_files`` [-] (including the file being written),
    ``max_pending_bytes`` [B] (memory for bytes the disk refused).
    """

    max_bag_size: int = 0
    max_bag_duration_s: float = 0.0
    max_total_bytes: int = 0
    max_files: int = 0
    max_pending_bytes: int = 64 * 2**20

    def __post_init__(self):
        """Check the values; a ValueError names the field, the value and the rule."""
        if self.max_bag_size != 0 and self.max_bag_size < MIN_BAG_SIZE:
            raise ValueError(f'max_bag_size {self.max_bag_size} B: must be 0 (no split) or at '
                             f"least {MIN_BAG_SIZE} B (rosbag2's minimum)")
        if not self.max_bag_duration_s >= 0.0 or self.max_bag_duration_s == float('inf'):
            raise ValueError(f'max_bag_duration_s {self.max_bag_duration_s!r} s: must be 0 (no '
                             'split) or a finite number of seconds > 0')
        for name in ('max_total_bytes', 'max_files', 'max_pending_bytes'):
            if getattr(self, name) < 0:
                raise ValueError(f'{name} {getattr(self, name)}: must be >= 0')
        if self.max_total_bytes and self.max_total_bytes < 2 * max(self.max_bag_size, 1):
            raise ValueError(f'max_total_bytes {self.max_total_bytes} B: must be 0 (keep every '
                             f'file) or at least 2 x max_bag_size ({2 * self.max_bag_size} B), '
                             'the file being written and one finished file; with no '
                             'max_bag_size nothing could ever be deleted')
        if self.max_files == 1:
            raise ValueError('max_files 1: must be 0 (keep every file) or >= 2 (the file '
                             'being written is never deleted)')
        splitting = self.max_bag_size or self.max_bag_duration_s
        if (self.max_total_bytes or self.max_files) and not splitting:
            raise ValueError('a retention budget (max_total_bytes, max_files) needs splitting '
                             '(max_bag_size or max_bag_duration_s): one file is never deleted')

    @property
    def chunk_bytes(self) -> int:
        """Return the MCAP chunk size [B] for this policy (module docstring)."""
        if self.max_bag_size:
            return min(DEFAULT_CHUNK_BYTES, self.max_bag_size // 8)
        return DEFAULT_CHUNK_BYTES


class _Spool:
    """
    The MCAP writer's output stream: bytes go to the file, or wait in memory while it refuses.

    Written through as the MCAP writer hands them over (a finished chunk reaches the OS at
    once, so a killed recorder loses only the chunk being filled and what the last flush has
    not closed); once a write fails, later bytes wait in memory until `drain` succeeds. Not an
    io.RawIOBase: the MCAP writer would wrap that in a BufferedWriter. The file on disk is
    always a prefix of the stream (os.write appends what it can; a failing write appends
    nothing more), so a refused write never leaves garbage in the middle of a file and the
    stream continues exactly where the disk stopped.
    """

    def __init__(self, path):
        """Prepare `path` (created at the first `drain`, never overwritten)."""
        self.path = pathlib.Path(path)
        self._fd = None
        self._pending = collections.deque()
        self._offset = 0            # bytes of _pending[0] already on disk
        self.pending_bytes = 0      # bytes in memory, not yet on disk [B]
        self.written_bytes = 0      # bytes on disk [B]
        self._refused = False       # the last write failed: keep bytes until `drain`

    def write(self, data):
        """Append `data` to the file, or keep it while the disk refuses; return its length."""
        data = bytes(data)
        if data:
            self._pending.append(data)
            self.pending_bytes += len(data)
            if not self._refused:
                self._refused = self.drain() is not None
        return len(data)

    def tell(self):
        """Return the stream position [B]: on disk plus pending."""
        return self.written_bytes + self.pending_bytes

    def flush(self):
        """Do nothing: `drain` writes (the MCAP writer's flush must not raise)."""

    def drain(self):
        """Append the pending bytes to the file; return None, or the OSError that stopped it."""
        try:
            if self._fd is None:
                self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            while self._pending:
                head = self._pending[0]
                n = os.write(self._fd, memoryview(head)[self._offset:self._offset + 2**20])
                self._offset += n
                self.written_bytes += n
                self.pending_bytes -= n
                if self._offset == len(head):
                    self._pending.popleft()
                    self._offset = 0
        except OSError as exc:
            self._refused = True
            return exc
        self._refused = False
        return None

    def close(self):
        """Close the file descriptor (pending bytes are dropped)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


@dataclass
class _Connection:
    """One topic of the bag: name, type, type hash, QoS (dumped for the metadata)."""

    topic: str
    msgtype: str
    msgdef: str
    encoding: str
    rihs01: str
    qos_dump: list
    qos_text: str
    latched: bool


@dataclass
class FileInfo:
    """One file of a split bag: name, log-time range [ns], messages per topic, size [B]."""

    name: str
    start_ns: int = 2**63 - 1
    end_ns: int = 0
    counts: dict = field(default_factory=dict)
    size_bytes: int = 0

    @property
    def message_count(self) -> int:
        """Return the messages of the file [-]."""
        return sum(self.counts.values())


def metadata_dict(files, connections, custom_data=None) -> dict:
    """
    Return rosbag2 metadata (version 9, as rosbags' Writer writes it) of `files` (FileInfo).

    :param connections: `_Connection` per topic, in the order of the topics.
    """
    files = list(files)
    start = min((f.start_ns for f in files if f.message_count), default=0)
    end = max((f.end_ns for f in files if f.message_count), default=0)
    totals = {c.topic: sum(f.counts.get(c.topic, 0) for f in files) for c in connections}
    return {'rosbag2_bagfile_information': {
        'version': BAG_VERSION,
        'storage_identifier': 'mcap',
        'relative_file_paths': [f.name for f in files],
        'duration': {'nanoseconds': max(0, end - start)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(totals.values()),
        'topics_with_message_count': [
            {'topic_metadata': {'name': c.topic, 'type': c.msgtype,
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': c.qos_dump,
                                'type_description_hash': c.rihs01},
             'message_count': totals[c.topic]} for c in connections],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': f.name,
                   'starting_time': {'nanoseconds_since_epoch': f.start_ns if f.message_count
                                     else 0},
                   'duration': {'nanoseconds': max(0, f.end_ns - f.start_ns)},
                   'message_count': f.message_count} for f in files],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': 'rosbags',
    }}


def _yaml_text(data) -> str:
    """Return `data` as block-style YAML (as rosbags writes metadata.yaml)."""
    from ruamel.yaml import YAML

    out = io.StringIO()
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    yaml.dump(data, out)
    return out.getvalue()


def write_metadata(path, metadata: dict) -> None:
    """
    Write ``path/metadata.yaml`` atomically (a temporary file, then a rename).

    :raises OSError: when the disk refuses the temporary file; the old file is then intact.
    """
    path = pathlib.Path(path)
    tmp = path / 'metadata.yaml.tmp'
    try:
        tmp.write_text(_yaml_text(metadata), 'utf8')
        os.replace(tmp, path / 'metadata.yaml')
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def file_name(path, index: int) -> str:
    """Return rosbag2's name of file `index` of bag directory `path`: ``<name>_<index>.mcap``."""
    return f'{pathlib.Path(path).name}_{int(index)}.mcap'


class _OpenFile:
    """The file being written: its spool, MCAP writer, channel ids and FileInfo."""

    def __init__(self, path, name, chunk_bytes, connections):
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        self.info = FileInfo(name)
        self.spool = _Spool(pathlib.Path(path) / name)
        self.mcap = McapWriter(self.spool, chunk_size=int(chunk_bytes), enable_crcs=True,
                               compression=CompressionType.NONE)
        self.mcap.start(profile='ros2', library=f'rotor_crack_monitor-{__version__}')
        self._schemas = {}
        self.channels = {}
        for conn in connections:
            self.add(conn)

    def add(self, conn):
        """Register the schema (once per type) and the channel of `conn`."""
        if conn.msgtype not in self._schemas:
            self._schemas[conn.msgtype] = self.mcap.register_schema(
                conn.msgtype, conn.encoding, conn.msgdef.encode())
        self.channels[conn.topic] = self.mcap.register_channel(
            conn.topic, 'cdr', self._schemas[conn.msgtype],
            {'offered_qos_profiles': conn.qos_text})

    def write(self, topic, log_time_ns, data):
        """Add one message; count it."""
        self.mcap.add_message(self.channels[topic], log_time_ns, data, log_time_ns)
        info = self.info
        info.counts[topic] = info.counts.get(topic, 0) + 1
        info.start_ns = min(info.start_ns, log_time_ns)
        info.end_ns = max(info.end_ns, log_time_ns)


@dataclass
class WriterStatus:
    """What a `SplitBagWriter` has done: files, bytes, and the disk's refusals."""

    files_finished: int = 0          # files closed and listed in metadata.yaml [-]
    files_deleted: int = 0           # files removed by retention [-]
    messages_written: int = 0        # messages given to a file [-]
    messages_dropped: int = 0        # messages lost to a full disk (memory bound reached) [-]
    pending_bytes: int = 0           # bytes waiting in memory for the disk [B]
    disk_error: str = ''             # the last refusal of the disk, '' once it writes again
    disk_errors: int = 0             # flushes refused by the disk [-]


class SplitBagWriter:
    """
    Write a split rosbag2 directory (module docstring). Use as a context manager.

    Same interface as `io.bag.BagWriter` for raw messages: `add_raw_connection`,
    `write_raw`, `flush`; plus `status` and the finished `files`.
    """

    def __init__(self, path, policy: SplitPolicy = None, *, custom_data=None,
                 chunk_bytes=None):
        """
        Prepare a writer for bag directory `path` (must not exist); nothing is created yet.

        :param chunk_bytes: MCAP chunk size [B]; None: `SplitPolicy.chunk_bytes`.
        """
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: already exists; refusing to overwrite a bag')
        self.policy = policy or SplitPolicy()
        self._chunk_bytes = int(chunk_bytes or self.policy.chunk_bytes)
        self._custom = {'rotor_crack_monitor.version': __version__, **(custom_data or {})}
        self._connections = {}
        self._latched_last = {}       # topic: (log time, bytes) of the last latched message
        self.files = []               # finished FileInfo, oldest first (on disk, listed)
        self._closing = []            # finished _OpenFile whose bytes are not all on disk
        self._current = None
        self._next_index = 0
        self._metadata_due = False
        self.status = WriterStatus()

    # -- context -------------------------------------------------------------------------
    def __enter__(self):
        """Create the bag directory and the first file (once: entering again is a no-op)."""
        if self._current is not None:
            return self
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            raise BagError(f'{self.path}: already exists; refusing to overwrite a bag') from None
        except OSError as exc:
            raise BagError(f'{self.path}: cannot create bag: {exc}') from exc
        self._open_next()
        return self

    def __exit__(self, exc_type, exc, tb):
        """Finish the last file and write metadata.yaml (also after an exception)."""
        self.close()
        return False

    def close(self):
        """Finish the file being written, write what is pending, write metadata.yaml."""
        if self._current is None:
            return
        self._finish_current()
        self._drain()
        for open_file in self._closing:     # the disk refused: keep what it holds
            open_file.spool.close()
        self._closing = []

    # -- connections and messages ---------------------------------------------------------
    def add_raw_connection(self, topic, msgtype, qos=None, *, latched=False):
        """
        Register a topic of pre-serialised CDR messages (a Jazzy type).

        :param qos: contract QoS dict of the publisher (`io.contract.QOS_*`), or None.
        :param latched: repeat its last message at the start of every file (module docstring).
        """
        from rosbags.rosbag2.metadata import dump_qos_v9

        if topic in self._connections:
            raise BagError(f'{self.path}: topic {topic} is already registered')
        ts = typestore()
        try:
            msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
            rihs01 = ts.hash_rihs01(msgtype)
        except Exception as exc:
            raise BagError(f'{self.path}: cannot add {topic} ({msgtype}): {exc}') from exc
        profiles = [qos_to_rosbags(qos)] if qos is not None else []
        dumped = dump_qos_v9(profiles)
        conn = _Connection(topic, msgtype, msgdef,
                           'ros2idl' if msgdef.startswith('=' * 80 + '\nIDL: ') else 'ros2msg',
                           rihs01, dumped, _yaml_text(dumped).strip(), bool(latched))
        self._connections[topic] = conn
        self._current.add(conn)
        return conn

    def write_raw(self, topic, cdr_bytes, log_time_ns):
        """
        Write one pre-serialised message with log time `log_time_ns` [ns]; split first if due.

        While the disk refuses and ``max_pending_bytes`` are waiting, the message is dropped
        and counted (`status.messages_dropped`).
        """
        if self._current is None:
            raise BagError(f'{self.path}: bag is not open (use it as a context manager)')
        if topic not in self._connections:
            raise BagError(f'{self.path}: topic {topic} was not registered')
        log_time_ns = int(log_time_ns)
        data = bytes(cdr_bytes)
        if self._connections[topic].latched:
            self._latched_last[topic] = (log_time_ns, data)
        if self._pending_bytes() >= self.policy.max_pending_bytes > 0:
            self.status.messages_dropped += 1
            return
        if self._split_due(log_time_ns):
            self._finish_current()
            self._open_next(log_time_ns)
            self._drain()
        self._current.write(topic, log_time_ns, data)
        self.status.messages_written += 1

    def flush(self):
        """
        Close the pending chunk and append every pending byte to the files; apply retention.

        :return: None, or the OSError the disk raised (also in `status.disk_error`).
        """
        if self._current is None:
            return None
        self._current.mcap.flush()
        return self._drain()

    def update_custom_data(self, custom_data: dict):
        """Set keys of the metadata's ``custom_data`` (strings), written at the next split."""
        self._custom.update({str(k): str(v) for k, v in custom_data.items()})

    # -- internals -----------------------------------------------------------------------
    def _pending_bytes(self):
        return sum(f.spool.pending_bytes for f in [*self._closing, self._current] if f)

    def _split_due(self, log_time_ns):
        info, policy = self._current.info, self.policy
        if not info.message_count:
            return False
        if policy.max_bag_size and self._current.spool.tell() >= policy.max_bag_size:
            return True
        return bool(policy.max_bag_duration_s) and \
            log_time_ns - info.start_ns > policy.max_bag_duration_s * 1e9

    def _open_next(self, log_time_ns=None):
        name = file_name(self.path, self._next_index)
        self._next_index += 1
        self._current = _OpenFile(self.path, name, self._chunk_bytes,
                                  self._connections.values())
        for topic, (t_ns, data) in self._latched_last.items():
            # repeated with the new file's time, so the file's span is its own
            self._current.write(topic, t_ns if log_time_ns is None else log_time_ns, data)

    def _finish_current(self):
        current, self._current = self._current, None
        listed = [*self.files, *(f.info for f in self._closing), current.info]
        meta = metadata_dict(listed, list(self._connections.values()), self._custom)
        current.mcap.add_metadata('rosbag2', {'serialized_metadata': _yaml_text(
            meta['rosbag2_bagfile_information']).strip()})
        current.mcap.finish()
        self._closing.append(current)

    def _drain(self):
        """Write pending bytes oldest file first; list finished files; apply retention."""
        error = None
        for open_file in [*self._closing, self._current]:
            if open_file is None:
                continue
            error = open_file.spool.drain()
            if error is not None:
                break
        while self._closing and self._closing[0].spool.pending_bytes == 0 and \
                self._closing[0].spool.written_bytes:
            done = self._closing.pop(0)
            done.spool.close()
            done.info.size_bytes = done.spool.written_bytes
            self.files.append(done.info)
            self.status.files_finished += 1
            self._metadata_due = True
        if error is None and self._metadata_due:
            error = self._retain_and_list()
        status = self.status
        status.pending_bytes = self._pending_bytes()
        if error is not None:
            status.disk_errors += 1
            status.disk_error = (f'{error.filename or self.path}: {os.strerror(error.errno)} '
                                 f'({errno.errorcode.get(error.errno, error.errno)})')
        else:
            status.disk_error = ''
        return error

    def _retain_and_list(self):
        """Take the oldest finished files out of the budget; write metadata.yaml; delete."""
        doomed = []
        kept = list(self.files)
        while kept and self._over_budget(kept):
            doomed.append(kept.pop(0))
        try:
            write_metadata(self.path, metadata_dict(kept, list(self._connections.values()),
                                                    self._custom))
        except OSError as exc:
            return exc
        self._metadata_due = False
        self.files = kept
        for info in doomed:   # listed no more: a crash here leaves a file reindex lists again
            try:
                (self.path / info.name).unlink()
            except FileNotFoundError:
                pass
            self.status.files_deleted += 1
        return None

    def _over_budget(self, kept) -> bool:
        """Return True if the finished files `kept` and the file being written exceed it."""
        policy = self.policy
        current_bytes = self._current.spool.tell() if self._current else 0
        return bool((policy.max_total_bytes and sum(f.size_bytes for f in kept)
                     + current_bytes > policy.max_total_bytes)
                    or (policy.max_files and len(kept) + (self._current is not None)
                        > policy.max_files))

    def apply_retention(self):
        """Apply the retention budget now (the file being written grows between splits)."""
        if self.files and self._over_budget(self.files):
            self._metadata_due = True
            return self._drain()
        return None

    @property
    def current_file(self):
        """Return the name of the file being written ('' when closed)."""
        return self._current.info.name if self._current else ''


def _file_index(name: str) -> int:
    """Return the split index of ``<bag>_<i>.mcap`` (-1 for another name)."""
    stem = name[:-len('.mcap')] if name.endswith('.mcap') else name
    tail = stem.rsplit('_', 1)[-1]
    return int(tail) if tail.isdigit() else -1


def _file_info(mcap_path, topics) -> FileInfo:
    """Return the FileInfo of a complete MCAP file from its summary (no message read)."""
    from mcap.reader import make_reader

    with open(mcap_path, 'rb') as fh:
        summary = make_reader(fh).get_summary()
    stats = summary.statistics
    counts = {}
    for cid, n in stats.channel_message_counts.items():
        topic = summary.channels[cid].topic
        if topic in topics:
            counts[topic] = counts.get(topic, 0) + n
    return FileInfo(mcap_path.name, stats.message_start_time, stats.message_end_time, counts,
                    mcap_path.stat().st_size)


def reindex_split(path, listed) -> dict:
    """
    Make a split bag whose last file(s) were being written when the recorder died readable.

    `metadata.yaml` lists the finished files (`listed`, names); every other ``.mcap`` of the
    directory is read chunk by chunk (`io.bag._recover_mcap`: chunks failing their CRC are
    dropped and named), rewritten as a complete file of the same name (the original kept as
    ``*.orig``) and listed; the old ``metadata.yaml`` is kept as ``metadata.yaml.orig``.

    :return: as `io.bag.reindex`.
    """
    from ruamel.yaml import YAML

    from rotor_crack_monitor.core.model.config import parse_yaml
    from rotor_crack_monitor.io.bag import _recover_mcap

    path = pathlib.Path(path)
    meta = parse_yaml(path / 'metadata.yaml', 'bag metadata')
    info = meta['rosbag2_bagfile_information']
    connections = {}
    for entry in info['topics_with_message_count']:
        t = entry['topic_metadata']
        dumped = t.get('offered_qos_profiles') or []
        msgdef, _ = typestore().generate_msgdef(t['type'], ros_version=2)
        connections[t['name']] = _Connection(
            t['name'], t['type'], msgdef, 'ros2msg', t.get('type_description_hash', ''),
            dumped, _yaml_text(dumped).strip() if not isinstance(dumped, str) else dumped,
            False)
    files = [_file_info(path / name, connections) for name in listed]
    sources = sorted((p for p in path.glob('*.mcap') if p.name not in listed),
                     key=lambda p: (_file_index(p.name), p.name))
    problems = []
    for source in sources:
        schemas, channels, messages, found = _recover_mcap(source)
        problems += found
        source.rename(source.with_name(source.name + '.orig'))
        for cid, (topic, schema_id, _metadata) in channels.items():
            msgtype = schemas.get(schema_id, '')
            if topic not in connections and msgtype in typestore().types:
                qos_text = _metadata.get('offered_qos_profiles', '') or ''
                dumped = YAML(typ='safe').load(qos_text) if qos_text else []
                msgdef, _ = typestore().generate_msgdef(msgtype, ros_version=2)
                connections[topic] = _Connection(topic, msgtype, msgdef, 'ros2msg',
                                                 typestore().hash_rihs01(msgtype), dumped,
                                                 qos_text, False)
        usable = {cid: topic for cid, (topic, _s, _m) in channels.items()
                  if topic in connections}
        if not any(cid in usable for cid, _t, _d in messages):
            problems.append(f'{source.name}: no complete message; kept as {source.name}.orig')
            continue
        rebuilt = _OpenFile(path, source.name, DEFAULT_CHUNK_BYTES, connections.values())
        for cid, log_time, data in sorted(messages, key=lambda m: m[1]):
            if cid in usable:
                rebuilt.write(usable[cid], log_time, data)
        rebuilt.mcap.finish()
        error = rebuilt.spool.drain()
        rebuilt.spool.close()
        if error is not None:
            raise BagError(f'{path}: cannot write the rebuilt {source.name}: {error}')
        rebuilt.info.size_bytes = rebuilt.spool.written_bytes
        files.append(rebuilt.info)
    (path / 'metadata.yaml').rename(path / 'metadata.yaml.orig')
    write_metadata(path, metadata_dict(files, list(connections.values()),
                                       info.get('custom_data')))
    counts = {}
    for f in files:
        for topic, n in f.counts.items():
            counts[topic] = counts.get(topic, 0) + n
    return {'status': 'reindexed', 'messages': counts, 'problems': problems}
