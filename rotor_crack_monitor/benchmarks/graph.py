# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Live graph benchmark: rig, 31-observer bank and localiser in real time, as processes.

`rotor-crack-monitor bench graph [--duration 60]` runs the rig at real time (rate 1) with a
40 % crack in element 16, the bank (all candidates, one process) and the localiser, and
reports:

- dropped blocks: rig blocks that an observer did not process (from the observers' own
  /diagnostics counters: every observer must have processed every sample, none rejected);
- CPU of the bank process [s of CPU per s of rig time] (from /proc), and, as the baselines
  measured in the same run on the same samples in the same blocks, in this process: the
  offline monitor (the observer bank, its input stream and indicator windows,
  `core.monitor.stream.BankStream.process`: the code `analyze` runs and the bank node runs
  too) and the observer bank alone; the ratio live / offline monitor is the ROS overhead
  (decoding, checking and assembling the three streams, publishing 31 nodes' windows,
  diagnostics, the middleware);
- end-to-end latency from the block that completes a window (the first whose last sample is
  at or after the window's end) reaching this process on /rig/probes to that window's
  location update (p50, p99; `window_latencies`).

The offline baselines run twice: back to back (all blocks in one loop: warm caches) and paced
as live (a sleep of one block period between blocks, on the first 10 s): live blocks arrive
every 50 ms, and on these machines the same arithmetic costs two to five times the CPU after a
pause or after other work (its caches and branch predictors are cold; docs/topic_contract.md),
so the paced figures are the fair ones for the ROS overhead.
`--block-size N` sets the rig's samples per block (default 50, the rig node's) and the
offline blocks alike: per-message costs fall with larger blocks, the arithmetic does not.

`--speed-profile SPEC` gives the rig a speed profile (docs/speed_profile.md) and
`--monitor-config FILE` the bank and localiser a monitor config (a `schedule` range makes the
bank speed-scheduled, docs/speed_observers.md); the offline baseline uses both. With a
profile the observers' off-speed blocks and speed steps are reported too.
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
    parser.add_argument('--nuisances', default='',
                        choices=('', 'none', 'typical', 'severe', 'plant'),
                        help="the rig's real-machine nuisances preset (default: the simulation "
                             "config's, none in the packaged one)")
    parser.add_argument('--simulation-config', metavar='FILE', default='',
                        help="the rig node's simulation config (e.g. nuisances with their "
                             'machine and run seeds, crack element and depth)')
    parser.add_argument('--speed-profile', default='', metavar='SPEC',
                        help="the rig's speed profile: a constant in Hz, "
                             "'ramp:F0_HZ:F1_HZ:SECONDS' or a CSV file of t_s,speed_hz "
                             '(default: the rig config speed)')
    parser.add_argument('--block-size', type=int, default=50, metavar='N',
                        help="samples per rig block, the rig node's block_size (default 50: "
                             '20 blocks/s at 1 kHz)')
    parser.add_argument('--monitor-config', default='', metavar='FILE',
                        help='monitor config YAML for the bank and the localiser (e.g. with '
                             'a schedule speed_range_hz; default: the packaged monitor.yaml)')


PACED_S = 10.0   # rig time of the paced offline baseline [s]


def _monitor(args):
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    return load_monitor(args.monitor_config or None)


def _offline_cpu_s(args) -> dict:
    """Return `offline_cpu_s` of a simulated run of `--duration` (crack in element 16)."""
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.rig.simulator import CrackSpec
    from rotor_crack_monitor.core.rig.simulator import simulate
    from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile

    rig = load_rig()
    profile = SpeedProfile.parse(args.speed_profile) if args.speed_profile else None
    record = simulate(rig, CrackSpec(16, 0.4), args.duration, speed_profile=profile)
    return offline_cpu_s(record, rig, _monitor(args), args.block_size)


def offline_cpu_s(record, rig, monitor, block_size: int) -> dict:
    """
    CPU [s per s of rig time] of the offline monitor and of its bank on rig `record`.

    :param record: the rig data (`core.records.RigRecord`) of rig config `rig`, judged with
        `monitor` (`MonitorConfig`), in blocks of `block_size` samples [-].
    :return: {'monitor' | 'bank': (back to back, paced: one block period of sleep between
        blocks, on the first `PACED_S` of the record)}; monitor: the bank's input stream and
        its indicator windows (`core.monitor.stream.BankStream`, what the nodes and the
        offline commands run).
    """
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.monitor.scheduled import build_bank
    from rotor_crack_monitor.core.monitor.stream import BankStream

    bank = build_bank(build_model(rig), monitor)
    bank.warm_up()
    period_s = block_size * bank.sample_period_s
    duration_s = record.t_s.size * bank.sample_period_s
    all_blocks = list(record.blocks(block_size))
    paced_blocks = all_blocks[:max(1, int(round(min(PACED_S, duration_s) / period_s)))]

    stream = BankStream(bank, monitor.indicators, monitor.stream, monitor.health)   # as nodes

    def cpu_s(blocks, step, pause_s):
        stream.restart('new run')
        spent = 0.0
        for block in blocks:
            start = time.process_time()
            step(block)
            spent += time.process_time() - start
            time.sleep(pause_s)
        return spent / (len(blocks) * period_s)

    steps = {'bank': bank.update, 'monitor': stream.process}
    return {name: (cpu_s(all_blocks, step, 0.0), cpu_s(paced_blocks, step, period_s))
            for name, step in steps.items()}


