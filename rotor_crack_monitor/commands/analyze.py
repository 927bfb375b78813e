# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor analyze BAG [--json] [--config YAML]``: run the bank on a rig bag.

Offline, no ROS graph: the bag's rig streams are read into one record, the observer bank
(config/monitor.yaml) runs over it, and the indicators of the last complete window (after
settling) go to the chi-square detector and the paper's localiser. Text output: one line per
candidate and the located crack; ``--json``: one strict JSON object (`core.jsonsafe`: a number
that is not finite is null) with ``located_element`` (int or null), ``position_m`` ([m], null
when nothing is located), ``detected``, ``scores`` (over candidates), ``candidates``,
``statistic``, ``threshold``, ``indicators`` (per-candidate lists) and ``warnings`` (list of
str, also printed to stderr: windows whose shaft speed departs from the design speed by more
than `SPEED_TOLERANCE`), ``record_rate_hz`` and ``monitor_rate_hz``. A bag at another sample
rate than ``observer.sample_rate_hz`` (a DAQ's 2.56 .. 25.6 kHz, e.g. from ``import-daq``) is
resampled to it first (`core.monitor.resample`: anti-alias FIR, interpolated shaft angle; the
decision and its measurement are in that module and the README). Bad input is an error naming
what is wrong (exit 2): an unreadable, truncated or empty bag, a bag without the rig streams,
non-finite samples, a gap in the sample times, a rate that is not a small rational multiple of
the observers'. The rig model is the bag's own (the ``rig`` of ``/rig/info``), else
config/rig.yaml; ``--rig-config`` overrides it (`bag_rig`), with a warning naming the fields
that differ from the bag's.
"""

import sys

SPEED_TOLERANCE = 0.05  # as the nodes' speed_tolerance parameter [-]
NO_BASELINE_WARNING = (
    'no baseline: the thresholds come from the configured probe noise '
    '(detector.probe_noise_m = {noise:g} m) and assume a rotor with no 2X..4X of its own; probe '
    "runout, shaft asymmetry or misalignment will raise alarms. Learn the machine's baseline "
    'with `rotor-crack-monitor calibrate` and pass it with --baseline')


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory with the rig streams')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--config', metavar='YAML', default=None,
                        help='monitor configuration (default config/monitor.yaml)')
    parser.add_argument('--rig-config', metavar='YAML', default=None,
                        help="rig configuration (default: the bag's own, from /rig/info, "
                             'else config/rig.yaml)')
    parser.add_argument('--baseline', metavar='FILE', default=None,
                        help='learned baseline (`rotor-crack-monitor calibrate`): detect and '
                             'locate the change against it')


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


def analyze_record(record, monitor=None, rig=None, baseline=None):
    """
    Run the bank over a `RigRecord`; return a JSON-ready dict (see module docstring).

    A record at another rate than ``observer.sample_rate_hz`` (a DAQ's 2.56 .. 25.6 kHz) is
    first resampled to it (`core.monitor.resample`: anti-alias FIR, interpolated shaft angle).

    :param baseline: a `core.monitor.change.LearnedBaseline` (already checked against `rig`
        and `monitor`), or None for the configured-noise detector.
    :raises ValueError: a record too short for one window after settling, uneven or gapped
        sample times, or a rate that is not a small rational multiple of the observers'.
    """
    import numpy as np

    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.core.monitor.change import ChangeMonitor
    from rotor_crack_monitor.core.monitor.change import matched_localiser
    from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
    from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
    from rotor_crack_monitor.core.monitor.localise import build_localiser
    from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
    from rotor_crack_monitor.core.monitor.transient import TransientBaseline
    from rotor_crack_monitor.core.rig.crack import crackable_elements
    from rotor_crack_monitor.progress import progress

    monitor = load_monitor() if monitor is None else monitor
    model = build_model(load_rig() if rig is None else rig)
    record, rate_in = at_monitor_rate(record, monitor)
    rate = monitor.observer.sample_rate_hz
    dt = 1.0 / rate
    offline = OfflineMonitor.build(model, monitor)
    bank, window = offline.bank, offline.window_samples
    speed = float(np.mean(record.shaft_speed_rad_s))
    det = HarmonicDetector(bank.designs, monitor.detector, window, speed)
    windows = offline.windows(record, monitor, det, lambda blocks, n: progress(
        blocks, 'analyze', n, 'blocks'))
    if not windows:
        ind = monitor.indicators
        start, last = IndicatorAccumulator(ind, dt).first_window_span_s(record.t_s[0])
        if ind.order_domain:   # windows follow the measured angle, not the clock
            kept = np.asarray(record.shaft_angle_rad)[record.t_s >= start]
            revs = float(kept[-1] - kept[0]) / (2.0 * np.pi) if kept.size else 0.0
            raise ValueError(
                f'no complete indicator window in the record (t = {float(record.t_s[0]):.6g}..'
                f'{float(record.t_s[-1]):.6g} s): order-domain windows of window_revolutions '
                f'= {ind.window_revolutions:g} rev start on multiples of hop_revolutions = '
                f'{ind.hop_revolutions:g} rev of the measured shaft angle, from settle_s = '
                f'{ind.settle_s:g} s after the first sample (t = {start:.6g} s); the record '
                f'turns {revs:.4g} rev after that, a window needs up to window_revolutions + '
                'hop_revolutions; record a longer run or shorten window_revolutions, '
                'hop_revolutions or settle_s (monitor.yaml indicators)')
        raise ValueError(
            f'no complete indicator window in the record (t = {float(record.t_s[0]):.6g}..'
            f'{float(record.t_s[-1]):.6g} s, {len(record) * dt:.6g} s): windows start on '
            f'multiples of hop_s = {ind.hop_s:g} s of the rig clock, at least settle_s = '
            f'{ind.settle_s:g} s after the first sample, so the first window starts at t = '
            f'{start:.6g} s and needs samples up to t = {last:.6g} s (window_s = '
            f'{ind.window_s:g} s); record a longer run or shorten hop_s, settle_s or window_s '
            '(monitor.yaml indicators)')
    design = float(bank.designs[0].model.speed_rad_s)
    warnings = []
    if monitor.schedule.enabled:   # observers valid over the range, not at one speed
        off = [w.indicators for w in windows if not bank.in_range(w.indicators.speed_rad_s)]
        if off:
            lo, hi = monitor.schedule.speed_range_hz
            warnings.append(
                f"shaft speed outside the observers' range {lo:g}-{hi:g} Hz "
                f'(schedule.speed_range_hz) in {len(off)} of {len(windows)} windows: those '
                'windows are not valid')
    elif off := [w.indicators for w in windows
                 if abs(w.indicators.speed_rad_s - design) > SPEED_TOLERANCE * design]:
        warnings.append(
            f'shaft speed departs from the design speed {design / (2 * np.pi):.3f} Hz by more '
            f'than {100 * SPEED_TOLERANCE:g} % in {len(off)} of {len(windows)} windows (ending '
            f'at {off[0].t_end_s:.3f}..{off[-1].t_end_s:.3f} s, '
            f'{min(i.speed_rad_s for i in off) / (2 * np.pi):.3f}..'
            f'{max(i.speed_rad_s for i in off) / (2 * np.pi):.3f} Hz): the observers are '
            'designed at one speed; those windows are not valid')
    last = windows[-1]
    loc = build_localiser(model, bank, monitor.localiser, monitor.detector.probe_noise_m,
                          window, speed,
                          crackable_elements(model.config, monitor.candidate_span))
    if baseline is None:
        warnings.append(NO_BASELINE_WARNING.format(noise=monitor.detector.probe_noise_m))
        location = loc.locate(last.indicators, last.detected)
        statistic, threshold = last.statistic.tolist(), last.threshold
        detected_windows = int(sum(bool(w.detected) for w in windows))
        baseline_info = None
    elif isinstance(baseline, TransientBaseline):
        location, statistic, threshold, detected_windows, baseline_info = _judge_transient(
            model, bank, monitor, window, windows, baseline)
    else:
        matched = matched_localiser(model, bank.designs, monitor, window, speed)
        change = ChangeMonitor(baseline, matched,
                               monitor.detector.harmonics, monitor.change)
        name = monitor.change.alarm_statistic
        detected_windows = 0
        for w in windows:   # every window, in order: the location averages the last ones
            y = offline.probe_coefficients([w])[0]
            detected, stats = change.detect(y)
            detected_windows += int(detected)
            location = change.locate(y, detected)
        statistic = (stats['glr_elements'].tolist() if name == 'glr'
                     else [stats['hotelling']])
        threshold = change.threshold
        baseline_info = {'alarm_statistic': name,
                         'statistics': {k: stats[k] for k in ('glr', 'hotelling', 't1x')},
                         'thresholds': dict(baseline.thresholds),
                         'learned_from_s': baseline.record_s,
                         'sources': list(baseline.sources)}
    out = location.as_dict()
    out.update(localiser=monitor.localiser.method if baseline is None else 'matched_change',
               statistic=statistic, threshold=threshold, n_windows=len(windows),
               record_rate_hz=rate_in, monitor_rate_hz=rate,
               bank_candidates=[int(q) for q in bank.candidates],
               detected_windows=detected_windows, indicators=last.indicators.as_dict(),
               baseline=baseline_info, warnings=warnings)
    return out


def _judge_transient(model, bank, monitor, window, windows, baseline):
    """
    Judge every window against a transient baseline, as the live localiser does.

    Returns (location, statistic [-] (1,), threshold, detected windows, baseline info). The
    location is that of the last window in ERROR (``localiser`` danger_windows consecutive
    detected windows), else of the last judged window: in a coast-down the last window is at
    the lowest speed, not where the crack showed best.
    """
    import numpy as np

    from rotor_crack_monitor.core.monitor.online import persistent_verdicts
    from rotor_crack_monitor.core.monitor.online import WindowJudge

    judge = WindowJudge(model, bank, monitor, None, window, baseline=baseline)
    detected_windows = judged = errors = 0
    last = alarm = None
    for ind, v, error in persistent_verdicts(judge, (w.indicators for w in windows)):
        if not v.statistics['judged']:
            continue
        judged += 1
        last = (v, ind)
        detected_windows += int(v.detected)
        if error:
            errors += 1
            alarm = last
    if last is None:
        lo, hi = baseline.speed_range_hz
        raise ValueError(f'no window of the record lies in the speeds the transient baseline '
                         f'was learned over ({lo:.2f}-{hi:.2f} Hz)')
    v, ind = alarm if alarm is not None else last
    info = {'alarm_statistic': monitor.change.alarm_statistic, 'kind': 'transient',
            'statistics': {k: v.statistics[k] for k in ('glr', 'hotelling')},
            'thresholds': {k: baseline.thresholds[k] for k in ('glr', 'hotelling')},
            'passes': baseline.n_passes, 'sources': list(baseline.sources),
            'judged_windows': judged, 'error_windows': errors,
            'located_at_speed_hz': float(ind.speed_rad_s / (2 * np.pi)),
            'located_at_t_s': float(ind.t_end_s)}
    return v.location, [v.statistic_max], v.threshold, detected_windows, info


def at_monitor_rate(record, monitor):
    """
    Return (record at ``observer.sample_rate_hz``, the record's own rate [Hz]).

    :raises ValueError: gapped or uneven sample times, or an unsupported rate ratio.
    """
    from rotor_crack_monitor.core.monitor.resample import record_rate_hz
    from rotor_crack_monitor.core.monitor.resample import resample_record

    rate_in = record_rate_hz(record)  # raises on a gap or uneven step
    return resample_record(record, monitor.observer.sample_rate_hz), rate_in


def run(args):
    """Analyze the bag; print text or JSON; return 0."""
    from rotor_crack_monitor.core import jsonsafe
    from rotor_crack_monitor.core.monitor.bank import load_monitor
    from rotor_crack_monitor.io.bag import read_rig_record

    from rotor_crack_monitor.core.monitor.change import fingerprint
    from rotor_crack_monitor.core.monitor.transient import load_baseline

    monitor = load_monitor(args.config)
    rig, rig_warnings = bag_rig(args.bag, args.rig_config)
    baseline = None
    if args.baseline is not None:   # checked before the bag is read: a bad file costs nothing
        baseline = load_baseline(args.baseline, *fingerprint(rig, monitor))
    record = read_rig_record(args.bag, rig)
    res = analyze_record(record, monitor, rig, baseline)
    res['warnings'] = rig_warnings + res['warnings']
    for warning in res['warnings']:
        print(f'warning: {warning}', file=sys.stderr)
    if args.json:
        sys.stdout.write(jsonsafe.dumps(res) + '\n')
        return 0
    ind = res['indicators']
    base = res['baseline']
    print(f'{"q":>3} {"|mean x_a|":>12} {"std x_a":>12} {"|mean v_a|":>12} {"std v_a":>12} '
          f'{"2X x_a":>12}' + ('' if base else f' {"T":>10} {"score":>7}'))
    # rows are the bank's candidates; the localiser's scores are over its elements
    score_of = dict(zip(res['candidates'], res['scores']))
    for j, q in enumerate(res['bank_candidates']):
        score = score_of.get(q, float('nan'))
        print(f'{q:>3} {ind["abs_mean_x"][j]:12.4g} {ind["std_x"][j]:12.4g} '
              f'{ind["abs_mean_v"][j]:12.4g} {ind["std_v"][j]:12.4g} '
              f'{ind["harmonic_amplitudes_x"][j][1]:12.4g}'
              + ('' if base else f' {res["statistic"][j]:10.4g} {score:7.3f}'))
    verdict = 'detected' if res['detected'] else 'not detected'
    if base:
        stats = ', '.join(f'{k} {v:.4g} (threshold {base["thresholds"][k]:.4g})'
                          for k, v in base['statistics'].items())
        print(f'change against the baseline: {stats}; alarm on {base["alarm_statistic"]}')
    if base and base.get('kind') == 'transient':
        print(f'transient: {base["judged_windows"]} windows judged, {base["error_windows"]} '
              f'in ERROR; location from the window ending at {base["located_at_t_s"]:.2f} s, '
              f'{base["located_at_speed_hz"]:.2f} Hz')
    print(f'crack {verdict} (max statistic {max(res["statistic"]):.4g}, threshold '
          f'{res["threshold"]:.4g}; {res["detected_windows"]} of {res["n_windows"]} windows)')
    if res['detected']:
        print(f'located element ({res["localiser"]} localiser): {res["located_element"]} at '
              f'{res["position_m"]:.4f} m, confidence {res["confidence"]:.2f}'
              + (f', ambiguous with {res["ambiguous"]}' if res['ambiguous'] else ''))
    return 0
