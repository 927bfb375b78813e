# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The bank over a stream of rig samples: gaps, speed steps, restarts, windows. No ROS.

`BankStream` is the one place where rig samples become bank estimates and indicator windows,
for the live observers (`nodes/observer.py` only decodes, checks and assembles messages
into `RigRecord` pieces and publishes what comes out) and for every offline run (`analyze`,
`report`, `calibrate`, the benchmarks: `core.monitor.offline`). Decisions:

- a gap in the sample times (more than ``stream.gap_factor`` sample periods: lost or rejected
  blocks, or a cut in a record) restarts the whole bank at the next sample: state from the
  new samples, settling again, windows on the grid of the rig clock;
- a speed step (the measured speed changing by more than ``stream.speed_step_hz`` from one
  sample to the next, within a piece or across pieces) restarts the bank at the step's
  sample; the samples before it are processed with the old state, none is lost; a step
  spread over several samples is a steep ramp, not a step;
- estimates that are not finite (input out of the model's range) restart only the candidates
  concerned (`ObserverBank.reset(mask)`); their columns are zeroed so that the shared windows
  stay finite, and those candidates get windows of their own (on the same rig-clock grid)
  until the next restart of the whole bank; all of them: a restart of the bank;
- `WindowJoiner` joins windows of subsets of candidates by their end time into complete bank
  windows, as the localiser receives them from separate observer nodes.
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.monitor.bank import BankOutput
from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.settings import StreamSettings

TWO_PI = 2.0 * np.pi
MAX_PENDING_WINDOWS = 20  # incomplete windows kept while waiting for late candidates [-]


@dataclass(frozen=True)
class StreamEvent:
    """
    Something the stream did to the bank, with the reason a user reads.

    ``kind``: 'gap', 'speed_step', 'restart' (asked for: new run, silence) or 'non_finite';
    ``candidates``: the bank columns restarted (None: all); ``t_s``: where [s].
    """

    kind: str
    text: str
    t_s: float = float('nan')
    candidates: tuple = None


@dataclass
class StreamStep:
    """
    What one `BankStream.process` call produced.

    ``outputs``: [(BankOutput, finite (c,) bool)] in time order, the columns not finite
    zeroed; ``windows``: [(`WindowResult` of every column, columns (c,) bool whose window it
    is: not those restarted alone)]; ``own_windows``: [(column j, `WindowResult` of that
    candidate alone)]; ``events``: `StreamEvent`s.
    """

    outputs: list = field(default_factory=list)
    windows: list = field(default_factory=list)
    own_windows: list = field(default_factory=list)
    events: list = field(default_factory=list)


class BankStream:
    """
    Gap, speed-step and non-finite handling around an observer bank (module docstring).

    :param bank: ObserverBank or ScheduledObserverBank.
    :param indicators: IndicatorSettings of the windows.
    :param settings: StreamSettings (speed step, gap); `speed_step_rad_s` may be changed later.
    """

    def __init__(self, bank, indicators, settings: StreamSettings = None):
        """Keep the bank; the accumulator starts with the first sample."""
        settings = StreamSettings() if settings is None else settings
        self.bank = bank
        self.indicator_settings = indicators
        self.dt = float(bank.sample_period_s)
        self.gap_s = float(settings.gap_factor) * self.dt
        self.speed_step_rad_s = TWO_PI * float(settings.speed_step_hz)
        self.accumulator = IndicatorAccumulator(indicators, self.dt)
        self.alone = {}                 # column -> its own IndicatorAccumulator
        self.gaps = 0                   # restarts after a gap [-]
        self.speed_steps = 0            # restarts at a speed step [-]
        self.samples_processed = np.zeros(bank.n_candidates, dtype=np.int64)
        self._all_columns = np.ones(bank.n_candidates, bool)
        self._all_columns.flags.writeable = False   # shared by every step's outputs
        self.measured_speed_rad_s = None
        self._last_t = None             # last processed sample time [s]
        self._last_speed = None         # measured speed of that sample [rad/s]

    @property
    def shared_columns(self) -> np.ndarray:
        """Columns (bool (c,)) whose shared windows are their own (not restarted alone)."""
        mask = np.ones(self.bank.n_candidates, bool)
        mask[list(self.alone)] = False
        return mask

    def restart(self, reason: str, kind: str = 'restart', t_s: float = float('nan')):
        """Start the whole bank afresh at the next sample; return the `StreamEvent`."""
        self.bank.reset()
        self.accumulator.reset()
        self.alone.clear()
        self._last_t = None
        self._last_speed = None
        return StreamEvent(kind, reason, t_s)

    def process(self, record) -> StreamStep:
        """Run the bank over the next samples (`RigRecord`, times after the last ones)."""
        step = StreamStep()
        t = record.t_s
        if self._last_t is not None and t[0] - self._last_t > self.gap_s:
            self.gaps += 1
            step.events.append(self.restart(
                f'gap of {t[0] - self._last_t - self.dt:.4g} s in the samples before t = '
                f'{t[0]:.4f} s', 'gap', float(t[0])))
        speed = np.asarray(record.shaft_speed_rad_s, dtype=float)
        before = speed[0] if self._last_speed is None else self._last_speed
        jump = np.empty_like(speed)
        jump[0] = speed[0] - before
        np.subtract(speed[1:], speed[:-1], out=jump[1:])
        np.abs(jump, out=jump)
        steps = np.flatnonzero(jump > self.speed_step_rad_s) if jump.max() > \
            self.speed_step_rad_s else ()   # one reduction in the common case: no step
        start = 0
        for k in steps:
            if k > start:
                self._run(record.samples(start, k), step)
            prev = speed[k - 1] if k else before
            self.speed_steps += 1
            step.events.append(self.restart(
                f'speed step of {jump[k] / TWO_PI:.4g} Hz at t = {t[k]:.4f} s '
                f'({prev / TWO_PI:.3f} -> {speed[k] / TWO_PI:.3f} Hz, more than speed_step_hz '
                f'= {self.speed_step_rad_s / TWO_PI:.4g} Hz)', 'speed_step', float(t[k])))
            start = k
        self._run(record if start == 0 else record.samples(start, len(record)), step)
        return step

    def _run(self, record, step: StreamStep):
        """Run the bank on consecutive samples; windows and own windows into `step`."""
        self.measured_speed_rad_s = float(np.mean(record.shaft_speed_rad_s))
        out = self.bank.update(record)
        x, v = out.aux_displacement, out.aux_velocity
        if np.isfinite(x.sum() + v.sum()):   # all finite (a sum that overflows: checked below)
            finite = self._all_columns
        else:
            finite = np.isfinite(x).all(axis=0) & np.isfinite(v).all(axis=0)
        if not finite.all():
            reason = (f'estimates not finite at t = {record.t_s[0]:.4f} s (input out of the '
                      'range of the model)')
            if not finite.any():
                step.events.append(self.restart(reason, 'non_finite', float(record.t_s[0])))
                return
            bad = np.flatnonzero(~finite)
            self.bank.reset(~finite)
            x[:, bad] = 0.0   # the shared windows must stay finite; these are not published
            v[:, bad] = 0.0
            for j in bad:
                self.alone[int(j)] = IndicatorAccumulator(self.indicator_settings, self.dt)
            step.events.append(StreamEvent('non_finite', reason, float(record.t_s[0]),
                                           tuple(int(j) for j in bad)))
        self._last_t = float(record.t_s[-1])
        self._last_speed = float(record.shaft_speed_rad_s[-1])
        self.samples_processed += len(out) * finite
        step.outputs.append((out, finite))
        shared = finite if not self.alone else finite & self.shared_columns
        step.windows += [(w, shared) for w in self.accumulator.update(out)]
        for j, acc in self.alone.items():
            if finite[j]:
                mine = BankOutput(out.t_s, x[:, j:j + 1], v[:, j:j + 1], out.shaft_angle_rad,
                                  out.shaft_speed_rad_s)
                step.own_windows += [(j, w) for w in acc.update(mine)]


def select_indicators(ind: Indicators, columns) -> Indicators:
    """Return the indicators of the bank columns `columns` (index array) of one window."""
    per = {k: np.asarray(getattr(ind, k))[columns] for k in PER_CANDIDATE}
    return Indicators(t_start_s=ind.t_start_s, t_end_s=ind.t_end_s, speed_rad_s=ind.speed_rad_s,
                      n_samples=ind.n_samples, revolutions=ind.revolutions, **per)


def stack_indicators(parts) -> Indicators:
    """Return one window's `Indicators` of several candidates from single-column parts."""
    first = parts[0]
    per = {k: np.concatenate([np.atleast_1d(np.asarray(getattr(p, k))) for p in parts])
           for k in PER_CANDIDATE if k != 'harmonics_x'}
    per['harmonics_x'] = np.concatenate([np.atleast_2d(p.harmonics_x) for p in parts])
    return Indicators(t_start_s=first.t_start_s, t_end_s=first.t_end_s,
                      speed_rad_s=first.speed_rad_s, n_samples=first.n_samples,
                      revolutions=first.revolutions, **per)


PER_CANDIDATE = ('mean_x', 'abs_mean_x', 'mean_abs_x', 'std_x', 'mean_v', 'abs_mean_v',
                 'mean_abs_v', 'std_v', 'offset_x', 'harmonics_x')


class WindowJoiner:
    """
    Join windows of candidate subsets by end time into complete bank windows (oldest first).

    Windows lie on a grid of the rig clock, so the windows of a candidate restarted alone
    carry the same end times as the others' once it has settled again. A window still
    incomplete when `max_pending` newer ones wait is dropped (its candidates never report).

    :param n_candidates: c, the bank's columns.
    """

    def __init__(self, n_candidates: int, max_pending: int = MAX_PENDING_WINDOWS):
        """Start with nothing pending."""
        self.n = int(n_candidates)
        self.max_pending = int(max_pending)
        self._pending = {}   # t_end [s] -> {column: single-column Indicators}
        self.dropped = 0     # incomplete windows dropped [-]

    def add(self, columns, ind: Indicators) -> list:
        """Take window `ind` of bank columns `columns` (ints); return completed windows."""
        columns = [int(j) for j in np.atleast_1d(columns)]
        if len(columns) == self.n and ind.t_end_s not in self._pending:
            return [ind]   # the whole bank at once (every offline window, no restart)
        slot = self._pending.setdefault(float(ind.t_end_s), {})
        for i, j in enumerate(columns):
            slot[j] = ind if len(columns) == 1 else select_indicators(ind, [i])
        out = []
        for t_end in sorted(self._pending):
            if len(self._pending[t_end]) == self.n:
                parts = self._pending.pop(t_end)
                out.append(stack_indicators([parts[j] for j in range(self.n)]))
        while len(self._pending) > self.max_pending:
            self._pending.pop(min(self._pending))
            self.dropped += 1
        return out

    def reset(self):
        """Forget the pending windows."""
        self._pending = {}
