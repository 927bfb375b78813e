# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor reindex BAG``: make an interrupted recording readable again.

A recorder killed before it closed its bag leaves a ``.mcap`` without summary and no
``metadata.yaml``. This recovers every complete chunk (`io.bag.reindex`), writes a readable
bag in place and keeps the original files as ``*.orig`` (nothing is deleted). A bag that
already reads is left alone. Prints the messages recovered per topic and any damage found;
``--json`` prints the same as one object.
"""

import sys


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('bag', metavar='BAG', help='rosbag2 directory to reindex')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args):
    """Reindex the bag; return 0 (an unrecoverable bag raises BagError: exit 2)."""
    from rotor_crack_monitor.core import jsonsafe
    from rotor_crack_monitor.io.bag import reindex

    res = reindex(args.bag)
    if args.json:
        sys.stdout.write(jsonsafe.dumps(res) + '\n')
        return 0
    verdict = ('already readable, left unchanged' if res['status'] == 'readable'
               else 'reindexed (originals kept as *.orig)')
    print(f'{args.bag}: {verdict}')
    for topic, n in sorted(res['messages'].items()):
        print(f'  {topic}: {n} messages')
    for problem in res['problems']:
        print(f'  damage: {problem}')
    return 0
