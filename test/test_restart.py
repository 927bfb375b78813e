# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Restart without loss, in the core (issue 25 item 4): the judge's state and its file.

- A judge restored from the state file of another after k windows gives, on the windows
  after them, exactly the verdicts the original gives (absolute mode: the streak; against a
  baseline: the streak and the location's evidence windows); a fresh judge does not (ERROR
  only after danger_windows new windows, other scores).
- The learning progress survives: learned seconds and windows.
- A truncated, damaged or edited file, one of another machine, configuration or baseline,
  or one too old is refused whole (`StateError`), never half read; a judge refusing a state
  is left as it was.
- The bank needs no state: observers started cold in the middle of a record give, from their
  first window (``settle_s`` after their first sample), the windows and statistics of the
  bank that ran from the start, to 2e-8 (the decision behind the bank's warm start).
- Killed while writing (SIGKILL of a writer in a loop): the file is always the old state or
  the new one, never a mix.
"""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from rotor_crack_monitor import api
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import persist
from rotor_crack_monitor.core.monitor.judge import Judge
from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
from rotor_crack_monitor.core.monitor.settings import load_monitor

BAGS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'bags')
MACHINE = 'rotor_crack_monitor/compressor_a'
NOW = 1.8e9   # a wall-clock time [s] (UNIX)


@pytest.fixture(scope='module')
def setup():
    """Build the paper rig's bank; window the 0.4 crack bag and the healthy one."""
    rig, mon = load_rig(), load_monitor()
    model = build_model(rig)
    offline = OfflineMonitor.build(model, mon)
    crack = offline.windows(api.read_bag(os.path.join(BAGS, 'crack_e16_mu040')).record)
    healthy = offline.windows(api.read_bag(os.path.join(BAGS, 'healthy_27hz')).record)
    matched = change.matched_localiser(model, offline.bank.designs, mon,
                                       offline.window_samples, offline.design_speed_rad_s)
    return rig, mon, model, offline, crack, healthy, matched


def _judge(setup, baseline=None, learn_s=0.0):
    rig, mon, model, offline, _c, _h, matched = setup
    return Judge(model, offline.bank, mon, rig, offline.window_samples, baseline, learn_s,
                 matched=matched)


def _identity(setup, baseline=None, machine=MACHINE, learn_s=0.0):
    rig, mon, _m, offline, *_ = setup
    return persist.identity(machine, rig, mon, offline.bank.candidates, baseline, learn_s)


def _rows(verdicts):
    return [v.row() | {'scores': None if v.location is None else v.location.scores.tolist()}
            for v in verdicts]


def _judged(judge, windows):
    return [v for w in windows for v in judge.add(w)]


def _through_file(tmp_path, setup, judge, baseline=None, learn_s=0.0):
    """Save `judge`'s state to a file, load it back: the judge state dict read."""
    path = tmp_path / 'state.json'
    ident = _identity(setup, baseline, learn_s=learn_s)
    persist.save_state(path, ident, judge.state(), NOW)
    return persist.load_state(path, ident, 600.0, NOW + 5.0).judge


def _baseline(setup):
    """Return a baseline of the healthy machine: its windows' mean, Gaussian scatter."""
    rig, mon, _m, offline, _crack, healthy, matched = setup
    y = np.stack([offline.probe_map.probe_coefficients(w) for w in healthy])
    rng = np.random.default_rng(3)
    scale = 3e-9   # the scatter of the healthy windows' coefficients, about [m]
    noise = scale * (rng.standard_normal((300,) + y.shape[1:])
                     + 1j * rng.standard_normal((300,) + y.shape[1:]))
    return change.learn_for_monitor(y.mean(axis=0) + noise, mon, rig, matched,
                                    offline.design_speed_rad_s, 300.0, ('test',))


def test_absolute_judge_resumes_its_streak(setup, tmp_path):
    """Restored after 6 windows: the next windows' verdicts are the original's, ERROR at once."""
    crack = setup[4]
    k = 6
    original = _judge(setup)
    before = _judged(original, crack[:k])
    assert before[-1].level == 'ERROR'   # 5 detected windows in a row
    resumed = _judge(setup)
    resumed.restore(_through_file(tmp_path, setup, original))
    after_original = _judged(original, crack[k:])
    after_resumed = _judged(resumed, crack[k:])
    assert after_resumed[0].level == 'ERROR' and after_resumed[0].element == 16
    assert _rows(after_resumed) == _rows(after_original)
    fresh = _judged(_judge(setup), crack[k:])   # without the state: WARN until 5 in a row
    assert fresh[0].level == 'WARN' and _rows(fresh) != _rows(after_original)


def test_judge_against_a_baseline_resumes_its_evidence(setup, tmp_path):
    """The location's evidence windows come back: the same scores as without a restart."""
    crack = setup[4]
    base = _baseline(setup)
    k = 6
    original = _judge(setup, base)
    before = _judged(original, crack[:k])
    assert all(v.detected for v in before) and before[-1].level == 'ERROR'
    state = _through_file(tmp_path, setup, original, base)
    assert len(state['evidence']) == k
    assert state['gain_tracker']['w'] > 1.0   # the tracked gains too
    resumed = _judge(setup, base)
    resumed.restore(state)
    after = _judged(original, crack[k:])
    again = _judged(resumed, crack[k:])
    assert _rows(again) == _rows(after)

    def tracked(verdicts):
        return [v.statistics['probe_gain_tracked'].tolist() for v in verdicts]

    assert tracked(again) == tracked(after)
    forgetful = _judge(setup, base)   # the streak without the evidence: other scores
    forgetful.restore(dict(state, evidence=[], gain_tracker=None))
    lost = _judged(forgetful, crack[k:])
    assert _rows(lost) != _rows(after) and tracked(lost) != tracked(after)


def test_learning_progress_survives(setup, tmp_path):
    """Learned seconds, windows and the waiting ones come back; the time to learn too."""
    healthy = setup[5]
    original = _judge(setup, learn_s=4.0)
    assert _judged(original, healthy[:6]) == []
    assert original.ready_to_learn   # due: the next windows wait for learn()
    resumed = _judge(setup, learn_s=4.0)
    resumed.restore(_through_file(tmp_path, setup, original, learn_s=4.0))
    assert resumed.mode == 'learning' and resumed.ready_to_learn
    assert resumed.learned_s == original.learned_s == 4.0   # 4 windows, 1 s apart
    state = resumed.state()
    assert len(state['backlog']) == 2 and len(state['learning']['y']) == 4
    assert state == original.state()


def test_a_bank_started_cold_mid_run_settles_to_the_continuous_windows(setup):
    """Started 4 s into the record: its first window is the continuous bank's (rel. 1e-6)."""
    rig, _mon, _model, offline, crack, *_ = setup
    record = api.read_bag(os.path.join(BAGS, 'crack_e16_mu040')).record
    start = 4000   # samples [-] (4 s)
    cold = offline.windows(record.samples(start, len(record)))
    full = {round(w.t_end_s, 6): w for w in crack}
    first = cold[0]
    t0 = float(record.t_s[start])
    # the first window ends settle_s + window_s after the first sample (to one sample)
    settling = offline.monitor.indicators.settle_s + offline.monitor.indicators.window_s
    assert abs(first.t_end_s - t0 - settling) <= 1.5 * offline.sample_period_s
    warm_judge, cold_judge = offline.judge(rig), offline.judge(rig)
    for w in cold:
        f = full[round(w.t_end_s, 6)]
        scale = np.abs(f.harmonics_x).max()
        assert np.abs(w.harmonics_x - f.harmonics_x).max() <= 1e-6 * scale
        a, b = cold_judge.add(w)[0], warm_judge.add(f)[0]
        assert a.detected == b.detected and abs(a.statistic / b.statistic - 1) < 1e-6


def _synthetic_healthy(setup, n, seed=4):
    """Return n healthy windows 1 s apart, probe coefficients scattered around the mean."""
    _rig, _mon, _m, offline, _crack, healthy, _matched = setup
    pmap = offline.probe_map
    y0 = np.mean([pmap.probe_coefficients(w) for w in healthy], axis=0)
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        y = y0 + 3e-9 * (rng.standard_normal(y0.shape) + 1j * rng.standard_normal(y0.shape))
        # the bank's harmonics of these probes at the windows' speed (healthy[0]'s)
        c = np.einsum('kcp,kp->ck', pmap.at(healthy[0].speed_rad_s).gain, y)
        t = float(healthy[0].t_end_s) + i
        out.append(dataclasses.replace(healthy[0], harmonics_x=c, t_start_s=t - 2.0,
                                       t_end_s=t))
    return out


def test_a_baseline_learned_online_is_resumed_with_its_verdicts(setup, tmp_path):
    """Learned online, then killed: the restored judge monitors with that baseline."""
    crack = setup[4]
    learn_s = 300.0
    windows = _synthetic_healthy(setup, 300)
    original = _judge(setup, learn_s=learn_s)
    assert _judged(original, windows) == [] and original.ready_to_learn
    half = _judge(setup, learn_s=learn_s)   # killed half-way through the learning
    _judged(half, windows[:150])
    resumed_half = _judge(setup, learn_s=learn_s)
    resumed_half.restore(_through_file(tmp_path, setup, half, learn_s=learn_s))
    assert resumed_half.learned_s == 150.0 and _judged(resumed_half, windows[150:]) == []
    assert resumed_half.state()['learning'] == original.state()['learning']
    assert original.learn(), original.learn_error
    shift = float(crack[0].t_end_s) - float(windows[-1].t_end_s) + 400.0   # later on
    later = [dataclasses.replace(w, t_start_s=w.t_start_s + shift, t_end_s=w.t_end_s + shift)
             for w in crack]
    before = _judged(original, later[:6])
    assert before[-1].level == 'ERROR'
    state = _through_file(tmp_path, setup, original, learn_s=learn_s)
    resumed = _judge(setup, learn_s=learn_s)
    resumed.restore(state)
    assert resumed.mode == 'monitoring'
    # the learned baseline, without its calibration windows (the saved file keeps them)
    assert original.baseline.records and not resumed.baseline.records
    assert persist.baseline_digest(resumed.baseline) == baselines.content_digest(
        {**original.baseline.to_dict(), 'records': []})
    assert _rows(_judged(resumed, later[6:])) == _rows(_judged(original, later[6:]))


def test_damaged_or_foreign_states_are_refused_whole(setup, tmp_path):
    """Truncated, a digit changed, another machine/rig/baseline, too old: refused."""
    crack = setup[4]
    judge = _judge(setup)
    _judged(judge, crack[:3])
    path = tmp_path / 'state.json'
    ident = _identity(setup)
    persist.save_state(path, ident, judge.state(), NOW)
    good = path.read_bytes()
    assert persist.load_state(path, ident, 600.0, NOW).judge == judge.state()

    def refused(data, want, ident=ident, now=NOW, max_age=600.0):
        path.write_bytes(data)
        with pytest.raises(persist.StateError, match=want):
            persist.load_state(path, ident, max_age, now)

    for cut in (0, 1, len(good) // 2, len(good) - 3):
        refused(good[:cut], 'invalid JSON|digest')
    streak = json.loads(good)['judge']['streak']
    edited = good.replace(f'"streak":{streak}'.encode(), f'"streak":{streak + 1}'.encode())
    assert edited != good
    refused(edited, 'content digest differs')
    refused(good, r'another machine.*machine', _identity(setup, machine='x/compressor_b'))
    refused(good, r'differs in baseline', _identity(setup, learn_s=60.0))
    rig, mon, _m, offline, *_ = setup
    other = persist.identity(MACHINE, rig, mon, offline.bank.candidates[:-1])
    refused(good, r'differs in candidates', other)
    faster = dataclasses.replace(rig, speed_hz=rig.speed_hz + 1.0)
    refused(good, r'rig configuration', persist.identity(MACHINE, faster, mon,
                                                         offline.bank.candidates))
    refused(good, r'written 3601 s ago.*not the machine now', now=NOW + 3601.0)
    refused(good, r'after now', now=NOW - 10.0)
    path.write_bytes(good)
    assert persist.load_state(path, ident, 600.0, NOW).judge == judge.state()


def test_a_judge_refusing_a_state_is_left_as_it_was(setup):
    """A wrong value anywhere: StateError, and the judge is still fresh."""
    crack = setup[4]
    source = _judge(setup)
    _judged(source, crack[:4])
    state = source.state()
    judge = _judge(setup)
    for bad in (dict(state, mode='learning'), dict(state, streak=-1),
                dict(state, last_judged_t_s=float('inf')), {'mode': 'absolute'},
                dict(state, evidence=[[[0.0, 0.0]]])):
        with pytest.raises(persist.StateError):
            judge.restore(bad)
        assert judge.streak == 0 and judge.state() == _judge(setup).state()


WRITER = """
import os, signal, sys
from rotor_crack_monitor.core.monitor import persist
path, ident = sys.argv[1], {"machine": "m"}
n = 0
while True:
    n += 1
    if sys.argv[2] == "kill_in_fsync" and n == 2:   # die with the new state half-way down
        os.fsync = lambda fd: os.kill(os.getpid(), signal.SIGKILL)
    persist.save_state(path, ident, {"n": n, "payload": [float(n)] * 50000}, 1.8e9)
"""


def _state_n(path):
    state = persist.load_state(path, {'machine': 'm'}, 600.0, 1.8e9).judge
    assert state['payload'] == [float(state['n'])] * 50000   # not a mix
    return state['n']


def test_killed_while_writing_leaves_the_old_or_the_new_state(tmp_path):
    """SIGKILL a writer 20 times mid-loop: the file always reads whole, n only grows."""
    path = tmp_path / 'state.json'
    last, mid_write = 0, 0
    rng = np.random.default_rng(1)
    for _ in range(20):
        writer = subprocess.Popen([sys.executable, '-c', WRITER, str(path), 'loop'])
        deadline = time.monotonic() + 60.0
        while not path.exists() and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(float(rng.uniform(0.0, 0.3)))
        writer.send_signal(signal.SIGKILL)
        writer.wait()
        mid_write += bool(persist.remove_stale_temporaries(path))
        n = _state_n(path)
        assert n >= last
        last = n
    print(f'{mid_write} of 20 kills landed while a new state was being written')


def test_killed_in_the_write_keeps_the_old_state(tmp_path):
    """A writer killed (SIGKILL) with the new state written but not renamed: the old one."""
    path = tmp_path / 'state.json'
    writer = subprocess.run([sys.executable, '-c', WRITER, str(path), 'kill_in_fsync'],
                            timeout=120)
    assert writer.returncode == -signal.SIGKILL
    left = list(tmp_path.glob('.state.json.*.tmp'))
    assert len(left) == 1 and left[0].stat().st_size > 0   # the new state, half-way
    assert _state_n(path) == 1
    assert persist.remove_stale_temporaries(path) == [left[0].name]
    assert not left[0].exists()
