# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Envelope baselines and the coupling nuisance on the simulated rig (`typical` nuisances).

- **Speed envelope** (``change.reference_speed_order: 1``, ``probe_map_speed: window``):
  calibrated on healthy records at 26.6, 27.0 and 27.4 Hz (+-1.5 %), healthy records at 26.8
  and 27.25 Hz are judged and not detected, and a 0.4 crack at element 16 at 26.8 Hz is
  located at 16. Against a baseline of the 27.0 Hz record alone (its envelope margin
  widened to 5 % so that the window is judged) the healthy 26.6 Hz record is detected: the
  rotor's own 2X moves with the speed (docs/baseline.md measured glr 70-157 against 49 at
  26.5 Hz). A record at 27.6 Hz is not judged: outside the envelope.
- **Coupling** (``change.nuisances: [coupling]``): the coupling's 2X force doubled (0.6 ->
  1.2 N: a load change) is detected against a one-speed baseline without the nuisance, not
  with it, and ``changes`` names the coupling.
- **Extending** (``calibrate --extend``): the 26.6 and 27.0 Hz baseline, saved and extended
  with the 27.4 Hz record, is the three records' baseline to the last bit.
- **Live** (real graph: player -> observer_bank -> localiser with the envelope baseline): the
  27.6 Hz record publishes no location, and the localiser's /diagnostics is WARN naming the
  windows "not located: outside the baseline's envelope", as `analyze` gives the reason.

