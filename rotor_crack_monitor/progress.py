# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A progress bar for long offline work, on stderr when it is a terminal, silent otherwise.

Decision: a bar only on an interactive terminal (``stream.isatty()``), so logs, pipes, CI and
``--json`` output never receive carriage returns; the bar is redrawn at most every
``min_interval_s`` and erased-and-ended by a newline when the work is done. No dependency
(tqdm would do the same; the few lines here are not worth a package).

>>> with Progress('analyze', total=6.0, unit='s') as bar:   # doctest: +SKIP
...     bar.advance(1.0)
"""

import sys
import time

BAR_WIDTH = 24  # characters of the bar itself [-]


class Progress:
    """
    Progress of `total` units of work, drawn as ``label [####....]  42% 2.5/6 s  eta 3 s``.

    Parameters
    ----------
    label : str
        What is being done (``'simulate'``).
    total : float
        Amount of work in `unit`s; <= 0 draws no bar, only the count.
    unit : str
        Unit of the amounts (``'s'`` of rig time, ``'windows'``, ...).
    stream : file-like, optional
        Where to draw; ``sys.stderr`` by default.
    enabled : bool, optional
        Force drawing on or off; by default on when `stream` is a terminal.
    min_interval_s : float
        Least wall time between two redraws [s].

    """

    def __init__(self, label, total, unit='', stream=None, enabled=None,
                 min_interval_s=0.1):
        """Start counting (nothing is drawn before the first update)."""
        self.label = str(label)
        self.total = float(total)
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            isatty = getattr(self.stream, 'isatty', None)
            enabled = bool(isatty and isatty())
        self.enabled = enabled
        self.min_interval_s = float(min_interval_s)
        self.done = 0.0
        self.started = time.monotonic()
        self._last_draw = None
        self._drawn = False

    def __enter__(self):
        """Return the bar."""
        return self

    def __exit__(self, exc_type, exc, tb):
        """End the bar's line."""
        self.close()

    def update(self, done):
        """Set the amount done (in `unit`s) and redraw if due."""
        self.done = float(done)
        if not self.enabled:
            return
        now = time.monotonic()
        finished = self.total > 0 and self.done >= self.total
        if (self._last_draw is not None and not finished
                and now - self._last_draw < self.min_interval_s):
            return
        self._last_draw = now
        self.stream.write('\r' + self.line(now - self.started))
        self.stream.flush()
        self._drawn = True

    def advance(self, amount=1.0):
        """Add `amount` to the work done."""
        self.update(self.done + amount)

    def line(self, elapsed_s):
        """Return the status line for `elapsed_s` of wall time [s] (no carriage return)."""
        unit = f' {self.unit}' if self.unit else ''
        if self.total <= 0:
            return f'{self.label}: {self.done:g}{unit}  {elapsed_s:.0f} s'
        frac = min(max(self.done / self.total, 0.0), 1.0)
        filled = int(round(frac * BAR_WIDTH))
        bar = '#' * filled + '.' * (BAR_WIDTH - filled)
        eta = ''
        if 0 < frac < 1 and elapsed_s > 0:
            eta = f'  eta {elapsed_s * (1 - frac) / frac:.0f} s'
        return (f'{self.label} [{bar}] {100 * frac:3.0f}% '
                f'{self.done:.4g}/{self.total:.4g}{unit}  {elapsed_s:.0f} s{eta}  ')

    def close(self):
        """End the line drawn on the terminal (nothing when nothing was drawn)."""
        if self._drawn:
            self.stream.write('\n')
            self.stream.flush()
            self._drawn = False


def progress(iterable, label, total=None, unit='', **kwargs):
    """
    Yield the items of `iterable`, advancing a `Progress` by one per item.

    `total` defaults to ``len(iterable)`` when it has one. Extra keywords go to `Progress`.
    """
    if total is None:
        total = len(iterable) if hasattr(iterable, '__len__') else 0
    with Progress(label, total, unit, **kwargs) as bar:
        for item in iterable:
            yield item
            bar.advance(1)
