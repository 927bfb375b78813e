# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Speed profiles of the simulated rig: the set speed Omega(t) as a piecewise-linear law.

A profile is given as a SPEC string (`simulate --speed-profile SPEC`, the rig node's
`speed_profile` parameter):

* ``27``: constant 27 Hz (the rig of a fixed speed; bit for bit the rig without a profile);
* ``ramp:F0_HZ:F1_HZ:SECONDS``: linear from F0 at t = 0 to F1 at t = SECONDS, F1 after;
* a path to a CSV file of rows ``t_s,speed_hz`` (an optional header line, ``#`` comments):
  linear between the rows, the first speed before the first row, the last after the last.

Inside everything is SI: knot times [s], speeds [rad/s]. The shaft angle is the exact
integral of the piecewise-linear speed (`angle`), phi(0) = 0. Bad specs raise `ConfigError`
naming the problem (negative or non-finite speed, speed above `MAX_SPEED_HZ`, times not
strictly increasing, fewer than two CSV rows, bad ramp fields). A speed step is a ramp of
a short duration (the unbalance force carries m e dOmega/dt, so a true jump would be an
impulse); two rows at the same time are refused with that advice.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import read_config_text

TWO_PI = 2.0 * np.pi
MAX_SPEED_HZ = 500.0  # the rig node's speed_hz range: above it the 1e-4 s step is too coarse


@dataclass(frozen=True, eq=False)
class SpeedProfile:
    """
    Piecewise-linear set speed Omega(t) [rad/s] through knots (t_i, Omega_i).

    Attributes
    ----------
    times_s : (k,) strictly increasing knot times t_i [s], t_0 >= 0 (k >= 1)
    speeds_hz : (k,) set speed at the knots f_i [Hz], >= 0, as given (so a constant profile
        is the rig's speed_hz bit for bit)
    spec : the SPEC string it was parsed from (for run_info and messages)
    speeds_rad_s : (k,) Omega_i = 2 pi f_i [rad/s], what every evaluation uses

    Before t_0 the speed is Omega_0 and after t_{k-1} it is Omega_{k-1}.

    """

    times_s: np.ndarray
    speeds_hz: np.ndarray
    spec: str = ''

    def __post_init__(self):
        """Check the shapes, the monotonic times and the speed range."""
        t = np.atleast_1d(np.asarray(self.times_s, dtype=float))
        f = np.atleast_1d(np.asarray(self.speeds_hz, dtype=float))
        w = TWO_PI * f
        where = f'speed profile {self.spec!r}: ' if self.spec else 'speed profile: '
        if t.ndim != 1 or t.shape != w.shape or t.size < 1:
            raise ConfigError(f'{where}times {t.shape} and speeds {w.shape} must be two equal '
                              f'1-D arrays of at least one knot')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))):
            raise ConfigError(f'{where}times and speeds must be finite numbers')
        if t[0] < 0.0:
            raise ConfigError(f'{where}the first time {float(t[0])!r} s is negative')
        steps = np.flatnonzero(np.diff(t) <= 0.0)
        if steps.size:
            i = int(steps[0])
            raise ConfigError(
                f'{where}times must be strictly increasing: row {i + 2} '
                f'(t = {float(t[i + 1])!r} s) follows t = {float(t[i])!r} s; for a speed step '
                f'use a short ramp (two rows a few ms apart)')
        if np.any(w < 0.0):
            i = int(np.flatnonzero(w < 0.0)[0])
            raise ConfigError(f'{where}negative speed {float(f[i])!r} Hz at '
                              f't = {float(t[i])!r} s (speeds must be >= 0)')
        if np.any(f > MAX_SPEED_HZ):
            i = int(np.argmax(w))
            raise ConfigError(f'{where}speed {float(f[i])!r} Hz at t = {float(t[i])!r} s is '
                              f'above {MAX_SPEED_HZ:g} Hz')
        object.__setattr__(self, 'times_s', t)
        object.__setattr__(self, 'speeds_hz', f)
        object.__setattr__(self, 'speeds_rad_s', w)
        # angle at the knots: exact (trapezoid) integral of the linear pieces, from t = 0
        knot_angle = w[0] * t[0] + np.concatenate(
            [[0.0], np.cumsum(0.5 * np.diff(t) * (w[:-1] + w[1:]))])
        object.__setattr__(self, '_knot_angle', knot_angle)

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def constant(cls, speed_hz: float, spec: str | None = None) -> 'SpeedProfile':
        """Return the constant profile of `speed_hz` [Hz]."""
        return cls(np.array([0.0]), np.array([float(speed_hz)]),
                   spec if spec is not None else f'{speed_hz:g}')

    @classmethod
    def ramp(cls, start_hz: float, end_hz: float, duration_s: float,
             spec: str | None = None) -> 'SpeedProfile':
        """Return the linear ramp from `start_hz` at t = 0 to `end_hz` at `duration_s` [Hz, s]."""
        spec = spec if spec is not None else f'ramp:{start_hz:g}:{end_hz:g}:{duration_s:g}'
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise ConfigError(f'speed profile {spec!r}: the ramp time SECONDS must be > 0, '
                              f'got {duration_s!r}')
        return cls(np.array([0.0, float(duration_s)]),
                   np.array([float(start_hz), float(end_hz)]), spec)

    @classmethod
    def parse(cls, spec, base_dir=None) -> 'SpeedProfile':
        """
        Return the profile of a SPEC string (module docstring); a number is a constant in Hz.

        A relative CSV path is taken relative to `base_dir` (default: the working directory).
        """
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            return cls.constant(float(spec))
        text = str(spec).strip()
        if not text:
            raise ConfigError("speed profile: empty (give a speed in Hz such as '27', "
                              "'ramp:F0_HZ:F1_HZ:SECONDS' or a CSV file of t_s,speed_hz)")
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is not None:
            return cls.constant(value, text)
        if text.lower().startswith('ramp:'):
            fields = text.split(':')[1:]
            if len(fields) != 3:
                raise ConfigError(f'speed profile {text!r}: a ramp is ramp:F0_HZ:F1_HZ:SECONDS '
                                  f'(three numbers), got {len(fields)} field(s)')
            try:
                f0, f1, seconds = (float(x) for x in fields)
            except ValueError:
                raise ConfigError(f'speed profile {text!r}: the ramp fields F0_HZ:F1_HZ:SECONDS '
                                  f'must be numbers') from None
            return cls.ramp(f0, f1, seconds, text)
        path = Path(text)
        if base_dir is not None and not path.is_absolute():
            path = Path(base_dir) / path
        return cls.from_csv(path, text)

    @classmethod
    def from_csv(cls, path, spec: str | None = None) -> 'SpeedProfile':
        """Read rows `t_s,speed_hz` (optional header, `#` comments) [s, Hz]."""
        spec = spec if spec is not None else str(path)
        try:
            lines = read_config_text(path, 'speed profile CSV').splitlines()
        except ConfigError as exc:
            raise ConfigError(f'speed profile {spec!r}: not a number, not ramp:F0:F1:SECONDS '
                              f'and not a readable CSV file ({exc})') from None
        rows = []
        header_allowed = True  # the first content line may be a header (t_s,speed_hz)
        for number, line in enumerate(lines, start=1):
            line = line.split('#', 1)[0].strip()
            if not line:
                continue
            cells = [c.strip() for c in line.split(',')]
            try:
                if len(cells) != 2:
                    raise ValueError
                rows.append((float(cells[0]), float(cells[1])))
            except ValueError:
                if not header_allowed:
                    raise ConfigError(f'speed profile {spec!r}: line {number} {line!r} is '
                                      f'not t_s,speed_hz (two numbers)') from None
            header_allowed = False
        if len(rows) < 2:
            raise ConfigError(f'speed profile {spec!r}: a CSV profile needs at least two rows '
                              f't_s,speed_hz, got {len(rows)}')
        data = np.array(rows)
        return cls(data[:, 0], data[:, 1], spec)

    # -- evaluation -----------------------------------------------------------------------
    @property
    def is_constant(self) -> bool:
        """True when the speed never changes (one knot, or all knots equal)."""
        return bool(np.all(self.speeds_rad_s == self.speeds_rad_s[0]))

    @property
    def initial_speed_hz(self) -> float:
        """f(0) [Hz], as given."""
        return float(self.speeds_hz[0])

    @property
    def range_rad_s(self) -> tuple:
        """(min, max) set speed over all time [rad/s]."""
        return float(self.speeds_rad_s.min()), float(self.speeds_rad_s.max())

    def speed(self, t_s) -> np.ndarray:
        """Set speed Omega(t) [rad/s] at times t [s] (same shape as t)."""
        t = np.asarray(t_s, dtype=float)
        return np.interp(t, self.times_s, self.speeds_rad_s)

    def acceleration(self, t_s) -> np.ndarray:
        """dOmega/dt [rad/s^2] at times t [s]: the slope of the piece holding t (right limit)."""
        t = np.asarray(t_s, dtype=float)
        tk, wk = self.times_s, self.speeds_rad_s
        if tk.size < 2:
            return np.zeros(t.shape)
        slope = np.concatenate([[0.0], np.diff(wk) / np.diff(tk), [0.0]])
        return slope[np.searchsorted(tk, t, side='right')]

    def angle(self, t_s) -> np.ndarray:
        """Shaft angle phi(t) = integral_0^t Omega [rad] (exact for the linear pieces)."""
        t = np.asarray(t_s, dtype=float)
        tk, wk, pk = self.times_s, self.speeds_rad_s, self._knot_angle
        i = np.clip(np.searchsorted(tk, t, side='right') - 1, 0, tk.size - 1)
        tau = t - tk[i]
        slope = self.acceleration(t)
        before = t < tk[0]
        out = pk[i] + wk[i] * tau + 0.5 * slope * tau**2
        return np.where(before, wk[0] * t, out)

    def describe(self) -> dict:
        """JSON-ready description (published in run_info)."""
        return {'spec': self.spec, 'times_s': self.times_s.tolist(),
                'speeds_hz': self.speeds_hz.tolist(),
                'law': 'piecewise linear between the knots, constant outside; shaft angle = '
                       'integral of the speed from t = 0'}
