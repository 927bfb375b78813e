# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Topic contract and bag I/O, without rclpy.

``contract`` defines how blocks of samples travel in ``std_msgs/msg/Float64MultiArray``
(see ``docs/topic_contract.md``); ``bag`` writes and reads rosbag2 MCAP bags with
``rosbags``. Nothing here imports rclpy, so offline tools and tests need no ROS graph.
"""
