# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Newmark integrator and harmonic balance against independent solutions."""

import numpy as np
import pytest

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import crack
from rotor_crack_monitor.core.rig import harmonic
from rotor_crack_monitor.core.rig import integrate
from rotor_crack_monitor.core.rig import loads
from rotor_crack_monitor.core.rig import simulator as rig

SPEED = 2.0 * np.pi * 27.0


@pytest.fixture(scope='module')
def setup():
    model = build_model(load_rig())
    lat = model.lateral_dofs
    m = model.mass[np.ix_(lat, lat)]
    d = model.damping_at(SPEED)[np.ix_(lat, lat)]
    k = model.stiffness[np.ix_(lat, lat)]
    ld = loads.RigLoads(model, loads.AmbExcitation('sine', 10.0, 70.0, 0.0, 'rotating'))
    ck = crack.crack_stiffness(model, 16, 0.4, phase_rad=0.4)
    return model, lat, m, d, k, ld, ck


def _lateral_forces(model, ld, lat, t):
    return ld.total(t, SPEED * t, SPEED)[:, lat]


def _fast_run(model, lat, m, d, k, ld, ck, dt, n, q, v):
    ni = integrate.NewmarkIntegrator(m, d, k, dt, ck)
    pos = {int(x): i for i, x in enumerate(lat)}
    pidx = np.array([pos[int(x)] for x in list(ld.disk_dofs) + list(ld.amb_dofs)])
    t = dt * np.arange(n + 1)
    point = np.hstack([ld.unbalance(SPEED * t, SPEED), ld.amb_force(t)])
    q, v = q.copy(), v.copy()
    out = ni.run(q, v, SPEED * t, pidx, point, ld.gravity[lat], 1, np.arange(lat.size))
    return np.vstack([out, q]), ni


def test_fast_integrator_equals_dense_textbook_newmark(setup):
    model, lat, m, d, k, ld, ck = setup
    dt, n = 1e-4, 300
    rng = np.random.default_rng(1)
    q0, v0 = 1e-4 * rng.standard_normal(lat.size), 1e-2 * rng.standard_normal(lat.size)
    fast, ni = _fast_run(model, lat, m, d, k, ld, ck, dt, n, q0, v0)
    dense = integrate.DenseNewmark(m, d, k, dt, ni.stiffness_at)
    f = _lateral_forces(model, ld, lat, dt * np.arange(n + 1))
    q, v = q0, v0
    a = integrate.consistent_acceleration(m, d, ni.stiffness_at(0.0), q, v, f[0])
    for i in range(n):
        q, v, a = dense.step(q, v, a, SPEED * dt * (i + 1), f[i + 1])
    assert np.abs(fast[-1] - q).max() < 1e-9 * np.abs(q).max()


BLOCK_CASES = [(128, 7, None, True), (30, 4, None, False), (31, 5, 6, False),
               (33, 9, None, False), (12, 1, 1, False)]


