# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Independent linear data for observer tests: steady-state harmonic response of the full model.

The full FE model (all 192 DOF, not the reduced one the observers use) at constant speed is
linear and time-invariant, so its steady response to gravity (0 Hz), the disk unbalance (1X)
and any harmonic nodal force is one complex solve per frequency. This is independent of the
Newmark rig simulator and of the observer code.
"""

import numpy as np

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.records import RigRecord


def harmonic_response(model, speed_rad_s, force, omega_rad_s):
    """Complex amplitude X (n_dof,) of M x'' + D x' + K x = Re(F e^{j w t}) (lateral DOFs)."""
    lat = model.lateral_dofs
    m = model.mass[np.ix_(lat, lat)]
    k = model.stiffness[np.ix_(lat, lat)]
    d = model.damping_at(speed_rad_s)[np.ix_(lat, lat)]
    x = np.zeros(model.n_dof, dtype=complex)
    x[lat] = np.linalg.solve(k - omega_rad_s ** 2 * m + 1j * omega_rad_s * d,
                             np.asarray(force, dtype=complex)[lat])
    return x


def linear_record(model, duration_s, rate_hz=1000.0, extra=(), amb=None, noise_m=0.0,
                  seed=0, speed_rad_s=None, t0_s=0.0):
    """
    Return a RigRecord of the healthy full model in steady state, plus optional extra forces.

    :param extra: iterable of (force (n_dof,) complex amplitude [N], omega [rad/s]) applied
        as Re(F e^{j w t}) but NOT reported to the observer (an unknown perturbation).
    :param amb: optional (amplitude (2,) complex [N], omega [rad/s]) AMB force, reported.
    :param noise_m: white probe noise standard deviation [m].
    """
    if speed_rad_s is None:
        speed_rad_s = 2.0 * np.pi * model.config.speed_hz
    t = t0_s + np.arange(int(round(duration_s * rate_hz))) / rate_hz
    x_static = harmonic_response(model, speed_rad_s, model.gravity_force, 0.0).real
    c = model.probe_selection
    y = np.tile(c @ x_static, (t.size, 1))
    me = model.unbalance_mass_eccentricity_kg_m
    ph = model.config.disks[0].unbalance_phase_rad
    fu = np.zeros(model.n_dof, dtype=complex)
    fu[model.dof(model.config.disks[0].node, elements.X)] = me * speed_rad_s ** 2 * np.exp(1j * ph)
    fu[model.dof(model.config.disks[0].node, elements.Y)] = (
        -1j * me * speed_rad_s ** 2 * np.exp(1j * ph))
    harmonics = [(fu, speed_rad_s)] + list(extra)
    amb_force = np.zeros((t.size, 2))
    if amb is not None:
        amp, w_amb = amb
        fa = model.amb_selection @ np.asarray(amp, dtype=complex)
        harmonics.append((fa, w_amb))
        amb_force = np.real(np.asarray(amp)[None, :] * np.exp(1j * w_amb * t)[:, None])
    for force, w in harmonics:
        xk = harmonic_response(model, speed_rad_s, force, w)
        y += np.real((c @ xk)[None, :] * np.exp(1j * w * t)[:, None])
    if noise_m > 0:
        y += np.random.default_rng(seed).normal(0.0, noise_m, y.shape)
    return RigRecord(t_s=t, probes_m=y, amb_force_n=amb_force,
                     shaft_angle_rad=speed_rad_s * t,
                     shaft_speed_rad_s=np.full(t.size, speed_rad_s))


def cracked_record(model, crack, duration_s, rate_hz=1000.0, n_harmonics=12, amb_tone=None,
                   noise_m=0.0, seed=0, t0_s=0.0):
    """
    Return a RigRecord of the steady periodic response of the rotor with a breathing crack.

    Harmonic balance (independent of the Newmark rig): x(t) = Re sum_h X_h e^{i (nu + h W) t},
    h = -H..H, for the loss(phi) = sum_j C_j e^{i j phi} of `crack` (a
    `core.rig.crack.CrackStiffness` or None for the healthy rotor) at phi = W t. The family
    nu = 0 carries gravity and the unbalance; an AMB tone (a `core.rig.loads.AmbTone`) adds
    the family nu = 2 pi f.
    """
    import scipy.sparse
    import scipy.sparse.linalg
    w = 2.0 * np.pi * model.config.speed_hz
    lat = model.lateral_dofs
    n = lat.size
    m = model.mass[np.ix_(lat, lat)]
    k = model.stiffness[np.ix_(lat, lat)]
    d = model.damping_at(w)[np.ix_(lat, lat)]
    t = t0_s + np.arange(int(round(duration_s * rate_hz))) / rate_hz
    c_probe = model.probe_selection[:, lat]
    me = model.unbalance_mass_eccentricity_kg_m
    ph = model.config.disks[0].unbalance_phase_rad
    lat_pos = {g: i for i, g in enumerate(lat)}
    fu = np.zeros(n, dtype=complex)
    fu[lat_pos[model.dof(model.config.disks[0].node, elements.X)]] = me * w ** 2 * np.exp(1j * ph)
    fu[lat_pos[model.dof(model.config.disks[0].node, elements.Y)]] = -1j * me * w ** 2 * np.exp(
        1j * ph)
    hs = np.arange(-n_harmonics, n_harmonics + 1)
    coeffs = None if crack is None or crack.is_zero else crack.fourier_coefficients()
    idx = None if coeffs is None else crack.lateral_index

    def solve(nu, forcing):
        blocks = [[None] * hs.size for _ in hs]
        for a, h in enumerate(hs):
            om = nu + h * w
            blocks[a][a] = scipy.sparse.csr_matrix(k - om ** 2 * m + 1j * om * d)
        if coeffs is not None:
            for a, h in enumerate(hs):
                for j in range(-3, 4):
                    b = a - j  # X_{h-j}
                    if 0 <= b < hs.size:
                        blk = np.zeros((n, n), dtype=complex)
                        blk[np.ix_(idx, idx)] = -coeffs[j + 3]
                        blocks[a][b] = (blk if blocks[a][b] is None
                                        else blocks[a][b] + blk)
        big = scipy.sparse.bmat(blocks, format='csc')
        rhs = np.concatenate([forcing.get(int(h), np.zeros(n)) for h in hs]).astype(complex)
        x = scipy.sparse.linalg.spsolve(big, rhs).reshape(hs.size, n)
        y = np.zeros((t.size, c_probe.shape[0]))
        for a, h in enumerate(hs):
            y += np.real((c_probe @ x[a])[None, :] * np.exp(1j * (nu + h * w) * t)[:, None])
        return y

    y = solve(0.0, {0: model.gravity_force[lat], 1: fu})
    amb = np.zeros((t.size, 2))
    if amb_tone is not None:
        y += solve(2.0 * np.pi * amb_tone.frequency_hz,
                   {0: model.amb_selection[lat] @ amb_tone.phasor()})
        amb = amb_tone.force(t)
    if noise_m > 0:
        y += np.random.default_rng(seed).normal(0.0, noise_m, y.shape)
    return RigRecord(t_s=t, probes_m=y, amb_force_n=amb, shaft_angle_rad=w * t,
                     shaft_speed_rad_s=np.full(t.size, w))
