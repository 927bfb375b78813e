# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Order tracking (core.monitor.order_tracking) against closed forms and the rig's physics.

- on a closed-form ramp angle, signals sum A_kp cos(k phi - lag_kp) are tracked exactly per
  block of whole revolutions (amplitude, lag and the block's mean speed);
- the cascade's peak of a 1X tone sits on the block's speed;
- a cracked coast-down's 2X peaks where 2 Omega meets the first forward whirl branch
  (`critical_speeds(harmonic=2)`: half the first critical), lagged below it by the sweep.
"""

import numpy as np
import pytest

from rotor_crack_monitor.core.model.analysis import critical_speeds
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor import order_tracking as ot
from rotor_crack_monitor.core.rig import simulator

FS = 1000.0


def _ramp(f0, f1, duration_s):
    t = np.arange(int(duration_s * FS)) / FS
    speed = 2 * np.pi * (f0 + (f1 - f0) * t / duration_s)
    phi = 2 * np.pi * (f0 * t + (f1 - f0) * t ** 2 / (2 * duration_s))
    return t, phi, speed


def test_vectors_of_a_ramp_are_tracked_exactly_per_block_of_revolutions():
    t, phi, speed = _ramp(10.0, 30.0, 8.0)
    amp = np.array([[3e-6, 1e-6], [0.5e-6, 2e-6], [0.2e-6, 0.1e-6]])    # (order, probe) [m]
    lag = np.radians([[30.0, 300.0], [120.0, 10.0], [200.0, 90.0]])
    x = 4e-5 + sum(amp[k - 1][None, :] * np.cos(k * phi[:, None] - lag[k - 1][None, :])
                   for k in (1, 2, 3))
    track = ot.track_orders(t, x, phi, speed, orders=(1, 2, 3), revolutions=4)
    n_rev = (phi[-1] - phi[0]) / (2 * np.pi)
    assert track.speed_hz.size == int(np.floor(n_rev / 4))
    for k in (1, 2, 3):
        np.testing.assert_allclose(track.amplitude_pp_m(k), 2 * amp[k - 1][None, :].repeat(
            track.speed_hz.size, 0), rtol=1e-9)
        d = np.mod(track.lag_deg(k) - np.degrees(lag[k - 1])[None, :] + 180.0, 360.0) - 180.0
        assert np.abs(d).max() < 1e-7
    # a block's speed is the mean over its samples of the (linear) speed: at its centre time
    np.testing.assert_allclose(track.speed_hz, 10.0 + 20.0 * track.t_s / 8.0, atol=2e-3)


def test_cascade_peak_of_a_1x_tone_is_the_block_speed():
    t, phi, speed = _ramp(15.0, 45.0, 10.0)
    spd, freqs, amp = ot.cascade(t, 1e-6 * np.cos(phi), speed, block_s=1.0)
    assert amp.shape == (10, freqs.size)
    np.testing.assert_allclose(freqs[np.argmax(amp, axis=1)], spd, atol=1.5)


def test_bad_input_is_refused_with_the_reason():
    t, phi, speed = _ramp(20.0, 20.0, 1.0)
    with pytest.raises(ValueError, match='fewer than one block'):
        ot.track_orders(t, np.zeros(t.size), phi, speed, revolutions=40)
    with pytest.raises(ValueError, match='must increase'):
        ot.track_orders(t, np.zeros(t.size), np.zeros(t.size), speed)
    with pytest.raises(ValueError, match=r'need t \(n,\)'):
        ot.track_orders(t, np.zeros(3), phi, speed)
    with pytest.raises(ValueError, match='block_s'):
        ot.cascade(t, np.zeros(t.size), speed, block_s=5.0)


@pytest.mark.slow
def test_cracked_coast_down_2x_resonates_at_half_the_first_critical():
    rig = load_rig()
    half = critical_speeds(build_model(rig), n_forward=1, n_backward=0,
                           harmonic=2.0).forward_hz[0]
    assert half == pytest.approx(37.118 / 2, rel=2e-3)
    cfg = simulator.load_simulation()
    sim = simulator.RigSimulator(rig, simulator.CrackSpec(element=16, depth=0.4), cfg.amb,
                                 cfg.settings, speed_profile='ramp:20.5:16.5:15')
    rec = sim.advance(15000)
    track = ot.track_orders(rec.t_s, rec.probes_m, rec.shaft_angle_rad,
                            rec.shaft_speed_rad_s, orders=(1, 2), revolutions=8)
    a2 = track.amplitude_pp_m(2)                                          # (w, 6)
    peak = track.speed_hz[np.argmax(a2, axis=0)]
    # a coast-down meets the resonance late, i.e. below it; 0.27 Hz/s lags it by < 0.7 Hz
    assert np.all(peak < half + 0.1) and np.all(peak > half - 0.7), (peak, half)
    # a resonance, not a trend: the 2X at the peak is several times its level 1.5 Hz away
    away = np.abs(track.speed_hz - half) > 1.5
    assert np.all(a2.max(axis=0) > 4 * np.median(a2[away], axis=0))


@pytest.mark.slow
def test_report_of_a_coast_down_shows_bode_polar_and_cascade(tmp_path):
    from rotor_crack_monitor.commands import report
    from rotor_crack_monitor.io import bag

    rig = load_rig()
    cfg = simulator.load_simulation()
    sim = simulator.RigSimulator(rig, simulator.CrackSpec(element=16, depth=0.4), cfg.amb,
                                 cfg.settings, speed_profile='ramp:21:17:8')
    rec = sim.advance(8000)
    assert report.is_transient(rec)
    bag.write_rig_record(tmp_path / 'coast', rec, 50, info={'source': 'test coast-down'})
    page, res = report.build_report(tmp_path / 'coast', rig=rig)
    shown = [fid for fid, _t in report.FIGURES + report.TRANSIENT_FIGURES
             if f'id="fig-{fid}"' in page]
    assert shown == [fid for fid, _t in report.FIGURES + report.TRANSIENT_FIGURES]
    # the windows off the observers' design speed are said to be invalid, not hidden
    assert any('design speed' in w for w in res['warnings'])
