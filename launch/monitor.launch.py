# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bring up the whole monitoring graph on a real ROS 2 Jazzy install.

    ros2 launch rotor_crack_monitor monitor.launch.py crack_element:=16 crack_depth:=0.4

Starts the simulated rig, the observer bank (all candidates in one process), the localiser,
the order tracker (1X/2X vectors against speed for the dashboard) and the recorder, all
reading `config/graph.yaml` (the parameters `rotor-crack-monitor demo` gives its processes;
the demo runs at constant speed and starts no order tracker). Replace the rig by `player`
(bag:=...) to run a recorded bag instead. `namespace:=/compressor_a` puts every node (and so
every topic but /diagnostics) under that namespace: one launch per machine on one domain.
Every node inherits the environment, so for a Fast DDS discovery server (docs/multihost.md)
start it as `ROS_DISCOVERY_SERVER=192.168.1.10:11811 ros2 launch rotor_crack_monitor ...`.
`launch`/`launch_ros` are not installable from the package index, so this file is exercised
only on a full ROS install; the demo command is its pip-user twin.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Rig, observer bank, localiser, order tracker and recorder with the packaged parameters."""
    share = get_package_share_directory('rotor_crack_monitor')
    params = os.path.join(share, 'config', 'graph.yaml')
    crack_element = LaunchConfiguration('crack_element')
    crack_depth = LaunchConfiguration('crack_depth')
    duration = LaunchConfiguration('duration_s')
    namespace = LaunchConfiguration('namespace')
    return LaunchDescription([
        DeclareLaunchArgument('crack_element', default_value='16',
                              description='cracked element of the simulated rig (1..31)'),
        DeclareLaunchArgument('crack_depth', default_value='0.4',
                              description='crack depth a/D of the simulated rig [-]; 0 healthy'),
        DeclareLaunchArgument('duration_s', default_value='0.0',
                              description='simulated duration [s]; 0 runs until stopped'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='ROS namespace of every node, one per machine '
                                          '(e.g. /compressor_a); empty: the root'),
        Node(package='rotor_crack_monitor', executable='recorder', name='recorder',
             namespace=namespace, parameters=[params]),
        Node(package='rotor_crack_monitor', executable='localiser', name='localiser',
             namespace=namespace, parameters=[params]),
        Node(package='rotor_crack_monitor', executable='order_tracker', name='order_tracker',
             namespace=namespace, parameters=[params]),
        Node(package='rotor_crack_monitor', executable='observer_bank', name='observer_bank',
             namespace=namespace, parameters=[params]),
        Node(package='rotor_crack_monitor', executable='rig', name='rig',
             namespace=namespace,
             parameters=[params, {'crack_element': crack_element,
                                  'crack_depth': crack_depth,
                                  'duration_s': duration}]),
    ])
