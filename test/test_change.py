# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Learned baseline and change detection (core.monitor.change) against independent numbers.

- the Monte Carlo threshold of one harmonic's change equals the closed-form Hotelling
  prediction quantile (n + 1) p (n - 1) / (n (n - p)) F(p, n - p);
- for a long calibration the sum over three harmonics tends to chi-square(36);
- the learned coefficient scatter of white probe noise equals 3 sigma^2 / na (Hann fit) and
  the learned reference equals the runout put on the probes, through the real bank;
- learning and testing on Gaussian windows gives the configured false-alarm rate;
- a change shaped like element e's crack response is located at e;
- the variance of the mean of n sliding windows' harmonic coefficients of white noise (Monte
  Carlo) is the one-window variance over `effective_windows` (closed form n^2 / (2n - 1) at
  half overlap);
- the tracked gains (`GainTracker`): over independent windows their variance (Monte Carlo)
  is the window's times (1 - lambda) / (1 + lambda) and their standard error says so; over
  half-overlapping sliding windows of white noise the variance stays within the error
  stated (window / hop = 2 of them correlated); a step in the gain is 1 - 1/e of the way
  after tau; times going back start afresh; its state round-trips;
- files round-trip, and bad files, other configurations and short records are refused.
"""

import dataclasses
import json

import numpy as np
import pytest
import scipy.linalg
import scipy.stats

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import FormatUpgradeWarning
from rotor_crack_monitor.core.model.config import from_dict
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
from rotor_crack_monitor.core.records import RigRecord

FS = 1000.0
OMEGA = 2 * np.pi * 27.0
P = 12   # [Re y; Im y] of one harmonic on the paper rig's six probes [-]


@pytest.fixture(scope='module')
def setup(paper_monitor):
    return paper_monitor


def _learn(y, setup, settings=None, **kw):
    rig, mon, _model, _off, matched = setup
    rig_fp, mon_fp = baselines.fingerprint(rig, mon)
    return change.learn_baseline(
        y, window_s=2.0, hop_s=2.0, speed_rad_s=OMEGA, matched=matched,
        detector_harmonics=(2, 3, 4), false_alarm_rate=kw.pop('alpha', 1e-3), rig=rig_fp,
        monitor=mon_fp, settings=settings or mon.change, **kw)


def _gaussian_windows(n, cov_factors, rng, mean=None):
    """Windows y (n, 4, 6) complex whose [Re; Im] per harmonic is N(mean, L L')."""
    z = rng.standard_normal((n, 4, P))
    r = np.einsum('kij,nkj->nki', cov_factors, z)
    y = r[..., :6] + 1j * r[..., 6:]
    return y if mean is None else y + mean


def test_single_harmonic_threshold_is_the_hotelling_prediction_quantile(setup):
    """t1x's Monte Carlo quantile vs the F-distribution closed form (n = 150, p = 12)."""
    n, alpha = 150, 1e-2
    mon = setup[1]
    settings = dataclasses.replace(mon.change, monte_carlo_draws=200000, seed=3)
    eye = np.stack([np.eye(P)] * 4)
    thr = change.null_thresholds(n, alpha, setup[4], (2, 3, 4), eye, settings, ('t1x',))
    closed = (n + 1) * P * (n - 1) / (n * (n - P)) * scipy.stats.f.isf(alpha, P, n - P)
    assert thr['t1x'] == pytest.approx(closed, rel=0.02)
    # a long calibration: three harmonics sum to chi-square(36)
    thr_long = change.null_thresholds(100000, alpha, setup[4], (2, 3, 4), eye, settings,
                                      ('hotelling',))
    assert thr_long['hotelling'] == pytest.approx(scipy.stats.chi2.isf(alpha, 3 * P),
                                                  rel=0.02)
    assert thr['hotelling'] > thr_long['hotelling']   # estimation error widens the tail


def test_learned_rate_is_the_configured_false_alarm_rate(setup):
    """Learn on n windows, test on fresh ones, over many calibrations: rate = alpha."""
    rng = np.random.default_rng(7)
    alpha, n_cal, n_test, reps = 2e-2, 130, 300, 8
    settings = dataclasses.replace(setup[1].change, monte_carlo_draws=5000)
    factors = rng.standard_normal((4, P, P)) * 1e-8 + np.eye(P) * 3e-8   # correlated noise
    mean = 1e-6 * (rng.standard_normal((4, 6)) + 1j * rng.standard_normal((4, 6)))
    hits = {'glr': 0, 'hotelling': 0}
    for _ in range(reps):
        base = _learn(_gaussian_windows(n_cal, factors, rng, mean), setup, settings,
                      alpha=alpha)
        cm = change.ChangeMonitor(base, setup[4], (2, 3, 4), settings)
        for y in _gaussian_windows(n_test, factors, rng, mean):
            st = cm.statistics(y)
            for name in hits:
                hits[name] += st[name] > base.thresholds[name]
    total = reps * n_test
    for name, k in hits.items():
        lo, hi = scipy.stats.binom.interval(0.999, total, alpha)
        # calibrations are a random effect: allow a factor 1.5 around the binomial interval
        assert lo / 1.5 <= k <= hi * 1.5, (name, k / total)


def test_bank_learns_runout_as_reference_and_white_noise_as_3_sigma2_over_na(setup):
    """Probes = runout + white noise only: the baseline is the runout and 3 sigma^2 / na."""
    _rig, mon, _model, offline, _matched = setup
    rng = np.random.default_rng(1)
    sigma, duration = 3e-7, 260.0
    n = int(duration * FS)
    t = np.arange(n) / FS
    phi = OMEGA * t
    runout = 1e-6 * rng.random((4, 6)) * np.exp(2j * np.pi * rng.random((4, 6)))
    probes = np.real(np.exp(1j * np.outer(phi, np.arange(1, 5))) @ runout)
    probes = probes + rng.normal(0.0, sigma, probes.shape)
    rec = RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                    shaft_angle_rad=phi, shaft_speed_rad_s=np.full(n, OMEGA))
    windows = offline.windows(rec)
    y = offline.probe_coefficients(windows)
    base = _learn(y, setup)
    # 2X..4X: the bank's observers carry no known input there, so y is the probe content
    np.testing.assert_allclose(base.reference[1:], runout[1:], atol=5 * sigma / np.sqrt(
        len(windows) * offline.window_samples))
    expected = np.sqrt(3 * sigma ** 2 / offline.window_samples)
    np.testing.assert_allclose(base.probe_noise_m()[1:], expected, rtol=0.15)