@pytest.mark.parametrize('n, hb, block, nodes', BLOCK_CASES)
def test_block_lu_solve_equals_dense_solve(n, hb, block, nodes):
    # b = 4 (unrolled: 4 DOFs per node, nodes coupled to neighbours; or a band hb <= 4) and
    # the general loop over b (b = hb, or given), n not a multiple of b (padded last block)
    rng = np.random.default_rng(n + hb)
    i, j = np.indices((n, n))
    near = np.abs(i // 4 - j // 4) <= 1 if nodes else np.abs(i - j) <= hb
    a = np.where(near, rng.standard_normal((n, n)), 0.0) + 4.0 * hb * np.eye(n)
    assert integrate.half_bandwidth(a) == hb
    lower, inverse, right = integrate.block_lu(a, hb, block)
    assert lower.shape[1] == (block or (4 if hb <= 4 or nodes else hb))
    rhs = rng.standard_normal(n)
    npad = lower.shape[0] * lower.shape[1]
    r, y = np.zeros(npad), np.zeros(npad)
    r[:n] = rhs
    integrate._block_solve(r, lower, inverse, right, y)
    ref = np.linalg.solve(a, rhs)
    assert np.abs(y[:n] - ref).max() < 1e-12 * np.abs(ref).max()
    if hb > 1:
        with pytest.raises(ValueError, match='not block tridiagonal'):
            integrate.block_lu(a, hb, 1)


def test_general_block_size_path_equals_dense_textbook_newmark(setup):
    # the kernels with the loop over b (blocks of 8: two nodes) instead of the unrolled b = 4:
    # the same result
    model, lat, m, d, k, ld, ck = setup
    dt, n = 1e-4, 300
    rng = np.random.default_rng(1)
    q0, v0 = 1e-4 * rng.standard_normal(lat.size), 1e-2 * rng.standard_normal(lat.size)
    fast, ni = _fast_run(model, lat, m, d, k, ld, ck, dt, n, q0, v0)
    eff = k + ni.a0 * m + ni.a1 * d
    ni._lower, ni._inverse, ni._right = integrate.block_lu(eff, ni.hb, 8)
    t = dt * np.arange(n + 1)
    pos = {int(x): i for i, x in enumerate(lat)}
    pidx = np.array([pos[int(x)] for x in list(ld.disk_dofs) + list(ld.amb_dofs)])
    point = np.hstack([ld.unbalance(SPEED * t, SPEED), ld.amb_force(t)])
    q, v = q0.copy(), v0.copy()
    ni.run(q, v, SPEED * t, pidx, point, ld.gravity[lat], 1, np.arange(lat.size))
    assert np.abs(q - fast[-1]).max() < 1e-11 * np.abs(fast[-1]).max()


def test_crack_woodbury_is_rank_4_and_set_crack_from_zero_rebuilds(setup):
    model, lat, m, d, k, ld, ck = setup
    basis = integrate.low_rank_basis(ck.rotation_terms())
    assert basis.shape == (8, 4)
    for term in ck.rotation_terms():
        assert np.abs(basis @ basis.T @ term @ basis @ basis.T - term).max() \
            < 1e-12 * np.abs(term).max()
    assert integrate.low_rank_basis([np.zeros((8, 8))]).shape == (8, 0)
    dt, n = 1e-4, 200
    rng = np.random.default_rng(2)
    q0, v0 = 1e-4 * rng.standard_normal(lat.size), 1e-2 * rng.standard_normal(lat.size)
    ref, ni = _fast_run(model, lat, m, d, k, ld, ck, dt, n, q0, v0)
    assert ni._z.shape[1] == 4
    zero = crack.crack_stiffness(model, 16, 0.0, phase_rad=0.4)
    later = integrate.NewmarkIntegrator(m, d, k, dt, zero, crack_varies=True)
    assert later._z.shape[1] == 0
    later.set_crack(ck)  # zero range: a new basis, Z and S
    assert later._z.shape[1] == 4
    deeper = crack.crack_stiffness(model, 16, 0.45, phase_rad=0.4)
    z = later._z
    later.set_crack(deeper)  # same range: no refactorisation
    assert later._z is z
    later.set_crack(ck)
    pos = {int(x): i for i, x in enumerate(lat)}
    pidx = np.array([pos[int(x)] for x in list(ld.disk_dofs) + list(ld.amb_dofs)])
    t = dt * np.arange(n + 1)
    point = np.hstack([ld.unbalance(SPEED * t, SPEED), ld.amb_force(t)])
    q, v = q0.copy(), v0.copy()
    later.run(q, v, SPEED * t, pidx, point, ld.gravity[lat], 1, np.arange(lat.size))
    assert np.abs(q - ref[-1]).max() < 1e-11 * np.abs(ref[-1]).max()


def test_axial_and_torsion_stay_exactly_zero_in_the_full_model(setup):
    model, lat, m, d, k, ld, ck = setup
    dt, n = 1e-4, 100
    full_d = model.damping_at(SPEED)
    dense = integrate.DenseNewmark(
        model.mass, full_d, model.stiffness, dt,
        lambda phi: model.stiffness - ck.loss_full(phi, model.n_dof))
    other = np.setdiff1d(np.arange(model.n_dof), lat)
    t = dt * np.arange(n + 1)
    f = ld.total(t, SPEED * t, SPEED)
    assert not np.any(f[:, other])
    q = np.zeros(model.n_dof)
    v = np.zeros(model.n_dof)
    a = integrate.consistent_acceleration(model.mass, full_d, model.stiffness, q, v, f[0])
    for i in range(n):
        q, v, a = dense.step(q, v, a, SPEED * t[i + 1], f[i + 1])
    assert np.all(q[other] == 0.0) and np.all(v[other] == 0.0) and np.all(a[other] == 0.0)
    fast, _ni = _fast_run(model, lat, m, d, k, ld, ck, dt, n, np.zeros(lat.size),
                          np.zeros(lat.size))
    assert np.abs(fast[-1] - q[lat]).max() < 1e-9 * np.abs(q).max()


def test_closed_crack_equals_healthy(setup):
    # f = 0 throughout (shaft held at the crack phase): identical to the healthy rotor
    model, lat, m, d, k, ld, ck = setup
    n = 200
    angles = np.full(n + 1, ck.phase_rad)
    pidx = np.array([0])
    point = np.zeros((n + 1, 1))
    out = []
    for c in (ck, None):
        ni = integrate.NewmarkIntegrator(m, d, k, 1e-4, c)
        q, v = np.zeros(lat.size), np.zeros(lat.size)
        out.append(ni.run(q, v, angles, pidx, point, ld.gravity[lat], 1, np.arange(lat.size)))
    np.testing.assert_array_equal(out[0], out[1])


def test_healthy_steady_state_equals_frequency_response():
    # (K - W^2 M + i W D) X = F for the unbalance, plus the static sag, from the simulator
    rig_cfg = load_rig()
    settings = rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=1e4)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(depth=0.0), loads.AmbExcitation('off'),
                           settings)
    rec = sim.advance(4000)
    model = sim.model
    w = sim.speed_rad_s
    dyn = model.stiffness - w**2 * model.mass + 1j * w * model.damping_at(w)
    lat = model.lateral_dofs
    me = model.unbalance_mass_eccentricity_kg_m
    f = me * w**2 * (model.disk_selection @ np.array([1.0, -1.0j]))
    x = np.linalg.solve(dyn[np.ix_(lat, lat)], f[lat])
    static = np.linalg.solve(model.stiffness[np.ix_(lat, lat)], model.gravity_force[lat])
    full = np.zeros(model.n_dof, dtype=complex)
    full[lat] = x
    stat = np.zeros(model.n_dof)
    stat[lat] = static
    c = model.probe_selection
    expected = (np.real(np.exp(1j * w * rec.t_s)[:, None] * (c @ full)[None, :])
                + (c @ stat)[None, :])
    amp = np.abs(c @ full)
    assert np.all(np.abs(rec.probes_m - expected).max(axis=0) < 1e-3 * amp)


