# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`player`: replay a rosbag2 bag with its original timing, so recorded rig data runs live.

The stand-in for `ros2 bag play` (not installable from the package index). Messages are
published as the recorded CDR bytes (no decoding), at their log-time spacing divided by
`rate`; `/clock` carries the bag time for nodes with `use_sim_time`. With `loop` the bag
starts again at its end with the rig clock running on (`io.replay.LoopedReplay`: pass k's rig
blocks are stamped k record lengths later, the shaft angle continues, `rig/info` is sent
once), so a monitor takes the replay as one endless run. With `wait_for_subscribers` the
replay starts only when that many subscribers are matched on
`/rig/probes`, so that a bank started at the same time sees the record from its first sample
(volatile topics are not replayed to late joiners).

Namespaces: the bag's topics are replayed into the player's own namespace. The namespace the
bag's rig streams were recorded under (``/a`` for ``/a/rig/probes``, ``/`` for
``/rig/probes``) is taken off every topic under it, and the rest is published as a relative
name: a bag recorded in ``/a`` replayed by a player in ``/b`` publishes ``/b/rig/probes``,
``/b/crack_monitor/location``, ... Topics outside that namespace keep their absolute names,
and ``/diagnostics`` is always absolute; so is ``/clock`` (what ``use_sim_time`` nodes read:
run one clock-publishing player per domain).

