# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A baseline against the probe nuisances of a real machine, on the simulated rig.

- **Speed**: with ``change.probe_map_speed: window`` each window is mapped to the probes at
  its own speed (`change.SpeedProbeMaps`; not the default, which says why). Runout and
  white probe noise only, baseline at 27.0 Hz: healthy records at 27.3 and 26.5 Hz are not
  detected (the design speed's map raised ERROR at both, glr 2e2..4e2 and 0.9e3..1.2e3
  against 51, located at elements 23 and 24); with the `typical` nuisances a
  healthy record at 27.027 Hz (+0.1 %) is not detected (nor was it with the design speed's
  map in this record: glr 12-23 against 49).

- **Probe gains** (``change.nuisances: [probe_gain]``), `typical` nuisances (runout in the
  reference), a baseline at nominal gains: a healthy record with every probe gain +3 %, with
  every one -5 % (API 670's limit) and one with probe y1 (the largest runout) +5 % (the
  record's probe signals scaled) give no detected window with the nuisance; without it,
  +3 % and -5 % on all are detected in most windows and +5 % on y1 raises ERROR (the test
  can fail). A 0.4 crack at element 16 is still
  detected and located at 16 with it. The estimated gains of ``analyze --json`` are the
  applied ones within 4 standard errors, and its ``changes`` name y1 alone.

Baselines of 60 s of 1 s windows for the speed (2 independent windows per covariance
dimension: the thresholds are wider than the default 240 s gives; the path is the same) and
240 s of 4 s windows every 2 s for the gains (60 independent windows; the 4 s windows halve
the noise of 2 s ones, so a gain change stands out of it as on a quieter machine).
"""

import dataclasses

import numpy as np
import pytest

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor import learn
from rotor_crack_monitor.core.monitor import offline as offline_mod
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.rig import nuisances
from rotor_crack_monitor.core.rig import simulator

pytestmark = pytest.mark.slow

CALIBRATION_S, TEST_S = 60.0, 10.0
MACHINE_SEED = 5


def _monitor(window_s=1.0, hop_s=1.0, **change):
    mon = load_monitor()
    return dataclasses.replace(
        mon, indicators=dataclasses.replace(mon.indicators, window_s=window_s, hop_s=hop_s),
        change=dataclasses.replace(mon.change, min_windows_per_dimension=2.0,
                                   monte_carlo_draws=4000, **change))


def _runout_and_white_noise(seed):
    """Return the `typical` runout and white probe noise only (no 1/f, no rotor nuisance)."""
    typ = nuisances.preset('typical')
    return dataclasses.replace(
        nuisances.PRESETS['none'], runout=typ.runout, seed=seed, machine_seed=MACHINE_SEED,
        noise=dataclasses.replace(typ.noise, pink_corner_hz=0.0))


def _typical(seed):
    return dataclasses.replace(nuisances.preset('typical'), seed=seed,
                               machine_seed=MACHINE_SEED)


def _run(nz, duration_s, speed_hz=None, crack=None):
    """Return a record of the simulated rig (healthy unless `crack`: (element, depth))."""
    cfg = simulator.load_simulation()
    spec = None if crack is None else simulator.CrackSpec(element=crack[0], depth=crack[1])
    sim = simulator.RigSimulator(load_rig(), spec, cfg.amb, cfg.settings, speed_hz,
                                 nuisances=nz)
    return sim.advance(int(duration_s * cfg.settings.sample_rate_hz))


def _baseline(nz, mon):
    return learn.learn_from_records([_run(nz, CALIBRATION_S)], mon, load_rig()).baseline


@pytest.fixture(scope='module')
def runout_baseline():
    # an envelope margin of 5 %: the map is checked at speeds the default (0.1 %) leaves
    # unjudged (test_a_window_outside_the_envelope_is_not_judged)
    mon = _monitor(probe_map_speed='window', envelope_margin=0.05)
    return mon, _baseline(_runout_and_white_noise(1), mon)


@pytest.fixture(scope='module')
def typical_baseline():
    mon = _monitor(probe_map_speed='window')
    return mon, _baseline(_typical(1), mon)


def _analyze(rec, mon, base):
    return offline_mod.analyze_record(rec, mon, load_rig(), base)


@pytest.mark.parametrize('speed_hz', [27.3, 26.5])
def test_runout_at_another_speed_is_not_a_change(runout_baseline, speed_hz):
    mon, base = runout_baseline
    out = _analyze(_run(_runout_and_white_noise(2), TEST_S, speed_hz), mon, base)
    assert out.verdict.judged_windows >= 8
    assert not out.detected, [w.statistic for w in out.verdict.windows]


def test_a_window_outside_the_envelope_is_not_judged(typical_baseline):
    """27.3 Hz against a baseline learned at 27.0 Hz (its speed jitter): no verdict, why."""
    mon, base = typical_baseline
    lo, hi = (v / (2 * np.pi) for v in base.speed_range_rad_s)
    assert 26.9 < lo < 27.0 < hi < 27.1          # the calibration record's speeds
    out = _analyze(_run(_typical(2), TEST_S, 27.3), mon, base)
    assert out.verdict.judged_windows == 0 and not out.detected
    reasons = out.verdict.not_judged_reasons()
    assert sum(reasons.values()) >= 8
    for r in reasons:   # each window's own speed, beyond the learned range and its margin
        assert r.startswith("outside the baseline's envelope (") and \
            r.endswith(f'learned {lo:.3f}-{hi:.3f} Hz)'), r
        assert float(r.split('(')[1].split(' Hz')[0]) > hi + 0.001 * 27.0, r


def test_typical_healthy_at_plus_0_1_percent_is_not_a_change(typical_baseline):
    mon, base = typical_baseline
    out = _analyze(_run(_typical(2), TEST_S, 27.027), mon, base)
    assert out.verdict.judged_windows >= 8
    assert not out.detected, [w.statistic for w in out.verdict.windows]


GAINS = ('probe_gain',)


@pytest.fixture(scope='module')
def gain_baselines():
    """{nuisances: (monitor, baseline)} learned from one 240 s record at nominal gains."""
    rig = load_rig()
    runs = None
    out = {}
    for names in ((), GAINS):
        mon = _monitor(4.0, 2.0, nuisances=names)
        offline = offline_mod.OfflineMonitor.build(build_model(rig), mon)
        if runs is None:   # the same windows for both (the nuisances do not change them)
            runs = [offline.windows(_run(_typical(1), 240.0))]
        out[names] = mon, learn.learn_from_windows(runs, offline, mon, rig,
                                                   ['healthy']).baseline
    return out


def _scaled(rec, gains):
    """Return `rec` with probe p's whole signal scaled by gains[p] [-] (its sensitivity)."""
    return dataclasses.replace(rec, probes_m=rec.probes_m * np.asarray(gains))


@pytest.fixture(scope='module')
def healthy_18s():
    return _run(_typical(2), 18.0)


@pytest.mark.parametrize('case', ['all +3 %', 'all -5 %', 'y1 +5 %'])
def test_probe_gain_changes_are_not_a_crack_with_the_nuisance(gain_baselines, healthy_18s,
                                                              case):
    gains = {'all +3 %': np.full(6, 1.03), 'all -5 %': np.full(6, 0.95),
             'y1 +5 %': 1.0 + 0.05 * (np.arange(6) == 0)}[case]   # API 670: +-5 %
    rec = _scaled(healthy_18s, gains)
    mon, base = gain_baselines[GAINS]
    out = _analyze(rec, mon, base)
    assert out.verdict.judged_windows >= 6
    assert out.verdict.detected_windows == 0, [w.statistic for w in out.verdict.windows]
    # the reported window's estimated gains: the applied ones within 4 standard errors
    summary = out.to_dict()['baseline']
    gain, se = np.array(summary['probe_gain']), np.array(summary['probe_gain_se'])
    assert np.all(np.abs(gain - (gains - 1.0)) < 4 * se), (gain, se)
    # the 1X moved too (the preset's unbalance drift between the two runs: named, not a gain)
    probes = [c for c in summary['changes'] if c.startswith('probe ')]
    if case == 'y1 +5 %':   # y1 (|2X| 1.3 um) is the only gain far beyond its error
        assert len(probes) == 1 and probes[0].startswith('probe y1 gain +'), probes
        # the text states the tracked estimate: the applied +5 % within 4 of its errors
        tracked = np.array(summary['probe_gain_tracked'])
        tracked_se = np.array(summary['probe_gain_tracked_se'])
        assert np.all(np.abs(tracked - (gains - 1.0)) < 4 * tracked_se), (tracked, tracked_se)
        stated = float(probes[0].split()[3])
        assert stated == pytest.approx(100.0 * tracked[0], abs=0.051)
        # every judged window says it (what the localiser's /diagnostics shows per window)
        named = [[c for c in w.changes if c.startswith('probe ')]
                 for w in out.verdict.windows if w.judged]
        assert all(len(c) == 1 and c[0].startswith('probe y1 gain +') for c in named), named
    mon, base = gain_baselines[()]
    out = _analyze(rec, mon, base)
    if case.startswith('all'):
        assert out.verdict.detected_windows > out.verdict.judged_windows / 2
    else:
        assert out.detected


def test_a_crack_is_still_detected_and_located_with_the_gain_nuisance(gain_baselines):
    mon, base = gain_baselines[GAINS]
    out = _analyze(_run(_typical(3), 18.0, crack=(16, 0.4)), mon, base)
    assert out.detected and out.verdict.located_element == 16