def test_newmark_steady_state_equals_harmonic_balance():
    rig_cfg = load_rig()
    settings = rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=1e4)
    amb = loads.AmbExcitation('multisine', tones=(loads.AmbTone(10.0, 70.0, 0.0, 'rotating'),
                                                  loads.AmbTone(5.0, 150.0, 1.0, 'y')))
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4, 0.5), amb, settings)
    rec = sim.advance(4000)
    ref = sim.steady_state().displacement(rec.t_s)[:, sim._probe_index]
    err = np.abs(rec.probes_m - ref).max(axis=0) / np.ptp(ref, axis=0)
    assert err.max() < 2e-4


def test_harmonic_balance_converges_and_healthy_is_exact(setup):
    model, lat, m, d, k, ld, ck = setup
    t = np.linspace(0.0, 0.1, 50)
    res = [harmonic.rig_steady_state(model, ld, ck, SPEED, 0.3, h).displacement(t)
           for h in (6, 12, 24)]
    scale = np.abs(res[2]).max()
    assert np.abs(res[0] - res[2]).max() < 1e-4 * scale
    assert np.abs(res[1] - res[2]).max() < 1e-9 * scale
    # no crack: the families reduce to single-frequency solves
    healthy = harmonic.rig_steady_state(model, ld, None, SPEED, 0.0, 4).displacement(t)
    w = 2 * np.pi * 70.0
    tone = np.linalg.solve(k - w**2 * m + 1j * w * d,
                           np.real_if_close(ld.amb.active_tones()[0].phasor()[0])
                           * _unit(lat, ld.amb_dofs, (1.0, -1.0j)))
    wu = SPEED
    unb = np.linalg.solve(k - wu**2 * m + 1j * wu * d,
                          model.unbalance_mass_eccentricity_kg_m * wu**2
                          * _unit(lat, ld.disk_dofs, (1.0, -1.0j)))
    static = np.linalg.solve(k, ld.gravity[lat])
    expected = (static[None, :] + np.real(np.exp(1j * wu * t)[:, None] * unb[None, :])
                + np.real(np.exp(1j * w * t)[:, None] * tone[None, :]))
    assert np.abs(healthy - expected).max() < 1e-10 * np.abs(expected).max()


