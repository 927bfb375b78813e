# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Nuisances of the simulated rig (core/rig/nuisances.py): each against its physics."""

import dataclasses
import json

import numpy as np
import pytest
import scipy.signal

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import from_dict
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import loads
from rotor_crack_monitor.core.rig import nuisances as nz
from rotor_crack_monitor.core.rig import simulator as rig

OFF = loads.AmbExcitation('off')


@pytest.fixture(scope='module')
def rig_cfg():
    return load_rig()


def _only(**fields):
    """Return the 'none' preset with some sections replaced."""
    return dataclasses.replace(nz.PRESETS['none'], **fields)


def _dft(y, angle, k):
    """Complex amplitude A with y ~ Re(A e^{i k phi}) over whole turns, per column."""
    return 2.0 * np.exp(-1j * k * angle) @ y / len(angle)


def test_none_is_todays_rig_bit_for_bit(rig_cfg, tmp_path):
    # a config without the nuisances section, one with `preset: none`, the preset object and
    # the default argument: identical samples (crack, AMB tone, white probe noise all on)
    base = rig.load_simulation()
    text = rig.default_simulation_path().read_text()
    cut = text[:text.index('  nuisances:')]
    path = tmp_path / 'old.yaml'
    path.write_text(cut)
    old = rig.load_simulation(path)
    assert old.nuisances == base.nuisances == nz.NuisanceSettings()
    settings = dataclasses.replace(base.settings, noise_std_m=1e-7, seed=3)
    runs = [rig.RigSimulator(rig_cfg, base.crack, base.amb, settings).advance(700),
            rig.RigSimulator(rig_cfg, old.crack, old.amb, settings, None,
                             old.nuisances).advance(700),
            rig.RigSimulator(rig_cfg, base.crack, base.amb, settings, None,
                             nz.preset('none')).advance(700)]
    for other in runs[1:]:
        for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
            np.testing.assert_array_equal(getattr(other, name), getattr(runs[0], name))


def test_typical_streaming_equals_one_shot(rig_cfg):
    cfg = rig.load_simulation()
    typ = dataclasses.replace(nz.preset('typical'), seed=11)
    one = rig.RigSimulator(rig_cfg, cfg.crack, cfg.amb, cfg.settings, None, typ).advance(900)
    sim = rig.RigSimulator(rig_cfg, cfg.crack, cfg.amb, cfg.settings, None, typ)
    joined = rig.RigRecord.concatenate([sim.advance(n) for n in (1, 0, 299, 37, 563)])
    for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
        np.testing.assert_array_equal(getattr(joined, name), getattr(one, name))


def test_runout_is_locked_to_the_angle_and_is_what_slow_roll_measures(rig_cfg):
    # Healthy rotor, runout only. At slow roll (0.25 Hz: the unbalance force is 1/11664 of
    # the one at 27 Hz) the measured 1X..4X vectors are the runout vectors of run_info (slow-roll
    # compensation, Littrell 2005), and the measured-minus-ideal signal has the same vectors
    # at 25 Hz: runout does not depend on speed.
    settings = nz.preset('typical')
    only = _only(runout=settings.runout, seed=5)
    truth = None
    for speed, tol in ((0.25, 0.03), (25.0, 1e-9)):
        sim = rig.RigSimulator(rig_cfg, None, OFF, None, speed, only)
        ideal = rig.RigSimulator(rig_cfg, None, OFF, None, speed)
        n = int(round(2 * 1000 / speed))  # two turns
        slow = speed < 1.0
        rec, ref = sim.advance(n), ideal.advance(n)
        info = json.loads(json.dumps(rig.run_info(sim)))
        rows = info['nuisance_truth']['runout']
        truth = np.array([np.array(r['real_m']) + 1j * np.array(r['imag_m']) for r in rows]).T
        y = rec.probes_m if slow else rec.probes_m - ref.probes_m
        for k in range(1, 5):
            measured = _dft(y, rec.shaft_angle_rad, k)
            err = np.abs(measured - truth[:, k - 1]) / np.abs(truth[:, k - 1])
            assert np.all(err < tol), (speed, k, err)
    # drawn amplitudes within +-30 % of nominal, phases different per probe
    pp = 2 * np.abs(truth)
    nominal = np.array(settings.runout.peak_to_peak_m)
    assert np.all(np.abs(pp / nominal - 1.0) <= 0.3 + 1e-12)
    assert np.ptp(np.angle(truth[:, 0])) > 1.0
    # the draw depends on the seed only
    again = nz.ProbeNuisances(only, 1000.0)
    np.testing.assert_array_equal(again.runout_m, truth)
    other = nz.ProbeNuisances(dataclasses.replace(only, seed=6), 1000.0)
    assert not np.allclose(other.runout_m, truth)


def test_sensitivity_scales_the_whole_gap_signal(rig_cfg):
    typical = nz.preset('typical')
    only = _only(sensitivity=typical.sensitivity, runout=typical.runout, seed=2)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4), None, None, None, only)
    ideal = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4))
    rec, ref = sim.advance(400), ideal.advance(400)
    gains = np.array(rig.run_info(sim)['nuisance_truth']['sensitivity'])
    runout = sim.probe_nuisances.runout(rec.shaft_angle_rad)
    # least-squares gain of each probe's measured signal on the true gap + runout
    target = ref.probes_m + runout
    fitted = np.sum(rec.probes_m * target, axis=0) / np.sum(target**2, axis=0)
    np.testing.assert_allclose(fitted, gains, rtol=1e-12)
    assert np.all(np.abs(gains - 1.0) <= 0.03) and np.ptp(gains) > 0.005
    # over many seeds the gains are uniform in 1 +- 3 %: std 0.03 / sqrt(3)
    many = np.concatenate([nz.ProbeNuisances(dataclasses.replace(only, seed=s),
                                             1000.0).sensitivity for s in range(400)])
    assert many.std() == pytest.approx(0.03 / np.sqrt(3.0), rel=0.06)  # 2400 draws: 1.4 % se


