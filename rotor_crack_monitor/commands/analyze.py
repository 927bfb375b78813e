# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor analyze BAG [--json] [--config YAML]``: run the bank on a rig bag.

Offline, no ROS graph: the bag's rig streams are read into one record, the observer bank
(config/monitor.yaml) runs over it, and the indicators of the last complete window (after
settling) go to the chi-square detector and the paper's localiser. Text output: one line per
candidate and the located crack; ``--json``: an object with ``located_element`` (int or
null), ``detected``, ``scores`` (over candidates), ``candidates``, ``statistic``,
``threshold``, ``indicators`` (per-candidate lists) and ``warnings`` (list of str, also
printed to stderr: windows whose shaft speed departs from the design speed by more than
`SPEED_TOLERANCE`), ``record_rate_hz`` and ``monitor_rate_hz``. A bag at another sample rate
than ``observer.sample_rate_hz`` (a DAQ's 2.56 .. 25.6 kHz, e.g. from ``import-daq``) is
resampled to it first (`core.monitor.resample`: anti-alias FIR, interpolated shaft angle;
the decision and its measurement are in that module and the README). Bad input is an error
naming what is wrong (exit 2): an unreadable, truncated or empty bag, a bag without the rig
streams, non-finite samples, a gap in the sample times, a rate that is not a small rational
multiple of the observers'.
"""

import json
import sys

SPEED_TOLERANCE = 0.05  # as the nodes' speed_tolerance parameter [-]


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory with the rig streams')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--config', metavar='YAML', default=None,
                        help='monitor configuration (default config/monitor.yaml)')
    parser.add_argument('--rig-config', metavar='YAML', default=None,
                        help='rig configuration (default config/rig.yaml)')


def analyze_record(record, monitor=None, rig=None):
    """
    Run the bank over a `RigRecord`; return a JSON-ready dict (see module docstring).

    A record at another rate than ``observer.sample_rate_hz`` (a DAQ's 2.56 .. 25.6 kHz) is
    first resampled to it (`core.monitor.resample`: anti-alias FIR, interpolated shaft angle).

    :raises ValueError: a record too short for one window after settling, uneven or gapped
        sample times, or a rate that is not a small rational multiple of the observers'.
    """
    import numpy as np

    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
    from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
    from rotor_crack_monitor.core.monitor.localise import build_localiser
    from rotor_crack_monitor.core.monitor.resample import record_rate_hz
    from rotor_crack_monitor.core.monitor.resample import resample_record
    from rotor_crack_monitor.progress import progress

    monitor = load_monitor() if monitor is None else monitor
    model = build_model(load_rig() if rig is None else rig)
    rate = monitor.observer.sample_rate_hz
    dt = 1.0 / rate
    rate_in = record_rate_hz(record)  # raises on a gap or uneven step
    record = resample_record(record, rate)
    bank = ObserverBank(model, monitor.candidates, monitor.auxiliary, monitor.observer)
    window = int(round(monitor.indicators.window_s / dt))
    speed = float(np.mean(record.shaft_speed_rad_s))
    det = HarmonicDetector(bank.designs, monitor.detector, window, speed)
    acc = IndicatorAccumulator(monitor.indicators, dt, det)
    windows = []
    for block in progress(record.blocks(1000), 'analyze', -(-len(record) // 1000), 'blocks'):
        windows += acc.update(bank.update(block))
    if not windows:
        raise ValueError(f'record of {len(record) * dt:.3g} s is shorter than settle_s + '
                         f'window_s = {monitor.indicators.settle_s + monitor.indicators.window_s}'
                         ' s')
    design = float(bank.designs[0].model.speed_rad_s)
    off = [w.indicators for w in windows
           if abs(w.indicators.speed_rad_s - design) > SPEED_TOLERANCE * design]
    warnings = []
    if off:
        warnings.append(
            f'shaft speed departs from the design speed {design / (2 * np.pi):.3f} Hz by more '
            f'than {100 * SPEED_TOLERANCE:g} % in {len(off)} of {len(windows)} windows (ending '
            f'at {off[0].t_end_s:.3f}..{off[-1].t_end_s:.3f} s, '
            f'{min(i.speed_rad_s for i in off) / (2 * np.pi):.3f}..'
            f'{max(i.speed_rad_s for i in off) / (2 * np.pi):.3f} Hz): the observers are '
            'designed at one speed; those windows are not valid')
    last = windows[-1]
    loc = build_localiser(model, bank, monitor.localiser, monitor.detector.probe_noise_m,
                          window, speed)
    location = loc.locate(last.indicators, last.detected)
    out = location.as_dict()
    out.update(localiser=monitor.localiser.method,
               statistic=last.statistic.tolist(), threshold=last.threshold,
               n_windows=len(windows), record_rate_hz=rate_in, monitor_rate_hz=rate,
               detected_windows=int(sum(bool(w.detected) for w in windows)),
               indicators=last.indicators.as_dict(), warnings=warnings)
    return out


def run(args):
    """Analyze the bag; print text or JSON; return 0."""
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.io.bag import read_rig_record

    record = read_rig_record(args.bag)
    res = analyze_record(record, load_monitor(args.config), load_rig(args.rig_config))
    for warning in res['warnings']:
        print(f'warning: {warning}', file=sys.stderr)
    if args.json:
        json.dump(res, sys.stdout)
        sys.stdout.write('\n')
        return 0
    ind = res['indicators']
    print(f'{"q":>3} {"|mean x_a|":>12} {"std x_a":>12} {"|mean v_a|":>12} {"std v_a":>12} '
          f'{"2X x_a":>12} {"T":>10} {"score":>7}')
    for j, q in enumerate(res['candidates']):
        print(f'{q:>3} {ind["abs_mean_x"][j]:12.4g} {ind["std_x"][j]:12.4g} '
              f'{ind["abs_mean_v"][j]:12.4g} {ind["std_v"][j]:12.4g} '
              f'{ind["harmonic_amplitudes_x"][j][1]:12.4g} {res["statistic"][j]:10.4g} '
              f'{res["scores"][j]:7.3f}')
    verdict = 'detected' if res['detected'] else 'not detected'
    print(f'crack {verdict} (max T {max(res["statistic"]):.4g}, threshold '
          f'{res["threshold"]:.4g}; {res["detected_windows"]} of {res["n_windows"]} windows)')
    if res['detected']:
        print(f'located element ({res["localiser"]} localiser): {res["located_element"]} at '
              f'{res["position_m"]:.4f} m, confidence {res["confidence"]:.2f}'
              + (f', ambiguous with {res["ambiguous"]}' if res['ambiguous'] else ''))
    return 0