def test_a_change_shaped_like_an_element_is_located_there(setup):
    """d_k = P_e f_k (element e's predicted crack response) + noise: located at e."""
    rng = np.random.default_rng(4)
    factors = np.stack([np.eye(P) * 1e-8] * 4)
    base = _learn(_gaussian_windows(130, factors, rng), setup)
    matched = setup[4]
    cm = change.ChangeMonitor(base, matched, (2, 3, 4), setup[1].change)
    for e in (10, 16, 24, 29):
        y = np.zeros((4, 6), complex)
        for k in matched.orders:
            f = 1.0 * np.exp(1j * k)                         # N m of the moment pair
            y[k - 1] = matched.probe_predictions[k][e - 1] @ np.array([f, 1j * f])
        y = y * (3e-7 / np.abs(y[1]).max()) + _gaussian_windows(1, factors, rng)[0]
        detected, stats = cm.detect(y)
        assert detected and stats['glr'] > 10 * base.thresholds['glr']
        loc = cm.locate(y, detected)
        assert abs(loc.element - e) <= 1
        cm.reset_evidence()


@pytest.mark.parametrize('window, hop', [(40, 20), (30, 20), (40, 40), (20, 30)])
def test_averaged_sliding_windows_count_as_effective_windows(window, hop):
    rng = np.random.default_rng(4)
    n, trials = 7, 4000
    x = rng.standard_normal((trials, hop * (n - 1) + window))
    phase = np.exp(-2j * np.pi * 0.13 * np.arange(x.shape[1]))
    coef = np.stack([(x[:, i * hop:i * hop + window] * phase[i * hop:i * hop + window])
                     .mean(axis=1) for i in range(n)], axis=1)               # (trials, n)
    ratio = np.var(coef[:, 0]) / np.var(coef.mean(axis=1))
    assert ratio == pytest.approx(change.effective_windows(n, window, hop), rel=0.06)
    if hop * 2 == window:
        assert change.effective_windows(n, window, hop) == pytest.approx(n * n / (2 * n - 1))
    if hop >= window:
        assert change.effective_windows(n, window, hop) == pytest.approx(n)


