# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""RigSimulator: streaming, decimation, noise, configuration, starts, a quasi-static FE check."""

import dataclasses

import numpy as np
import pytest

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import from_dict
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import crack
from rotor_crack_monitor.core.rig import loads
from rotor_crack_monitor.core.rig import simulator as rig


@pytest.fixture(scope='module')
def rig_cfg():
    return load_rig()


def test_streaming_equals_one_shot(rig_cfg):
    settings = rig.SimulationSettings(noise_std_m=1e-6, seed=7)
    amb = loads.AmbExcitation('sine', 10.0, 70.0, 0.0, 'rotating')
    one = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4), amb, settings).advance(1000)
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4), amb, settings)
    blocks = [sim.advance(n) for n in (1, 7, 0, 333, 659)]
    joined = rig.RigRecord.concatenate(blocks)
    for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
        np.testing.assert_array_equal(getattr(joined, name), getattr(one, name))
    assert sim.sample_index == 1000 and sim.time_s == pytest.approx(1.0)


def test_record_contents(rig_cfg):
    sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(depth=0.0),
                           loads.AmbExcitation('sine', 10.0, 70.0, 0.0, 'x'),
                           speed_hz=20.0)
    rec = sim.advance(500)
    np.testing.assert_allclose(rec.t_s, np.arange(500) / 1000.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.shaft_angle_rad, 2 * np.pi * 20.0 * rec.t_s)
    assert np.all(rec.shaft_speed_rad_s == 2 * np.pi * 20.0)
    np.testing.assert_allclose(rec.amb_force_n[:, 0], 10.0 * np.cos(2 * np.pi * 70.0 * rec.t_s),
                               atol=1e-12)
    assert np.all(rec.amb_force_n[:, 1] == 0.0)
    # probes are the model's probe DOFs: the mean vertical probe reading is the static sag
    model = build_model(rig_cfg.with_speed(20.0))
    lat = model.lateral_dofs
    static = np.zeros(model.n_dof)
    static[lat] = np.linalg.solve(model.stiffness[np.ix_(lat, lat)], model.gravity_force[lat])
    sag = model.probe_selection @ static
    assert np.all(sag[1::2] < 0)
    np.testing.assert_allclose(rec.probes_m[:, 1::2].mean(axis=0), sag[1::2], rtol=0.02)


def test_noise_reproducible_and_white(rig_cfg):
    base = rig.SimulationSettings()
    quiet = rig.RigSimulator(rig_cfg, None, None, base).advance(2000)
    noisy = [rig.RigSimulator(rig_cfg, None, None,
                              dataclasses.replace(base, noise_std_m=2e-6, seed=s)).advance(2000)
             for s in (3, 3, 4)]
    np.testing.assert_array_equal(noisy[0].probes_m, noisy[1].probes_m)
    assert not np.array_equal(noisy[0].probes_m, noisy[2].probes_m)
    noise = noisy[0].probes_m - quiet.probes_m
    assert noise.std() == pytest.approx(2e-6, rel=0.03)
    assert abs(np.corrcoef(noise[:-1, 0], noise[1:, 0])[0, 1]) < 0.08


def test_decimation_must_be_an_integer():
    assert rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=2500.0).decimation == 4
    with pytest.raises(ConfigError, match='not an integer fraction'):
        rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=3000.0)
    with pytest.raises(ConfigError, match='not an integer fraction'):
        rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=20000.0)


