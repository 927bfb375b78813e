# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Augmented model, observability, gain designs, discretisation, streaming observer."""

import dataclasses

import linear_rig
import numpy as np
import pytest
import scipy.integrate

from rotor_crack_monitor.core import elements
from rotor_crack_monitor.core import observer as ob
from rotor_crack_monitor.core.config import load_rig
from rotor_crack_monitor.core.model import build_model
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.reduction import reduce_model

W = 2.0 * np.pi * 27.0
AUX = ob.AuxiliaryParams(1.0, 5.12e4, 0.0, 1.0, 1.0)


@pytest.fixture(scope='module')
def rig():
    model = build_model(load_rig())
    return model, reduce_model(model, 6)


def reduced_record(model, reduced, duration_s, extra_node=None, extra_amp=0.0,
                   extra_w=0.0, rate_hz=1000.0, with_state=False):
    """
    Probe data of the reduced (observer's own) model in steady state: the exact-model case.

    Optional unknown force Re(extra_amp e^{i w t}) [kfx, kfy] at node extra_node, i.e.
    Ka * s(t): the observer can explain it exactly by xa = -s(t) if w = sqrt(ka / ma).
    """
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    tr = reduced.basis
    dr = reduced.damping_at(W)
    cr = model.probe_selection @ tr

    def modal(force, w):
        return np.linalg.solve(reduced.stiffness - w ** 2 * reduced.mass + 1j * w * dr,
                               tr.T @ force)

    def resp(force, w):
        return cr @ modal(force, w)
    y = np.tile(resp(model.gravity_force, 0.0).real, (t.size, 1))
    me = model.unbalance_mass_eccentricity_kg_m
    fu = np.zeros(model.n_dof, dtype=complex)
    fu[model.dof(model.config.disk.node, elements.X)] = me * W ** 2
    fu[model.dof(model.config.disk.node, elements.Y)] = -1j * me * W ** 2
    y += np.real(resp(fu, W)[None, :] * np.exp(1j * W * t)[:, None])
    if extra_node is not None:
        fe = ob.coupling_vector(model, extra_node, AUX) * extra_amp
        y += np.real(resp(fe, extra_w)[None, :] * np.exp(1j * extra_w * t)[:, None])
    rec = RigRecord(t, y, np.zeros((t.size, 2)), W * t, np.full(t.size, W))
    if not with_state:
        return rec
    # exact state at t = 0 of the healthy reduced model: [xr, xa = 0, vr, va = 0]
    xg, xu = modal(model.gravity_force, 0.0), modal(fu, W)
    r = reduced.n_modes
    z0 = np.zeros(2 * r + 2)
    z0[:r] = (xg + xu).real
    z0[r + 1:2 * r + 1] = (1j * W * xu).real
    return rec, z0


def test_state_layout_and_coupling_mapping(rig):
    model, reduced = rig
    aug = ob.augment(model, reduced, 16, ob.AuxiliaryParams(1.0, 4.0, 0.5, 2.0, 3.0))
    r = reduced.n_modes
    assert aug.a.shape == (2 * r + 2, 2 * r + 2) and aug.c.shape == (6, 2 * r + 2)
    # kfx on x and kfy on y of node 16: Kar = Tr' Ka computed by hand
    tr = reduced.basis
    expected = 2.0 * tr[model.dof(16, elements.X)] + 3.0 * tr[model.dof(16, elements.Y)]
    np.testing.assert_allclose(aug.coupling, expected)
    # auxiliary row: va' = -(ka xa + da va) / ma, and xa acts on the rotor as -Kar xa
    assert aug.a[aug.aux_velocity_index, aug.aux_index] == pytest.approx(-4.0)
    assert aug.a[aug.aux_velocity_index, aug.aux_velocity_index] == pytest.approx(-0.5)
    np.testing.assert_allclose(aug.a[r + 1:2 * r + 1, r], -expected)
    # the auxiliary oscillator is not driven by the rotor (Ke upper triangular)
    assert not np.any(aug.a[aug.aux_velocity_index, :r])


