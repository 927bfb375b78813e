# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
No first-block loss: 50 starts of the player, each counted sample for sample from the first.

A subscriber is matched (the player's start gate counts it) as soon as its subscription
exists, before its node takes a message. Here the subscriber takes nothing at all while the
player replays (60 blocks per stream, more than the 50 a keep-last queue of the old depth
held): everything must wait in the subscription's queue
(`io.contract.QOS_BLOCK_SUBSCRIBER`). Each start is a fresh player node in its own context
(its own DDS participant), so every start matches anew; the subscriber, with the product's
subscriber QoS, lives in another context. 50 starts in a row, every sample of every stream
delivered, in order, equal to the bag.
"""

import threading

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.player import Player

pytestmark = pytest.mark.ros

STARTS = 50
N_SAMPLES = 3000     # 3 s at 1 kHz
BLOCK = 50           # 60 blocks per stream: more than a depth-50 queue holds


def _record():
    """Distinct values in every channel (data, not physics)."""
    t = np.arange(N_SAMPLES) / 1000.0
    rng = np.random.default_rng(11)
    return RigRecord(t_s=t, probes_m=rng.normal(size=(N_SAMPLES, 6)) * 1e-5,
                     amb_force_n=rng.normal(size=(N_SAMPLES, 2)),
                     shaft_angle_rad=2 * np.pi * 27 * t,
                     shaft_speed_rad_s=np.full(N_SAMPLES, 2 * np.pi * 27))


def _replay_once(bag, n_messages, node_name, collect):
    """
    Run one player in its own context until it has published the bag's `n_messages`.

    The subscriber is not spun meanwhile; then `collect()` spins it while the player is still
    there (so nothing depends on the player's linger after its last message), and the player
    is destroyed. Returns the number of messages the player published.
    """
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        player = Player(context=context, parameter_overrides=[
            Parameter('bag', value=str(bag)), Parameter('rate', value=100.0),
            Parameter('publish_clock', value=False), Parameter('start_delay_s', value=0.1),
            Parameter('wait_for_subscribers', value=1)])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(player)
        failure = []

        def spin():
            try:
                while player.n_published < n_messages and not player.finished:
                    executor.spin_once(timeout_sec=0.02)
            except Exception as exc:   # reported by the test thread
                failure.append(exc)

        thread = threading.Thread(target=spin, name=node_name)
        thread.start()
        thread.join(60.0)
        assert not thread.is_alive(), f'{node_name} did not finish in 60 s'
        assert not failure, failure
        published = player.n_published
        collect()
        player.destroy_node()
        executor.shutdown()
        return published
    finally:
        rclpy.try_shutdown(context=context)


def test_fifty_starts_deliver_every_sample_from_the_first(tmp_path):
    record = _record()
    bag = tmp_path / 'bag'
    bagio.write_rig_record(bag, record, block_size=BLOCK, info={'case': 'first blocks'})
    expected = {contract.PROBES.topic: record.probes_m,
                contract.AMB_FORCE.topic: record.amb_force_n,
                contract.SHAFT.topic: np.column_stack([record.shaft_angle_rad,
                                                       record.shaft_speed_rad_s])}

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('first_blocks_subscriber', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    received = {topic: [] for topic in expected}
    for topic in expected:
        node.create_subscription(Float64MultiArray, topic,
                                 lambda m, t=topic: received[t].append(m),
                                 common.stream_subscriber_qos())
    n_messages = sum(1 for _ in bagio.read_raw(bag))

    def collect():   # what the player published waits in our queues
        for _ in range(500):
            executor.spin_once(timeout_sec=0.01)
            if all(sum(m.layout.dim[0].size for m in msgs) >= N_SAMPLES
                   for msgs in received.values()):
                return

    try:
        for start in range(STARTS):
            for messages in received.values():
                messages.clear()
            published = _replay_once(bag, n_messages, f'player_{start}', collect)
            for topic, values in expected.items():
                blocks = [contract.decode_multiarray(m)[0] for m in received[topic]]
                got = np.vstack(blocks) if blocks else np.zeros((0, values.shape[1] + 1))
                assert got.shape[0] == N_SAMPLES, (
                    f'start {start + 1}: {topic} delivered {got.shape[0]} of {N_SAMPLES} '
                    f'samples ({published} messages published)')
                np.testing.assert_array_equal(got[:, 0], record.t_s)
                np.testing.assert_array_equal(got[:, 1:], values)
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
