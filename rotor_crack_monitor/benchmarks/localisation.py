# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: detection and localisation along the whole shaft, three methods on the same cases.

``rotor-crack-monitor bench localisation [--out DIR] [--quick] ...`` simulates the rig with a
crack in every element (the overhang 1..7 and between the bearings 8..31), depths 0.2..0.5,
at the paper's speed (27 Hz) and near half the first critical (18.5 Hz), with probe noise and
model error, plus healthy runs for the false-alarm calibration, and analyses every record with

- the paper's localiser (largest x_hat_a indicator, `core.monitor.localise.PaperLocaliser`)
  after the bank's chi-square detector (`core.monitor.indicators.HarmonicDetector`, max over
  the candidates);
- the matched localiser (`core.monitor.localise_matched.MatchedLocaliser`) after the same detector;
- the industry baseline (`core.monitor.probe_baseline.ProbeBaseline`: 1X vector change + 2X at
  the probes).

Each case is simulated once, noise-free (the probe noise is additive and independent of the
rotor, so a noisy record is the noise-free one plus white noise: one simulation serves every
noise seed and every method).

Decisions (written into the report as well):

- noise: equal white noise on the six probes (instrument noise does not scale with the
  signal), standard deviation = noise_fraction x the RMS over the probes of the healthy 1X
  amplitude at that speed;
- model error: the rig's bearings are stiffer by `bearing_error` and it runs faster by
  `speed_error`; the observers, the detector and the matched localiser are built on the
  nominal model at the nominal speed (the harmonic fits use the measured shaft angle, as the
  monitor does);
- thresholds: each detection statistic's (1 - alpha) quantile over the healthy runs of the
  same speed and window length (alpha = `false_alarm`, 1 %), not the analytic chi-square;