def window_latencies(probe_arrival: dict, locations: list) -> list:
    """
    Latency [s] of each location update from the arrival of the block that completed its window.

    :param probe_arrival: {last sample time of a block [s] (rounded to 1 us): wall time [s]}.
    :param locations: [(wall time [s], row)], row[0] the window's end [s]. The completing block
        is the first whose last sample is at or after the window's end: the same block for
        windows in seconds (they end on block ends), a later sample of it for order-domain
        windows (they end anywhere in a block).
    """
    ends = np.array(sorted(probe_arrival))
    first = {}
    for wall, row in locations:
        first.setdefault(round(float(row[0]), 6), wall)
    out = []
    for t_end, wall in first.items():
        i = int(np.searchsorted(ends, t_end - 1e-7))
        if i < ends.size:
            out.append(wall - probe_arrival[ends[i]])
    return out


def run(args):
    """Run the graph, collect the numbers, print them; 0 when no block was dropped."""
    if args.duration < 4.0:
        raise ValueError('--duration must be >= 4 s (settling + one window)')
    if not 1 <= args.block_size <= 1000:
        raise ValueError('--block-size must be 1..1000 samples')
    launcher.ros_environment()
    common.print_header(NAME, DESCRIPTION)
    monitor = _monitor(args)   # fails early on a bad file
    n_candidates = len(monitor.candidates) or pg.N_CANDIDATES
    log_dir = tempfile.mkdtemp(prefix='rcm_bench_graph_')
    watch = pg.GraphWatch('bench_graph')
    mon_params = ({'monitor_config': str(Path(args.monitor_config).resolve())}
                  if args.monitor_config else {})
    loc_params = dict(mon_params)
    if args.baseline:
        loc_params['baseline'] = str(Path(args.baseline).resolve())
    procs = {'localiser': launcher.start_node('localiser', loc_params, log_dir),
             'observer_bank': launcher.start_node('observer_bank', mon_params, log_dir)}
    rig_params = {'duration_s': args.duration, 'rate': 1.0, 'block_size': args.block_size,
                  'wait_for_subscribers': 1}   # the bank (one subscription per stream)
    if args.nuisances:
        rig_params['nuisances'] = args.nuisances
    if args.simulation_config:
        rig_params['simulation_config'] = str(Path(args.simulation_config).resolve())
    if args.speed_profile:
        spec = args.speed_profile
        spec = str(Path(spec).resolve()) if Path(spec).is_file() else spec
        rig_params['speed_profile'] = "'" + spec.replace("'", "''") + "'"   # a YAML string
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
    dropped = watch.dropped_blocks(n_samples, args.block_size)
    latencies = window_latencies(watch.probe_arrival, watch.locations)
    live_cpu = (cpu1 - (cpu0 or cpu1)) / args.duration
    offline = _offline_cpu_s(args)
    print(f'  observers reporting: {len(processed)} of {n_candidates}; '
          f'dropped or rejected blocks: {dropped}')
    if args.speed_profile or monitor.schedule.enabled:
        sched = monitor.schedule
        bank = (f'scheduled over {list(sched.speed_range_hz)} Hz' if sched.enabled
                else 'fixed')
        print(f'  speed profile {args.speed_profile or "constant"}, bank {bank}: off-speed '
              f'blocks {max(watch.off_speed.values(), default=0)}, speed steps '
              f'{max(watch.speed_steps.values(), default=0)}, located windows '
              f'{len(watch.locations)}')
    print(f'  bank CPU live {live_cpu:.3f} s/s of rig time, blocks of {args.block_size} '
          'samples; offline on the same blocks:')
    for name, what in (('monitor', 'monitor (bank + indicator windows)'),
                       ('bank', 'observer bank alone')):
        back, paced = offline[name]
        print(f'    {what}: {back:.4f} s/s back to back, {paced:.4f} s/s paced as live; '
              f'live/offline {live_cpu / back:.1f}x, paced {live_cpu / paced:.1f}x')
    if latencies:
        p50, p99 = np.percentile(latencies, [50, 99]) * 1e3
        print(f'  latency block stamp -> location update: p50 {p50:.1f} ms, p99 {p99:.1f} ms '
              f'({len(latencies)} windows)')
    if watch.locations and watch.location_channels:
        col = {name: i for i, name in enumerate(watch.location_channels)}
        rows = np.array([r for _w, r in watch.locations])
        published = rows[rows[:, col['element']] > 0, col['element']].astype(int)
        print(f'  windows detected {int(rows[:, col["detected"]].sum())} of {len(rows)}; '
              f'location published (ERROR) in {published.size}'
              + (', elements (windows) ' + ', '.join(
                  f'{e} ({n})' for e, n in zip(*np.unique(published, return_counts=True)))
                 if published.size else ''))
    print(f'  logs: {log_dir}')
    ok = len(processed) == n_candidates and dropped == 0
    return 0 if ok else 1
