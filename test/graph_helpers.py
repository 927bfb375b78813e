# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Helpers for tests on a real ROS graph: node processes, and a listener in the test process.

Every node runs as its own process (`python -m rotor_crack_monitor.nodes.<name>`) with its
parameters in a YAML params file, exactly as `ros2 run ... --ros-args --params-file` does. The
DDS domain and localhost-only discovery come from the environment set in conftest.py.
"""

import os
import pathlib
import signal
import subprocess
import sys
import time

import yaml


class ProcessHandle:
    """A process whose output goes to a log file; stop() sends SIGINT and waits."""

    def __init__(self, cmd, env, log_path, label, sigint_ignored=False, ignored_signals=()):
        """
        Start `cmd` (argv list) with `env`, stdout and stderr to `log_path`.

        :param sigint_ignored: start it with SIGINT ignored, as a shell script's `cmd &` does
            (the node's own handler, `common.StopRequest`, installed after `rclpy.init`, still
            sees a SIGINT).
        :param ignored_signals: more signals to start it with ignored (SIGXFSZ: a write past
            RLIMIT_FSIZE then fails with EFBIG instead of killing the process).
        """
        self.module = label
        self.log_path = pathlib.Path(log_path)
        self._log = open(self.log_path, 'w')
        ignored = (*((signal.SIGINT,) if sigint_ignored else ()), *ignored_signals)

        def preexec():
            for sig in ignored:
                signal.signal(sig, signal.SIG_IGN)

        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                     preexec_fn=preexec if ignored else None)

    def log(self) -> str:
        """Return everything the process printed so far."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def wait(self, timeout):
        """Wait for the process to exit by itself; return its exit code."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'{self.module} did not finish in {timeout} s:\n{self.log()}')

    def wait_for_output(self, text, timeout):
        """Wait until the process has printed `text` [timeout in s]; fail if it exits first."""
        deadline = time.monotonic() + timeout
        while text not in self.log():
            if self.proc.poll() is not None:
                raise AssertionError(f'{self.module} exited with {self.proc.returncode} '
                                     f'before printing {text!r}:\n{self.log()}')
            if time.monotonic() > deadline:
                raise AssertionError(f'{self.module} did not print {text!r} in {timeout} s:'
                                     f'\n{self.log()}')
            time.sleep(0.05)

    def stop(self, timeout=15.0):
        """SIGINT, wait for a clean exit; kill if it hangs. Returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError(f'{self.module} ignored SIGINT:\n{self.log()}')
        self._log.close()
        return self.proc.returncode

    def kill(self):
        """SIGKILL (a crash)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._log.close()


class NodeProcess(ProcessHandle):
    """A node executable running in its own process, parameters from a params file."""

    def __init__(self, module, params, tmp_path, node_name=None, extra_args=(),
                 sigint_ignored=False, ignored_signals=()):
        """Start `rotor_crack_monitor.nodes.<module>` with ros__parameters `params`."""
        name = node_name or module
        params_file = tmp_path / f'{name}_params.yaml'
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}))
        cmd = [sys.executable, '-m', f'rotor_crack_monitor.nodes.{module}', *extra_args,
               '--ros-args', '--params-file', str(params_file)]
        super().__init__(cmd, dict(os.environ), tmp_path / f'{name}.log', module,
                         sigint_ignored, ignored_signals)


class Listener:
    """An rclpy node in the test process, in its own Context, collecting messages."""

    def __init__(self, name='test_listener'):
        """Create the context and node."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages = {}

    def subscribe(self, msg_cls, topic, qos=None):
        """Collect every message of `topic` into self.messages[topic]."""
        from rclpy.qos import QoSProfile
        from rclpy.qos import ReliabilityPolicy
        qos = qos or QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.messages.setdefault(topic, [])
        self.node.create_subscription(msg_cls, topic,
                                      lambda m: self.messages[topic].append(m), qos)

    def spin_until(self, condition, timeout, what='condition', processes=()):
        """Spin until condition() is true; fail with the node logs after `timeout` [s]."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)
            if condition():
                return
            for p in processes:
                if p.proc.poll() is not None and p.proc.returncode not in (0, None):
                    raise AssertionError(f'{p.module} exited with {p.proc.returncode}:\n'
                                         f'{p.log()}')
        logs = '\n'.join(f'--- {p.module}\n{p.log()[-3000:]}' for p in processes)
        raise AssertionError(f'timeout after {timeout} s waiting for {what}\n{logs}')

    def close(self):
        """Destroy the node and shut the context down."""
        self.node.destroy_node()
        self.executor.shutdown()
        self._rclpy.try_shutdown(context=self.context)


def replay_through_monitor(tmp_path, bag, listener, n_locations, tag, linger_s=0.0,
                           until=None, bank_params=None, localiser_params=None):
    """
    Replay `bag` live through player -> observer_bank -> localiser; return the location rows.

    `listener` must already subscribe to the location topic (and whatever else the test
    reads); waits for `n_locations` location messages (or, given `until`, until `until()` is
    true: a record whose windows are all not judged publishes none), spins `linger_s` more
    [s] (late statuses), stops the nodes (each must exit 0) and closes the listener. Returns
    (rows (n, k), channel names) of the location messages ((0, 0), [] if there were none).
    `bank_params`, `localiser_params`: the two nodes' parameters (none: the defaults).
    """
    import numpy as np

    from rotor_crack_monitor.io import contract

    bank = NodeProcess('observer_bank', bank_params or {}, tmp_path, node_name=f'bank_{tag}')
    localiser = NodeProcess('localiser', localiser_params or {}, tmp_path,
                            node_name=f'localiser_{tag}')
    player = NodeProcess('player', {'bag': str(bag), 'rate': 1.0, 'publish_clock': False,
                                    'wait_for_subscribers': 1}, tmp_path,
                         node_name=f'player_{tag}')
    topic = contract.LOCATION_TOPIC
    try:
        done = until or (lambda: len(listener.messages[topic]) >= n_locations)
        listener.spin_until(done, 180.0, 'the replay', [bank, localiser, player])
        end = time.monotonic() + linger_s
        while time.monotonic() < end:
            listener.executor.spin_once(timeout_sec=0.05)
    finally:
        for p in (player, bank, localiser):
            assert p.stop() == 0, p.log()
        listener.close()
    decoded = [contract.decode_multiarray(m) for m in listener.messages[topic]]
    if not decoded:
        return np.zeros((0, 0)), []
    return np.vstack([r[0] for r in decoded]), [c.name for c in decoded[0][1]]
