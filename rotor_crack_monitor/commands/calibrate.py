# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor calibrate BAG [BAG ...] --out FILE [--slow-roll BAG]``: learn a baseline.

The bags are recordings of the healthy machine at its running speed (rig streams, as `simulate`
or the recorder write them), or healthy speed transients of one profile (run-ups or coast-
downs: window speeds spanning more than ``transient.min_speed_span``), each one pass of a
`core.monitor.transient.TransientBaseline` (at least ``transient.min_passes``; the monitor
config needs a ``schedule`` range, docs/transients.md). Each goes through the observer bank as
in `analyze`; the probe coefficients behind the bank's 1X..4X of every window are pooled, and
`core.monitor.change.learn_baseline` learns their reference vectors, their window-to-window
covariance (noise, drift, jitter as measured) and the thresholds of every detection statistic
at the configured false-alarm rate. With ``--slow-roll BAG`` the runout vectors are fitted on a
slow-roll recording and stored too. The file (JSON: arrays as lists, complex numbers as [re,
im]) records the rig and monitor configurations it was learned with; `analyze --baseline` and
the localiser's ``baseline`` parameter refuse it under others.

Refused (exit 2, nothing written): a record too short for the covariance (the message says
how many seconds more), windows off the design speed, an existing ``--out`` file, any bag
`analyze` would refuse.
"""

import sys


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bags', metavar='BAG', nargs='+',
                        help='rosbag2 directories recorded on the healthy machine')
    parser.add_argument('--out', required=True, metavar='FILE',
                        help='baseline file to write (JSON; must not exist)')
    parser.add_argument('--slow-roll', metavar='BAG', default=None,
                        help='slow-roll recording: fit the probe runout vectors on it')
    parser.add_argument('--config', metavar='YAML', default=None,
                        help='monitor configuration (default config/monitor.yaml)')
    parser.add_argument('--rig-config', metavar='YAML', default=None,
                        help="rig configuration (default: the bags' own, from /rig/info, else "
                             'config/rig.yaml)')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')


def calibrate_records(records, monitor, rig, sources=(), slow_roll=None):
    """
    Learn a `LearnedBaseline` from healthy `RigRecord`s (and a slow-roll record or None).

    :raises ValueError: (`BaselineError` and the record checks of analyze) with the reason.
    """
    import numpy as np

    from rotor_crack_monitor.commands.analyze import at_monitor_rate
    from rotor_crack_monitor.commands.analyze import SPEED_TOLERANCE
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.monitor import change
    from rotor_crack_monitor.core.monitor import transient
    from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
    from rotor_crack_monitor.progress import progress

    model = build_model(rig)
    offline = OfflineMonitor.build(model, monitor)
    design = float(offline.bank.designs[0].model.speed_rad_s)
    runs, record_s = [], 0.0
    for i, record in enumerate(records):
        record, _rate = at_monitor_rate(record, monitor)
        runs.append(offline.windows(record, monitor, progress=lambda b, n: progress(
            b, 'calibrate', n, 'blocks')))
        record_s += len(record) * record.sample_period_s
    names = [sources[i] if i < len(sources) else f'record {i + 1}' for i in range(len(runs))]
    matched = change.matched_localiser(model, offline.bank.designs, monitor,
                                       offline.window_samples, design)
    speeds = [np.array([w.indicators.speed_rad_s for w in r]) for r in runs]
    if any(transient.is_transient(s, monitor.transient) for s in speeds):
        return _transient_baseline(runs, speeds, names, offline, matched, monitor, rig)
    ys = []
    for name, windows in zip(names, runs):
        off = [w for w in windows
               if abs(w.indicators.speed_rad_s - design) > SPEED_TOLERANCE * design]
        if off:
            raise change.BaselineError(
                f'{name}: {len(off)} of {len(windows)} windows depart from the design speed '
                f'{design / (2 * np.pi):.3f} Hz by more than {100 * SPEED_TOLERANCE:g} %: '
                'calibrate on records at the running speed')
        if windows:
            ys.append(offline.probe_coefficients(windows))
    y = np.concatenate(ys) if ys else np.zeros(
        (0, monitor.indicators.n_harmonics, rig.n_probes), complex)   # (n, H, 2P)
    runout = None
    if slow_roll is not None:
        runout = change.runout_from_slow_roll(slow_roll, monitor.indicators.n_harmonics)
    return change.learn_for_monitor(y, monitor, rig, matched, design, record_s, sources,
                                    runout)


def _transient_baseline(runs, speeds, names, offline, matched, monitor, rig):
    """Learn a `transient.TransientBaseline`: every record one healthy pass."""
    import numpy as np

    from rotor_crack_monitor.core.monitor import change
    from rotor_crack_monitor.core.monitor import transient

    steady = [n for n, s in zip(names, speeds) if not transient.is_transient(s, monitor.transient)]
    if steady:
        raise change.BaselineError(
            f'{", ".join(steady)}: at constant speed while the other records are transients: '
            'calibrate transients of one profile together, constant-speed records apart')
    if not monitor.schedule.enabled:
        raise change.BaselineError(
            'the records are speed transients (window speeds '
            f'{min(s.min() for s in speeds) / (2 * np.pi):.1f}-'
            f'{max(s.max() for s in speeds) / (2 * np.pi):.1f} Hz) but the monitor has one '
            'observer design: set schedule.speed_range_hz in the monitor config '
            '(docs/transients.md)')
    maps = transient.SpeedMaps(matched, offline.bank, monitor.indicators.n_harmonics,
                               monitor.transient.speed_resolution_hz)
    passes = [(s, np.stack([maps.probe_coefficients(w.indicators) for w in r]))
              for s, r in zip(speeds, runs)]
    rig_fp, mon_fp = change.fingerprint(rig, monitor)
    return transient.learn_transient(passes, maps=maps, monitor=monitor, rig=rig_fp,
                                     monitor_fp=mon_fp, sources=names)


def summary(baseline, window_samples: int) -> dict:
    """Return what a user checks after calibrating (JSON-ready; units in the keys)."""
    import numpy as np

    # Hann-weighted fit: Var(Re y_k) = 3 sigma^2 / na for white noise of std sigma
    white = baseline.probe_noise_m() / np.sqrt(3.0 / window_samples)
    ref = baseline.compensated_reference()
    return {
        'windows': baseline.n_windows, 'independent_windows': baseline.n_independent,
        'record_s': baseline.record_s, 'speed_hz': baseline.speed_rad_s / (2 * np.pi),
        'equivalent_white_noise_um_rms_at_2x': (1e6 * white[1]).round(4).tolist(),
        'reference_2x_um_pp': (2e6 * np.abs(ref[1])).round(4).tolist(),
        'reference_2x_phase_deg': np.degrees(np.angle(ref[1])).round(1).tolist(),
        'runout_subtracted': baseline.runout is not None,
        'false_alarm_rate': baseline.false_alarm_rate,
        'thresholds': baseline.thresholds,
        'healthy_quantiles': baseline.healthy_quantiles,
        'calibration_exceedance': baseline.calibration_exceedance,
    }


def _print_transient(baseline, out, as_json: bool) -> int:
    """Print what a user checks after learning a transient baseline; return 0."""
    import numpy as np

    from rotor_crack_monitor.core import jsonsafe
    from rotor_crack_monitor.core.monitor.transient import STATISTICS

    lo, hi = baseline.speed_range_hz
    info = {'file': str(out), 'kind': 'transient', 'passes': baseline.n_passes,
            'speed_range_hz': [lo, hi],
            'windows_per_pass': [int(s.size) for s, _ in baseline.passes],
            'noise_floor_2x_nm': (1e9 * np.sqrt(baseline.floor[1])).round(2).tolist(),
            'speed_scatter_hz': baseline.speed_scatter_hz.round(4).tolist(),
            'degrees_of_freedom': baseline.floor_dof,
            'false_alarm_rate': baseline.false_alarm_rate,
            'thresholds': {k: baseline.thresholds[k] for k in STATISTICS}}
    if as_json:
        sys.stdout.write(jsonsafe.dumps(info) + '\n')
        return 0
    print(f'transient baseline written to {out}: {info["passes"]} healthy passes, '
          f'{lo:.2f}-{hi:.2f} Hz, windows per pass {info["windows_per_pass"]}')
    print('pass-to-pass scatter of the 2X where nothing resonates [nm]: '
          + ', '.join(f'{v:.3g}' for v in info['noise_floor_2x_nm']))
    print('speed offset between passes explaining the resonances, 1X..4X [Hz]: '
          + ', '.join(f'{v:.3g}' for v in info['speed_scatter_hz']))
    for name, thr in info['thresholds'].items():
        print(f'{name:>9}: threshold {thr:.4g} at {baseline.false_alarm_rate:g} per window')
    return 0


def run(args):
    """Learn the baseline, write it, print the summary; return 0."""
    from pathlib import Path

    from rotor_crack_monitor.commands.analyze import bag_rig
    from rotor_crack_monitor.core import jsonsafe
    from rotor_crack_monitor.core.model.config import config_differences
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.core.monitor.transient import TransientBaseline
    from rotor_crack_monitor.io.bag import read_rig_record

    out = Path(args.out)
    if out.exists():
        raise ValueError(f'{out} exists: choose another --out (a baseline is never '
                         'overwritten)')
    monitor = load_monitor(args.config)
    rigs = [bag_rig(b, args.rig_config) for b in args.bags]   # as analyze chooses the model
    rig = rigs[0][0]
    for bag, (other, warnings) in zip(args.bags, rigs):
        for warning in warnings:
            print(f'warning: {bag}: {warning}', file=sys.stderr)
        differ = config_differences(rig, other)
        if differ:
            raise ValueError(f'{bag} was recorded on another rig than {args.bags[0]} (differs '
                             f'in {", ".join(differ[:5])}): calibrate one machine at a time')
    records = [read_rig_record(b, rig) for b in args.bags]
    slow = read_rig_record(args.slow_roll, rig) if args.slow_roll else None
    baseline = calibrate_records(records, monitor, rig, tuple(args.bags), slow)
    baseline.save(out)
    if isinstance(baseline, TransientBaseline):
        return _print_transient(baseline, out, args.json)
    window = int(round(monitor.indicators.window_s * monitor.observer.sample_rate_hz))
    info = summary(baseline, window)
    info['file'] = str(out)
    if args.json:
        sys.stdout.write(jsonsafe.dumps(info) + '\n')
        return 0
    print(f'baseline written to {out}: {info["windows"]} windows '
          f'({info["independent_windows"]} independent) from {info["record_s"]:.0f} s at '
          f'{info["speed_hz"]:.3f} Hz')
    print('equivalent white probe noise at 2X [um rms]: '
          + ', '.join(f'{v:.3g}' for v in info['equivalent_white_noise_um_rms_at_2x']))
    note = ' (runout subtracted)' if baseline.runout is not None else ''
    vectors = zip(info['reference_2x_um_pp'], info['reference_2x_phase_deg'])
    print(f'reference 2X [um pp @ deg]{note}: '
          + ', '.join(f'{a:.3g}@{p:.0f}' for a, p in vectors))
    for name, thr in info['thresholds'].items():
        q = info['healthy_quantiles'][name]
        print(f'{name:>9}: threshold {thr:.4g} at {baseline.false_alarm_rate:g} per window; '
              f'healthy median {q["0.5"]:.4g}, 99 % {q["0.99"]:.4g}; calibration windows '
              f'above: {100 * info["calibration_exceedance"][name]:.2f} %')
    return 0
