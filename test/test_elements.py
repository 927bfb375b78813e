# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Element matrices against closed forms: symmetry, rigid-body motions, cantilever, disk."""

import numpy as np
import pytest

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.elements import ALPHA
from rotor_crack_monitor.core.model.elements import AXIAL
from rotor_crack_monitor.core.model.elements import BETA
from rotor_crack_monitor.core.model.elements import TORSION
from rotor_crack_monitor.core.model.elements import X
from rotor_crack_monitor.core.model.elements import Y

E, NU, RHO, D = 201.1e9, 0.3, 7850.0, 0.015875


def section(shear=True):
    return elements.ShaftSection.solid_circle(D, E, NU, RHO, shear_deformation=shear)


def rigid_vectors(length):
    """Six rigid-body motions (12,) of a two-node element: node b at z = length."""
    vecs = []
    for local in (X, Y, AXIAL, TORSION):  # translations and the spin rotation
        v = np.zeros(12)
        v[local] = v[6 + local] = 1.0
        vecs.append(v)
    rot_y = np.zeros(12)  # rotation b about y: x = b z, beta = dx/dz = b
    rot_y[[BETA, 6 + BETA]] = 1.0
    rot_y[6 + X] = length
    rot_x = np.zeros(12)  # rotation a about x: y = -a z, alpha = -dy/dz = a
    rot_x[[ALPHA, 6 + ALPHA]] = 1.0
    rot_x[6 + Y] = -length
    return vecs + [rot_y, rot_x]


@pytest.mark.parametrize('shear', [True, False])
def test_element_symmetry_and_rigid_body(shear):
    length = 0.6914 / 31
    el = elements.shaft_element(section(shear), length)
    np.testing.assert_allclose(el.mass, el.mass.T, atol=0)
    np.testing.assert_allclose(el.stiffness, el.stiffness.T, rtol=1e-14, atol=0)
    np.testing.assert_allclose(el.gyroscopic, -el.gyroscopic.T, atol=0)
    assert np.all(np.linalg.eigvalsh(el.mass) > 0)
    scale = np.abs(el.stiffness).max()
    for v in rigid_vectors(length):
        assert np.abs(el.stiffness @ v).max() < 1e-9 * scale
    # exactly 6 zero-energy modes: the stiffness has rank 6
    w = np.linalg.eigvalsh(el.stiffness)
    assert np.sum(np.abs(w) < 1e-9 * scale) == 6


@pytest.mark.parametrize('plane', ['xz', 'yz'])
def test_cantilever_tip_deflection_timoshenko(plane):
    """Clamped node a, tip force P at node b: d = P L^3 / (3 E I) + P L / (kappa G A)."""
    sec = section(True)
    length = 0.05
    k = elements.shaft_element_stiffness(sec, length)
    (w, rot) = (X, BETA) if plane == 'xz' else (Y, ALPHA)
    free = [6 + w, 6 + rot]
    force = np.array([1.0, 0.0])
    q = np.linalg.solve(k[np.ix_(free, free)], force)
    i = sec.second_moment_m4
    kga = sec.shear_coefficient * sec.shear_modulus_pa * sec.area_m2
    expected = length**3 / (3 * E * i) + length / kga
    assert q[0] == pytest.approx(expected, rel=1e-12)
    # tip slope P L^2 / (2 E I), with the sign of this plane's rotation convention
    slope = length**2 / (2 * E * i)
    assert q[1] == pytest.approx(slope if plane == 'xz' else -slope, rel=1e-12)


def test_consistent_mass_carries_the_element_mass():
    """A rigid translation has kinetic mass rho A L; the spin has rho J_p L."""
    sec = section()
    length = 0.03
    el = elements.shaft_element(sec, length)
    trans, _y, _z, spin = rigid_vectors(length)[:4]
    assert trans @ el.mass @ trans == pytest.approx(RHO * sec.area_m2 * length, rel=1e-12)
    assert spin @ el.mass @ spin == pytest.approx(RHO * 2 * sec.second_moment_m4 * length,
                                                  rel=1e-12)


def test_disk_inertia_closed_form():
    """Annulus: m = rho pi (ro^2 - ri^2) h, Ip = m (ro^2 + ri^2) / 2, Id = Ip / 2 + m h^2 / 12."""
    ro, ri, h = 0.0635, D / 2, 0.031
    disk = elements.RigidDisk.annulus(2 * ro, 2 * ri, h, RHO)
    m = RHO * np.pi * (ro**2 - ri**2) * h
    assert disk.mass_kg == pytest.approx(m, rel=1e-12)
    assert disk.polar_inertia_kg_m2 == pytest.approx(m * (ro**2 + ri**2) / 2, rel=1e-12)
    assert disk.diametral_inertia_kg_m2 == pytest.approx(
        m * (ro**2 + ri**2) / 4 + m * h**2 / 12, rel=1e-12)
    mass, gyro = disk.matrices()
    np.testing.assert_array_equal(gyro, -gyro.T)
    assert gyro[ALPHA, BETA] == pytest.approx(disk.polar_inertia_kg_m2)
