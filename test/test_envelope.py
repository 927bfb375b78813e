# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Envelope baselines and the coupling nuisance on synthetic windows.

core.monitor.change, items 6-7, against independent numbers:

- the reference as a polynomial in the speed recovers the coefficients put in, within the
  regression's standard errors (closed form sigma^2 (X'X)^-1);
- the largest leverage over the envelope is the closed form 1/n + (x - mean x)^2 / Sxx of a
  straight line at the envelope's widened edge;
- the 1X threshold with the envelope's estimation error is the Hotelling prediction quantile
  (1 + h) nu p / (nu - p + 1) F(p, nu - p + 1), nu = n - 2 for a line (closed form);
- learned over +-1 % of speed with a slope, fresh windows at the envelope's edges exceed the
  thresholds at the configured rate; against a one-speed baseline of the same machine (its
  statistic, the envelope gate aside) they exceed far more often;
- the coupling nuisance: the statistics are invariant to any 2X force at the coupling
  (exactly), the estimate returns that force, and the hotelling threshold with an exact
  covariance is the chi-square quantile with 4P x 3 - 4 = 32 degrees of freedom;
- windows outside the learned speeds are named by `envelope_reason`; an envelope asked of
  one speed is refused with the speeds in the message.
"""

import dataclasses

import numpy as np
import pytest
import scipy.stats

from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor.baseline import real_form

OMEGA = 2 * np.pi * 27.0
P = 12          # [Re y; Im y] of one harmonic on the paper rig's six probes [-]
SIGMA = 3e-8    # window noise per real coordinate [m]


@pytest.fixture(scope='module')
def setup(paper_monitor):
    rig, mon, _model, _offline, matched = paper_monitor
    return rig, mon, matched


def _settings(mon, **kw):
    return dataclasses.replace(mon.change, monte_carlo_draws=kw.pop('draws', 5000), **kw)


def _learn(y, speeds, setup, settings, alpha=1e-3):
    rig, mon, matched = setup
    rig_fp, mon_fp = baselines.fingerprint(rig, dataclasses.replace(mon, change=settings))
    return change.learn_baseline(
        y, window_s=2.0, hop_s=2.0, speed_rad_s=OMEGA, matched=matched,
        detector_harmonics=(2, 3, 4), false_alarm_rate=alpha, rig=rig_fp, monitor=mon_fp,
        settings=settings, speeds_rad_s=speeds)


def _complex(rng, shape, scale):
    return scale * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape))


def _windows(rng, speeds, coef):
    """Windows y (n, 4, 6) = sum_j coef[j] x^j + white noise SIGMA per real coordinate."""
    x = (speeds - OMEGA) / OMEGA
    y = sum(c * x[:, None, None] ** j for j, c in enumerate(coef))
    return y + _complex(rng, (speeds.size, 4, 6), SIGMA)


def test_polynomial_reference_recovers_the_coefficients(setup):
    """Order 2 over +-2 %: a, b, c within 5 standard errors of the closed form."""
    rng = np.random.default_rng(11)
    speeds = OMEGA * (1.0 + rng.uniform(-0.02, 0.02, 400))
    coef = [_complex(rng, (4, 6), 1e-6), _complex(rng, (4, 6), 2e-5),
            _complex(rng, (4, 6), 5e-4)]
    base = _learn(_windows(rng, speeds, coef), speeds, setup,
                  _settings(setup[1], reference_speed_order=2))
    x = (speeds - OMEGA) / OMEGA
    se = SIGMA * np.sqrt(np.diag(np.linalg.inv(np.vander(x, 3, increasing=True).T
                                               @ np.vander(x, 3, increasing=True))))
    got = [base.reference, *base.speed_terms]
    for j in range(3):
        err = real_form(got[j] - coef[j])
        assert np.max(np.abs(err)) < 5 * se[j], (j, np.max(np.abs(err)) / se[j])
    lo, hi = base.speed_range_rad_s
    assert (lo, hi) == (speeds.min(), speeds.max())
    # the reference at a speed is the polynomial there
    v = OMEGA * 1.013
    want = sum(c * 0.013 ** j for j, c in enumerate(got))
    np.testing.assert_allclose(base.reference_at(v), want, rtol=1e-12)


def test_leverage_and_1x_threshold_are_the_closed_forms(setup):
    """Straight line: h at the widened edge; t1x = (1 + h) nu p/(nu-p+1) F(p, nu-p+1)."""
    rng = np.random.default_rng(5)
    n, alpha, margin = 150, 1e-2, 0.002
    settings = _settings(setup[1], reference_speed_order=1, envelope_margin=margin,
                         draws=200000, seed=3)
    x = rng.uniform(-0.01, 0.01, n)
    fit = change.envelope_fit(np.zeros((n, 4, 6), complex), OMEGA * (1 + x), OMEGA, settings)
    edge = max(x.max() + margin - x.mean(), x.mean() - (x.min() - margin))
    h = 1.0 / n + edge ** 2 / np.sum((x - x.mean()) ** 2)
    assert fit.max_leverage == pytest.approx(h, rel=1e-9)
    nu = n - 2
    eye = np.stack([np.eye(P)] * 4)
    thr = change.null_thresholds(n, alpha, setup[2], (2, 3, 4), eye, settings, ('t1x',),
                                 covariance_dof=nu, reference_windows=1.0 / h)
    closed = (1 + h) * nu * P / (nu - P + 1) * scipy.stats.f.isf(alpha, P, nu - P + 1)
    assert thr['t1x'] == pytest.approx(closed, rel=0.02)


def test_edge_windows_exceed_at_the_configured_rate(setup):
    """+-1 % of speed, a slope of 10 sigma per %: rate alpha at both edges; one speed not."""
    rng = np.random.default_rng(7)
    alpha, n_cal, n_test, reps = 2e-2, 130, 200, 6
    coef = [_complex(rng, (4, 6), 1e-6), _complex(rng, (4, 6), 1e3 * SIGMA)]
    settings = _settings(setup[1], reference_speed_order=1)
    hits = {'glr': 0, 'hotelling': 0}
    hits_one_speed = 0
    for _ in range(reps):
        speeds = OMEGA * (1.0 + rng.uniform(-0.01, 0.01, n_cal))
        y = _windows(rng, speeds, coef)
        base = _learn(y, speeds, setup, settings, alpha)
        lo, hi = base.speed_range_rad_s
        pad = settings.envelope_margin * OMEGA
        edges = np.where(rng.random(n_test) < 0.5, lo - pad, hi + pad)
        assert not any(base.envelope_reason(v, settings.envelope_margin) for v in edges)
        cm = change.ChangeMonitor(base, setup[2], (2, 3, 4), settings)
        centre = np.full(n_cal, OMEGA)   # a one-speed baseline of the same machine
        one = _learn(_windows(rng, centre, coef), centre, setup, _settings(setup[1]), alpha)
        cm_one = change.ChangeMonitor(one, setup[2], (2, 3, 4), _settings(setup[1]))
        for w, v in zip(_windows(rng, edges, coef), edges):
            st = cm.statistics(w, v)
            for name in hits:
                hits[name] += st[name] > base.thresholds[name]
            hits_one_speed += cm_one.statistics(w, v)['glr'] > one.thresholds['glr']
    total = reps * n_test
    lo_k, hi_k = scipy.stats.binom.interval(0.999, total, alpha)
    for name, k in hits.items():
        # calibrations are a random effect: allow a factor 1.5 around the binomial interval
        assert lo_k / 1.5 <= k <= hi_k * 1.5, (name, k / total)
    assert hits_one_speed > 5 * hi_k, hits_one_speed / total


def test_coupling_force_is_a_nuisance(setup):
    """Any 2X force at the coupling: statistics unchanged, the force estimated; chi2(32)."""
    rng = np.random.default_rng(3)
    mon, matched = setup[1], setup[2]
    settings = _settings(mon, nuisances=('coupling',))
    speeds = np.full(130, OMEGA)
    base = _learn(_windows(rng, speeds, [_complex(rng, (4, 6), 1e-6)]), speeds, setup,
                  settings)
    cm = change.ChangeMonitor(base, matched, (2, 3, 4), settings)
    plain = change.ChangeMonitor(base, matched, (2, 3, 4), _settings(mon))
    y = _windows(rng, speeds[:1], [base.reference])[0]
    force = np.array([0.3 - 0.1j, 0.2j])                                    # [N]
    h = change.coupling_response(matched, settings.coupling_node, (2,))[0]   # (6, 2)
    moved = y.copy()
    moved[1] += h @ force
    a, b = cm.statistics(y), cm.statistics(moved)
    for name in ('glr', 'hotelling'):
        assert b[name] == pytest.approx(a[name], rel=1e-9, abs=1e-9)
    # without the nuisance the same force is a change far beyond the threshold
    assert plain.statistics(moved)['hotelling'] > 5 * base.thresholds['hotelling']
    np.testing.assert_allclose(b['coupling_force_n'] - a['coupling_force_n'], force,
                               rtol=1e-6, atol=1e-9)
    assert change.coupling_changes(b['coupling_force_n'], b['coupling_wald'])[0] \
        .startswith('2X at the coupling 0.3')
    assert change.coupling_changes(a['coupling_force_n'], 0.0) == []
    eye = np.stack([np.eye(P)] * 4)
    exact = dataclasses.replace(settings, monte_carlo_draws=200000)
    thr = change.null_thresholds(1000000, 1e-2, matched, (2, 3, 4), eye, exact,
                                 ('hotelling',), reference=base.reference)
    assert thr['hotelling'] == pytest.approx(scipy.stats.chi2.isf(1e-2, 3 * P - 4), rel=0.02)


def test_one_speed_envelope_is_refused_and_outside_is_named(setup):
    """Order 1 on windows at one speed: refused with the speeds; outside: the reason."""
    rng = np.random.default_rng(2)
    speeds = np.full(130, OMEGA)
    y = _windows(rng, speeds, [_complex(rng, (4, 6), 1e-6)])
    with pytest.raises(baselines.BaselineError, match='span 27.0000-27.0000 Hz'):
        _learn(y, speeds, setup, _settings(setup[1], reference_speed_order=1))
    base = _learn(y, speeds, setup, _settings(setup[1]))
    assert base.envelope_reason(OMEGA * 1.0009, 0.001) == ''
    reason = base.envelope_reason(OMEGA * 1.0011, 0.001)
    assert reason == "outside the baseline's envelope (27.030 Hz, learned 27.000-27.000 Hz)"
    # a file keeps the envelope; one written before it was stored has none (not checked)
    again = baselines.LearnedBaseline.from_dict(base.to_dict())
    assert again.speed_range_rad_s == base.speed_range_rad_s
    old = base.to_dict()
    del old['speed_range_rad_s'], old['speed_terms']
    assert baselines.LearnedBaseline.from_dict(old).envelope_reason(2 * OMEGA, 0.001) == ''


def test_a_1x_change_is_named_and_a_gain_drift_is_not_one(setup):
    """
    The 1X Wald statistic with the gains taken out is chi-square(12) under gain drifts of +-5 %.

    Healthy windows with every probe's gain moved (uniform in +-5 %): its mean is 12 and 1 %
    of it exceeds the chi-square(12) 99 % quantile, as the closed form says; the plain 1X
    statistic ``t1x`` of the same windows is far from it. An 18 % larger 1X on every probe is
    named "1X change 18 % (unbalance or bow)". The windows are the probes' own coefficients
    here (no known input: its image ``known_1x`` is 0).
    """
    rng = np.random.default_rng(7)
    mon, matched = setup[1], setup[2]
    settings = _settings(mon, nuisances=('probe_gain',))
    ref = [_complex(rng, (4, 6), 1e-6) * np.array([10.0, 1.0, 1.0, 1.0])[:, None]]  # 1X: 14 um
    base = _learn(_windows(rng, np.full(4000, OMEGA), ref), np.full(4000, OMEGA), setup,
                  settings)
    cm = change.ChangeMonitor(base, matched, (2, 3, 4), settings)
    no_image = np.zeros(6, dtype=complex)
    fresh = _windows(rng, np.full(2000, OMEGA), ref)
    gains = 1.0 + rng.uniform(-0.05, 0.05, (2000, 1, 6))
    stats = [cm.statistics(y, known_1x=no_image) for y in fresh * gains]
    wald = np.array([s['onex_wald'] for s in stats])
    assert abs(wald.mean() - 12.0) < 0.5                      # std of the mean 0.11
    assert 0.004 < np.mean(wald > scipy.stats.chi2.isf(0.01, 12)) < 0.02
    assert np.median([s['t1x'] for s in stats]) > 10 * 12.0   # the gains not taken out
    assert not any(c.startswith('1X') for s in stats[:200]
                   for c in change.nuisance_changes(s))
    moved = fresh[0].copy()
    moved[0] *= 1.18
    plain = cm.statistics(moved, known_1x=no_image)
    named = change.nuisance_changes(plain)
    assert '1X change 18 % (unbalance or bow)' in named, named
    # the size is relative to the probes' own 1X: an image of half the reference halves it
    halved = cm.statistics(moved, known_1x=0.5 * base.reference[0])
    assert halved['onex_change'] == pytest.approx(2.0 * plain['onex_change'], rel=0.02)
