# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor calibrate BAG [BAG ...] --out FILE``: learn a baseline.

Options ``--slow-roll BAG``, ``--extend FILE``, ``--config``, ``--rig-config``,
``--leave-out-not-ok``, ``--json``.

The bags are recordings of the healthy machine at its running speed (rig streams, as
`simulate` or the recorder write them), or healthy speed transients of one profile (run-ups
or coast-downs: window speeds spanning more than ``transient.min_speed_span``), each one pass
of a transient baseline (at least ``transient.min_passes``; the monitor config needs a
``schedule`` range, docs/transients.md). Each goes through the observer bank as in `analyze`
(`api.calibrate`, `core.monitor.learn`); the probe coefficients behind the bank's 1X..4X of
every window are pooled into their reference vectors, their window-to-window covariance
(noise, drift, jitter as measured) and the thresholds of every detection statistic at the
configured false-alarm rate. With ``--slow-roll BAG`` the runout vectors are fitted on a
slow-roll recording and stored too. The file (strict JSON: arrays as lists, complex numbers
as [re, im], the calibration windows as base64 of their float64 bytes) records the rig and
monitor configurations it was learned with; `analyze
--baseline` and the localiser's ``baseline`` parameter refuse it under others. With
``--extend FILE`` a constant-speed baseline is learned anew from FILE's stored calibration
windows and the bags' (as from all the records at once: a new healthy operating point
widens the envelope, the old bags are not needed); FILE is left as it was.

Refused (exit 2, nothing written): a record too short for the covariance (the message says
how many seconds more), windows off the design speed, a bag given twice (the same samples,
under any path), a bag with NOT OK channels (``--leave-out-not-ok`` leaves those windows out
instead, with a warning), a bag that looks changed against the others (a crack?), an
existing ``--out`` file, any bag `analyze` would refuse (`core.monitor.learn`). The file
carries a content digest: `analyze` and the localiser refuse it once edited. Warned about
(``warning:`` on stderr, ``warnings`` in ``--json``), the baseline written all the same: a
record that looks noise-free, calibration windows above their own thresholds more often than
the false-alarm rate allows (docs/baseline.md, "Warnings").
"""

import sys


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bags', metavar='BAG', nargs='+',
                        help='rosbag2 directories recorded on the healthy machine, each one '
                             'record: a bag (one file or split by the recorder) or a folder '
                             'of bags joined in time order into one record')
    parser.add_argument('--out', required=True, metavar='FILE',
                        help='baseline file to write (JSON; must not exist)')
    parser.add_argument('--slow-roll', metavar='BAG', default=None,
                        help='slow-roll recording: fit the probe runout vectors on it')
    parser.add_argument('--extend', metavar='FILE', default=None,
                        help='constant-speed baseline to extend: learn from its calibration '
                             "windows and the bags' as one calibration, with its "
                             'configurations (FILE is not changed; --out names the new one)')
    parser.add_argument('--config', metavar='YAML', default=None,
                        help="monitor configuration (default: the one the bags' rig names "
                             '(monitor_config, e.g. compressor_monitor.yaml), else '
                             'config/monitor.yaml)')
    parser.add_argument('--rig-config', metavar='YAML', default=None,
                        help="rig configuration (default: the bags' own, from /rig/info, else "
                             'config/rig.yaml)')
    parser.add_argument('--leave-out-not-ok', action='store_true',
                        help='leave the windows over NOT OK channels out, with a warning '
                             '(default: refuse such a bag; docs/channel_health.md)')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')


def run(args):
    """Learn the baseline, write it, print the summary; return 0."""
    from rotor_crack_monitor import api
    from rotor_crack_monitor.progress import progress

    cal = api.calibrate(args.bags, args.out, args.slow_roll, args.config, args.rig_config,
                        lambda blocks, n: progress(blocks, 'calibrate', n, 'blocks'),
                        args.leave_out_not_ok, args.extend)
    for warning in cal.warnings:
        print(f'warning: {warning}', file=sys.stderr)
    if args.json:
        sys.stdout.write(cal.to_json() + '\n')
        return 0
    info, out = cal.summary, args.out
    if info['kind'] == 'transient':
        lo, hi = info['speed_range_hz']
        print(f'transient baseline written to {out}: {info["passes"]} healthy passes, '
              f'{lo:.2f}-{hi:.2f} Hz, windows per pass {info["windows_per_pass"]}')
        print('pass-to-pass scatter of the 2X where nothing resonates [nm]: '
              + ', '.join(f'{v:.3g}' for v in info['noise_floor_2x_nm']))
        print('speed offset between passes explaining the resonances, 1X..4X [Hz]: '
              + ', '.join(f'{v:.3g}' for v in info['speed_scatter_hz']))
        for name, thr in info['thresholds'].items():
            print(f'{name:>9}: threshold {thr:.4g} at {info["false_alarm_rate"]:g} per window')
        return 0
    lo, hi = info['speed_range_hz']
    print(f'baseline written to {out}: {info["windows"]} windows '
          f'({info["independent_windows"]} independent) from {info["record_s"]:.0f} s of '
          f'{len(info["records"])} records at {lo:.3f}-{hi:.3f} Hz (centre '
          f'{info["speed_hz"]:.3f} Hz)')
    print('equivalent white probe noise at 2X [um rms]: '
          + ', '.join(f'{v:.3g}' for v in info['equivalent_white_noise_um_rms_at_2x']))
    note = ' (runout subtracted)' if info['runout_subtracted'] else ''
    vectors = zip(info['reference_2x_um_pp'], info['reference_2x_phase_deg'])
    print(f'reference 2X [um pp @ deg]{note}: '
          + ', '.join(f'{a:.3g}@{p:.0f}' for a, p in vectors))
    for name, thr in info['thresholds'].items():
        q = info['healthy_quantiles'][name]
        print(f'{name:>9}: threshold {thr:.4g} at {info["false_alarm_rate"]:g} per window; '
              f'healthy median {q["0.5"]:.4g}, 99 % {q["0.99"]:.4g}; calibration windows '
              f'above: {100 * info["calibration_exceedance"][name]:.2f} %')
    return 0