def test_file_round_trip_and_refusals(setup, tmp_path):
    rng = np.random.default_rng(2)
    base = _learn(_gaussian_windows(130, np.stack([np.eye(P) * 1e-8] * 4), rng), setup,
                  runout=np.full((4, 6), 1e-7 + 2e-7j))
    path = base.save(tmp_path / 'b.json')
    rig, mon = setup[0], setup[1]
    # a file no reader would take is not written (was: written, then refused on every read)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(baselines, 'MAX_BASELINE_BYTES', path.stat().st_size - 1)
        with pytest.raises(baselines.BaselineError, match='not written: .* read up to'):
            base.save(tmp_path / 'too_big.json')
        assert not (tmp_path / 'too_big.json').exists()
    back = baselines.LearnedBaseline.load(path, *baselines.fingerprint(rig, mon))
    np.testing.assert_array_equal(back.reference, base.reference)
    np.testing.assert_array_equal(back.covariance, base.covariance)
    np.testing.assert_array_equal(back.runout, base.runout)
    assert back.thresholds == base.thresholds
    # the configured probe noise is not part of the fingerprint; bearings are
    noisy = dataclasses.replace(mon, detector=dataclasses.replace(mon.detector,
                                                                  probe_noise_m=3e-7))
    baselines.LearnedBaseline.load(path, *baselines.fingerprint(rig, noisy))
    stiff = dataclasses.replace(rig, bearings=tuple(
        dataclasses.replace(b, stiffness_n_per_m=4e6) for b in rig.bearings))
    with pytest.raises(baselines.BaselineError, match=r'bearings\[0\]\.stiffness_n_per_m'):
        baselines.LearnedBaseline.load(path, *baselines.fingerprint(stiff, mon))
    other = dataclasses.replace(mon, change=dataclasses.replace(mon.change,
                                                                alarm_statistic='hotelling'))
    with pytest.raises(baselines.BaselineError, match='change.alarm_statistic'):
        baselines.LearnedBaseline.load(path, *baselines.fingerprint(rig, other))
    # the location's averaging is not part of the fingerprint either
    baselines.LearnedBaseline.load(path, *baselines.fingerprint(rig, dataclasses.replace(
        mon, change=dataclasses.replace(mon.change, evidence_windows=3))))
    # a file written before a key existed (and before content digests): the key is read at
    # its default, with a warning naming it (an upgrade is never silent) ...
    data = json.loads(path.read_text())
    del data['monitor']['schedule'], data[baselines.DIGEST_KEY]
    old = tmp_path / 'old.json'
    old.write_text(json.dumps(data))
    no_digest = r'old\.json: no content digest \(written before digests existed\)'
    with pytest.warns(FormatUpgradeWarning, match=no_digest), \
            pytest.warns(FormatUpgradeWarning, match=r'without the monitor keys schedule;'):
        baselines.LearnedBaseline.load(old, *baselines.fingerprint(rig, mon))
    # ... so a monitor that sets it otherwise refuses the file, naming it
    scheduled = dataclasses.replace(mon, schedule=dataclasses.replace(
        mon.schedule, speed_range_hz=(12.0, 35.0)))
    with pytest.warns(FormatUpgradeWarning, match=no_digest), \
            pytest.raises(baselines.BaselineError, match='schedule.speed_range_hz'):
        baselines.LearnedBaseline.load(old, *baselines.fingerprint(rig, scheduled))
    for text, match in (('{', 'invalid JSON'), ('{"format": "x"}', 'not a rotor_crack'),
                        (path.read_text()[:-200], 'invalid JSON')):
        bad = tmp_path / 'bad.json'
        bad.write_text(text)
        with pytest.raises(baselines.BaselineError, match=match):
            baselines.LearnedBaseline.load(bad)
    data = json.loads(path.read_text())
    del data['covariance']
    (tmp_path / 'nocov.json').write_text(json.dumps(data))
    with pytest.raises(baselines.BaselineError, match='covariance'):
        baselines.LearnedBaseline.load(tmp_path / 'nocov.json')
    with pytest.raises(baselines.BaselineError, match='cannot read'):
        baselines.LearnedBaseline.load(tmp_path / 'missing.json')


