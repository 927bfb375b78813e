# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""``rotor-crack-monitor info``: version, data-file locations and ROS environment."""

import os
import sys

ENV_VARS = (
    'ROS_DOMAIN_ID',
    'ROS_AUTOMATIC_DISCOVERY_RANGE',
    'AMENT_PREFIX_PATH',
    'OPENBLAS_NUM_THREADS',
)


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('--config', metavar='NAME',
                        help='also print the resolved path of config/NAME')


def run(args):
    """
    Print version, share directory, config files and the relevant environment.

    :param args: parsed ``argparse.Namespace``.
    :return: exit code 0.
    """
    from rotor_crack_monitor import __version__
    from rotor_crack_monitor import paths

    share = paths.share_dir()
    print(f'rotor_crack_monitor {__version__} (Python {sys.version.split()[0]})')
    print(f'share dir: {share}')
    config_dir = share / 'config'
    # relative paths, sub-folders included (config/ross/ holds the ROSS rotor files)
    files = (sorted(p.relative_to(config_dir).as_posix() for p in config_dir.rglob('*')
                    if p.is_file()) if config_dir.is_dir() else [])
    print(f'config files: {", ".join(files) or "none"}')
    if args.config:
        print(f'{args.config}: {paths.config_path(args.config)}')
    for var in ENV_VARS:
        print(f'{var}={os.environ.get(var, "")}')
    return 0