- a case counts as located only when it is detected (the localiser's own detector) and the
  located element is within one of the crack's;
- a record is settle_s (observer start-up, skipped) + one window; short windows are the
  monitor's 2 s, long ones a minute (60 s) for a subset (`--long-*`).
"""

import csv
import dataclasses
from dataclasses import dataclass
import functools
import os
from pathlib import Path
import time

import numpy as np

from rotor_crack_monitor.benchmarks import common
from rotor_crack_monitor.core import jsonsafe

NAME = 'localisation'
DESCRIPTION = ('crack detection at 1 % false alarms and localisation over the shaft: paper, '
               'matched and 1X/2X baseline on the same noisy, model-error cases')
LOCALISERS = ('paper', 'matched', 'matched_1x', 'baseline')
STATISTICS = ('bank', 'glrt', 'glrt_1x', 'baseline', 'base_1x', 'base_2x')
# which detection statistic gates each localiser (the monitor's detector for both observer
# localisers; the baseline's own 1X + 2X statistic for the baseline)
# (decided by measurement: the matched fit's own likelihood ratio detects more than the bank's
# chi-square at the same false-alarm rate, see docs/localisation.md)
LOCALISER_DETECTOR = {'paper': 'bank', 'matched': 'glrt', 'matched_1x': 'glrt_1x',
                      'baseline': 'baseline'}


@dataclass(frozen=True)
class BenchSettings:
    """Cases and conditions of the localisation benchmark (units in the names)."""

    rig: str = 'paper'                  # packaged rotor (paths.PACKAGED_RIGS) with its files
    elements: tuple = tuple(range(1, 32))
    depths: tuple = (0.2, 0.3, 0.4, 0.5)
    speeds_hz: tuple = (27.0, 18.5)
    seeds: int = 2                      # noise realisations per cracked short case [-]
    short_window_s: float = 2.0
    long_window_s: float = 60.0
    long_elements: tuple = tuple(range(1, 32))
    long_depths: tuple = (0.2, 0.4)
    long_speeds_hz: tuple = (27.0, 18.5)
    healthy_short: int = 300            # healthy noise realisations per speed [-]
    healthy_long: int = 100
    noise_fraction: float = 0.01        # of the RMS healthy 1X probe amplitude [-]
    noise_m: float = None               # absolute probe noise std [m]; replaces the fraction
    bearing_error: float = 0.10         # rig bearing stiffness / nominal - 1 [-]
    speed_error: float = 0.005          # rig speed / nominal - 1 [-]
    settle_s: float = 1.0
    false_alarm: float = 0.01           # per window [-]
    model_error: float = None           # matched localiser's; None: its default setting
    matched_harmonics: tuple = (1, 2, 3)  # orders of 'matched_1x' (1X vs healthy reference)
    workers: int = 2


QUICK = BenchSettings(elements=(5, 16, 25), depths=(0.4,), speeds_hz=(27.0,), seeds=1,
                      short_window_s=1.0, long_window_s=2.0, long_elements=(16,),
                      long_depths=(0.4,), long_speeds_hz=(27.0,), healthy_short=20,
                      healthy_long=10, workers=1)


def region(element: int, bench: BenchSettings) -> str:
    """Return 'between' the bearings (paper rig: elements 8..31) or 'overhang'."""
    nodes = [b.node for b in _packaged(bench.rig)[0].bearings]
    return 'between' if min(nodes) <= element < max(nodes) else 'overhang'


@functools.lru_cache(maxsize=None)   # per process: every job and row asks
def _packaged(name: str) -> tuple:
    """Return (rig, simulation, monitor) configurations of packaged rotor `name`."""
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.rig.simulator import load_simulation
    from rotor_crack_monitor.paths import packaged_rig_files

    rig_file, sim_file, monitor_file = packaged_rig_files(name)
    return load_rig(rig_file), load_simulation(sim_file), load_monitor(monitor_file)


# -- worker side -----------------------------------------------------------------------------
_CTX = {}


def _rig_with_error(rig, bench: BenchSettings):
    bearings = tuple(b.with_stiffness_scaled(1.0 + bench.bearing_error) for b in rig.bearings)
    return dataclasses.replace(rig, bearings=bearings)


def _context(speed_hz: float, window_s: float, noise_m: float, bench: BenchSettings):
    """Nominal-model bank, detector and localisers for one speed and window (cached)."""
    key = (speed_hz, window_s, noise_m)
    if key in _CTX:
        return _CTX[key]
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
    from rotor_crack_monitor.core.monitor.localise import PaperLocaliser
    from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
    from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
    from rotor_crack_monitor.core.monitor.probe_baseline import BaselineSettings
    from rotor_crack_monitor.core.monitor.probe_baseline import ProbeBaseline
    from rotor_crack_monitor.core.monitor.settings import monitor_candidates

    rig, sim, mon = _packaged(bench.rig)
    rig = rig.with_speed(speed_hz)
    model = build_model(rig)
    bank = ObserverBank(model, monitor_candidates(mon, rig), mon.auxiliary, mon.observer)
    dt = bank.sample_period_s
    window = int(round(window_s / dt))
    speed = 2.0 * np.pi * speed_hz
    det = HarmonicDetector(bank.designs, dataclasses.replace(mon.detector, probe_noise_m=noise_m),
                           window, speed)
    ms = MatchedLocaliserSettings(probe_noise_m=noise_m)
    if bench.model_error is not None:
        ms = dataclasses.replace(ms, model_error=bench.model_error)
    # the elements the monitor fits (its candidate span), as analyze and the localiser node do
    fitted = fitted_elements(bench)
    matched = MatchedLocaliser(model, bank.designs, settings=ms, window_samples=window,
                               speed_rad_s=speed, elements=fitted)
    matched_1x = MatchedLocaliser(
        model, bank.designs, settings=dataclasses.replace(
            ms, harmonics=tuple(bench.matched_harmonics)),
        window_samples=window, speed_rad_s=speed, elements=fitted)
    paper = PaperLocaliser(bank.candidates, model.node_positions_m, mon.localiser)
    base = ProbeBaseline([p.node for p in rig.probes], rig.shaft.n_elements,
                         model.node_positions_m, BaselineSettings(probe_noise_m=noise_m),
                         window)
    ctx = {'rig': rig, 'rig_err': _rig_with_error(rig, bench), 'mon': mon, 'model': model,
           'bank': bank, 'dt': dt, 'window': window, 'det': det, 'matched': matched,
           'matched_1x': matched_1x, 'paper': paper, 'base': base,
           'amb': sim.waveforms(rig),
           'settings': dataclasses.replace(sim.settings, noise_std_m=0.0),
           'settle': int(round(bench.settle_s / dt))}
    _CTX[key] = ctx
    # 1X needs the healthy machine's reference (as the baseline): noise-free healthy run
    healthy = _simulate(ctx, 1, 0.0, window_s, bench)
    matched_1x.calibrate(_windows(ctx, healthy, bench)[-1].indicators)
    return ctx


def _windows(ctx, rec, bench):
    """Return the detected windows of a record, through the monitor's stream (`OfflineMonitor`)."""
    from rotor_crack_monitor.core.monitor.indicators import IndicatorSettings
    from rotor_crack_monitor.core.monitor.indicators import WindowResult
    from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
    w_s = ctx['window'] * ctx['dt']
    # windows start on multiples of hop_s on the rig clock (IndicatorAccumulator): a hop
    # equal to the settling time puts the record's one window right after the settling
    monitor = dataclasses.replace(ctx['mon'], indicators=IndicatorSettings(
        window_s=w_s, hop_s=bench.settle_s, settle_s=bench.settle_s, n_harmonics=4))
    offline = OfflineMonitor.build(ctx['model'], monitor, bank=ctx['bank'])
    det = ctx['det']
    out = []
    for ind in offline.windows(rec):
        detected, stat = det.detect(ind)
        out.append(WindowResult(ind, stat, det.threshold, detected))
    return out


def _simulate(ctx, element, depth, window_s, bench):
    from rotor_crack_monitor.core.rig.simulator import CrackSpec
    from rotor_crack_monitor.core.rig.simulator import simulate
    speed = ctx['rig'].speed_hz * (1.0 + bench.speed_error)
    crack = CrackSpec(element=max(int(element), 1), depth=float(depth))
    return simulate(ctx['rig_err'], crack, bench.settle_s + window_s, ctx['amb'],
                    ctx['settings'], speed_hz=speed)


def _noisy(rec, noise_m, seed):
    from rotor_crack_monitor.core.records import RigRecord
    rng = np.random.default_rng(seed)
    return RigRecord(rec.t_s, rec.probes_m + rng.normal(0.0, noise_m, rec.probes_m.shape),
                     rec.amb_force_n, rec.shaft_angle_rad, rec.shaft_speed_rad_s)


def _evaluate(ctx, rec, bench, noise_free=False) -> dict:
    """All statistics and all three locations of the one window of `rec`."""
    from rotor_crack_monitor.core.monitor.identifiability import noncentralities
    from rotor_crack_monitor.core.monitor.probe_baseline import probe_coefficients
    win = _windows(ctx, rec, bench)[-1]
    ind = win.indicators
    coef = probe_coefficients(rec.probes_m[-ctx['window']:], rec.shaft_angle_rad[-ctx['window']:])
    bs = ctx['base'].statistics(coef)
    ml = ctx['matched']
    row = {'stat_bank': float(np.max(win.statistic)), 'stat_glrt': ml.detection_statistic(ind),
           'stat_glrt_1x': ctx['matched_1x'].detection_statistic(ind),
           'stat_baseline': bs['total'], 'stat_base_1x': bs['t1x'], 'stat_base_2x': bs['t2x']}
    locs = {'paper': ctx['paper'].locate(ind, True), 'matched': ml.locate(ind, True),
            'matched_1x': ctx['matched_1x'].locate(ind, True),
            'baseline': ctx['base'].locate(coef, True)}
    for name, loc in locs.items():
        row[f'{name}_element'] = int(loc.top_element)
        row[f'{name}_position_m'] = float(loc.position_m)
        row[f'{name}_confidence'] = float(loc.confidence)
        row[f'{name}_ambiguous'] = ' '.join(str(e) for e in loc.ambiguous)
    if noise_free:
        y = {k: ml.probe_coefficients(ind, k) for k in ml.orders}
        lam = noncentralities(ml.probe_predictions, y, ml.coef_variance)
        row['lambda'] = ' '.join(f'{v:.6g}' for v in lam)
        row['snr'] = float(sum(np.sum(np.abs(v) ** 2) for v in y.values()) / ml.coef_variance)
    return row


def run_job(job) -> list:
    """Simulate one case noise-free and evaluate it for each of its noise seeds (rows)."""
    bench = job['bench']
    ctx = _context(job['speed_hz'], job['window_s'], job['noise_m'], bench)
    rec = _simulate(ctx, job['element'], job['depth'], job['window_s'], bench)
    base = {'speed_hz': job['speed_hz'], 'window_s': job['window_s'],
            'element': job['element'], 'depth': job['depth'], 'noise_m': job['noise_m'],
            'region': region(job['element'], bench),
            'position_m': (ctx['model'].element_midpoint_m(job['element'])
                           if job['element'] >= 1 else float('nan'))}   # 0: healthy
    rows = []
    if job.get('noise_free'):
        rows.append(dict(base, seed=-1, **_evaluate(ctx, rec, bench, noise_free=True)))
    for seed in job['seeds']:
        rows.append(dict(base, seed=int(seed),
                         **_evaluate(ctx, _noisy(rec, job['noise_m'], seed), bench)))
    return rows


def _calibrate_baseline(speed_hz, bench):
    """Healthy noise-free 1X / 2X probe coefficients of the rig at this speed (6, 2)."""
    from rotor_crack_monitor.core.monitor.probe_baseline import probe_coefficients
    ctx = _context(speed_hz, bench.short_window_s, 1.0, bench)
    rec = _simulate(ctx, 1, 0.0, bench.short_window_s, bench)
    coef = probe_coefficients(rec.probes_m[-ctx['window']:], rec.shaft_angle_rad[-ctx['window']:])
    return coef


def _init_worker(references):
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    _REFERENCES.update(references)


_REFERENCES = {}


def _run_job_with_reference(job):
    ctx = _context(job['speed_hz'], job['window_s'], job['noise_m'], job['bench'])
    ctx['base'].calibrate(_REFERENCES[job['speed_hz']])
    return run_job(job)


# -- driver ----------------------------------------------------------------------------------
def make_jobs(bench: BenchSettings, noise: dict) -> list:
    """Return the job list: cracked short, cracked long subset, healthy short and long."""
    jobs = []
    for sp in bench.speeds_hz:
        for d in bench.depths:
            for e in bench.elements:
                seeds = [int(1e6 * sp) + 1000 * int(100 * d) + 10 * e + s
                         for s in range(bench.seeds)]
                jobs.append({'speed_hz': sp, 'window_s': bench.short_window_s, 'element': e,
                             'depth': d, 'seeds': seeds, 'noise_free': True})
    for sp in bench.long_speeds_hz:
        for d in bench.long_depths:
            for e in bench.long_elements:
                jobs.append({'speed_hz': sp, 'window_s': bench.long_window_s, 'element': e,
                             'depth': d, 'seeds': [7 + e], 'noise_free': True})
    for sp in sorted(set(bench.speeds_hz) | set(bench.long_speeds_hz)):
        for w_s, n, parts in ((bench.short_window_s, bench.healthy_short, 2),
                              (bench.long_window_s, bench.healthy_long, 4)):
            if w_s == bench.long_window_s and sp not in bench.long_speeds_hz:
                continue
            if w_s == bench.short_window_s and sp not in bench.speeds_hz:
                continue
            seeds = [900000 + int(w_s) * 10000 + i for i in range(n)]
            for p in range(parts):
                jobs.append({'speed_hz': sp, 'window_s': w_s, 'element': 0, 'depth': 0.0,
                             'seeds': seeds[p::parts]})
    for j in jobs:
        j['bench'] = bench
        j['noise_m'] = noise[j['speed_hz']]
    # longest first: keeps both workers busy to the end
    jobs.sort(key=lambda j: -j['window_s'] * (len(j['seeds']) + 10))
    return jobs


def noise_levels(bench: BenchSettings) -> tuple:
    """Return ({speed: noise std [m]}, {speed: healthy (6, 2) probe coefficients})."""
    noise, refs = {}, {}
    for sp in sorted(set(bench.speeds_hz) | set(bench.long_speeds_hz)):
        coef = _calibrate_baseline(sp, bench)
        refs[sp] = coef
        noise[sp] = (float(bench.noise_m) if bench.noise_m is not None else
                     float(bench.noise_fraction * np.sqrt(np.mean(np.abs(coef[:, 0]) ** 2))))
    return noise, refs


def run_cases(bench: BenchSettings, log=print) -> tuple:
    """Run every job (multiprocessing when workers > 1); return (rows, noise, refs)."""
    noise, refs = noise_levels(bench)
    jobs = make_jobs(bench, noise)
    rows = []
    t0 = time.perf_counter()
    if bench.workers > 1:
        import concurrent.futures
        import multiprocessing
        ctx = multiprocessing.get_context('spawn')
        with concurrent.futures.ProcessPoolExecutor(bench.workers, mp_context=ctx,
                                                    initializer=_init_worker,
                                                    initargs=(refs,)) as pool:
            for i, r in enumerate(pool.map(_run_job_with_reference, jobs, chunksize=1)):
                rows += r
                if log and (i + 1) % 50 == 0:
                    log(f'  {i + 1}/{len(jobs)} jobs, {time.perf_counter() - t0:.0f} s')
    else:
        _REFERENCES.update(refs)
        for i, job in enumerate(jobs):
            rows += _run_job_with_reference(job)
            if log and (i + 1) % 50 == 0:
                log(f'  {i + 1}/{len(jobs)} jobs, {time.perf_counter() - t0:.0f} s')
    return rows, noise, refs


# -- analysis --------------------------------------------------------------------------------
def thresholds(rows, false_alarm: float) -> dict:
    """Return {(speed, window, statistic): (1 - alpha) quantile over the healthy rows}."""
    out = {}
    healthy = [r for r in rows if r['depth'] == 0 and r['seed'] >= 0]
    for key in sorted({(r['speed_hz'], r['window_s']) for r in healthy}):
        sel = [r for r in healthy if (r['speed_hz'], r['window_s']) == key]
        for st in STATISTICS:
            vals = np.array([r[f'stat_{st}'] for r in sel])
            out[key + (st,)] = float(np.quantile(vals, 1.0 - false_alarm))
    return out


def annotate(rows, thr: dict) -> list:
    """
    Add detected_<stat>, and per localiser top1 / within1 / confident_wrong / error_m, to rows.

    error_m [m]: |located position - crack element's midpoint| of a detected case (the
    element midpoints; the paper localiser's nodes), NaN when not detected.
    """
    for r in rows:
        key = (r['speed_hz'], r['window_s'])
        for st in STATISTICS:
            r[f'detected_{st}'] = bool(r[f'stat_{st}'] > thr[key + (st,)])
        for name in LOCALISERS:
            det = r[f'detected_{LOCALISER_DETECTOR[name]}']
            el = r[f'{name}_element']
            r[f'{name}_top1'] = bool(det and el == r['element'])
            r[f'{name}_within1'] = bool(det and abs(el - r['element']) <= 1)
            r[f'{name}_error_m'] = (abs(float(r[f'{name}_position_m']) - r['position_m'])
                                    if det else float('nan'))
            r[f'{name}_confident_wrong'] = bool(det and abs(el - r['element']) > 1
                                                and r[f'{name}_confidence'] >= 0.5
                                                and not r[f'{name}_ambiguous'])
    return rows


def _noisy_cracked(rows):
    return [r for r in rows if r['depth'] > 0 and r['seed'] >= 0]


def summary_table(rows) -> list:
    """One line per (speed, window, depth, region): detection and localisation rates."""
    out = []
    cr = _noisy_cracked(rows)
    keys = sorted({(r['speed_hz'], r['window_s'], r['depth']) for r in cr})
    for sp, w_s, d in keys:
        for reg in ('between', 'overhang', 'all'):
            sel = [r for r in cr if (r['speed_hz'], r['window_s'], r['depth']) == (sp, w_s, d)
                   and (reg == 'all' or r['region'] == reg)]
            if not sel:
                continue
            line = {'speed_hz': sp, 'window_s': w_s, 'depth': d, 'region': reg,
                    'cases': len(sel)}
            for st in STATISTICS:
                line[f'det_{st}'] = np.mean([r[f'detected_{st}'] for r in sel])
            for name in LOCALISERS:
                for m in ('top1', 'within1', 'confident_wrong'):
                    line[f'{name}_{m}'] = np.mean([r[f'{name}_{m}'] for r in sel])
                det = [r for r in sel if r[f'detected_{LOCALISER_DETECTOR[name]}']]
                line[f'{name}_within1_given_detected'] = (
                    np.mean([r[f'{name}_within1'] for r in det]) if det else float('nan'))
                line[f'{name}_ambiguous'] = np.mean([bool(r[f'{name}_ambiguous'])
                                                     for r in det]) if det else float('nan')
                errors = [r[f'{name}_error_m'] for r in det]
                line[f'{name}_error_m_median'] = (float(np.median(errors)) if det
                                                  else float('nan'))
                line[f'{name}_error_m_p90'] = (float(np.quantile(errors, 0.9)) if det
                                               else float('nan'))
            out.append(line)
    return out


def confusion(rows, speed_hz, window_s, name, n_el: int = 31) -> np.ndarray:
    """
    Return the counts (n_el, n_el + 1): row = true element, 0 = not detected, j = located j.

    Every noisy cracked case of that speed and window over all depths; row sums are the
    number of cases of each true element. `n_el`: the rotor's elements (the paper rig's 31).
    """
    m = np.zeros((n_el, n_el + 1), dtype=int)
    for r in _noisy_cracked(rows):
        if (r['speed_hz'], r['window_s']) != (speed_hz, window_s):
            continue
        det = r[f'detected_{LOCALISER_DETECTOR[name]}']
        m[r['element'] - 1, r[f'{name}_element'] if det else 0] += 1
    return m


CONF_BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 0.95, 1.0 + 1e-9)