def test_pink_noise_psd_is_one_over_f_below_the_corner_and_white_above():
    # The stream alone at fs = 100 Hz, 2 channels, 2e4 s: Welch PSD against the slope -1
    # below the 1 Hz corner and the flat white level 2 sigma^2 / fs well above it.
    noise = nz.ProbeNoise(white_rms_m=0.3e-6, pink_corner_hz=1.0, pink_lowest_hz=1e-3)
    fs = 100.0
    stream = nz.ProbeNoiseStream(noise, fs, np.random.default_rng(4), n_channels=2)
    x = np.concatenate([stream.draw(200_000) for _ in range(10)])
    f, p = scipy.signal.welch(x, fs=fs, nperseg=2**17, axis=0)
    p = p.mean(axis=1)
    s_w = 2.0 * noise.white_rms_m**2 / fs
    # 1/f part (PSD minus the white level): slope -1 from 10 f_lo to 0.3 f_c, where the
    # total PSD is 4-100x the white level
    low = (f >= 1e-2) & (f <= 0.3)
    slope = np.polyfit(np.log(f[low]), np.log(p[low] - s_w), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.06)
    # level of the 1/f part: S_w f_c / f, so the total is S_w (1 + f_c / f) (10 % band)
    law = s_w * (1.0 + noise.pink_corner_hz / f[low])
    assert np.mean(p[low] / law) == pytest.approx(1.0, rel=0.1)
    high = (f >= 20.0) & (f <= 45.0)
    slope_high = np.polyfit(np.log(f[high]), np.log(p[high]), 1)[0]
    assert abs(slope_high) < 0.05  # flat
    white = np.sqrt(np.mean(p[high]) * fs / 2.0)
    assert white == pytest.approx(0.3e-6, rel=0.03)
    # the model PSD the module documents agrees with the estimate across the band
    band = (f >= 2e-3) & (f <= 45.0)
    ratio = p[band] / noise.psd_m2_per_hz(f[band], fs)
    assert np.exp(np.mean(np.log(ratio))) == pytest.approx(1.0, abs=0.05)


def test_noise_in_the_rig_has_the_white_rms(rig_cfg):
    typical = nz.preset('typical')
    only = _only(noise=typical.noise, seed=9)
    rec = rig.RigSimulator(rig_cfg, None, OFF, None, None, only).advance(4000)
    ref = rig.RigSimulator(rig_cfg, None, OFF).advance(4000)
    noise = rec.probes_m - ref.probes_m
    # above 20 Hz only the white part is left (the 1/f PSD is 1/20 of it at 20 Hz)
    b, a = scipy.signal.butter(4, 50.0, 'high', fs=1000.0)
    hp = scipy.signal.filtfilt(b, a, noise, axis=0)
    white = np.sqrt(np.mean(hp**2) / (1.0 - 50.0 / 500.0))  # ideal high-pass keeps 90 %
    assert white == pytest.approx(0.3e-6, rel=0.04)
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 0.06  # probes independent


def test_config_section_presets_overrides_and_strictness():
    cfg = rig.load_simulation()
    assert cfg.nuisances == nz.PRESETS['none']
    typ = from_dict(rig.SimulationConfig, {'nuisances': 'typical'}).nuisances
    assert typ == nz.PRESETS['typical']
    mixed = from_dict(rig.SimulationConfig, {'nuisances': {
        'preset': 'severe', 'seed': 4, 'noise': {'white_rms_m': 2e-6}}}).nuisances
    assert mixed.seed == 4 and mixed.noise.white_rms_m == 2e-6
    assert mixed.noise.pink_corner_hz == nz.PRESETS['severe'].noise.pink_corner_hz
    assert mixed.runout == nz.PRESETS['severe'].runout
    explicit = from_dict(rig.SimulationConfig, {'nuisances': {
        'runout': {'peak_to_peak_m': [1e-6, 0.0]}}}).nuisances
    assert explicit.runout.peak_to_peak_m == (1e-6, 0.0) and explicit.noise.is_zero
    bad = [({'nuisances': 'awful'}, "unknown preset 'awful'"),
           ({'nuisances': {'preset': 'bad'}}, 'nuisances.preset: unknown preset'),
           ({'nuisances': {'noise': {'white_rms': 1e-6}}}, 'unknown key nuisances.noise.white'),
           ({'nuisances': {'sensitivity': {'spread': -0.1}}}, 'nuisances.sensitivity.spread'),
           ({'nuisances': {'runout': {'peak_to_peak_m': [-1e-6]}}}, r'peak_to_peak_m\[0\]'),
           ({'nuisances': {'noise': {'pink_lowest_hz': 2.0}}}, 'pink_lowest_hz'),
           ({'nuisances': 3}, 'expected a preset name or a mapping')]
    for data, message in bad:
        with pytest.raises(ConfigError, match=message):
            from_dict(rig.SimulationConfig, data)