def test_the_threshold_bound_holds_the_monte_carlo_at_its_fewest_draws(setup):
    """
    No threshold a calibration learns is refused: the Monte Carlo at 1000 draws stays below.

    And from the default minimum record on (120 independent windows) the bound is within 20 x
    the closed-form quantile of one harmonic (`test_single_harmonic_threshold_is_the_...`);
    at the smallest allowed (2 x 12) the F(12, 12) tail makes it 200 x.
    """
    mon, matched = setup[1], setup[4]
    eye = np.stack([np.eye(P)] * 4)
    for n, alpha in ((24, 1e-3), (130, 1e-3), (130, 1e-2), (5000, 1e-3)):
        bound = baselines.threshold_bound(alpha, 4, P, n_independent=n)
        single = (n + 1) * P * (n - 1) / (n * (n - P)) * scipy.stats.f.isf(alpha, P, n - P)
        assert single < bound < (20 if n >= 120 else 250) * single
        for seed in range(3):
            settings = dataclasses.replace(mon.change, monte_carlo_draws=1000, seed=seed)
            thr = change.null_thresholds(n, alpha, matched, (2, 3, 4), eye, settings)
            assert max(thr.values()) < bound, (n, alpha, thr, bound)


def test_short_record_is_refused_saying_how_much_more(setup):
    rng = np.random.default_rng(0)
    y = _gaussian_windows(100, np.stack([np.eye(P) * 1e-8] * 4), rng)
    # 100 windows of 2 s every 2 s: 100 independent; 120 needed -> 40 s more
    with pytest.raises(baselines.BaselineError, match='record at least 40 s more'):
        _learn(y, setup)


def test_slow_roll_runout_is_the_angle_locked_content():
    rng = np.random.default_rng(9)
    speed = 2 * np.pi * 2.0
    n = int(15.0 * FS)
    t = np.arange(n) / FS
    phi = speed * t + 0.3
    runout = 1e-6 * rng.random((4, 6)) * np.exp(2j * np.pi * rng.random((4, 6)))
    probes = np.real(np.exp(1j * np.outer(phi, np.arange(1, 5))) @ runout) + 1e-4
    rec = RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                    shaft_angle_rad=phi, shaft_speed_rad_s=np.full(n, speed))
    np.testing.assert_allclose(change.runout_from_slow_roll(rec, 4), runout, atol=1e-12)
    short = RigRecord(t_s=t[:5000], probes_m=probes[:5000], amb_force_n=np.zeros((5000, 2)),
                      shaft_angle_rad=phi[:5000], shaft_speed_rad_s=np.full(5000, speed))
    with pytest.raises(baselines.BaselineError, match='record 5 s more'):
        change.runout_from_slow_roll(short, 4)


@pytest.fixture(scope='module')
def window_offline(setup):
    """Return the offline monitor with ``change.probe_map_speed: window``."""
    _rig, mon, model, _off, _matched = setup
    mon = dataclasses.replace(mon, change=dataclasses.replace(mon.change,
                                                              probe_map_speed='window'))
    return OfflineMonitor.build(model, mon)


