# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``rotor-crack-monitor`` command.

Subcommands are listed in :data:`COMMANDS` and their modules are imported only when the
subcommand is run, so ``rotor-crack-monitor --help`` is fast and offline commands never
import rclpy. A subcommand module under ``rotor_crack_monitor/commands/`` exposes
``add_arguments(parser)`` and ``run(args) -> int``.
"""

import argparse
import importlib
import sys
import warnings

from rotor_crack_monitor import __version__

# name -> (module path, one-line help). List only modules that exist.
COMMANDS = {
    'info': ('rotor_crack_monitor.commands.info',
             'show version, data-file locations and the ROS environment'),
    'campbell': ('rotor_crack_monitor.commands.campbell', 'critical speeds, Campbell and Fig 6'),
    'simulate': ('rotor_crack_monitor.commands.simulate', 'simulate the cracked rig to a bag'),
    'bench': ('rotor_crack_monitor.commands.bench', 'run a benchmark (bench --list)'),
    'analyze': ('rotor_crack_monitor.commands.analyze', 'run the observer bank on a rig bag'),
    'calibrate': ('rotor_crack_monitor.commands.calibrate',
                  "learn the machine's baseline from healthy rig bags"),
    'reproduce': ('rotor_crack_monitor.commands.reproduce', "regenerate the paper's Figs 6-17"),
    'report': ('rotor_crack_monitor.commands.report', 'HTML report of a recorded run'),
    'import-daq': ('rotor_crack_monitor.commands.import_daq',
                   'turn a DAQ export (CSV/NPZ + channel map) into a rig bag'),
    'import-ross': ('rotor_crack_monitor.commands.import_ross',
                    'convert a ROSS rotor (.toml/.json) into a rig YAML'),
    'reindex': ('rotor_crack_monitor.commands.reindex', 'make an interrupted recording readable'),
    'params': ('rotor_crack_monitor.commands.params',
               'the node parameters and configuration keys as markdown (docs/parameters.md)'),
    'demo': ('rotor_crack_monitor.commands.demo',
             'run the whole monitoring graph on the simulated rig and locate the crack'),
}

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one ``error:`` line, as the commands' are."""

    def error(self, message):
        """Print ``error: <message> (see <prog> --help)`` and exit 2."""
        self.exit(EXIT_USAGE, f'error: {message} (see {self.prog} --help)\n')


def _build_parser(commands):
    """Build the top-level parser with one (lazily filled) subparser per command."""
    parser = _Parser(
        prog='rotor-crack-monitor',
        description='Online crack detection for rotating machinery (ROS 2 Jazzy).')
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    subparsers = {}
    for name, (_module, help_text) in commands.items():
        subparsers[name] = sub.add_parser(name, help=help_text, description=help_text)
    return parser, subparsers


def _load(module_path):
    """Import a subcommand module and check that it has the subcommand interface."""
    module = importlib.import_module(module_path)
    for attr in ('add_arguments', 'run'):
        if not callable(getattr(module, attr, None)):
            raise TypeError(f'subcommand module {module_path} has no {attr}()')
    return module


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Print a warning as the commands print theirs: one ``warning:`` line on stderr."""
    print(f'warning: {message}', file=sys.stderr)


def main(argv=None, commands=None):
    """
    Run the command line interface.

    :param argv: arguments without the program name; ``None`` means ``sys.argv[1:]``.
    :param commands: subcommand table (defaults to :data:`COMMANDS`; for tests).
    :return: process exit code (0 success, 2 bad input, otherwise the subcommand's code).
    """
    commands = COMMANDS if commands is None else commands
    argv = sys.argv[1:] if argv is None else list(argv)
    parser, subparsers = _build_parser(commands)

    # Find the subcommand without parsing its options, import only that module, let it add
    # its arguments, then parse for real (so the help of the other commands stays cheap).
    name = next((a for a in argv if not a.startswith('-')), None)
    module = None
    if name in commands:
        module = _load(commands[name][0])
        module.add_arguments(subparsers[name])
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if module is None:  # pragma: no cover - argparse rejects unknown commands above
        parser.error(f'unknown command {args.command!r}')
    try:
        with warnings.catch_warnings():   # e.g. core.model.config.FormatUpgradeWarning
            warnings.showwarning = _show_warning
            rc = module.run(args)
    except (ValueError, FileNotFoundError) as exc:
        # Bad input: ValueError covers core.model.config.ConfigError and io.bag.BagError.
        # One line, even when a library's message (a YAML parser's) spans several.
        print(f'error: {" ".join(str(exc).split())}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    return 0 if rc is None else int(rc)


if __name__ == '__main__':
    sys.exit(main())
