# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Modal reduction (paper eqs 35-38) against the full model.

Tolerance of the frequency-response match, and why: the reduced model is a pure modal
truncation (no residual flexibility), so it misses the quasi-static response of the omitted
modes. Below the second critical speed that error is exactly the omitted modes' modal sum
(tested at standstill to 1e-6), and it is small against the resonant response the observers
work with: at the running speed the reduced receptance stays within 1 % of each channel's
resonant peak and its resonances within 0.05 % of the full model's. Pointwise, far from
resonance, the truncation error is large at probes next to a bearing (tens of percent at
y1, y2; see docs/layout_search.md), which is why the tolerance is stated against the peak.
"""

import dataclasses

import numpy as np
import scipy.linalg

from rotor_crack_monitor.core.model.analysis import fig6_comparison
from rotor_crack_monitor.core.model.analysis import frequency_response
from rotor_crack_monitor.core.model.analysis import modal_analysis
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.reduction import reduce_model

SECOND_CRITICAL_HZ = 229.05


def full_lateral_modes(model):
    """All undamped standstill modes of the lateral DOFs: w [rad/s] (n,), shapes (n_dof, n)."""
    lat = model.lateral_dofs
    ix = np.ix_(lat, lat)
    w2, vecs = scipy.linalg.eigh(model.stiffness[ix], model.mass[ix])
    shapes = np.zeros((model.n_dof, len(lat)))
    shapes[lat] = vecs
    return np.sqrt(w2), shapes


def test_reduced_matrices_are_modal():
    model = build_model(load_rig())
    red = reduce_model(model, 6)
    w, _ = full_lateral_modes(model)
    np.testing.assert_allclose(red.mass, np.eye(6), atol=1e-10)
    kr = np.diag((2 * np.pi * red.natural_frequencies_hz) ** 2)
    np.testing.assert_allclose(red.stiffness, kr, rtol=1e-8, atol=1e-8 * kr.max())
    np.testing.assert_allclose(2 * np.pi * red.natural_frequencies_hz, w[:6], rtol=1e-8)


def test_truncation_error_is_the_omitted_modal_sum():
    """Undamped, at rest: H_full - H_reduced = C sum_{j > r} phi_j phi_j' / (w_j^2 - w^2) B."""
    model = build_model(load_rig())
    model = dataclasses.replace(model, damping=np.zeros_like(model.damping))
    red = reduce_model(model, 6)
    w, phi = full_lateral_modes(model)
    b, c = model.amb_selection, model.probe_selection
    freqs = np.array([1.0, 20.0, 60.0, 150.0, 200.0])
    diff = (frequency_response(model, freqs, b, c) - frequency_response(red, freqs, b, c))
    om = 2 * np.pi * freqs
    cp, pb = c @ phi[:, 6:], phi[:, 6:].T @ b
    predicted = np.einsum('pj,jm,fj->fpm', cp, pb, 1.0 / (w[None, 6:] ** 2 - om[:, None] ** 2))
    np.testing.assert_allclose(diff, predicted, rtol=1e-6, atol=1e-6 * np.abs(predicted).max())


def test_reduced_frf_matches_full_below_second_critical():
    """At the running speed: resonances within 0.05 %, receptance within 1 % of the peak."""
    model = build_model(load_rig())
    red = reduce_model(model, 6)
    speed = 2 * np.pi * model.config.speed_hz
    full_modes = modal_analysis(model, speed, 4).natural_frequencies_hz
    n = red.n_modes
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-red.stiffness, -red.damping_at(speed)]])  # Mr = I
    s = scipy.linalg.eigvals(a)
    red_modes = np.sort(s.imag[s.imag > 0])[:4] / (2 * np.pi)
    assert np.all(full_modes < SECOND_CRITICAL_HZ)
    np.testing.assert_allclose(red_modes, full_modes, rtol=5e-4)
    # resolve every lightly damped peak of both models (half-power width ~ 2 zeta f)
    peaks = np.concatenate([full_modes, red_modes])
    freqs = np.unique(np.concatenate(
        [np.linspace(0.5, SECOND_CRITICAL_HZ, 1500)]
        + [p + np.linspace(-0.2, 0.2, 81) for p in peaks]))
    comp = fig6_comparison(model, red, freqs, speed)
    peak = np.abs(comp.full).max(axis=0)  # (6, 2)
    err = np.abs(comp.reduced - comp.full).max(axis=0)
    assert np.all(err <= 0.01 * peak)