60 s records of 1 s windows (2 independent windows per covariance dimension).
"""

import dataclasses

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import replay_through_monitor
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
import yaml

from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.monitor import learn
from rotor_crack_monitor.core.monitor import offline as offline_mod
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.baseline import LearnedBaseline
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.rig import nuisances
from rotor_crack_monitor.core.rig import simulator
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = pytest.mark.slow

CALIBRATION_S, TEST_S = 60.0, 10.0
MACHINE_SEED = 5
CALIBRATION_HZ = (26.6, 27.0, 27.4)


def _monitor(**change):
    mon = load_monitor()
    return dataclasses.replace(
        mon, indicators=dataclasses.replace(mon.indicators, window_s=1.0, hop_s=1.0),
        change=dataclasses.replace(mon.change, min_windows_per_dimension=2.0,
                                   monte_carlo_draws=4000, probe_map_speed='window',
                                   **change))


def _typical(seed, misalignment_factor=1.0):
    nz = dataclasses.replace(nuisances.preset('typical'), seed=seed,
                             machine_seed=MACHINE_SEED)
    mis = nz.misalignment
    return dataclasses.replace(nz, misalignment=dataclasses.replace(
        mis, force_2x_n=tuple(misalignment_factor * f for f in mis.force_2x_n)))


def _run(nz, duration_s, speed_hz, crack=None):
    cfg = simulator.load_simulation()
    spec = None if crack is None else simulator.CrackSpec(element=crack[0], depth=crack[1])
    sim = simulator.RigSimulator(load_rig(), spec, cfg.amb, cfg.settings, speed_hz,
                                 nuisances=nz)
    return sim.advance(int(duration_s * cfg.settings.sample_rate_hz))


def _analyze(rec, mon, base):
    return offline_mod.analyze_record(rec, mon, load_rig(), base)


@pytest.fixture(scope='module')
def calibration_records():
    return [_run(_typical(1), CALIBRATION_S, hz) for hz in CALIBRATION_HZ]


@pytest.fixture(scope='module')
def envelope(calibration_records):
    mon = _monitor(reference_speed_order=1)
    cal = learn.learn_from_records(calibration_records, mon, load_rig())
    return mon, cal.baseline


@pytest.mark.parametrize('speed_hz', [26.8, 27.25])
def test_healthy_inside_the_envelope_is_not_a_change(envelope, speed_hz):
    mon, base = envelope
    lo, hi = (v / (2 * np.pi) for v in base.speed_range_rad_s)
    assert lo < 26.65 and hi > 27.35
    out = _analyze(_run(_typical(2), TEST_S, speed_hz), mon, base)
    assert out.verdict.judged_windows >= 8
    assert not out.detected, [w.statistic for w in out.verdict.windows]


def test_a_crack_inside_the_envelope_is_located(envelope):
    mon, base = envelope
    out = _analyze(_run(_typical(2), TEST_S, 26.8, crack=(16, 0.4)), mon, base)
    assert out.detected and out.verdict.located_element == 16


def test_outside_the_envelope_is_not_judged(envelope):
    mon, base = envelope
    out = _analyze(_run(_typical(2), TEST_S, 27.6), mon, base)
    assert out.verdict.judged_windows == 0 and not out.detected
    assert all(r.startswith("outside the baseline's envelope")
               for r in out.verdict.not_judged_reasons())


def test_a_one_speed_baseline_calls_the_speed_a_change(calibration_records):
    """The 27.0 Hz record alone, its margin widened: healthy at 26.6 Hz is detected."""
    mon = _monitor(envelope_margin=0.05)
    base = learn.learn_from_records(calibration_records[1:2], mon, load_rig()).baseline
    out = _analyze(_run(_typical(2), TEST_S, 26.6), mon, base)
    assert out.verdict.judged_windows >= 8 and out.verdict.detected_windows >= 4


def test_a_coupling_load_change_is_not_a_crack_with_the_nuisance(calibration_records):
    rec = _run(_typical(2, misalignment_factor=2.0), TEST_S, 27.0)
    found = {}
    for names in ((), ('coupling',)):
        mon = _monitor(nuisances=names)
        base = learn.learn_from_records(calibration_records[1:2], mon, load_rig()).baseline
        found[names] = _analyze(rec, mon, base)
    without, with_it = found[()], found[('coupling',)]
    assert without.verdict.detected_windows >= 5, [w.statistic for w in without.verdict.windows]
    assert with_it.verdict.judged_windows >= 8 and with_it.verdict.detected_windows == 0, \
        [w.statistic for w in with_it.verdict.windows]
    changes = with_it.to_dict()['baseline']['changes']
    assert any(c.startswith('2X at the coupling') for c in changes), changes


def test_extending_an_envelope_with_a_new_speed_is_calibrating_on_all(
        calibration_records, envelope, tmp_path):
    """26.6 and 27.0 Hz learned, saved, extended with 27.4 Hz: the envelope of all three."""
    mon, whole = envelope
    part = learn.learn_from_records(calibration_records[:2], mon, load_rig(),
                                    ('a', 'b')).baseline
    assert part.speed_range_rad_s[1] < 2 * np.pi * 27.1
    loaded = LearnedBaseline.load(part.save(tmp_path / 'part.json'))
    grown = learn.learn_from_records(calibration_records[2:], mon, load_rig(), ('c',),
                                     extend=loaded).baseline
    assert grown.sources == ('a', 'b', 'c')
    assert grown.speed_range_rad_s == whole.speed_range_rad_s
    for name in ('reference', 'speed_terms', 'covariance'):
        np.testing.assert_array_equal(getattr(grown, name), getattr(whole, name), name)
    assert grown.thresholds == whole.thresholds
    with pytest.raises(BaselineError, match='again'):   # a stored record given again
        learn.learn_from_records(calibration_records[1:2], mon, load_rig(), extend=loaded)


@pytest.mark.ros
def test_outside_the_envelope_is_a_warning_live_and_no_location(envelope, tmp_path):
    _mon, base = envelope
    config = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    config['monitor']['indicators'].update(window_s=1.0, hop_s=1.0)
    config['monitor']['change'].update(min_windows_per_dimension=2.0, monte_carlo_draws=4000,
                                       probe_map_speed='window', reference_speed_order=1)
    config_file = tmp_path / 'monitor.yaml'
    config_file.write_text(yaml.safe_dump(config))
    base_file = tmp_path / 'envelope.json'
    base.save(base_file)
    rec = _run(_typical(2), TEST_S, 27.6)
    offline = _analyze(rec, _mon, base)
    reasons = offline.verdict.not_judged_reasons()
    assert reasons and offline.verdict.judged_windows == 0
    bag = tmp_path / 'outside'
    bagio.write_rig_record(bag, rec, 50)
    listener = Listener('envelope_live')
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC, status_qos())

    def localiser_values():
        return [(s.level[0], {kv.key: kv.value for kv in s.values})
                for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status
                if s.name == 'localiser']

    def warned_of_the_last_window():
        last = offline.verdict.windows[-1].t_end_s
        return any(f'window ending at {last:.3f} s not located' in v['problems this period']
                   for _lvl, v in localiser_values())

    rows, _names = replay_through_monitor(
        tmp_path, bag, listener, 0, 'envelope', linger_s=1.5, until=warned_of_the_last_window,
        bank_params={'monitor_config': str(config_file)},
        localiser_params={'monitor_config': str(config_file), 'baseline': str(base_file)})
    assert rows.size == 0                                  # no window judged: no location row
    said = [(lvl, v) for lvl, v in localiser_values() if v['problems this period']]
    assert said and all(lvl == 1 for lvl, _v in said)     # WARN
    for reason in set(reasons):
        assert any(f'not located: {reason}' in v['problems this period'] for _l, v in said), \
            reason
