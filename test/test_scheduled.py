# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Speed-scheduled bank and order-domain windows (issue 12 item 2, docs/speed_observers.md)."""

import dataclasses

import linear_rig
import numpy as np
import pytest

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor import bank as bk
from rotor_crack_monitor.core.monitor import indicators as ind
from rotor_crack_monitor.core.monitor import observer as ob
from rotor_crack_monitor.core.monitor import scheduled as sc
from rotor_crack_monitor.core.monitor.speed_grid import in_speed_range
from rotor_crack_monitor.core.monitor.speed_grid import ScheduleSettings
from rotor_crack_monitor.core.monitor.speed_grid import speed_grid_hz
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig.simulator import CrackSpec
from rotor_crack_monitor.core.rig.simulator import RigSimulator

TWO_PI = 2.0 * np.pi
CANDIDATES = (9, 16, 24)
RANGE = ScheduleSettings(speed_range_hz=(20.0, 35.0), speed_grid_step_hz=2.5)


@pytest.fixture(scope='module')
def rig():
    rig = load_rig()
    model = build_model(rig)
    return rig, model, reduce_model(model, 6)


@pytest.fixture(scope='module')
def sbank(rig):
    _rig, model, reduced = rig
    return sc.ScheduledObserverBank(model, CANDIDATES, reduced=reduced, schedule=RANGE)


def test_reduced_basis_does_not_depend_on_speed(rig):
    cfg, model, reduced = rig
    for f in (12.0, 35.0):
        other = reduce_model(build_model(cfg.with_speed(f)), 6)
        np.testing.assert_array_equal(other.basis, reduced.basis)
        np.testing.assert_array_equal(other.gyroscopic, reduced.gyroscopic)


def test_grid_holds_anchor_and_ends():
    g = speed_grid_hz(12.0, 35.0, 2.5, 27.0)
    assert g[0] == 12.0 and g[-1] == 35.0 and 27.0 in g
    assert np.max(np.diff(g)) <= 2.5 + 1e-12
    assert speed_grid_hz(27.0, 27.0, 1.0, 27.0).tolist() == [27.0]
    with pytest.raises(ConfigError, match='speed_range_hz'):
        ScheduleSettings(speed_range_hz=(35.0, 12.0))
    with pytest.raises(ConfigError, match='interpolation'):
        ScheduleSettings(speed_range_hz=(12.0, 35.0), interpolation='cubic')


def test_grid_designs_exact_at_anchor_and_eq39_poles_everywhere(rig, sbank):
    _cfg, model, reduced = rig
    g_anchor = int(np.flatnonzero(sbank.grid_hz == 27.0)[0])
    for j, q in enumerate(CANDIDATES):
        today = ob.design_observer(model, reduced, q)
        np.testing.assert_array_equal(sbank.grid_designs[g_anchor][j].phi, today.phi)
        np.testing.assert_array_equal(sbank.grid_designs[g_anchor][j].gamma1, today.gamma1)
        for g, w in enumerate(sbank.grid_rad_s):
            d = sbank.grid_designs[g][j]
            # the model is the augmented model at that speed, the poles eq 39's of it
            np.testing.assert_array_equal(d.model.a, ob.augment(
                model, reduced, q, ob.AuxiliaryParams(), w).a)
            assert ob._pole_distance(d.poles, ob.requested_poles(d.model.a)) < 1e-8
            # and the discretisation is the fixed design's with that gain
            fixed = ob.design_observer(model, reduced, q, speed_rad_s=w, gain=d.gain)
            np.testing.assert_array_equal(d.phi, fixed.phi)


def test_interpolation_midpoint_against_design_at_midpoint(rig):
    """Continued gains are smooth: linear interpolation is second order in the grid step."""
    _cfg, model, reduced = rig
    errs = {}
    for h in (1.0, 2.5):
        anchor = ob.design_observer(model, reduced, 16)
        cont = sc.GainContinuation(model, reduced, 16, ob.AuxiliaryParams(),
                                   ob.ObserverSettings(), anchor, TWO_PI * 0.25)
        speeds = TWO_PI * np.array([22.0 - h / 2, 22.0, 22.0 + h / 2])
        ds = [ob.design_observer(model, reduced, 16, speed_rad_s=w, gain=g)
              for w, g in zip(speeds, cont.gains_at(speeds))]
        errs[h] = max(np.linalg.norm(0.5 * (getattr(ds[0], k) + getattr(ds[2], k)) -
                                     getattr(ds[1], k)) / np.linalg.norm(getattr(ds[1], k))
                      for k in ('phi', 'gamma0', 'gamma1'))
    assert errs[1.0] < 5e-4 and errs[2.5] < 3e-3
    assert 3.0 < errs[2.5] / errs[1.0] < 10.0   # ~ (2.5)^2 = 6.25


