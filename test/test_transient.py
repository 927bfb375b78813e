# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Transient baseline (core/monitor/transient.py): scatter, thresholds, location, files."""

import dataclasses
import json
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.stats

from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import transient
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
from rotor_crack_monitor.core.monitor.settings import ChangeSettings
from rotor_crack_monitor.core.monitor.settings import MonitorConfig

TWO_PI = 2.0 * np.pi
N_EL = 5


class FakeMatched:
    """The parts of a MatchedLocaliser the transient monitor uses, with fixed predictions."""

    def __init__(self, predictions, model_error=0.0):
        self.predictions = predictions          # {k: (n_el, 6, 2)}
        self.orders = tuple(sorted(predictions))
        self.elements = np.arange(1, next(iter(predictions.values())).shape[0] + 1)
        self.positions = self.elements * 0.1
        self.settings = MatchedLocaliserSettings(model_error=model_error)

    def probe_predictions_at(self, speed_rad_s):
        return self.predictions

    def location_from_chi2(self, chi2, detected):
        from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
        return MatchedLocaliser.location_from_chi2(self, chi2, detected)


class FakeMaps:
    """SpeedMaps with the probe map the identity: windows carry y directly (`ind.y`)."""

    def __init__(self, matched):
        self.matched = matched

    def at(self, speed_rad_s):
        return SimpleNamespace(probe_coefficients=lambda ind: ind.y), self.matched.predictions

    def probe_coefficients(self, ind):
        return ind.y


def _predictions(rng, n_el=N_EL):
    return {k: rng.standard_normal((n_el, 6, 2)) + 1j * rng.standard_normal((n_el, 6, 2))
            for k in (2, 3)}


def _passes(rng, p, speeds_hz, reference, sigma, offsets_hz=None):
    """P passes of y (n, 4, 6): reference(speed + offset) + white noise sigma per coordinate."""
    out = []
    for i in range(p):
        off = 0.0 if offsets_hz is None else offsets_hz[i]
        y = np.stack([reference(s + off) for s in speeds_hz])
        y = y + sigma * (rng.standard_normal(y.shape) + 1j * rng.standard_normal(y.shape))
        out.append((TWO_PI * speeds_hz, y))
    return out


def _smooth(s_hz):
    k = np.arange(1, 5)[:, None]
    return 1e-6 * (1.0 + 0.05 * s_hz) * np.exp(1j * (0.1 * k * s_hz + np.arange(6)[None, :]))


def _learn(passes, matched, draws=4000, false_alarm=1e-2):
    mon = MonitorConfig()
    mon = dataclasses.replace(
        mon, detector=dataclasses.replace(mon.detector, false_alarm_rate=false_alarm),
        change=dataclasses.replace(mon.change, monte_carlo_draws=draws),
        # the fake predictions do not change with speed: two threshold speeds are enough
        transient=dataclasses.replace(mon.transient, threshold_speeds=2))
    return transient.learn_transient(passes, maps=FakeMaps(matched), monitor=mon, rig={},
                                     monitor_fp={}), mon


def test_floor_is_the_white_scatter_and_no_speed_scatter_without_offsets():
    rng = np.random.default_rng(1)
    sigma = 3e-8   # per real coordinate [m]
    speeds = np.linspace(35.0, 12.0, 200)
    base, _ = _learn(_passes(rng, 3, speeds, _smooth, sigma), FakeMatched(_predictions(rng)))
    # 3 x 200 windows, the median estimate: well inside 15 %
    assert np.allclose(base.floor, sigma ** 2, rtol=0.15)
    # a smooth reference and no run-to-run speed offset: nothing to explain beyond the noise
    slope = base.slope(TWO_PI * 20.0)
    assert np.all(base.speed_scatter_hz[:, None] * slope < 0.2 * sigma)