@pytest.mark.parametrize('speed_hz', [27.0, 27.027, 27.3, 26.5])
def test_runout_passes_the_probe_map_unchanged_at_the_windows_speed(setup, window_offline,
                                                                    speed_hz):
    """
    Probes = runout only, at speeds inside the gate: y of every window is the runout.

    Closed form: runout is a pure probe-signal term, so the bank's 2X..4X mapped back at the
    window's speed (``probe_map_speed: window``) are the injected vectors R_k (1e-6 of |R_k|;
    measured 2e-8..3e-7). The map of the design speed (the default, `change.SpeedProbeMaps`
    says why) misses by 1.4 % at 27.027 Hz and 29 % at 26.5 Hz (checked: > 1e-3 off the
    design speed). Not the 1X: the bank removes the response to the modelled unbalance, a
    known input.
    """
    design_offline = setup[3]
    rng = np.random.default_rng(1)
    runout = 1e-6 * rng.random((4, 6)) * np.exp(2j * np.pi * rng.random((4, 6)))
    omega = 2 * np.pi * speed_hz
    n = int(6.0 * FS)
    t = np.arange(n) / FS
    phi = omega * t
    probes = np.real(np.exp(1j * np.outer(phi, np.arange(1, 5))) @ runout)
    rec = RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                    shaft_angle_rad=phi, shaft_speed_rad_s=np.full(n, omega))
    errors = {}
    for name, offline in (('window', window_offline), ('design', design_offline)):
        windows = offline.windows(rec)
        assert len(windows) >= 3
        y = offline.probe_coefficients(windows)                                # (n, 4, 6)
        errors[name] = (np.abs(y[:, 1:] - runout[1:]).max(axis=(0, 2))
                        / np.abs(runout[1:]).max(axis=1))
    assert np.all(errors['window'] < 1e-6), errors
    if speed_hz != 27.0:
        assert np.max(errors['design']) > 1e-3, errors


GAIN = ('probe_gain',)


def _gain_settings(setup, **kw):
    return dataclasses.replace(setup[1].change, nuisances=GAIN, **kw)


def _runout_like_mean(rng):
    """Return a reference (4, 6) complex [m] of um-scale runout, as on a real machine."""
    return 1e-6 * (0.5 + rng.random((4, 6))) * np.exp(2j * np.pi * rng.random((4, 6)))


def _gain_case(setup, seed, n_windows):
    """Return (rng, factors, mean, settings, baseline) of a synthetic runout-like gain case."""
    rng = np.random.default_rng(seed)
    factors = rng.standard_normal((4, P, P)) * 1e-8 + np.eye(P) * 3e-8
    mean = _runout_like_mean(rng)
    settings = _gain_settings(setup, monte_carlo_draws=2000)
    base = _learn(_gaussian_windows(n_windows, factors, rng, mean), setup, settings)
    return rng, factors, mean, settings, base


def test_probe_gain_statistics_are_invariant_to_any_gains(setup):
    """(a) y + diag(g) y_ref at every harmonic: glr and hotelling unchanged (1e-9)."""
    rng, factors, mean, settings, base = _gain_case(setup, 11, 130)
    on = change.ChangeMonitor(base, setup[4], (2, 3, 4), settings)
    off = change.ChangeMonitor(base, setup[4], (2, 3, 4), setup[1].change)
    for y in _gaussian_windows(5, factors, rng, mean):
        g = rng.uniform(-0.05, 0.05, 6)
        moved = y + g * base.reference
        a, b = on.statistics(y), on.statistics(moved)
        for name in ('glr', 'hotelling'):
            assert b[name] == pytest.approx(a[name], rel=1e-9)
        np.testing.assert_allclose(b['glr_elements'], a['glr_elements'], rtol=1e-9)
        # without the nuisance the same gains are a change (the test can fail)
        assert off.statistics(moved)['hotelling'] > 1.5 * off.statistics(y)['hotelling']


