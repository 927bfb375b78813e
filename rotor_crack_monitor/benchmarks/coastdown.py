# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: detection and location of 0.2 cracks in coast-downs, against healthy coast-downs.

``rotor-crack-monitor bench coastdown [--out DIR] [--elements ...] [--passes 3]`` simulates
the rig with the ``typical`` nuisances (one machine: its runout and probe gains from one
machine seed; every run its own noise, drift and jitter seeds) coasting down 35 -> 12 Hz in
60 s (``--profile``), and runs the speed-scheduled bank with order-domain windows
(``config/monitor.yaml`` with ``schedule.speed_range_hz`` [11, 36] and 32-revolution windows
every 16 revolutions, written to ``monitor.json`` in the output):

1. ``--passes`` healthy coast-downs -> `core.monitor.learn.learn_from_windows`, as
   ``calibrate --leave-out-not-ok`` learns (the baseline, ``baseline.json``);
2. one more healthy coast-down (other seeds): the false alarms;
3. one coast-down per element with a crack of ``--depth`` (0.2), judged window by window as
   the live localiser does (`core.monitor.judge.Judge`): *detected* when the alarm
   persists for ``danger_windows`` (5) consecutive windows (ERROR), *located* when the
   location published from the first ERROR on is within one element of the crack in at least
   half of the ERROR windows.

Output: ``summary.json``, ``windows.csv`` (every judged window of every run), ``summary.md``
and ``coastdown.png`` (statistic and located element against speed for every crack).
"""

import concurrent.futures
import csv
import dataclasses
import multiprocessing
from pathlib import Path
import time

import numpy as np

from rotor_crack_monitor.benchmarks import common
from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.monitor import baseline as baselines

NAME = 'coastdown'
DESCRIPTION = ('0.2 cracks in 35 -> 12 Hz coast-downs with typical nuisances: detection and '
               'location against healthy coast-downs')
MACHINE_SEED = 11
_CTX = {}


def monitor_config(base):
    """Return the benchmark's monitor: scheduled 11-36 Hz bank, 32-revolution windows."""
    return dataclasses.replace(
        base, schedule=dataclasses.replace(base.schedule, speed_range_hz=(11.0, 36.0)),
        indicators=dataclasses.replace(base.indicators, window_revolutions=32.0,
                                       hop_revolutions=16.0))


def _context():
    """Rig, monitor, bank and maps of this process (built once per worker)."""
    if not _CTX:
        from rotor_crack_monitor.core.model.assembly import build_model
        from rotor_crack_monitor.core.model.config import load_rig
        from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
        from rotor_crack_monitor.core.monitor.settings import load_monitor
        from rotor_crack_monitor.core.rig import simulator

        rig = load_rig()
        model = build_model(rig)
        monitor = monitor_config(load_monitor())
        _CTX.update(rig=rig, model=model, monitor=monitor,
                    offline=OfflineMonitor.build(model, monitor),
                    sim_cfg=simulator.load_simulation())
    return _CTX


def run_job(job: dict) -> dict:
    """Simulate one coast-down and run the bank; return its windows' indicators."""
    from rotor_crack_monitor.core.rig import nuisances
    from rotor_crack_monitor.core.rig import simulator
    from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile

    ctx = _context()
    start = time.perf_counter()
    nz = dataclasses.replace(nuisances.preset('typical'), seed=job['seed'],
                             machine_seed=MACHINE_SEED)
    settings = dataclasses.replace(ctx['sim_cfg'].settings, noise_std_m=0.0)
    profile = SpeedProfile.parse(job['profile'])
    rec = simulator.simulate(ctx['rig'], simulator.CrackSpec(job['element'], job['depth']),
                             job['duration_s'], ctx['sim_cfg'].waveforms(ctx['rig']), settings,
                             nuisances=nz, speed_profile=profile)
    return {**job, 'windows': ctx['offline'].windows(rec),
            'wall_s': time.perf_counter() - start}


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--out', default='out/coastdown', help='output folder')
    parser.add_argument('--elements', type=int, nargs='+', default=list(range(9, 31)),
                        help='cracked elements (default 9..30: between the bearings)')
    parser.add_argument('--depth', type=float, default=0.2, help='crack depth [-]')
    parser.add_argument('--passes', type=int, default=3,
                        help='healthy coast-downs the baseline is learned from (>= 2)')
    parser.add_argument('--profile', default='ramp:35:12:60', help='speed profile')
    parser.add_argument('--duration', type=float, default=62.0, metavar='S',
                        help='record length [s] (the profile holds its last speed after)')
    parser.add_argument('--workers', type=int, default=2, help='processes (default 2)')


