# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Crack model: compliance, segment moments, Kc, steering, rotation, mesh convergence."""

import dataclasses

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import crack


@pytest.fixture(scope='module')
def model():
    return build_model(load_rig())


# Papadopoulos c55 column of ROSS ross/faults/data/PAPADOPOULOS.csv (research notes 1.1-1.2)
C55_TABLE = {0.1: 0.02777, 0.2: 0.14461, 0.3: 0.37222, 0.4: 0.72488, 0.5: 1.22153,
             0.6: 1.89220, 0.8: 3.97355, 1.0: 7.79039}


@pytest.mark.parametrize('a_over_r', sorted(C55_TABLE))
def test_c55_closed_form_reproduces_table(a_over_r):
    assert crack.papadopoulos_c55(a_over_r) == pytest.approx(C55_TABLE[a_over_r], rel=1e-4)


def test_mayes_davies_table_of_research_notes():
    # dJ/J0 for a/R = 0.4 (mu = 0.2), nu = 0.3 at l/R = 1, 2, 3 (research notes 1.1)
    for l_over_r, expected in ((1.0, 0.3413), (2.0, 0.2057), (3.0, 0.1473)):
        loss, _ = crack.second_moment_losses(0.2, 1.0, l_over_r, 1.0, 0.3)
        assert loss / (np.pi / 4.0) == pytest.approx(expected, abs=6e-5)


def test_element_has_the_crack_compliance():
    # Euler-Bernoulli cantilever element: the extra end rotation under a moment equals the
    # local crack compliance c55 (1 - nu^2) / (E R^3), whatever the element length.
    e_mod, nu, d = 201.1e9, 0.3, 0.015875
    r = d / 2
    sec = elements.ShaftSection.solid_circle(d, e_mod, nu, 7850.0, shear_deformation=False)
    plane = np.array([elements.X, elements.BETA, 6 + elements.X, 6 + elements.BETA])
    expected = crack.papadopoulos_c55(0.8) * (1 - nu**2) / (e_mod * r**3)
    for length in (0.005, 0.0223, 0.08):
        loss, _ = crack.second_moment_losses(0.4, r, length, e_mod, nu)

        def tip_rotation(i):
            k = elements.shaft_element_stiffness(sec, length, second_moment_xz_m4=i)
            kf = k[np.ix_(plane, plane)][2:, 2:]  # node a clamped
            return np.linalg.solve(kf, [0.0, 1.0])[1]
        extra = tip_rotation(sec.second_moment_m4 - loss) - tip_rotation(sec.second_moment_m4)
        assert extra == pytest.approx(expected, rel=1e-10)


def test_kc_structure(model):
    ck = crack.crack_stiffness(model, 16, 0.4)
    # only the 8 lateral DOFs change, symmetric positive semi-definite of rank 4
    lateral = np.zeros(12, dtype=bool)
    lateral[crack.LATERAL_LOCAL] = True
    assert not np.any(ck.kc12[~lateral]) and not np.any(ck.kc12[:, ~lateral])
    ev = np.linalg.eigvalsh(ck.kc8)
    assert ev.min() > -1e-9 * ev.max()
    assert np.sum(ev > 1e-9 * ev.max()) == 4
    # rigid translation and rigid rotation of the element do not strain the crack
    length = model.element_length_m
    for d in ((1.0, 0.0), (0.0, 1.0)):
        u = np.array([d[0], d[1], 0, 0, d[0], d[1], 0, 0])
        assert np.abs(ck.kc8 @ u).max() < 1e-9 * ev.max()
        # rotation about the axis perpendicular to d: slope s along d, beta = dx/dz, alpha = -dy/dz
        rot = np.array([0, 0, -d[1], d[0], d[0] * length, d[1] * length, -d[1], d[0]])
        assert np.abs(ck.kc8 @ rot).max() < 1e-6 * ev.max()
    assert np.array_equal(model.lateral_dofs[ck.lateral_index], ck.dofs)
    assert np.array_equal(ck.dofs, model.element_dofs(16)[crack.LATERAL_LOCAL])


def _bending_energy(k8, direction, length):
    """Return the energy of a cantilever-like bending mode along unit `direction` (x, y)."""
    dx, dy = direction
    w, s = 1.0, 1.5 / length  # tip deflection and slope of a clamped-free shape
    u = np.array([0, 0, 0, 0, dx * w, dy * w, -dy * s, dx * s])
    return u @ k8 @ u


