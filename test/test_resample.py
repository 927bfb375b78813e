# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Records at DAQ rates: resampling to the observers' 1 kHz (core/monitor/resample.py)."""

import dataclasses

import numpy as np
import pytest
from scipy import signal

from test_import_daq import export_csv
from test_import_daq import write_map

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor.offline import analyze_record
from rotor_crack_monitor.core.monitor.resample import bandlimited_at
from rotor_crack_monitor.core.monitor.resample import rate_ratio
from rotor_crack_monitor.core.monitor.resample import record_rate_hz
from rotor_crack_monitor.core.monitor.resample import resample_record
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig import simulator
from rotor_crack_monitor.io.bag import read_rig_record

W = 2 * np.pi * 27.0   # shaft speed [rad/s]
VOLTS_PER_M = 0.2 / 25.4e-6   # 200 mV/mil [V/m]


@pytest.mark.parametrize('rate_in, up, down', [
    (2560.0, 25, 64), (5120.0, 25, 128), (10240.0, 25, 256), (25600.0, 5, 128),
    (500.0, 2, 1)])
def test_rate_ratio(rate_in, up, down):
    assert rate_ratio(rate_in, 1000.0) == (up, down)


def test_irrational_rate_is_an_error():
    with pytest.raises(ValueError, match='not a fraction up/down'):
        rate_ratio(1000.0 * np.sqrt(2.0), 1000.0)


def _tones(rate_hz, seconds=2.0, tones=((27.0, 1e-5, 0.3), (81.0, 2e-6, 1.1))):
    t = np.arange(int(seconds * rate_hz)) / rate_hz
    x = sum(a * np.cos(2 * np.pi * f * t + p) for f, a, p in tones)
    probes = np.column_stack([x] * 6)
    return RigRecord(t, probes, np.column_stack([np.sin(70 * 2 * np.pi * t)] * 2), W * t,
                     np.full(t.size, W))


def test_tones_keep_amplitude_and_phase_angle_is_interpolated():
    rec = resample_record(_tones(2560.0), 1000.0)
    assert record_rate_hz(rec) == pytest.approx(1000.0, rel=1e-12)
    assert rec.t_s[0] == 0.0 and rec.t_s[-1] <= 2.0
    expected = _tones(1000.0)
    n = len(rec)
    np.testing.assert_allclose(rec.t_s, expected.t_s[:n], atol=1e-12)
    inner = slice(20, n - 20)   # the ends see the line extension
    np.testing.assert_allclose(rec.probes_m[inner], expected.probes_m[:n][inner],
                               rtol=0, atol=1e-3 * 1e-5)
    np.testing.assert_allclose(rec.amb_force_n[inner], expected.amb_force_n[:n][inner],
                               rtol=0, atol=1e-3)
    # the unwrapped angle is interpolated, not filtered: exact for a constant speed
    np.testing.assert_allclose(rec.shaft_angle_rad, W * rec.t_s, rtol=1e-13)


def test_content_above_the_new_nyquist_is_filtered_not_aliased():
    # 800 Hz at 2560 Hz would alias to 200 Hz at 1000 Hz; the FIR stops it
    rec = resample_record(_tones(2560.0, tones=((800.0, 1e-5, 0.0),)), 1000.0)
    assert np.abs(rec.probes_m[20:-20]).max() < 1e-2 * 1e-5


SYNC_RATE = 14400.0 / np.pi   # 32 samples per revolution at 900 rad/s [Hz]: 4583.66
TONES = ((27.0, 1e-5, 0.3), (81.0, 2e-6, 1.1), (300.0, 1e-6, -0.4))


def _closed_form(t, tones=TONES, dc=3e-5):
    return dc + sum(a * np.cos(2 * np.pi * f * t + p) for f, a, p in tones)


@pytest.mark.parametrize('rate_in', [SYNC_RATE, 1000.0 * np.sqrt(2.0), 999.0 + np.pi / 10])
def test_any_ratio_against_the_closed_form(rate_in):
    """A sum of sines (and a static offset) at a rate with no fraction to 1 kHz."""
    t = np.arange(int(6.0 * rate_in)) / rate_in
    w = 2 * np.pi * 27.0
    probes = np.column_stack([_closed_form(t)] * 6)
    rec = RigRecord(t, probes, np.column_stack([np.sin(70 * 2 * np.pi * t)] * 2), w * t,
                    np.full(t.size, w))
    with pytest.raises(ValueError, match='not a fraction'):
        rate_ratio(rate_in, 1000.0)
    out = resample_record(rec, 1000.0)
    assert record_rate_hz(out) == pytest.approx(1000.0, rel=1e-12)
    np.testing.assert_allclose(out.t_s, np.arange(len(out)) / 1000.0, rtol=0, atol=1e-12)
    assert len(out) == int((t[-1]) * 1000.0) + 1   # the whole span: the 1 kHz record's grid
    inner = slice(40, len(out) - 40)   # 40 ms: more than the kernel's 16 ms half-width
    err = np.abs(out.probes_m[:, 0] - _closed_form(out.t_s))[inner]
    assert err.max() < 1e-4 * 1e-5   # measured 5.4e-10 m at 4583.66 Hz (5.4e-5 of 1e-5 m)
    np.testing.assert_allclose(out.amb_force_n[inner, 0],
                               np.sin(70 * 2 * np.pi * out.t_s[inner]), rtol=0, atol=1e-4)
    np.testing.assert_allclose(out.shaft_angle_rad, w * out.t_s, rtol=1e-13)


