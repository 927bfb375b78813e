# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The monitor on a realistic machine: learned baseline, false alarms, crack growth.

Per nuisance preset (`core.rig.nuisances`: runout, sensitivity error, white + 1/f noise the
monitor is not told, shaft asymmetry, misalignment, unbalance drift, speed jitter), on one
simulated *machine* (its runout and probe gains drawn from one machine seed):

1. calibration: ``--calibration-min`` minutes of a healthy run (its own noise seed) ->
   `core.monitor.learn.learn_from_windows`, exactly as ``rotor-crack-monitor calibrate``;
2. healthy monitoring: ``--hours`` of healthy running against that baseline, as independent
   15-minute runs of the same machine (other noise, drift and jitter seeds; each starts from
   its steady state; runs of this length spread over the workers), every window judged as the
   live localiser judges it: raw detections per window, locations published (only when the
   persistence rule holds), ERROR alarms;
3. crack growth: at each of ``--positions`` a run of ``--growth-min`` minutes in which the
   depth grows linearly from 0 to ``--depth-final``: the depth at the first raw detection and
   at the first ERROR, the depth from which the location stays within one element, and the
   confident wrong answers (confidence >= 0.9, more than one element off).

Every window is judged by the live localiser's judge (`core.monitor.judge.Judge`): ERROR
after ``judge.danger_windows`` consecutive detected windows; a location (element) is
published only then. Its healthy rate is derived in docs/real_machines.md#alarm-rate:
windows t, t + 2 s, t + 4 s of a run of 5 are disjoint (2 s windows every 1 s), so under the
null they exceed independently and P(ERROR) <= alpha^3 per window.

