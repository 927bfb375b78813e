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

Crash safety: MCAP chunks of at most `CHUNK_BYTES` are written, and every `flush_period_s` the
pending chunk is written and the file flushed (`io.bag.BagWriter.flush`). A recorder killed
with SIGKILL therefore loses at most the messages it received in the last `flush_period_s`
(plus those still in DDS queues); the bag has no `metadata.yaml` then, and
`rotor-crack-monitor reindex BAG` rebuilds it from the .mcap (`io.bag.reindex`).

Namespaces: a relative pattern (``rig/*``, the defaults) is resolved in the recorder's
namespace, as ROS resolves a relative topic name (``rig/*`` in ``/compressor_a`` records
``/compressor_a/rig/*``); an absolute one (``/diagnostics``, ``/*/rig/*``) is taken as is. The
bag stores the topic names as they were on the graph (fully qualified), so a bag tells which
machine it came from; `player` and `analyze` find the rig streams under any one namespace.
"""

import fnmatch
import importlib
import pathlib
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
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
)
CHUNK_BYTES = 64 * 1024  # MCAP chunk size [B]: about 0.6 s of the rig streams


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


def is_latched_topic(topic: str) -> bool:
    """Return True for a rig description topic (``/rig/info`` under any namespace)."""
    return topic == contract.RIG_INFO_TOPIC or topic.endswith(contract.RIG_INFO_TOPIC)


class Recorder(Node):
    """Record topics to a rosbag2 MCAP bag until shutdown."""

    def __init__(self, **kwargs):
        """Declare parameters, open the bag, start topic discovery."""
        super().__init__('recorder', **kwargs)
        p = common.declare_parameters(self, PARAMS)
        self.path = new_bag_path(p['output_dir'], p['bag_name'])
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._bag = bagio.BagWriter(self.path, chunk_bytes=CHUNK_BYTES).__enter__()
        self._patterns = list(p['topics'])
        self._topic_subs = {}
        self.n_messages = 0
        self.get_logger().info(f'recording to {self.path}')
        self._discover()
        self.create_timer(p['discovery_period_s'], self._discover)
        self.create_timer(p['flush_period_s'], self._flush)

    def _flush(self):
        if self._bag is not None:
            self._bag.flush()

    def _discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self._topic_subs or not topic_matches(topic, self._patterns,
                                                              self.get_namespace()):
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
            self._bag.add_raw_connection(topic, msgtype, qos_spec)
            # Explicit QoS, not BEST_AVAILABLE: that one is resolved once, when the subscription
            # is made, and a publisher not yet fully discovered turned it transient-local
            # (incompatible with the volatile streams). Volatile + reliable matches every
            # reliable publisher; latched topics ask for transient local to get the last value.
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                         else DurabilityPolicy.VOLATILE))
            self._topic_subs[topic] = self.create_subscription(
                cls, topic, lambda raw, t=topic: self._write(t, raw), qos, raw=True)
            self.get_logger().info(f'recording {topic} ({msgtype})')

    def _write(self, topic, raw: bytes):
        self._bag.write_raw(topic, raw, self.get_clock().now().nanoseconds)
        self.n_messages += 1

    def close(self):
        """Close the bag (writes metadata.yaml); called on shutdown."""
        if self._bag is not None:
            self._bag.__exit__(None, None, None)
            self._bag = None
            self.get_logger().info(f'closed {self.path}: {self.n_messages} messages')


def main(args=None):
    """Run the recorder until SIGINT/SIGTERM; the bag is closed cleanly."""
    return common.run(lambda: [Recorder()], args)


if __name__ == '__main__':
    raise SystemExit(main())
