# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
from glob import glob
import os

from setuptools import find_packages
from setuptools import setup

package_name = 'rotor_crack_monitor'
CONFIG_FILES = sorted(f for f in glob('config/*') if os.path.isfile(f))

# Node executables: one per module under rotor_crack_monitor/nodes/, each a main(args=None).
# setup.cfg puts them in lib/rotor_crack_monitor/, where `ros2 run` looks.
NODE_SCRIPTS = [
    'rig = rotor_crack_monitor.nodes.rig:main',
    'observer = rotor_crack_monitor.nodes.observer:main',
    'observer_bank = rotor_crack_monitor.nodes.observer_bank:main',
    'localiser = rotor_crack_monitor.nodes.localiser:main',
    'recorder = rotor_crack_monitor.nodes.recorder:main',
    'player = rotor_crack_monitor.nodes.player:main',
    'bridge = rotor_crack_monitor.nodes.bridge:main',
]

CLI_SCRIPTS = [
    'rotor-crack-monitor = rotor_crack_monitor.cli:main',
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', CONFIG_FILES),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='rotor_crack_monitor developers',
    maintainer_email='rotor-crack-monitor@example.invalid',
    description='Online crack detection for rotating machinery as ROS 2 Jazzy Python nodes.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': CLI_SCRIPTS + NODE_SCRIPTS,
    },
)