@pytest.mark.parametrize('phase', [0.0, 0.7])
def test_rotation_weakens_the_depth_direction(model, phase):
    # dJ_par weakens deflection along eta = (-sin psi, cos psi), dJ_perp along xi, at every
    # shaft angle: the energies equal those of the plane elements with the reduced I.
    ck = crack.crack_stiffness(model, 10, 0.3, phase_rad=phase)
    length = model.element_length_m
    sec = model.element_section(10)
    j0 = sec.second_moment_m4
    plane = np.array([elements.X, elements.BETA, 6 + elements.X, 6 + elements.BETA])
    ke = elements.shaft_element_stiffness(sec, length)[np.ix_(plane, plane)]
    u = np.array([0.0, 0.0, 1.0, 1.5 / length])

    def plane_loss(i):
        kr = elements.shaft_element_stiffness(sec, length, second_moment_xz_m4=i)
        return u @ (ke - kr[np.ix_(plane, plane)]) @ u
    loss_eta = plane_loss(j0 - ck.loss_parallel_m4)
    loss_xi = plane_loss(j0 - ck.loss_perpendicular_m4)
    assert loss_eta > 3.0 * loss_xi
    for phi in np.linspace(0.0, 2.0 * np.pi, 7):
        psi = phi - phase
        k8 = ck.rotated(phi)
        eta = (-np.sin(psi), np.cos(psi))
        xi = (np.cos(psi), np.sin(psi))
        assert _bending_energy(k8, eta, length) == pytest.approx(loss_eta, rel=1e-10)
        assert _bending_energy(k8, xi, length) == pytest.approx(loss_xi, rel=1e-10)


def test_breathing_law_and_fourier_series(model):
    ck = crack.crack_stiffness(model, 16, 0.4, phase_rad=0.3)
    assert crack.breathing(0.3, 0.3) == 0.0
    assert crack.breathing(0.3 + np.pi, 0.3) == pytest.approx(1.0)
    assert not np.any(ck.loss(0.3))  # closed crack: exactly the intact element
    c = ck.fourier_coefficients()
    for phi in (0.1, 1.9, 4.4):
        series = sum(c[j + 3] * np.exp(1j * j * phi) for j in range(-3, 4))
        assert np.allclose(series.real, ck.loss(phi), rtol=0, atol=1e-9 * np.abs(ck.kc8).max())
        assert np.abs(series.imag).max() < 1e-9 * np.abs(ck.kc8).max()
    ka, kb, kc = ck.rotation_terms()
    psi = 1.1 - 0.3
    assert np.allclose(ka + np.cos(2 * psi) * kb + np.sin(2 * psi) * kc, ck.rotated(1.1))


def test_invalid_crack_inputs(model):
    with pytest.raises(ValueError, match='not on the shaft'):
        crack.crack_stiffness(model, 32, 0.4)
    with pytest.raises(ValueError, match='not on the shaft'):
        crack.crack_stiffness(model, 0, 0.4)
    with pytest.raises(ValueError, match='depth'):
        crack.crack_stiffness(model, 16, 0.51)
    with pytest.raises(ValueError, match='unknown crack route'):
        crack.crack_stiffness(model, 16, 0.4, route='hinge')
    # the earlier routes are refused by name, with the reason (issue 24)
    for removed in ('mayes_davies', 'segment', 'mayes_davies_face'):
        with pytest.raises(ValueError, match=f"'{removed}' was removed: .*'compliance'"):
            crack.crack_stiffness(model, 16, 0.4, route=removed)


def test_opening_axis_loss_on_the_paper_rig(model):
    # element 16, l = 22.3 mm = 2.8 R, mu = 0.4: dJ_par / J0 = q / (1 + q) with
    # q = (R / l)(1 - nu^2)(pi / 4) c55(0.8), c55(0.8) = 3.97355 (Papadopoulos' table as ROSS
    # stores it, a/R = 0.8); perp by the 3D ratio at a/D 0.4, 0.60287 / 3.4894
    j0 = model.element_section(16).second_moment_m4
    ck = crack.crack_stiffness(model, 16, 0.4)
    material = model.config.materials[model.config.shaft.section_of(16).material]
    r = 0.5 * model.config.shaft.section_of(16).outer_diameter_m
    nu = material.poisson_ratio
    c55 = 3.97355
    q = r / model.element_length(16) * (1 - nu**2) * np.pi / 4 * c55
    assert ck.loss_parallel_m4 / j0 == pytest.approx(q / (1 + q), rel=1e-4)
    q_perp = q * 0.60287 / 3.4894
    assert ck.loss_perpendicular_m4 / j0 == pytest.approx(q_perp / (1 + q_perp), rel=1e-4)


def _jeffcott_harmonics(dk_over_k0, load):
    """Return |X_k|, k = 0..4, of the static (x, y) response of k0 I - loss(psi) over a turn."""
    k0 = 1.0
    ck = crack.CrackStiffness(element=1, depth=0.1, phase_rad=0.0, route='compliance',
                              loss_parallel_m4=0.0, loss_perpendicular_m4=0.0,
                              kc12=np.zeros((12, 12)), kc8=np.zeros((8, 8)),
                              dofs=np.arange(8), lateral_index=np.arange(8))
    kc8 = np.zeros((8, 8))
    kc8[1, 1] = dk_over_k0 * k0  # eta (= y at psi = 0) of node a: one direction weakened
    ck = dataclasses.replace(ck, kc8=kc8)
    n = 256
    resp = np.zeros((n, 2))
    for i, phi in enumerate(2 * np.pi * np.arange(n) / n):
        k = k0 * np.eye(2) - ck.loss(phi)[:2, :2]
        resp[i] = np.linalg.solve(k, load)
    spec = np.abs(np.fft.rfft(resp - np.linalg.solve(k0 * np.eye(2), load), axis=0)) * 2 / n
    return spec[:5]