def test_simulation_config_loading_is_strict(rig_cfg):
    cfg = rig.load_simulation()
    assert cfg.crack == rig.CrackSpec(16, 0.4, 0.0, 'compliance')
    assert cfg.settings.integration_step_s == 1e-4 and cfg.settings.sample_rate_hz == 1000.0
    good = {'crack': {'element': 5, 'depth': 0.2}, 'amb': {'waveform': 'multisine', 'tones': [
        {'amplitude_n': 3.0, 'frequency_hz': 40.0, 'direction': 'y'}]}}
    parsed = from_dict(rig.SimulationConfig, good)
    assert parsed.amb.active_tones()[0] == loads.AmbTone(3.0, 40.0, 0.0, 'y')
    bad = [({'crack': {'depth': 0.6}}, 'crack.depth'),
           ({'crack': {'route': 'x'}}, 'route'),
           ({'crack': {'elemnt': 3}}, 'unknown key crack.elemnt'),
           ({'amb': {'waveform': 'chirp'}}, 'waveform'),
           ({'amb': {'waveform': 'multisine'}}, 'tones'),
           ({'amb': {'direction': 'z'}}, 'direction'),
           ({'settings': {'start': 'warm'}}, 'start'),
           ({'settings': {'noise_std_m': -1.0}}, 'noise_std_m')]
    for data, message in bad:
        with pytest.raises(ConfigError, match=message):
            from_dict(rig.SimulationConfig, data)
    with pytest.raises(ConfigError, match='crack.element: 32 is not on the shaft'):
        rig.RigSimulator(rig_cfg, rig.CrackSpec(element=32))


def test_steady_start_has_no_transient_but_rest_start_has(rig_cfg):
    amb = loads.AmbExcitation('off')
    recs = {}
    for start in ('steady', 'rest', 'static'):
        settings = rig.SimulationSettings(start=start)
        sim = rig.RigSimulator(rig_cfg, rig.CrackSpec(16, 0.4), amb, settings)
        recs[start] = sim.advance(1000)
    ref = sim.steady_state().displacement(recs['steady'].t_s)[:, sim._probe_index]
    scale = np.ptp(ref, axis=0)
    assert np.max(np.abs(recs['steady'].probes_m - ref).max(axis=0) / scale) < 1e-3
    for start in ('rest', 'static'):
        assert np.max(np.abs(recs[start].probes_m - ref).max(axis=0) / scale) > 0.1
    static = np.linalg.solve(sim.integrator.stiffness_at(0.0), sim.loads.gravity[sim._lat])
    np.testing.assert_allclose(recs['static'].probes_m[0], static[sim._probe_index], rtol=1e-12)


def test_quasi_static_fe_harmonics_of_a_one_direction_crack(rig_cfg):
    # Whole rig, very slow rotation: K(phi)^-1 F_gravity over a turn. A small crack weakening
    # only the depth direction gives x probes 1X:2X:3X = 1/2:1:1/2 and y 3/2:1:1/2 at first
    # order (the Jeffcott result of test_crack mapped to the FE model).
    model = build_model(rig_cfg)
    ck = crack.crack_stiffness(model, 16, 0.05)
    sec, length = model.element_section(16), model.element_length_m
    kc12 = (elements.shaft_element_stiffness(sec, length)
            - elements.shaft_element_stiffness(
                sec, length, second_moment_yz_m4=sec.second_moment_m4 - ck.loss_parallel_m4))
    lat8 = crack.LATERAL_LOCAL
    ck = dataclasses.replace(ck, kc12=kc12, kc8=kc12[np.ix_(lat8, lat8)])
    lat = model.lateral_dofs
    k0 = model.stiffness[np.ix_(lat, lat)]
    g = model.gravity_force[lat]
    c = model.probe_selection[:, lat]
    n = 64
    y = np.zeros((n, 6))
    idx = ck.lateral_index
    for i, phi in enumerate(2 * np.pi * np.arange(n) / n):
        k = k0.copy()
        k[np.ix_(idx, idx)] -= ck.loss(phi)
        y[i] = c @ np.linalg.solve(k, g)
    s = np.abs(np.fft.rfft(y, axis=0))
    for p in (0, 2, 4):  # x probes
        assert s[1, p] / s[2, p] == pytest.approx(0.5, abs=0.01)
        assert s[3, p] / s[2, p] == pytest.approx(0.5, abs=0.01)
    for p in (1, 3, 5):  # y probes
        assert s[1, p] / s[2, p] == pytest.approx(1.5, abs=0.02)
        assert s[3, p] / s[2, p] == pytest.approx(0.5, abs=0.01)
