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
