# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Channel health (issue 26, items 1 and 2): each check, and judging with what is left.

Each check runs on a record whose answer is known from its construction: a healthy record is
OK on every channel; a zeroed probe pair is dead, a 1e30 burst outside the linear range,
probes x 1e6 implausible, a frozen angle frozen, a clipped sine clipped; a channel is OK again
after one good segment. Through the pipeline (`core.monitor.offline.analyze_record`, what
`analyze` runs): a window over NOT OK samples is never judged, no location ever comes from
NOT OK data, a record of which nothing could be judged says 'not judged', and a record
without faults gets exactly the verdict it got without the checks.
"""

import dataclasses
import pathlib

import numpy as np
import pytest

from rotor_crack_monitor import api
from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.monitor import health
from rotor_crack_monitor.core.monitor import learn
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.health import ChannelHealth
from rotor_crack_monitor.core.monitor.health import HealthSettings
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.learn import learn_from_records
from rotor_crack_monitor.core.monitor.offline import analyze_record
from rotor_crack_monitor.core.monitor.offline import OfflineMonitor
from rotor_crack_monitor.core.monitor.settings import MonitorConfig
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.reporting.html_report import channels_section

BAGS = pathlib.Path(__file__).resolve().parents[1] / 'bags'
DT = 1e-3
SPEED = 2 * np.pi * 27.0
PROBES = tuple(f'y{i}' for i in range(1, 7))


def synthetic(duration_s=3.0, amplitude_m=1e-4, speed_rad_s=SPEED, seed=0):
    """Return a 1 kHz record: 1X and 2X on six probes, small noise, an AMB tone."""
    n = int(round(duration_s / DT))
    t = np.arange(n) * DT
    speed = np.full(n, speed_rad_s)
    angle = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * DT)])
    rng = np.random.default_rng(seed)
    probes = np.column_stack([amplitude_m * np.cos(angle + j) + 0.1 * amplitude_m
                              * np.cos(2 * angle - j) for j in range(6)])
    probes += 1e-7 * rng.standard_normal(probes.shape)
    force = np.column_stack([10 * np.sin(2 * np.pi * 37 * t), 10 * np.cos(2 * np.pi * 37 * t)])
    return RigRecord(t, probes, force, angle, speed)


def replace(record, **arrays):
    """Return `record` with some of its arrays replaced."""
    return dataclasses.replace(record, **arrays)


def feed(record, block=50, settings=None):
    """Run a `ChannelHealth` over `record` in blocks; return it and every segment."""
    mon = ChannelHealth(DT, settings)
    segments = []
    for piece in record.blocks(block):
        segments += mon.update(piece)
    return mon, segments


def not_ok_names(segments):
    """Return the channels NOT OK in any of `segments`."""
    return sorted({name for s in segments for name in s.faults})


def kinds(segments, name):
    """Return the fault kinds of channel `name` over `segments`."""
    return {f.kind for s in segments for f in s.faults.get(name, ())}


# -- the checks --------------------------------------------------------------------------------
def test_healthy_synthetic_record_is_ok_on_every_channel():
    """Every channel OK in every segment; names as on the rig topics."""
    mon, segments = feed(synthetic())
    assert mon.names == PROBES + ('fx', 'fy', 'angle', 'speed')
    assert len(segments) == 6 and not not_ok_names(segments)
    assert all(st.ok and not st.ever_not_ok for st in mon.states.values())


@pytest.mark.parametrize('bag', ['healthy_27hz', 'crack_e16_mu040'])
def test_simulated_bags_are_ok_on_every_channel(bag):
    """The project's simulated records (a 1 mm pp probe pair included) pass every check."""
    record = api.read_bag(BAGS / bag).record
    mon, segments = feed(record, block=1000)
    assert len(segments) == 24 and not not_ok_names(segments)


def test_zeroed_probe_pair_is_dead():
    """y3, y4 all zeros: those two NOT OK 'dead (flat)', every other channel OK."""
    rec = synthetic()
    probes = rec.probes_m.copy()
    probes[:, 2:4] = 0.0
    mon, segments = feed(replace(rec, probes_m=probes))
    assert not_ok_names(segments) == ['y3', 'y4']
    assert kinds(segments, 'y3') == {health.DEAD} == kinds(segments, 'y4')
    assert [n for n, st in mon.states.items() if not st.ok] == ['y3', 'y4']
    assert mon.states['y3'].not_ok_s == pytest.approx(3.0)


