# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmarks, run with ``rotor-crack-monitor bench NAME`` (``bench --list`` lists them).

Each module in this package (other than `common` and names starting with ``_``) is one
benchmark, found by `discover` with pkgutil, so adding a benchmark needs no registry edit.
A benchmark module defines:

- ``NAME`` (str): the name given to ``bench``;
- ``DESCRIPTION`` (str): one line for ``bench --list``;
- ``add_arguments(parser)``: its own options;
- ``run(args) -> int``: runs it, prints the timings and the ratio against a baseline
  measured in the same run (machines are noisy; absolute times are not comparable).

Timing helpers are in `common`. Benchmarks are not tests: nothing in the test suite asserts
their timings.
"""

import importlib
import pkgutil

_NOT_BENCHMARKS = {'common'}


def discover() -> dict:
    """Return {NAME: module} of every benchmark module in this package, sorted by name."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith('_') or info.name in _NOT_BENCHMARKS:
            continue
        module = importlib.import_module(f'{__name__}.{info.name}')
        name = getattr(module, 'NAME', None)
        if not isinstance(name, str):
            continue  # a helper module, not a benchmark
        for attr in ('add_arguments', 'run'):
            if not callable(getattr(module, attr, None)):
                raise TypeError(f'benchmark module {module.__name__} has no {attr}()')
        if name in found:
            raise ValueError(f'benchmark name {name!r} is defined twice '
                             f'({found[name].__name__}, {module.__name__})')
        found[name] = module
    return dict(sorted(found.items()))