def test_rig_node_parameters_select_the_preset_and_seed():
    from rotor_crack_monitor.nodes import rig as rig_node

    p = {param.name: param.default for param in rig_node.PARAMS}
    assert rig_node.simulator_from_parameters(p).nuisances == nz.PRESETS['none']
    sim = rig_node.simulator_from_parameters({**p, 'nuisances': 'severe', 'nuisance_seed': 8})
    assert sim.nuisances == dataclasses.replace(nz.PRESETS['severe'], seed=8)
    with pytest.raises(ConfigError, match="nuisances: unknown preset 'bad'"):
        rig_node.simulator_from_parameters({**p, 'nuisances': 'bad'})


def _pp(rec, k, y=None):
    """Peak-to-peak amplitude [m] of order k per probe over whole turns."""
    y = rec.probes_m if y is None else y
    return 2.0 * np.abs(_dft(y, rec.shaft_angle_rad, k))


def test_asymmetry_2x_is_the_quasi_static_2x_of_k_phi_inverse_gravity(rig_cfg):
    # 0.5 Hz (2X at 1 Hz, 1/37 of the first critical): the response is quasi-static, so its 2X
    # is the 2X of the static solutions K(phi)^-1 g over a turn (64 direct solves), and a
    # non-breathing asymmetry has no 3X.
    from rotor_crack_monitor.core.model.assembly import build_model

    asym = nz.ShaftAsymmetry(elements=(20,), relative_difference=0.16, phase_rad=0.7)
    only = _only(asymmetry=asym)
    sim = rig.RigSimulator(rig_cfg, None, OFF, None, 0.5, only)
    rec = sim.advance(2000)  # one turn
    model = build_model(rig_cfg)
    lat = model.lateral_dofs
    k0 = model.stiffness[np.ix_(lat, lat)]
    g = model.gravity_force[lat]
    c = model.probe_selection[:, lat]
    block = sim.asymmetry[0]
    phis = 2 * np.pi * np.arange(64) / 64
    static = np.zeros((64, 6))
    for i, phi in enumerate(phis):
        k = k0.copy()
        k[np.ix_(block.lateral_index, block.lateral_index)] -= block.loss(phi)
        static[i] = c @ np.linalg.solve(k, g)
    two_static = _dft(static, phis, 2)
    two_sim = _dft(rec.probes_m, rec.shaft_angle_rad, 2)
    np.testing.assert_allclose(two_sim, two_static, rtol=0.01)
    assert np.all(np.abs(_dft(rec.probes_m, rec.shaft_angle_rad, 3)) < 1e-3 * np.abs(two_sim))


def test_asymmetry_preset_magnitudes_at_27_hz(rig_cfg):
    # typical about 0.5 um pp of 2X at the probes, severe about 2 um pp (crack of 40 %: 1.2-3.2)
    ideal = rig.RigSimulator(rig_cfg, None, OFF, None, 27.0).advance(1000)
    for name, target in (('typical', 0.5e-6), ('severe', 2.0e-6)):
        only = _only(asymmetry=nz.preset(name).asymmetry)
        rec = rig.RigSimulator(rig_cfg, None, OFF, None, 27.0, only).advance(1000)
        two = _pp(rec, 2, rec.probes_m - ideal.probes_m)
        assert 0.8 * target < two.max() < 1.25 * target, (name, two)


def test_asymmetry_integration_is_second_order(rig_cfg):
    # Newmark with the asymmetry block: the 2X error against a dt/8 reference falls 4x per
    # halving of dt (order 2), like the crack's (test_integrate)
    asym = nz.ShaftAsymmetry(elements=(20,), relative_difference=0.16, phase_rad=0.7)
    only = _only(asymmetry=asym)
    crack = rig.CrackSpec(16, 0.3)
    twos = {}
    for dt in (5e-4, 2.5e-4, 1.25e-4, 6.25e-5):
        settings = rig.SimulationSettings(integration_step_s=dt, sample_rate_hz=1000.0)
        rec = rig.RigSimulator(rig_cfg, crack, OFF, settings, 25.0, only).advance(400)
        twos[dt] = _dft(rec.probes_m[200:], rec.shaft_angle_rad[200:], 2)
    ref = twos[6.25e-5]
    errs = [np.abs(twos[dt] - ref).max() for dt in (5e-4, 2.5e-4, 1.25e-4)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.8), orders


def test_misalignment_response_is_the_frequency_response_at_1x_and_2x(rig_cfg):
    from rotor_crack_monitor.core.model import analysis
    from rotor_crack_monitor.core.model.assembly import build_model

    mis = nz.preset('typical').misalignment
    only = _only(misalignment=mis)
    speed = 25.0
    rec = rig.RigSimulator(rig_cfg, None, OFF, None, speed, only).advance(1000)
    ref = rig.RigSimulator(rig_cfg, None, OFF, None, speed).advance(1000)
    model = build_model(rig_cfg.with_speed(speed))
    h = analysis.frequency_response(model, [speed, 2 * speed], model.force_selection(mis.node),
                                    model.probe_selection, 2 * np.pi * speed)
    f = mis.phasors()
    for k in (1, 2):
        expected = h[k - 1] @ f[k - 1]
        measured = _dft(rec.probes_m - ref.probes_m, rec.shaft_angle_rad, k)
        np.testing.assert_allclose(measured, expected, rtol=2e-3)


