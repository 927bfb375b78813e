# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Modes, whirl, critical speeds and responses against published and closed-form numbers."""

import json

import numpy as np
import pytest
import scipy.linalg

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.analysis import campbell
from rotor_crack_monitor.core.model.analysis import critical_speeds
from rotor_crack_monitor.core.model.analysis import frequency_response
from rotor_crack_monitor.core.model.analysis import modal_analysis
from rotor_crack_monitor.core.model.assembly import assemble
from rotor_crack_monitor.core.model.assembly import BearingSupport
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE
from rotor_crack_monitor.core.model.layout import synchronous_critical_speeds_hz

RPM = 2 * np.pi / 60


def friswell_591():
    """Friswell et al., Dynamics of Rotating Machines, Example 5.9.1 (6 Timoshenko elements)."""
    e, g, rho = 211e9, 81.2e9, 7810.0
    sec = elements.ShaftSection.solid_circle(0.05, e, e / (2 * g) - 1.0, rho)
    disk_1 = elements.RigidDisk.annulus(0.28, 0.05, 0.07, rho)
    disk_2 = elements.RigidDisk.annulus(0.35, 0.05, 0.07, rho)
    return assemble(sec, 6, 1.5, disks=[(3, disk_1), (5, disk_2)],
                    bearings=[BearingSupport(1, 1e6), BearingSupport(7, 1e6)])


@pytest.mark.parametrize('rpm, published_rad_s', [
    (2000, [86.041, 87.242, 263.282, 284.801, 657.499]),
    (4000, [85.389, 87.796, 251.785, 294.713, 600.179, 827.075]),
])
def test_friswell_example_591(rpm, published_rad_s):
    """Lateral natural frequencies within 0.5 % (research/literature.md section 2.3)."""
    res = modal_analysis(friswell_591(), rpm * RPM, n_modes=len(published_rad_s))
    np.testing.assert_allclose(res.eigenvalues.imag, published_rad_s, rtol=5e-3)
    # the pairs split into backward (lower) and forward (higher) whirl
    assert res.whirl[:4] == ('backward', 'forward', 'backward', 'forward')


def test_friswell_example_591_torsion():
    """The speed-independent 650.408 rad/s of the published list is the first torsion mode."""
    mats = friswell_591()
    dofs = np.arange(elements.TORSION, mats.n_dof, DOF_PER_NODE)
    ix = np.ix_(dofs, dofs)
    w2 = scipy.linalg.eigh(mats.stiffness[ix], mats.mass[ix], eigvals_only=True)
    assert np.sqrt(w2[1]) == pytest.approx(650.408, rel=5e-3)


def overhung_rotor():
    """Shaft on two bearings with a large disk overhung at the free end."""
    sec = elements.ShaftSection.solid_circle(0.02, 2.1e11, 0.3, 7800.0)
    disk = elements.RigidDisk.annulus(0.3, 0.02, 0.03, 7800.0)
    return assemble(sec, 10, 0.5, disks=[(11, disk)],
                    bearings=[BearingSupport(1, 1e8, 10.0), BearingSupport(7, 1e8, 10.0)])


def test_forward_whirl_rises_with_speed_on_an_overhung_disk():
    """Gyroscopic stiffening: the forward branch of an overhung disk rises, backward falls."""
    mats = overhung_rotor()
    at_rest = modal_analysis(mats, 0.0, 2).natural_frequencies_hz
    spun = modal_analysis(mats, 2 * np.pi * 100.0, 2)
    assert at_rest[1] == pytest.approx(at_rest[0], rel=1e-6)  # isotropic: a pair at rest
    fwd, bwd = spun.frequencies_hz('forward')[0], spun.frequencies_hz('backward')[0]
    assert fwd > 1.05 * at_rest[0]
    assert bwd < 0.95 * at_rest[0]
    # isotropic rotor: circular orbits, forward sense +1 and backward -1
    np.testing.assert_allclose(np.sort(spun.orbit_sense), [-1.0, 1.0], atol=1e-6)
    # circular forward orbit: y lags x by a quarter period at every node
    shape = spun.mode_shapes[:, spun.forward][:, 0]
    x, y = shape[elements.X::DOF_PER_NODE], shape[elements.Y::DOF_PER_NODE]
    np.testing.assert_allclose(y, -1j * x, atol=1e-8)


def test_arpack_and_dense_solvers_agree():
    model = build_model(load_rig())
    w = 2 * np.pi * 27.0
    a = modal_analysis(model, w, 8, method='arpack')
    d = modal_analysis(model, w, 8, method='dense')
    np.testing.assert_allclose(a.eigenvalues, d.eigenvalues, rtol=1e-8)
    np.testing.assert_array_equal(a.forward, d.forward)


def jeffcott(shear=False):
    """Disk at mid-span of a nearly massless shaft on undamped bearings, and its k, m."""
    length, kb = 0.6, 2e6
    sec = elements.ShaftSection.solid_circle(0.012, 2e11, 0.3, 1e-3, shear_deformation=shear)
    disk = elements.RigidDisk.annulus(0.2, 0.012, 0.02, 7800.0)
    mats = assemble(sec, 4, length, disks=[(3, disk)],
                    bearings=[BearingSupport(1, kb), BearingSupport(5, kb)])
    ei = sec.youngs_modulus_pa * sec.second_moment_m4
    k = 1.0 / (length ** 3 / (48 * ei) + 1.0 / (2 * kb))
    return mats, k, disk.mass_kg


