# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Window statistics, harmonic fit, spectrum, chi-square detector, streaming windows."""

import dataclasses

import linear_rig
import numpy as np
import pytest
import scipy.stats

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor import bank as bk
from rotor_crack_monitor.core.monitor import indicators as ind
from rotor_crack_monitor.core.rig import simulator as rig_mod

TWO_PI = 2.0 * np.pi
W = TWO_PI * 27.0


def test_window_statistics_closed_form():
    t = np.arange(2000) * 1e-3
    x = 0.3 + 2.0 * np.sin(W * t)   # 54 whole periods
    res = ind.window_indicators(t, x, -x, W * t, np.full(t.size, W))
    assert res.mean_x[0] == pytest.approx(0.3, abs=1e-9)
    assert res.abs_mean_v[0] == pytest.approx(0.3, abs=1e-9)
    assert res.std_x[0] == pytest.approx(2.0 / np.sqrt(2.0), rel=1e-9)
    pure = ind.window_indicators(t, 2.0 * np.sin(W * t), x, W * t, np.full(t.size, W))
    assert pure.mean_abs_x[0] == pytest.approx(2.0 * 2.0 / np.pi, rel=1e-3)


def test_harmonic_fit_is_leakage_free():
    # non-integer number of revolutions, an interfering 36 Hz tone and a drifting speed
    t = np.arange(1234) * 1e-3
    phi = W * t + 0.8 * t ** 2
    amps = [1.0, 0.05, 0.003, 2e-4]
    x = 0.2 + sum(a * np.cos((k + 1) * phi + 0.3 * k) for k, a in enumerate(amps))
    x += 0.5 * np.sin(2 * np.pi * 36.0 * t)
    off, coef = ind.harmonic_fit(x, phi, 4)
    np.testing.assert_allclose(np.abs(coef), amps, rtol=2e-2)
    clean = x - 0.5 * np.sin(2 * np.pi * 36.0 * t)
    _off, coef2 = ind.harmonic_fit(clean, phi, 4)
    np.testing.assert_allclose(np.abs(coef2), amps, rtol=1e-9)
    np.testing.assert_allclose(np.angle(coef2), [0.0, 0.3, 0.6, 0.9], atol=1e-8)


def test_amplitude_spectrum_on_bin():
    t = np.arange(1000) * 1e-3
    f, a = ind.amplitude_spectrum(3.0 * np.cos(2 * np.pi * 27.0 * t), 1e-3)
    assert f[27] == pytest.approx(27.0)
    assert a[27] == pytest.approx(3.0, rel=1e-9)


def test_accumulator_windows_and_streaming():
    n = 5000
    t = np.arange(n) * 1e-3
    x = np.random.default_rng(0).normal(size=(n, 3))
    out = bk.BankOutput(t, x, 2 * x, W * t, np.full(n, W))
    s = ind.IndicatorSettings(window_s=1.0, hop_s=0.5, settle_s=1.0)
    acc = ind.IndicatorAccumulator(s, 1e-3)
    whole = acc.update(out)
    assert len(whole) == 7   # (4 s after settling - 1 s) / 0.5 s + 1
    assert whole[0].indicators.t_start_s == pytest.approx(1.0)
    acc.reset()
    parts = []
    for a in range(0, n, 333):
        sl = slice(a, min(a + 333, n))
        parts += acc.update(bk.BankOutput(t[sl], x[sl], 2 * x[sl], W * t[sl],
                                          np.full(t[sl].size, W)))
    assert len(parts) == len(whole)
    for p, w in zip(parts, whole):
        np.testing.assert_array_equal(p.indicators.std_x, w.indicators.std_x)
    tumbling = ind.IndicatorAccumulator(dataclasses.replace(s, hop_s=1.0), 1e-3).update(out)
    assert len(tumbling) == 4


@pytest.fixture(scope='module')
def bank_model():
    model = build_model(load_rig())
    reduced = reduce_model(model, 6)
    bank = bk.ObserverBank(model, (6, 16, 26), reduced=reduced)
    return model, bank


def test_detector_false_alarm_rate_matches_chi_square(bank_model):
    # healthy linear rotor + white probe noise: the statistic must be chi-square(6)
    model, bank = bank_model
    noise = 1e-7
    rec = linear_rig.linear_record(model, 121.0, noise_m=noise, seed=3)
    out = bank.update(rec)
    det = ind.HarmonicDetector(bank.designs, ind.DetectorSettings(probe_noise_m=noise), 1000)
    acc = ind.IndicatorAccumulator(ind.IndicatorSettings(window_s=1.0, hop_s=1.0), 1e-3, det)
    stats = np.array([r.statistic for r in acc.update(out)])   # (120, 3)
    assert stats.shape == (120, 3)
    # mean of chi2(6) is 6; 360 values: standard error 6 * sqrt(2 / 6) / sqrt(360) = 0.18
    assert stats.mean() == pytest.approx(6.0, abs=0.8)
    # per-candidate exceedance of the 10 % quantile: binomial(360, 0.1) -> 36 +- 6
    exceed = int(np.sum(stats > scipy.stats.chi2.isf(0.1, 6)))
    assert 18 <= exceed <= 56