def test_ou_process_statistics():
    # stationary std and correlation time of the process alone over 1e6 s (3333 T): standard
    # errors ~1.2 % (std) and ~0.02 (correlation at lag T); tolerances are 4 of them
    ou = nz.OrnsteinUhlenbeck([0.1, np.deg2rad(5.0)], 300.0, 1.0, np.random.default_rng(1))
    x = np.concatenate([ou.draw(100_000) for _ in range(10)])
    np.testing.assert_allclose(x.std(axis=0), [0.1, np.deg2rad(5.0)], rtol=0.05)
    for j in range(2):
        z = x[:, j] - x[:, j].mean()
        rho = np.dot(z[:-300], z[300:]) / np.dot(z, z)
        assert rho == pytest.approx(np.exp(-1.0), abs=0.08)
        rho1 = np.dot(z[:-1], z[1:]) / np.dot(z, z)
        assert -1.0 / np.log(rho1) == pytest.approx(300.0, rel=0.1)
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.1


def test_unbalance_force_follows_the_drift(rig_cfg):
    # A larger, faster drift than the presets' (T = 60 s, 30 % and 0.3 rad): the 1X at the
    # probes in windows of 0.2 s is H(1X) m e Omega^2 (1 + dm) e^{i dp}, dm and dp re-drawn
    # from the seed's stream (an OU drawn every 1 s, a C1 spline in between). Quasi-steady:
    # the rotor lags the drifting force a little.
    from rotor_crack_monitor.core.model import analysis
    from rotor_crack_monitor.core.model.assembly import build_model

    drift = nz.UnbalanceDrift(magnitude_std=0.3, phase_std_rad=0.3, time_constant_s=60.0)
    only = _only(unbalance_drift=drift, seed=21)
    speed = 25.0
    rec = rig.RigSimulator(rig_cfg, None, OFF, None, speed, only).advance(20000)
    ref = rig.RigSimulator(rig_cfg, None, OFF, None, speed).advance(200)
    replica = nz.KnottedProcess(nz.OrnsteinUhlenbeck(
        [0.3, 0.3], 60.0, drift.update_period_s, nz.streams(21)[nz.STREAM_DRIFT]), 1000)
    d = replica.values(0, 20000)
    factor = (1.0 + d[:, 0]) * np.exp(1j * d[:, 1])
    assert np.ptp(np.abs(factor)) > 0.1  # the drift is visible
    nominal = _dft(ref.probes_m, ref.shaft_angle_rad, 1)  # 1X of the undrifted unbalance
    model = build_model(rig_cfg.with_speed(speed))
    h = analysis.frequency_response(model, [speed], model.disk_selection,
                                    model.probe_selection, 2 * np.pi * speed)[0]
    me = model.unbalance_mass_eccentricity_kg_m * (2 * np.pi * speed)**2
    np.testing.assert_allclose(nominal, h @ (me * np.array([1.0, -1j])), rtol=2e-3)
    errs, ones, expected = [], [], []
    for start in range(0, 20000, 200):
        w = slice(start, start + 200)
        ones.append(_dft(rec.probes_m[w], rec.shaft_angle_rad[w], 1))
        expected.append(nominal * factor[w].mean())
        errs.append(np.abs(ones[-1] - expected[-1]).max() / np.abs(nominal).max())
    assert max(errs) < 0.03, errs
    ones, expected = np.array(ones), np.array(expected)
    assert np.ptp(np.abs(expected[:, 2])) / np.abs(nominal[2]) > 0.15
    assert np.corrcoef(np.abs(ones[:, 2]), np.abs(expected[:, 2]))[0, 1] > 0.95
    assert np.corrcoef(np.angle(ones[:, 2]), np.angle(expected[:, 2]))[0, 1] > 0.95


def test_speed_jitter_angle_is_the_integral_of_the_published_speed(rig_cfg):
    import scipy.integrate

    typical = nz.preset('typical')
    only = _only(speed_jitter=typical.speed_jitter, seed=4)
    cfg = rig.load_simulation()
    sim = rig.RigSimulator(rig_cfg, cfg.crack, cfg.amb, cfg.settings, None, only)
    rec = rig.RigRecord.concatenate([sim.advance(n) for n in (700, 1300)])
    angle = scipy.integrate.cumulative_trapezoid(rec.shaft_speed_rad_s, rec.t_s, initial=0.0)
    np.testing.assert_allclose(rec.shaft_angle_rad, angle, rtol=0, atol=1e-10)
    rel = rec.shaft_speed_rad_s / (2 * np.pi * 27.0) - 1.0
    assert 0.0 < np.ptp(rel) and np.all(np.abs(rel) < 6e-3)
    # the process alone: std 0.1 %, T = 20 s (1e5 s long draw, 2500 T: std se ~1.4 %)
    ou = nz.OrnsteinUhlenbeck([1e-3], 20.0, 0.1, np.random.default_rng(3))
    x = ou.draw(1_000_000)[:, 0]
    assert x.std() == pytest.approx(1e-3, rel=0.06)
    z = x - x.mean()
    assert np.dot(z[:-200], z[200:]) / np.dot(z, z) == pytest.approx(np.exp(-1.0), abs=0.08)


