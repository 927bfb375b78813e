# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`calibrate`'s warnings (issue 23): windows above their own thresholds, noise-free records.

- the exceedance tail is P(Binomial(n', a) >= k'), pinned against the sum of binomial terms
  (math.comb) and scipy.stats.binom, with n', k' counted in independent windows;
- a baseline learned on Gaussian windows is not warned about; the same with a few windows
  six times wider (bursts) is, naming exactly those windows;
- the noise-free floor is the quantisation noise of a 24-bit converter over +-2 mm; a probe
  below it at every detector harmonic is named, one above it at any is not.

Records of the simulated rig with and without noise: test_trusted_calibration.py.
"""

import dataclasses
import math

import numpy as np
import pytest
import scipy.stats

from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import learn
from rotor_crack_monitor.core.monitor.settings import load_monitor

OMEGA = 2 * np.pi * 27.0
N_WINDOWS = 240   # independent (hop = window): the default minimum record, 120, twice


def _tail(k, n, a):
    """Return P(Binomial(n, a) >= k) as the sum of its terms."""
    return sum(math.comb(n, j) * a ** j * (1 - a) ** (n - j) for j in range(k, n + 1))


@pytest.mark.parametrize('hits,n,n_ind,rate', [
    (6, 248, 124, 1e-3), (5, 248, 124, 1e-3), (4, 248, 124, 1e-3), (3, 120, 120, 1e-3),
    (12, 600, 300, 1e-2), (1, 248, 124, 1e-3), (0, 248, 124, 1e-3)])
def test_the_exceedance_probability_is_the_binomial_tail(hits, n, n_ind, rate):
    p, k = learn.exceedance_probability(hits, n, n_ind, rate)
    assert k == hits * n_ind // n   # 2 s windows every 1 s: two windows are one independent
    if k == 0:
        assert p == 1.0
        return
    assert p == pytest.approx(_tail(k, n_ind, rate), rel=1e-9)
    assert p == pytest.approx(scipy.stats.binom.sf(k - 1, n_ind, rate), rel=1e-12)


def test_the_warning_level_at_the_default_record():
    """Alpha 1e-3 and 124 independent windows: 2 of them are healthy enough, 3 are not."""
    assert _tail(2, 124, 1e-3) > learn.OWN_EXCEEDANCE_PROBABILITY > _tail(3, 124, 1e-3)
    assert learn.exceedance_probability(5, 248, 124, 1e-3)[0] > 1e-3      # k' = 2
    assert learn.exceedance_probability(6, 248, 124, 1e-3)[0] < 1e-3      # k' = 3


@pytest.fixture(scope='module')
def setup(paper_monitor):
    rig, mon, _model, _offline, matched = paper_monitor
    return rig, mon, matched


def _learn(y, setup):
    rig, mon, matched = setup
    rig_fp, mon_fp = baselines.fingerprint(rig, mon)
    settings = dataclasses.replace(mon.change, monte_carlo_draws=5000)
    return change.learn_baseline(
        y, window_s=2.0, hop_s=2.0, speed_rad_s=OMEGA, matched=matched,
        detector_harmonics=(2, 3, 4), false_alarm_rate=1e-3, rig=rig_fp, monitor=mon_fp,
        settings=settings)


def _windows(rng, wide=()):
    """White-noise-like windows y (n, 4, 6) complex [m], the windows `wide` 6 x wider."""
    y = 3e-9 * (rng.standard_normal((N_WINDOWS, 4, 6))
                + 1j * rng.standard_normal((N_WINDOWS, 4, 6)))
    y[list(wide)] *= 6.0
    return y


def test_gaussian_windows_are_not_warned_about(setup):
    base = _learn(_windows(np.random.default_rng(1)), setup)
    assert base.n_independent == N_WINDOWS
    assert learn.own_exceedance_warnings(base) == []


def test_bursts_exceeding_their_own_thresholds_are_warned_about(setup):
    wide = (7, 40, 41, 99, 150, 151, 200, 233)
    y = _windows(np.random.default_rng(2), wide)
    base = _learn(y, setup)
    rig, mon, matched = setup
    judge = change.ChangeMonitor(base, matched, (2, 3, 4), mon.change)
    above = {s: [i for i, w in enumerate(y) if judge.statistics(w)[s] > base.thresholds[s]]
             for s in ('glr', 'hotelling')}
    assert above['hotelling'] == list(wide)   # the bursts, and only they
    warnings = learn.own_exceedance_warnings(base)
    by_stat = {s: [w for w in warnings if f'exceed their own {s} threshold' in w]
               for s in above}
    for stat, hits in above.items():
        k = len(hits)
        if _tail(k, N_WINDOWS, 1e-3) >= 1e-3:
            assert by_stat[stat] == []
            continue
        (text,) = by_stat[stat]
        assert text.startswith(f'{k} of the {N_WINDOWS} calibration windows '
                               f'({100 * k / N_WINDOWS:.2f} %; {k} of {N_WINDOWS} independent)')
        assert f'false-alarm rate 0.001 allows (P(Binomial({N_WINDOWS}, 0.001) >= {k}) = ' \
               f'{_tail(k, N_WINDOWS, 1e-3):.2g} < 0.001)' in text
    assert by_stat['hotelling']


def test_the_noise_free_floor_is_a_24_bit_converter_over_the_linear_range():
    mon = load_monitor()
    assert mon.health.linear_range_m == 2e-3
    assert learn.quantisation_floor_m(mon.health) == pytest.approx(6.8829e-11, rel=1e-4)


def test_a_probe_below_the_floor_at_every_detector_harmonic_is_named():
    mon = load_monitor()
    floor = learn.quantisation_floor_m(mon.health)
    noise = np.full((4, 6), 1e-7)           # 0.1 um white noise
    assert learn.noise_free_warning('rec', noise, mon) == []
    noise[:, [1, 4]] = 1e-3 * floor         # y2, y5 noise-free at 1X..4X
    noise[1, 3] = noise[3, 3] = 1e-3 * floor   # y4 at 2X and 4X but not 3X: has noise
    noise[0, 0] = 1e-3 * floor                 # y1 at 1X only (not a detector harmonic)
    (text,) = learn.noise_free_warning('rec', noise, mon)
    assert text.startswith(f'rec: probes y2, y5 look noise-free: their window-to-window '
                           f'scatter at 2X..4X is that of white probe noise of at most '
                           f'{1e-3 * floor:.2g} m rms, below 6.9e-11 m (the quantisation noise '
                           'of a 24-bit converter')


def test_the_equivalent_white_noise_is_the_hann_closed_form():
    """White noise sigma: each window's 2X coefficient scatters as sqrt(3 / na) sigma."""
    rng = np.random.default_rng(3)
    na, sigma, n = 2000, 3e-7, 400
    t = np.arange(na) * 1e-3
    hann = np.hanning(na)
    basis = np.exp(-2j * OMEGA * t) * hann * 2.0 / hann.sum()
    y = np.array([[[basis @ (sigma * rng.standard_normal(na))] * 6] * 4 for _ in range(n)])
    white = learn.equivalent_white_noise_m(learn.coefficient_scatter_m(y), na)
    np.testing.assert_allclose(white, sigma, rtol=0.1)
