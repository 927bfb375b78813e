# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Online learning in a real graph: the localiser learns the baseline, saves it, then monitors.

A bag of one machine with the `typical` nuisances (runout, unknown noise, asymmetry, drift,
jitter): 30 s healthy, then 14 s with a 0.35 crack in element 16 (the two runs spliced on one
clock). player -> observer_bank -> localiser (``learn_baseline_s``) as processes. Checked:
the learning state on /diagnostics; the saved file is a baseline of this configuration; no
location while healthy (the absolute detector would alarm on this machine: the runout alone
is ~1e3 x the configured noise); after the crack, ERROR and a location once 5 consecutive
windows are detected.
"""

import dataclasses
import json

from diagnostic_msgs.msg import DiagnosticArray
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
import yaml

from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig import nuisances
from rotor_crack_monitor.core.rig import simulator
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

HEALTHY_S, CRACKED_S, LEARN_S = 30.0, 14.0, 24.0
ELEMENT = 16


def _run(depth, duration_s, run_seed):
    nz = dataclasses.replace(nuisances.preset('typical'), seed=run_seed, machine_seed=5)
    cfg = simulator.load_simulation()
    sim = simulator.RigSimulator(load_rig(), simulator.CrackSpec(element=ELEMENT, depth=depth),
                                 cfg.amb, cfg.settings, nuisances=nz)
    return sim.advance(int(duration_s * cfg.settings.sample_rate_hz))


def _spliced():
    """Healthy then cracked on one clock and one unwrapped angle."""
    a, b = _run(0.0, HEALTHY_S, 1), _run(0.35, CRACKED_S, 2)
    dt = a.sample_period_s
    shift_t = a.t_s[-1] + dt
    shift_phi = a.shaft_angle_rad[-1] + a.shaft_speed_rad_s[-1] * dt - b.shaft_angle_rad[0]
    return RigRecord(t_s=np.concatenate([a.t_s, b.t_s + shift_t]),
                     probes_m=np.concatenate([a.probes_m, b.probes_m]),
                     amb_force_n=np.concatenate([a.amb_force_n, b.amb_force_n]),
                     shaft_angle_rad=np.concatenate([a.shaft_angle_rad,
                                                     b.shaft_angle_rad + shift_phi]),
                     shaft_speed_rad_s=np.concatenate([a.shaft_speed_rad_s,
                                                       b.shaft_speed_rad_s]))


def test_localiser_learns_then_monitors(tmp_path):
    bag = tmp_path / 'machine'
    bagio.write_rig_record(bag, _spliced(), 50)
    # windows of 1 s every 1 s, and 2 independent windows per covariance dimension: the
    # baseline is learnable from 24 s (the default needs 240 s; the path is the same)
    mon_yaml = tmp_path / 'monitor.yaml'
    mon = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    mon['monitor']['indicators'].update(window_s=1.0, hop_s=1.0)
    mon['monitor']['change'].update(min_windows_per_dimension=2.0, monte_carlo_draws=4000)
    mon_yaml.write_text(yaml.safe_dump(mon))
    saved = tmp_path / 'learned.json'
    listener = Listener('online_baseline_listener')
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC, status_qos())
    listener.subscribe(DiagnosticArray, '/diagnostics')
    bank = NodeProcess('observer_bank', {'monitor_config': str(mon_yaml)}, tmp_path)
    loc = NodeProcess('localiser', {'monitor_config': str(mon_yaml),
                                    'learn_baseline_s': LEARN_S,
                                    'baseline_out': str(saved)}, tmp_path)
    # real time: the 31-node bank costs ~0.4 CPU s per rig second in per-message work
    player = NodeProcess('player', {'bag': str(bag), 'rate': 1.0,
                                    'wait_for_subscribers': 1}, tmp_path)   # the bank
    procs = [bank, loc, player]

    def rows():
        got = [contract.decode_multiarray(m) for m in listener.messages[contract.LOCATION_TOPIC]]
        return (np.vstack([g[0] for g in got]), [c.name for c in got[0][1]]) if got \
            else (np.zeros((0, 1)), [])

    def last_window_seen():
        r, names = rows()
        return r.size and r[-1, names.index('t')] >= HEALTHY_S + CRACKED_S - 0.5

    try:
        listener.spin_until(last_window_seen, 240.0, 'the last window located', procs)
        listener.spin_until(saved.exists, 5.0, 'the baseline file', procs)
    finally:
        for p in (player, bank, loc):
            assert p.stop() == 0, p.log()
    statuses = [s for m in listener.messages['/diagnostics'] for s in m.status
                if 'localiser' in s.name]
    listener.close()
    values = [{kv.key: kv.value for kv in s.values} for s in statuses]
    modes = [v.get('mode') for v in values]
    assert 'learning' in modes and modes[-1] == 'monitoring'
    assert any('learning the baseline' in s.message for s in statuses)

    base = baselines.LearnedBaseline.load(saved, *baselines.fingerprint(
        load_rig(), load_monitor(mon_yaml)))                  # this configuration's baseline
    assert base.n_windows >= LEARN_S - 1
    data = json.loads(saved.read_text())
    assert data['sources'] == ['online learning']

    r, names = rows()
    t = r[:, names.index('t')]
    healthy = t <= HEALTHY_S
    cracked = t >= HEALTHY_S + 2.0                       # past the splice transient
    assert healthy.sum() >= 3                            # judged after learning, before the crack
    assert (r[healthy, names.index('element')] == 0).all()   # no location while healthy
    assert r[cracked, names.index('detected')].all()
    # the location is published once danger_windows (5) consecutive windows are detected; its
    # accuracy from 24 s of learning (the default needs 240 s) is not the point here: it is
    # measured by `bench realistic` against baselines of the default length
    detected = r[:, names.index('detected')] == 1
    first = int(np.argmax(detected))
    published = r[:, names.index('element')] > 0
    assert not published[:first + 4].any() and published[first + 4:].all()
    assert (r[published, names.index('element')] <= 31).all()
    assert values[-1]['baseline'].startswith('monitoring against the baseline')
    assert statuses[-1].level[0] == 2                     # ERROR: the crack is confirmed