Output (``--out``): ``baseline_<preset>.json`` (the learned baseline, as ``calibrate`` writes
it), ``jobs.jsonl`` (each job's result as it finishes, kept if the run dies; ``--resume``
reuses them), ``summary.json`` (with, over the healthy windows, the kinds of change named
and of reason for a window not judged, and in how many windows), ``windows_<preset>.csv``
(every growth window),
``realistic_<preset>.png`` (statistic and location against time with the depth) and a markdown
table (also printed). Ratios: the wall time of each job against the rig time it simulates (x
real time), measured in the same run.
"""

import collections
import concurrent.futures
import csv
import dataclasses
import json
import multiprocessing
from pathlib import Path
import re
import time

import numpy as np

from rotor_crack_monitor.core import jsonsafe

NAME = 'realistic'
DESCRIPTION = ('learned baseline on a machine with runout, noise, asymmetry, drift and jitter: '
               'false alarms over hours, crack growth along the span')
DEFAULT_POSITIONS = (9, 12, 15, 18, 21, 24, 27, 30)   # elements between the bearings (8, 32)
CHUNK_S = 60.0          # rig time simulated and judged per step [s]
HEALTHY_JOB_S = 900.0   # healthy monitoring is run as independent runs of this length [s]
CONFIDENT = 0.9         # confidence of a "confident" answer [-]


@dataclasses.dataclass(frozen=True)
class Job:
    """One simulated run: what kind, which machine and noise, how long."""

    kind: str               # 'calibrate' | 'healthy' | 'growth'
    preset: str
    machine_seed: int
    run_seed: int
    duration_s: float
    element: int = 16
    depth_final: float = 0.0


_CTX = {}


def _context(config=None):
    """Per process: rig, monitor (`config`: its YAML, None: the default), model, bank, ..."""
    if _CTX.get('config', config) != config:
        _CTX.clear()
    if not _CTX:
        from rotor_crack_monitor.core.model.assembly import build_model
        from rotor_crack_monitor.core.model.config import load_rig
        from rotor_crack_monitor.core.monitor import change
        from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
        from rotor_crack_monitor.core.monitor.settings import load_monitor
        from rotor_crack_monitor.core.rig import simulator

        rig, monitor = load_rig(), load_monitor(config)
        model = build_model(rig)
        offline = OfflineMonitor.build(model, monitor)
        _CTX.update(config=config, rig=rig, monitor=monitor, model=model, offline=offline,
                    sim_cfg=simulator.load_simulation(),
                    matched=change.matched_localiser(model, offline.bank.designs, monitor,
                                                     offline.window_samples,
                                                     offline.design_speed_rad_s))
    return _CTX


def _simulator(job: Job):
    from rotor_crack_monitor.core.rig import nuisances
    from rotor_crack_monitor.core.rig import simulator

    ctx = _CTX   # built by run_job with its monitor settings
    nz = dataclasses.replace(nuisances.preset(job.preset), seed=job.run_seed,
                             machine_seed=job.machine_seed)
    growth = None
    crack = simulator.CrackSpec(element=job.element, depth=0.0)
    if job.kind == 'growth':
        growth = simulator.CrackGrowth(final_depth=job.depth_final, duration_s=job.duration_s)
    settings = dataclasses.replace(ctx['sim_cfg'].settings, noise_std_m=0.0)
    return simulator.RigSimulator(ctx['rig'], crack, ctx['sim_cfg'].waveforms(ctx['rig']),
                                  settings,
                                  nuisances=nz, growth=growth)


def _stream(job: Job, sim):
    """Yield the complete windows (`Indicators`) of the run, the bank running throughout."""
    ctx = _CTX   # built by run_job with its monitor settings
    n_total = int(round(job.duration_s * sim.settings.sample_rate_hz))
    chunk = int(round(CHUNK_S * sim.settings.sample_rate_hz))

    def chunks():
        done = 0
        while done < n_total:
            rec = sim.advance(min(chunk, n_total - done))
            done += len(rec)
            yield rec
    yield from ctx['offline'].iter_windows(chunks())


def run_job(job: Job, baseline_dict=None, config=None) -> dict:
    """Run one job in this process (`config`: monitor YAML); return its result (JSON-ready)."""
    from rotor_crack_monitor.core.monitor import baseline as baselines
    from rotor_crack_monitor.core.monitor import learn

    ctx = _context(config)
    start = time.perf_counter()
    sim = _simulator(job)
    offline = ctx['offline']
    if job.kind == 'calibrate':   # as calibrate learns (its refusals included)
        cal = learn.learn_from_windows(
            [list(_stream(job, sim))], offline, ctx['monitor'], ctx['rig'],
            [f'bench realistic {job.preset} machine {job.machine_seed}'], job.duration_s,
            matched=ctx['matched'])
        return {'job': dataclasses.asdict(job), 'baseline': cal.baseline.to_dict(),
                'wall_s': time.perf_counter() - start}
    base = baselines.LearnedBaseline.from_dict(baseline_dict)
    judge = offline.judge(ctx['rig'], base, ctx['matched'])   # the live localiser's judge
    rows, errors, named, not_judged = [], 0, collections.Counter(), collections.Counter()
    for ind in _stream(job, sim):
        for v in judge.add(ind):
            errors += int(v.error and v.streak == judge.danger_windows)   # a new ERROR alarm
            named.update({_kind(c) for c in v.changes})    # once per window
            if not v.judged:
                not_judged[_kind(v.reason)] += 1
            t = v.t_end_s
            stats = v.statistics
            rows.append({'t_s': t, 'depth': float(sim.depth_at(t)), 'detected': int(v.detected),
                         'error': int(v.error), 'glr': stats.get('glr'),
                         'hotelling': stats.get('hotelling'), 't1x': stats.get('t1x'),
                         'top_element': v.location.top_element if v.judged else None,
                         'position_m': v.location.position_m if v.judged else None,
                         'confidence': v.location.confidence if v.judged else None,
                         'judged': int(v.judged)})
    out = {'job': dataclasses.asdict(job), 'n_windows': len(rows),
           'judged_windows': int(sum(r['judged'] for r in rows)),
           'raw_detections': int(sum(r['detected'] for r in rows)),
           'error_alarms': errors, 'wall_s': time.perf_counter() - start,
           'thresholds': base.thresholds,
           'changes_named': dict(named.most_common()),        # windows naming each kind
           'not_judged_reasons': dict(not_judged.most_common())}
    if job.kind == 'healthy':
        out['locations_published'] = int(sum(r['error'] for r in rows))
        out['max_glr'] = max((float(r['glr']) for r in rows if r['judged']), default=None)
        out['hotelling_detections'] = int(sum(r['judged'] and r['hotelling']
                                              > base.thresholds['hotelling'] for r in rows))
    else:
        out.update(growth_metrics(rows, job.element,
                                  ctx['model'].element_midpoint_m(job.element)))
        out['rows'] = rows
    return out


def _kind(text: str) -> str:
    """Return a change's or reason's kind: its words before the first number."""
    return re.split(r'\s[-+(]?\d', text, maxsplit=1)[0]


def growth_metrics(rows, element: int, position_m: float) -> dict:
    """
    Depths at first detection / first ERROR / stable location; confident wrong answers.

    error_m_from_0.35: the median distance [m] of the ERROR windows' located positions from
    the crack at `position_m` [m] (its element's midpoint), over the windows from depth 0.35.
    """
    def first(key):
        hit = [r['depth'] for r in rows if r[key]]
        return hit[0] if hit else None
    ok = [bool(r['error']) and abs(r['top_element'] - element) <= 1 for r in rows]
    stable = None
    for i in range(len(rows) - 1, -1, -1):   # earliest depth after which every window is ok
        if not ok[i]:
            break
        stable = rows[i]['depth']
    wrong = sum(1 for r in rows if r['error'] and r['confidence'] >= CONFIDENT
                and abs(r['top_element'] - element) > 1)
    late = [abs(r['position_m'] - position_m) for r in rows if r['error'] and r['depth'] >= 0.35]
    return {'depth_first_detection': first('detected'), 'depth_first_error': first('error'),
            'depth_located_from': stable, 'confident_wrong_windows': int(wrong),
            'error_m_from_0.35': float(np.median(late)) if late else None}


def add_arguments(parser):
    """Add this benchmark's options."""
    parser.add_argument('--presets', default='typical,severe',
                        help='nuisance presets, comma separated (default typical,severe)')
    parser.add_argument('--hours', type=float, default=1.0,
                        help='healthy monitoring per preset [h] (default 1)')
    parser.add_argument('--calibration-min', type=float, default=10.0,
                        help='healthy calibration record [min] (default 10)')
    parser.add_argument('--growth-min', type=float, default=30.0,
                        help='crack-growth run length [min] (default 30)')
    parser.add_argument('--depth-final', type=float, default=0.4,
                        help='depth at the end of the growth runs [-] (default 0.4)')
    parser.add_argument('--positions', default=','.join(map(str, DEFAULT_POSITIONS)),
                        help='cracked elements of the growth runs (default: 8 between the '
                             'bearings)')
    parser.add_argument('--machine-seed', type=int, default=11,
                        help='seed of the machine (runout, probe gains)')
    parser.add_argument('--workers', type=int, default=2, help='processes (default 2)')
    parser.add_argument('--out', default='bench_out/realistic', help='output directory')
    parser.add_argument('--config', default=None, metavar='YAML',
                        help='monitor settings to judge with (default config/monitor.yaml), '
                             'e.g. one with change.nuisances [probe_gain]')
    parser.add_argument('--resume', action='store_true',
                        help='reuse the jobs an earlier run in --out finished (its jobs.jsonl) '
                             'and run only the others')


def _finished_jobs(path: Path) -> dict:
    """{Job: result} of the jobs an earlier run finished (`jobs.jsonl`; a cut line skipped)."""
    found = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                result = json.loads(line)
                found[Job(**result['job'])] = result
            except (ValueError, KeyError, TypeError):
                continue
    return found


def _pool(workers):
    return concurrent.futures.ProcessPoolExecutor(
        max(1, workers), mp_context=multiprocessing.get_context('spawn'))


def _fmt(x, spec='.3f'):
    return '-' if x is None else format(x, spec)


def summarise(preset, healthy, growth, alpha, hours) -> dict:
    """Aggregate one preset's results (JSON-ready)."""
    # windows not judged (outside the baseline's envelope, a NOT OK channel) are no false
    # alarm and no test: the rate is per judged window (results stored before this counted
    # every window: judged_windows absent)
    n = sum(h.get('judged_windows', h['n_windows']) for h in healthy)
    raw = sum(h['raw_detections'] for h in healthy)
    between = list(growth)
    det_ok = [g for g in between if g['depth_first_error'] is not None
              and g['depth_first_error'] <= 0.25]
    loc_ok = [g for g in between if g['depth_located_from'] is not None
              and g['depth_located_from'] <= 0.35]
    return {
        'preset': preset, 'healthy_hours': hours, 'healthy_windows_judged': n,
        'healthy_windows': sum(h['n_windows'] for h in healthy),
        'false_alarm_rate_per_window': raw / n if n else None,
        'configured_rate_per_window': alpha,
        'raw_false_alarms_per_hour': raw / hours if hours else None,
        'hotelling_false_alarm_rate_per_window':
            sum(h['hotelling_detections'] for h in healthy) / n if n else None,
        'error_alarms_healthy': sum(h['error_alarms'] for h in healthy),
        'locations_published_healthy': sum(h['locations_published'] for h in healthy),
        'healthy_changes_named': _tally(h.get('changes_named', {}) for h in healthy),
        'healthy_not_judged_reasons': _tally(h.get('not_judged_reasons', {}) for h in healthy),
        'growth': [{k: g[k] for k in ('depth_first_detection', 'depth_first_error',
                                      'depth_located_from', 'confident_wrong_windows',
                                      'error_m_from_0.35')}
                   | {'element': g['job']['element']} for g in growth],
        'detected_by_0.25': f'{len(det_ok)}/{len(between)}',
        'located_from_0.35': f'{len(loc_ok)}/{len(between)}',
    }


def _tally(counts) -> dict:
    """Return the sum of {kind: windows} dicts, most frequent first."""
    total = collections.Counter()
    for c in counts:
        total.update(c)
    return dict(total.most_common())


def markdown(summaries) -> str:
    """Return the README table of the summaries."""
    lines = ['| preset | healthy h | healthy windows judged | false alarms / judged window '
             '(configured) | ERROR alarms | locations while healthy | detected by 0.25 | '
             'located from 0.35 | confident wrong windows |',
             '|---|---|---|---|---|---|---|---|---|']
    for s in summaries:
        wrong = sum(g['confident_wrong_windows'] for g in s['growth'])
        judged = s.get('healthy_windows_judged', s['healthy_windows'])
        lines.append(
            f'| {s["preset"]} | {s["healthy_hours"]:g} | {judged} of {s["healthy_windows"]} | '
            f'{_fmt(s["false_alarm_rate_per_window"], ".2e")} '
            f'({s["configured_rate_per_window"]:.0e}) | {s["error_alarms_healthy"]} | '
            f'{s["locations_published_healthy"]} | {s["detected_by_0.25"]} | '
            f'{s["located_from_0.35"]} | {wrong} |')
    lines += ['', '| preset | element | depth at first detection | at first ERROR | '
              'located within one element from | median error from 0.35 [mm] |',
              '|---|---|---|---|---|---|']
    for s in summaries:
        for g in s['growth']:
            err = g['error_m_from_0.35']
            lines.append(f'| {s["preset"]} | {g["element"]} | '
                         f'{_fmt(g["depth_first_detection"])} | {_fmt(g["depth_first_error"])}'
                         f' | {_fmt(g["depth_located_from"])} | '
                         f'{"-" if err is None else f"{1e3 * err:.0f}"} |')
    for s in summaries:   # what the nuisances explained, and why windows were not judged
        for key, title in (('healthy_changes_named', 'changes named'),
                           ('healthy_not_judged_reasons', 'not judged')):
            counts = s.get(key) or {}
            if counts:
                lines += ['', f'{s["preset"]}, healthy windows, {title}: ' + '; '.join(
                    f'{kind} ({n})' for kind, n in counts.items())]
    return '\n'.join(lines)


def plot_growth(path: Path, preset: str, growth: list, threshold: float):
    """Statistic and location against time with the depth, one panel pair per position."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = len(growth)
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.2), sharex=True, squeeze=False)
    for j, g in enumerate(growth):
        rows = g['rows']
        t = np.array([r['t_s'] for r in rows]) / 60.0
        depth = np.array([r['depth'] for r in rows])
        ax = axes[0, j]
        ax.semilogy(t, [np.nan if r['glr'] is None else max(r['glr'], 1e-3) for r in rows],
                    lw=0.6)
        ax.axhline(threshold, color='k', ls='--', lw=0.8)
        ax.set_title(f'element {g["job"]["element"]}', fontsize=9)
        twin = ax.twinx()
        twin.plot(t, depth, color='tab:red', lw=0.8)
        twin.set_ylim(0, 0.5)
        if j == n - 1:
            twin.set_ylabel('depth mu [-]', color='tab:red')
        ax2 = axes[1, j]
        err = np.array([r['error'] for r in rows], bool)
        top = np.array([np.nan if r['top_element'] is None else r['top_element'] for r in rows])
        ax2.plot(t[~err], top[~err], '.', color='0.7', ms=1.5, label='not confirmed')
        ax2.plot(t[err], top[err], '.', color='tab:blue', ms=1.5, label='ERROR (published)')
        ax2.axhline(g['job']['element'], color='k', lw=0.8)
        ax2.set_ylim(0, 32)
        ax2.set_xlabel('time [min]')
        if j == 0:
            ax.set_ylabel('glr statistic [-]')
            ax2.set_ylabel('located element')
            ax2.legend(fontsize=6, markerscale=4)
    fig.suptitle(f'crack growth 0 -> {growth[0]["job"]["depth_final"]:g}, preset {preset}')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args):
    """Run every preset's jobs on the worker pool; print and write the results."""
    from rotor_crack_monitor.benchmarks.common import print_header
    from rotor_crack_monitor.core.monitor.baseline import write_file
    from rotor_crack_monitor.core.monitor.settings import load_monitor

    print_header('realistic', DESCRIPTION)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    presets = [p.strip() for p in args.presets.split(',') if p.strip()]
    positions = [int(p) for p in args.positions.split(',') if p.strip()]
    alpha = load_monitor(args.config).detector.false_alarm_rate
    started = time.perf_counter()
    done = _finished_jobs(out / 'jobs.jsonl') if args.resume else {}
    log = open(out / 'jobs.jsonl', 'a' if args.resume else 'w')   # kept if the run dies
    with _pool(args.workers) as pool:
        def submit(job, baseline=None):
            if job in done:         # --resume: its result, as a completed future
                fut = concurrent.futures.Future()
                fut.set_result(done[job])
                return fut
            fut = pool.submit(run_job, job, baseline, args.config)
            fut.add_done_callback(record)
            return fut

        def record(fut):            # in the pool's thread, as each job finishes
            if fut.exception() is None:
                log.write(jsonsafe.dumps(fut.result()) + '\n')
                log.flush()

        cal = {p: submit(Job('calibrate', p, args.machine_seed, 1000,
                             60.0 * args.calibration_min)) for p in presets}
        baselines = {p: f.result()['baseline'] for p, f in cal.items()}
        for p, b in baselines.items():
            write_file(out / f'baseline_{p}.json', b)   # as calibrate: with its digest
            print(f'  {p}: baseline from {b["record_s"]:.0f} s, thresholds '
                  + ', '.join(f'{k} {v:.4g}' for k, v in b['thresholds'].items()), flush=True)
        futures = {}
        healthy_s = 3600.0 * args.hours
        n_runs = int(np.ceil(healthy_s / HEALTHY_JOB_S - 1e-9))
        for p in presets:
            for h in range(n_runs):
                dur = min(HEALTHY_JOB_S, healthy_s - h * HEALTHY_JOB_S)
                futures[submit(Job('healthy', p, args.machine_seed, 2000 + h, dur),
                               baselines[p])] = p
            for e in positions:
                futures[submit(Job('growth', p, args.machine_seed, 3000 + e,
                                   60.0 * args.growth_min, e, args.depth_final),
                               baselines[p])] = p
        results = {p: [] for p in presets}
        for i, f in enumerate(concurrent.futures.as_completed(futures), 1):
            r = f.result()
            results[futures[f]].append(r)
            j = r['job']
            speed = j['duration_s'] / r['wall_s']
            print(f'  [{i}/{len(futures)}] {j["preset"]} {j["kind"]} '
                  f'{"element " + str(j["element"]) if j["kind"] == "growth" else ""} '
                  f'{j["duration_s"]:.0f} s rig time: {r.get("judged_windows", "?")} of '
                  f'{r["n_windows"]} windows judged, {r["raw_detections"]} raw detections, '
                  f'{r["error_alarms"]} ERROR; {speed:.1f}x real time'
                  + (' (from jobs.jsonl)' if Job(**j) in done else ''), flush=True)
    log.close()
    summaries = []
    for p in presets:
        healthy = [r for r in results[p] if r['job']['kind'] == 'healthy']
        growth = sorted((r for r in results[p] if r['job']['kind'] == 'growth'),
                        key=lambda r: r['job']['element'])
        summaries.append(summarise(p, healthy, growth, alpha, args.hours))
        if not growth:      # --positions '': healthy monitoring only
            continue
        with open(out / f'windows_{p}.csv', 'w', newline='') as fh:
            writer = csv.DictWriter(fh, ['element'] + list(growth[0]['rows'][0]))
            writer.writeheader()
            for g in growth:
                for row in g['rows']:
                    writer.writerow({'element': g['job']['element'], **row})
        plot_growth(out / f'realistic_{p}.png', p, growth, baselines[p]['thresholds']['glr'])
    table = markdown(summaries)
    wall = time.perf_counter() - started
    ran = [r['job'] for rs in results.values() for r in rs] + [
        dataclasses.asdict(Job('calibrate', p, args.machine_seed, 1000,
                               60.0 * args.calibration_min)) for p in presets]
    rig_s = sum(j['duration_s'] for j in ran if Job(**j) not in done)   # simulated in this run
    jsonsafe.write(out / 'summary.json', {'summaries': summaries, 'wall_s': wall,
                                          'rig_time_s': rig_s, 'args': vars(args)}, indent=1)
    (out / 'summary.md').write_text(table + '\n')
    print(table)
    print(f'  {rig_s / 3600:.1f} h of rig time in {wall / 60:.1f} min wall on {args.workers} '
          f'workers: {rig_s / wall:.1f}x real time overall')
    return 0
