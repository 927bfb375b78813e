# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Learning a machine's baseline from healthy records: what `calibrate` runs. No ROS.

Each record goes through the same stream and windows as `analyze` (`offline.OfflineMonitor`)
and the live graph. Records at constant speed pool their windows' probe coefficients into a
`LearnedBaseline` (`change.learn_for_monitor`: reference, covariance, thresholds); records
that are speed transients of one profile (window speeds spanning more than
``transient.min_speed_span``) are each one healthy pass of a `TransientBaseline`
(`transient.learn_transient`). `learn_from_windows` is the one place a baseline is learned
from records' windows (`calibrate` and the benchmarks). It refuses, naming the record
(docs/baseline.md, "The records"):

1. **A record given twice** (`record_digest`: the SHA-256 of its samples, so the same bag
   under another path or a copy counts; `learn_from_records`): its windows would count twice
   as independent (measured: glr threshold 39.9 from one 250 s record, 35.3 from it twice).
2. **Windows the judge would not judge**: off the observers' speed or non-finite; over
   samples of a NOT OK channel (`health`), naming the channels, the reason and the time
   span. ``leave_out_not_ok`` leaves the NOT OK windows out with a warning instead (the old
   behaviour, e.g. a coast-down whose probes leave their linear range through a resonance);
   a record left without windows is refused either way.