def _windowed_1x_against_frequency_response(rig_cfg, nuisances, gyro_at_set):
    """
    Return (window speeds [rad/s], relative 1X errors [-]) of a 12 s, 25 Hz healthy run.

    Over 0.2 s windows after 2 s: the probes' 1X against H(Omega) m e Omega^2 at the window's
    mean published speed, the gyroscopic matrix at the set 25 Hz (`gyro_at_set`) or at Omega.
    """
    from rotor_crack_monitor.core.model import analysis
    from rotor_crack_monitor.core.model.assembly import build_model

    rec = rig.RigSimulator(rig_cfg, None, OFF, None, 25.0, nuisances).advance(12000)
    model = build_model(rig_cfg.with_speed(25.0))
    me = model.unbalance_mass_eccentricity_kg_m
    speeds, errs = [], []
    for start in range(2000, 12000, 200):
        w = slice(start, start + 200)
        omega = rec.shaft_speed_rad_s[w].mean()
        speeds.append(omega)
        y = rec.probes_m[w] - rec.probes_m[w].mean(axis=0)
        # whole turns are not whole windows any more: least squares on cos/sin of the angle
        phi = rec.shaft_angle_rad[w]
        basis = np.stack([np.cos(phi), np.sin(phi), np.ones_like(phi)], axis=1)
        coef = np.linalg.lstsq(basis, y, rcond=None)[0]
        one = coef[0] - 1j * coef[1]
        h = analysis.frequency_response(model, [omega / (2 * np.pi)], model.disk_selection,
                                        model.probe_selection,
                                        2 * np.pi * 25.0 if gyro_at_set else omega)[0]
        expected = h @ (me * omega**2 * np.array([1.0, -1j]))
        errs.append(np.abs(one - expected).max() / np.abs(expected).max())
    return speeds, errs


def test_speed_jitter_unbalance_uses_the_instantaneous_speed(rig_cfg):
    # A large wander (3 %, T = 10 s) for the test: the 1X at the probes over 0.2 s windows
    # is H(Omega) m e Omega^2 at the window's mean published speed (frequency response with
    # the gyroscopic matrix at the set speed, as the rig keeps it).
    only = _only(speed_jitter=nz.SpeedJitter(relative_std=0.03, time_constant_s=10.0), seed=2)
    speeds, errs = _windowed_1x_against_frequency_response(rig_cfg, only, gyro_at_set=True)
    assert np.ptp(speeds) / (2 * np.pi * 25.0) > 0.01
    assert max(errs) < 0.02, max(errs)


def test_crack_growth_2x_matches_constant_depth_runs(rig_cfg):
    # 0.2 -> 0.4 over 8 s, stiffness recomputed every 0.2 s (a whole number of 25 Hz turns):
    # the 2X over the growth interval around t equals the 2X of a steady constant-depth run at
    # depth_at(t) within 3 % (the depth steps of 0.005 leave small transients).
    growth = rig.CrackGrowth(final_depth=0.4, duration_s=8.0, interval_s=0.2)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.2), OFF, None, 25.0, None, growth)
    rec = sim.advance(8000)
    assert sim.depth_at(0.0) == pytest.approx(0.2 + 0.2 * 0.1 / 8.0)
    assert sim.depth_at(8.0) == 0.4 and sim.depth_at(7.99) < 0.4
    np.testing.assert_allclose(sim.depth_at(rec.t_s[::200] + 0.1),
                               0.2 + 0.2 * (rec.t_s[::200] + 0.1) / 8.0, rtol=1e-12)
    info = rig.run_info(sim)['crack_growth']
    assert info['final_depth'] == 0.4 and info['initial_depth'] == 0.2
    for t in (2.0, 5.0, 7.6):
        k = int(round(t * 1000))
        w = slice(k, k + 200)
        two = _dft(rec.probes_m[w], rec.shaft_angle_rad[w], 2)
        depth = sim.depth_at(t + 0.1)
        const = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, depth), OFF, None, 25.0).advance(200)
        ref = _dft(const.probes_m, const.shaft_angle_rad, 2)
        assert np.abs(two - ref).max() < 0.03 * np.abs(ref).max(), (t, two, ref)
    # the 2X grows: the last interval's 2X is well above the first's
    first = np.abs(_dft(rec.probes_m[:200], rec.shaft_angle_rad[:200], 2)).max()
    last = np.abs(_dft(rec.probes_m[-200:], rec.shaft_angle_rad[-200:], 2)).max()
    assert last > 2.0 * first


def test_crack_growth_streaming_equals_one_shot_and_errors(rig_cfg):
    growth = rig.CrackGrowth(final_depth=0.4, duration_s=1.0)
    typ = nz.preset('typical')
    one = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.0), None, None, None, typ,
                           growth).advance(1000)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.0), None, None, None, typ, growth)
    joined = rig.RigRecord.concatenate([sim.advance(n) for n in (33, 250, 17, 700)])
    np.testing.assert_array_equal(joined.probes_m, one.probes_m)
    np.testing.assert_array_equal(joined.shaft_speed_rad_s, one.shaft_speed_rad_s)
    with pytest.raises(ConfigError, match='duration'):
        rig.CrackGrowth(final_depth=0.3, duration_s=0.0)
    with pytest.raises(ConfigError, match='crack_depth_final'):
        rig.CrackGrowth(final_depth=0.7, duration_s=1.0)
    with pytest.raises(ConfigError, match='interval_s'):
        rig.RigSimulator(rig_cfg, None, None, None, None, None,
                         rig.CrackGrowth(0.3, 1.0, interval_s=0.00025))
    from rotor_crack_monitor.nodes import rig as rig_node

    p = {param.name: param.default for param in rig_node.PARAMS}
    with pytest.raises(ConfigError, match='duration_s, which must then be > 0'):
        rig_node.simulator_from_parameters({**p, 'crack_depth_final': 0.3})
    sim = rig_node.simulator_from_parameters({**p, 'crack_depth_final': 0.3,
                                              'duration_s': 5.0})
    assert sim.growth == rig.CrackGrowth(0.3, 5.0)


