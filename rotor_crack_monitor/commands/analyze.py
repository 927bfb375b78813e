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
`SPEED_TOLERANCE`, a ``--rig-config`` that differs from the bag's). The rig model is the
bag's own (the ``rig`` of ``/rig/info``), else config/rig.yaml; ``--rig-config`` overrides
it (`bag_rig`). Bad input is an error naming what is wrong (exit 2): an unreadable,
truncated or empty bag, a bag without the rig streams, non-finite samples, a gap in the
sample times.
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
                        help="rig configuration (default: the bag's own, from /rig/info, "
                             'else config/rig.yaml)')


def bag_rig(bag_path, rig_config=None, info=None):
    """
    Return ``(rig, warnings)``: the rig model to analyse a bag with.

    The bag's own rig configuration (the ``rig`` of its ``/rig/info`` JSON, validated as
    YAML loading is) when it has one, else the packaged config/rig.yaml; ``rig_config`` (a
    YAML path, ``--rig-config``) overrides both, with a warning naming the fields in which it
    differs from the bag's.

    :param info: the bag's run metadata if already read (`io.bag.read_rig_info`).
    :raises ConfigError: the bag's rig configuration is invalid (and not overridden), or
        ``rig_config`` is.
    """
    from rotor_crack_monitor.core.model.config import config_differences
    from rotor_crack_monitor.core.model.config import ConfigError
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.model.config import rig_from_dict
    from rotor_crack_monitor.io.bag import read_rig_info
    from rotor_crack_monitor.io.contract import RIG_INFO_TOPIC

    info = read_rig_info(bag_path) if info is None else info
    source = f'{bag_path}: {RIG_INFO_TOPIC} rig'
    if rig_config is None:
        if info.get('rig') is None:
            return load_rig(), []
        return rig_from_dict(info['rig'], source), []
    rig = load_rig(rig_config)
    if info.get('rig') is None:
        return rig, []
    try:
        own = rig_from_dict(info['rig'], source)
    except ConfigError as exc:
        return rig, [f'the rig configuration in the bag is invalid ({exc}); using '
                     f'--rig-config {rig_config}']
    differ = config_differences(own, rig)
    if not differ:
        return rig, []
    return rig, [f'--rig-config {rig_config} differs from the rig configuration the bag was '
                 f'recorded with ({RIG_INFO_TOPIC}) in {", ".join(differ)}; analysing with '
                 '--rig-config']


def analyze_record(record, monitor=None, rig=None):
    """
    Run the bank over a `RigRecord`; return a JSON-ready dict (see module docstring).

    :raises ValueError: a record too short for one window after settling, or a sample rate
        that differs from the observers'.
    """
    import numpy as np

    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
    from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
    from rotor_crack_monitor.core.monitor.localise import build_localiser
    from rotor_crack_monitor.progress import progress

    monitor = load_monitor() if monitor is None else monitor
    model = build_model(load_rig() if rig is None else rig)
    dt = 1.0 / monitor.observer.sample_rate_hz
    if abs(record.sample_period_s - dt) > 1e-6 * dt:
        raise ValueError(f'record sample period {record.sample_period_s!r} s differs from the '
                         f"observers' {dt!r} s (observer.sample_rate_hz)")
    steps = np.diff(record.t_s)
    if steps.size and (np.abs(steps - dt) > 1e-3 * dt).any():
        i = int(np.argmax(np.abs(steps - dt) > 1e-3 * dt))
        raise ValueError(f'record has a gap or uneven step of {float(steps[i])!r} s after t = '
                         f'{float(record.t_s[i])!r} s (sample period {dt!r} s): the observers '
                         'need evenly spaced samples; analyze the parts separately')
    bank = ObserverBank(model, monitor.candidates, monitor.auxiliary, monitor.observer)
    window = int(round(monitor.indicators.window_s / dt))
    speed = float(np.mean(record.shaft_speed_rad_s))
    det = HarmonicDetector(bank.designs, monitor.detector, window, speed)
    acc = IndicatorAccumulator(monitor.indicators, dt, det)
    windows = []
    for block in progress(record.blocks(1000), 'analyze', -(-len(record) // 1000), 'blocks'):
        windows += acc.update(bank.update(block))
    if not windows:
        ind = monitor.indicators
        start, last = acc.first_window_span_s(record.t_s[0])
        raise ValueError(
            f'no complete indicator window in the record (t = {float(record.t_s[0]):.6g}..'
            f'{float(record.t_s[-1]):.6g} s, {len(record) * dt:.6g} s): windows start on '
            f'multiples of hop_s = {ind.hop_s:g} s of the rig clock, at least settle_s = '
            f'{ind.settle_s:g} s after the first sample, so the first window starts at t = '
            f'{start:.6g} s and needs samples up to t = {last:.6g} s (window_s = '
            f'{ind.window_s:g} s); record a longer run or shorten hop_s, settle_s or window_s '
            '(monitor.yaml indicators)')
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
               n_windows=len(windows),
               detected_windows=int(sum(bool(w.detected) for w in windows)),
               indicators=last.indicators.as_dict(), warnings=warnings)
    return out


def run(args):
    """Analyze the bag; print text or JSON; return 0."""
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.io.bag import read_rig_record

    record = read_rig_record(args.bag)
    rig, rig_warnings = bag_rig(args.bag, args.rig_config)
    res = analyze_record(record, load_monitor(args.config), rig)
    res['warnings'] = rig_warnings + res['warnings']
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
