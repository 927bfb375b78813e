# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Periodic steady state of the breathing-crack rotor by harmonic balance (exact, linear).

At constant speed Omega the cracked stiffness K(t) = K0 - E dK8(phi(t)) E' is a
trigonometric polynomial of degree 3 in phi = phi0 + Omega t (`crack.CrackStiffness`), so a
force F exp(i w0 t) produces the response

    x(t) = sum_{k=-H..H} X_k exp(i (w0 + k Omega) t)

with, for every k (w_k = w0 + k Omega, Z_k = K0 - w_k^2 M + i w_k D):

    Z_k X_k - E sum_j C_j Y_{k-j} = F_k,     Y_k = E' X_k   (8 crack DOFs)

Eliminating X_k leaves a linear system for the 8 (2H + 1) crack-DOF unknowns Y only:
Y_k - (E' Z_k^-1 E) sum_j C_j Y_{k-j} = E' Z_k^-1 F_k; then X_k = Z_k^-1 (F_k + E sum_j ...).
The only approximation is the truncation at H harmonics (the harmonics of a stable cracked
rotor decay geometrically; `harmonics` is a setting and its convergence is tested).
Real forces are Re(F exp(i w0 t)) and, the operator being real, the response is Re(x(t)).

Families: gravity (k = 0) and unbalance (k = 1) share w0 = 0; each AMB tone is its own family
w0 = 2 pi f. Superposition is exact because the system is linear (even where families share
frequencies).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PeriodicSolution:
    """
    One family of harmonics: x(t) = Re sum_k X_k exp(i (w0 + k Omega) t).

    Attributes
    ----------
    base_frequency_rad_s : w0 [rad/s]
    speed_rad_s : Omega [rad/s]
    orders : (2H+1,) integers k = -H..H
    coefficients : (2H+1, n) complex X_k [m, rad]

    """

    base_frequency_rad_s: float
    speed_rad_s: float
    orders: np.ndarray
    coefficients: np.ndarray

    @property
    def frequencies_rad_s(self) -> np.ndarray:
        """Frequencies w0 + k Omega [rad/s], shape (2H+1,)."""
        return self.base_frequency_rad_s + self.orders * self.speed_rad_s

    def displacement(self, t_s) -> np.ndarray:
        """x(t), shape (len(t), n)."""
        e = np.exp(1j * np.outer(np.atleast_1d(t_s), self.frequencies_rad_s))
        return np.real(e @ self.coefficients)

    def velocity(self, t_s) -> np.ndarray:
        """dx/dt(t), shape (len(t), n)."""
        e = np.exp(1j * np.outer(np.atleast_1d(t_s), self.frequencies_rad_s))
        return np.real(e @ (1j * self.frequencies_rad_s[:, None] * self.coefficients))


class HarmonicBalance:
    """
    Harmonic-balance solver of M x'' + D x' + (K0 - E dK8(phi) E') x = F at constant speed.

    Parameters
    ----------
    mass, damping, stiffness : (n, n) M, D (= Dd + Omega G), K0 of the intact rotor [SI]
    speed_rad_s : Omega [rad/s]
    crack_coefficients : (7, m, m) complex C with dK(phi) = sum_{j=-3..3} C[j+3] e^{i j phi},
        or None for a healthy rotor (m = 8 for one crack; more for crack plus asymmetry)
    crack_index : (m,) distinct indices into the n DOFs of the time-varying block
    angle0_rad : shaft angle phi0 at t = 0 [rad]
    harmonics : H, the orders -H..H kept

    """

    def __init__(self, mass, damping, stiffness, speed_rad_s, crack_coefficients=None,
                 crack_index=None, angle0_rad=0.0, harmonics=20):
        """Store the system; nothing is solved until `solve`."""
        self.mass = np.asarray(mass, dtype=float)
        self.damping = np.asarray(damping, dtype=float)
        self.stiffness = np.asarray(stiffness, dtype=float)
        self.speed_rad_s = float(speed_rad_s)
        self.harmonics = int(harmonics)
        if self.harmonics < 0:
            raise ValueError(f'harmonics must be >= 0, got {harmonics}')
        self.crack_index = None if crack_coefficients is None else np.asarray(crack_index)
        if crack_coefficients is not None:
            j = np.arange(-3, 4)
            # express the phi-series in time: e^{i j phi} = e^{i j phi0} e^{i j Omega t}
            self.crack_coefficients = (np.asarray(crack_coefficients)
                                       * np.exp(1j * j * angle0_rad)[:, None, None])
        else:
            self.crack_coefficients = None

    def solve(self, base_frequency_rad_s: float, forcing: dict) -> PeriodicSolution:
        """
        Solve one family.

        Parameters
        ----------
        base_frequency_rad_s : float
            w0 [rad/s].
        forcing : dict
            {k: (n,) complex F_k}, the force Re(sum_k F_k exp(i (w0 + k Omega) t)) [N].

        """
        h = self.harmonics
        orders = np.arange(-h, h + 1)
        n = self.mass.shape[0]
        omegas = base_frequency_rad_s + orders * self.speed_rad_s
        for k in forcing:
            if abs(k) > h:
                raise ValueError(f'forcing order {k} is beyond the {h} harmonics kept')
        x_forced = np.zeros((orders.size, n), dtype=complex)
        cracked = self.crack_coefficients is not None
        m_c = 0 if not cracked else self.crack_index.size
        z_e = np.zeros((orders.size, n, m_c), dtype=complex)
        for i, w in enumerate(omegas):
            dyn = self.stiffness - w**2 * self.mass + 1j * w * self.damping
            f = np.zeros(n, dtype=complex)
            for k, fk in forcing.items():
                if k == orders[i]:
                    f = f + np.asarray(fk, dtype=complex)
            rhs = f[:, None]
            if cracked:
                e = np.zeros((n, m_c))
                e[self.crack_index, np.arange(m_c)] = 1.0
                rhs = np.hstack([rhs, e])
            sol = np.linalg.solve(dyn, rhs)   # gesv as scipy's; scipy takes 0.3 s to import
            x_forced[i] = sol[:, 0]
            if cracked:
                z_e[i] = sol[:, 1:]
        if not cracked:
            return PeriodicSolution(float(base_frequency_rad_s), self.speed_rad_s, orders,
                                    x_forced)
        c = self.crack_coefficients
        idx = self.crack_index
        size = m_c * orders.size
        big = np.eye(size, dtype=complex)
        rhs = np.zeros(size, dtype=complex)
        for i in range(orders.size):
            g = z_e[i][idx]  # E' Z_k^-1 E (m, m)
            rhs[m_c * i:m_c * i + m_c] = x_forced[i][idx]
            for j in range(-3, 4):
                m = i - j
                if 0 <= m < orders.size:
                    big[m_c * i:m_c * i + m_c, m_c * m:m_c * m + m_c] -= g @ c[j + 3]
        y = np.linalg.solve(big, rhs).reshape(orders.size, m_c)
        coeffs = x_forced.copy()
        for i in range(orders.size):
            s = np.zeros(m_c, dtype=complex)
            for j in range(-3, 4):
                m = i - j
                if 0 <= m < orders.size:
                    s += c[j + 3] @ y[m]
            coeffs[i] += z_e[i] @ s
        return PeriodicSolution(float(base_frequency_rad_s), self.speed_rad_s, orders, coeffs)


@dataclass(frozen=True)
class SteadyState:
    """Sum of periodic families: the steady state of the rig on the lateral DOFs."""

    families: tuple

    def displacement(self, t_s) -> np.ndarray:
        """x(t) [m, rad], shape (len(t), n)."""
        return sum(f.displacement(t_s) for f in self.families)

    def velocity(self, t_s) -> np.ndarray:
        """dx/dt(t) [m/s, rad/s], shape (len(t), n)."""
        return sum(f.velocity(t_s) for f in self.families)


def fourier_coefficients(loss) -> np.ndarray:
    """Return C (7, p, p) with loss(phi) = sum_{j=-3..3} C[j + 3] e^{i j phi} (16 samples)."""
    n = 16
    samples = np.array([loss(p) for p in 2.0 * np.pi * np.arange(n) / n])
    spec = np.fft.fft(samples, axis=0) / n
    return np.array([spec[j % n] for j in range(-3, 4)])


def _union_coefficients(blocks):
    """Return (index (m,), C (7, m, m)) of the summed angle-dependent losses of `blocks`."""
    index = np.unique(np.concatenate([b.lateral_index for b in blocks]))
    where = {int(d): i for i, d in enumerate(index)}
    coeffs = np.zeros((7, index.size, index.size), dtype=complex)
    for b in blocks:
        rows = np.array([where[int(d)] for d in b.lateral_index])
        coeffs[:, rows[:, None], rows[None, :]] += fourier_coefficients(b.loss)
    return index, coeffs


def rig_steady_state(model, loads, crack, speed_rad_s: float, angle0_rad: float = 0.0,
                     harmonics: int = 20, blocks=(), unbalance_factor: complex = 1.0,
                     extra_forcing=None, damping_speed_rad_s=None) -> SteadyState:
    """
    Return the periodic steady state of the rig on its lateral DOFs (`model.lateral_dofs`).

    Parameters
    ----------
    model : core.model.assembly.RotorModel
        The rotor.
    loads : core.rig.loads.RigLoads
        Gravity, unbalance and AMB tones.
    crack : core.rig.crack.CrackStiffness or None
        The crack (None or depth 0: healthy).
    speed_rad_s : float
        Constant speed Omega [rad/s].
    angle0_rad : float
        Shaft angle at t = 0 [rad].
    harmonics : int
        H, the orders -H..H kept.
    blocks : sequence
        Further angle-dependent losses (`nuisances.AsymmetryStiffness`: `lateral_index`,
        `loss(phi)`), added to the crack's.
    unbalance_factor : complex
        The unbalance is m e times this (drifted magnitude and phase) [-].
    extra_forcing : dict or None
        {k: (n_dof,) complex F_k}: more forces Re(F_k e^{i k phi}) on the full DOFs [N]
        (the misalignment's 1X and 2X).
    damping_speed_rad_s : float or None
        Speed of the gyroscopic term Dd + Omega G [rad/s]; default speed_rad_s.

    """
    lat = model.lateral_dofs
    m = model.mass[np.ix_(lat, lat)]
    gyro_speed = speed_rad_s if damping_speed_rad_s is None else damping_speed_rad_s
    d = model.damping_at(gyro_speed)[np.ix_(lat, lat)]
    k = model.stiffness[np.ix_(lat, lat)]
    cracked = crack is not None and not crack.is_zero
    active = ([crack] if cracked else []) + [b for b in blocks if not b.is_zero]
    if len(active) > 1 or (active and not cracked):
        index, coeffs = _union_coefficients(active)
        hb = HarmonicBalance(m, d, k, speed_rad_s, coeffs, index, angle0_rad, harmonics)
    else:
        hb = HarmonicBalance(m, d, k, speed_rad_s,
                             crack.fourier_coefficients() if cracked else None,
                             crack.lateral_index if cracked else None, angle0_rad, harmonics)
    pos = {dof: i for i, dof in enumerate(lat)}
    n = lat.size
    gravity = loads.gravity[lat].astype(complex)
    unb = np.zeros(n, dtype=complex)
    # m e Omega^2 [cos, sin](phi + u) = Re(m e Omega^2 e^{i(phi0 + u)} [1, -i] e^{i Omega t})
    me = model.unbalance_mass_eccentricity_kg_m
    amp = me * speed_rad_s**2 * np.exp(1j * (angle0_rad + model.unbalance_phase_rad))
    if unbalance_factor != 1.0:
        amp = amp * unbalance_factor
    for dof, weights in zip(loads.disk_dofs, loads.disk_weights):
        unb[pos[dof]] += weights @ np.array([amp, -1j * amp])
    forcing = {0: gravity, 1: unb}
    for order, vec in (extra_forcing or {}).items():
        # Re(F e^{i k phi}) with phi = phi0 + Omega t
        f = np.asarray(vec, dtype=complex)[lat] * np.exp(1j * order * angle0_rad)
        forcing[order] = forcing[order] + f if order in forcing else f
    families = [hb.solve(0.0, forcing)]
    amb_index = [pos[d] for d in loads.amb_dofs]
    for e, tone in loads.active_tones():   # every exciter's tones (none without an exciter)
        f = np.zeros(n, dtype=complex)
        f[amb_index] = loads.amb_weights[:, 2 * e:2 * e + 2] @ tone.phasor()
        families.append(hb.solve(2.0 * np.pi * tone.frequency_hz, {0: f}))
    return SteadyState(tuple(families))