# -- the plant preset (issue 22 item 6): load, gain drift, thermal bow --------------------------

def test_plant_is_typical_plus_the_moving_operating_point():
    plant, typical = nz.PRESETS['plant'], nz.PRESETS['typical']
    for f in dataclasses.fields(typical):
        if f.name not in ('load', 'gain_drift', 'thermal_bow'):
            assert getattr(plant, f.name) == getattr(typical, f.name), f.name
    assert typical.load.is_zero and typical.gain_drift.is_zero and typical.thermal_bow.is_zero
    assert not (plant.load.is_zero or plant.gain_drift.is_zero or plant.thermal_bow.is_zero)
    # the numbers of docs/nuisances.md: +-2 % speed, +-3 % gains over 4 h, 20 % bow
    lo, hi = plant.load.speed_factor([plant.load.half_range, -plant.load.half_range]) - 1.0
    assert (lo, hi) == pytest.approx((-0.04 * 0.5 / 0.98, 0.04 * 0.5 / 0.98), rel=1e-12)
    assert plant.gain_drift.amplitude == 0.03 and plant.gain_drift.period_s == 14400.0
    np.testing.assert_allclose(plant.load.misalignment_factor([-0.5, 0.5]), [0.5, 1.5])
    # YAML: the name, and fields over it; strict
    assert from_dict(rig.SimulationConfig, {'nuisances': 'plant'}).nuisances == plant
    mixed = from_dict(rig.SimulationConfig, {'nuisances': {
        'preset': 'plant', 'load': {'half_range': 0.2}, 'thermal_bow': {
            'time_constant_s': 1800.0}}}).nuisances
    assert mixed.load.half_range == 0.2 and mixed.load.rated_slip == plant.load.rated_slip
    assert mixed.thermal_bow.time_constant_s == 1800.0 and mixed.runout == plant.runout
    bad = [({'load': {'half_range': 0.6}}, 'half_range: 0.6 is above mean'),
           ({'load': {'rated_slip': 0.3}}, 'nuisances.load.rated_slip'),
           ({'load': {'mean': 0.0}}, 'nuisances.load.mean'),
           ({'load': {'update_period_s': 0.0}}, 'nuisances.load.update_period_s'),
           ({'load': {'misalignment_torque_share': 1.5}}, 'misalignment_torque_share'),
           ({'gain_drift': {'amplitude': -0.01}}, 'nuisances.gain_drift.amplitude'),
           ({'gain_drift': {'period_s': 0.0}}, 'nuisances.gain_drift.period_s'),
           ({'gain_drift': {'lag_spread_rad': 7.0}}, 'nuisances.gain_drift.lag_spread_rad'),
           ({'thermal_bow': {'relative_force': 2.0}}, 'nuisances.thermal_bow.relative_force'),
           ({'thermal_bow': {'time_constant_s': -1.0}}, 'thermal_bow.time_constant_s'),
           ({'thermal_bow': {'tau_s': 1.0}}, 'unknown key nuisances.thermal_bow.tau_s')]
    for data, message in bad:
        with pytest.raises(ConfigError, match=message):
            from_dict(rig.SimulationConfig, {'nuisances': {'preset': 'plant', **data}})


def test_cli_presets_are_the_presets():
    import argparse

    from rotor_crack_monitor.benchmarks import graph
    from rotor_crack_monitor.commands import simulate

    for module, extra in ((simulate, ()), (graph, ('',))):
        parser = argparse.ArgumentParser()
        module.add_arguments(parser)
        action = next(a for a in parser._actions if a.dest == 'nuisances')
        assert tuple(action.choices) == extra + tuple(nz.PRESETS)


def test_gain_drift_is_its_closed_form_in_the_rig(rig_cfg):
    # A 1 s temperature "cycle" so that 2 s of rig show two periods: measured / (ideal gap +
    # runout) per sample = g_p (1 + A_p sin(2 pi t / P + theta - lambda_p)), every number taken
    # from run_info (the drawn truth), not from the code that applies it.
    typical = nz.preset('typical')
    drift = nz.ProbeGainDrift(amplitude=0.03, amplitude_spread=0.5, period_s=1.0,
                              lag_spread_rad=0.5 * np.pi)
    only = _only(sensitivity=typical.sensitivity, runout=typical.runout, gain_drift=drift,
                 seed=7, machine_seed=3)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4), None, None, None, only)
    rec = sim.advance(2000)
    ref = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4)).advance(2000)
    truth = json.loads(json.dumps(rig.run_info(sim)))['nuisance_truth']
    target = ref.probes_m + sim.probe_nuisances.runout(rec.shaft_angle_rad)
    a, lag = np.array(truth['gain_drift_amplitude']), np.array(truth['gain_drift_lag_rad'])
    gain = np.array(truth['sensitivity']) * (1.0 + a * np.sin(
        2 * np.pi * rec.t_s[:, None] / truth['gain_drift_period_s']
        + truth['gain_drift_phase_rad'] - lag))
    np.testing.assert_allclose(rec.probes_m, gain * target, rtol=1e-12, atol=1e-18)
    assert np.all((a >= 0.015 - 1e-15) & (a <= 0.03)) and np.ptp(a) > 1e-3
    assert np.all((lag >= 0.0) & (lag <= 0.5 * np.pi)) and np.ptp(lag) > 0.1
    # the machine owns A_p and lambda_p, the run the phase theta
    other_run = nz.ProbeNuisances(dataclasses.replace(only, seed=8), 1000.0)
    np.testing.assert_array_equal(other_run.gain_drift_amplitude, a)
    np.testing.assert_array_equal(other_run.gain_drift_lag_rad, lag)
    assert other_run.gain_drift_phase_rad != truth['gain_drift_phase_rad']


