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


def host_busy_s() -> float:
    """Return the CPU time [s] all cores of the host spent busy since boot, from /proc/stat."""
    with open('/proc/stat') as fh:
        fields = [int(v) for v in fh.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal ...: all but idle and iowait
    return (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf('SC_CLK_TCK')


def rss_bytes(pid: int) -> int:
    """Return the resident set size [B] of a process, from /proc/<pid>/status (VmRSS)."""
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) * 1024
    raise ValueError(f'no VmRSS for pid {pid}')


def received_s(info) -> float:
    """Return when the middleware received a message [s, system clock] (now if it says not)."""
    stamp = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
    return stamp * 1e-9 if stamp else time.time()


def machine_of(status_name: str) -> str:
    """Return the namespace of a status named after its node (``m01/observer_q16`` -> /m01)."""
    return '/' + status_name.rpartition('/')[0]


class GraphWatch:
    """
    Subscribe (in this process) to what the graph publishes and keep it.

    Attributes: `probe_arrival` {last sample time [s] (rounded to 1 us): wall time [s]},
    `locations` [(wall time [s], row (k,))] with `location_channels` their labels,
    `processed` and `rejected` {observer name: samples processed, blocks rejected + dropped},
    `off_speed` and `speed_steps` {observer name: off-speed blocks, speed steps},
    `statuses` {status name: (level, {key: value})}: the last status of every node. Several
    machines (`namespaces`): `arrivals` and `located` {namespace: the same per machine}
    (`probe_arrival` and `locations` are the first namespace's), observer names carry the
    namespace (``m01/observer_q16``).

    The wall times are when the middleware of this process received the message (its
    ``received_timestamp``, system clock [s]), not when the callback ran: a watcher busy with
    other messages (a fleet's diagnostics) does not add its own queueing to a latency.
    """

    def __init__(self, name: str = 'bench_graph_watch', namespaces=('/',),
                 probe_namespaces=None):
        """
        Initialise rclpy (global context) and create the subscriptions.

        :param namespaces: the machines whose locations are kept (``/``: the root's).
        :param probe_namespaces: those whose probe block arrivals are kept too (the latency;
            a subscription to every machine's probes costs the watcher, sharing the cores,
            one message per block); None: all of them.
        """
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
        namespaces = list(namespaces)
        probed = namespaces if probe_namespaces is None else list(probe_namespaces)
        self.arrivals = {ns: {} for ns in probed}
        self.located = {ns: [] for ns in namespaces}
        self.probe_arrival = self.arrivals.get(namespaces[0], {})
        self.locations = self.located[namespaces[0]]
        self.location_channels = None
        self.processed = {}
        self.rejected = {}
        self.off_speed = {}
        self.speed_steps = {}
        self.statuses = {}
        for ns, arrivals in self.arrivals.items():
            self.node.create_subscription(
                Float64MultiArray, contract.resolve_name(contract.PROBES.name, ns),
                lambda msg, info, a=arrivals: self._on_probes(a, msg, info),
                stream_subscriber_qos())
        for ns, located in self.located.items():
            self.node.create_subscription(
                Float64MultiArray, contract.resolve_name(contract.LOCATION_NAME, ns),
                lambda msg, info, got=located: self._on_location(got, msg, info), status_qos())
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      status_qos())

    def _on_probes(self, arrivals, msg, info):
        t_last = round(float(self._contract.decode_multiarray(msg)[0][-1, 0]), 6)
        arrivals.setdefault(t_last, received_s(info))

    def _on_location(self, located, msg, info):
        rows, channels = self._contract.decode_multiarray(msg)
        self.location_channels = [c.name for c in channels]
        located.append((received_s(info), rows[0].copy()))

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

    def dropped_blocks(self, n_samples: int, block: int = 50, namespace: str = None) -> int:
        """
        Return rig blocks some observer did not process or rejected, summed over observers.

        :param n_samples: samples the rig sent [-]; namespace: only that machine's observers
            (None: every observer seen).
        """
        def mine(name):
            return namespace is None or machine_of(name) == namespace
        return (sum(max(n_samples - v, 0) for k, v in self.processed.items() if mine(k))
                // block + sum(v for k, v in self.rejected.items() if mine(k)))

    def observers(self, namespace: str) -> int:
        """Return the observers of machine `namespace` seen on /diagnostics [-]."""
        return sum(machine_of(name) == namespace for name in self.processed)

    def close(self) -> None:
        """Destroy the node and shut rclpy down."""
        self.node.destroy_node()
        self._rclpy.try_shutdown()