def _unit(lat, dofs, values):
    out = np.zeros(lat.size, dtype=complex)
    for dof, val in zip(dofs, values):
        out[np.searchsorted(lat, dof)] = val
    return out


def _two_x_amplitudes(lagged, dts, speed_hz=25.0, revolutions=2):
    """2X amplitude error at probe y3/y4 vs harmonic balance, per step (cracked, AMB off)."""
    rig_cfg = load_rig().with_speed(speed_hz)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4), loads.AmbExcitation('off'),
                           rig.SimulationSettings(harmonics=16))
    ss = sim.steady_state()
    lat = sim.model.lateral_dofs
    pos = sim._probe_index[2:4]
    errors = []
    for dt in dts:
        n = int(round(revolutions / speed_hz / dt))
        t = dt * np.arange(n + 1)
        f = sim.known_forces(t)[:, lat]
        integ = integrate.NewmarkIntegrator(sim._mass, sim._damping, sim._stiffness, dt,
                                            sim.crack_stiffness)
        dense = integrate.DenseNewmark(sim._mass, sim._damping, sim._stiffness, dt,
                                       integ.stiffness_at, lagged=lagged)
        q, v = ss.displacement([0.0])[0], ss.velocity([0.0])[0]
        a = integrate.consistent_acceleration(sim._mass, sim._damping, integ.stiffness_at(0.0),
                                              q, v, f[0])
        out = np.zeros((n, 2))
        for i in range(n):
            out[i] = q[pos]
            q, v, a = dense.step(q, v, a, sim.speed_rad_s * t[i + 1], f[i + 1])
        e = np.exp(-2j * sim.speed_rad_s * t[:n])
        ref = ss.displacement(t[:n])[:, pos]
        a_sim = np.abs(e @ out) * 2 / n
        a_ref = np.abs(e @ ref) * 2 / n
        errors.append(np.max(np.abs(a_sim - a_ref) / a_ref))
    return np.array(errors)


def test_two_x_amplitude_converges_second_order_implicit_first_order_lagged():
    dts = (4e-4, 2e-4, 1e-4)
    implicit = _two_x_amplitudes(False, dts)
    lagged = _two_x_amplitudes(True, dts)
    order_implicit = np.log2(implicit[:-1] / implicit[1:])
    order_lagged = np.log2(lagged[:-1] / lagged[1:])
    assert np.all(np.abs(order_implicit - 2.0) < 0.3), implicit
    assert np.all(np.abs(order_lagged - 1.0) < 0.3), lagged
    assert implicit[-1] < 0.2 * lagged[-1]