def test_stuck_constant_probe_is_dead():
    """A probe stuck at a constant non-zero reading is flat too."""
    rec = synthetic()
    probes = rec.probes_m.copy()
    probes[:, 0] = 3.2e-4
    _mon, segments = feed(replace(rec, probes_m=probes))
    assert not_ok_names(segments) == ['y1'] and kinds(segments, 'y1') == {health.DEAD}


def test_burst_is_outside_the_linear_range_and_recovers_after_one_segment():
    """1e30 m over 1.2..1.3 s: NOT OK in that segment only; OK again from the next one."""
    rec = synthetic()
    probes = rec.probes_m.copy()
    burst = (rec.t_s >= 1.2) & (rec.t_s < 1.3)
    probes[burst] = 1e30
    mon, segments = feed(replace(rec, probes_m=probes))
    bad = [s for s in segments if s.faults]
    assert [s.index for s in bad] == [2]   # the segment 1.0..1.5 s
    assert set(bad[0].faults) == set(PROBES)
    assert health.OUT_OF_RANGE in kinds(bad, 'y1')
    assert health.IMPLAUSIBLE_VALUE in kinds(bad, 'y1')
    # the bank read NOT OK data: it restarts after the first good segment, once
    assert [s.index for s in segments if s.restart_after] == [3]
    assert segments[3].recovered == PROBES
    assert all(st.ok for st in mon.states.values())
    assert mon.states['y1'].since_t_s == pytest.approx(1.5)


def test_probes_scaled_by_a_million_are_not_ok():
    """10 cm of vibration: outside the linear range, implausible amplitude and value."""
    rec = synthetic()
    _mon, segments = feed(replace(rec, probes_m=rec.probes_m * 1e6))
    assert not_ok_names(segments) == list(PROBES)
    assert {health.OUT_OF_RANGE, health.IMPLAUSIBLE_VALUE} <= kinds(segments, 'y2')
    assert all(s.faults for s in segments)


def test_amplitude_above_the_plausible_peak_to_peak_is_implausible():
    """4.4 mm pp within a 5 mm linear range: implausible amplitude, not outside the range."""
    rec = synthetic(amplitude_m=2e-3)
    _mon, segments = feed(rec, settings=HealthSettings(linear_range_m=5e-3))
    assert kinds(segments, 'y1') == {health.IMPLAUSIBLE_AMPLITUDE}
    _mon, segments = feed(synthetic(amplitude_m=1.6e-3))   # 3.5 mm pp, as near the critical
    assert not not_ok_names(segments)


def test_frozen_angle_is_not_ok():
    """The angle stuck at 0 while the speed says 27 Hz: 'shaft angle frozen'."""
    rec = synthetic()
    _mon, segments = feed(replace(rec, shaft_angle_rad=np.zeros(len(rec))))
    assert not_ok_names(segments) == ['angle']
    assert kinds(segments, 'angle') == {health.FROZEN}
    assert '27 Hz' in segments[0].faults['angle'][0].detail


@pytest.mark.parametrize('factor, bad', [(0.95, True), (1.05, True), (0.99, False)])
def test_angle_off_the_speed_is_missing_or_extra_pulses(factor, bad):
    """An angle advancing 5 % slower or faster than the speed: inconsistent; 1 %: OK."""
    rec = synthetic()
    _mon, segments = feed(replace(rec, shaft_angle_rad=rec.shaft_angle_rad * factor))
    assert not_ok_names(segments) == (['angle'] if bad else [])
    if bad:
        assert kinds(segments, 'angle') == {health.INCONSISTENT}


def test_wrapped_angle_is_inconsistent():
    """An angle wrapped to [0, 2 pi) breaks the contract's unwrapped angle: NOT OK."""
    rec = synthetic()
    _mon, segments = feed(replace(rec, shaft_angle_rad=np.mod(rec.shaft_angle_rad, 2 * np.pi)))
    assert not_ok_names(segments) == ['angle']


def test_clipped_sine_is_clipped():
    """A sine clipped at 80 % of its amplitude (a saturated DAQ) is clipped."""
    rec = synthetic()
    probes = rec.probes_m.copy()
    top = 0.8 * np.max(probes[:, 4])
    probes[:, 4] = np.minimum(probes[:, 4], top)
    _mon, segments = feed(replace(rec, probes_m=probes))
    assert not_ok_names(segments) == ['y5'] and kinds(segments, 'y5') == {health.CLIPPED}


def test_exactly_periodic_signal_is_not_clipped():
    """25 Hz sampled at 1 kHz, no noise: the peak repeats exactly once a period, no rail."""
    rec = synthetic(speed_rad_s=2 * np.pi * 25.0)
    angle = rec.shaft_angle_rad
    probes = np.column_stack([1e-4 * np.cos(np.round(angle / (2 * np.pi / 40)) * 2 * np.pi
                                            / 40 + j) for j in range(6)])
    _mon, segments = feed(replace(rec, probes_m=probes))
    assert not not_ok_names(segments)