def test_critical_speed_of_a_jeffcott_rotor():
    """sqrt(k / m) with k = (L^3 / 48 EI + 1 / 2 kb)^-1; the disk does not tilt at mid-span."""
    mats, k, m = jeffcott()
    crit = critical_speeds(mats, n_forward=1, n_backward=1)
    exact = np.sqrt(k / m) / (2 * np.pi)
    assert crit.forward_hz[0] == pytest.approx(exact, rel=1e-5)
    assert crit.backward_hz[0] == pytest.approx(exact, rel=1e-5)


def test_jeffcott_receptance_and_unbalance_closed_form():
    """H = 1 / (k - m w^2) at the disk; the synchronous response of an unbalance m e."""
    mats, k, m = jeffcott()
    node = 3
    b = np.zeros((mats.n_dof, 2))
    b[DOF_PER_NODE * (node - 1) + elements.X, 0] = 1.0
    b[DOF_PER_NODE * (node - 1) + elements.Y, 1] = 1.0
    freqs = np.array([5.0, 20.0, 60.0])
    h = frequency_response(mats, freqs, b, b.T, speed_rad_s=2 * np.pi * 10.0)
    w = 2 * np.pi * freqs
    np.testing.assert_allclose(h[:, 0, 0].real, 1.0 / (k - m * w ** 2), rtol=1e-5)
    assert np.abs(h[:, 0, 1]).max() < 1e-6 * np.abs(h[:, 0, 0]).min()  # planes decoupled


def test_rig_first_two_forward_critical_speeds_match_the_paper():
    """Issue 2 acceptance: within 1 % of 37.05 Hz and 229.05 Hz (docs/layout_search.md)."""
    crit = critical_speeds(build_model(load_rig()), n_forward=2, n_backward=0)
    np.testing.assert_allclose(crit.forward_hz, [37.05, 229.05], rtol=0.01)


def test_root_found_criticals_match_the_synchronous_eigenproblem():
    """Brent on the damped Campbell branches vs the undamped 1X eigenproblem (other method)."""
    model = build_model(load_rig())
    crit = critical_speeds(model, n_forward=3, n_backward=3)
    np.testing.assert_allclose(crit.forward_hz,
                               synchronous_critical_speeds_hz(model, 3, 'forward'), rtol=1e-4)
    np.testing.assert_allclose(crit.backward_hz,
                               synchronous_critical_speeds_hz(model, 3, 'backward'), rtol=1e-4)


def test_campbell_branches():
    model = build_model(load_rig())
    res = campbell(model, np.linspace(0.0, 300.0, 7), n_modes=6)
    fwd, bwd = res.branches('forward'), res.branches('backward')
    assert fwd.shape[1] >= 2 and bwd.shape[1] >= 2
    assert np.all(np.diff(fwd[:, 1]) > 0)  # the second forward branch rises
    assert np.all(np.diff(bwd[:, 1]) < 0)  # its backward partner falls
    np.testing.assert_allclose(fwd[0, :2], bwd[0, :2], rtol=1e-6)  # pairs at standstill


def test_campbell_command_json_and_plots(tmp_path, capsys):
    rc = cli.main(['campbell', '--json', '--out', str(tmp_path), '--speeds-hz', '0', '300',
                   '7'])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out['forward_critical_speeds_hz'], [37.05, 229.05], rtol=0.01)
    assert out['running_speed_hz'] == 27.0
    for name in ('campbell.png', 'fig6_frf.png'):
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_campbell_command_bad_config_exits_2(tmp_path, capsys):
    bad = tmp_path / 'rig.yaml'
    bad.write_text('rig: {material: 3}\n')
    assert cli.main(['campbell', '--config', str(bad), '--no-plots']) == 2
    assert 'material' in capsys.readouterr().err
    assert cli.main(['campbell', '--config', str(tmp_path / 'none.yaml')]) == 2
    assert cli.main(['campbell', '--speeds-hz', '10', '5', '3', '--no-plots']) == 2


def test_unbalance_response_is_a_forward_circular_orbit_and_quasi_static_when_slow():
    """Isotropic rig: Y = -i X at each probe; at 2 Hz, m e W^2 times the static flexibility."""
    from rotor_crack_monitor.core.model.analysis import unbalance_response

    model = build_model(load_rig())
    c = model.probe_selection
    resp = unbalance_response(model, model, [2.0, 27.0], c)
    np.testing.assert_allclose(resp[:, 1::2], -1j * resp[:, 0::2], rtol=1e-9)
    lat = model.lateral_dofs
    static = c[:, lat] @ np.linalg.solve(model.stiffness[np.ix_(lat, lat)],
                                         model.disk_selection[lat, 0])
    w = 2 * np.pi * 2.0
    np.testing.assert_allclose(resp[0, 0::2].real,
                               model.unbalance_mass_eccentricity_kg_m * w ** 2 * static[0::2],
                               rtol=0.01)