def test_constant_speed_is_todays_bank_exactly(rig, sbank):
    """At the anchor speed the scheduled bank gives the fixed bank's dense numbers exactly."""
    _cfg, model, reduced = rig
    rec = linear_rig.linear_record(model, 0.3, noise_m=1e-7)
    fixed = bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend='numba').update(rec)
    for interp in ('linear', 'nearest'):
        b = sc.ScheduledObserverBank(model, CANDIDATES, reduced=reduced,
                                     schedule=dataclasses.replace(RANGE, interpolation=interp))
        b.phi_grid, b._g0_grid, b._g1_grid = sbank.phi_grid, sbank._g0_grid, sbank._g1_grid
        out = b.update(rec)
        np.testing.assert_array_equal(out.aux_displacement, fixed.aux_displacement)
        np.testing.assert_array_equal(out.aux_velocity, fixed.aux_velocity)
    one = sc.ScheduledObserverBank(model, CANDIDATES, reduced=reduced, schedule=dataclasses
                                   .replace(RANGE, speed_range_hz=(27.0, 27.0)))
    np.testing.assert_array_equal(one.update(rec).aux_displacement, fixed.aux_displacement)


def test_off_grid_constant_speed_is_interpolated_design(rig, sbank):
    """At 23 Hz (between grid points 22, 24.5) the bank follows the interpolated matrices."""
    _cfg, model, reduced = rig
    w = TWO_PI * 23.0
    rec = linear_rig.linear_record(model, 0.2, speed_rad_s=w)
    sbank.reset()
    out = sbank.update(rec)
    i, a = sbank.schedule_indices(np.array([w]))
    assert 0.0 < a[0] < 1.0
    # reference: the numpy loop of the fixed bank with the blended matrices
    ref = bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend='numpy')
    ref.phi = (1 - a[0]) * sbank.phi_grid[i[0]] + a[0] * sbank.phi_grid[i[0] + 1]
    ref._g0 = (1 - a[0]) * sbank._g0_grid[i[0]] + a[0] * sbank._g0_grid[i[0] + 1]
    ref._g1 = (1 - a[0]) * sbank._g1_grid[i[0]] + a[0] * sbank._g1_grid[i[0] + 1]
    r = ref.update(rec)
    np.testing.assert_allclose(out.aux_displacement, r.aux_displacement, rtol=0,
                               atol=1e-9 * np.abs(r.aux_displacement).max())


def test_nearest_switching_hysteresis(sbank):
    s = dataclasses.replace(RANGE, interpolation='nearest', switch_hysteresis_hz=0.2)
    b = sc.ScheduledObserverBank.__new__(sc.ScheduledObserverBank)
    b.grid_rad_s, b.schedule, b._j = sbank.grid_rad_s, s, None
    mid = 0.5 * (sbank.grid_hz[0] + sbank.grid_hz[1])
    f = mid + np.array([-0.5, 0.1, -0.1, 0.3, 0.1, -0.1, -0.3])
    idx, wt = b.schedule_indices(TWO_PI * f)
    assert idx.tolist() == [0, 0, 0, 1, 1, 1, 0] and not wt.any()


def test_streaming_equals_one_shot_on_a_ramp(rig, sbank):
    _cfg, model, _reduced = rig
    t = np.arange(600) * 1e-3
    f = 24.0 + 8.0 * t   # through several grid points
    phi = TWO_PI * (24.0 * t + 4.0 * t ** 2)
    y = 1e-5 * np.column_stack([np.cos(phi + k) for k in range(6)])
    rec = RigRecord(t, y, np.zeros((t.size, 2)), phi, TWO_PI * f)
    sbank.reset()
    one = sbank.update(rec)
    sbank.reset()
    cuts = [0, 1, 7, 250, 401, 600]
    parts = bk.BankOutput.concatenate(sbank.update(rec.samples(a, b))
                                      for a, b in zip(cuts[:-1], cuts[1:]))
    # to rounding, as the fixed bank: the last bits of the input GEMM depend on its row count
    # (OpenBLAS picks its kernels by the CPU)
    np.testing.assert_allclose(parts.aux_displacement, one.aux_displacement, rtol=0,
                               atol=1e-12 * np.abs(one.aux_displacement).max())
    speeds = TWO_PI * np.array([19.0, 20.0, 35.0, 36.0, 20.0 - 1e-9, 35.0 + 1e-9])
    assert sbank.in_range(speeds).tolist() == [False, True, True, False, False, False]
    # the localiser's test of a window speed, without a bank: the same verdicts
    assert in_speed_range(RANGE, speeds).tolist() == sbank.in_range(speeds).tolist()
    assert in_speed_range(ScheduleSettings(speed_range_hz=(27.0, 27.0)),
                          TWO_PI * np.array([27.0, 27.1])).tolist() == [True, False]


