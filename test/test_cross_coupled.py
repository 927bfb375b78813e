# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Non-symmetric models against closed forms: the Jeffcott rotor with cross-coupled bearings.

A disk of mass m at mid-span of a rigid, massless shaft on two bearings, each with direct
stiffness k, damping c and cross-coupling kxy = q, kyx = -q (a fluid film's destabilising
tangential stiffness). With z = x + i y the translation obeys

    m z'' + 2 c z' + 2 (k - i q) z = 0,   and its conjugate for the backward root,

so s solves m s^2 + 2 c s + 2 (k -/+ i q) = 0, and the forward whirl loses stability at
q = c w_n, w_n = sqrt(2 k / m), whirling at w_n (e.g. Childs, Turbomachinery Rotordynamics,
ch. 3). The FE model here is a real shaft made nearly rigid and massless (E 1e15 Pa, rho 1
kg/m^3), which is the Jeffcott rotor to ~1e-5 (shaft flexibility 1e-5 of the bearings').
"""

import numpy as np
import pytest

from rotor_crack_monitor.core.model import analysis
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import rig_from_dict
from rotor_crack_monitor.core.model.reduction import reduce_model

MASS_KG, K_N_PER_M, C_N_S_PER_M = 10.0, 1.0e5, 20.0
W_N = np.sqrt(2 * K_N_PER_M / MASS_KG)     # 141.4 rad/s


def jeffcott(kxy_n_per_m: float, kyx_n_per_m: float):
    """Build the FE Jeffcott rotor with cross-coupled bearings at both ends (nodes 1 and 3)."""
    bearing = {'kxx_n_per_m': [K_N_PER_M], 'kyy_n_per_m': [K_N_PER_M],
               'kxy_n_per_m': [kxy_n_per_m], 'kyx_n_per_m': [kyx_n_per_m],
               'cxx_n_s_per_m': [C_N_S_PER_M], 'cyy_n_s_per_m': [C_N_S_PER_M]}
    return build_model(rig_from_dict({
        'materials': {'rigid': {'youngs_modulus_pa': 1e13, 'poisson_ratio': 0.3,
                                'density_kg_per_m3': 0.01}},
        'shaft': {'sections': [{'length_m': 0.2, 'outer_diameter_m': 0.05,
                                'material': 'rigid', 'n_elements': 2}]},
        # Id small: the tilting modes sit at 2.8 w_n, apart from the translation
        'disks': [{'node': 2, 'mass_kg': MASS_KG, 'polar_inertia_kg_m2': 0.01,
                   'diametral_inertia_kg_m2': 0.0064}],
        'bearings': [dict(bearing, node=1), dict(bearing, node=3)],
        'probes': [{'name': f'p{n}', 'node': n} for n in (1, 2, 3)],
        'speed_hz': 0.0, 'gravity_m_per_s2': 0.0}))


def closed_form_roots(q: float) -> np.ndarray:
    """Return the translational eigenvalues, Im > 0 [rad/s]: forward (k - i q), backward."""
    out = []
    for sign in (-1.0, 1.0):
        roots = np.roots([MASS_KG, 2 * C_N_S_PER_M, 2 * (K_N_PER_M + sign * 1j * q)])
        out.append(roots[np.argmax(roots.imag)])
    return np.array(out)


@pytest.mark.parametrize('q_over_threshold', [0.0, 0.5, 2.0])
def test_eigenvalues_equal_the_closed_form(q_over_threshold):
    q = q_over_threshold * C_N_S_PER_M * W_N
    model = jeffcott(q, -q)
    modes = analysis.modal_analysis(model, 0.0, n_modes=4, method='dense')
    assert_same_roots(modes.eigenvalues[:2], closed_form_roots(q), rtol=1e-4)


def test_the_forward_whirl_loses_stability_at_q_equal_c_wn():
    threshold = C_N_S_PER_M * W_N
    below = analysis.modal_analysis(jeffcott(0.95 * threshold, -0.95 * threshold), 0.0, 4)
    above = analysis.modal_analysis(jeffcott(1.05 * threshold, -1.05 * threshold), 0.0, 4)
    assert np.all(below.damping_ratios > 0)
    unstable = np.flatnonzero(above.damping_ratios < 0)
    assert unstable.size == 1 and above.forward[unstable[0]]
    # at the threshold the whirl is at w_n
    at = analysis.modal_analysis(jeffcott(threshold, -threshold), 0.0, 4)
    i = np.argmin(np.abs(at.damping_ratios))
    assert abs(at.damping_ratios[i]) < 1e-4
    assert 2 * np.pi * at.natural_frequencies_hz[i] == pytest.approx(W_N, rel=1e-4)


def assert_same_roots(actual, desired, rtol):
    """Each desired eigenvalue has its own actual one within rtol (order-free)."""
    actual = list(np.asarray(actual))
    for d in np.asarray(desired):
        i = int(np.argmin([abs(a - d) for a in actual]))
        assert abs(actual[i] - d) <= rtol * abs(d), (actual[i], d)
        actual.pop(i)


def _reduced_eigenvalues(reduced) -> np.ndarray:
    n = reduced.n_modes
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(reduced.mass, reduced.stiffness),
                   -np.linalg.solve(reduced.mass, reduced.damping)]])
    s = np.linalg.eigvals(a)
    s = s[s.imag > 0]
    return s[np.argsort(s.imag)]


@pytest.mark.parametrize('kxy, kyx', [(3000.0, -3000.0),    # skew: the planes stay uncoupled
                                      (3000.0, 3000.0),     # symmetric coupling: 'xy' modes
                                      (5000.0, 1000.0)])    # general
def test_the_reduction_keeps_the_non_symmetric_terms(kxy, kyx):
    model = jeffcott(kxy, kyx)
    reduced = reduce_model(model, n_modes=4)
    full = analysis.modal_analysis(model, 0.0, n_modes=4, method='dense').eigenvalues
    ours = _reduced_eigenvalues(reduced)
    # the translational pair: the basis spans both planes' first modes
    assert_same_roots(ours[:2], full[:2], rtol=1e-5)
    closed = [r[np.argmax(r.imag)] for r in (
        np.roots([MASS_KG, 2 * C_N_S_PER_M, 2 * K_N_PER_M + lam])
        for lam in np.linalg.eigvals(2 * np.array([[0.0, kxy], [kyx, 0.0]])))]
    assert_same_roots(full[:2], closed, rtol=1e-4)
    assert (set(reduced.planes) == {'xy'}) == (kxy + kyx != 0.0)
