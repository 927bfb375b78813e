# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The contract's QoS descriptions behave as documented on a real (loopback) ROS graph."""

import time

import pytest

from rotor_crack_monitor.io import contract


def _profile(qos):
    from rclpy.qos import DurabilityPolicy
    from rclpy.qos import HistoryPolicy
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy[qos['history'].upper()],
        depth=qos['depth'],
        reliability=ReliabilityPolicy[qos['reliability'].upper()],
        durability=DurabilityPolicy[qos['durability'].upper()],
    )


@pytest.mark.ros
@pytest.mark.parametrize('sub_qos, pub_qos', [
    ('QOS_BLOCK_SUBSCRIBER', 'QOS_BLOCK_STREAM'),
    ('QOS_BLOCK_SUBSCRIBER_ANY', 'QOS_BLOCK_STREAM'),
    ('QOS_BLOCK_SUBSCRIBER_ANY', 'sensor_data'),
])
def test_block_qos_pairs_deliver(sub_qos, pub_qos):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Float64MultiArray
    from std_msgs.msg import MultiArrayDimension

    publisher_profile = (qos_profile_sensor_data if pub_qos == 'sensor_data'
                         else _profile(getattr(contract, pub_qos)))
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('qos_probe', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        received = []
        # Subscriber first: the order a node graph cannot control.
        node.create_subscription(Float64MultiArray, '/rig/shaft', received.append,
                                 _profile(getattr(contract, sub_qos)))
        pub = node.create_publisher(Float64MultiArray, '/rig/shaft', publisher_profile)
        deadline = time.monotonic() + 5.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 1, f'{sub_qos} did not match {pub_qos}'
        msg = contract.fill_multiarray(Float64MultiArray(), [[0.5, 1.0, 2.0]],
                                       contract.SHAFT.channels, MultiArrayDimension)
        while not received and time.monotonic() < deadline:
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        assert received, f'no message for {sub_qos} from {pub_qos}'
        block, _channels = contract.decode_multiarray(received[0])
        assert block.tolist() == [[0.5, 1.0, 2.0]]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