def test_quasi_static_harmonic_ratios_research_case():
    # Research notes 5.3: load perpendicular to the weak axis of the open crack (their W along
    # -y with the weak axis horizontal; here W along x): 1X:2X:3X = 1/2:1:1/2 in x and y.
    # Their x is this frame's y (the two set-ups differ by a rigid 90 degree turn).
    s = _jeffcott_harmonics(0.01, np.array([1.0, 0.0]))
    assert s[1, 1] / s[2, 1] == pytest.approx(0.501, abs=1e-3)
    assert s[3, 1] / s[2, 1] == pytest.approx(0.501, abs=1e-3)
    for c in (0, 1):
        assert s[1, c] / s[2, c] == pytest.approx(0.5, abs=5e-3)
        assert s[3, c] / s[2, c] == pytest.approx(0.5, abs=5e-3)
        assert s[2, c] == pytest.approx(0.01 / 4, rel=1e-2)  # (dk / 4 k0) W / k0
    s = _jeffcott_harmonics(0.1, np.array([1.0, 0.0]))
    assert s[1, 1] / s[2, 1] == pytest.approx(0.513, abs=1e-3)
    assert s[3, 1] / s[2, 1] == pytest.approx(0.513, abs=1e-3)
    assert s[4, 1] / s[2, 1] == pytest.approx(0.014, abs=1e-3)


def test_quasi_static_harmonic_ratios_gravity_case():
    # Load along the weak axis of the open crack (gravity, this code's convention): first
    # order f(psi) cos(psi) (-sin, cos) gives x 1/2:1:1/2 and y 3/2:1:1/2.
    s = _jeffcott_harmonics(0.001, np.array([0.0, -1.0]))
    assert s[1, 0] / s[2, 0] == pytest.approx(0.5, abs=2e-3)
    assert s[3, 0] / s[2, 0] == pytest.approx(0.5, abs=2e-3)
    assert s[1, 1] / s[2, 1] == pytest.approx(1.5, abs=5e-3)
    assert s[3, 1] / s[2, 1] == pytest.approx(0.5, abs=2e-3)


def _ss_frequency_ratio(l_over_d, mu, n_el):
    """Open-crack / intact first frequency of a pinned-pinned EB shaft, crack mid-span."""
    e_mod, nu, d = 201.1e9, 0.3, 0.02
    length = l_over_d * d / n_el
    sec = elements.ShaftSection.solid_circle(d, e_mod, nu, 7850.0, shear_deformation=False)
    el = elements.shaft_element(sec, length)
    pl = np.array([elements.X, elements.BETA, 6 + elements.X, 6 + elements.BETA])
    loss, _ = crack.second_moment_losses(mu, d / 2, length, e_mod, nu)
    kc = elements.shaft_element_stiffness(sec, length,
                                          second_moment_xz_m4=sec.second_moment_m4 - loss)
    n = 2 * (n_el + 1)
    m, k0, k1 = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        m[s, s] += el.mass[np.ix_(pl, pl)]
        k0[s, s] += el.stiffness[np.ix_(pl, pl)]
        k1[s, s] += (kc if e == n_el // 2 else el.stiffness)[np.ix_(pl, pl)]
    keep = np.array([i for i in range(n) if i not in (0, n - 2)])  # pinned ends
    ix = np.ix_(keep, keep)
    w = [scipy.linalg.eigh(k[ix], m[ix], eigvals_only=True, subset_by_index=[0, 0])[0]
         for k in (k0, k1)]
    return np.sqrt(w[1] / w[0])


def _spring_solution(l_over_d, mu, nu=0.3):
    """Research notes 5.4: EB shaft with a mid-span rotational spring (symmetric mode)."""
    kappa = np.pi / 4 * (1 - nu**2) * crack.papadopoulos_c55(2 * mu) / (2 * l_over_d)
    f = lambda x: (2 * np.cos(x / 2)  # noqa: E731
                   + kappa * x / 2 * (np.cos(x / 2) * np.tanh(x / 2) - np.sin(x / 2)))
    return (scipy.optimize.brentq(f, 1.0, np.pi) / np.pi)**2


@pytest.mark.parametrize('l_over_d, mu, table', [(10, 0.2, 0.97504), (10, 0.4, 0.88219),
                                                 (20, 0.4, 0.93566), (10, 0.5, 0.80071)])
def test_open_crack_frequency_drop_converges_to_spring_model(l_over_d, mu, table):
    exact = _spring_solution(l_over_d, mu)
    assert exact == pytest.approx(table, abs=1e-5)
    # the smeared crack element converges to the spring (not monotonically: it crosses over)
    errors = [abs(_ss_frequency_ratio(l_over_d, mu, n) - exact) for n in (11, 41, 161)]
    assert errors[0] > 10.0 * errors[2]
    assert errors[2] < 1e-4