def judge(runs, baseline, ctx) -> list:
    """Judge every window of `runs` against `baseline`; rows (dicts) per window."""
    rows = []
    for run in runs:
        judge_ = ctx['offline'].judge(ctx['rig'], baseline)   # the live localiser's judge
        for v in (v for ind in run['windows'] for v in judge_.add(ind)):
            rows.append({'run': run['name'], 'element': run['element'],
                         'depth': run['depth'], 't_end_s': v.t_end_s,
                         'speed_hz': v.speed_rad_s / (2 * np.pi), 'judged': int(v.judged),
                         'statistic': v.statistic, 'threshold': v.threshold,
                         'detected': int(v.detected), 'error': int(v.error),
                         'top_element': v.location.top_element if v.judged else None,
                         'position_m': v.location.position_m if v.judged else None,
                         'confidence': v.location.confidence if v.judged else None})
    return rows


def summarise(rows, elements, depth, model) -> dict:
    """
    Return detection (ERROR) and location per run, and the acceptance fractions.

    error_m_median [m]: the median distance of the ERROR windows' located positions from the
    cracked element's midpoint (`model`: the RotorModel).
    """
    out = {'runs': []}
    for name in dict.fromkeys(r['run'] for r in rows):
        rr = [r for r in rows if r['run'] == name]
        err = [r for r in rr if r['error']]
        el = rr[0]['element']
        cracked = rr[0]['depth'] > 0
        within = [abs(r['top_element'] - el) <= 1 for r in err]
        # located position [m] against the cracked element's midpoint
        errors_m = ([abs(r['position_m'] - model.element_midpoint_m(el)) for r in err]
                    if cracked else [])
        out['runs'].append({
            'run': name, 'element': el if cracked else 0, 'windows': len(rr),
            'judged': sum(r['judged'] for r in rr),
            'detected_windows': sum(r['detected'] for r in rr),
            'error_windows': len(err),
            'first_error_speed_hz': err[0]['speed_hz'] if err else None,
            'located_fraction': float(np.mean(within)) if within else None,
            'located': bool(within) and float(np.mean(within)) >= 0.5,
            'error_m_median': float(np.median(errors_m)) if cracked and err else None,
            'max_statistic': max(r['statistic'] for r in rr if r['judged']),
            'threshold': next((r['threshold'] for r in rr if r['judged']), None)})
    cracked = [r for r in out['runs'] if r['element']]
    healthy = [r for r in out['runs'] if not r['element']]
    out['detected_fraction'] = float(np.mean([r['error_windows'] > 0 for r in cracked]))
    out['located_fraction'] = float(np.mean([r['located'] for r in cracked]))
    out['healthy_error_windows'] = sum(r['error_windows'] for r in healthy)
    out['healthy_detected_windows'] = sum(r['detected_windows'] for r in healthy)
    out['healthy_windows'] = sum(r['judged'] for r in healthy)
    out['depth'] = depth
    return out


def markdown(summary) -> str:
    """Return the per-run table (markdown)."""
    lines = ['| run | element | windows judged | detected windows | ERROR windows | '
             'first ERROR at [Hz] | ERROR windows located within 1 | median error [mm] | '
             'max statistic (threshold) |', '|---|---|---|---|---|---|---|---|---|']
    for r in summary['runs']:
        first = '' if r['first_error_speed_hz'] is None else f'{r["first_error_speed_hz"]:.1f}'
        loc = '' if r['located_fraction'] is None else f'{100 * r["located_fraction"]:.0f} %'
        err = '' if r['error_m_median'] is None else f'{1e3 * r["error_m_median"]:.0f}'
        lines.append(f'| {r["run"]} | {r["element"] or "-"} | {r["judged"]} | '
                     f'{r["detected_windows"]} | {r["error_windows"]} | {first} | {loc} | {err} | '
                     f'{r["max_statistic"]:.0f} ({r["threshold"]:.1f}) |')
    lines += ['', f'Cracks of depth {summary["depth"]:g} detected (ERROR): '
              f'{100 * summary["detected_fraction"]:.0f} %; located within one element: '
              f'{100 * summary["located_fraction"]:.0f} %. Healthy: '
              f'{summary["healthy_detected_windows"]} detected windows of '
              f'{summary["healthy_windows"]}, {summary["healthy_error_windows"]} ERROR.']
    return '\n'.join(lines)