def test_speed_scatter_recovers_the_run_to_run_speed_offset_of_a_resonance():
    rng = np.random.default_rng(2)
    width = 0.3   # half-power half-width of the resonance [Hz]

    def resonant(s_hz):
        # a sharp 2X resonance at 18.5 Hz on top of the smooth content, other harmonics smooth
        y = _smooth(s_hz)
        y[1] = y[1] + 1e-5 * width / (18.5 - s_hz + 1j * width)
        return y

    offsets = rng.normal(0.0, 0.05, size=8)   # [Hz] run-to-run
    speeds = np.linspace(35.0, 12.0, 400)
    base, _ = _learn(_passes(rng, 8, speeds, resonant, 3e-8, offsets),
                     FakeMatched(_predictions(rng)))
    sample_sd = float(np.std(offsets, ddof=1))
    assert base.speed_scatter_hz[1] == pytest.approx(sample_sd, rel=0.35)
    # on the peak the scatter is the slope's, far above the noise floor; off it, the floor
    var_peak = base.change_variance(TWO_PI * 18.45)[1]
    var_off = base.change_variance(TWO_PI * 30.0)[1]
    assert np.median(var_peak) > 100 * np.median(var_off)
    assert np.allclose(var_off, base.floor[1] * (1 + 1 / 8), rtol=0.2)


def test_thresholds_are_chi_square_quantiles_for_one_element_and_many_degrees():
    rng = np.random.default_rng(3)
    speeds = np.linspace(30.0, 20.0, 2000)   # many windows: the scatter is nearly exact
    base, mon = _learn(_passes(rng, 4, speeds, _smooth, 3e-8),
                       FakeMatched(_predictions(rng, n_el=1)), draws=40000)
    assert base.floor_dof > 1000
    alpha = mon.detector.false_alarm_rate
    # hotelling: |z|^2 over 2X..4X, 36 real coordinates; glr of one element: 2 harmonics x
    # 2 complex loads = 8 real dimensions
    assert base.thresholds['hotelling'] == pytest.approx(
        scipy.stats.chi2.ppf(1 - alpha, 36), rel=0.03)
    assert base.thresholds['glr'] == pytest.approx(scipy.stats.chi2.ppf(1 - alpha, 8),
                                                   rel=0.05)


def test_healthy_windows_exceed_at_the_rate_and_a_load_is_located_at_any_speed():
    rng = np.random.default_rng(4)
    sigma = 3e-8
    speeds = np.linspace(35.0, 12.0, 300)
    pred = _predictions(rng)
    matched = FakeMatched(pred)
    base, mon = _learn(_passes(rng, 3, speeds, _smooth, sigma), matched, draws=20000,
                       false_alarm=1e-2)
    tm = transient.TransientMonitor(base, FakeMaps(matched), (2, 3, 4),
                                    ChangeSettings(evidence_windows=5))
    # healthy windows at the passes' speeds: exceedance near the 1 % rate
    test = _passes(rng, 1, speeds, _smooth, sigma)[0][1]
    hits = [tm.detect(SimpleNamespace(y=y, speed_rad_s=TWO_PI * s))[0]
            for s, y in zip(speeds, test)]
    assert np.mean(hits) < 0.04
    # a crack load at element 3 whose size and phase change from window to window (the load
    # follows the speed-dependent response): detected and located in every window
    e = 2
    for s, y in zip(speeds[::10], test[::10]):
        load = {k: 2e-7 * (rng.standard_normal(2) + 1j * rng.standard_normal(2))
                / np.linalg.norm(pred[k][e]) for k in (2, 3)}
        y = y.copy()
        for k in (2, 3):
            y[k - 1] += pred[k][e] @ load[k]
        ind = SimpleNamespace(y=y, speed_rad_s=TWO_PI * s)
        detected, _ = tm.detect(ind)
        loc = tm.locate(ind, detected)
        assert detected and loc.element == e + 1


