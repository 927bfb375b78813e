# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Run the monitoring graph as processes and watch it: the shared part of `graph` and `soak`.

Not a benchmark itself (leading underscore: `discover` skips it). The processes are started
and stopped with `rotor_crack_monitor.launcher` (as `demo` does); `cpu_s` and `rss_bytes`
read a process's CPU time [s] and resident memory [B] from /proc, and `GraphWatch` is an rclpy
node in this process that records what the graph publishes: probe block arrivals, location
rows, and the observers' own counters from /diagnostics.
"""

import os
import time

N_CANDIDATES = 31  # observers of the default bank [-]


def cpu_s(pid: int) -> float:
    """Return user + system CPU time [s] of a process, from /proc/<pid>/stat."""
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def rss_bytes(pid: int) -> int:
    """Return the resident set size [B] of a process, from /proc/<pid>/status (VmRSS)."""
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    raise ValueError(f'no VmRSS for pid {pid}')


class GraphWatch:
    """
    Subscribe (in this process) to what the graph publishes and keep it.

    Attributes: `probe_arrival` {last sample time [s] (rounded to 1 us): wall time [s]},
    `locations` [(wall time [s], row (k,))] with `location_channels` their labels,
    `processed` and `rejected` {observer name: samples processed, blocks rejected + dropped},
    `off_speed` and `speed_steps` {observer name: off-speed blocks, speed steps},
    `statuses` {status name: (level, {key: value})}: the last status of every node.
    """

    def __init__(self, name: str = 'bench_graph_watch'):
        """Initialise rclpy (global context) and create the subscriptions."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import Float64MultiArray

        from rotor_crack_monitor.io import contract
        from rotor_crack_monitor.nodes.common import status_qos
        from rotor_crack_monitor.nodes.common import stream_subscriber_qos

        self._rclpy = rclpy
        self._contract = contract
        rclpy.init()
        self.node = rclpy.create_node(name)
        self.probe_arrival = {}
        self.locations = []
        self.location_channels = None
        self.processed = {}
        self.rejected = {}
        self.off_speed = {}
        self.speed_steps = {}
        self.statuses = {}
        self.node.create_subscription(Float64MultiArray, contract.PROBES.topic,
                                      self._on_probes, stream_subscriber_qos())
        self.node.create_subscription(Float64MultiArray, contract.LOCATION_TOPIC,
                                      self._on_location, status_qos())
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      status_qos())

    def _on_probes(self, msg):
        t_last = round(float(self._contract.decode_multiarray(msg)[0][-1, 0]), 6)
        self.probe_arrival.setdefault(t_last, time.monotonic())

    def _on_location(self, msg):
        rows, channels = self._contract.decode_multiarray(msg)
        self.location_channels = [c.name for c in channels]
        self.locations.append((time.monotonic(), rows[0].copy()))

    def _on_diagnostics(self, msg):
        for status in msg.status:
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            self.statuses[status.name] = (level, {kv.key: kv.value for kv in status.values})
            if 'observer_q' in status.name:
                values = {kv.key: kv.value for kv in status.values}
                self.processed[status.name] = int(values['samples processed'])
                self.rejected[status.name] = (int(values['rejected blocks'])
                                              + int(values['incomplete blocks dropped']))
                self.off_speed[status.name] = int(values.get('off-speed blocks', 0))
                self.speed_steps[status.name] = int(values.get('speed steps', 0))

    def spin(self, seconds: float) -> None:
        """Process callbacks for `seconds` [s] of wall time."""
        end = time.monotonic() + seconds
        while True:
            left = max(end - time.monotonic(), 0.0)
            self._rclpy.spin_once(self.node, timeout_sec=min(0.05, left))
            if time.monotonic() >= end:
                return

    def dropped_blocks(self, n_samples: int, block: int = 50) -> int:
        """Return rig blocks some observer did not process or rejected, summed over observers."""
        return (sum(max(n_samples - v, 0) for v in self.processed.values()) // block
                + sum(self.rejected.values()))

    def close(self) -> None:
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        self._rclpy.try_shutdown()
