# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Industry baseline: probe 1X vector change and 2X amplitude against a healthy reference."""

import numpy as np
import pytest

from rotor_crack_monitor.core.monitor.probe_baseline import BaselineSettings
from rotor_crack_monitor.core.monitor.probe_baseline import coefficient_variance
from rotor_crack_monitor.core.monitor.probe_baseline import probe_coefficients
from rotor_crack_monitor.core.monitor.probe_baseline import ProbeBaseline

N = 2000
FS = 1000.0
OMEGA = 2 * np.pi * 27.0
PROBE_NODES = (9, 12, 31)
POSITIONS = np.linspace(0.0, 0.6914, 32)


def signals(y1, y2=None, noise=0.0, seed=0):
    """Return the probe records (N, 6) with 1X and 2X phasors (6,), phi = Omega t."""
    t = np.arange(N) / FS
    phi = OMEGA * t
    y = np.real(np.asarray(y1)[None, :] * np.exp(1j * phi)[:, None])
    if y2 is not None:
        y = y + np.real(np.asarray(y2)[None, :] * np.exp(2j * phi)[:, None])
    y = y + np.random.default_rng(seed).normal(0.0, noise, y.shape)
    return y, phi


def test_fit_recovers_the_harmonics():
    """The Hann-weighted fit returns the 1X and 2X phasors of a clean signal."""
    y1 = 1e-4 * np.exp(1j * np.linspace(0, 2, 6))
    y2 = 1e-6 * np.exp(-1j * np.linspace(0, 1, 6))
    y, phi = signals(y1, y2)
    coef = probe_coefficients(y, phi)
    np.testing.assert_allclose(coef[:, 0], y1, rtol=1e-9)
    np.testing.assert_allclose(coef[:, 1], y2, rtol=1e-6, atol=1e-15)


def test_coefficient_variance_is_three_sigma2_over_n_and_matches_monte_carlo():
    """Hann: 2 sum w^2 / (sum w)^2 = 3 / N; the fitted Re Y of pure noise has that variance."""
    sigma = 1e-6
    assert coefficient_variance(N, sigma) == pytest.approx(3 * sigma ** 2 / N, rel=1e-9)
    re = [probe_coefficients(*signals(np.zeros(6), noise=sigma, seed=s))[:, 1].real
          for s in range(150)]
    var = np.var(np.concatenate(re))
    assert var == pytest.approx(coefficient_variance(N, sigma), rel=0.15)


def test_statistics_measure_the_change_against_the_reference():
    """t1x = |dY1|^2 / s^2 and t2x = |Y2|^2 / s^2 without noise; reference absorbs the 1X."""
    sigma = 1e-6
    ref = 1e-4 * np.ones(6)
    b = ProbeBaseline(PROBE_NODES, 31, POSITIONS, BaselineSettings(probe_noise_m=sigma), N)
    b.calibrate(probe_coefficients(*signals(ref)))
    d1 = np.array([1e-7, 0, 0, 2e-7j, 0, 0])
    y2 = np.array([0, 0, 0, 0, 3e-7, 3e-7j])
    st = b.statistics(probe_coefficients(*signals(ref + d1, y2)))
    s2 = coefficient_variance(N, sigma)
    assert st['t1x'] == pytest.approx(np.sum(np.abs(d1) ** 2) / s2, rel=1e-6)
    assert st['t2x'] == pytest.approx(np.sum(np.abs(y2) ** 2) / s2, rel=1e-6)
    assert st['total'] == pytest.approx(st['t1x'] + st['t2x'])
    assert b.statistics(probe_coefficients(*signals(ref)))['total'] < 1e-12


def test_healthy_total_is_chi_square_24():
    """On the healthy machine with noise, the total statistic averages its 24 dof."""
    sigma = 1e-6
    ref = 1e-4 * np.ones(6)
    b = ProbeBaseline(PROBE_NODES, 31, POSITIONS, BaselineSettings(probe_noise_m=sigma), N)
    b.calibrate(probe_coefficients(*signals(ref)))
    tot = [b.statistics(probe_coefficients(*signals(ref, noise=sigma, seed=s)))['total']
           for s in range(100)]
    assert np.mean(tot) == pytest.approx(24.0, abs=3 * np.sqrt(48 / 100) + 1.0)
    assert not b.detect(probe_coefficients(*signals(ref, noise=sigma, seed=7)))[0]


@pytest.mark.parametrize('pair, element', [(0, 9), (1, 12), (2, 31)])
def test_locates_at_the_probe_with_the_largest_2x(pair, element):
    """The located element is the probe pair's node (last node -> last element)."""
    y2 = np.full(6, 1e-8, dtype=complex)
    y2[2 * pair:2 * pair + 2] = 5e-6
    b = ProbeBaseline(PROBE_NODES, 31, POSITIONS, BaselineSettings(probe_noise_m=1e-6), N)
    b.calibrate(probe_coefficients(*signals(np.ones(6) * 1e-4)))
    coef = probe_coefficients(*signals(np.ones(6) * 1e-4, y2))
    detected, _t = b.detect(coef)
    loc = b.locate(coef, detected)
    assert detected and loc.element == element and loc.ambiguous == ()
    assert loc.scores.sum() == pytest.approx(1.0) and loc.confidence > 0.99
    assert loc.position_m == pytest.approx(0.5 * (POSITIONS[element - 1] + POSITIONS[element]))


def test_equal_2x_at_two_probes_is_ambiguous_and_undetected_is_none():
    """Equal 2X at the end probes: ambiguous, confidence 1/2; not detected: no element."""
    y2 = np.array([2e-6, 2e-6, 0, 0, 2e-6, 2e-6])
    b = ProbeBaseline(PROBE_NODES, 31, POSITIONS, BaselineSettings(probe_noise_m=1e-6), N)
    coef = probe_coefficients(*signals(np.zeros(6), y2))
    loc = b.locate(coef, True)
    assert loc.confidence == pytest.approx(0.5, abs=1e-6) and len(loc.ambiguous) == 1
    none = b.locate(coef, False)
    assert none.element is None and np.isnan(none.position_m)
