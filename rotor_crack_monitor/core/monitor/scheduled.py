# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Speed-scheduled observer bank: observers valid over a configured speed range (issue 12).

The observer's only speed dependence is the gyroscopic term Omega Gr of the reduced model
(`ReducedModel.damping_at`). The reduced basis Tr is computed from the non-rotating,
undamped rotor (`reduction.py`) and does not depend on the speed, so one `ReducedModel` is
used at every grid speed and the observer state z = [xr, xa, vr, va] means the same at all
of them (checked in the tests: the basis of models built at other speeds is bit-identical).

Design at the grid speeds. A MIMO pole placement (six outputs) is not unique, and YT's
choice jumps from one speed to the next: halfway between two independently placed designs
1 Hz apart the mean of their discrete matrices misses the design at the midpoint by 0.1-1.3
(relative), and one such mean is unstable (spectral radius 1.13). A single gain kept over the
range (the gain at the anchor speed) makes the observer exactly affine in Omega, but its poles
drift: the slowest goes from -11.3 to -0.4 1/s (node 16) and node 31 turns unstable inside
12-35 Hz. Decision: the gain is *continued* in speed from the anchor design (the bank's own
design speed, today's design): at every speed the poles are eq 39's poles of A(Omega) exactly
(to 1e-10), and the free part of the MIMO placement (the closed-loop eigenvector and its
gain image [x_i; L' x_i] in the null space of [A(Omega)' - lambda_i I, -C']) is carried by
orthogonal projection of the previous one, marching from the anchor in steps of at most
`continuation_step_hz`. The gain is then a smooth function of the speed and so are the
discrete matrices: the midpoint error of a linear interpolation is 1e-4 for a 1 Hz grid and
1e-3 for 2.5 Hz (second order: x 6.25 for x 2.5 the step). docs/speed_observers.md.

At run time each step k-1 -> k uses the matrices at the measured speed of sample k, clamped to
the grid ends (outside the range the observer runs with the end design and `in_range` is
False):

- 'linear': Phi, Gamma0, Gamma1 interpolated linearly between the two grid speeds around it
  (a speed within 1e-9 of a grid speed's interval end uses that grid design exactly);
- 'nearest': the nearest grid design, switched when the speed passes the midpoint between
  two grid speeds by `switch_hysteresis_hz` (no chatter on a noisy speed). The switch is
  bumpless in the state: all designs share the coordinates, so z carries over unchanged.

A one-point grid, or scheduling off (empty `speed_range_hz`, the default), is the fixed
`ObserverBank`, number for number.
"""

import dataclasses

import numba
import numpy as np

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.monitor.bank import ObserverBank
from rotor_crack_monitor.core.monitor.observer import augment
from rotor_crack_monitor.core.monitor.observer import design_observer
from rotor_crack_monitor.core.monitor.settings import monitor_candidates
from rotor_crack_monitor.core.monitor.speed_grid import ScheduleSettings
from rotor_crack_monitor.core.monitor.speed_grid import speed_grid_hz

TWO_PI = 2.0 * np.pi
SNAP = 1e-9  # interpolation weights this close to 0 or 1 are taken as 0 or 1 [-]


def _match(old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Reorder `new` (eigenvalues) to follow `old` (least total distance)."""
    from scipy.optimize import linear_sum_assignment   # scheduled banks only
    rows, cols = linear_sum_assignment(np.abs(old[:, None] - new[None, :]))
    out = np.empty_like(new)
    out[rows] = new[cols]
    return out


def _eq39_poles(lam: np.ndarray, settings) -> np.ndarray:
    """Eq 39 poles of the eigenvalues `lam`, in their order (`observer.requested_poles`)."""
    re = np.minimum(settings.pole_factor * lam.real, -settings.pole_min_damping_ratio *
                    np.abs(lam))
    re = np.minimum(re, -settings.pole_min_decay_rate_per_s)
    return re + 1j * lam.imag


class GainContinuation:
    """
    The anchor design's gain carried to other speeds with exact eq 39 poles (module docstring).

    `gains_at(speeds)` marches from the anchor speed in equal steps of at most `step_rad_s`,
    the sorted speeds in one march each way.
    """

    def __init__(self, model, reduced, node, aux, settings, anchor_design, step_rad_s):
        """Take the eigenstructure of the anchor design (its poles matched to eq 39's)."""
        self.model, self.reduced, self.node = model, reduced, int(node)
        self.aux, self.settings = aux, settings
        self.step_rad_s = float(step_rad_s)
        aug = anchor_design.model
        self.anchor_rad_s = float(aug.speed_rad_s)
        self.anchor_gain = anchor_design.gain
        self._open0 = np.linalg.eigvals(aug.a)
        wanted = _eq39_poles(self._open0, settings)
        lam, vec = np.linalg.eig(aug.a.T - aug.c.T @ anchor_design.gain.T)
        order = [int(np.argmin(np.abs(lam - w))) for w in wanted]
        if len(set(order)) != len(order):
            raise ValueError(f'candidate node {node}: anchor poles cannot be matched to eq 39')
        self._x0 = vec[:, order]
        self._g0 = anchor_design.gain.T @ self._x0

    def _step(self, speed_rad_s, state):
        open_prev, x, g = state
        aug = augment(self.model, self.reduced, self.node, self.aux, speed_rad_s)
        a_t, c_t = aug.a.T, aug.c.T
        n = a_t.shape[0]
        open_new = _match(open_prev, np.linalg.eigvals(aug.a))
        wanted = _eq39_poles(open_new, self.settings)
        xn = np.empty_like(x)
        gn = np.empty_like(g)
        for i in range(n):
            m = np.hstack([a_t - wanted[i] * np.eye(n), -c_t])
            v = np.concatenate([x[:, i], g[:, i]])
            v = v - m.conj().T @ np.linalg.solve(m @ m.conj().T, m @ v)   # onto null(m)
            v /= np.linalg.norm(v[:n])
            xn[:, i], gn[:, i] = v[:n], v[n:]
        gain_t = np.linalg.solve(xn.T, gn.T).T   # K X = G, K = L'
        return (open_new, xn, gn), np.ascontiguousarray(gain_t.real.T)

    def _march(self, targets):
        """Gains at `targets` [rad/s], all on one side of the anchor, nearest first."""
        out = []
        state = (self._open0, self._x0, self._g0)
        here = self.anchor_rad_s
        for target in targets:
            if target == here and not out:
                out.append(self.anchor_gain.copy())
                continue
            n = max(1, int(np.ceil(abs(target - here) / self.step_rad_s - 1e-9)))
            for s in np.linspace(here, target, n + 1)[1:]:
                state, gain = self._step(float(s), state)
            here = target
            out.append(gain)
        return out

    def gains_at(self, speeds_rad_s) -> list:
        """Continued gains L (n, 2P_y) at `speeds_rad_s` (any order), one march each side."""
        speeds = np.asarray(speeds_rad_s, dtype=float)
        out = [None] * speeds.size
        up = [i for i in np.argsort(speeds) if speeds[i] >= self.anchor_rad_s]
        down = [i for i in np.argsort(-speeds) if speeds[i] < self.anchor_rad_s]
        for idx in (up, down):
            for i, gain in zip(idx, self._march([float(speeds[i]) for i in idx])):
                out[i] = gain
        return out


@numba.njit(cache=True, fastmath=True)
def _recursion_scheduled(phi, idx, wt, drive, z0):  # pragma: no cover - compiled
    """
    Z[k] = ((1 - a_k) Phi[i_k] + a_k Phi[i_k + 1]) z[k-1] + drive[k].

    phi (G, c, n, n), idx (m,) grid index, wt (m,) weight a_k (0: Phi[i_k] alone, exactly).
    Candidate by candidate with fastmath, as the fixed bank's `bank._recursion_numba`, whose
    numbers a weight of 0 reproduces bit for bit (the same sums in the same order).
    """
    m, c, n = drive.shape
    out = np.empty_like(drive)
    zk = np.empty(n)
    zn = np.empty(n)
    for o in range(c):
        for i in range(n):
            zk[i] = z0[o, i]
        for k in range(m):
            a = wt[k]
            p0 = phi[idx[k], o]
            if a == 0.0:
                for i in range(n):
                    s = drive[k, o, i]
                    for j in range(n):
                        s += p0[i, j] * zk[j]
                    zn[i] = s
            else:
                p1 = phi[idx[k] + 1, o]
                b = 1.0 - a
                for i in range(n):
                    s0 = 0.0
                    s1 = 0.0
                    for j in range(n):
                        s0 += p0[i, j] * zk[j]
                        s1 += p1[i, j] * zk[j]
                    zn[i] = drive[k, o, i] + b * s0 + a * s1
            for i in range(n):
                zk[i] = zn[i]
                out[k, o, i] = zn[i]
    return out


class ScheduledObserverBank(ObserverBank):
    """
    An `ObserverBank` whose matrices follow the measured shaft speed over a speed range.

    `designs` stay the anchor designs (the fixed bank's, for detectors and probe maps);
    `grid_hz` (G,) the grid speeds, `grid_designs[g][q]` the design of candidate q at grid
    speed g. `update(block)` as the fixed bank; `in_range(speed_rad_s)` flags speeds inside
    the configured range.
    """

    def __init__(self, model, candidates=None, aux=None, settings=None, reduced=None,
                 backend: str = 'auto', speed_rad_s: float = None,
                 schedule: ScheduleSettings = None):
        """
        Design the anchor bank, then continue every candidate to the grid speeds.

        :param backend: 'auto' or 'numba' (compiled), 'numpy' (the reference loop); the
            blended matrices need the dense recursion, so not 'modal'.
        """
        if backend == 'modal':
            raise ValueError("backend 'modal': a scheduled bank blends dense matrices; use "
                             "'auto', 'numba' or 'numpy'")
        super().__init__(model, candidates, aux, settings, reduced,
                         'numba' if backend == 'auto' else backend, speed_rad_s)
        self.schedule = ScheduleSettings() if schedule is None else schedule
        if not self.schedule.enabled:
            raise ConfigError('ScheduledObserverBank needs schedule.speed_range_hz')
        low, high = self.schedule.speed_range_hz
        anchor_hz = self.designs[0].model.speed_rad_s / TWO_PI
        self.grid_hz = speed_grid_hz(low, high, self.schedule.speed_grid_step_hz, anchor_hz)
        self.grid_rad_s = TWO_PI * self.grid_hz
        step = TWO_PI * self.schedule.continuation_step_hz
        per_candidate = []
        for q, d in zip(self.candidates, self.designs):
            cont = GainContinuation(model, self.reduced, q, self.aux, self.settings, d, step)
            gains = cont.gains_at(self.grid_rad_s)
            per_candidate.append([
                d if w == d.model.speed_rad_s else
                design_observer(model, self.reduced, int(q), self.aux, self.settings, w,
                                gain=gain) for w, gain in zip(self.grid_rad_s, gains)])
        self.grid_designs = [[per_candidate[j][g] for j in range(len(self.designs))]
                             for g in range(self.grid_hz.size)]
        self.phi_grid = np.ascontiguousarray(np.stack(
            [np.stack([d.phi for d in row]) for row in self.grid_designs]))   # (G, c, n, n)
        m = self.designs[0].model.n_known_inputs + self.designs[0].model.c.shape[0]
        c, n = self.n_candidates, self.n_states

        def flat(key):
            return np.stack([np.ascontiguousarray(np.stack([getattr(d, key) for d in row])
                                                  .transpose(2, 0, 1).reshape(m, c * n))
                             for row in self.grid_designs])
        self._g0_grid = flat('gamma0')
        self._g1_grid = flat('gamma1')

    def in_range(self, speed_rad_s) -> np.ndarray:
        """Whether speeds [rad/s] are inside the configured range (bool array)."""
        s = np.asarray(speed_rad_s, dtype=float)
        return (s >= self.grid_rad_s[0] * (1 - 1e-12)) & (s <= self.grid_rad_s[-1] *
                                                          (1 + 1e-12))

    def designs_at(self, speed_rad_s: float) -> list:
        """
        Return the designs (c,) the bank runs with at `speed_rad_s` [rad/s] (clamped).

        'linear': Phi, Gamma0, Gamma1 blended as in `_propagate` (the window's transfer,
        probe -> x_hat_a, is then the bank's own at that speed); 'nearest': the grid design.
        The other fields (gain, poles, model) are the lower grid design's.
        """
        j = self._j   # a query is not a run: the switching index stays the run's
        i, a = self.schedule_indices(np.array([float(speed_rad_s)]))
        self._j = j
        i, a = int(i[0]), float(a[0])
        if a == 0.0:
            return list(self.grid_designs[i])
        return [dataclasses.replace(d0, phi=(1.0 - a) * d0.phi + a * d1.phi,
                                    gamma0=(1.0 - a) * d0.gamma0 + a * d1.gamma0,
                                    gamma1=(1.0 - a) * d0.gamma1 + a * d1.gamma1)
                for d0, d1 in zip(self.grid_designs[i], self.grid_designs[i + 1])]

    def reset(self, mask=None):
        """
        Forget the state and the switching index; the next block starts a new run.

        With `mask` only those candidates restart (`ObserverBank.reset`); the switching index
        follows the shared measured speed and is kept.
        """
        super().reset(mask)
        if mask is None:
            self._j = None

    def schedule_indices(self, speed_rad_s):
        """
        Grid index i_k (m,) and weight a_k (m,) of each sample's speed [rad/s].

        The step into sample k uses (1 - a_k) M[i_k] + a_k M[i_k + 1] (a_k = 0: M[i_k]).
        'nearest' carries its switching index over blocks.
        """
        s = np.clip(np.asarray(speed_rad_s, dtype=float), self.grid_rad_s[0],
                    self.grid_rad_s[-1])
        g = self.grid_rad_s
        if g.size == 1:
            return np.zeros(s.size, dtype=np.int64), np.zeros(s.size)
        if self.schedule.interpolation == 'linear':
            i = np.clip(np.searchsorted(g, s, side='right') - 1, 0, g.size - 2)
            a = (s - g[i]) / (g[i + 1] - g[i])
            a[a < SNAP] = 0.0
            top = a > 1.0 - SNAP
            i[top] += 1
            a[top] = 0.0
            i = np.minimum(i, g.size - 1)
            return i.astype(np.int64), a
        mid = 0.5 * (g[:-1] + g[1:])
        hyst = TWO_PI * self.schedule.switch_hysteresis_hz
        idx = np.empty(s.size, dtype=np.int64)
        j = self._j
        for k, sk in enumerate(s):
            if j is None:
                j = int(np.argmin(np.abs(g - sk)))
            while j < g.size - 1 and sk > mid[j] + hyst:
                j += 1
            while j > 0 and sk < mid[j - 1] - hyst:
                j -= 1
            idx[k] = j
        self._j = j
        return idx, np.zeros(s.size)

    def _propagate(self, prev, cur, speeds_rad_s):
        """x_hat_a, v_hat_a (m, c) of m samples at their measured speeds (`ObserverBank`)."""
        if self.grid_hz.size == 1:
            return super()._propagate(prev, cur, speeds_rad_s)
        idx, wt = self.schedule_indices(speeds_rad_s)
        m = prev.shape[0]
        drive = np.empty((m, self.n_candidates * self.n_states))
        for i in np.unique(idx):
            rows = np.flatnonzero(idx == i)
            d0 = self._drive(prev, cur, rows, i)
            a = wt[rows]
            if np.any(a != 0.0):
                d1 = self._drive(prev, cur, rows, i + 1)
                d1 -= d0
                d1 *= a[:, None]
                d0 += d1   # d0 + a (d1 - d0): exactly d0 where a = 0
            drive[rows] = d0
        drive = drive.reshape(m, self.n_candidates, self.n_states)
        return self._advance(_recursion_scheduled(self.phi_grid, idx, wt, drive, self._z))

    def _drive(self, prev, cur, rows, i):
        """Input terms w[k-1] Gamma0 + w[k] Gamma1 of grid design i on samples `rows`."""
        if rows.size == prev.shape[0]:
            d = prev @ self._g0_grid[i]
            if self._foh:
                d += cur @ self._g1_grid[i]
            return d
        d = prev[rows] @ self._g0_grid[i]
        if self._foh:
            d += cur[rows] @ self._g1_grid[i]
        return d

    def warm_up(self) -> None:
        """Compile both recursions now (one-sample dummies), leaving the state as it is."""
        super().warm_up()
        shape = (self.n_candidates, self.n_states)
        _recursion_scheduled(self.phi_grid, np.zeros(1, dtype=np.int64), np.zeros(1),
                             np.zeros((1,) + shape), np.zeros(shape))


def build_bank(model, monitor, reduced=None, backend: str = 'auto', speed_rad_s=None):
    """Return the monitor's bank: scheduled when `monitor.schedule` has a range, else fixed."""
    candidates = monitor_candidates(monitor, model.config)
    if monitor.schedule.enabled:
        return ScheduledObserverBank(model, candidates, monitor.auxiliary,
                                     monitor.observer, reduced, backend, speed_rad_s,
                                     monitor.schedule)
    return ObserverBank(model, candidates, monitor.auxiliary, monitor.observer,
                        reduced, backend, speed_rad_s)
