# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The 1X change named on the simulated rig (issue 22 item 4; `change` module docstring, item 8).

- **The probes' own 1X.** The observers take the unbalance force as a known input, so the
  bank's 1X probe coefficient is a residual; less the known inputs' image
  (`BankProbeMap.known_1x`) it is the probes' 1X, checked against an independent harmonic
  fit of the probe samples over each window.
- **Named with its size.** A thermal bow of 30 % of the unbalance force at 0.7 rad is named
  "1X change N % (unbalance or bow)", N the size of the change of the probes' 1X between the
  calibration record and the bowed one by that same independent fit; not a crack. The healthy
  record names nothing.
- **A gain is not a 1X change.** Every probe's gain +5 % (API 670's limit): with the
  ``probe_gain`` nuisance no 1X change is named; without it "1X change 5 %".
- **Live** (real graph: player -> observer_bank -> localiser with the baseline file): the
  bowed record with probe y1's gain +8 %, against the gain nuisance's baseline: the
  localiser's /diagnostics names the tracked gain and the 1X change exactly as `analyze`
  does, and no location.

`typical` nuisances without the unbalance's random drift (which would move the 1X between
any two records: the thing to be named), 60 s calibration of 1 s windows.
"""

import dataclasses
import re

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import replay_through_monitor
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
import yaml

from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import learn
from rotor_crack_monitor.core.monitor import offline as offline_mod
from rotor_crack_monitor.core.monitor.indicators import harmonic_fit
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.rig import nuisances
from rotor_crack_monitor.core.rig import simulator
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = pytest.mark.slow

CALIBRATION_S, TEST_S, SPEED_HZ = 60.0, 10.0, 27.0
BOW = nuisances.ThermalBow(relative_force=0.3, phase_rad=0.7, time_constant_s=1e-3)


def _monitor(nuisance_names=()):
    mon = load_monitor()
    return dataclasses.replace(
        mon, indicators=dataclasses.replace(mon.indicators, window_s=1.0, hop_s=1.0),
        change=dataclasses.replace(mon.change, min_windows_per_dimension=2.0,
                                   monte_carlo_draws=4000, nuisances=tuple(nuisance_names)))


def _run(seed, duration_s, bow=None):
    nz = dataclasses.replace(nuisances.preset('typical'), seed=seed, machine_seed=5,
                             unbalance_drift=nuisances.UnbalanceDrift())
    if bow is not None:
        nz = dataclasses.replace(nz, thermal_bow=bow)
    cfg = simulator.load_simulation()
    sim = simulator.RigSimulator(load_rig(), None, cfg.amb, cfg.settings, SPEED_HZ,
                                 nuisances=nz)
    return sim.advance(int(duration_s * cfg.settings.sample_rate_hz))


def _fitted_1x(rec, t_start_s, t_end_s):
    """Return the probes' 1X (2P,) complex [m] by a harmonic fit of one window's samples."""
    t = np.asarray(rec.t_s)
    sel = (t >= t_start_s - 1e-9) & (t <= t_end_s + 1e-9)
    _offset, coef = harmonic_fit(np.asarray(rec.probes_m)[sel],
                                 np.asarray(rec.shaft_angle_rad)[sel], 1)
    return coef[:, 0]


def _scaled(rec, gain):
    return dataclasses.replace(rec, probes_m=np.asarray(rec.probes_m) * gain)


def _named(analysis):
    return [c for c in analysis.to_dict()['baseline']['changes'] if c.startswith('1X')]


@pytest.fixture(scope='module')
def calibration():
    return _run(1, CALIBRATION_S)


@pytest.fixture(scope='module')
def baselines(calibration):
    out = {}
    for names in ((), ('probe_gain',)):
        mon = _monitor(names)
        out[names] = mon, learn.learn_from_records([calibration], mon, load_rig()).baseline
    return out


def _analyze(rec, mon, base):
    return offline_mod.analyze_record(rec, mon, load_rig(), base)


def test_the_probes_own_1x_is_the_bank_1x_less_the_known_inputs_image(paper_monitor):
    _rig, mon, model, offline, _matched = paper_monitor
    rec = _run(2, 6.0)
    maps = change.SpeedProbeMaps(offline.bank, mon.indicators.n_harmonics, speed='window')
    windows = offline.windows(rec)
    assert len(windows) >= 2
    for w in windows:
        pmap = maps.at(w.speed_rad_s)
        bank_1x = pmap.probe_coefficients(w)[0]
        own_1x = bank_1x - maps.known_1x(model, w.speed_rad_s)
        fitted = _fitted_1x(rec, w.t_start_s, w.t_end_s)
        scale = np.abs(fitted).max()
        assert np.abs(own_1x - fitted).max() < 1e-3 * scale
        assert np.abs(bank_1x - fitted).max() > 0.9 * scale   # the residual is not it


def test_a_bow_is_named_with_its_size_and_is_not_a_crack(calibration, baselines):
    mon, base = baselines[()]
    healthy = _analyze(_run(2, TEST_S), mon, base)
    assert healthy.verdict.judged_windows >= 8 and _named(healthy) == []
    bowed_rec = _run(2, TEST_S, BOW)
    bowed = _analyze(bowed_rec, mon, base)
    assert not bowed.detected and bowed.verdict.located_element is None
    (named,) = _named(bowed)
    # the reported window (the last judged one) against the calibration's mean fitted 1X
    last = [w for w in bowed.verdict.windows if w.judged][-1]
    ref = np.mean([_fitted_1x(calibration, t - 1.0 + 1e-3, t)
                   for t in np.arange(10.0, CALIBRATION_S + 1e-9, 1.0)], axis=0)
    now = _fitted_1x(bowed_rec, last.t_start_s, last.t_end_s)
    expected = 100.0 * np.linalg.norm(now - ref) / np.linalg.norm(ref)
    size = float(re.match(r'1X change (\d+) % \(unbalance or bow\)$', named).group(1))
    assert expected > 10.0 and abs(size - expected) <= 1.5, (named, expected)


def test_a_gain_drift_is_not_a_1x_change(baselines):
    rec = _scaled(_run(2, TEST_S), 1.05)
    with_nuisance = _analyze(rec, *baselines[('probe_gain',)])
    assert with_nuisance.verdict.judged_windows >= 8
    assert _named(with_nuisance) == [], with_nuisance.to_dict()['baseline']['changes']
    without = _named(_analyze(rec, *baselines[()]))
    assert without == ['1X change 5 % (unbalance or bow)'], without


@pytest.mark.ros
def test_the_changes_are_named_live_as_offline(baselines, tmp_path):
    """Bowed, probe y1's gain +8 %, the gain nuisance: live says what analyze says."""
    mon, base = baselines[('probe_gain',)]
    config = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    config['monitor']['indicators'].update(window_s=1.0, hop_s=1.0)
    config['monitor']['change'].update(min_windows_per_dimension=2.0, monte_carlo_draws=4000,
                                       nuisances=['probe_gain'])
    (tmp_path / 'monitor.yaml').write_text(yaml.safe_dump(config))
    base_file = tmp_path / 'baseline.json'
    base.save(base_file)
    rec = _scaled(_run(2, TEST_S, BOW), 1.0 + 0.08 * (np.arange(6) == 0))
    offline = _analyze(rec, mon, base)
    named = offline.to_dict()['baseline']['changes']
    # the gain (tracked over the windows) and the bow, each named once
    assert len(named) == 2 and named[0].startswith('probe y1 gain +') \
        and named[1] == '1X change 30 % (unbalance or bow)', named
    bag = tmp_path / 'bowed'
    bagio.write_rig_record(bag, rec, 50)
    listener = Listener('onex_live')
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, status_qos())
    config_file = str(tmp_path / 'monitor.yaml')
    rows, names = replay_through_monitor(
        tmp_path, bag, listener, offline.verdict.judged_windows, 'onex', linger_s=1.5,
        bank_params={'monitor_config': config_file},
        localiser_params={'monitor_config': config_file, 'baseline': str(base_file)})
    assert not (rows[:, names.index('element')] > 0).any()
    said = [kv.value for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status
            if s.name == 'localiser' for kv in s.values
            if kv.key == 'changes explained by nuisances']
    assert said and said[-1] == '; '.join(named), (said, named)
