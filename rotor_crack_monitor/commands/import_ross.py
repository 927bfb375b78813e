# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor import-ross ROTOR.toml|.json --out RIG.yaml``: a ROSS rotor to a rig YAML.

Converts a ROSS 2.x or 3.x save file (`io.ross_import`; ROSS itself is not needed) into
the ``rig:`` form of `docs/rotor_description.md`. Node numbers on the command line are ours,
1-based (ROSS node n is node n + 1), as in the written file. The file starts with a comment
naming the source, the ROSS version that wrote it and every warning (what was not carried
over); the warnings also go to stderr. No date is written, so the output is reproducible. A
bad file or argument is an error (exit 2), after the warnings gathered before it; an
existing ``--out`` is kept unless ``--force``.
"""

import sys

from rotor_crack_monitor.commands.arguments import number
from rotor_crack_monitor.commands.arguments import write_text


def _ints(text):
    """Parse ``N1,N2,...`` as integers (argparse type)."""
    import argparse
    try:
        return [int(v) for v in text.split(',')]
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected comma-separated integers, got {text!r}')


def _angles(text):
    """Parse ``A,B,...`` as finite angles [deg] (argparse type)."""
    angle = number('deg')
    return [angle(v) for v in text.split(',')]


def _unbalance(text):
    """Parse ``NODE:ECCENTRICITY_M``, the eccentricity finite and >= 0 m (argparse type)."""
    import argparse
    try:
        node, eccentricity = text.split(':')
        node = int(node)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected NODE:ECCENTRICITY_M, got {text!r}')
    return node, number('m', 0.0)(eccentricity)


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    from rotor_crack_monitor.core.model.config import MAX_ROTOR_SPEED_HZ

    parser.add_argument('file', metavar='ROTOR', help='ROSS rotor file (Rotor.save: .toml, .json)')
    parser.add_argument('--out', required=True, metavar='RIG.yaml', help='rig YAML to write')
    parser.add_argument('--force', action='store_true', help='overwrite an existing --out')
    parser.add_argument('--probe-nodes', type=_ints, metavar='N1,N2,...',
                        help='nodes of the probe pairs, one pair each (default three: '
                             'bearing 1, midway between the first two bearings, bearing 2)')
    parser.add_argument('--probe-angles-deg', type=_angles, metavar='A,B',
                        help='axes of every probe pair [deg from +x towards +y] (default 0,90)')
    parser.add_argument('--exciter-node', type=int, metavar='N', action='append',
                        help='node of an exciter (AMB or shaker); repeat for several '
                             '(default none)')
    parser.add_argument('--speed-hz', type=number('Hz', above=0.0, maximum=MAX_ROTOR_SPEED_HZ),
                        metavar='F', help="running speed [Hz] (default: ROSS's rated_w, else "
                                          'the middle of the range all bearing and seal tables '
                                          'cover)')
    parser.add_argument('--unbalance', type=_unbalance, metavar='NODE:ECC_M',
                        help='give the disk at NODE an unbalance eccentricity [m] (default none)')
    parser.add_argument('--comment', action='append', default=[], metavar='TEXT',
                        help='extra header comment line (repeatable), e.g. why the exciter is '
                             'where it is')


def render(rig, source, version, warnings, comments=()):
    """Return the YAML text: the header comment, then ``rig:``."""
    import textwrap

    import yaml

    lines = [f'# Converted from {source} (written by ROSS {version}) by',
             '# `rotor-crack-monitor import-ross`; docs/rotor_description.md describes the form.',
             '# ROSS node n is node n + 1 here.']
    lines += [f'# {c}' for c in comments]
    if warnings:
        lines.append('# Not carried over / warnings:')
        for warning in warnings:
            lines += textwrap.wrap(warning, 99, initial_indent='#   - ',
                                   subsequent_indent='#     ', break_on_hyphens=False)
    body = yaml.safe_dump({'rig': rig}, sort_keys=False, default_flow_style=None, width=99)
    return '\n'.join(lines) + '\n' + body


def _print_warnings(warnings):
    for warning in warnings:
        print(f'import-ross: warning: {warning}', file=sys.stderr)


def run(args):
    """Convert the file; return 0 (bad input raises ValueError, exit 2)."""
    import pathlib

    from rotor_crack_monitor.io import ross_import

    out = pathlib.Path(args.out)
    if out.exists() and not args.force:
        raise ValueError(f'{out}: already exists; refusing to overwrite (use --force)')
    data = ross_import.read_ross_file(args.file)
    try:
        rig, warnings = ross_import.ross_to_rig(
            data, probe_nodes=args.probe_nodes, probe_angles_deg=args.probe_angles_deg,
            exciter_nodes=args.exciter_node, speed_hz=args.speed_hz, unbalance=args.unbalance)
    except ross_import.RossImportError as exc:
        _print_warnings(exc.warnings)   # what was found before the error still matters
        raise
    _print_warnings(warnings)
    text = render(rig, args.file, ross_import.ross_version(data), warnings, args.comment)
    write_text(out, text)
    print(f'wrote {out}: {len(rig["shaft"]["sections"])} elements, '
          f'{len(rig["shaft"]["sleeves"])} sleeves, {len(rig["disks"])} disks, '
          f'{len(rig["bearings"])} bearings, {len(rig["seals"])} seals, '
          f'{len(warnings)} warnings')
    return 0
