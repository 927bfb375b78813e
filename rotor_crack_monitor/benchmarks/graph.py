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

from pathlib import Path
import tempfile
import time

import numpy as np

from rotor_crack_monitor import launcher
from rotor_crack_monitor.benchmarks import _process_graph as pg
from rotor_crack_monitor.benchmarks import common

NAME = 'graph'
DESCRIPTION = 'live graph (rig + 31 observers + localiser) at real time: drops, CPU, latency'


def add_arguments(parser):
    """Add the benchmark's options."""
    parser.add_argument('--duration', type=float, default=60.0, metavar='S',
                        help='rig time [s] at real time (default 60)')
    parser.add_argument('--baseline', metavar='FILE', default='',
                        help='learned baseline for the localiser (change detection, the '
                             'matched likelihood ratio, live)')
    parser.add_argument('--nuisances', default='none', choices=('none', 'typical', 'severe'),
                        help="the rig's real-machine nuisances preset (default none)")


def _offline_cpu_s(duration_s: float) -> float:
    """CPU [s] of the bank offline on `duration_s` of the same rig data, in 50-sample blocks."""
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.rig.simulator import CrackSpec
    from rotor_crack_monitor.core.rig.simulator import simulate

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
    if args.duration < 4.0:
        raise ValueError('--duration must be >= 4 s (settling + one window)')
    launcher.ros_environment()
    common.print_header(NAME, DESCRIPTION)
    n_candidates = pg.N_CANDIDATES
    log_dir = tempfile.mkdtemp(prefix='rcm_bench_graph_')
    watch = pg.GraphWatch('bench_graph')
    loc_params = {'baseline': str(Path(args.baseline).resolve())} if args.baseline else {}
    procs = {'localiser': launcher.start_node('localiser', loc_params, log_dir),
             'observer_bank': launcher.start_node('observer_bank', {}, log_dir)}
    rig_params = {'duration_s': args.duration, 'rate': 1.0,
                  'wait_for_subscribers': 1,   # the bank (one subscription per stream)
                  'nuisances': args.nuisances}
    procs['rig'] = launcher.start_node('rig', rig_params, log_dir)
    try:
        cpu0 = None
        while procs['rig'].poll() is None:
            watch.spin(0.05)
            if cpu0 is None and watch.probe_arrival:
                cpu0 = pg.cpu_s(procs['observer_bank'].pid)
        cpu1 = pg.cpu_s(procs['observer_bank'].pid)
        watch.spin(3.0)   # last windows and diagnostics
    finally:
        launcher.stop_all(procs)
        watch.close()
    n_samples = int(round(args.duration * 1000.0))
    processed = watch.processed
    dropped = watch.dropped_blocks(n_samples)
    probe_arrival = watch.probe_arrival
    location_arrival = {}
    for wall, row in watch.locations:
        location_arrival.setdefault(round(float(row[0]), 6), wall)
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