def test_pbh_flags_unobservable_designs(rig):
    model, reduced = rig
    with pytest.raises(ob.ObserverDesignError, match='not observable'):
        ob.design_observer(model, reduced, 16, dataclasses.replace(AUX, coupling_x_n_per_m=0.0,
                                                                   coupling_y_n_per_m=0.0))
    # coupling on the axial DOF, where every bending mode has zero shape: Kar = 0
    ka = np.zeros(model.n_dof)
    ka[model.dof(16, elements.AXIAL)] = 1.0
    with pytest.raises(ob.ObserverDesignError, match='not observable'):
        ob.design_observer(model, reduced, 16, AUX, coupling=ka)
    good = ob.design_observer(model, reduced, 16, AUX)
    assert good.observability_margin > 1e-3
    # textbook pair: two identical oscillators seen only through their difference
    osc = np.array([[0.0, 1.0], [-4.0, -0.1]])
    a = np.block([[osc, np.zeros((2, 2))], [np.zeros((2, 2)), osc]])
    assert ob.pbh_margin(a, np.array([[1.0, 0.0, -1.0, 0.0]]))[0] < 1e-12
    a2 = a.copy()
    a2[3, 2] = -9.0
    assert ob.pbh_margin(a2, np.array([[1.0, 0.0, -1.0, 0.0]]))[0] > 1e-3


def test_pbh_margin_does_not_depend_on_kf_size(rig):
    model, reduced = rig
    w1 = 2 * np.pi * reduced.natural_frequencies_hz[0]
    m1 = ob.augmented_pbh_margin(ob.augment(model, reduced, 12, AUX), w1)[0]
    small = dataclasses.replace(AUX, coupling_x_n_per_m=1e-3, coupling_y_n_per_m=1e-3)
    m2 = ob.augmented_pbh_margin(ob.augment(model, reduced, 12, small), w1)[0]
    assert m2 == pytest.approx(m1, rel=1e-6)


def test_pole_placement_achieves_requested_poles(rig):
    model, reduced = rig
    settings = ob.ObserverSettings(gain_design='place')
    d = ob.design_observer(model, reduced, 16, AUX, settings)
    lam = np.linalg.eigvals(d.model.a)
    # eq 39 with the floors, written out independently
    re = np.minimum(np.minimum(4 * lam.real, -0.05 * np.abs(lam)), -5.0)
    wanted = np.sort_complex(re + 1j * lam.imag)
    achieved = np.sort_complex(np.linalg.eigvals(d.model.a - d.gain @ d.model.c))
    np.testing.assert_allclose(achieved, wanted, rtol=1e-6, atol=1e-6)
    assert d.pole_error < 1e-6


@pytest.mark.parametrize('unit', ['normalised', 'si'])
def test_lq_gain_stabilises_and_solves_riccati(rig, unit):
    model, reduced = rig
    settings = ob.ObserverSettings(gain_design='lq', lq_aux_unit=unit)
    d = ob.design_observer(model, reduced, 16, AUX, settings)
    assert np.all(np.linalg.eigvals(d.model.a - d.gain @ d.model.c).real < 0)
    # residual of A P + P A' - P C' R^-1 C P + Q = 0 in the design coordinates z = S z_s
    r = reduced.n_modes
    s = np.ones(2 * r + 2)
    if unit == 'normalised':
        w1 = 2 * np.pi * reduced.natural_frequencies_hz[0]
        s[[r, 2 * r + 1]] = w1 ** 2 / np.linalg.norm(d.model.coupling)
    a = d.model.a * s[None, :] / s[:, None]
    c = d.model.c * s[None, :]
    q = np.diag([1e8] * r + [1.0] + [1e8] * r + [1.0])
    p = d.riccati
    ap, pcp = a @ p, p @ c.T @ c @ p / 0.1
    res = ap + ap.T - pcp + q
    scale = 2 * np.linalg.norm(ap) + np.linalg.norm(pcp) + np.linalg.norm(q)
    assert np.linalg.norm(res) / scale < 1e-9
    assert np.all(np.linalg.eigvalsh(p) > -1e-9 * np.abs(p).max())
    np.testing.assert_allclose(d.gain, (p @ c.T / 0.1) * s[:, None])


