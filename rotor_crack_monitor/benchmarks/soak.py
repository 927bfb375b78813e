# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Soak: the whole graph (rig, 31-observer bank, localiser, recorder) at real time for a long run.

`rotor-crack-monitor bench soak [--duration 600] [--sample-period 5]` runs the rig at rate 1
(the default rate: 1 kHz in 50-sample blocks) with a 40 % crack in element 16, the bank, the
localiser and the recorder as processes (`_process_graph`, shared with `bench graph`), and
reports:

- dropped blocks: rig blocks some observer did not process or rejected (the observers'
  /diagnostics counters), and rig blocks missing from the recorded bag;
- CPU per node [s of CPU per s of wall time], early (first quarter after warm-up) and late
  (last quarter): the late/early ratio is the drift against the run's own early baseline;
- memory: RSS per node from /proc every `--sample-period`; growth from the end of warm-up
  to the end [MB] and the slope of a straight-line fit [MB/h]; flat when the growth is at most
  `FLAT_MB` or `FLAT_FRACTION` of the warm-up RSS (allocator noise; a leak of one block per
  window would be 1 MB per 10 minutes per observer, and grows steadily);
- indicator drift: the detector statistic (max over candidates) and the localiser's scores
  per window, last tenth against the first tenth of the run (relative change), and whether the
  located element ever changed. On a constant-speed rig the steady state is periodic, so any
  drift is numerical or a bug.

Exit 0 when no block was dropped and memory is flat. Warm-up: the first `WARMUP_S` of wall
time (imports, numba, first windows) are excluded from the memory and CPU baselines.
"""

import tempfile
import time

import numpy as np

from rotor_crack_monitor import launcher
from rotor_crack_monitor.benchmarks import _process_graph as pg
from rotor_crack_monitor.benchmarks import common

NAME = 'soak'
DESCRIPTION = 'whole graph at real time for a long run: drops, CPU per node, memory, drift'
WARMUP_S = 20.0        # wall time excluded from the baselines [s]
FLAT_MB = 3.0          # RSS growth after warm-up counted as flat [MB]
FLAT_FRACTION = 0.02   # ... or as a fraction of the warm-up RSS [-]


def add_arguments(parser):
    """Add the benchmark's options."""
    parser.add_argument('--duration', type=float, default=600.0, metavar='S',
                        help='rig time [s] at real time (default 600 = 10 minutes)')
    parser.add_argument('--sample-period', type=float, default=5.0, metavar='S',
                        help='period of the CPU and memory samples [s] (default 5)')


def _fit_slope(t_s, y):
    """Return the least-squares slope dy/dt of samples (t_s, y) (0 for fewer than 2)."""
    if len(t_s) < 2:
        return 0.0
    return float(np.polyfit(np.asarray(t_s) - t_s[0], np.asarray(y, float), 1)[0])


def memory_report(t_s, rss):
    """
    Return (growth [MB], slope [MB/h], flat) of RSS samples after warm-up.

    :param t_s: (m,) wall times since the start [s]; rss: (m,) RSS [B].
    """
    t_s, rss = np.asarray(t_s, float), np.asarray(rss, float) / 1e6
    keep = t_s >= WARMUP_S
    if keep.sum() < 2:
        return 0.0, 0.0, True
    t_k, r_k = t_s[keep], rss[keep]
    growth = float(r_k[-1] - r_k[0])
    slope = _fit_slope(t_k, r_k) * 3600.0
    return growth, slope, growth <= max(FLAT_MB, FLAT_FRACTION * r_k[0])


