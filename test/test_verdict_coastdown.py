# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
One verdict on a coast-down: a healthy pass against a two-pass baseline is not a crack.

The case reported against the old `analyze`: healthy 35 -> 12 Hz coast-downs in 60 s of one
machine (docs/transients/simulation_coastdown.yaml) with the `typical` nuisances (runout,
unstated noise, asymmetry, misalignment, drift, jitter; docs/nuisances.md), a transient
baseline learned from two of them, a third judged against it. A window or two over the
threshold near a resonance is the false-alarm rate at work; the verdict is the live
localiser's (ERROR after judge.danger_windows windows in a row), so the record is
``detected: false`` with nothing located, and its table says how many windows were judged
and over the threshold. A 0.4 crack on the same machine is detected and located within one
element, so the test cannot pass by never alarming.
"""

import json
import pathlib

import pytest

from rotor_crack_monitor import cli

pytestmark = pytest.mark.slow

ROOT = pathlib.Path(__file__).resolve().parents[1]
MONITOR = ROOT / 'docs' / 'transients' / 'monitor_coastdown.yaml'
# the benchmark's machine (nuisances typical, machine_seed 11: the same runout and probe
# gains in every run; each run its own noise, drift and jitter seed)
SIMULATION = ROOT / 'docs' / 'transients' / 'simulation_coastdown.yaml'
PROFILE = 'ramp:35:12:60'


@pytest.fixture(scope='module')
def coastdowns(tmp_path_factory):
    root = tmp_path_factory.mktemp('verdict_coastdown')
    out = {}
    for name, seed, depth in (('h1', 1, 0.0), ('h2', 2, 0.0), ('h3', 3, 0.0),
                              ('crack', 4, 0.4)):
        out[name] = root / name
        assert cli.main(['simulate', '--config', str(SIMULATION), '--duration', '62',
                         '--speed-profile', PROFILE, '--nuisance-seed', str(seed),
                         '--crack-element', '18', '--crack-depth', str(depth),
                         '--out', str(out[name])]) == 0
    out['baseline'] = root / 'two_passes.json'
    # from 35 Hz the probes read beyond their 2 mm linear range near the critical speed: those
    # windows are NOT OK, and left out as the benchmark leaves them out
    assert cli.main(['calibrate', str(out['h1']), str(out['h2']), '--config', str(MONITOR),
                     '--leave-out-not-ok', '--out', str(out['baseline'])]) == 0
    return out


def _analyze(bag, baseline, capsys):
    capsys.readouterr()
    assert cli.main(['analyze', str(bag), '--baseline', str(baseline), '--json']) == 0
    return json.loads(capsys.readouterr().out)


def test_healthy_coast_down_is_not_a_crack(coastdowns, capsys):
    res = _analyze(coastdowns['h3'], coastdowns['baseline'], capsys)
    assert res['baseline']['kind'] == 'transient' and res['baseline']['passes'] == 2
    assert res['judged_windows'] > 60          # judged, not gated away
    assert res['detected'] is False and res['status'] == 'no crack'
    assert res['located_element'] is None and res['position_m'] is None
    assert res['first_alarm_t_s'] is None and res['error_windows'] == 0
    assert all(w['element'] is None for w in res['windows'])


def test_cracked_coast_down_is_located(coastdowns, capsys):
    res = _analyze(coastdowns['crack'], coastdowns['baseline'], capsys)
    assert res['detected'] is True and res['status'] == 'crack'
    assert abs(res['located_element'] - 18) <= 1
    first = [w for w in res['windows'] if w['level'] == 'ERROR'][0]
    assert res['first_alarm_t_s'] == first['t_end_s']
    # the ERROR window completes judge.danger_windows (5) detected windows in a row
    i = res['windows'].index(first)
    assert all(w['detected'] for w in res['windows'][i - 4:i + 1])
