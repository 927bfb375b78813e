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
- channel health (`core.monitor.health.ChannelHealth`, ``monitor.health``): every piece is
  checked channel by channel, segment by segment on the rig clock, before the bank runs on
  it; each window carries the channels NOT OK over its samples (`Indicators.not_ok`), and
  the judge does not judge such a window. The NOT OK samples still go through the bank (a
  hole in its input would be a gap), but the state they leave must not outlive them: a
  linear observer forgets a 1e30 m burst only at the rate of its slowest pole, and a
  window judged on that residue would locate a crack from NOT OK data. So when every
  channel the bank reads (probes, forces, speed; not the angle, which only the windows
  use) is OK again for one whole segment, the whole bank restarts after that segment's last
  sample (event 'channel_ok'): settling again, windows on the grid, as after a gap. The
  restart is at a sample fixed by the segment grid, not by where a piece ends, so live and
  offline restart at the same sample. A channel NOT OK for good (a dead probe) never
  restarts the bank: its windows are simply not judged;
- `WindowJoiner` joins windows of subsets of candidates by their end time into complete bank
  windows, as the localiser receives them from separate observer nodes.
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.monitor import health as health_mod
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

    ``kind``: 'gap', 'speed_step', 'restart' (asked for: new run, silence), 'non_finite' or
    'channel_ok' (channels NOT OK are OK again: module docstring);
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
    candidate alone)]; ``events``: `StreamEvent`s; ``health``: the `health.SegmentHealth`s
    completed (empty without channel checks). Every window's `Indicators.not_ok` names the
    channels NOT OK over its samples.
    """

    outputs: list = field(default_factory=list)
    windows: list = field(default_factory=list)
    own_windows: list = field(default_factory=list)
    events: list = field(default_factory=list)
    health: list = field(default_factory=list)


class BankStream:
    """
    Gap, speed-step and non-finite handling around an observer bank (module docstring).

    :param bank: ObserverBank or ScheduledObserverBank.
    :param indicators: IndicatorSettings of the windows.
    :param settings: StreamSettings (speed step, gap); `speed_step_rad_s` may be changed later.
    :param health: `health.HealthSettings` of the channel checks (None: the defaults; with
        ``enabled: false`` none: `health` is None and every window's `not_ok` empty).
    """

    def __init__(self, bank, indicators, settings: StreamSettings = None,
                 health: health_mod.HealthSettings = None):
        """Keep the bank; the accumulator starts with the first sample."""
        settings = StreamSettings() if settings is None else settings
        health = health_mod.optional_settings(health)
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
        self.health = None if health is None else health_mod.ChannelHealth(self.dt, health)
        self._recovered = ()            # channels OK again at the end of the last piece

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
        self._recovered = ()
        return StreamEvent(kind, reason, t_s)

    def _recovery(self, names, t_s: float) -> StreamEvent:
        """Restart the bank after channels NOT OK are OK again (module docstring)."""
        word = 'channel' if len(names) == 1 else 'channels'
        return self.restart(f'{word} {", ".join(names)} OK again from t = {t_s:.4f} s: the '
                            'observers restart (their state holds the NOT OK samples)',
                            'channel_ok', float(t_s))

    def process(self, record) -> StreamStep:
        """Run the bank over the next samples (`RigRecord`, times after the last ones)."""
        step = StreamStep()
        t = record.t_s
        if self._last_t is not None and t[0] - self._last_t > self.gap_s:
            self.gaps += 1
            step.events.append(self.restart(
                f'gap of {t[0] - self._last_t - self.dt:.4g} s in the samples before t = '
                f'{t[0]:.4f} s', 'gap', float(t[0])))
        if self._recovered:   # the channels recovered with the last sample of the last piece
            step.events.append(self._recovery(self._recovered, float(t[0])))
        recover = {}          # sample index -> channels OK again before it
        if self.health is not None:
            step.health = self.health.update(record)
            for seg in step.health:
                if seg.restart_after:
                    recover[int(np.searchsorted(t, seg.t_end_s, 'right'))] = seg.recovered
        pending = recover.pop(len(record), ())   # after the last sample: at the next piece
        speed = np.asarray(record.shaft_speed_rad_s, dtype=float)
        before = speed[0] if self._last_speed is None else self._last_speed
        jump = np.empty_like(speed)
        jump[0] = speed[0] - before
        np.subtract(speed[1:], speed[:-1], out=jump[1:])
        np.abs(jump, out=jump)
        steps = set(np.flatnonzero(jump > self.speed_step_rad_s).tolist()) if jump.max() > \
            self.speed_step_rad_s else set()   # one reduction in the common case: no step
        start = 0
        for k in sorted(steps | set(recover)):
            if k > start:
                self._run(record.samples(start, k), step)
            if k in steps:
                prev = speed[k - 1] if k else before
                self.speed_steps += 1
                step.events.append(self.restart(
                    f'speed step of {jump[k] / TWO_PI:.4g} Hz at t = {t[k]:.4f} s '
                    f'({prev / TWO_PI:.3f} -> {speed[k] / TWO_PI:.3f} Hz, more than '
                    f'speed_step_hz = {self.speed_step_rad_s / TWO_PI:.4g} Hz)', 'speed_step',
                    float(t[k])))
            else:
                step.events.append(self._recovery(recover[k], float(t[k])))
            start = k
        self._run(record if start == 0 else record.samples(start, len(record)), step)
        self._recovered = pending
        return step

    def _mark(self, window):
        """Put the channels NOT OK over a window's samples on its indicators."""
        if self.health is not None:
            ind = window.indicators
            ind.not_ok = tuple(self.health.window_faults(ind.t_start_s, ind.t_end_s).items())
        return window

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
        step.windows += [(self._mark(w), shared) for w in self.accumulator.update(out)]
        for j, acc in self.alone.items():
            if finite[j]:
                mine = BankOutput(out.t_s, x[:, j:j + 1], v[:, j:j + 1], out.shaft_angle_rad,
                                  out.shaft_speed_rad_s)
                step.own_windows += [(j, self._mark(w)) for w in acc.update(mine)]


def select_indicators(ind: Indicators, columns) -> Indicators:
    """Return the indicators of the bank columns `columns` (index array) of one window."""
    per = {k: np.asarray(getattr(ind, k))[columns] for k in PER_CANDIDATE}
    return Indicators(t_start_s=ind.t_start_s, t_end_s=ind.t_end_s, speed_rad_s=ind.speed_rad_s,
                      n_samples=ind.n_samples, revolutions=ind.revolutions, not_ok=ind.not_ok,
                      **per)


def stack_indicators(parts) -> Indicators:
    """Return one window's `Indicators` of several candidates from single-column parts."""
    first = parts[0]
    per = {k: np.concatenate([np.atleast_1d(np.asarray(getattr(p, k))) for p in parts])
           for k in PER_CANDIDATE if k != 'harmonics_x'}
    per['harmonics_x'] = np.concatenate([np.atleast_2d(p.harmonics_x) for p in parts])
    return Indicators(t_start_s=first.t_start_s, t_end_s=first.t_end_s,
                      speed_rad_s=first.speed_rad_s, n_samples=first.n_samples,
                      revolutions=first.revolutions, not_ok=_union_not_ok(parts), **per)


def _union_not_ok(parts) -> tuple:
    """Return the channels NOT OK in any part of one window (`Indicators.not_ok`)."""
    out = {}
    for p in parts:
        for name, kinds in p.not_ok:
            have = out.setdefault(name, [])
            have += [k for k in kinds if k not in have]
    return tuple((name, tuple(kinds)) for name, kinds in out.items())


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
