# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor analyze BAG [--baseline FILE] [--json]``: judge a rig bag offline.

Offline, no ROS graph, and exactly as the live graph judges (`api.analyze`: the same stream,
windows, gating, ERROR rule and location). Text output: one line per candidate of the
reported window and the record verdict; ``--json``: one strict JSON object whose keys are in
docs/commands.md (``status``, ``detected``, ``located_element``, ``position_m``,
``first_alarm_t_s``, ``windows``, ...). Bad input is an error naming what is wrong (exit 2).
"""

import sys

BAG_HELP = ('rosbag2 directory with the rig streams (one file or split by the recorder), or a '
            'folder of them; several: one record, the bags joined in time order (overlaps '
            'and gaps beyond the gap rule are refused)')


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bag', metavar='BAG', nargs='+', help=BAG_HELP)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    add_judging_arguments(parser)


def add_judging_arguments(parser):
    """Add the options that choose how a bag is judged (analyze and report)."""
    parser.add_argument('--config', metavar='YAML', default=None,
                        help="monitor configuration (default: the baseline's when --baseline "
                             "is given, else the one the bag's rig names (monitor_config, "
                             'e.g. compressor_monitor.yaml), else config/monitor.yaml)')
    parser.add_argument('--rig-config', metavar='YAML', default=None,
                        help="rig configuration (default: the bag's own, from /rig/info, "
                             'else config/rig.yaml)')
    parser.add_argument('--baseline', metavar='FILE', default=None,
                        help='learned baseline (`rotor-crack-monitor calibrate`): detect and '
                             'locate the change against it')
    parser.add_argument('--accept-modified-baseline', action='store_true',
                        help='judge against a baseline file modified since calibration (its '
                             'content digest differs; refused otherwise), with a warning; '
                             'its values are checked all the same')


def run(args):
    """Analyze the bag; print text or JSON; return 0."""
    from rotor_crack_monitor import api
    from rotor_crack_monitor.progress import progress

    bag = args.bag if len(args.bag) > 1 else args.bag[0]   # several: one record
    res = api.analyze(bag, args.baseline, args.config, args.rig_config,
                      lambda blocks, n: progress(blocks, 'analyze', n, 'blocks'),
                      accept_modified_baseline=args.accept_modified_baseline)
    for warning in res.warnings:
        print(f'warning: {warning}', file=sys.stderr)
    if args.json:
        sys.stdout.write(res.to_json() + '\n')
        return 0
    print_text(res.to_dict())
    return 0


def print_text(res: dict):
    """Print the reported window's indicators per candidate and the record verdict."""
    ind = res['indicators']
    base = res['baseline']
    print(f'{"q":>3} {"|mean x_a|":>12} {"std x_a":>12} {"|mean v_a|":>12} {"std v_a":>12} '
          f'{"2X x_a":>12}' + ('' if base else f' {"T":>10} {"score":>7}'))
    # rows are the bank's candidates; the localiser's scores are over its elements
    score_of = dict(zip(res['candidates'] or [], res['scores'] or []))
    stat = res['statistic'] or []
    for j, q in enumerate(res['bank_candidates']):
        row = (f'{q:>3} {ind["abs_mean_x"][j]:12.4g} {ind["std_x"][j]:12.4g} '
               f'{ind["abs_mean_v"][j]:12.4g} {ind["std_v"][j]:12.4g} '
               f'{ind["harmonic_amplitudes_x"][j][1]:12.4g}')
        if not base:
            t = stat[j] if j < len(stat) and stat[j] is not None else float('nan')
            s = score_of.get(q)
            row += f' {t:10.4g} {float("nan") if s is None else s:7.3f}'
        print(row)
    if base:
        stats = ', '.join(f'{k} {"-" if v is None else f"{v:.4g}"} (threshold '
                          f'{base["thresholds"][k]:.4g})' for k, v in base['statistics'].items())
        print(f'change against the baseline ({base["kind"]}): {stats}')
    print(f'windows: {res["n_windows"]}, judged {res["judged_windows"]}, over the threshold '
          f'{res["detected_windows"]}, in ERROR {res["error_windows"]}')
    for reason, n in res['not_judged'].items():
        print(f'  not judged ({n}): {reason}')
    if res['detected']:
        print(f'crack detected (ERROR from t = {res["first_alarm_t_s"]:.2f} s); located '
              f'element ({res["localiser"]} localiser): {res["located_element"]} at '
              f'{res["position_m"]:.4f} m, confidence {res["confidence"]:.2f}'
              + (f', ambiguous with {res["ambiguous"]}' if res['ambiguous'] else ''))
    elif res['judged_windows']:
        print('no crack detected')
    else:
        print('not judged: no window of the record could be judged')
