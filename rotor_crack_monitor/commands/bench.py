# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor bench NAME [args]``: run one benchmark; ``bench --list`` lists them.

Benchmarks are the modules of `rotor_crack_monitor.benchmarks`, discovered with pkgutil (see
that package's docstring for the interface). ``bench NAME --help`` shows a benchmark's options.
"""

import argparse


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('--list', action='store_true', help='list the benchmarks and exit')
    parser.add_argument('name', nargs='?', help='benchmark to run (see --list)')
    parser.add_argument('bench_args', nargs=argparse.REMAINDER,
                        help='options of the benchmark (bench NAME --help)')


def run(args):
    """
    List the benchmarks or run one.

    :param args: parsed ``argparse.Namespace``.
    :return: the benchmark's exit code; 2 for an unknown name or a missing one.
    """
    from rotor_crack_monitor.benchmarks import discover

    found = discover()
    if args.list or args.name is None:
        width = max((len(n) for n in found), default=0)
        for name, module in found.items():
            print(f'{name:<{width}}  {module.DESCRIPTION}')
        if args.name is None and not args.list:
            print('usage: rotor-crack-monitor bench NAME [args]  (or bench --list)')
            return 2
        return 0
    if args.name not in found:
        raise ValueError(f'unknown benchmark {args.name!r} (known: {", ".join(found)})')
    module = found[args.name]
    parser = argparse.ArgumentParser(prog=f'rotor-crack-monitor bench {args.name}',
                                     description=module.DESCRIPTION)
    module.add_arguments(parser)
    try:
        bench_args = parser.parse_args(args.bench_args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return int(module.run(bench_args) or 0)
