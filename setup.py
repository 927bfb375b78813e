# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
from glob import glob
import os

from setuptools import find_packages
from setuptools import setup
from setuptools.command.build_py import build_py

package_name = 'rotor_crack_monitor'
CONFIG_FILES = sorted(f for f in glob('config/*') if os.path.isfile(f))
# ROSS's rotor files (the sources of config/compressor.yaml), in config/ross/.
ROSS_FILES = sorted(f for f in glob('config/ross/*') if os.path.isfile(f))
# config/ is also copied into the package, as rotor_crack_monitor/data/config/, so that a plain
# `pip install` finds it through importlib.resources with no ament index to look it up in
# (rotor_crack_monitor.paths); the source tree and colcon's share/ layout stay as they are.
PACKAGE_DATA_DIR = os.path.join(package_name, 'data')


class BuildPyWithData(build_py):
    """build_py that also copies config/ into the built package (not for editable installs)."""

    def _data_copies(self):
        if getattr(self, 'editable_mode', False):
            return []   # an editable install reads the source tree's config/ directly
        return [(f, os.path.join(self.build_lib, PACKAGE_DATA_DIR, f))
                for f in CONFIG_FILES + ROSS_FILES]

    def run(self):
        """Build the modules, then copy the data files beside them."""
        super().run()
        for src, dst in self._data_copies():
            self.mkpath(os.path.dirname(dst))
            self.copy_file(src, dst, preserve_mode=False)

    def get_outputs(self, include_bytecode=1):
        """Return the built files, the copied data files included (install --record)."""
        return super().get_outputs(include_bytecode) + [d for _s, d in self._data_copies()]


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
    'order_tracker = rotor_crack_monitor.nodes.order_tracker:main',
    'monitor_host = rotor_crack_monitor.nodes.monitor_host:main',
]

# Runtime dependencies as ranges (requirements.txt pins the versions verified together): from
# the pinned minor up to the next major; for 0.x releases, whose minor versions may break the
# API, up to the next minor (rosbags: io/bag.py uses its storage-writer interface). numba's
# 0.x minors add numpy support without breaking the API used here, so < 1. colcon installs
# with --no-deps / --single-version-externally-managed and does not pip-install these.
INSTALL_REQUIRES = [
    'setuptools',
    'ros-jazzy-rclpy[fastrtps]>=7.1.6,<8',
    'ros-jazzy-common-interfaces>=5.3.6,<6',
    'numpy>=2.4,<3',
    'scipy>=1.17,<2',
    'control>=0.10.2,<0.11',
    'mcap>=1.6,<2',
    'mcap-ros2-support>=0.6,<0.7',
    'rosbags>=0.11.9,<0.12',
    'pyyaml>=6.0,<7',
    'matplotlib>=3.11,<4',
    'numba>=0.68,<1',
    'foxglove-sdk>=0.30.3,<0.31',
    'npTDMS>=1.14,<2',
    'pyuff>=2.5.8,<3',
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
        ('share/' + package_name + '/config/ross', ROSS_FILES),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    cmdclass={'build_py': BuildPyWithData},
    install_requires=INSTALL_REQUIRES,
    zip_safe=False,   # the data files are read as files (paths.py)
    maintainer='rotor_crack_monitor developers',
    maintainer_email='rotor-crack-monitor@example.invalid',
    description='Online crack detection for rotating machinery as ROS 2 Jazzy Python nodes.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': CLI_SCRIPTS + NODE_SCRIPTS,
    },
)
