# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Assembled model: rigid-body modes, pinned-pinned beam convergence, matrix structure."""

import numpy as np
import pytest
import scipy.linalg

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import assemble
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE

E, NU, RHO = 201.1e9, 0.3, 7850.0


def test_free_shaft_has_six_rigid_body_modes():
    """No bearings, no disk: x, y, two tilts, axial and torsion at 0 Hz; K q_rigid = 0."""
    length, diameter, n_el = 0.6914, 0.015875, 31
    sec = elements.ShaftSection.solid_circle(diameter, E, NU, RHO)
    mats = assemble(sec, n_el, length)
    z = np.linspace(0.0, length, n_el + 1)
    rigid = np.zeros((mats.n_dof, 6))
    for j, local in enumerate((elements.X, elements.Y, elements.AXIAL, elements.TORSION)):
        rigid[local::DOF_PER_NODE, j] = 1.0
    rigid[elements.X::DOF_PER_NODE, 4] = z  # rotation about y: x = z, beta = 1
    rigid[elements.BETA::DOF_PER_NODE, 4] = 1.0
    rigid[elements.Y::DOF_PER_NODE, 5] = -z  # rotation about x: y = -z, alpha = 1
    rigid[elements.ALPHA::DOF_PER_NODE, 5] = 1.0
    k = mats.stiffness
    assert np.abs(k @ rigid).max() < 1e-9 * np.abs(k).max()
    w2 = scipy.linalg.eigh(k, mats.mass, eigvals_only=True)
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    # 6 modes at 0 Hz; the first elastic one is the free-free bending mode,
    # (4.730 / L)^2 sqrt(EI / rho A) / (2 pi) = 171 Hz (Euler-Bernoulli)
    assert np.all(f[:6] < 1e-4 * f[6])
    i, a = sec.second_moment_m4, sec.area_m2
    f_ff = (4.730041 / length) ** 2 * np.sqrt(E * i / (RHO * a)) / (2 * np.pi)
    assert f[6] == pytest.approx(f_ff, rel=0.01)


def pinned_pinned_hz(n_el, n_modes=3, length=1.5, diameter=0.015):
    """Lowest xz-plane frequencies [Hz] of a pinned-pinned shaft, shear off."""
    sec = elements.ShaftSection.solid_circle(diameter, E, NU, RHO, shear_deformation=False)
    mats = assemble(sec, n_el, length)
    n = n_el + 1
    dofs = (DOF_PER_NODE * np.arange(n)[:, None] + np.array([elements.X, elements.BETA])).ravel()
    dofs = dofs[(dofs != elements.X) & (dofs != DOF_PER_NODE * (n - 1) + elements.X)]
    ix = np.ix_(dofs, dofs)
    w2 = scipy.linalg.eigh(mats.stiffness[ix], mats.mass[ix], eigvals_only=True,
                           subset_by_index=[0, n_modes - 1])
    return np.sqrt(w2) / (2 * np.pi), sec


def test_pinned_pinned_converges_to_euler_bernoulli():
    """(n pi / L)^2 sqrt(EI / (rho A)) approached as the mesh is refined (shear off)."""
    # a slender shaft (L / D = 750) so that the element's rotary inertia, which lowers the
    # frequency by (n pi r / L)^2 / 2 with r^2 = I / A (<= 5e-6 here), stays below the
    # discretisation error being measured
    length, diameter = 1.5, 0.002
    errors = []
    for n_el in (2, 4, 8, 16, 32):
        f, sec = pinned_pinned_hz(n_el, length=length, diameter=diameter)
        n = np.arange(1, 4)
        exact = (n * np.pi / length) ** 2 * np.sqrt(
            E * sec.second_moment_m4 / (RHO * sec.area_m2)) / (2 * np.pi)
        errors.append(np.abs(f / exact - 1.0))
    errors = np.array(errors)  # (mesh, mode)
    assert errors[0, 2] > 0.1  # two elements cannot carry the third mode
    # cubic elements: the error falls by about 2^4 per halving of the element length
    assert np.all(errors[1:4] < errors[:3] / 8.0)
    assert np.all(errors[-1] < 2e-6)


def test_pinned_pinned_matches_rayleigh_beam_closed_form():
    """With rotary inertia: w = w_EB / sqrt(1 + (n pi / L)^2 I / A), to 1e-6 on a fine mesh."""
    length = 1.5
    f, sec = pinned_pinned_hz(64, length=length)
    n = np.arange(1, 4)
    k2 = (n * np.pi / length) ** 2
    exact = k2 * np.sqrt(E * sec.second_moment_m4 / (RHO * sec.area_m2)) / np.sqrt(
        1 + k2 * sec.second_moment_m4 / sec.area_m2) / (2 * np.pi)
    np.testing.assert_allclose(f, exact, rtol=1e-6)


def test_global_matrix_structure():
    model = build_model(load_rig())
    assert model.n_dof == 192
    np.testing.assert_array_equal(model.mass, model.mass.T)
    np.testing.assert_allclose(model.stiffness, model.stiffness.T, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(model.gyroscopic, -model.gyroscopic.T)
    np.testing.assert_array_equal(model.damping, model.damping.T)
    assert np.all(np.linalg.eigvalsh(model.mass) > 0)
    # the gyroscopic matrix couples the two bending planes only: nothing within a plane,
    # nothing on the axial and torsional DOFs
    base = DOF_PER_NODE * np.arange(model.n_nodes)[:, None]
    xz = (base + np.array([elements.X, elements.BETA])).ravel()
    yz = (base + np.array([elements.Y, elements.ALPHA])).ravel()
    other = (base + np.array([elements.AXIAL, elements.TORSION])).ravel()
    g = model.gyroscopic
    assert not np.any(g[np.ix_(xz, xz)]) and not np.any(g[np.ix_(yz, yz)])
    assert not np.any(g[other]) and not np.any(g[:, other])
    assert np.abs(g[np.ix_(xz, yz)]).max() > 0


def test_gravity_and_unbalance_loads():
    config = load_rig()
    model = build_model(config)
    diameter = config.shaft.sections[0].outer_diameter_m
    shaft_mass = RHO * np.pi * (diameter / 2) ** 2 * config.shaft.length_m
    total = shaft_mass + model.disks[0].mass_kg
    assert model.gravity_force.sum() == pytest.approx(-total * config.gravity_m_per_s2,
                                                      rel=1e-12)
    w = 2 * np.pi * 27.0
    f = model.unbalance_force(0.3, w)
    assert np.hypot(*f) == pytest.approx(model.disks[0].mass_kg * 1e-3 * w ** 2, rel=1e-12)


def test_selections_follow_the_config():
    config = load_rig()
    model = build_model(config)
    c = model.probe_selection
    for p, pair in enumerate(config.probes):
        assert c[2 * p, model.dof(pair.node, elements.X)] == 1.0
        assert c[2 * p + 1, model.dof(pair.node, elements.Y)] == 1.0
    assert c.sum() == 6
    assert model.amb_selection[model.dof(12, elements.X), 0] == 1.0
    assert model.amb_selection[model.dof(12, elements.Y), 1] == 1.0
