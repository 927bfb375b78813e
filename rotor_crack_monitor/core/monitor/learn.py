# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Learning a machine's baseline from healthy records: what `calibrate` runs. No ROS.

Each record goes through the same stream and windows as `analyze` (`offline.OfflineMonitor`)
and the live graph. Records at constant speed pool their windows' probe coefficients into a
`LearnedBaseline` (`change.learn_for_monitor`: reference, covariance, thresholds); records
that are speed transients of one profile (window speeds spanning more than
``transient.min_speed_span``) are each one healthy pass of a `TransientBaseline`
(`transient.learn_transient`). A window the judge would not judge is never learned from:
off the observers' speed or non-finite, `calibrate` refuses the record, naming it; over
samples of a NOT OK channel (`health`: e.g. the probes outside their linear range through
a resonance), the window is left out with a warning, and a record left without windows is
refused.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import transient
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.baseline import fingerprint
from rotor_crack_monitor.core.monitor.baseline import TRANSIENT_STATISTICS
from rotor_crack_monitor.core.monitor.baseline import TransientBaseline
from rotor_crack_monitor.core.monitor.health import faults_text
from rotor_crack_monitor.core.monitor.judge import SpeedGate
from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
from rotor_crack_monitor.core.monitor.resample import at_rate
from rotor_crack_monitor.core.monitor.speed_grid import ScheduleSettings

TWO_PI = 2.0 * np.pi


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
        """Return the summary (what ``calibrate --json`` prints)."""
        return dict(self.summary)

    def to_json(self) -> str:
        """Return `to_dict` as strict JSON."""
        return jsonsafe.dumps(self.to_dict())


def learn_from_records(records, monitor, rig, sources=(), slow_roll=None,
                       progress=None) -> Calibration:
    """
    Learn a baseline from healthy `RigRecord`s (module docstring).

    :param monitor: MonitorConfig; ``rig``: RigConfig of the machine.
    :param sources: a name per record (bag paths), used in messages and stored in the file.
    :param slow_roll: a slow-roll `RigRecord` to fit the probe runout on, or None.
    :param progress: optional wrapper of the block iterators (`progress.progress` style).
    :raises BaselineError: (a ValueError) too short, off-speed, mixed or identical records,
        or records NOT OK throughout, with what to do.
    """
    model = build_model(rig)
    offline = OfflineMonitor.build(model, monitor)
    design = offline.design_speed_rad_s
    runs, record_s = [], 0.0
    for record in records:
        record, _rate = at_rate(record, monitor.observer.sample_rate_hz)
        runs.append(offline.windows(record, progress))
        record_s += len(record) * record.sample_period_s
    names = [sources[i] if i < len(sources) else f'record {i + 1}' for i in range(len(runs))]
    warnings = []
    for i, (name, windows) in enumerate(zip(names, runs)):
        bad = [w for w in windows if w.not_ok]
        if bad and len(bad) == len(windows):
            raise BaselineError(f'{name}: every window ({len(bad)}) over samples of NOT OK '
                                f'channels ({faults_text(bad[0].not_ok)}): calibrate on '
                                'records whose channels are OK (docs/channel_health.md)')
        if bad:
            warnings.append(f'{name}: {len(bad)} of {len(windows)} windows left out, over '
                            f'samples of NOT OK channels ({faults_text(bad[0].not_ok)}; '
                            f't = {bad[0].t_start_s:.3f}..{bad[-1].t_end_s:.3f} s)')
            runs[i] = [w for w in windows if not w.not_ok]
    matched = change.matched_localiser(model, offline.bank.designs, monitor,
                                       offline.window_samples, design)
    speeds = [np.array([w.speed_rad_s for w in r]) for r in runs]
    if any(transient.is_transient(s, monitor.transient) for s in speeds):
        base = _transient_baseline(runs, speeds, names, offline, matched, monitor, rig)
        return Calibration(base, transient_summary(base), warnings)
    # a constant-speed baseline maps every window at the design speed: its windows must lie
    # within judge.speed_tolerance of it, whether or not the observers have a speed range
    gate = SpeedGate(dataclasses.replace(monitor, schedule=ScheduleSettings()), design)
    ys = []
    for name, windows in zip(names, runs):
        off = [w for w in windows if gate.reason(w.speed_rad_s)]
        if off:
            raise BaselineError(f'{name}: {len(off)} of {len(windows)} windows not at the '
                                f'running speed ({gate.reason(off[0].speed_rad_s)}): '
                                'calibrate on records at the running speed')
        if windows:
            ys.append(offline.probe_coefficients(windows))
    y = np.concatenate(ys) if ys else np.zeros(
        (0, monitor.indicators.n_harmonics, rig.n_probes), complex)   # (n, H, 2P)
    runout = None
    if slow_roll is not None:
        runout = change.runout_from_slow_roll(slow_roll, monitor.indicators.n_harmonics)
    base = change.learn_for_monitor(y, monitor, rig, matched, design, record_s, sources,
                                    runout)
    return Calibration(base, summary(base, offline.window_samples), warnings)


def _transient_baseline(runs, speeds, names, offline, matched, monitor, rig):
    """Learn a `TransientBaseline`: every record one healthy pass."""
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
    return transient.learn_transient(passes, maps=maps, monitor=monitor, rig=rig_fp,
                                     monitor_fp=mon_fp, sources=names)


def summary(baseline, window_samples: int) -> dict:
    """Return what a user checks after calibrating at constant speed (units in the keys)."""
    # Hann-weighted fit: Var(Re y_k) = 3 sigma^2 / na for white noise of std sigma
    white = baseline.probe_noise_m() / np.sqrt(3.0 / window_samples)
    ref = baseline.compensated_reference()
    return {
        'kind': 'constant_speed',
        'windows': baseline.n_windows, 'independent_windows': baseline.n_independent,
        'record_s': baseline.record_s, 'speed_hz': baseline.speed_rad_s / TWO_PI,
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