3. **A record that looks changed against the others** (`check_consistent`, with two records
   or more): its windows are judged against a leave-one-out baseline learned from the other
   records' windows exactly as the baseline is (`change.learn_for_monitor`,
   `transient.learn_transient`: no second pass through the bank), with the monitor's alarm
   statistic and threshold (`ChangeMonitor.detect`, `TransientMonitor.detect`). A healthy
   window exceeds at the rate a = max(false-alarm rate, fraction of the other records' own
   windows above that threshold: a machine whose healthy windows exceed more often than
   the Gaussian model says is not refused for it). k of n windows above is refused when
   P(Binomial(n', a) >= k') < `CHANGED_PROBABILITY`, with n', k' counted in independent
   (non-overlapping) windows, as the thresholds count them. Skipped with a warning when the
   others are too few to learn from (shorter than a baseline needs; a transient with fewer
   than ``transient.min_passes`` other passes). Two records that differ both look changed
   against each other: the refusal names both.

It warns (``Calibration.warnings``: printed by ``calibrate`` as ``warning:`` lines, and in
`Calibration.to_dict`), learning all the same:

4. **A record that looks noise-free** (`noise_free_warning`): a probe whose windows'
   coefficients at the detector harmonics scatter as white probe noise of less than
   `quantisation_floor_m` (the quantisation noise of a `ADC_BITS`-bit converter over the
   probe's linear range ``health.linear_range_m``, 6.9e-11 m at 2 mm) is named. No sensor
   chain delivers less broadband noise than its converter's quantisation; a record below it is
   synthetic (``simulate`` without noise: 7e-17..1.6e-14 m at 2X..4X) or processed, and its
   thresholds rest on numerical residue, not on the machine's noise (docs/baseline.md).
   The scatter is the narrowband view of the broadband level: for white noise of std sigma
   each harmonic's Hann-weighted fit varies by 3 sigma^2 / na in Re and in Im
   (`equivalent_white_noise_m`), so the number is the sample-level white noise that would
   give it; residues after removing only the shaft harmonics would keep the response to the
   exciter's force (a known input, not noise). Transient baselines: the pooled pass-to-pass
   floor the same way.
5. **Calibration windows above their own thresholds more often than the false-alarm rate
   allows** (`own_exceedance_warnings`, constant speed): for each statistic the monitor can
   alarm on (``glr``, ``hotelling``; ``t1x`` is reported only and moves with the thermal
   unbalance drift), k of the n pooled windows above the learned threshold warn when
   P(Binomial(n', alpha) >= k') < `OWN_EXCEEDANCE_PROBABILITY`, n' and k' in independent
   windows as in 3 (at alpha = 1e-3 and 124 independent windows: 3 or more). The
   thresholds assume Gaussian windows; this says the machine's are not.

6. **Extending a baseline** (``calibrate --extend FILE``, `stored_records`): a constant-speed
   baseline stores each record's window speeds and probe coefficients (`CalibrationRecord`);
   extending it learns from those and the new records' windows exactly as from all the
   records given at once (the same checks 1-5 over all of them, the same fit and thresholds),
   so an envelope grows with new healthy operating points without the old bags. The
   extended file's configurations are the stored ones (a monitor with others refuses it on
   load, as for judging); its runout is kept unless a slow roll is given. Refused: a record
   of the file given again, a new record that looks changed against the stored ones (3), a
   transient baseline or transient records (a pass set is learned anew from its passes), a
   file written before the windows were stored.
"""

import dataclasses
from dataclasses import dataclass
import hashlib

import numpy as np

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import transient
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.baseline import CalibrationRecord
from rotor_crack_monitor.core.monitor.baseline import fingerprint
from rotor_crack_monitor.core.monitor.baseline import independent_windows
from rotor_crack_monitor.core.monitor.baseline import required_windows
from rotor_crack_monitor.core.monitor.baseline import TRANSIENT_STATISTICS
from rotor_crack_monitor.core.monitor.baseline import TransientBaseline
from rotor_crack_monitor.core.monitor.health import faults_text
from rotor_crack_monitor.core.monitor.judge import SpeedGate
from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
from rotor_crack_monitor.core.monitor.resample import at_rate
from rotor_crack_monitor.core.monitor.speed_grid import ScheduleSettings

TWO_PI = 2.0 * np.pi
# a healthy record is refused as changed with at most this probability (module docstring, 3)
CHANGED_PROBABILITY = 1e-6
# a Gaussian machine's calibration is warned about its own windows with at most this
# probability (module docstring, 5): a warning, so one healthy calibration in a thousand
OWN_EXCEEDANCE_PROBABILITY = 1e-3
# resolution of the finest probe converter taken to exist [bit] (module docstring, 4)
ADC_BITS = 24


@dataclass
class Calibration:
    """
    A learned baseline and the summary a user checks after calibrating.

    ``baseline``: `LearnedBaseline` or `TransientBaseline`; ``summary``: JSON-ready dict
    (units in the keys; `summary`).
    """

    baseline: object
    summary: dict
    warnings: list = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict:
        """Return the summary and the ``warnings`` (what ``calibrate --json`` prints)."""
        return {**self.summary, 'warnings': list(self.warnings)}

    def to_json(self) -> str:
        """Return `to_dict` as strict JSON."""
        return jsonsafe.dumps(self.to_dict())


def record_names(n: int, sources=()) -> list:
    """Return a name per record: its source (bag path) when given, else 'record i'."""
    return [str(sources[i]) if i < len(sources) else f'record {i + 1}' for i in range(n)]


def record_digest(record) -> str:
    """
    Return the SHA-256 (hex) of a `RigRecord`'s samples: probes, forces, angle and speed.

    Not the clock: the same samples stamped anew are the same run of the machine.
    """
    h = hashlib.sha256()
    for a in (record.probes_m, record.amb_force_n, record.shaft_angle_rad,
              record.shaft_speed_rad_s):
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def check_distinct(records, names, extend=None) -> list:
    """
    Refuse a record given twice (module docstring, 1): `BaselineError` naming both.

    A record of the baseline being extended (`extend`: its stored digests) counts as given.
    Return the records' digests.
    """
    seen = {} if extend is None else {r.digest: f'{r.name} (in the baseline extended)'
                                      for r in extend.records if r.digest}
    digests = []
    for name, record in zip(names, records):
        digest = record_digest(record)
        if digest in seen:
            raise BaselineError(
                f'{name} is {seen[digest]} again (same samples): its windows would count twice '
                'as independent; give each run of the machine once')
        seen[digest] = name
        digests.append(digest)
    return digests


def learn_from_records(records, monitor, rig, sources=(), slow_roll=None, progress=None,
                       leave_out_not_ok: bool = False, extend=None) -> 'Calibration':
    """
    Learn a baseline from healthy `RigRecord`s (module docstring).

    :param monitor: MonitorConfig; ``rig``: RigConfig of the machine.
    :param sources: a name per record (bag paths), used in messages and stored in the file.
    :param slow_roll: a slow-roll `RigRecord` to fit the probe runout on, or None.
    :param progress: optional wrapper of the block iterators (`progress.progress` style).
    :param leave_out_not_ok: leave windows over NOT OK channels out (with a warning) instead
        of refusing the record.
    :param extend: a `LearnedBaseline` of this rig and monitor to extend (module docstring,
        6), or None.
    :raises BaselineError: (a ValueError) a record given twice, too short, off-speed, with
        NOT OK channels, looking changed against the others, or mixed records, with what to do.
    """
    records = list(records)
    names = record_names(len(records), sources)
    # before the bank: neither a file that cannot be extended nor a repeated record costs it
    prior = stored_records(extend)
    digests = check_distinct(records, names, extend)
    offline = OfflineMonitor.build(build_model(rig), monitor)
    runs, record_s = [], 0.0
    for record in records:
        record, _rate = at_rate(record, monitor.observer.sample_rate_hz)
        runs.append(offline.windows(record, progress))
        record_s += len(record) * record.sample_period_s
    if extend is not None:
        record_s += extend.record_s
    return learn_from_windows(runs, offline, monitor, rig, names, record_s, slow_roll,
                              leave_out_not_ok, digests=digests, prior=prior,
                              runout=None if extend is None else extend.runout)


def stored_records(extend) -> tuple:
    """
    Return the calibration records of a baseline to extend (() for None; module docstring, 6).

    :raises BaselineError: a transient baseline, or a file without its calibration windows.
    """
    if extend is None:
        return ()
    if isinstance(extend, TransientBaseline):
        raise BaselineError('--extend takes a constant-speed baseline; this one is of a '
                            'speed transient: calibrate again with its passes and the new ones')
    if not extend.records:
        raise BaselineError('the baseline to extend holds no calibration windows (written '
                            'before they were stored): calibrate again from its records '
                            f'({", ".join(extend.sources) or "not named"}) and the new ones')
    return extend.records


def learn_from_windows(runs, offline, monitor, rig, names, record_s: float = None,
                       slow_roll=None, leave_out_not_ok: bool = False,
                       matched=None, digests=None, prior=(),
                       runout=None) -> 'Calibration':
    """
    Learn a baseline from the complete bank windows of healthy records (module docstring).

    :param runs: per record, its windows (`Indicators`) in order (`OfflineMonitor.windows`).
    :param offline: the `OfflineMonitor` that made them; ``names``: a name per record.
    :param record_s: the records' total length [s] (None: the windows' spans).
    :param slow_roll: a slow-roll `RigRecord` to fit the runout on, or None; else
        ``runout``: (H, 2P) complex [m] or None (an extended baseline's, kept).
    :param matched: the bank's `MatchedLocaliser` if already designed (None: designed here).
    :param digests: a sample digest per record (`record_digest`; None: not known), stored.
    :param prior: `CalibrationRecord`s of a baseline being extended: learned from with the
        new records, first, as if they had been given again (module docstring, 6).
    :raises BaselineError: as `learn_from_records` (but a record given twice).
    """
    warnings = []
    runs = [ok_windows(name, windows, leave_out_not_ok, warnings)
            for name, windows in zip(names, runs)]
    design = offline.design_speed_rad_s
    if matched is None:
        matched = change.matched_localiser(offline.model, offline.bank.designs, monitor,
                                           offline.window_samples, design)
    speeds = [np.array([w.speed_rad_s for w in r]) for r in runs]
    if any(transient.is_transient(s, monitor.transient) for s in speeds):
        if prior:
            raise BaselineError('a constant-speed baseline cannot be extended with speed '
                                'transients: calibrate the transient from its passes alone')
        base = _transient_baseline(runs, speeds, names, offline, matched, monitor, rig,
                                   warnings)
        noise = equivalent_white_noise_m(np.sqrt(0.5 * (base.floor[:, :rig.n_probes]
                                                        + base.floor[:, rig.n_probes:])),
                                         offline.window_samples)
        warnings += noise_free_warning('the passes', noise, monitor, 'pass-to-pass')
        return Calibration(base, transient_summary(base), warnings)
    # a constant-speed baseline's observers and noise are those of the design speed: its
    # windows must lie within judge.speed_tolerance of it, whether or not the observers
    # have a speed range (each window is mapped to the probes at its own speed)
    gate = SpeedGate(dataclasses.replace(monitor, schedule=ScheduleSettings()), design)
    ys = []
    for name, windows in zip(names, runs):
        off = [w for w in windows if gate.reason(w.speed_rad_s)]
        if off:
            raise BaselineError(f'{name}: {len(off)} of {len(windows)} windows not at the '
                                f'running speed ({gate.reason(off[0].speed_rad_s)}): '
                                'calibrate on records at the running speed')
        ys.append(offline.probe_coefficients(windows) if windows else np.zeros(
            (0, monitor.indicators.n_harmonics, rig.n_probes), complex))   # (n, H, 2P)
    digests = [''] * len(ys) if digests is None else list(digests)
    # an extension learns as one calibration of the stored records and the new ones
    # (module docstring, 6): the same checks, fit and thresholds
    names = [r.name for r in prior] + list(names)
    ys = [r.coefficients for r in prior] + ys
    speeds = [r.speeds_rad_s for r in prior] + speeds
    digests = [r.digest for r in prior] + digests
    check_consistent(ys, speeds, names, monitor, rig, matched, design, warnings)
    for name, y in zip(names, ys):
        if len(y) > 1:
            noise = equivalent_white_noise_m(coefficient_scatter_m(y), offline.window_samples)
            warnings += noise_free_warning(name, noise, monitor)
    if record_s is None:
        record_s = sum(r[-1].t_end_s - r[0].t_start_s for r in runs if r)
    if slow_roll is not None:
        runout = change.runout_from_slow_roll(slow_roll, monitor.indicators.n_harmonics)
    base = change.learn_for_monitor(
        np.concatenate(ys), monitor, rig, matched, design, record_s, names, runout,
        np.concatenate(speeds),
        [CalibrationRecord(n, d, s, y) for n, d, s, y in zip(names, digests, speeds, ys)])
    warnings += own_exceedance_warnings(base)
    return Calibration(base, summary(base, offline.window_samples), warnings)


def ok_windows(name: str, windows: list, leave_out_not_ok: bool, warnings: list) -> list:
    """
    Return a record's windows over OK channels only (module docstring, 2).

    :raises BaselineError: some windows over samples of NOT OK channels (unless
        `leave_out_not_ok`: then left out, a warning appended to `warnings`), or all of them.
    """
    bad = [w for w in windows if w.not_ok]
    if not bad:
        return windows
    faults = {}   # every channel NOT OK in some window, with every fault seen
    for w in bad:
        for channel, kinds in dict(w.not_ok).items():
            faults[channel] = tuple(dict.fromkeys(faults.get(channel, ()) + tuple(kinds)))
    span = f'{faults_text(faults)}; t = {_spans_text(windows)}'
    remedy = 'calibrate on records whose channels are OK (docs/channel_health.md)'
    if len(bad) == len(windows):
        raise BaselineError(f'{name}: every window ({len(bad)}) over samples of NOT OK '
                            f'channels ({span}): {remedy}')
    if not leave_out_not_ok:
        raise BaselineError(f'{name}: {len(bad)} of {len(windows)} windows over samples of NOT '
                            f'OK channels ({span}): {remedy}, or leave those windows out '
                            '(calibrate --leave-out-not-ok)')
    warnings.append(f'{name}: {len(bad)} of {len(windows)} windows left out, over samples of '
                    f'NOT OK channels ({span})')
    return [w for w in windows if not w.not_ok]


def _spans_text(windows, shown: int = 4) -> str:
    """Return the time spans [s] of the runs of consecutive windows over NOT OK channels."""
    spans = []
    for before, w in zip([None] + windows[:-1], windows):
        if w.not_ok:
            if before is not None and before.not_ok:
                spans[-1][1] = w.t_end_s
            else:
                spans.append([w.t_start_s, w.t_end_s])
    text = ', '.join(f'{a:.3f}..{b:.3f}' for a, b in spans[:shown])
    return text + (f' and {len(spans) - shown} more' if len(spans) > shown else '') + ' s'


def exceedance_probability(hits: int, n: int, n_independent: int, rate: float) -> tuple:
    """
    Return ``(P, k')``: P(Binomial(n', rate) >= k'), the chance of so many exceedances.

    `hits` of `n` windows are above a threshold; n' = `n_independent` is the windows'
    independent (non-overlapping) worth and k' = floor(hits n' / n) that of the hits (module
    docstring, 3); P = 1 when k' = 0. ``rate``: a healthy window's probability to exceed [-].
    """
    k_ind = int(np.floor(hits * n_independent / n)) if n else 0
    if k_ind <= 0:
        return 1.0, k_ind
    from scipy import special   # here: thresholds only (0.03 s of import the start-up skips)

    return float(special.bdtrc(k_ind - 1, n_independent, rate)), k_ind   # P(X >= k')


def looks_changed(hits: int, n: int, rate: float, window_s: float, hop_s: float) -> bool:
    """
    Whether `hits` of `n` windows above the threshold are beyond healthy exceedances.

    `exceedance_probability` below `CHANGED_PROBABILITY`, for windows of `window_s` every
    `hop_s` [s] (module docstring, 3).
    """
    n_ind = independent_windows(n, window_s, hop_s)
    return exceedance_probability(hits, n, n_ind, rate)[0] < CHANGED_PROBABILITY


def own_exceedance_warnings(base) -> list:
    """
    Return a warning per alarm statistic whose calibration windows exceed it too often.

    Module docstring, 5: k of the baseline's n windows above its own threshold with
    `exceedance_probability` at its false-alarm rate below `OWN_EXCEEDANCE_PROBABILITY`.

    :param base: the `LearnedBaseline` just learned.
    """
    alpha, n, n_ind = base.false_alarm_rate, base.n_windows, base.n_independent
    out = []
    for stat in TRANSIENT_STATISTICS:   # those change.alarm_statistic may name
        hits = int(round(base.calibration_exceedance[stat] * n))
        p, k_ind = exceedance_probability(hits, n, n_ind, alpha)
        if p < OWN_EXCEEDANCE_PROBABILITY:
            out.append(f'{hits} of the {n} calibration windows ({100 * hits / n:.2f} %; '
                       f'{k_ind} of {n_ind} independent) exceed their own {stat} threshold '
                       f'{base.thresholds[stat]:.4g}, more often than the false-alarm rate '
                       f'{alpha:g} allows (P(Binomial({n_ind}, {alpha:g}) >= {k_ind}) = '
                       f'{p:.2g} < {OWN_EXCEEDANCE_PROBABILITY:g}): the windows are not the '
                       'Gaussian scatter the thresholds assume (drift, bursts, a noise-free '
                       'record?); expect more false alarms than the rate says')
    return out


def coefficient_scatter_m(y: np.ndarray) -> np.ndarray:
    """
    Return the scatter (H, 2P) of windows' probe coefficients, sqrt((var Re + var Im) / 2) [m].

    :param y: (n, H, 2P) complex [m], n >= 2 (variances with n - 1, as the covariance).
    """
    return np.sqrt(0.5 * (np.var(y.real, axis=0, ddof=1) + np.var(y.imag, axis=0, ddof=1)))


def equivalent_white_noise_m(scatter_m, window_samples: int) -> np.ndarray:
    """
    Return the white probe noise std [m] whose windows scatter as `scatter_m` [m].

    The Hann-weighted fit of `window_samples` samples: Var(Re y_k) = 3 sigma^2 / na.
    """
    return np.asarray(scatter_m) / np.sqrt(3.0 / window_samples)


def quantisation_floor_m(health) -> float:
    """
    Return the quantisation noise std [m] of an `ADC_BITS` converter over the linear range.

    LSB / sqrt(12), LSB = 2 ``health.linear_range_m`` / 2^ADC_BITS (module docstring, 4).
    """
    return 2.0 * health.linear_range_m / 2.0 ** ADC_BITS / np.sqrt(12.0)


def noise_free_warning(name: str, noise_m, monitor, kind: str = 'window-to-window') -> list:
    """
    Return ``[warning]`` when probes of record `name` look noise-free (module docstring, 4).

    :param noise_m: (H, 2P) equivalent white noise [m] of each probe coefficient
        (`equivalent_white_noise_m`); a probe is noise-free when it is below
        `quantisation_floor_m` at every detector harmonic.
    :return: [] when no probe is.
    """
    harmonics = list(monitor.detector.harmonics)
    level = np.max(np.asarray(noise_m)[[k - 1 for k in harmonics]], axis=0)   # (2P,)
    floor = quantisation_floor_m(monitor.health)
    quiet = np.flatnonzero(level < floor)
    if not quiet.size:
        return []
    probes = ', '.join(f'y{j + 1}' for j in quiet)
    orders = '..'.join(f'{k}X' for k in (harmonics[0], harmonics[-1]))
    return [f'{name}: probes {probes} look noise-free: their {kind} scatter at {orders} is '
            f'that of white probe noise of at most {level[quiet].max():.2g} m rms, below '
            f'{floor:.2g} m (the quantisation noise of a {ADC_BITS}-bit converter over the '
            f'probe linear range of +-{monitor.health.linear_range_m:g} m): no probe delivers '
            'that; a simulated record without noise? The thresholds then rest on numerical '
            'residue, not on the machine (simulate with --noise-std, or calibrate on measured '
            'records)']


def refuse_changed(found: list, n_records: int) -> None:
    """Raise the refusal naming the records that look changed (none: return)."""
    if not found:
        return
    either = (' (two records that differ: either may be the changed one; a third healthy '
              'record tells which)' if n_records == 2 and len(found) == 2 else '')
    raise BaselineError(f'{"; ".join(found)}: a crack? calibrate on healthy records{either}')


def check_consistent(ys, speeds, names, monitor, rig, matched, design_speed_rad_s: float,
                     warnings: list) -> None:
    """
    Refuse constant-speed records whose windows look changed against the others' (docstring, 3).

    :param ys: per record its windows' probe coefficients (n_i, H, 2P) complex [m].
    :param speeds: per record its windows' mean speeds (n_i,) [rad/s]. A record's windows
        outside the other records' envelope are not compared (an envelope baseline's records
        cover different speeds); a record with none inside is not compared (a warning).
    :raises BaselineError: naming each record that looks changed.
    """
    if len(ys) < 2:
        return
    window_s, hop_s = monitor.indicators.window_s, monitor.indicators.hop_s
    need = required_windows(monitor.change.min_windows_per_dimension, rig.n_probes)
    stat = monitor.change.alarm_statistic
    found = []
    for i, (name, y) in enumerate(zip(names, ys)):
        if not len(y):
            continue
        others = np.concatenate([o for j, o in enumerate(ys) if j != i])
        have = independent_windows(len(others), window_s, hop_s)
        if have < need:
            warnings.append(f'{name}: not compared with the other records: they give {have} '
                            f'independent windows, a baseline needs {need} (record longer to '
                            'have each record checked)')
            continue
        try:
            loo = change.learn_for_monitor(
                others, monitor, rig, matched, design_speed_rad_s, None,
                speeds_rad_s=np.concatenate([v for j, v in enumerate(speeds) if j != i]))
        except BaselineError as exc:   # the others alone span too few speeds for the envelope
            warnings.append(f'{name}: not compared with the other records: {exc}')
            continue
        judge = change.ChangeMonitor(loo, matched, monitor.detector.harmonics, monitor.change)
        inside = [(w, v) for w, v in zip(y, speeds[i])
                  if not loo.envelope_reason(v, monitor.change.envelope_margin)]
        if not inside:
            warnings.append(f'{name}: not compared with the other records: none of its '
                            'windows lies inside their speeds')
            continue
        hits = sum(judge.detect(w, v)[0] for w, v in inside)
        rate = max(loo.false_alarm_rate, loo.calibration_exceedance[stat])
        if looks_changed(hits, len(inside), rate, window_s, hop_s):
            found.append(f'{name} looks changed against the other records ({hits} of '
                         f'{len(inside)} windows above the {stat} threshold)')
    refuse_changed(found, len(ys))


def _transient_baseline(runs, speeds, names, offline, matched, monitor, rig, warnings):
    """Learn a `TransientBaseline`: every record one healthy pass (after `check_passes`)."""
    steady = [n for n, s in zip(names, speeds) if not transient.is_transient(s, monitor.transient)]
    if steady:
        raise BaselineError(
            f'{", ".join(steady)}: at constant speed while the other records are transients: '
            'calibrate transients of one profile together, constant-speed records apart')
    if not monitor.schedule.enabled:
        raise BaselineError(
            'the records are speed transients (window speeds '
            f'{min(s.min() for s in speeds) / TWO_PI:.1f}-'
            f'{max(s.max() for s in speeds) / TWO_PI:.1f} Hz) but the monitor has one '
            'observer design: set schedule.speed_range_hz in the monitor config '
            '(docs/transients.md)')
    maps = transient.SpeedMaps(matched, offline.bank, monitor.indicators.n_harmonics,
                               monitor.transient.speed_resolution_hz)
    passes = [(s, np.stack([maps.probe_coefficients(w) for w in r]))
              for s, r in zip(speeds, runs)]
    rig_fp, mon_fp = fingerprint(rig, monitor)
    check_passes(runs, passes, names, maps, monitor, rig_fp, mon_fp, warnings)
    return transient.learn_transient(passes, maps=maps, monitor=monitor, rig=rig_fp,
                                     monitor_fp=mon_fp, sources=names)


def check_passes(runs, passes, names, maps, monitor, rig_fp, mon_fp, warnings) -> None:
    """
    Refuse transient passes that look changed against the other passes (docstring, 3).

    :param runs: per pass its windows (`Indicators`); ``passes``: (speeds [rad/s], y).
    :raises BaselineError: naming each pass that looks changed.
    """
    if len(passes) < 2:
        return
    if len(passes) - 1 < monitor.transient.min_passes:
        warnings.append(f'the {len(passes)} passes were not compared with each other: leaving '
                        f'one out leaves fewer than transient.min_passes = '
                        f'{monitor.transient.min_passes} to learn from (calibrate '
                        f'{monitor.transient.min_passes + 1} or more to have each checked)')
        return
    stat = monitor.change.alarm_statistic
    found = []
    for i, name in enumerate(names):
        loo = transient.learn_transient([p for j, p in enumerate(passes) if j != i], maps=maps,
                                        monitor=monitor, rig=rig_fp, monitor_fp=mon_fp)
        judge = transient.TransientMonitor(loo, maps, monitor.detector.harmonics,
                                           monitor.change)
        own = [h for j, r in enumerate(runs) if j != i for h in _detections(judge, r)]
        hits = _detections(judge, runs[i])
        rate = max(loo.false_alarm_rate, float(np.mean(own)) if own else 0.0)
        if looks_changed(sum(hits), len(hits), rate, loo.window_s, loo.hop_s):
            found.append(f'{name} looks changed against the other passes ({sum(hits)} of '
                         f'{len(hits)} windows above the {stat} threshold)')
    refuse_changed(found, len(passes))


def _detections(judge, windows) -> list:
    """Return a `TransientMonitor`'s detections of the windows inside its baseline's speeds."""
    return [judge.detect(w)[0] for w in windows if judge.in_range(w)]


def summary(baseline, window_samples: int) -> dict:
    """Return what a user checks after calibrating at constant speed (units in the keys)."""
    white = equivalent_white_noise_m(baseline.probe_noise_m(), window_samples)
    ref = baseline.compensated_reference()
    return {
        'kind': 'constant_speed',
        'windows': baseline.n_windows, 'independent_windows': baseline.n_independent,
        'record_s': baseline.record_s, 'speed_hz': baseline.speed_rad_s / TWO_PI,
        'speed_range_hz': [v / TWO_PI for v in baseline.speed_range_rad_s],
        'records': [r.name for r in baseline.records],
        'equivalent_white_noise_um_rms_at_2x': (1e6 * white[1]).round(4).tolist(),
        'reference_2x_um_pp': (2e6 * np.abs(ref[1])).round(4).tolist(),
        'reference_2x_phase_deg': np.degrees(np.angle(ref[1])).round(1).tolist(),
        'runout_subtracted': baseline.runout is not None,
        'false_alarm_rate': baseline.false_alarm_rate,
        'thresholds': baseline.thresholds,
        'healthy_quantiles': baseline.healthy_quantiles,
        'calibration_exceedance': baseline.calibration_exceedance,
    }


def transient_summary(baseline: TransientBaseline) -> dict:
    """Return what a user checks after learning a transient baseline (units in the keys)."""
    lo, hi = baseline.speed_range_hz
    return {'kind': 'transient', 'passes': baseline.n_passes, 'speed_range_hz': [lo, hi],
            'windows_per_pass': [int(s.size) for s, _ in baseline.passes],
            'noise_floor_2x_nm': (1e9 * np.sqrt(baseline.floor[1])).round(2).tolist(),
            'speed_scatter_hz': baseline.speed_scatter_hz.round(4).tolist(),
            'degrees_of_freedom': baseline.floor_dof,
            'false_alarm_rate': baseline.false_alarm_rate,
            'thresholds': {k: baseline.thresholds[k] for k in TRANSIENT_STATISTICS}}