@pytest.mark.parametrize('speed_hz, kind', [(-1.0, health.NEGATIVE), (2000.0, health.TOO_FAST)])
def test_implausible_speed_is_not_ok(speed_hz, kind):
    """A negative speed or one above max_speed_hz (with a matching angle): speed NOT OK."""
    rec = synthetic(speed_rad_s=2 * np.pi * speed_hz, duration_s=1.0)
    _mon, segments = feed(rec)
    assert not_ok_names(segments) == ['speed'] and kinds(segments, 'speed') == {kind}


def test_forces_flat_is_ok_and_implausible_is_not():
    """No exciter (zero force) is OK; 10 MN is not."""
    rec = synthetic(duration_s=1.0)
    _mon, segments = feed(replace(rec, amb_force_n=np.zeros_like(rec.amb_force_n)))
    assert not not_ok_names(segments)
    _mon, segments = feed(replace(rec, amb_force_n=np.full_like(rec.amb_force_n, 1e7)))
    assert not_ok_names(segments) == ['fx', 'fy']


def test_states_do_not_depend_on_the_block_size():
    """Blocks of 37 samples (live) or 1000 (offline): the same segments and window faults."""
    rec = synthetic(duration_s=4.0)
    probes = rec.probes_m.copy()
    probes[(rec.t_s >= 1.7) & (rec.t_s < 1.75), 1] = 1e30
    rec = replace(rec, probes_m=probes)
    live, seg_live = feed(rec, block=37)
    offline, seg_offline = feed(rec, block=1000)
    assert [(s.index, s.faults, s.recovered) for s in seg_live] == \
        [(s.index, s.faults, s.recovered) for s in seg_offline]
    for t0, t1 in ((0.0, 1.499), (1.0, 2.999), (1.0, 1.7), (1.2, 1.76), (2.0, 3.999)):
        assert live.window_faults(t0, t1) == offline.window_faults(t0, t1), (t0, t1)
    assert offline.window_faults(1.0, 2.999) == {'y2': (health.OUT_OF_RANGE,
                                                        health.IMPLAUSIBLE_VALUE)}
    assert offline.window_faults(1.0, 1.699) == {}    # ends just before the burst
    assert offline.window_faults(2.0, 3.999) == {}


def test_faults_text_groups_the_channels():
    """The window reason the judge gives: channels grouped by their faults."""
    text = health.faults_text((('y3', (health.DEAD,)), ('y4', (health.DEAD,)),
                               ('angle', (health.FROZEN,))))
    assert text == ('channels y3, y4 NOT OK: dead (flat); channel angle NOT OK: shaft angle '
                    'frozen')


def test_indicator_rows_carry_the_not_ok_channels():
    """The `not_ok` column: a bit mask of the rig's channels, back to their names."""
    names = health.channel_names(6, 1)
    ind = Indicators(0.0, 1.999, *(np.zeros(2) for _ in range(9)), np.zeros((2, 4), complex),
                     SPEED, 2000, not_ok=(('y3', (health.DEAD,)), ('angle', (health.FROZEN,))))
    rows = contract.indicators_to_rows(ind, names)
    column = contract.indicator_channels(4).index(contract.Channel('not_ok', '1'))
    assert rows[:, column].tolist() == [2.0 ** 2 + 2.0 ** 8] * 2
    back = contract.indicators_from_rows(rows, Indicators, names)
    assert back.not_ok == (('y3', ()), ('angle', ()))
    assert health.faults_text(back.not_ok) == 'channels y3, angle NOT OK'
    ind.not_ok = ()
    assert contract.indicators_from_rows(contract.indicators_to_rows(ind, names), Indicators,
                                         names).not_ok == ()
    rows[:, column] = 0.5
    with pytest.raises(contract.BlockDecodeError, match='not a channel bit mask'):
        contract.indicators_from_rows(rows, Indicators, names)


def test_settings_load_from_the_monitor_config(tmp_path):
    """`health:` in monitor.yaml, strict; enabled: false switches the checks off."""
    path = tmp_path / 'monitor.yaml'
    path.write_text('monitor:\n  health:\n    linear_range_m: 0.001\n    enabled: false\n')
    monitor = config_mod.load_section(MonitorConfig, 'monitor.yaml', 'monitor', path)
    assert monitor.health == HealthSettings(linear_range_m=1e-3, enabled=False)
    path.write_text('monitor:\n  health:\n    linear_range_m: -1.0\n')
    with pytest.raises(config_mod.ConfigError, match='linear_range_m'):
        config_mod.load_section(MonitorConfig, 'monitor.yaml', 'monitor', path)