def calibration(rows, name) -> list:
    """Within-one-element accuracy of detected cases per reported-confidence bin."""
    det = [r for r in _noisy_cracked(rows) if r[f'detected_{LOCALISER_DETECTOR[name]}']]
    out = []
    for lo, hi in zip(CONF_BINS[:-1], CONF_BINS[1:]):
        sel = [r for r in det if lo <= r[f'{name}_confidence'] < hi]
        out.append({'localiser': name, 'conf_lo': lo, 'conf_hi': min(hi, 1.0),
                    'cases': len(sel),
                    'mean_confidence': (np.mean([r[f'{name}_confidence'] for r in sel])
                                        if sel else float('nan')),
                    'within1': (np.mean([abs(r[f'{name}_element'] - r['element']) <= 1
                                         for r in sel]) if sel else float('nan'))})
    return out


def identifiability_table(rows, elements=None) -> list:
    """
    Noise-free rows: snr, the true element's and the best far rival's noncentrality.

    `elements`: the elements the matched localiser fits, which each row's lambda is over
    (1..n by default, the paper rig's 1..31).
    """
    from rotor_crack_monitor.core.monitor.identifiability import separation_margin
    out = []
    for r in rows:
        if r['seed'] != -1 or r['depth'] == 0:
            continue
        lam = np.array([float(v) for v in r['lambda'].split()])
        el = list(range(1, lam.size + 1) if elements is None else elements)
        margin, rival = separation_margin(lam, r['element'], elements=el)
        out.append({'speed_hz': r['speed_hz'], 'window_s': r['window_s'], 'depth': r['depth'],
                    'element': r['element'], 'snr': r['snr'],
                    'true_unexplained': lam[el.index(r['element'])] / max(r['snr'], 1e-300),
                    'rival': rival,
                    'rival_unexplained': lam[el.index(rival)] / max(r['snr'], 1e-300),
                    'margin_chi2': margin, 'noise_free_matched': r['matched_element']})
    return out