def plot(path: Path, rows, summary):
    """Statistic and located element against speed, one panel per cracked run."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    runs = [r for r in summary['runs'] if r['element']]
    n = len(runs)
    cols = 4
    fig, axes = plt.subplots(-(-n // cols), cols, figsize=(16, 2.6 * -(-n // cols)),
                             squeeze=False, sharex=True)
    for ax, run in zip(axes.ravel(), runs):
        rr = [r for r in rows if r['run'] == run['run'] and r['judged']]
        s = [r['speed_hz'] for r in rr]
        ax.semilogy(s, [max(r['statistic'], 1e-2) for r in rr], 'k.-', lw=0.8)
        ax.axhline(rr[0]['threshold'], color='r', lw=0.8)
        ax.set_title(f'element {run["element"]}', fontsize=9)
        ax2 = ax.twinx()
        ax2.plot(s, [r['top_element'] for r in rr], 'b.', ms=3)
        ax2.axhline(run['element'], color='b', lw=0.5, ls=':')
        ax2.set_ylim(0, 32)
    axes[0, 0].invert_xaxis()   # shared: once for all; a coast-down's time runs right
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    fig.supxlabel('shaft speed [Hz] (coast-down: time runs right)')
    fig.supylabel('glr [-] (black; red: threshold); located element (blue)')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def run(args):
    """Run the benchmark; print the table; 0 when every run finished."""
    from rotor_crack_monitor.core.monitor import learn

    if args.passes < 2:
        raise ValueError('--passes must be >= 2 (a transient baseline needs two healthy '
                         'passes at least)')
    common.print_header(NAME, DESCRIPTION)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = {'profile': args.profile, 'duration_s': args.duration}
    jobs = [{**base, 'name': f'healthy_{i}', 'element': 16, 'depth': 0.0, 'seed': 100 + i,
             'role': 'learn'} for i in range(args.passes)]
    jobs.append({**base, 'name': 'healthy_test', 'element': 16, 'depth': 0.0, 'seed': 200,
                 'role': 'test'})
    jobs += [{**base, 'name': f'crack_{e:02d}', 'element': e, 'depth': args.depth,
              'seed': 300 + e, 'role': 'test'} for e in args.elements]
    t0 = time.perf_counter()
    results = {}
    with concurrent.futures.ProcessPoolExecutor(
            max(1, args.workers), mp_context=multiprocessing.get_context('spawn')) as pool:
        futures = {pool.submit(run_job, j): j['name'] for j in jobs}
        for i, fut in enumerate(concurrent.futures.as_completed(futures), 1):
            res = fut.result()
            results[res['name']] = res
            print(f'  [{i}/{len(jobs)}] {res["name"]}: {len(res["windows"])} windows, '
                  f'{res["wall_s"]:.0f} s', flush=True)
    sim_wall = time.perf_counter() - t0
    ctx = _context()
    monitor = ctx['monitor']
    offline = ctx['offline']
    learn_runs = [j['name'] for j in jobs if j['role'] == 'learn']
    t1 = time.perf_counter()
    # as calibrate learns, with --leave-out-not-ok: from 35 Hz the probes read beyond their
    # 2 mm linear range near the critical speed (docs/channel_health.md), windows the judge
    # does not judge either
    cal = learn.learn_from_windows([results[n]['windows'] for n in learn_runs], offline,
                                   monitor, ctx['rig'], learn_runs, leave_out_not_ok=True)
    for warning in cal.warnings:
        print(f'  warning: {warning}')
    baseline = cal.baseline
    baseline.save(out / 'baseline.json')
    jsonsafe.write(out / 'monitor.json', baselines.fingerprint(ctx['rig'], monitor)[1],
                   indent=1)
    learn_s = time.perf_counter() - t1
    tests = [results[j['name']] for j in jobs if j['role'] == 'test']
    rows = judge(tests, baseline, ctx)
    summary = summarise(rows, args.elements, args.depth, ctx['model'])
    summary.update(passes=args.passes, profile=args.profile, threshold=baseline.thresholds,
                   floor_dof=baseline.floor_dof,
                   speed_scatter_hz=baseline.speed_scatter_hz.tolist(),
                   simulate_wall_s=sim_wall, learn_wall_s=learn_s,
                   judge_wall_s=time.perf_counter() - t1 - learn_s)
    with open(out / 'windows.csv', 'w', newline='') as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    jsonsafe.write(out / 'summary.json', summary, indent=1)
    table = markdown(summary)
    (out / 'summary.md').write_text(table + '\n')
    plot(out / 'coastdown.png', rows, summary)
    print(table)
    print(f'  baseline: {args.passes} healthy passes, glr threshold '
          f'{baseline.thresholds["glr"]:.1f}, learned in {learn_s:.0f} s; wrote {out}/')
    return 0
