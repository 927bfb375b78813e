# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`player`: replay a rosbag2 bag with its original timing, so recorded rig data runs live.

The stand-in for `ros2 bag play` (not installable from the package index). Messages are
published as the recorded CDR bytes (no decoding), at their log-time spacing divided by
`rate`; `/clock` carries the bag time for nodes with `use_sim_time`. With
`wait_for_subscribers` the replay starts only when that many subscribers are matched on
`/rig/probes`, so that a bank started at the same time sees the record from its first sample
(volatile topics are not replayed to late joiners).

Namespaces: the bag's topics are replayed into the player's own namespace. The namespace the
bag's rig streams were recorded under (``/a`` for ``/a/rig/probes``, ``/`` for
``/rig/probes``) is taken off every topic under it, and the rest is published as a relative
name: a bag recorded in ``/a`` replayed by a player in ``/b`` publishes ``/b/rig/probes``,
``/b/crack_monitor/location``, ... Topics outside that namespace keep their absolute names,
and ``/diagnostics`` is always absolute; so is ``/clock`` (what ``use_sim_time`` nodes read:
run one clock-publishing player per domain).
"""

import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.recorder import message_class


PARAMS = (
    common.Param('bag', '', 'rosbag2 directory to replay'),
    common.Param('rate', 1.0, 'replay speed as a multiple of real time [-]', 0.01, 1000.0),
    common.Param('loop', False, 'start again at the end of the bag'),
    common.Param('publish_clock', True, 'publish the bag time on /clock'),
    common.Param('start_delay_s', 1.0,
                 'wait this long after the subscribers matched before publishing [s]: a '
                 'publisher sees a match before the subscriber is ready to receive', 0.0, 60.0,
                 read_only=True),
    common.Param('wait_for_subscribers', 0,
                 'subscribers to wait for on every rig stream before starting [-]', 0, 1000),
    common.Param('topics', [''], 'topics to replay; [""] replays every topic of the bag'),
)


def replay_names(topics) -> dict:
    """
    Return {bag topic: name to publish} for a player: relative to the bag's rig namespace.

    ``/a/rig/probes`` -> ``rig/probes`` when the rig streams are under ``/a``; topics outside
    it and ``/diagnostics`` stay absolute. Without rig streams, the root namespace is used.
    """
    try:
        namespace = contract.rig_namespace(topics)
    except ValueError:
        namespace = '/'
    return {t: (t if t == contract.DIAGNOSTICS_TOPIC else contract.strip_namespace(t, namespace))
            for t in topics}


class Player(Node):
    """Publish the messages of a bag at their recorded timing."""

    def __init__(self, **kwargs):
        """Declare parameters, load the bag index and the publishers."""
        super().__init__('player', **kwargs)
        p = common.declare_parameters(self, PARAMS, validate=self._validate)
        self._rate = p['rate']
        self._loop = p['loop']
        topics = [t for t in p['topics'] if t]
        # The whole bag is read up front: rig bags are small (about 0.3 MB per minute of
        # data), and this keeps the publishing timer free of file I/O.
        if not topics:
            present = bagio.bag_topics(p['bag'])
            if not any(t.endswith(s) for t in present for s in contract.RIG_STREAMS):
                raise bagio.BagError(
                    f'{p["bag"]}: no rig streams ({", ".join(contract.RIG_STREAMS)}) in the bag '
                    f'(has {", ".join(sorted(present)) or "no topics"}); set the parameter '
                    'topics to replay other topics')
        self._messages = list(bagio.read_raw(p['bag'], topics or None))
        if not self._messages:
            raise ValueError(f'{p["bag"]}: no messages to replay')
        self.names = replay_names({m[0] for m in self._messages})
        self._topic_pubs = {}
        rig_pubs = []
        for topic, msgtype, _t, _raw in self._messages:
            if topic not in self._topic_pubs:
                name = self.names[topic]
                latched = name == contract.RIG_INFO_NAME
                qos = common.latched_qos() if latched else common.stream_qos()
                if name == contract.DIAGNOSTICS_TOPIC:
                    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                     durability=DurabilityPolicy.VOLATILE)
                pub = self.create_publisher(message_class(msgtype), name, qos)
                self._topic_pubs[topic] = pub
                if '/' + name in contract.RIG_STREAMS:
                    rig_pubs.append(pub)
        self._clock_pub = (self.create_publisher(Clock, '/clock', 10)
                           if p['publish_clock'] else None)
        self._gate = common.StartGate(
            rig_pubs, p['wait_for_subscribers'], p['start_delay_s'], node=self)
        self.n_published = 0
        self._index = 0
        self._t0_bag = self._messages[0][2]
        self._t0_wall = None
        self.get_logger().info(f'{p["bag"]}: {len(self._messages)} messages on '
                               f'{len(self._topic_pubs)} topics, rate {self._rate}')
        self.create_timer(0.002, self._tick)

    @staticmethod
    def _validate(values):
        if not values['bag']:
            return 'parameter bag: give the rosbag2 directory to replay'
        return None

    @property
    def finished(self) -> bool:
        """Return True when the bag is replayed and delivered (the process may exit)."""
        return self._gate.finished

    def _tick(self):
        if self._gate.is_done or not self._gate.ready():
            return
        if self._t0_wall is None:
            self._t0_wall = self._gate.started_at
        elapsed_bag_ns = (time.monotonic() - self._t0_wall) * self._rate * 1e9
        while self._index < len(self._messages):
            topic, _msgtype, t_ns, raw = self._messages[self._index]
            if t_ns - self._t0_bag > elapsed_bag_ns:
                break
            if self._clock_pub is not None:
                clock = Clock()
                clock.clock.sec, clock.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
                self._clock_pub.publish(clock)
            self._topic_pubs[topic].publish(raw)
            self.n_published += 1
            self._index += 1
        if self._index == len(self._messages):
            if self._loop:
                self._index, self._t0_wall = 0, time.monotonic()
            else:
                self.get_logger().info(f'replay done: {self.n_published} messages')
                self._gate.done()


def main(args=None):
    """Replay the bag given by the `bag` parameter, then exit (unless `loop`)."""
    return common.run(lambda: [Player()], args)


if __name__ == '__main__':
    raise SystemExit(main())