def test_angle_windows_hold_the_configured_revolutions():
    n = 8000
    t = np.arange(n) * 1e-3
    phi = TWO_PI * (20.0 * t + 1.5 * t ** 2)     # 20 -> 44 Hz
    speed = TWO_PI * (20.0 + 3.0 * t)
    x = np.column_stack([np.cos(2 * phi), 0.5 * np.sin(3 * phi + 0.3)])
    out = bk.BankOutput(t, x, x, phi, speed)
    s = ind.IndicatorSettings(settle_s=1.0, window_revolutions=40.0, hop_revolutions=20.0)
    acc = ind.IndicatorAccumulator(s, 1e-3)
    wins = acc.update(out)
    assert len(wins) >= 8
    starts = []
    for w in wins:
        i = w.indicators
        dphi = speed.max() * 1e-3 / TWO_PI
        assert abs(i.revolutions - 40.0) <= dphi + 1e-9
        k = np.searchsorted(t, i.t_start_s)
        starts.append(phi[k] / TWO_PI)
        # harmonics on the measured angle are exact for a drifting speed
        np.testing.assert_allclose(np.abs(i.harmonics_x[0, 1]), 1.0, atol=1e-9)
        np.testing.assert_allclose(np.abs(i.harmonics_x[1, 2]), 0.5, atol=1e-9)
        assert speed[k] <= i.speed_rad_s <= speed[k + i.n_samples - 1]
    # consecutive windows start 20 revolutions apart on the angle grid: none discarded
    np.testing.assert_allclose(np.diff(starts), 20.0, atol=dphi)
    past = np.array(starts) - 20.0 * np.round(np.array(starts) / 20.0)
    assert np.all((past >= 0.0) & (past < dphi))   # the first sample at or after A_j
    # fewer samples per window as the speed rises
    assert wins[-1].indicators.n_samples < wins[0].indicators.n_samples
    acc.reset()
    parts = []
    for a in range(0, n, 777):
        sl = slice(a, min(a + 777, n))
        parts += acc.update(bk.BankOutput(t[sl], x[sl], x[sl], phi[sl], speed[sl]))
    assert len(parts) == len(wins)
    for p, w in zip(parts, wins):
        np.testing.assert_array_equal(p.indicators.harmonics_x, w.indicators.harmonics_x)


def test_detector_variance_scales_with_window_length_and_speed(rig, sbank):
    det = ind.HarmonicDetector(sbank.designs, window_samples=1000)
    dg = ind.HarmonicDetector(sbank.designs, window_samples=1000,
                              speed_grid=(sbank.grid_rad_s, sbank.grid_designs))
    base = ind.Indicators(0.0, 1.0, *([np.zeros(3)] * 9), np.zeros((3, 4), complex),
                          TWO_PI * 27.0, 1000)
    np.testing.assert_array_equal(det.window_variance(base), det.variance)
    np.testing.assert_allclose(dg.window_variance(base), det.variance, rtol=1e-12)
    half = dataclasses.replace(base, n_samples=500)
    np.testing.assert_allclose(det.window_variance(half), 2.0 * det.variance, rtol=1e-12)
    g = int(np.flatnonzero(sbank.grid_hz == 29.5)[0])
    at30 = dataclasses.replace(base, speed_rad_s=sbank.grid_rad_s[g])
    ref = np.stack([ind._coef_variance(d, 1000, sbank.grid_rad_s[g], det.orders, 1e-7)
                    for d in sbank.grid_designs[g]])
    np.testing.assert_allclose(dg.window_variance(at30), ref, rtol=1e-12)


@pytest.fixture(scope='module')
def ramps(rig):
    """Noise-free 20 -> 35 Hz ramps over 6 s of rig time, healthy and cracked (q 16)."""
    cfg, _model, _reduced = rig
    out = {}
    for name, depth in (('healthy', 0.0), ('cracked', 0.4)):
        sim = RigSimulator(cfg, crack=CrackSpec(element=16, depth=depth),
                           speed_profile='ramp:20:35:6')
        out[name] = sim.advance(6000)
    return out


def test_healthy_ramp_no_detection_cracked_ramp_detected(rig, ramps):
    """
    Order-domain windows through the scheduled bank on a 2.5 Hz/s ramp.

    The healthy 2X..4X of x_hat_a stays > 1000 x below the cracked one at the cracked
    candidate, and the absolute detector (0.1 um probe noise, chi-square threshold) never
    fires on the healthy ramp and fires on every cracked window.
    """
    _cfg, model, reduced = rig
    bank = sc.ScheduledObserverBank(model, CANDIDATES, reduced=reduced, schedule=dataclasses
                                    .replace(RANGE, speed_grid_step_hz=1.0))
    s = ind.IndicatorSettings(settle_s=1.5, window_revolutions=40.0, hop_revolutions=20.0)
    det = ind.HarmonicDetector(bank.designs, window_samples=1000,
                               speed_grid=(bank.grid_rad_s, bank.grid_designs))
    level = {}
    for name, rec in ramps.items():
        bank.reset()
        acc = ind.IndicatorAccumulator(s, 1e-3, det)
        wins = []
        for block in rec.blocks(500):
            wins += acc.update(bank.update(block))
        assert len(wins) >= 4   # 4.5 s after settling at 25-35 Hz: ~130 revolutions
        assert all(bank.in_range(w.indicators.speed_rad_s) for w in wins)
        level[name] = np.array([np.linalg.norm(w.indicators.harmonics_x[:, 1:4], axis=1)
                                for w in wins])
        detected = [w.detected for w in wins]
        assert all(detected) if name == 'cracked' else not any(detected)
    j = CANDIDATES.index(16)
    assert level['cracked'][:, j].min() > 1000.0 * level['healthy'].max()
