# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Live graph benchmark: rig, 31-observer bank and localiser in real time, as processes.

`rotor-crack-monitor bench graph [--duration 60]` runs the rig at real time (rate 1) with a
40 % crack in element 16, the bank (all candidates, one process) and the localiser, and
reports:

- dropped blocks: rig blocks that an observer did not process (from the observers' own
  /diagnostics counters: every observer must have processed every sample, none rejected);
- CPU of the bank process [s of CPU per s of rig time] (from /proc), and, as the baseline
  measured in the same run, the CPU the same bank needs offline on the same samples
  (`ObserverBank.update` in this process): their ratio is the ROS overhead;
- end-to-end latency from a block's last sample (its stamp) reaching this process on
  /rig/probes to the location update of the window ending at that sample (p50, p99).
"""

import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

from rotor_crack_monitor.benchmarks import common

NAME = 'graph'
DESCRIPTION = 'live graph (rig + 31 observers + localiser) at real time: drops, CPU, latency'


def add_arguments(parser):
    """Add the benchmark's options."""
    parser.add_argument('--duration', type=float, default=60.0, metavar='S',
                        help='rig time [s] at real time (default 60)')


def _cpu_s(pid: int) -> float:
    """User + system CPU time [s] of a process, from /proc/<pid>/stat."""
    with open(f'/proc/{pid}/stat') as fh:
        fields = fh.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _start(module, params, log_dir):
    cmd = [sys.executable, '-m', f'rotor_crack_monitor.nodes.{module}', '--ros-args']
    for key, value in params.items():
        cmd += ['-p', f'{key}:={value}']
    log = open(os.path.join(log_dir, f'{module}.log'), 'w')
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def _offline_cpu_s(duration_s: float) -> float:
    """CPU [s] of the bank offline on `duration_s` of the same rig data, in 50-sample blocks."""
    from rotor_crack_monitor.core.bank import load_monitor
    from rotor_crack_monitor.core.bank import ObserverBank
    from rotor_crack_monitor.core.config import load_rig
    from rotor_crack_monitor.core.model import build_model
    from rotor_crack_monitor.core.rig import CrackSpec
    from rotor_crack_monitor.core.rig import simulate

    rig = load_rig()
    monitor = load_monitor()
    record = simulate(rig, CrackSpec(16, 0.4), duration_s)
    bank = ObserverBank(build_model(rig), monitor.candidates, monitor.auxiliary,
                        monitor.observer)
    start = time.process_time()
    for block in record.blocks(50):
        bank.update(block)
    return time.process_time() - start


def run(args):
    """Run the graph, collect the numbers, print them; 0 when no block was dropped."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray

    from rotor_crack_monitor.io import contract
    from rotor_crack_monitor.nodes.common import status_qos
    from rotor_crack_monitor.nodes.common import stream_subscriber_qos

    if args.duration < 4.0:
        raise ValueError('--duration must be >= 4 s (settling + one window)')
    os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    common.print_header(NAME, DESCRIPTION)
    n_candidates = 31
    log_dir = tempfile.mkdtemp(prefix='rcm_bench_graph_')
    rclpy.init()
    node = rclpy.create_node('bench_graph')
    probe_arrival = {}   # last sample time [s] -> wall time of arrival [s]
    location_arrival = {}
    processed = {}
    rejected = {}
    node.create_subscription(
        Float64MultiArray, contract.PROBES.topic,
        lambda m: probe_arrival.setdefault(round(contract.decode_multiarray(m)[0][-1, 0], 6),
                                           time.monotonic()), stream_subscriber_qos())
    node.create_subscription(
        Float64MultiArray, contract.LOCATION_TOPIC,
        lambda m: location_arrival.setdefault(round(contract.decode_multiarray(m)[0][0, 0], 6),
                                              time.monotonic()), status_qos())

    def on_diagnostics(msg):
        for status in msg.status:
            if 'observer_q' in status.name:
                values = {kv.key: kv.value for kv in status.values}
                processed[status.name] = int(values['samples processed'])
                rejected[status.name] = (int(values['rejected blocks'])
                                         + int(values['incomplete blocks dropped']))

    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, status_qos())
    procs = {'localiser': _start('localiser', {}, log_dir),
             'observer_bank': _start('observer_bank', {}, log_dir)}
    procs['rig'] = _start('rig', {'duration_s': args.duration, 'rate': 1.0,
                                  'wait_for_subscribers': n_candidates}, log_dir)
    try:
        cpu0 = None
        while procs['rig'].poll() is None:
            rclpy.spin_once(node, timeout_sec=0.05)
            if cpu0 is None and probe_arrival:
                cpu0 = _cpu_s(procs['observer_bank'].pid)
        cpu1 = _cpu_s(procs['observer_bank'].pid)
        end = time.monotonic() + 3.0
        while time.monotonic() < end:   # last windows and diagnostics
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs.values():
            p.wait(timeout=30)
        node.destroy_node()
        rclpy.try_shutdown()
    n_samples = int(round(args.duration * 1000.0))
    dropped = sum(n_samples - v for v in processed.values()) // 50 + sum(rejected.values())
    latencies = [location_arrival[t] - probe_arrival[t] for t in location_arrival
                 if t in probe_arrival]
    live_cpu = (cpu1 - (cpu0 or cpu1)) / args.duration
    offline_cpu = _offline_cpu_s(args.duration) / args.duration
    print(f'  observers reporting: {len(processed)} of {n_candidates}; '
          f'dropped or rejected blocks: {dropped}')
    print(f'  bank CPU live {live_cpu:.3f} s/s of rig time; offline on the same data '
          f'{offline_cpu:.3f} s/s; ratio live/offline {live_cpu / offline_cpu:.1f}')
    if latencies:
        p50, p99 = np.percentile(latencies, [50, 99]) * 1e3
        print(f'  latency block stamp -> location update: p50 {p50:.1f} ms, p99 {p99:.1f} ms '
              f'({len(latencies)} windows)')
    print(f'  logs: {log_dir}')
    ok = len(processed) == n_candidates and dropped == 0
    return 0 if ok else 1