def test_any_ratio_filters_what_would_alias():
    """700 Hz at 4583.66 Hz would alias to 300 Hz at 1 kHz: stopped below 1e-4."""
    t = np.arange(int(4.0 * SYNC_RATE)) / SYNC_RATE
    t_out = np.arange(3990) / 1000.0
    y = bandlimited_at(np.cos(2 * np.pi * 700.0 * t), t_out * SYNC_RATE, SYNC_RATE / 1000.0)
    assert np.abs(y[40:-40]).max() < 1e-4   # measured 2.9e-5


def test_windowed_sinc_agrees_with_resample_poly_at_2560_hz():
    """The two paths of resample_record (another method as the oracle), both to the sines."""
    rate = 2560.0
    t = np.arange(int(4.0 * rate)) / rate
    x = _closed_form(t)
    t_out = np.arange(4000) / 1000.0
    poly = signal.resample_poly(x, 25, 64, padtype='line')[:4000]
    sinc = bandlimited_at(x, t_out * rate, rate / 1000.0)
    inner = slice(40, -40)
    assert np.abs(sinc - poly)[inner].max() < 2e-3 * 1e-5
    assert np.abs(sinc - _closed_form(t_out))[inner].max() < 1e-4 * 1e-5
    assert np.abs(poly - _closed_form(t_out))[inner].max() < 2e-3 * 1e-5


def test_same_rate_is_unchanged_and_uneven_is_an_error():
    rec = _tones(1000.0)
    assert resample_record(rec, 1000.0) is rec
    t = rec.t_s.copy()
    t[500:] += 0.5e-3
    bad = RigRecord(t, rec.probes_m, rec.amb_force_n, rec.shaft_angle_rad,
                    rec.shaft_speed_rad_s)
    with pytest.raises(ValueError, match='gap or uneven step'):
        resample_record(bad, 1000.0)


@pytest.mark.slow
def test_2560_hz_record_gives_the_1khz_result(tmp_path):
    """
    The same run at 1000 and 2560 Hz (one Newmark step, 1/64000 s, so one trajectory).

    Resampled: same element, every statistic within 1 % (measured 0.27 %). Designing the bank
    at 2560 Hz instead scales the statistic with the rate (measured 2.55x): the reason for
    resampling (module docstring of core/monitor/resample.py). The 2560 Hz record exported
    as a DAQ CSV (volts, 45 degree probes, keyphasor) and imported gives the same numbers.
    """
    rig, sim, monitor = load_rig(), simulator.load_simulation(), load_monitor()
    crack = dataclasses.replace(sim.crack, element=16, depth=0.4)
    results = {}
    records = {}
    for rate in (1000.0, 2560.0):
        settings = dataclasses.replace(sim.settings, integration_step_s=1 / 64000,
                                       sample_rate_hz=rate, noise_std_m=0.0)
        records[rate] = simulator.simulate(rig, crack, 6.0, sim.amb, settings)
        results[rate] = analyze_record(records[rate], monitor, rig).to_dict()
    ref, res = results[1000.0], results[2560.0]
    assert res['record_rate_hz'] == pytest.approx(2560.0)
    # 6 s: 4 windows, no ERROR yet (5 in a row): the reported window's top element
    assert ref['top_element'] == res['top_element'] == 16
    assert res['n_windows'] == ref['n_windows']
    np.testing.assert_allclose(res['statistic'], ref['statistic'], rtol=0.01)
    at_rate = dataclasses.replace(monitor, observer=dataclasses.replace(
        monitor.observer, sample_rate_hz=2560.0))
    designed = analyze_record(records[2560.0], at_rate, rig).to_dict()
    assert designed['top_element'] == 16
    assert max(designed['statistic']) > 2.0 * max(ref['statistic'])
    # the same 2560 Hz record as a DAQ export (probes in V at +-45 deg, keyphasor), imported
    export_csv(records[2560.0], tmp_path / 'daq.csv', volts_per_m=VOLTS_PER_M)
    probes = [{'channels': [f'P{i}A', f'P{i}B'], 'angles_deg': [45, 135], 'unit': 'V',
               'sensitivity_mv_per_mil': 200.0} for i in (1, 2, 3)]
    mp = write_map(tmp_path / 'map.yaml', probes=probes)
    assert cli.main(['import-daq', str(tmp_path / 'daq.csv'), '--map', str(mp), '--out',
                     str(tmp_path / 'bag')]) == 0
    imported = analyze_record(read_rig_record(tmp_path / 'bag'), monitor, rig).to_dict()
    assert imported['record_rate_hz'] == pytest.approx(2560.0)
    assert imported['top_element'] == 16
    np.testing.assert_allclose(imported['statistic'], res['statistic'], rtol=1e-6)