@pytest.mark.parametrize('hold', ['foh', 'zoh'])
def test_discretisation_matches_ode_solution(hold):
    rng = np.random.default_rng(1)
    f = rng.normal(size=(4, 4)) - 3.0 * np.eye(4)
    g = rng.normal(size=(4, 2))
    dt = 0.01
    phi, g0, g1 = ob.discretise(f, g, dt, hold)
    z0, w0, w1 = rng.normal(size=4), rng.normal(size=2), rng.normal(size=2)

    def wfun(t):
        return w0 + (w1 - w0) * t / dt if hold == 'foh' else w0
    sol = scipy.integrate.solve_ivp(lambda t, z: f @ z + g @ wfun(t), (0, dt), z0,
                                    rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(phi @ z0 + g0 @ w0 + g1 @ w1, sol.y[:, -1], rtol=1e-9)


@pytest.mark.parametrize('design', ['place', 'lq'])
def test_exact_model_healthy_gives_zero_aux(rig, design):
    # data from the observer's own model, observer started on the true state: the auxiliary
    # estimate must stay at zero, negligible against an unknown 1 N force at node 16 (the
    # floor, ~1e-4, is the first-order-hold interpolation error of the sampled 27 Hz motion)
    model, reduced = rig
    settings = ob.ObserverSettings(gain_design=design)
    d = ob.design_observer(model, reduced, 16, AUX, settings)
    rec, z0 = reduced_record(model, reduced, 2.0, with_state=True)
    healthy = ob.StreamingObserver(model, d, initial_state=z0).update(rec)
    # a 1 N force at node 16 is explained by |xa| = 1 N / kf = 1 m
    assert np.abs(healthy.aux_displacement[1000:]).max() < 3e-4 * 1.0 / AUX.coupling_x_n_per_m


def test_exact_model_start_up_transient_decays(rig):
    # the default start (gravity sag, no whirl): after the 1 s settling the default design has
    # forgotten the start
    model, reduced = rig
    d = ob.design_observer(model, reduced, 16, AUX)
    healthy = ob.StreamingObserver(model, d).update(reduced_record(model, reduced, 2.0))
    wa = np.sqrt(AUX.stiffness_n_per_m / AUX.mass_kg)
    forced = ob.StreamingObserver(model, d).update(
        reduced_record(model, reduced, 2.0, 16, 1.0, wa))
    tail = slice(1000, None)
    assert np.abs(healthy.aux_displacement[tail]).max() < 1e-3 * np.abs(
        forced.aux_displacement[tail]).max()


def test_injected_force_is_recovered_by_aux_state(rig):
    # a force Ka s(t) with s = S cos(wa t), a free motion of the auxiliary oscillator, is
    # explained exactly by xa = -s(t): the observer must converge to it
    model, reduced = rig
    d = ob.design_observer(model, reduced, 16, AUX)
    wa = np.sqrt(AUX.stiffness_n_per_m / AUX.mass_kg)
    rec = reduced_record(model, reduced, 2.0, 16, 0.5, wa)
    out = ob.StreamingObserver(model, d).update(rec)
    tail = slice(1000, None)
    expected = -0.5 * np.cos(wa * rec.t_s[tail])
    err = np.abs(out.aux_displacement[tail] - expected).max()
    assert err < 0.01 * 0.5
    np.testing.assert_allclose(out.aux_velocity[tail], 0.5 * wa * np.sin(wa * rec.t_s[tail]),
                               atol=0.01 * 0.5 * wa)


def test_first_order_hold_removes_sampling_bias(rig):
    # decision test: with a zero-order hold the sampled 27 Hz motion reads as a force
    model, reduced = rig
    rec = reduced_record(model, reduced, 2.0)
    peak = {}
    for hold in ('foh', 'zoh'):
        d = ob.design_observer(model, reduced, 16, AUX, ob.ObserverSettings(hold=hold))
        peak[hold] = np.abs(ob.StreamingObserver(model, d).update(rec).aux_displacement[
            1000:]).max()
    assert peak['foh'] < 0.01 * peak['zoh']


def test_streaming_equals_one_shot(rig):
    model, reduced = rig
    d = ob.design_observer(model, reduced, 16, AUX)
    rec = linear_rig.linear_record(model, 0.5, noise_m=1e-6)
    one = ob.StreamingObserver(model, d).update(rec)
    obs = ob.StreamingObserver(model, d)
    cuts = [0, 1, 8, 9, 200, 371, len(rec)]
    parts = [obs.update(rec.samples(a, b)) for a, b in zip(cuts[:-1], cuts[1:])]
    x = np.concatenate([p.aux_displacement for p in parts])
    np.testing.assert_array_equal(x, one.aux_displacement)


def test_bad_settings_are_errors(rig):
    model, reduced = rig
    with pytest.raises(ob.ObserverDesignError):
        ob.ObserverSettings(gain_design='kalman')
    with pytest.raises(ob.ObserverDesignError, match='modes'):
        ob.design_observer(model, reduced, 16, AUX, ob.ObserverSettings(n_modes=4))
