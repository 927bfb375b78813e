# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
What the subcommands share to check their arguments: numbers in range, output paths.

`number` is the argparse type of every numeric option that is not a configuration key (those
go through `core.model.config.override`, which checks them as the key in the file): a finite
number in its range, refused by argparse before the command runs, the unit in the message
(``argument --duration: must be a number > 0 s, got 'inf'``). `output_dir` and `write_text`
turn the operating system's refusals of an output into a ValueError naming the option, so
they end as one ``error:`` line (exit 2), not a traceback.
"""

import argparse
import math
import pathlib

DEFAULT_BLOCK_SIZE = 50  # samples per message: 20 messages/s at 1000 Hz


def _allowed(kind, unit, minimum, maximum, above):
    """Return what a value must be: ``a number > 0 s``, ``a finite number [deg]``."""
    bounds = []
    if above is not None:
        bounds.append(f'> {above:g}')
    elif minimum is not None:
        bounds.append(f'>= {minimum:g}')
    if maximum is not None:
        bounds.append(f'<= {maximum:g}')
    if not bounds:
        return f'a finite {kind}' + (f' [{unit}]' if unit else '')
    article = 'an' if kind == 'integer' else 'a'
    return f'{article} {kind} {" and ".join(bounds)}' + (f' {unit}' if unit else '')


def number(unit='', minimum=None, maximum=None, *, above=None, integer=False):
    """
    Return the argparse type of a finite number in a range, its unit named in the errors.

    :param unit: the option's unit (``'s'``, ``'Hz'``, ``'samples'``; ``''`` for none).
    :param minimum: least value (inclusive) or None; ``above``: least value, exclusive.
    :param maximum: largest value (inclusive) or None.
    :param integer: parse an integer (``'1e3'`` is refused) instead of a float.
    """
    kind = 'integer' if integer else 'number'
    allowed = _allowed(kind, unit, minimum, maximum, above)

    def parse(text):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            value = None
        if value is None or not math.isfinite(value) \
                or (minimum is not None and value < minimum) \
                or (above is not None and value <= above) \
                or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f'must be {allowed}, got {text!r}')
        return value
    parse.__name__ = kind   # argparse names the type in some of its messages
    return parse


def add_block_size(parser):
    """Add ``--block-size``: samples per message of a bag written (simulate, import-daq)."""
    from rotor_crack_monitor.io.contract import MAX_BLOCK_SAMPLES

    parser.add_argument('--block-size', default=DEFAULT_BLOCK_SIZE, metavar='N',
                        type=number('samples', 1, MAX_BLOCK_SAMPLES, integer=True),
                        help=f'samples per message (default {DEFAULT_BLOCK_SIZE})')


def output_dir(path, option='--out') -> pathlib.Path:
    """Create output directory `path` (and its parents) if needed; return it as a Path."""
    path = pathlib.Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ValueError(f'{option} {path}: exists and is not a directory') from None
    except OSError as exc:
        raise ValueError(f'{option} {path}: cannot create the directory ({exc.strerror})') \
            from None
    return path


def write_text(path, text, option='--out') -> pathlib.Path:
    """Write `text` to file `path`; return it as a Path."""
    path = pathlib.Path(path)
    try:
        path.write_text(text)
    except OSError as exc:
        raise ValueError(f'{option} {path}: cannot write ({exc.strerror})') from None
    return path