def test_probe_gain_thresholds_are_chi_square_of_the_projected_dimension(setup):
    """
    (b) Exact covariance, n = 1e6: hotelling ~ chi2(36 - 6), one element's glr ~ chi2(rank PA).

    36 = 4P x 3 harmonics (2X..4X), 6 = 2P gains; rank(P A) by numpy.linalg.matrix_rank of
    the stacked block-diagonal prediction projected orthogonally to the gain columns.
    """
    n, alpha = 10 ** 6, 1e-2
    rng = np.random.default_rng(5)
    ref = (0.5 + rng.random((4, 6))) * np.exp(2j * np.pi * rng.random((4, 6)))
    eye = np.stack([np.eye(P)] * 4)
    settings = _gain_settings(setup, monte_carlo_draws=50000, seed=2)
    thr = change.null_thresholds(n, alpha, setup[4], (2, 3, 4), eye, settings, ('hotelling',),
                                 reference=ref)
    assert thr['hotelling'] == pytest.approx(scipy.stats.chi2.isf(alpha, 3 * P - 6), rel=0.02)
    matched = setup[4]
    e = 15   # element 16
    one = type('One', (), {'orders': matched.orders, 'probe_predictions': {
        k: matched.probe_predictions[k][[e]] for k in matched.orders}})()
    blocks = [change._real_operator(matched.probe_predictions[k][e]) for k in matched.orders]
    a = scipy.linalg.block_diag(*blocks)                                       # (24, 2u b)
    cols = np.concatenate(list(change.gain_columns(ref, matched.orders)))      # (24, 6)
    proj = np.eye(a.shape[0]) - cols @ np.linalg.pinv(cols)
    dof = np.linalg.matrix_rank(proj @ a)
    assert dof == a.shape[1]   # the gains do not hide a crack load direction here
    thr = change.null_thresholds(n, alpha, one, (2, 3, 4), eye, settings, ('glr',),
                                 reference=ref)
    assert thr['glr'] == pytest.approx(scipy.stats.chi2.isf(alpha, dof), rel=0.03)


def test_estimated_probe_gains_are_the_applied_ones(setup):
    """
    (c) y = diag(1 + g) y_true + noise: the estimate's error over its standard error is N(0, 1).

    300 windows: every |error| / se < 5, the mean of error / se within 0.25 of 0 and its
    standard deviation within 15 % of 1 (the standard errors are right, not only the mean).
    """
    rng, factors, mean, settings, base = _gain_case(setup, 12, 400)
    cm = change.ChangeMonitor(base, setup[4], (2, 3, 4), settings)
    g = np.array([0.03, -0.02, 0.05, 0.0, 0.01, -0.04])
    noise = _gaussian_windows(300, factors, rng)
    z = np.array([(st['probe_gain'] - g) / st['probe_gain_se'] for st in
                  (cm.statistics((1 + g) * mean + e) for e in noise)])         # (300, 6)
    assert np.abs(z).max() < 5
    assert np.abs(z.mean(axis=0)).max() < 0.25
    np.testing.assert_allclose(z.std(axis=0), 1.0, rtol=0.15)
    exact = cm.statistics((1 + g) * base.reference)
    np.testing.assert_allclose(exact['probe_gain'], g, atol=1e-12)


def test_probe_gain_setting_names_and_fingerprint(setup, tmp_path):
    """Unknown or repeated names are refused; a baseline learned without it is not used."""
    with pytest.raises(ConfigError, match=r"nuisances\[0\]: unknown 'probe_gian' \(known: "
                                          'probe_gain'):
        from_dict(type(setup[1].change), {'nuisances': ['probe_gian']})
    with pytest.raises(ConfigError, match='listed twice'):
        dataclasses.replace(setup[1].change, nuisances=GAIN * 2)
    rng = np.random.default_rng(2)
    base = _learn(_gaussian_windows(130, np.stack([np.eye(P) * 1e-8] * 4), rng), setup)
    path = base.save(tmp_path / 'b.json')
    rig, mon = setup[0], setup[1]
    with_gain = dataclasses.replace(mon, change=_gain_settings(setup))
    with pytest.raises(baselines.BaselineError, match='change.nuisances'):
        baselines.LearnedBaseline.load(path, *baselines.fingerprint(rig, with_gain))
    with pytest.raises(ConfigError, match=r"probe_map_speed: unknown 'windows' \(known: "
                                          'design, window'):
        from_dict(type(mon.change), {'probe_map_speed': 'windows'})
    window_map = dataclasses.replace(mon, change=dataclasses.replace(
        mon.change, probe_map_speed='window'))
    with pytest.raises(baselines.BaselineError, match='change.probe_map_speed'):
        baselines.LearnedBaseline.load(path, *baselines.fingerprint(rig, window_map))


