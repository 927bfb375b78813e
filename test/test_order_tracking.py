# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Order tracking (core.monitor.order_tracking) against closed forms and the rig's physics.

- on a closed-form ramp angle, signals sum A_kp cos(k phi - lag_kp) are tracked exactly per
  block of whole revolutions (amplitude, lag and the block's mean speed);
- the cascade's peak of a 1X tone sits on the block's speed;
- a cracked coast-down's 2X peaks where 2 Omega meets the first forward whirl branch
  (`critical_speeds(harmonic=2)`: half the first critical), lagged below it by the sweep;
- the online tracker (`OrderTracker`, fed block by block) gives on a chirp the closed-form
  vectors, speeds and block ends, equals `track_orders` on the same record for any split of it
  into blocks, and its rows survive the topic contract (`io.contract.orders_to_rows`).
"""

import numpy as np
import pytest

from rotor_crack_monitor.core.model.analysis import critical_speeds
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor import order_tracking as ot
from rotor_crack_monitor.core.rig import simulator
from rotor_crack_monitor.io import contract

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


# A 20 -> 30 Hz chirp in 4 s of six probes: known 1X and 2X amplitude (0-peak) and lag.
CHIRP_AMP = np.array([[3e-6, 1e-6, 2.5e-6, 0.5e-6, 4e-6, 1.5e-6],
                      [0.5e-6, 2e-6, 0.2e-6, 1e-6, 0.3e-6, 0.8e-6]])     # (order, probe) [m]
CHIRP_LAG = np.array([[30.0, 300.0, 95.0, 180.0, 5.0, 270.0],
                      [120.0, 10.0, 200.0, 45.0, 355.0, 90.0]])          # [deg]


def _chirp():
    t, phi, speed = _ramp(20.0, 30.0, 4.0)
    x = 4e-5 + sum(CHIRP_AMP[k - 1][None, :] * np.cos(k * phi[:, None]
                                                      - np.radians(CHIRP_LAG[k - 1])[None, :])
                   for k in (1, 2))
    return t, x, phi, speed


def _feed(tracker, t, x, phi, speed, sizes):
    """Feed consecutive blocks of `sizes` samples; return the concatenated rows' OrderTrack."""
    parts, lo = [], 0
    for n in sizes:
        parts.append(tracker.update(t[lo:lo + n], x[lo:lo + n], phi[lo:lo + n],
                                    speed[lo:lo + n]))
        lo += n
    assert lo == t.size
    return ot._track([(p.t_s[i], p.t_end_s[i], p.speed_hz[i], p.vectors_m[i])
                      for p in parts for i in range(p.t_s.size)], tracker.orders,
                     tracker.revolutions, x.shape[1])


def _random_sizes(rng, n, largest):
    sizes = []
    while sum(sizes) < n:
        sizes.append(int(min(rng.integers(1, largest + 1), n - sum(sizes))))
    return sizes


def test_online_tracker_gives_the_chirp_vectors_and_equals_track_orders_for_any_split():
    t, x, phi, speed = _chirp()
    revs = 8.0
    whole = ot.track_orders(t, x, phi, speed, orders=(1, 2), revolutions=revs)
    rng = np.random.default_rng(7)
    splits = {'one block': [t.size], 'the rig blocks': [50] * (t.size // 50),
              'samples one by one (first 0.5 s) then the rest': [1] * 500 + [t.size - 500],
              'random 1..700': _random_sizes(rng, t.size, 700),
              'random 1..7': _random_sizes(rng, t.size, 7)}
    for name, sizes in splits.items():
        online = _feed(ot.OrderTracker(orders=(1, 2), revolutions=revs), t, x, phi, speed, sizes)
        for field in ('t_s', 't_end_s', 'speed_hz', 'vectors_m'):
            np.testing.assert_array_equal(getattr(online, field), getattr(whole, field),
                                          err_msg=f'{name}: {field}')
    # against the closed form: whole blocks of 8 revolutions of 2 pi (20 t + 1.25 t^2)
    n_rev = (phi[-1] - phi[0]) / (2 * np.pi)
    w = int(np.floor(n_rev / revs))
    assert whole.speed_hz.size == w == 12
    for k in (1, 2):
        np.testing.assert_allclose(whole.amplitude_pp_m(k), np.tile(2 * CHIRP_AMP[k - 1], (w, 1)),
                                   rtol=1e-9)
        d = np.mod(whole.lag_deg(k) - CHIRP_LAG[k - 1][None, :] + 180.0, 360.0) - 180.0
        assert np.abs(d).max() < 1e-7
    # block b ends with the last sample before the shaft completes (b + 1) 8 revolutions
    t_cross = (-20.0 + np.sqrt(20.0 ** 2 + 4 * 1.25 * revs * np.arange(1, w + 1))) / 2.5
    assert np.all(whole.t_end_s <= t_cross) and np.all(t_cross - whole.t_end_s < 1.0 / FS)
    # the mean of a linear speed over a block is the speed at its mean time
    np.testing.assert_allclose(whole.speed_hz, 20.0 + 10.0 * whole.t_s / 4.0, rtol=1e-12)


def test_orders_rows_carry_the_bode_values_and_rebuild_the_vectors():
    t, x, phi, speed = _chirp()
    track = ot.track_orders(t, x, phi, speed, orders=(1, 2), revolutions=8)
    channels = contract.order_channels((1, 2))
    assert channels[:3] == (contract.TIME, contract.Channel('t_mid', 's'),
                            contract.Channel('speed', 'Hz'))
    assert [c.label for c in channels[3:7]] == [
        'y1_1x_pp[m]', 'y1_1x_lag[deg]', 'y2_1x_pp[m]', 'y2_1x_lag[deg]']
    assert len(channels) == 3 + 2 * 2 * 6
    rows = contract.orders_to_rows(track)
    assert rows.shape == (12, len(channels))
    col = {c.name: i for i, c in enumerate(channels)}
    np.testing.assert_array_equal(rows[:, col['y5_2x_pp']], track.amplitude_pp_m(2)[:, 4])
    np.testing.assert_array_equal(rows[:, col['y3_1x_lag']], track.lag_deg(1)[:, 2])
    # through a message and back (the channel label parses)
    block, rx = contract.decode_multiarray(_Msg(*contract.block_to_fields(rows, channels)))
    back = contract.orders_from_rows(block, rx)
    assert back['orders'] == (1, 2) and back['probes'] == ('y1', 'y2', 'y3', 'y4', 'y5', 'y6')
    np.testing.assert_array_equal(back['speed_hz'], track.speed_hz)
    np.testing.assert_array_equal(back['t_end_s'], track.t_end_s)
    np.testing.assert_allclose(back['vectors_m'], track.vectors_m, rtol=0, atol=1e-20)
    with pytest.raises(contract.BlockDecodeError, match='not an order-tracking row'):
        contract.orders_from_rows(block[:, :4], rx[:4])      # a pp without its lag


class _Dim:
    def __init__(self, label, size, stride):
        self.label, self.size, self.stride = label, size, stride


class _Msg:
    """A Float64MultiArray-shaped object from `block_to_fields` (no ROS type needed)."""

    def __init__(self, dims, data):
        self.layout = type('Layout', (), {})()
        self.layout.dim = [_Dim(*d) for d in dims]
        self.layout.data_offset = 0
        self.data = data


def test_online_tracker_refuses_a_backward_angle_unchanged_and_restarts_on_reset():
    t, x, phi, speed = _chirp()
    tracker = ot.OrderTracker(orders=(1, 2), revolutions=8)
    first = tracker.update(t[:1500], x[:1500], phi[:1500], speed[:1500])
    assert first.speed_hz.size == 4 and tracker.n_buffered > 0
    with pytest.raises(ValueError, match='must increase'):   # overlaps what was fed
        tracker.update(t[1400:1600], x[1400:1600], phi[1400:1600], speed[1400:1600])
    with pytest.raises(ValueError, match='channels'):
        tracker.update(t[1500:1600], x[1500:1600, :3], phi[1500:1600], speed[1500:1600])
    rest = tracker.update(t[1500:], x[1500:], phi[1500:], speed[1500:])
    whole = ot.track_orders(t, x, phi, speed, orders=(1, 2), revolutions=8)
    np.testing.assert_array_equal(np.concatenate([first.vectors_m, rest.vectors_m]),
                                  whole.vectors_m)
    # after a reset the grid starts at the next sample: as track_orders on what follows
    tracker.reset()
    again = tracker.update(t[700:], x[700:], phi[700:], speed[700:])
    later = ot.track_orders(t[700:], x[700:], phi[700:], speed[700:], orders=(1, 2),
                            revolutions=8)
    np.testing.assert_array_equal(again.vectors_m, later.vectors_m)
    empty = tracker.update(t[:0], x[:0], phi[:0], speed[:0])
    assert empty.vectors_m.shape == (0, 2, 6)
    with pytest.raises(ValueError, match='revolutions'):
        ot.OrderTracker(revolutions=0.0)
    with pytest.raises(ValueError, match='orders'):
        ot.OrderTracker(orders=(0, 1))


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
    from rotor_crack_monitor import api
    from rotor_crack_monitor.io import bag
    from rotor_crack_monitor.reporting import html_report as report

    rig = load_rig()
    cfg = simulator.load_simulation()
    sim = simulator.RigSimulator(rig, simulator.CrackSpec(element=16, depth=0.4), cfg.amb,
                                 cfg.settings, speed_profile='ramp:21:17:8')
    rec = sim.advance(8000)
    assert report.is_transient(rec)
    bag.write_rig_record(tmp_path / 'coast', rec, 50, info={'source': 'test coast-down'})
    rep = api.report(tmp_path / 'coast', tmp_path / 'report')
    page, res = rep.html_path.read_text(), rep.to_dict()
    shown = [fid for fid, _t in report.FIGURES + report.TRANSIENT_FIGURES
             if f'id="fig-{fid}"' in page]
    assert shown == [fid for fid, _t in report.FIGURES + report.TRANSIENT_FIGURES]
    # the windows off the observers' design speed are not judged, and said so
    assert any('not judged' in w and 'design speed' in w for w in res['warnings'])
    assert res['judged_windows'] < res['n_windows']