def fitted_elements(bench: BenchSettings) -> tuple:
    """Return the elements the bench's matched localisers fit (the monitor's span)."""
    from rotor_crack_monitor.core.model.crackable import crackable_elements
    rig, _sim, mon = _packaged(bench.rig)
    return crackable_elements(rig, mon.candidate_span)


# -- output ----------------------------------------------------------------------------------
def _write_csv(path: Path, rows: list):
    if not rows:
        return
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=keys, restval='')
        w.writeheader()
        for r in rows:
            w.writerow({k: (f'{v:.6g}' if isinstance(v, float) else v) for k, v in r.items()})


def _pct(x) -> str:
    return '-' if x != x else f'{100 * x:.0f}'


def _mm(median_m, p90_m) -> str:
    return '-' if median_m != median_m else f'{1e3 * median_m:.0f} / {1e3 * p90_m:.0f}'


def markdown_table(summary: list) -> str:
    """
    Markdown of the summary, rates in percent.

    det X: detection rate of statistic X at 1 % false alarms; L w1 / top1: located within one
    element / exactly (detected by L's detector), over all cases; L cw: confident wrong
    (detected, more than one element off, confidence >= 0.5, not flagged ambiguous); L err
    mm: median / 90 % quantile of the distance [mm] from the located position to the crack's
    element midpoint over the detected cases.
    """
    cols = [(f'det {st}', f'det_{st}') for st in STATISTICS]
    for name in LOCALISERS:
        cols.append((f'{name} w1', f'{name}_within1'))
        if name.startswith('matched'):
            cols += [(f'{name} top1', f'{name}_top1'), (f'{name} cw', f'{name}_confident_wrong')]
        cols.append((f'{name} err mm', f'{name}_error_m'))
    head = '| speed Hz | window s | depth | region | cases | ' + ' | '.join(c for c, _ in cols)
    lines = [head + ' |', '|' + '|'.join(['---'] * (5 + len(cols))) + '|']
    for s in summary:
        vals = ' | '.join(_mm(s[k + '_median'], s[k + '_p90']) if k.endswith('_error_m')
                          else _pct(s[k]) for _, k in cols)
        lines.append(f"| {s['speed_hz']:g} | {s['window_s']:g} | {s['depth']:g} | "
                     f"{s['region']} | {s['cases']} | {vals} |")
    return '\n'.join(lines) + '\n'