def test_baseline_file_round_trip_and_refusals(tmp_path):
    rng = np.random.default_rng(5)
    speeds = np.linspace(35.0, 12.0, 100)
    matched = FakeMatched(_predictions(rng))
    base, _ = _learn(_passes(rng, 2, speeds, _smooth, 3e-8), matched, draws=2000)
    path = base.save(tmp_path / 'coast.json')
    again = baselines.load_baseline(path)
    assert isinstance(again, baselines.TransientBaseline)
    for w in TWO_PI * np.array([13.0, 20.0, 34.0]):
        assert np.allclose(again.reference(w), base.reference(w))
        assert np.allclose(again.change_variance(w), base.change_variance(w))
    assert again.thresholds['glr'] == base.thresholds['glr']
    assert again.in_range(TWO_PI * 20.0) and not again.in_range(TWO_PI * 36.0)
    # one pass cannot tell its scatter from the signature
    with pytest.raises(BaselineError, match='at least 2'):
        _learn(_passes(rng, 1, speeds, _smooth, 3e-8), matched)
    # passes that share no speed
    a = _passes(rng, 1, np.linspace(35, 25, 50), _smooth, 3e-8)
    b = _passes(rng, 1, np.linspace(20, 12, 50), _smooth, 3e-8)
    with pytest.raises(BaselineError, match='share no speed'):
        _learn(a + b, matched)
    # a damaged file names what is wrong
    data = path.read_text().replace('"floor_dof"', '"floor_dog"')
    (tmp_path / 'bad.json').write_text(data)
    with pytest.raises(BaselineError, match='floor_dof'):
        baselines.load_baseline(tmp_path / 'bad.json')
    # an edited file: refused by its values, or (values a machine could have) by its digest
    edits = {'thresholds': (lambda d: d['thresholds'].update(glr=1e30),
                            r'thresholds\.glr = 1e\+30, above [0-9.]+, the most the null'),
             'floor_dof': (lambda d: d.update(floor_dof=d['floor_dof'] / 10),
                           'floor_dof = [0-9.]+, its passes give'),
             'floor': (lambda d: d['floor'][1].__setitem__(0, -d['floor'][1][0]),
                       r'min\(floor\) = -'),
             'one number': (lambda d: d['floor'][1].__setitem__(0, 1.01 * d['floor'][1][0]),
                            'modified since calibration')}
    for name, (edit, match) in edits.items():
        data = json.loads(path.read_text())
        edit(data)
        (tmp_path / f'{name}.json').write_text(json.dumps(data))
        with pytest.raises(BaselineError, match=match):
            baselines.load_baseline(tmp_path / f'{name}.json')


def test_is_transient():
    assert not transient.is_transient(TWO_PI * np.array([27.0, 27.05, 26.98]))
    assert transient.is_transient(TWO_PI * np.linspace(35.0, 12.0, 10))


def test_probe_map_at_the_window_speed_gives_the_probes_own_harmonics():
    """
    The scheduled bank mapped back at each window's speed equals the probes' own 2X fit.

    The 2X (the crack's strongest harmonic) within 1 % (measured 0.1-0.3 %) on a 30 -> 24 Hz
    ramp. Not the 1X (the bank removes the known unbalance input's response) nor the 3X here:
    3 Omega sweeps towards the AMB's 70 Hz tone, a known input the bank removes too.
    """
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor import change
    from rotor_crack_monitor.core.monitor.indicators import harmonic_fit
    from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.rig import simulator
    from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile

    rig = load_rig()
    model = build_model(rig)
    mon = load_monitor()
    mon = dataclasses.replace(
        mon, candidates=(4, 8, 12, 16, 20, 24, 28, 31),
        schedule=dataclasses.replace(mon.schedule, speed_range_hz=(22.0, 31.0)),
        indicators=dataclasses.replace(mon.indicators, window_revolutions=16.0,
                                       hop_revolutions=16.0))
    offline = OfflineMonitor.build(model, mon)
    sim_cfg = simulator.load_simulation()
    settings = dataclasses.replace(sim_cfg.settings, noise_std_m=0.0)
    rec = simulator.simulate(rig, simulator.CrackSpec(16, 0.4), 8.0, sim_cfg.amb, settings,
                             speed_profile=SpeedProfile.parse('ramp:30:24:8'))
    matched = change.matched_localiser(model, offline.bank.designs, mon, 1000,
                                       float(offline.bank.designs[0].model.speed_rad_s))
    maps = transient.SpeedMaps(matched, offline.bank)
    windows = offline.windows(rec)
    assert len(windows) >= 5
    for ind in windows:
        m = (rec.t_s >= ind.t_start_s - 1e-9) & (rec.t_s <= ind.t_end_s + 1e-9)
        _, own = harmonic_fit(rec.probes_m[m], rec.shaft_angle_rad[m], 4)      # (6, 4)
        y = maps.probe_coefficients(ind)                                        # (4, 6)
        err = np.linalg.norm(y[1] - own[:, 1]) / np.linalg.norm(own[:, 1])
        assert err < 0.01, (ind.speed_rad_s / TWO_PI, err)
