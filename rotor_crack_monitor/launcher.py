# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Start and stop the node executables as processes: the pip user's stand-in for `ros2 launch`.

Used by `rotor-crack-monitor demo` and the graph benchmarks. No rclpy import.
"""

import os
import pathlib
import re
import signal
import subprocess
import sys
import sysconfig


def ros_environment() -> None:
    """Use a private DDS domain and localhost-only discovery unless the caller set them."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def discovery_server_command(address: str, port: int) -> tuple:
    """
    Return (argv, extra environment) that run the venv's Fast DDS discovery server.

    Server id 0, listening on `address` (an IPv4 address) and UDP `port`. The
    `fast-discovery-server` binary that `fastdds discovery` wraps is run directly: the wrapper
    runs it as a child, so stopping (or SIGKILL of) the wrapper would leave the server
    running. The pip wheels' binary has no rpath to the venv's Fast DDS libraries, hence
    ``LD_LIBRARY_PATH``.
    """
    venv = pathlib.Path(sys.prefix)
    libs = [str(venv / 'lib'),
            str(pathlib.Path(sysconfig.get_paths()['purelib']) / 'ros_fastrtps.libs')]
    argv = [str(venv / 'bin' / 'fast-discovery-server'), '-i', '0', '-l', address,
            '-p', str(port)]
    return argv, {'LD_LIBRARY_PATH': ':'.join(libs)}


def check_namespace(namespace: str) -> str:
    """
    Return `namespace` as a ROS node namespace (``/a`` or ``/a/b``; ``''`` or ``/``: root).

    :raises ValueError: for a name ROS would reject (tokens of letters, digits and _, not
        starting with a digit).
    """
    namespace = '/' + (namespace or '').strip('/')
    tokens = namespace.strip('/').split('/') if namespace != '/' else []
    for token in tokens:
        if not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', token):
            raise ValueError(f'namespace {namespace!r}: {token!r} is not a valid ROS name '
                             'token (letters, digits, _; not starting with a digit)')
    return namespace


def start_node(module: str, params: dict, log_dir, params_file=None,
               namespace: str = '/', log_name: str = None) -> subprocess.Popen:
    """
    Start node executable `module` as its own process; its output goes to log_dir/module.log.

    `log_name` names the log file instead (``log_name.log``: several processes of one module).

    The command is `python -m rotor_crack_monitor.nodes.<module> --ros-args [-r
    __ns:=namespace] [--params-file params_file] -p key:=value ...`, what `ros2 run` does on a
    ROS install. Every node of the process (an observer_bank's too) gets `namespace`.
    """
    cmd = [sys.executable, '-m', f'rotor_crack_monitor.nodes.{module}', '--ros-args']
    namespace = check_namespace(namespace)
    if namespace != '/':
        cmd += ['-r', f'__ns:={namespace}']
    if params_file is not None:
        cmd += ['--params-file', str(params_file)]
    for key, value in params.items():
        if isinstance(value, list):
            value = '[' + ','.join(repr(v) for v in value) + ']'
        cmd += ['-p', f'{key}:={value}']
    log = open(os.path.join(log_dir, f'{log_name or module}.log'), 'w')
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
