# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor report BAG --out DIR [--baseline FILE]``: an HTML report of a run.

``DIR/report.html`` (self-contained: figures embedded, no external resource, no script to
run; `reporting.html_report`) and ``DIR/analysis.json`` (what ``analyze --json`` prints on
the same bag, baseline and configuration: the same verdict, `api.report`).
"""

import sys

from rotor_crack_monitor.commands.analyze import add_judging_arguments
from rotor_crack_monitor.commands.analyze import BAG_HELP
from rotor_crack_monitor.commands.arguments import number


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bag', metavar='BAG', nargs='+', help=BAG_HELP)
    parser.add_argument('--out', metavar='DIR', required=True,
                        help='directory for report.html and analysis.json (created)')
    add_judging_arguments(parser)
    parser.add_argument('--trend-window', type=number('s', above=0.0), default=0.25, metavar='S',
                        help='window of the 1X/2X vector trends [s] (default 0.25)')


def run(args):
    """Write DIR/report.html and DIR/analysis.json; return 0."""
    from rotor_crack_monitor import api
    from rotor_crack_monitor.progress import progress

    bag = args.bag if len(args.bag) > 1 else args.bag[0]   # several: one record
    rep = api.report(bag, args.out, args.baseline, args.config, args.rig_config,
                     args.trend_window,
                     lambda blocks, n: progress(blocks, 'report', n, 'blocks'),
                     args.accept_modified_baseline)
    for warning in rep.analysis.warnings:
        print(f'warning: {warning}', file=sys.stderr)
    print(f'wrote {rep.html_path} ({rep.size_bytes / 1e6:.2f} MB) and {rep.json_path}')
    return 0
