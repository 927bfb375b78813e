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

from rotor_crack_monitor.core import elements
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
    RigRecord of the healthy full model in steady state, plus optional extra forces.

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
    ph = model.config.disk.unbalance_phase_rad
    fu = np.zeros(model.n_dof, dtype=complex)
    fu[model.dof(model.config.disk.node, elements.X)] = me * speed_rad_s ** 2 * np.exp(1j * ph)
    fu[model.dof(model.config.disk.node, elements.Y)] = (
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
