# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`recorder`: record chosen topics to a rosbag2 directory (metadata.yaml + .mcap, CDR).

The stand-in for `ros2 bag record` (not installable from the package index): raw (serialised)
subscriptions, so any message type is recorded without decoding, written by
`rotor_crack_monitor.io.bag.BagWriter`. Topics are discovered periodically, so the recorder can
be started before the publishers. It never overwrites an existing bag: with `bag_name` empty it
makes a new timestamped directory (`run_<UTC time>`, then `_1`, `_2`, ... when a restart within
the same second finds it taken), and an explicit name that exists is an error.

Files, as ``ros2 bag record`` writes them: ``<bag>/<bag>_0.mcap``, ``<bag>_1.mcap``, ...
(`io.bagsplit.SplitBagWriter`): a new file once the current one holds `max_bag_size` bytes or
spans more than `max_bag_duration` seconds (rosbag2's options and rules; 0: never), and
`metadata.yaml` is rewritten, listing the finished files, at every split. Retention:
`max_total_bytes` and `max_files` bound what the bag keeps, the oldest finished files deleted
first, never the file being written.

Crash safety: MCAP chunks of at most `CHUNK_BYTES` are written, and every `flush_period_s` the
pending chunk is written to the file (`SplitBagWriter.flush`). A recorder killed with SIGKILL
therefore loses at most the messages it received in the last `flush_period_s` (plus those
still in DDS queues); the files finished before are complete and listed in `metadata.yaml`
(none before the first split: no `metadata.yaml` then), and `rotor-crack-monitor reindex BAG`
makes the file being written readable too (`io.bag.reindex`).

A full disk (or any refused write): the recorder reports ERROR on `/diagnostics` naming the
error, keeps the bytes the disk refused in memory (`max_pending_bytes`; messages beyond are
dropped and counted), never touches a finished file, and writes on at the first flush the
disk accepts again (OK again). Status values: `file being written`, `files finished`, `files
deleted (retention)`, `messages written`, `messages dropped (disk full)`, `bytes waiting for
the disk (B)`, `disk errors`.

Namespaces: a relative pattern (``rig/*``, the defaults) is resolved in the recorder's
namespace, as ROS resolves a relative topic name (``rig/*`` in ``/compressor_a`` records
``/compressor_a/rig/*``); an absolute one (``/diagnostics``, ``/*/rig/*``) is taken as is. The
bag stores the topic names as they were on the graph (fully qualified), so a bag tells which
machine it came from; `player` and `analyze` find the rig streams under any one namespace.

Event capture (raw waveforms around events; off unless `event_topics` is set): the topics of
`event_topics` are kept in a ring buffer of `pre_trigger_s` seconds of receive time (at most
`max_event_bytes`; `io.events.EventCapture`, the node only feeds it). A trigger writes a
separate rosbag2 directory ``<output_dir>/<bag>_events/<UTC time>_<ms>_<reason>/`` with the
main bag's writer (`io.bagsplit.SplitBagWriter`): every message of those topics received from
trigger - `pre_trigger_s` to trigger + `post_trigger_s`, raw CDR with its receive time [ns] as
log time, the last ``/rig/info`` first. Triggers: the ``recorder/capture`` service
(std_srvs/srv/Trigger, reason ``request``) and a ``/diagnostics`` status whose name matches
`event_statuses` (default the localiser's status) rising to WARN or ERROR (reason
``warn_<name>`` / ``error_<name>``). A trigger while an event is open extends it (the same bag,
its end moved). The continuous `topics` are recorded as before; a topic may be in both. Memory:
the rig streams at 1 kHz are 109 kB/s of CDR, so 2 s of pre-trigger hold about 0.23 MB. A speed
transient triggers too when `speed_transient_rad_s2` > 0: the mean speed of the ``rig/shaft``
blocks changing by more than that rate over `speed_transient_span_s` of rig time (reason
``speed``; once per transient, `io.events.SpeedTransient`). Status
values with event capture on: `events captured`, `event being written`, `event triggers`,
`events extended`, `events truncated (max_event_bytes)`, `event ring buffer (B)`, `last event`.
"""

import fnmatch
import importlib
import pathlib
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from rotor_crack_monitor.io import bagsplit
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io import events
from rotor_crack_monitor.nodes import common

DEFAULT_TOPICS = ['rig/probes', 'rig/amb_force', 'rig/shaft', 'rig/info',
                  'crack_monitor/location', '/diagnostics']

PARAMS = (
    common.Param('output_dir', 'bags', 'directory that receives the bag directory'),
    common.Param('bag_name', '', 'bag directory name; empty: run_<UTC time>; never overwritten'),
    common.Param('topics', DEFAULT_TOPICS,
                 "topics to record, shell-style patterns ('rig/*' records every rig topic); "
                 'relative ones are resolved in the namespace of the recorder'),
    common.Param('discovery_period_s', 0.5, 'period of looking for new topics [s]',
                 0.05, 60.0),
    common.Param('flush_period_s', 1.0, 'period of writing buffered messages to the file: '
                 'the most a killed recorder loses [s]', 0.05, 60.0),
    common.Param('max_bag_size', 0, "rosbag2's max_bag_size: start the next file "
                 '<bag>_<i>.mcap once the current one holds this many bytes; 0: no split by '
                 f'size; else >= {bagsplit.MIN_BAG_SIZE} [B]', 0, 2**62),
    common.Param('max_bag_duration', 0.0, "rosbag2's max_bag_duration: start the next file "
                 "when a message's log time is more than this after the file's first message; "
                 '0: no split by duration [s]', 0.0, 1e9),
    common.Param('max_total_bytes', 0, 'retention: the most bytes the bag keeps (every file, '
                 'the one being written included); the oldest finished files are deleted '
                 'first, never the one being written; 0: keep all; else >= 2 x max_bag_size '
                 '[B]', 0, 2**62),
    common.Param('max_files', 0, 'retention: the most files the bag keeps (the one being '
                 'written included), oldest deleted first; 0: keep all; else >= 2 [-]',
                 0, 2**31),
    common.Param('max_pending_bytes', 64 * 2**20, 'memory for bytes the disk refused (full '
                 'disk), written when it accepts again; messages beyond are dropped and '
                 'counted [B]', 2**20, 2**40),
    common.Param('diagnostics_period_s', 1.0, 'period of the status on /diagnostics [s]',
                 0.1, 60.0),
    common.Param('event_topics', [''],
                 'event capture: topics kept in a ring buffer of pre_trigger_s and written '
                 "only around events, shell-style patterns ('rig/*'; relative ones resolved "
                 "in the recorder's namespace); a topic may also be in topics; ['']: off",
                 read_only=True),
    common.Param('pre_trigger_s', 2.0, 'event capture: receive time before a trigger written '
                 'into the event bag (the ring buffer holds this much) [s]', 0.0, 600.0,
                 read_only=True),
    common.Param('post_trigger_s', 2.0, 'event capture: receive time after the last trigger '
                 'of an event written into its bag [s]', 0.0, 600.0, read_only=True),
    common.Param('max_event_bytes', 256 * 2**20, 'event capture: the most CDR bytes of the '
                 'ring buffer (oldest dropped first) and of one event bag (closed early, '
                 'counted as truncated) [B]', 2**16, 2**40, read_only=True),
    common.Param('event_statuses', ['localiser'],
                 'event capture: a /diagnostics status whose name matches one of these '
                 'shell-style patterns and whose level rises to WARN or ERROR triggers an '
                 "event; relative ones are resolved in the recorder's namespace ('localiser' "
                 "in /compressor_a: 'compressor_a/localiser'); ['']: no diagnostics trigger",
                 read_only=True),
    common.Param('speed_transient_rad_s2', 0.0, 'event capture: a shaft speed (rig/shaft in '
                 "the recorder's namespace) changing faster than this over "
                 'speed_transient_span_s triggers an event, once per transient; 0: off '
                 '[rad/s^2]', 0.0, 1e6, read_only=True),
    common.Param('speed_transient_span_s', 1.0, 'event capture: rig time over which the '
                 'speed change of speed_transient_rad_s2 is measured [s]', 0.05, 60.0,
                 read_only=True),
)
CHUNK_BYTES = bagsplit.DEFAULT_CHUNK_BYTES  # MCAP chunk size [B]: about 0.6 s of the rig streams


def new_bag_path(output_dir, bag_name='') -> pathlib.Path:
    """
    Return the bag directory to create: `bag_name`, or run_<UTC time>[_N] when empty.

    An explicit name is returned as is (the writer refuses an existing one); a generated
    name gets the first free suffix, so a restarted recorder never collides.
    """
    output_dir = pathlib.Path(output_dir)
    if bag_name:
        return output_dir / bag_name
    base = time.strftime('run_%Y%m%d_%H%M%S', time.gmtime())
    path, n = output_dir / base, 0
    while path.exists():
        n += 1
        path = output_dir / f'{base}_{n}'
    return path


def message_class(msgtype: str):
    """Return the Python class of a ROS message type name like 'std_msgs/msg/Float64MultiArray'."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def topic_matches(topic: str, patterns, namespace: str = '/') -> bool:
    """
    Return True if `topic` matches one of the shell-style `patterns` ('rig/*', '/diagnostics').

    `topic` is fully qualified (as the graph lists it); relative patterns are resolved in
    `namespace` first (``rig/*`` in ``/a`` is ``/a/rig/*``).
    """
    return any(fnmatch.fnmatchcase(topic, contract.resolve_name(pattern, namespace))
               for pattern in patterns)


def active_patterns(patterns) -> list:
    """Return the non-empty patterns (``['']``, the default of a pattern list, is none)."""
    return [p for p in patterns if p]


def status_matches(name: str, patterns, namespace: str = '/') -> bool:
    """
    Return True if DiagnosticStatus name `name` (``a/localiser``) matches one of `patterns`.

    Status names are node names without the leading slash (`common.diagnostic_status`); a
    relative pattern is resolved in `namespace` first, as `topic_matches` does.
    """
    return any(fnmatch.fnmatchcase(name, contract.resolve_name(p, namespace).lstrip('/'))
               for p in active_patterns(patterns))


def events_dir(bag_path) -> pathlib.Path:
    """Return the directory of the event bags of bag `bag_path`: ``<bag>_events`` beside it."""
    bag_path = pathlib.Path(bag_path)
    return bag_path.parent / f'{bag_path.name}_events'


def is_latched_topic(topic: str) -> bool:
    """Return True for a rig description topic (``/rig/info`` under any namespace)."""
    return topic == contract.RIG_INFO_TOPIC or topic.endswith(contract.RIG_INFO_TOPIC)


def split_policy(values: dict) -> bagsplit.SplitPolicy:
    """Return the SplitPolicy of the recorder's parameter values (ValueError if invalid)."""
    return bagsplit.SplitPolicy(
        max_bag_size=int(values['max_bag_size']),
        max_bag_duration_s=float(values['max_bag_duration']),
        max_total_bytes=int(values['max_total_bytes']), max_files=int(values['max_files']),
        max_pending_bytes=int(values['max_pending_bytes']))


def _policy_problem(values: dict):
    """Return why the split and retention parameters cannot go together, or None."""
    try:
        split_policy(values)
    except ValueError as exc:
        return str(exc)
    return None


class Recorder(Node):
    """Record topics to a split rosbag2 MCAP bag until shutdown."""

    def __init__(self, **kwargs):
        """Declare parameters, open the bag, start topic discovery."""
        super().__init__('recorder', **kwargs)
        self._values = common.declare_parameters(self, PARAMS, _policy_problem)
        p = self._values
        self.path = new_bag_path(p['output_dir'], p['bag_name'])
        self.path.parent.mkdir(parents=True, exist_ok=True)
        policy = split_policy(p)
        self._bag = bagsplit.SplitBagWriter(self.path, policy).__enter__()
        self._patterns = active_patterns(p['topics'])
        self._event_patterns = active_patterns(p['event_topics'])
        self._events = None
        if self._event_patterns:
            self._events = events.EventCapture(
                events_dir(self.path), p['pre_trigger_s'], p['post_trigger_s'],
                p['max_event_bytes'])
        self._status_patterns = active_patterns(p['event_statuses'])
        self._status_levels = {}      # status name: last level seen on /diagnostics
        # its own status (a full disk: ERROR) never triggers an event
        self._own_status_name = self.get_fully_qualified_name().lstrip('/')
        self._topic_subs = {}
        self.n_messages = 0
        self._diagnostics = common.DiagnosticsPublisher(self)
        self._status = common.NodeStatus(self)
        self._reported_error = ''
        self.get_logger().info(f'recording to {self.path}')
        self.create_service(Trigger, 'recorder/capture', self._on_capture)
        if self._events is not None:
            if self._status_patterns:
                self.create_subscription(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                         self._on_diagnostics, common.status_qos())
            if p['speed_transient_rad_s2'] > 0.0:
                self._speed = events.SpeedTransient(p['speed_transient_rad_s2'],
                                                    p['speed_transient_span_s'])
                self.create_subscription(Float64MultiArray, 'rig/shaft', self._on_shaft,
                                         common.stream_subscriber_qos())
            self.get_logger().info(
                f'event capture of {", ".join(self._event_patterns)} to '
                f'{self._events.events_dir} ({p["pre_trigger_s"]} s before, '
                f'{p["post_trigger_s"]} s after a trigger)')
        self._discover()
        self.create_timer(p['discovery_period_s'], self._discover)
        self.create_timer(p['flush_period_s'], self._flush)
        self.create_timer(p['diagnostics_period_s'], self._publish_status)

    def _trigger(self, reason):
        """Open or extend an event now; return (success, message)."""
        if self._events is None:
            return False, 'event capture is off (event_topics is empty)'
        now = self.get_clock().now().nanoseconds
        try:
            what = self._events.trigger(now, reason)
        except (bagsplit.BagError, OSError) as exc:
            self.get_logger().error(f'cannot capture an event: {exc}')
            return False, f'cannot capture an event: {exc}'
        message = (f'{what} {self._events.current} at {now} ns, ends at '
                   f'{self._events.end_ns} ns ({reason})')
        self.get_logger().info(f'event {message}')
        return True, message

    def _on_capture(self, request, response):
        response.success, response.message = self._trigger('request')
        return response

    def _on_shaft(self, msg):
        try:
            block, channels = contract.decode_multiarray(msg)
            contract.check_stream_block(block, channels, contract.SHAFT)
        except ValueError:   # BlockDecodeError too
            return    # the bank names bad blocks; a trigger only needs the good ones
        if self._speed.add(block[:, 0], block[:, 2]):
            self._trigger('speed')

    def _on_diagnostics(self, msg):
        namespace = self.get_namespace()
        for status in msg.status:
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            if status.name == self._own_status_name or not status_matches(
                    status.name, self._status_patterns, namespace):
                continue
            previous = self._status_levels.get(status.name, common.OK)
            self._status_levels[status.name] = level
            if level in (common.WARN, common.ERROR) and level > previous:
                self._trigger(f'{common.LEVEL_NAMES[level].lower()}_'
                              f'{status.name.replace("/", "-")}')

    def _flush(self):
        if self._events is not None:
            self._events.poll(self.get_clock().now().nanoseconds)
            self._events.flush()
        if self._bag is None:
            return
        self._bag.policy = split_policy(self._values)   # validated on set
        self._bag.flush()
        self._bag.apply_retention()
        error = self._bag.status.disk_error
        if error != self._reported_error:
            if error:
                self.get_logger().error(f'cannot write the bag: {error}')
            else:
                self.get_logger().info(f'writing again to {self.path}')
            self._reported_error = error

    def _publish_status(self):
        if self._bag is None:
            return
        st = self._bag.status
        values = {'bag': str(self.path), 'file being written': self._bag.current_file,
                  'files finished': st.files_finished,
                  'files deleted (retention)': st.files_deleted,
                  'messages written': st.messages_written,
                  'messages dropped (disk full)': st.messages_dropped,
                  'bytes waiting for the disk (B)': st.pending_bytes,
                  'disk errors': st.disk_errors}
        if st.disk_error:
            level = common.ERROR
            message = (f'cannot write the bag: {st.disk_error}; {st.pending_bytes} B waiting '
                       f'in memory, {st.messages_dropped} messages dropped')
        else:
            level, message = common.OK, f'recording to {self._bag.current_file}'
        if self._events is not None:
            ev = self._events.status
            values.update({'events captured': ev.events_captured,
                           'event being written': self._events.current,
                           'event triggers': ev.triggers,
                           'events extended': ev.extensions,
                           'events truncated (max_event_bytes)': ev.truncated,
                           'event ring buffer (B)': ev.buffered_bytes,
                           'last event': ev.last_event})
        self._diagnostics.publish([self._status.update(level, message, values)])

    def _discover(self):
        namespace = self.get_namespace()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._topic_subs:
                continue
            continuous = topic_matches(topic, self._patterns, namespace)
            event = self._events is not None and topic_matches(topic, self._event_patterns,
                                                               namespace)
            if not (continuous or event):
                continue
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f'cannot record {topic}: unknown type {msgtype}')
                self._topic_subs[topic] = None
                continue
            latched = is_latched_topic(topic)
            qos_spec = contract.QOS_LATCHED if latched else contract.QOS_BLOCK_STREAM
            try:
                if continuous:
                    self._bag.add_raw_connection(topic, msgtype, qos_spec, latched=latched)
                if event:
                    self._events.add_topic(topic, msgtype, qos_spec, latched=latched)
            except bagsplit.BagError as exc:
                self.get_logger().warning(f'cannot record {topic}: {exc}')
                self._topic_subs[topic] = None
                continue
            # Explicit QoS, not BEST_AVAILABLE: that one is resolved once, when the subscription
            # is made, and a publisher not yet fully discovered turned it transient-local
            # (incompatible with the volatile streams). Volatile + reliable matches every
            # reliable publisher; latched topics ask for transient local to get the last value.
            # Depth: the block subscribers' (contract.QOS_BLOCK_SUBSCRIBER, 1000): with 100 the
            # soak at 10 x real time lost 12 blocks of every stream when the rig caught up
            # 5.8 s of a stall (wall time) with bursts of 20 blocks per tick, which the
            # observers, at depth 1000, all received.
            qos = QoSProfile(depth=contract.QOS_BLOCK_SUBSCRIBER['depth'],
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                         else DurabilityPolicy.VOLATILE))
            self._topic_subs[topic] = self.create_subscription(
                cls, topic,
                lambda raw, t=topic, c=continuous, e=event: self._write(t, raw, c, e),
                qos, raw=True)
            self.get_logger().info(f'recording {topic} ({msgtype})'
                                   + (' around events' if event else ''))

    def _write(self, topic, raw: bytes, continuous=True, event=False):
        now = self.get_clock().now().nanoseconds
        if continuous:
            self._bag.write_raw(topic, raw, now)
            self.n_messages += 1
        if event and self._events is not None:
            self._events.add(topic, raw, now)

    def close(self):
        """Close the bag (finishes the last file, writes metadata.yaml); called on shutdown."""
        if self._events is not None:
            self._events.close()
            self.get_logger().info(f'{self._events.status.events_captured} events captured '
                                   f'to {self._events.events_dir}')
        if self._bag is not None:
            bag, self._bag = self._bag, None
            bag.close()
            st = bag.status
            self.get_logger().info(
                f'closed {self.path}: {self.n_messages} messages, {len(bag.files)} files'
                + (f'; the disk refused: {st.disk_error}' if st.disk_error else ''))


def main(args=None):
    """Run the recorder until SIGINT/SIGTERM; the bag is closed cleanly."""
    return common.run(lambda: [Recorder()], args)


if __name__ == '__main__':
    raise SystemExit(main())