Several machines from one process (`namespaces`): one player node per namespace, each with
its own publishers and start gate, the bag read once and one timer for all of them. A
benchmark and test convenience (`bench fleet`): a plant has no player, so the players' CPU
is kept apart from the monitors' rather than made part of the per-machine cost.
"""

import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from rotor_crack_monitor import launcher
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.replay import LoopedReplay
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.recorder import message_class


PARAMS = (
    common.Param('bag', '', 'rosbag2 directory to replay'),
    common.Param('rate', 1.0, 'replay speed as a multiple of real time [-]', 0.01, 1000.0),
    common.Param('loop', False, 'start again at the end of the bag, the rig clock and shaft '
                 'angle running on (pass k stamped k record lengths later [s])'),
    common.Param('publish_clock', True, 'publish the bag time on /clock'),
    common.Param('start_delay_s', 1.0,
                 'wait this long after the subscribers matched before publishing [s]: a '
                 'publisher sees a match before the subscriber is ready to receive', 0.0, 60.0,
                 read_only=True),
    common.Param('wait_for_subscribers', 0,
                 'subscribers to wait for on every rig stream before starting [-]', 0, 1000),
    common.Param('topics', [''], 'topics to replay; [""] replays every topic of the bag'),
)
#: several machines' players in one process (declared by the process's first node)
NAMESPACES = common.Param(
    'namespaces', [''], 'replay the bag into each of these namespaces (absolute, /m01; not '
    'with a -r __ns:= remap, which moves every node of the process), one player node each in '
    'this process, the bag read once and one timer for all; [""]: this node only',
    read_only=True)
PARAMS += (NAMESPACES,)
TICK_S = 0.002   # period of the publishing timer [s]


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

    def __init__(self, replays: dict = None, timer: bool = True, known_elsewhere=(),
                 **kwargs):
        """
        Declare parameters, load the bag index and the publishers.

        :param replays: {(bag, topics): LoopedReplay} shared by the players of a process (the
            bag read once); None: this node's own.
        :param timer: create the publishing timer; False: the caller calls `tick` every
            `TICK_S` [s] (one timer for several players).
        """
        super().__init__('player', **kwargs)
        p = common.declare_parameters(self, PARAMS, validate=self._validate,
                                      known_elsewhere=known_elsewhere)
        self._rate = p['rate']
        self._loop = p['loop']
        topics = tuple(t for t in p['topics'] if t)
        replays = {} if replays is None else replays
        if (p['bag'], topics) not in replays:
            replays[p['bag'], topics] = _load(p['bag'], topics)
        self._replay = replay = replays[p['bag'], topics]
        self._messages = replay.messages
        self.names = replay.names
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
        self.host = None   # the _Ticker of several players in one process
        self.n_published = 0
        self.rig_samples = 0   # samples published on rig/probes [-]
        self.passes = 0   # passes of the bag begun before the current one [-]
        self._index = 0
        self._t0_bag = self._messages[0][2]
        self._t0_wall = None
        self.get_logger().info(f'{p["bag"]}: {len(self._messages)} messages on '
                               f'{len(self._topic_pubs)} topics, rate {self._rate}'
                               + (', in a loop' if self._loop else ''))
        if timer:
            self.create_timer(TICK_S, self.tick)

    @staticmethod
    def _validate(values):
        if not values['bag']:
            return 'parameter bag: give the rosbag2 directory to replay'
        return None

    @property
    def finished(self) -> bool:
        """Return True when the bag is replayed and delivered (the process may exit)."""
        return self._gate.finished if self.host is None else self.host.finished

    def close(self):
        """Log what was published (read by `bench fleet`: the samples each machine was sent)."""
        self.get_logger().info(f'stopped: {self.n_published} messages, {self.rig_samples} '
                               f'rig samples published, {self.passes} passes completed')

    def tick(self):
        """Publish the messages that are due (the timer's callback)."""
        if self._gate.is_done or not self._gate.ready():
            return
        if self._t0_wall is None:
            self._t0_wall = self._gate.started_at
        elapsed_bag_ns = (time.monotonic() - self._t0_wall) * self._rate * 1e9
        replay = self._replay
        while self._index < len(self._messages):
            # pass k's log times run on from pass k - 1's (io.replay): no drift, no pause
            due_ns = self._messages[self._index][2] + self.passes * replay.period_ns
            if due_ns - self._t0_bag > elapsed_bag_ns:
                break
            got = replay.message(self.passes, self._index)
            self._index += 1
            if got is None:   # rig/info after the first pass
                continue
            topic, t_ns, raw = got
            if self._clock_pub is not None:
                clock = Clock()
                clock.clock.sec, clock.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
                self._clock_pub.publish(clock)
            self._topic_pubs[topic].publish(raw)
            self.n_published += 1
            self.rig_samples += replay.probe_samples.get(self._index - 1, 0)
            if self._index == len(self._messages) and self._loop:
                self._index = 0
                self.passes += 1
        if self._index == len(self._messages):
            self.get_logger().info(f'replay done: {self.n_published} messages')
            self._gate.done()


def _load(bag, topics) -> LoopedReplay:
    """Read a bag up front (`topics`, () = every topic) for replay, its rig streams checked."""
    # The whole bag is read up front: rig bags are small (about 0.3 MB per minute of
    # data), and this keeps the publishing timer free of file I/O.
    if not topics:
        present = bagio.bag_topics(bag)
        if not any(t.endswith(s) for t in present for s in contract.RIG_STREAMS):
            raise bagio.BagError(
                f'{bag}: no rig streams ({", ".join(contract.RIG_STREAMS)}) in the bag '
                f'(has {", ".join(sorted(present)) or "no topics"}); set the parameter '
                'topics to replay other topics')
    messages = list(bagio.read_raw(bag, topics or None))
    if not messages:
        raise ValueError(f'{bag}: no messages to replay')
    return LoopedReplay(messages, replay_names({m[0] for m in messages}))


class _Ticker(Node):
    """The process's parameter node when it hosts several players: one timer for all."""

    def __init__(self):
        """Declare `namespaces` (the players' own parameters are declared by them)."""
        super().__init__('player_host')
        self.values = common.declare_parameters(self, [NAMESPACES],
                                                known_elsewhere=[p.name for p in PARAMS])
        self.players = []

    def tick(self):
        """Tick every player."""
        for player in self.players:
            player.tick()

    @property
    def finished(self) -> bool:
        """Return True once every player is done and delivered (the process may exit)."""
        return bool(self.players) and all(p._gate.finished for p in self.players)


def make_player_nodes() -> list:
    """Build the player, or one player per namespace of `namespaces` and their ticker."""
    ticker = _Ticker()
    namespaces = [launcher.check_namespace(n) for n in ticker.values['namespaces']
                  if n.strip('/')]
    if not namespaces:
        ticker.destroy_node()
        return [Player()]
    replays = {}
    ticker.players = [Player(replays, timer=False, namespace=ns)
                      for ns in namespaces]
    for player in ticker.players:
        player.host = ticker
    ticker.create_timer(TICK_S, ticker.tick)
    return [ticker] + ticker.players


def main(args=None):
    """Replay the bag given by the `bag` parameter, then exit (unless `loop`)."""
    return common.run(make_player_nodes, args)


if __name__ == '__main__':
    raise SystemExit(main())