# -- judging with what is left (offline, as analyze) -------------------------------------------
@pytest.fixture(scope='module')
def bags():
    """Return the monitor config, the rig and the two sample records (12 s each)."""
    monitor, _ = api.monitor_and_baseline()
    healthy = api.read_bag(BAGS / 'healthy_27hz')
    cracked = api.read_bag(BAGS / 'crack_e16_mu040')
    return monitor, healthy.rig, healthy.record, cracked.record


def _windows_over(result, t0, t1):
    return [w for w in result['windows'] if w['t_start_s'] < t1 and w['t_end_s'] >= t0]


def test_burst_on_a_healthy_record_is_never_located(bags):
    """2 s of 1e30 m on every probe: the windows over it not judged, naming the channels."""
    monitor, rig, healthy, _ = bags
    probes = healthy.probes_m.copy()
    probes[(healthy.t_s >= 5.0) & (healthy.t_s < 7.0)] = 1e30
    out = analyze_record(replace(healthy, probes_m=probes), monitor, rig).to_dict()
    assert out['located_element'] is None and not out['detected']
    assert all(w['element'] is None and w['top_element'] is None or w['judged']
               for w in out['windows'])
    over = _windows_over(out, 5.0, 7.0)
    assert over and all(not w['judged'] for w in over)
    assert all('channels y1, y2, y3, y4, y5, y6 NOT OK: outside the linear range'
               in w['reason'] for w in over)
    assert all(w['judged'] for w in out['windows'] if w not in over)
    channels = {c['name']: c for c in out['channels']}
    assert channels['y1']['state'] == 'NOT OK' and channels['y1']['not_ok_s'] == 2.0
    assert channels['y1']['not_ok_windows'] == len(over)
    assert channels['angle']['state'] == 'OK' and channels['speed']['not_ok_windows'] == 0
    assert any(w.startswith('channels y1, y2, y3, y4, y5, y6 NOT OK for 2 s')
               for w in out['warnings'])
    # the bank restarts once the probes are OK again for a segment (7.0..7.5 s)
    assert any('OK again from t = 7.5000 s' in e for e in out['events'])


def test_live_blocks_and_offline_blocks_give_the_same_windows_and_restarts(bags):
    """50-sample blocks (live) or 1000 (offline): the same windows, NOT OK marks, restarts."""
    monitor, rig, healthy, _ = bags
    probes = healthy.probes_m.copy()
    probes[(healthy.t_s >= 5.03) & (healthy.t_s < 5.13), 2] = 1e30
    record = replace(healthy, probes_m=probes)
    offline = OfflineMonitor.build(build_model(rig), monitor)
    runs = [offline.run(record, block_samples=n) for n in (50, 1000)]
    for run in runs:
        assert [(w.t_end_s, w.not_ok) for w in run.windows] == \
            [(w.t_end_s, w.not_ok) for w in runs[1].windows]
        assert [(e.kind, e.t_s) for e in run.events] == [('channel_ok', 6.0)]
        np.testing.assert_allclose(np.stack([w.harmonics_x for w in run.windows]),   # rounding
                                   np.stack([w.harmonics_x for w in runs[1].windows]),
                                   rtol=1e-9, atol=1e-15)
    assert [w.t_end_s for w in runs[1].windows if w.not_ok] == pytest.approx([5.999])


def test_dead_probe_pair_on_a_cracked_record_never_locates_elsewhere(bags):
    """y3, y4 zero for 12 s on the 0.4 crack at element 16: not judged, never element 26."""
    monitor, rig, _, cracked = bags
    probes = cracked.probes_m.copy()
    probes[:, 2:4] = 0.0
    out = analyze_record(replace(cracked, probes_m=probes), monitor, rig).to_dict()
    assert out['located_element'] is None or abs(out['located_element'] - 16) <= 1
    assert out['status'] == 'not judged' and out['judged_windows'] == 0
    assert list(out['not_judged']) == ['channels y3, y4 NOT OK: dead (flat)']


def test_all_probes_zero_on_a_cracked_record_is_not_judged(bags):
    """Never 'no crack': nothing could be judged and the record says so."""
    monitor, rig, _, cracked = bags
    out = analyze_record(replace(cracked, probes_m=np.zeros_like(cracked.probes_m)), monitor,
                         rig).to_dict()
    assert out['status'] == 'not judged' and out['located_element'] is None
    assert all(c['state'] == ('NOT OK' if c['name'] in PROBES else 'OK')
               for c in out['channels'])