def test_probe_gain_needs_a_reference_at_every_probe(setup):
    """A probe with no 2X..4X in the reference: its gain cannot be estimated, said clearly."""
    rng = np.random.default_rng(3)
    factors = np.stack([np.eye(P) * 1e-8] * 4)
    base = _learn(_gaussian_windows(130, factors, rng, _runout_like_mean(rng)), setup)
    reference = base.reference.copy()
    reference[1:, 2] = 0.0   # probe y3: no 2X..4X at all
    base = dataclasses.replace(base, reference=reference)
    with pytest.raises(baselines.BaselineError, match='no 2X..4X at some probe'):
        change.ChangeMonitor(base, setup[4], (2, 3, 4), _gain_settings(setup))
    # without the nuisance the statistics stand; the gains are not estimated
    st = change.ChangeMonitor(base, setup[4], (2, 3, 4), setup[1].change).statistics(
        base.reference)
    assert st['glr'] == 0.0 and np.isnan(st['probe_gain']).all()


def test_tracked_gains_have_the_closed_form_variance_and_time_constant():
    rng = np.random.default_rng(3)
    tau, hop, se = 60.0, 1.0, np.full(6, 0.02)
    lam = np.exp(-hop / tau)
    n_runs, n_windows = 2000, 600          # 10 tau: stationary
    tracked = np.empty((n_runs, 6))
    for r in range(n_runs):
        tr = change.GainTracker(tau, hop, hop)   # independent windows (window = hop)
        for i, g in enumerate(rng.normal(0.0, se, (n_windows, 6))):
            gain, stated = tr.update(g, se, (i + 1) * hop)
        tracked[r] = gain
    want = se[0] ** 2 * (1 - lam) / (1 + lam)
    assert np.var(tracked) == pytest.approx(want, rel=0.05)    # 12000 draws: 1.3 % error
    assert stated[0] ** 2 == pytest.approx(want, rel=0.01)      # the closed form, stated
    # a step from 0 to 3 % is 1 - 1/e of the way after tau (no noise)
    tr = change.GainTracker(tau, hop, hop)
    for i in range(3000):
        tr.update(np.zeros(6), se, (i + 1) * hop)
    for i in range(int(tau / hop)):
        gain, _ = tr.update(np.full(6, 0.03), se, 3000 * hop + (i + 1) * hop)
    assert gain[0] == pytest.approx(0.03 * (1 - np.exp(-1.0)), rel=0.02)
    # the state round-trips; a time before the last starts afresh
    back = change.GainTracker(tau, hop, hop)
    back.restore(json.loads(json.dumps(tr.state())), 6)
    assert back.update(np.zeros(6), se, 4000.0)[0] == pytest.approx(
        tr.update(np.zeros(6), se, 4000.0)[0])
    assert tr.update(np.full(6, 0.01), se, 1.0)[0] == pytest.approx(np.full(6, 0.01))
    with pytest.raises(ValueError, match='malformed'):
        back.restore({'t_s': 1.0, 'w': 0.5, 'w2': 1.0, 'wg': [0.0] * 6}, 6)


def test_tracked_gains_of_sliding_windows_are_within_the_stated_error():
    """Half-overlapping 1 s windows of white noise: the gain-like mean of their fits."""
    rng = np.random.default_rng(4)
    window, hop, tau = 1000, 500, 20.0       # samples per window and per hop; tau [hops]
    sd_one = 1.0 / np.sqrt(window)           # of one window's mean
    stated, tracked = [], []
    for _run in range(400):
        x = rng.normal(size=hop * 160)
        fits = [x[i * hop:i * hop + window].mean() for i in range(150)]
        tr = change.GainTracker(tau, 2.0, 1.0)
        for i, f in enumerate(fits):
            g, s = tr.update(np.full(6, f), np.full(6, sd_one), float(i + 1))
        tracked.append(g[0])
        stated.append(s[0])
    ratio = np.std(tracked) / stated[-1]
    assert 0.8 < ratio <= 1.05, ratio    # the stated error is not optimistic
