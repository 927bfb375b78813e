# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Start and stop the node executables as processes: the pip user's stand-in for `ros2 launch`.

Used by `rotor-crack-monitor demo` and the graph benchmarks. No rclpy import.
"""

import os
import signal
import subprocess
import sys


def ros_environment() -> None:
    """Use a private DDS domain and localhost-only discovery unless the caller set them."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def start_node(module: str, params: dict, log_dir, params_file=None) -> subprocess.Popen:
    """
    Start node executable `module` as its own process; its output goes to log_dir/module.log.

    The command is `python -m rotor_crack_monitor.nodes.<module> --ros-args [--params-file
    params_file] -p key:=value ...`, what `ros2 run` does on a ROS install.
    """
    cmd = [sys.executable, '-m', f'rotor_crack_monitor.nodes.{module}', '--ros-args']
    if params_file is not None:
        cmd += ['--params-file', str(params_file)]
    for key, value in params.items():
        if isinstance(value, list):
            value = '[' + ','.join(repr(v) for v in value) + ']'
        cmd += ['-p', f'{key}:={value}']
    log = open(os.path.join(log_dir, f'{module}.log'), 'w')
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def stop_all(procs: dict, timeout_s: float = 30.0) -> None:
    """SIGINT every process still running, then wait for all of them."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs.values():
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