def test_detector_flags_crack_not_healthy(bank_model):
    model, bank = bank_model
    rig_cfg = load_rig()
    settings = rig_mod.SimulationSettings(noise_std_m=1e-7, seed=5)
    amb = rig_mod.load_simulation().amb
    verdict = {}
    for name, depth in (('healthy', 0.0), ('cracked', 0.4)):
        rec = rig_mod.simulate(rig_cfg, rig_mod.CrackSpec(element=16, depth=depth), 2.0,
                               amb, settings)
        bank.reset()
        det = ind.HarmonicDetector(bank.designs, ind.DetectorSettings(), 1000)
        res = ind.IndicatorAccumulator(ind.IndicatorSettings(window_s=1.0), 1e-3, det).update(
            bank.update(rec))
        verdict[name] = (res[0].detected, res[0].statistic.max(), res[0].threshold)
    assert verdict['healthy'][0] is False
    assert verdict['cracked'][0] is True
    assert verdict['cracked'][1] > 100 * verdict['cracked'][2]


def test_empirical_threshold_quantile():
    rng = np.random.default_rng(0)
    stats = rng.chisquare(6, size=(20000, 1))
    thr = ind.empirical_threshold(stats, 0.01)
    assert thr == pytest.approx(scipy.stats.chi2.isf(0.01, 6), rel=0.05)


@pytest.mark.parametrize('order', [False, True])
def test_accumulator_emits_each_window_with_the_block_that_completes_it(order):
    """Blocks are joined lazily, but a window still comes out of the block that ends it."""
    n = 6000
    t = np.arange(n) * 1e-3
    phi = TWO_PI * (20.0 * t + 1.5 * t ** 2)
    speed = TWO_PI * (20.0 + 3.0 * t)
    x = np.random.default_rng(1).normal(size=(n, 2))
    s = ind.IndicatorSettings(window_s=1.0, hop_s=0.5, settle_s=0.5,
                              window_revolutions=30.0 if order else 0.0, hop_revolutions=15.0)
    acc = ind.IndicatorAccumulator(s, 1e-3)
    whole = acc.update(bk.BankOutput(t, x, x, phi, speed))
    acc.reset()
    seen = []
    for a in range(0, n, 50):
        sl = slice(a, a + 50)
        for w in acc.update(bk.BankOutput(t[sl], x[sl], x[sl], phi[sl], speed[sl])):
            # the block holds the window's last sample, or (order domain) the first sample at
            # or past its end angle, which lies after the window's last sample
            last = np.searchsorted(t, w.indicators.t_end_s)
            assert a <= last + (1 if order else 0) < a + 50
            seen.append(w)
    assert len(seen) == len(whole) >= 5
    for p, w in zip(seen, whole):
        np.testing.assert_array_equal(p.indicators.harmonics_x, w.indicators.harmonics_x)


def test_hop_time_follows_the_speed_in_the_order_domain():
    """27 revolutions end 1 s apart at 27 Hz, 1.8 s at 15 Hz; seconds-windows every hop_s."""
    order = ind.IndicatorSettings(window_revolutions=54.0, hop_revolutions=27.0, hop_s=1.0)
    assert order.hop_time_s(TWO_PI * 27.0) == pytest.approx(1.0)
    assert order.hop_time_s(TWO_PI * 15.0) == pytest.approx(1.8)
    assert order.hop_time_s(0.0) == float('inf')
    assert ind.IndicatorSettings(hop_s=0.5).hop_time_s(TWO_PI * 15.0) == 0.5


def test_judge_averages_consecutive_order_windows_at_low_speed():
    """At 15 Hz, 27-revolution windows (1.8 s apart) are consecutive; a skipped one is not."""
    from rotor_crack_monitor.core.monitor import judge as judge_mod
    from rotor_crack_monitor.core.monitor.settings import MonitorConfig

    class Change:
        threshold = 1.0
        resets = 0

        def reset_evidence(self):
            self.resets += 1

        def detect(self, y, speed_rad_s=None, known_1x=None, t_end_s=None):
            return False, dict.fromkeys(('glr', 'hotelling', 't1x'), 0.0)

        def locate(self, y, detected, speed_rad_s=None):
            return None

    class ProbeMap:
        def probe_coefficients(self, window):
            return np.zeros(3)

        def known_1x(self, model, speed_rad_s):
            return np.zeros(3)

    order = ind.IndicatorSettings(window_revolutions=54.0, hop_revolutions=27.0)
    monitor = MonitorConfig(indicators=order)
    judge = judge_mod.Judge.__new__(judge_mod.Judge)
    judge.mode, judge.monitor, judge.baseline = 'monitoring', monitor, object()
    judge.model = None
    judge._change, judge.probe_map, judge._last_judged_t = Change(), ProbeMap(), None
    judge._resumed = False   # not restored from a state file (Judge.restore)
    window = dataclasses.make_dataclass('Window', ['t_end_s', 'speed_rad_s'])
    for t_end in (10.0, 11.8, 13.6, 17.2):   # the window ending at 15.4 s is missing
        judge._judge(window(t_end, TWO_PI * 15.0))
    assert judge._change.resets == 1   # seconds-hops (1.5 x hop_s = 1.5 s) would give 3