def plots(out: Path, rows, summary, speeds, windows, n_el: int = 31, elements=None):
    """Write detection.png, accuracy.png, confusion_*.png, calibration.png, identifiability.png."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(windows), figsize=(5.5 * len(windows), 4), squeeze=False)
    for ax, w_s in zip(axes[0], windows):
        for sp, ls in zip(speeds, ('-', '--', ':')):
            sel = [s for s in summary if s['speed_hz'] == sp and s['window_s'] == w_s
                   and s['region'] == 'all']
            if not sel:
                continue
            d = [s['depth'] for s in sel]
            for st, c in zip(STATISTICS, 'C0 C1 C2 C3 C4 C5'.split()):
                ax.plot(d, [s[f'det_{st}'] for s in sel], ls, color=c, marker='o',
                        label=f'{st} {sp:g} Hz')
        ax.set(xlabel='crack depth mu [-]', ylabel='detection rate at 1 % false alarms',
               title=f'{w_s:g} s window, all elements', ylim=(-0.02, 1.02))
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / 'detection.png', dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(speeds), figsize=(5.5 * len(speeds), 4), squeeze=False)
    for ax, sp in zip(axes[0], speeds):
        sel = [s for s in summary if s['speed_hz'] == sp and s['window_s'] == windows[0]
               and s['region'] == 'between']
        d = [s['depth'] for s in sel]
        for name, c in zip(LOCALISERS, 'C0 C1 C2 C3'.split()):
            ax.plot(d, [s[f'{name}_within1'] for s in sel], '-', color=c, marker='o',
                    label=f'{name} within 1')
            ax.plot(d, [s[f'{name}_top1'] for s in sel], ':', color=c, marker='x',
                    label=f'{name} top 1')
        ax.axhline(0.9, color='k', lw=0.5)
        ax.set(xlabel='crack depth mu [-]', ylabel='fraction of cases located',
               title=f'{sp:g} Hz, {windows[0]:g} s, between the bearings', ylim=(-0.02, 1.02))
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / 'accuracy.png', dpi=110)
    plt.close(fig)

    for sp in speeds:
        for w_s in windows:
            mats = {n: confusion(rows, sp, w_s, n, n_el) for n in LOCALISERS}
            if not any(m.sum() for m in mats.values()):
                continue
            fig, axes = plt.subplots(1, len(LOCALISERS), figsize=(5 * len(LOCALISERS), 4.8))
            for ax, (n, m) in zip(axes, mats.items()):
                im = ax.imshow(m, origin='lower', aspect='auto', cmap='viridis',
                               extent=(-0.5, m.shape[1] - 0.5, 0.5, m.shape[0] + 0.5))
                ax.set(xlabel='located element (0 = not detected)', ylabel='true element',
                       title=f'{n}, {sp:g} Hz, {w_s:g} s')
                fig.colorbar(im, ax=ax, label='cases')
            fig.tight_layout()
            fig.savefig(out / f'confusion_{sp:g}hz_{w_s:g}s.png', dpi=100)
            plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4.5))
    for name, c in zip(LOCALISERS, 'C0 C1 C2 C3'.split()):
        cal = [b for b in calibration(rows, name) if b['cases']]
        ax.plot([b['mean_confidence'] for b in cal], [b['within1'] for b in cal], '-o', color=c,
                label=name)
    ax.plot([0, 1], [0, 1], 'k:', lw=0.8)
    ax.set(xlabel='reported confidence (bin mean)', ylabel='within-one-element accuracy',
           title='calibration (detected cases)', xlim=(0, 1.02), ylim=(0, 1.02))
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / 'calibration.png', dpi=110)
    plt.close(fig)

    ident = identifiability_table(rows, elements)
    if ident:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for sp, mk in zip(speeds, 'os^'):
            sel = [t for t in ident if t['speed_hz'] == sp and t['window_s'] == windows[0]
                   and t['depth'] == max(t2['depth'] for t2 in ident)]
            el = [t['element'] for t in sel]
            axes[0].semilogy(el, [max(t['true_unexplained'], 1e-8) for t in sel], mk + '-',
                             label=f'true element {sp:g} Hz')
            axes[0].semilogy(el, [max(t['rival_unexplained'], 1e-8) for t in sel], mk + ':',
                             label=f'best rival (> 1 away) {sp:g} Hz')
            sel = [t for t in ident if t['speed_hz'] == sp and t['window_s'] == windows[0]]
            axes[1].scatter([t['snr'] for t in sel], [t['margin_chi2'] for t in sel], s=8,
                            marker=mk, label=f'{sp:g} Hz')
        axes[0].set(xlabel='crack element', ylabel='unexplained fraction of |y|^2',
                    title='noise-free, with model error (deepest crack)')
        axes[0].legend(fontsize=7)
        axes[1].set(xscale='log', yscale='symlog', xlabel='snr = |y|^2 / s^2',
                    ylabel='expected chi2 gap to best far rival',
                    title='separation (negative: rival fits better)')
        axes[1].axhline(4.6, color='k', lw=0.5)
        axes[1].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / 'identifiability.png', dpi=110)
        plt.close(fig)


def write_outputs(out: Path, rows, summary, bench, noise, elapsed_s, make_plots=True) -> dict:
    """Write cases.csv, summary.csv/.md, confusion_*.csv, calibration.csv, summary.json."""
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(out / 'cases.csv', rows)
    _write_csv(out / 'summary.csv', summary)
    (out / 'summary.md').write_text(markdown_table(summary))
    speeds = sorted({r['speed_hz'] for r in rows}, reverse=True)
    windows = sorted({r['window_s'] for r in rows})
    n_el, fitted = _packaged(bench.rig)[0].shaft.n_elements, fitted_elements(bench)
    for sp in speeds:
        for w_s in windows:
            for n in LOCALISERS:
                m = confusion(rows, sp, w_s, n, n_el)
                if m.sum():
                    np.savetxt(out / f'confusion_{n}_{sp:g}hz_{w_s:g}s.csv', m, fmt='%d',
                               delimiter=',', header=f'rows: true element 1..{len(m)}; '
                               f'columns: 0 = not detected, then located element 1..{len(m)}')
    _write_csv(out / 'calibration.csv', [b for n in LOCALISERS for b in calibration(rows, n)])
    _write_csv(out / 'identifiability.csv', identifiability_table(rows, fitted))
    head = headline(summary)
    info = {'settings': {k: (list(v) if isinstance(v, tuple) else v)
                         for k, v in dataclasses.asdict(bench).items()},
            'noise_m': {f'{k:g}': v for k, v in noise.items()}, 'elapsed_s': elapsed_s,
            'headline': head}
    jsonsafe.write(out / 'summary.json', info, indent=1)
    if make_plots:
        plots(out, rows, summary, speeds, windows, n_el, fitted)
    return info


def headline(summary) -> dict:
    """Return the headline numbers docs/localisation.md quotes (nan where a case was not run)."""
    def get(sp, w_s, d, reg, key):
        for s in summary:
            if (s['speed_hz'], s['window_s'], s['depth'], s['region']) == (sp, w_s, d, reg):
                return float(s[key])
        return float('nan')
    windows = sorted({s['window_s'] for s in summary})
    out = {}
    for w_s in windows:
        for name in LOCALISERS:
            out[f'{name}_within1_mu0.4_27hz_between_{w_s:g}s'] = get(27.0, w_s, 0.4, 'between',
                                                                     f'{name}_within1')
            out[f'{name}_error_m_median_mu0.4_27hz_between_{w_s:g}s'] = get(
                27.0, w_s, 0.4, 'between', f'{name}_error_m_median')
        for st in STATISTICS:
            out[f'det_{st}_mu0.2_27hz_{w_s:g}s'] = get(27.0, w_s, 0.2, 'all', f'det_{st}')
            out[f'det_{st}_mu0.2_18.5hz_{w_s:g}s'] = get(18.5, w_s, 0.2, 'all', f'det_{st}')
    return out


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    d = BenchSettings()
    parser.add_argument('--out', default='out/localisation', help='output folder')
    parser.add_argument('--quick', action='store_true',
                        help='a tiny configuration (3 elements, one depth; seconds)')
    parser.add_argument('--rig', default=d.rig,
                        help='packaged rotor: paper (default) or compressor, with its own '
                             'simulation and monitor files')
    parser.add_argument('--elements', type=int, nargs='+', default=None,
                        help="cracked elements (default: the paper's 1..31, another rotor's "
                             'candidates)')
    parser.add_argument('--depths', type=float, nargs='+', default=list(d.depths))
    parser.add_argument('--speeds', type=float, nargs='+', default=None,
                        help="running speeds [Hz] (default: the paper's 27 and 18.5, another "
                             "rotor's own)")
    parser.add_argument('--seeds', type=int, default=d.seeds,
                        help='noise realisations per cracked short case')
    parser.add_argument('--long-elements', type=int, nargs='*', default=None)
    parser.add_argument('--long-depths', type=float, nargs='*', default=list(d.long_depths))
    parser.add_argument('--long-speeds', type=float, nargs='*', default=None)
    parser.add_argument('--healthy-short', type=int, default=d.healthy_short)
    parser.add_argument('--healthy-long', type=int, default=d.healthy_long)
    parser.add_argument('--noise-fraction', type=float, default=d.noise_fraction,
                        help='probe noise std as a fraction of the RMS healthy 1X (0.01)')
    parser.add_argument('--noise-m', type=float, default=None,
                        help='probe noise std [m], instead of --noise-fraction')
    parser.add_argument('--bearing-error', type=float, default=d.bearing_error)
    parser.add_argument('--speed-error', type=float, default=d.speed_error)
    parser.add_argument('--model-error', type=float, default=None,
                        help="matched localiser's relative model error [-] (its default)")
    parser.add_argument('--matched-harmonics', type=int, nargs='+',
                        default=list(d.matched_harmonics),
                        help='harmonic orders of the matched fit (1 adds the 1X change vs '
                             'the healthy reference)')
    parser.add_argument('--workers', type=int, default=d.workers)
    parser.add_argument('--no-plots', action='store_true')


def settings_from_args(args) -> BenchSettings:
    """Map the parsed options to `BenchSettings` (`--quick` takes the tiny set)."""
    if args.quick:
        return dataclasses.replace(QUICK, workers=min(args.workers, 1))
    d = BenchSettings()
    elements, speeds = d.elements, d.speeds_hz
    if args.rig != d.rig:   # another rotor: its own candidates and speed
        from rotor_crack_monitor.core.monitor.settings import monitor_candidates
        rig, _sim, monitor = _packaged(args.rig)
        elements, speeds = monitor_candidates(monitor, rig), (rig.speed_hz,)
    elements = tuple(args.elements) if args.elements is not None else tuple(elements)
    speeds = tuple(args.speeds) if args.speeds is not None else tuple(speeds)
    return BenchSettings(
        rig=args.rig, elements=elements, depths=tuple(args.depths), speeds_hz=speeds,
        seeds=args.seeds, noise_m=args.noise_m,
        long_elements=(tuple(args.long_elements) if args.long_elements is not None
                       else elements),
        long_depths=tuple(args.long_depths),
        long_speeds_hz=((tuple(args.long_speeds) if args.long_speeds is not None else speeds)
                        if args.long_depths else ()),
        healthy_short=args.healthy_short, healthy_long=args.healthy_long,
        noise_fraction=args.noise_fraction, bearing_error=args.bearing_error,
        speed_error=args.speed_error, model_error=args.model_error,
        matched_harmonics=tuple(args.matched_harmonics), workers=args.workers)


def run_benchmark(bench: BenchSettings, out: Path, make_plots=True, log=print) -> dict:
    """Run the cases, analyse, write the outputs; return the summary.json contents."""
    t0 = time.perf_counter()
    rows, noise, _refs = run_cases(bench, log)
    thr = thresholds(rows, bench.false_alarm)
    annotate(rows, thr)
    summary = summary_table(rows)
    info = write_outputs(Path(out), rows, summary, bench, noise, time.perf_counter() - t0,
                         make_plots)
    info['thresholds'] = {f'{k[0]:g}hz_{k[1]:g}s_{k[2]}': v for k, v in thr.items()}
    jsonsafe.write(Path(out) / 'summary.json', info, indent=1)
    info['summary'] = summary
    info['rows'] = rows
    return info


def run(args):
    """Run the benchmark; print the headline; return 0."""
    common.print_header(NAME, DESCRIPTION)
    bench = settings_from_args(args)
    t0 = time.perf_counter()
    info = run_benchmark(bench, Path(args.out), not args.no_plots)
    elapsed = time.perf_counter() - t0
    print(markdown_table(info['summary']))
    for k, v in info['headline'].items():
        if v == v:
            print(f'  {k:<52s} {1e3 * v:5.1f} mm' if '_error_m_' in k
                  else f'  {k:<52s} {100 * v:5.1f} %')
    print(f'  noise std [m]: {info["noise_m"]}')
    print(f'  wrote {args.out}/ in {elapsed:.0f} s ({bench.workers} workers)')
    return 0