def test_plant_gain_drift_amplitude_and_period_over_hours():
    # The preset's gains alone over 3 cycles (12 h, one value per 10 s): a least-squares fit of
    # 1 + c cos + s sin at the frequency 1/P leaves no residual, its amplitude is each A_p
    # (1.5-3 %), so the gain stays within 1 +- 3 % of g_p; a period later it repeats.
    plant = dataclasses.replace(nz.preset('plant'), seed=4, machine_seed=11)
    pn = nz.ProbeNuisances(plant, 1000.0)
    t = np.arange(0.0, 3 * 14400.0, 10.0)
    rel = pn.gains(t) / pn.sensitivity - 1.0
    w = 2 * np.pi * t / 14400.0
    basis = np.stack([np.cos(w), np.sin(w)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, rel, rcond=None)
    np.testing.assert_allclose(basis @ coef, rel, atol=1e-14)
    np.testing.assert_allclose(np.hypot(*coef), pn.gain_drift_amplitude, rtol=1e-12)
    assert np.all(np.abs(rel).max(axis=0) <= 0.03) and np.abs(rel).max() > 0.025
    assert np.all(pn.gain_drift_amplitude >= 0.015)
    np.testing.assert_allclose(pn.gains(t[:100] + 14400.0), pn.gains(t[:100]), rtol=1e-12)


def _load_replica(settings, seed, n, fs=1000.0):
    """Return the load change dL of samples 0..n-1, re-drawn from the seed's load stream."""
    knots = nz.UniformKnots(settings.half_range, nz.streams(seed)[nz.STREAM_LOAD])
    return nz.KnottedProcess(knots, int(round(settings.update_period_s * fs))).values(0, n)[:, 0]


def test_load_speed_is_the_slip_law_and_the_angle_its_integral(rig_cfg):
    import scipy.integrate

    load = nz.LoadProfile(half_range=0.5, mean=0.5, update_period_s=1.0, rated_slip=0.04)
    only = _only(load=load, seed=6)
    cfg = rig.load_simulation()
    sim = rig.RigSimulator(rig_cfg, cfg.crack, cfg.amb, cfg.settings, None, only)
    rec = rig.RigRecord.concatenate([sim.advance(n) for n in (700, 2300, 1000)])
    angle = scipy.integrate.cumulative_trapezoid(rec.shaft_speed_rad_s, rec.t_s, initial=0.0)
    np.testing.assert_allclose(rec.shaft_angle_rad, angle, rtol=0, atol=1e-10)
    # speed = Omega_set (1 - s (L0 + dL)) / (1 - s L0), dL re-drawn from the seed
    d_load = _load_replica(load, 6, 4000)
    assert np.all(np.abs(d_load) <= 0.5) and np.ptp(d_load) > 0.1
    omega = 2 * np.pi * 27.0 * (1.0 - 0.04 * (0.5 + d_load)) / (1.0 - 0.04 * 0.5)
    np.testing.assert_allclose(rec.shaft_speed_rad_s, omega, rtol=1e-13)
    rel = rec.shaft_speed_rad_s / (2 * np.pi * 27.0) - 1.0
    assert np.all(np.abs(rel) <= 0.02 / 0.98 + 1e-15) and np.ptp(rel) > 0.003
    # the preset over an hour: the load process alone keeps the speed inside +-2.04 % and
    # uses most of it
    plant = nz.preset('plant').load
    rel = plant.speed_factor(_load_replica(plant, 1, 3_600_000)[::100]) - 1.0
    assert np.abs(rel).max() <= 0.02 / 0.98 + 1e-15 and np.ptp(rel) > 0.03


def test_load_speed_unbalance_response_is_the_frequency_response_at_the_speed(rig_cfg):
    # The load moves the speed by up to +-5 % (slip 10 %, new set point every 3 s): the 1X over
    # 0.2 s windows is H(Omega) m e Omega^2 at the window's speed with the gyroscopic matrix at
    # that speed too (the set speed, which G follows, carries the load's factor).
    load = nz.LoadProfile(half_range=0.5, mean=0.5, update_period_s=3.0, rated_slip=0.1,
                          misalignment_torque_share=0.0)
    only = _only(load=load, seed=3)
    speeds, errs = _windowed_1x_against_frequency_response(rig_cfg, only, gyro_at_set=False)
    assert np.ptp(speeds) / (2 * np.pi * 25.0) > 0.03
    assert max(errs) < 0.02, max(errs)


def test_misalignment_force_follows_the_load(rig_cfg):
    # Constant speed (slip 0), the load changing every 2 s: the 2X of (rig - rig without the
    # misalignment) over 0.2 s windows is H(2X) F2 (1 + share dL / L0), dL re-drawn from the
    # seed (quasi-steady: the rotor lags the slowly moving force a little).
    from rotor_crack_monitor.core.model import analysis
    from rotor_crack_monitor.core.model.assembly import build_model

    mis = nz.preset('typical').misalignment
    load = nz.LoadProfile(half_range=0.5, mean=0.5, update_period_s=2.0, rated_slip=0.0,
                          misalignment_torque_share=0.5)
    speed = 25.0
    rec = rig.RigSimulator(rig_cfg, None, OFF, None, speed,
                           _only(misalignment=mis, load=load, seed=5)).advance(10000)
    ref = rig.RigSimulator(rig_cfg, None, OFF, None, speed, _only(load=load, seed=5))
    ref = ref.advance(10000)
    np.testing.assert_array_equal(rec.shaft_angle_rad, ref.shaft_angle_rad)
    model = build_model(rig_cfg.with_speed(speed))
    h = analysis.frequency_response(model, [2 * speed], model.force_selection(mis.node),
                                    model.probe_selection, 2 * np.pi * speed)[0]
    nominal = h @ mis.phasors()[1]
    factor = 1.0 + 0.5 * _load_replica(load, 5, 10000) / 0.5
    assert np.ptp(factor) > 0.5
    errs = []
    for start in range(1000, 10000, 200):
        w = slice(start, start + 200)
        two = _dft(rec.probes_m[w] - ref.probes_m[w], rec.shaft_angle_rad[w], 2)
        errs.append(np.abs(two - nominal * factor[w].mean()).max() / np.abs(nominal).max())
    assert max(errs) < 0.03, max(errs)


def test_thermal_bow_1x_grows_with_the_thermal_time_constant(rig_cfg):
    # tau = 2 s for the test: the 1X of (rig - rig without the bow) over 0.2 s windows is
    # H(1X) r m e Omega^2 (1 - e^{-t/tau}) e^{i (u + bow phase)} [1, -i], the growth averaged
    # over the window; none at t = 0 (the record starts at start-up).
    from rotor_crack_monitor.core.model import analysis
    from rotor_crack_monitor.core.model.assembly import build_model

    bow = nz.ThermalBow(relative_force=0.2, phase_rad=2.0, time_constant_s=2.0)
    speed = 25.0
    rec = rig.RigSimulator(rig_cfg, None, OFF, None, speed, _only(thermal_bow=bow)).advance(8000)
    ref = rig.RigSimulator(rig_cfg, None, OFF, None, speed).advance(8000)
    model = build_model(rig_cfg.with_speed(speed))
    omega = 2 * np.pi * speed
    h = analysis.frequency_response(model, [speed], model.disk_selection,
                                    model.probe_selection, omega)[0]
    unbalance = h @ (model.unbalance_mass_eccentricity_kg_m * omega**2
                     * np.exp(1j * model.unbalance_phase_rad) * np.array([1.0, -1j]))
    final = 0.2 * np.exp(2.0j) * unbalance
    errs = []
    for start in range(0, 8000, 200):
        w = slice(start, start + 200)
        one = _dft(rec.probes_m[w] - ref.probes_m[w], rec.shaft_angle_rad[w], 1)
        growth = np.mean(1.0 - np.exp(-rec.t_s[w] / 2.0))
        errs.append(np.abs(one - final * growth).max() / np.abs(final).max())
    assert max(errs[5:]) < 0.03, errs
    assert np.abs(rec.probes_m[0] - ref.probes_m[0]).max() < 1e-12
    # the final bow changes the unbalance's 1X by 20 % at the probes
    np.testing.assert_allclose(np.abs(final) / np.abs(unbalance), 0.2, rtol=1e-12)


def test_plant_streaming_equals_one_shot_and_the_seed_decides(rig_cfg):
    growth = rig.CrackGrowth(final_depth=0.4, duration_s=2.0)
    plant = dataclasses.replace(nz.preset('plant'), seed=11, machine_seed=2)
    load = dataclasses.replace(plant.load, update_period_s=0.5)   # a few knots in 1.5 s
    plant = dataclasses.replace(plant, load=load)
    crack = rig.CrackSpec(16, 0.0)
    one = rig.RigSimulator(rig_cfg, crack, None, None, None, plant, growth).advance(1500)
    sim = rig.RigSimulator(rig_cfg, crack, None, None, None, plant, growth)
    joined = rig.RigRecord.concatenate([sim.advance(n) for n in (1, 0, 499, 37, 963)])
    for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
        np.testing.assert_array_equal(getattr(joined, name), getattr(one, name))
    other = rig.RigSimulator(rig_cfg, crack, None, None, None,
                             dataclasses.replace(plant, seed=12), growth).advance(1500)
    assert not np.allclose(other.shaft_speed_rad_s, one.shaft_speed_rad_s)
    # the load's draws do not depend on the other nuisances: the speed of the load alone times
    # the jitter of the jitter alone is the plant's speed
    alone = rig.RigSimulator(rig_cfg, crack, None, None, None,
                             _only(load=load, seed=11)).advance(1500)
    jitter = rig.RigSimulator(rig_cfg, crack, None, None, None,
                              _only(speed_jitter=plant.speed_jitter, seed=11)).advance(1500)
    np.testing.assert_allclose(one.shaft_speed_rad_s,
                               alone.shaft_speed_rad_s * jitter.shaft_speed_rad_s
                               / (2 * np.pi * 27.0), rtol=1e-13)
    with pytest.raises(ConfigError, match='nuisances.load.update_period_s'):
        rig.RigSimulator(rig_cfg, None, None, None, None, _only(
            load=dataclasses.replace(load, update_period_s=0.00025)))