def test_frozen_angle_is_not_judged(bags):
    """The angle frozen at 0 at 27 Hz (was: located at element 23, no warning)."""
    monitor, rig, _, cracked = bags
    out = analyze_record(replace(cracked, shaft_angle_rad=np.zeros(len(cracked))), monitor,
                         rig).to_dict()
    assert out['status'] == 'not judged' and out['located_element'] is None
    assert list(out['not_judged']) == ['channel angle NOT OK: shaft angle frozen']


@pytest.mark.parametrize('which', [2, 3])
def test_records_without_faults_get_the_same_verdict(bags, which):
    """Healthy and cracked records: to_dict() as without the checks (but for `channels`)."""
    monitor = bags[0]
    record = bags[which]
    with_checks = analyze_record(record, monitor, bags[1]).to_dict()
    off = dataclasses.replace(monitor, health=HealthSettings(enabled=False))
    without = analyze_record(record, off, bags[1]).to_dict()
    assert without.pop('channels') == []
    channels = with_checks.pop('channels')
    assert [c['name'] for c in channels] == list(PROBES) + ['fx', 'fy', 'angle', 'speed']
    assert all(c['state'] == 'OK' and c['not_ok_windows'] == 0 for c in channels)
    assert with_checks == without
    assert with_checks['status'] == ('no crack' if which == 2 else 'crack')


def test_calibrate_never_learns_from_not_ok_samples(bags, monkeypatch):
    """NOT OK samples: the record refused, or (asked) those windows left out with a warning."""
    monitor, rig, healthy, _ = bags
    probes = healthy.probes_m.copy()
    probes[:, 4] = 0.0
    for leave_out in (False, True):   # NOT OK throughout: refused either way
        with pytest.raises(BaselineError, match=r'healthy\.bag: every window \(10\) over '
                                                r'samples of NOT OK channels \(channel y5 NOT '
                                                r'OK: dead'):
            learn_from_records([replace(healthy, probes_m=probes)], monitor, rig,
                               sources=('healthy.bag',), leave_out_not_ok=leave_out)
    # 0.2 s of y5 at 1 m (12 s are too few windows for a real baseline: the learning itself is
    # stubbed, it receives the windows' probe coefficients)
    monkeypatch.setattr(learn.change, 'learn_for_monitor', lambda y, *args: y)
    monkeypatch.setattr(learn, 'summary', lambda base, window_samples: {})
    monkeypatch.setattr(learn, 'own_exceedance_warnings', lambda base: [])
    probes = healthy.probes_m.copy()
    probes[(healthy.t_s >= 5.0) & (healthy.t_s < 5.2), 4] = 1.0
    burst = [replace(healthy, probes_m=probes)]
    with pytest.raises(BaselineError, match=r'healthy\.bag: 1 of 8 windows over samples of NOT '
                                            r'OK channels \(channel y5 NOT OK: outside the '
                                            r'linear range, clipped, implausible amplitude; t = '
                                            r'4\.000\.\.5\.999 s\): .*--leave-out-not-ok'):
        learn_from_records(burst, monitor, rig, sources=('healthy.bag',))
    cal = learn_from_records(burst, monitor, rig, sources=('healthy.bag',),
                             leave_out_not_ok=True)
    assert cal.baseline.shape[0] == 7   # 8 windows (the restart after the burst costs 2)
    assert cal.warnings[0] == ('healthy.bag: 1 of 8 windows left out, over samples of NOT OK '
                               'channels (channel y5 NOT OK: outside the linear range, '
                               'clipped, implausible amplitude; t = 4.000..5.999 s)')
    # bags/healthy_27hz is `simulate` without noise (bags/README.md): said too (issue 23)
    assert len(cal.warnings) == 2 and cal.warnings[1].startswith(
        'healthy.bag: probes y1, y2, y3, y4, y5, y6 look noise-free')


def test_report_table_names_the_not_ok_channels():
    """The report's channel table: state, time NOT OK, windows, reasons; the note names them."""
    page = channels_section([
        {'name': 'y3', 'state': 'NOT OK', 'not_ok_s': 12.0, 'not_ok_windows': 10,
         'reasons': ['dead (flat): peak-to-peak 0 m <= 1e-09 m over 0.499 s']},
        {'name': 'angle', 'state': 'OK', 'not_ok_s': 0.0, 'not_ok_windows': 0, 'reasons': []}])
    assert '<td>y3</td><td>NOT OK</td><td>12</td><td>10</td><td>dead (flat)' in page
    assert 'Channels NOT OK: y3.' in page
    assert channels_section([]) == ''