def drift_report(rows, names):
    """
    Return {quantity: relative change, last tenth vs first tenth} and the located elements.

    :param rows: (w, k) location rows in window order; names: their column names.
    """
    rows = np.asarray(rows, float)
    tenth = max(1, rows.shape[0] // 10)
    first, last = rows[:tenth], rows[-tenth:]
    out = {}
    i = names.index('statistic_max')
    ref = np.median(first[:, i])
    out['statistic_max'] = float((np.median(last[:, i]) - ref) / ref)
    s0 = names.index('score_01') if 'score_01' in names else None
    if s0 is not None:
        out['scores (max abs change)'] = float(np.max(np.abs(
            np.median(last[:, s0:], axis=0) - np.median(first[:, s0:], axis=0))))
    elements = sorted({int(e) for e in rows[:, names.index('element')]})
    return out, elements


def run(args):
    """Run the soak; print the report; return 0 when nothing dropped and memory is flat."""
    from rotor_crack_monitor.io import bag as bagio

    if args.duration < WARMUP_S + 10.0:
        raise ValueError(f'--duration must be >= {WARMUP_S + 10.0:g} s (warm-up + 10 s)')
    if args.sample_period <= 0:
        raise ValueError('--sample-period must be > 0')
    launcher.ros_environment()
    common.print_header(NAME, DESCRIPTION)
    log_dir = tempfile.mkdtemp(prefix='rcm_bench_soak_')
    watch = pg.GraphWatch('bench_soak')
    procs = {'localiser': launcher.start_node('localiser', {}, log_dir),
             'observer_bank': launcher.start_node('observer_bank', {}, log_dir),
             'recorder': launcher.start_node(
                 'recorder', {'output_dir': log_dir, 'bag_name': 'soak', 'topics': ['/rig/*']},
                 log_dir)}
    # the bank and the recorder on every rig stream
    rig_params = {'duration_s': args.duration, 'rate': 1.0, 'wait_for_subscribers': 2}
    procs['rig'] = launcher.start_node('rig', rig_params, log_dir)
    samples = {name: [] for name in procs}   # (wall since start [s], cpu [s], rss [B])
    t_start = None
    try:
        next_sample = 0.0
        while procs['rig'].poll() is None:
            watch.spin(0.1)
            if t_start is None:
                if not watch.probe_arrival:
                    continue
                t_start = time.monotonic()
            now = time.monotonic() - t_start
            if now >= next_sample:
                next_sample += args.sample_period
                for name, p in procs.items():
                    if p.poll() is None:
                        samples[name].append((now, pg.cpu_s(p.pid), pg.rss_bytes(p.pid)))
        watch.spin(3.0)   # last windows and diagnostics
    finally:
        launcher.stop_all(procs)
        watch.close()
    n_samples = int(round(args.duration * 1000.0))
    n_blocks = -(-n_samples // 50)
    dropped = watch.dropped_blocks(n_samples)
    try:
        recorded = sum(1 for m in bagio.read_raw(f'{log_dir}/soak', ['/rig/probes']))
    except bagio.BagError as exc:
        print(f'  recorded bag unreadable: {exc}')
        recorded = 0
    print(f'  rig: {args.duration:g} s at real time, {n_blocks} blocks per stream')
    print(f'  observers reporting: {len(watch.processed)} of {pg.N_CANDIDATES}; dropped or '
          f'rejected blocks: {dropped}; recorder: {recorded} of {n_blocks} probe blocks')
    flat_all = True
    print(f'  {"node":<14} {"CPU early":>10} {"CPU late":>10} {"late/early":>10} '
          f'{"RSS warm":>9} {"RSS end":>8} {"growth":>8} {"slope":>9}  memory')
    for name, rows in samples.items():
        rows = np.array(rows)
        if rows.shape[0] < 4:
            print(f'  {name:<14} too few samples ({rows.shape[0]})')
            continue
        t, cpu, rss = rows[:, 0], rows[:, 1], rows[:, 2]
        after = t >= WARMUP_S
        t_a, cpu_a = t[after], cpu[after]
        q = max(2, t_a.size // 4)
        early = _fit_slope(t_a[:q], cpu_a[:q])
        late = _fit_slope(t_a[-q:], cpu_a[-q:])
        growth, slope, flat = memory_report(t, rss)
        flat_all &= flat
        warm = rss[after][0] / 1e6 if after.any() else rss[0] / 1e6
        ratio = late / early if early > 0 else float('nan')
        print(f'  {name:<14} {early:10.3f} {late:10.3f} {ratio:10.2f} {warm:8.1f}M '
              f'{rss[-1] / 1e6:7.1f}M {growth:+7.2f}M {slope:+7.1f}M/h  '
              f'{"flat" if flat else "GROWING"}')
    if len(watch.locations) >= 2:
        rows = np.array([row for _wall, row in watch.locations])
        drift, elements = drift_report(rows, watch.location_channels)
        print(f'  windows located: {rows.shape[0]}; located elements: {elements}')
        for key, value in drift.items():
            print(f'  indicator drift, last vs first tenth: {key} {value:+.3e}')
    else:
        print('  fewer than two windows located: no drift measured')
    print(f'  logs and bag: {log_dir}')
    ok = (len(watch.processed) == pg.N_CANDIDATES and dropped == 0 and flat_all
          and recorded == n_blocks)
    print(f'  verdict: {"zero dropped blocks, flat memory" if ok else "FAILED"}')
    return 0 if ok else 1
