# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""import-daq: map file, units, probe rotation, keyphasor, bad files, round trip via analyze."""

import json
import math
import pathlib
import re

import numpy as np
import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import default_rig_path
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import daq
from rotor_crack_monitor.io.bag import read_rig_record

SQ = 1.0 / math.sqrt(2.0)
UM = 1e-6
MIL = 25.4e-6
NOTCH_DEG = 30.0
SPEED_HZ = 27.0


# -- the exporter of the test: independent of io.daq ------------------------------------------
def _pulse(angle, notch_rad, volts=5.0, ramp=0.6, width=1.0):
    """Keyphasor voltage: rises through volts/2 at angle = notch (mod 2 pi), linear ramps."""
    psi = np.mod(angle - notch_rad + np.pi, 2 * np.pi) - np.pi
    rise = np.clip(0.5 + psi / ramp, 0.0, 1.0)
    fall = np.clip(0.5 + (width - psi) / ramp, 0.0, 1.0)
    return volts * rise * fall


def export_columns(record, volts_per_m=None):
    """Return a RigRecord as DAQ channels: um (or V), probes at 45/135 deg, keyphasor."""
    scale = 1.0 / UM if volts_per_m is None else volts_per_m
    cols = {'Time': record.t_s}
    for i in range(3):
        x, y = record.probes_m[:, 2 * i], record.probes_m[:, 2 * i + 1]
        cols[f'P{i + 1}A'] = (x + y) * SQ * scale     # at 45 deg: x cos45 + y sin45
        cols[f'P{i + 1}B'] = (y - x) * SQ * scale     # at 135 deg: x cos135 + y sin135
    cols['FX'] = record.amb_force_n[:, 0]
    cols['FY'] = record.amb_force_n[:, 1]
    cols['KP'] = _pulse(record.shaft_angle_rad, math.radians(NOTCH_DEG))
    return cols


def export_csv(record, path, volts_per_m=None):
    """Write a RigRecord as a DAQ CSV (`export_columns`): no angle, a keyphasor instead."""
    cols = export_columns(record, volts_per_m)
    data = np.column_stack(list(cols.values()))
    np.savetxt(path, data, delimiter=',', header=','.join(cols), comments='', fmt='%.12g')


def write_map(path, **changes):
    """Write the map that matches `export_csv`, with top-level `changes` (None: drop a key)."""
    m = {'format': 2, 'time': {'column': 'Time', 'unit': 's'},
         'probes': [{'channels': [f'P{i}A', f'P{i}B'], 'angles_deg': [45, 135], 'unit': 'um'}
                    for i in (1, 2, 3)],
         'amb': {'fx': 'FX', 'fy': 'FY', 'unit': 'N'},
         'keyphasor': {'channel': 'KP', 'threshold_v': 2.5, 'edge': 'rising',
                       'notch_angle_deg': NOTCH_DEG}}
    m.update(changes)
    m = {k: v for k, v in m.items() if v is not None}
    path.write_text(yaml.safe_dump({'daq_map': m}))
    return path


def _synthetic_csv(path, n=600, rate=1000.0, edit=None):
    """Write a short export: probes at known positions, 27 Hz keyphasor."""
    t = np.arange(n) / rate
    angle = 2 * np.pi * SPEED_HZ * t
    x, y = 10.0 * np.cos(angle), 20.0 * np.sin(angle)   # um
    cols = {'Time': t}
    for i in range(1, 4):
        cols[f'P{i}A'] = (x + y) * SQ
        cols[f'P{i}B'] = (y - x) * SQ
    cols.update(FX=np.ones(n), FY=-np.ones(n), KP=_pulse(angle, math.radians(NOTCH_DEG)))
    if edit:
        edit(cols)
    data = np.column_stack(list(cols.values()))
    np.savetxt(path, data, delimiter=',', header=','.join(cols), comments='', fmt='%.12g')
    return path


# -- unit tests --------------------------------------------------------------------------------
def test_rotation_of_a_known_vector():
    """Angles from +x towards +y, as the rig file's (core.model.config.ProbePair)."""
    x, y = 3.0, 4.0
    r = daq.probe_rotation([45, 135])
    np.testing.assert_allclose(r @ [(x + y) * SQ, (y - x) * SQ], [x, y], rtol=1e-12)
    # probe at 0 deg reads x, at 90 deg reads y
    np.testing.assert_allclose(daq.probe_rotation([0, 90]) @ [x, y], [x, y], atol=1e-12)
    # non-orthogonal pair: 30 deg and -60 deg
    a, b = math.radians(30), math.radians(-60)
    s = [x * math.cos(a) + y * math.sin(a), x * math.cos(b) + y * math.sin(b)]
    np.testing.assert_allclose(daq.probe_rotation([30, -60]) @ s, [x, y], rtol=1e-12)
    with pytest.raises(daq.DaqError, match='parallel'):
        daq.probe_rotation([45, 225])
    # the rig file reads a probe the same way: u = x cos(a) + y sin(a)
    from rotor_crack_monitor.core.model.config import ProbePair
    pair = ProbePair(name='p', node=1, angles_deg=(30.0, -60.0))
    np.testing.assert_allclose(pair.directions @ [x, y], s, rtol=1e-12)


@pytest.mark.parametrize('pair, volts, expected_m', [
    ({'unit': 'V', 'sensitivity_mv_per_um': 7.87}, 0.787, 100 * UM),
    ({'unit': 'V', 'sensitivity_mv_per_mil': 200.0, 'offset': -10.0, 'sign': -1}, -10.4,
     2.0 * MIL),
    ({'unit': 'mils'}, 3.0, 3.0 * MIL),
    ({'unit': 'm'}, 2e-5, 2e-5),
])
def test_units_to_metres(tmp_path, pair, volts, expected_m):
    probes = [{'channels': [f'P{i}A', f'P{i}B'], 'angles_deg': [0, 90], 'unit': 'um'}
              for i in (1, 2, 3)]
    probes[0] = dict(probes[0], **pair)
    m = daq.load_daq_map(write_map(tmp_path / 'map.yaml', probes=probes, amb='none'))
    n = 200
    t = np.arange(n) / 1000.0
    table = {'Time': t, 'KP': _pulse(2 * np.pi * SPEED_HZ * t, 0.0)}
    for i in (1, 2, 3):
        table[f'P{i}A'] = np.full(n, volts if i == 1 else 1.0)
        table[f'P{i}B'] = np.zeros(n)
    rec, notes = daq.daq_to_record(table, m)
    np.testing.assert_allclose(rec.probes_m[:, 0], expected_m, rtol=1e-12)
    np.testing.assert_allclose(rec.probes_m[:, 2], UM, rtol=1e-12)
    np.testing.assert_array_equal(rec.amb_force_n, 0.0)
    assert any('zeros' in note for note in notes)


def test_keyphasor_angle_and_speed_at_constant_speed():
    t = np.arange(2000) / 2560.0
    true = 2 * np.pi * SPEED_HZ * t
    notch = math.radians(NOTCH_DEG)
    pulses = daq.keyphasor_pulses(t, _pulse(true, notch), 2.5, 'rising')
    # pulses at true angle = notch + 2 pi k
    np.testing.assert_allclose(pulses, (notch + 2 * np.pi * np.arange(pulses.size))
                               / (2 * np.pi * SPEED_HZ), atol=1e-12)
    angle, speed = daq.keyphasor_angle(t, pulses, notch)
    err = np.mod(angle - true + np.pi, 2 * np.pi) - np.pi
    assert np.abs(err).max() < 1e-9
    np.testing.assert_allclose(speed, 2 * np.pi * SPEED_HZ, rtol=1e-9)
    # falling edge: 1 rad later (the pulse width)
    fall = daq.keyphasor_pulses(t, _pulse(true, notch), 2.5, 'falling')
    np.testing.assert_allclose(fall[0], (notch + 1.0) / (2 * np.pi * SPEED_HZ), atol=1e-12)


def test_keyphasor_angle_with_speed_jitter_errs_by_twice_the_ripple():
    """1X speed ripple eps: phi = W t + eps (1 - cos W t); linear angle errs by <= 2 eps."""
    eps = 1e-3
    w = 2 * np.pi * SPEED_HZ
    t = np.arange(20000) / 25600.0
    true = w * t + eps * (1 - np.cos(w * t))
    pulses = daq.keyphasor_pulses(t, _pulse(true, 0.0, ramp=0.05), 2.5)
    angle, _speed = daq.keyphasor_angle(t, pulses, 0.0)
    inside = (t > pulses[0]) & (t < pulses[-1])
    err = np.abs(np.mod(angle - true + np.pi, 2 * np.pi) - np.pi)[inside]
    assert eps < err.max() <= 2 * eps * 1.01


def test_unknown_map_key_is_named(tmp_path):
    with pytest.raises(daq.DaqError, match="unknown key 'sample_rate'"):
        daq.load_daq_map(write_map(tmp_path / 'm.yaml', sample_rate=1000))
    m = yaml.safe_load(write_map(tmp_path / 'n.yaml').read_text())
    m['daq_map']['keyphasor']['treshold_v'] = 1.0
    (tmp_path / 'n.yaml').write_text(yaml.safe_dump(m))
    with pytest.raises(daq.DaqError, match="unknown key 'treshold_v'"):
        daq.load_daq_map(tmp_path / 'n.yaml')


def test_example_map_in_config_loads():
    from rotor_crack_monitor.paths import config_path
    m = daq.load_daq_map(config_path('daq_map.yaml'))
    assert m['keyphasor']['edge'] == 'falling'
    assert m['warnings'] == [] and m['probes'][0]['angles_deg'] == [45.0, 135.0]   # format 2
    # 200 mV/mil, sign -1: m per V = -25.4e-6 / 0.2
    assert m['probes'][0]['scale_m'] == pytest.approx(-25.4e-6 / 0.2)


def _nan(cols):
    cols['P2B'][100] = np.nan


def _uneven(cols):
    cols['Time'][300:] += 0.0004


def _backwards(cols):
    cols['Time'][200], cols['Time'][201] = cols['Time'][201], cols['Time'][200]


def _no_pulses(cols):
    cols['KP'][:] = 0.0


def _missed_pulse(cols):
    t = cols['Time']
    cols['KP'][(t > 0.2) & (t < 0.24)] = 0.0


@pytest.mark.parametrize('edit, map_changes, message', [
    (None, {'amb': {'fx': 'FX', 'fy': 'F_Y'}}, "channel 'F_Y' .AMB force fy. not in the export"),
    (_nan, {}, "channel 'P2B' .probe pair 2 channel 2. has a non-finite value .nan. at sample "
               '100'),
    (_uneven, {}, 'uneven time step'),
    (_backwards, {}, 'time not increasing at sample 201'),
    (_no_pulses, {}, '0 keyphasor pulses found; need at least 3'),
    (None, {'keyphasor': {'channel': 'KP', 'threshold_v': 9.0}}, '0 keyphasor pulses found'),
    (_missed_pulse, {}, 'a missed pulse'),
    (None, {'probes': []}, 'expected a list of one or more probe pairs'),
    (None, {'wrong': 1}, "unknown key 'wrong'"),
])
def test_bad_files_exit_2_naming_the_problem(tmp_path, capsys, edit, map_changes, message):
    src = _synthetic_csv(tmp_path / 'x.csv', edit=edit)
    mp = write_map(tmp_path / 'map.yaml', **map_changes)
    out = tmp_path / 'bag'
    assert cli.main(['import-daq', str(src), '--map', str(mp), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and 'Traceback' not in err
    assert re.search(message, err), err
    assert not out.exists()


def test_too_few_pulses(tmp_path, capsys):
    src = _synthetic_csv(tmp_path / 'x.csv', n=60)   # 60 ms: 2 pulses at 27 Hz
    mp = write_map(tmp_path / 'map.yaml')
    assert cli.main(['import-daq', str(src), '--map', str(mp), '--out',
                     str(tmp_path / 'b')]) == 2
    assert '2 keyphasor pulses found; need at least 3' in capsys.readouterr().err


def test_npz_and_sample_rate(tmp_path):
    src = _synthetic_csv(tmp_path / 'x.csv')
    header = src.read_text().splitlines()[0].split(',')
    data = np.loadtxt(src, delimiter=',', skiprows=1)
    np.savez(tmp_path / 'x.npz', **{h: data[:, j] for j, h in enumerate(header)})
    mp = write_map(tmp_path / 'map.yaml', time=None, sample_rate_hz=1000.0)   # None: left out
    out = tmp_path / 'bag'
    assert cli.main(['import-daq', str(tmp_path / 'x.npz'), '--map', str(mp),
                     '--out', str(out)]) == 0
    rec = read_rig_record(out)
    assert len(rec) == 600
    t = np.arange(600) / 1000.0
    np.testing.assert_allclose(rec.probes_m[:, 0], 10e-6 * np.cos(2 * np.pi * SPEED_HZ * t),
                               atol=1e-15)
    np.testing.assert_allclose(rec.probes_m[:, 1], 20e-6 * np.sin(2 * np.pi * SPEED_HZ * t),
                               atol=1e-15)
    np.testing.assert_allclose(rec.amb_force_n, np.tile([1.0, -1.0], (600, 1)))
    np.testing.assert_allclose(rec.shaft_speed_rad_s, 2 * np.pi * SPEED_HZ, rtol=1e-9)


# -- acceptance: simulate -> CSV (um, 45 deg, keyphasor) -> import-daq -> analyze ------------
@pytest.mark.slow
def test_round_trip_analyze_agrees_with_the_simulated_bag(tmp_path, capsys):
    bag = tmp_path / 'sim'
    assert cli.main(['simulate', '--crack-element', '16', '--crack-depth', '0.4',
                     '--duration', '12', '--noise-std', '1e-7', '--out', str(bag)]) == 0
    original = read_rig_record(bag)
    export_csv(original, tmp_path / 'daq.csv')
    mp = write_map(tmp_path / 'map.yaml')
    back = tmp_path / 'imported'
    assert cli.main(['import-daq', str(tmp_path / 'daq.csv'), '--map', str(mp),
                     '--out', str(back)]) == 0
    imported = read_rig_record(back)
    np.testing.assert_allclose(imported.probes_m, original.probes_m, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.cos(imported.shaft_angle_rad),
                               np.cos(original.shaft_angle_rad), atol=1e-9)
    capsys.readouterr()
    results = []
    for path in (bag, back):
        assert cli.main(['analyze', str(path), '--json']) == 0
        results.append(json.loads(capsys.readouterr().out))
    a, b = results
    assert a['located_element'] == 16 and b['located_element'] == 16
    assert a['detected'] and b['detected']
    np.testing.assert_allclose(b['statistic'], a['statistic'], rtol=0.01)
    np.testing.assert_allclose(b['scores'], a['scores'], rtol=0.01, atol=1e-3)


@pytest.mark.parametrize('line, message', [
    ('0.003,1,2', 'line 5 has 3 fields, the header 4'),
    ('0.003,1,x,3', 'line 5: non-numeric field'),
])
def test_csv_ragged_or_non_numeric_lines_are_named(tmp_path, line, message):
    src = tmp_path / 'x.csv'
    src.write_text('# exported by a DAQ\nTime,A,B,C\n0.000,1,2,3\n0.001,1,2,3\n' + line + '\n')
    with pytest.raises(daq.DaqError, match=message):
        daq.read_daq_table(src)


def test_csv_empty_field_reads_as_nan_and_is_reported(tmp_path):
    src = tmp_path / 'x.csv'
    src.write_text('Time,A\n0.000,1\n0.001,\n0.002,3\n')
    table = daq.read_daq_table(src)
    np.testing.assert_array_equal(table['Time'], [0.0, 0.001, 0.002])
    assert np.isnan(table['A'][1]) and table['A'][2] == 3.0
    with pytest.raises(daq.DaqError, match="channel 'A' .x. has a non-finite value"):
        daq._get(table, 'A', 'x', 'src')


def _round_9_digits(cols):
    cols['Time'] = np.array([float(f'{t:.9g}') for t in cols['Time']])


def test_time_rounded_to_9_digits_gives_the_true_rate(tmp_path, capsys):
    """5 s at 2560 Hz, stamps as a DAQ prints them: analyze refused 2559.999997 Hz before."""
    from rotor_crack_monitor.core.monitor.resample import at_rate

    src = _synthetic_csv(tmp_path / 'x.csv', n=12800, rate=2560.0, edit=_round_9_digits)
    stamps = np.loadtxt(src, delimiter=',', skiprows=1)[:, 0]
    assert abs((stamps.size - 1) / (stamps[-1] - stamps[0]) / 2560.0 - 1.0) > 1e-9   # ends
    out = tmp_path / 'bag'
    assert cli.main(['import-daq', str(src), '--map', str(write_map(tmp_path / 'm.yaml')),
                     '--out', str(out)]) == 0
    assert 'time stamps replaced by the even grid' in capsys.readouterr().err
    rec = read_rig_record(out)
    rate = (len(rec) - 1) / (rec.t_s[-1] - rec.t_s[0])
    assert abs(rate / 2560.0 - 1.0) < 1e-9
    np.testing.assert_allclose(rec.t_s, np.arange(12800) / 2560.0, rtol=1e-9, atol=0)
    resampled, rate_in = at_rate(rec, 1000.0)   # what analyze does first (it refused)
    assert len(resampled) == 5000 and rate_in == pytest.approx(2560.0, rel=1e-9)


def test_stamps_off_the_grid_within_the_tolerance_are_regridded():
    """Jitter of 2 % of a period is the stamps' rounding; a dropped sample is a gap."""
    rng = np.random.default_rng(1)
    k = np.arange(2000)
    jittered = 7.0 + k * 1e-3 + rng.uniform(-2e-5, 2e-5, k.size)
    t0, dt, departure = daq.even_time_base(jittered, 'x')
    assert dt == pytest.approx(1e-3, rel=1e-6) and t0 == pytest.approx(7.0, abs=2e-6)
    assert 0.01 < departure < 0.025   # from the fitted grid, not the true one
    dropped = np.delete(7.0 + k * 1e-3, 300)
    with pytest.raises(daq.DaqError, match=r'x: uneven time step 0\.00(2|19+)\d* s at sample '
                                           r'300 \(t = 7\.301 s'):
        daq.even_time_base(dropped, 'x')


def _two_exciter_rig(tmp_path):
    rig = yaml.safe_load(default_rig_path().read_text())
    rig['rig']['exciters'] = [{'name': 'amb', 'node': 12}, {'name': 'shaker', 'node': 20}]
    path = tmp_path / 'rig_two.yaml'
    path.write_text(yaml.safe_dump(rig))
    return path


def test_a_force_pair_per_exciter_with_the_rig_config(tmp_path, capsys):
    def shaker(cols):
        cols.update(SX=np.full(cols['Time'].size, 0.5), SY=np.full(cols['Time'].size, -0.25))
    src = _synthetic_csv(tmp_path / 'x.csv', edit=shaker)
    pairs = [{'fx': 'FX', 'fy': 'FY'}, {'fx': 'SX', 'fy': 'SY', 'unit': 'kN'}]
    rig = _two_exciter_rig(tmp_path)
    out = tmp_path / 'bag'
    args = ['import-daq', str(src), '--map', str(write_map(tmp_path / 'm.yaml', amb=pairs)),
            '--out', str(out)]
    assert cli.main(args) == 2   # a list of two needs the rig they belong to
    assert '--rig-config' in capsys.readouterr().err and not out.exists()
    assert cli.main(args + ['--rig-config', str(rig)]) == 0
    rec = read_rig_record(out)   # the bag's /rig/info carries the two-exciter rig
    np.testing.assert_allclose(rec.amb_force_n, np.tile([1.0, -1.0, 500.0, -250.0], (600, 1)))
    # one pair for a rig with two, and none: zeros for every exciter
    one = write_map(tmp_path / 'one.yaml')
    assert cli.main(['import-daq', str(src), '--map', str(one), '--out', str(tmp_path / 'b1'),
                     '--rig-config', str(rig)]) == 2
    assert 'force of 1 exciter(s) (daq_map.amb), the rig config has 2' in capsys.readouterr().err
    none = write_map(tmp_path / 'none.yaml', amb='none')
    assert cli.main(['import-daq', str(src), '--map', str(none), '--out', str(tmp_path / 'b0'),
                     '--rig-config', str(rig)]) == 0
    assert read_rig_record(tmp_path / 'b0').amb_force_n.shape == (600, 4)
    assert not read_rig_record(tmp_path / 'b0').amb_force_n.any()


# -- issue 23: one probe-angle convention, TDMS, UFF 58, speed instead of keyphasor, uneven ----
def _import(tmp_path, src, mp, *extra):
    out = tmp_path / f'bag_{src.stem}_{mp.stem}'
    assert cli.main(['import-daq', str(src), '--map', str(mp), '--out', str(out), *extra]) == 0
    return read_rig_record(out)


def _expected_probes(n=600, rate=1000.0):
    """Return the probes of `_synthetic_csv` [m]: x = 10 cos, y = 20 sin (um) at 27 Hz."""
    angle = 2 * np.pi * SPEED_HZ * np.arange(n) / rate
    x, y = 10e-6 * np.cos(angle), 20e-6 * np.sin(angle)
    return np.column_stack([x, y] * 3)


def test_format_1_map_is_read_in_its_convention_and_warned_about(tmp_path, capsys):
    """A map without format: 2 had its angles from +y towards +x: converted, never silent."""
    src = _synthetic_csv(tmp_path / 'x.csv')
    old = [{'channels': [f'P{i}A', f'P{i}B'], 'angles_deg': [45, -45], 'unit': 'um'}
           for i in (1, 2, 3)]
    rec = _import(tmp_path, src, write_map(tmp_path / 'old.yaml', format=None, probes=old))
    err = capsys.readouterr().err
    assert re.search(r'warning: .*probes\[0\]\.angles_deg: the map has no format: 2, so its '
                     r'angles \[45, -45\] deg are read in the former convention .* \[45, 135\] '
                     'deg', err), err
    np.testing.assert_allclose(rec.probes_m, _expected_probes(), rtol=0, atol=1e-15)
    # the same probes written in format 2: the same record, no warning
    new = _import(tmp_path, src, write_map(tmp_path / 'new.yaml'))
    assert 'warning' not in capsys.readouterr().err
    np.testing.assert_array_equal(new.probes_m, rec.probes_m)
    # format 2 with the old numbers is a different (mirrored) mounting, read as written
    mirrored = _import(tmp_path, src, write_map(tmp_path / 'f2.yaml', probes=old))
    assert np.abs(mirrored.probes_m - rec.probes_m).max() > 1e-6
    with pytest.raises(daq.DaqError, match=r'daq_map\.format: expected 2 .or 1'):
        daq.load_daq_map(write_map(tmp_path / 'f3.yaml', format=3))


def test_pairs_are_written_along_the_rig_files_probe_axes(tmp_path):
    """A rig pair at [45, 135] deg reads u = x cos(a) + y sin(a): the bag holds those readings."""
    rig = yaml.safe_load(default_rig_path().read_text())
    rig['rig']['probes'][1]['angles_deg'] = [45.0, 135.0]
    path = tmp_path / 'rig45.yaml'
    path.write_text(yaml.safe_dump(rig))
    rec = _import(tmp_path, _synthetic_csv(tmp_path / 'x.csv'), write_map(tmp_path / 'm.yaml'),
                  '--rig-config', str(path))
    want = _expected_probes()
    x, y = want[:, 2], want[:, 3]
    want[:, 2], want[:, 3] = (x + y) * SQ, (y - x) * SQ
    np.testing.assert_allclose(rec.probes_m, want, rtol=0, atol=1e-15)


def _synthetic_columns():
    """Return (channels, edit): `_synthetic_csv(edit=edit)` fills channels with its columns."""
    channels = {}
    return channels, channels.update


def test_tdms_written_by_nptdms_imports(tmp_path):
    """Import what npTDMS's TdmsWriter wrote: waveform channels, time from wf_increment."""
    from nptdms import ChannelObject
    from nptdms import TdmsWriter

    cols, keep = _synthetic_columns()
    _synthetic_csv(tmp_path / 'x.csv', edit=keep)
    rate = 1000.0
    with TdmsWriter(tmp_path / 'x.tdms') as writer:
        writer.write_segment([
            ChannelObject('Probes' if name.startswith('P') else 'Other', name, values,
                          properties={'wf_increment': 1.0 / rate, 'wf_start_offset': 2.5})
            for name, values in cols.items() if name != 'Time'])
    probes = [{'channels': [f'Probes/P{i}A', f'P{i}B'], 'angles_deg': [45, 135], 'unit': 'um'}
              for i in (1, 2, 3)]   # group/channel, or the bare name where it is unique
    mp = write_map(tmp_path / 'm.yaml', time={'waveform': True}, probes=probes)
    rec = _import(tmp_path, tmp_path / 'x.tdms', mp)
    np.testing.assert_allclose(rec.t_s, np.arange(600) / rate, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.probes_m, _expected_probes(), rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.amb_force_n, np.tile([1.0, -1.0], (600, 1)))
    np.testing.assert_allclose(rec.shaft_speed_rad_s, 2 * np.pi * SPEED_HZ, rtol=1e-9)
    table, waveform = daq.read_daq_export(tmp_path / 'x.tdms')
    assert 'Other/KP' in table and 'KP' in table and waveform['KP'][0] == 2.5


@pytest.mark.parametrize('binary', [0, 1])
def test_uff58_written_by_pyuff_imports(tmp_path, binary):
    """
    Import what pyuff's write_sets wrote: one dataset 58 (time response) per channel, by id1.

    binary 1: every set but the first as 58b (pyuff 2.5.8 reads back no file whose first set
    is a 58b: read_sets finds no set at all).
    """
    import pyuff

    cols, keep = _synthetic_columns()
    _synthetic_csv(tmp_path / 'x.csv', edit=keep)
    t = cols.pop('Time')
    sets = [pyuff.prepare_58(
        binary=binary if i else 0, id1=name, func_type=1, rsp_node=i + 1, rsp_dir=1, ref_node=0,
        ref_dir=0, ord_data_type=4, data=values, x=t, abscissa_spacing=1, abscissa_min=0.0,
        abscissa_inc=1e-3, abscissa_spec_data_type=17, ordinate_spec_data_type=8,
        orddenom_spec_data_type=0, z_axis_spec_data_type=0, rsp_ent_name='rig',
        ref_ent_name='none') for i, (name, values) in enumerate(cols.items())]
    pyuff.UFF(str(tmp_path / 'x.uff')).write_sets(sets, mode='overwrite')
    rec = _import(tmp_path, tmp_path / 'x.uff', write_map(tmp_path / 'm.yaml',
                                                          time={'waveform': True}))
    np.testing.assert_allclose(rec.t_s, np.arange(600) / 1000.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.probes_m, _expected_probes(), rtol=0, atol=1e-15)
    np.testing.assert_allclose(rec.shaft_speed_rad_s, 2 * np.pi * SPEED_HZ, rtol=1e-9)


def test_speed_channel_or_constant_speed_instead_of_the_keyphasor(tmp_path, capsys):
    """Angle = offset + cumulative trapezoid of the speed: exact for a linear ramp."""
    n, rate = 3000, 1000.0
    t = np.arange(n) / rate
    w0, alpha = 2 * np.pi * 20.0, 2 * np.pi * 4.0   # 20 Hz, +4 Hz/s [rad/s, rad/s^2]

    def ramp(cols):
        cols['RPM'] = (w0 + alpha * t) * 60 / (2 * np.pi)
    src = _synthetic_csv(tmp_path / 'x.csv', n=n, edit=ramp)
    speed = {'channel': 'RPM', 'unit': 'rpm', 'angle_offset_deg': 30.0}
    rec = _import(tmp_path, src, write_map(tmp_path / 'm.yaml', keyphasor=None, speed=speed))
    assert 'no keyphasor, so the absolute phase is that assumption' in capsys.readouterr().err
    want = math.radians(30.0) + w0 * t + 0.5 * alpha * t ** 2
    np.testing.assert_allclose(rec.shaft_angle_rad, want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rec.shaft_speed_rad_s, w0 + alpha * t, rtol=1e-11)
    const = {'constant': 27.0, 'unit': 'Hz'}
    rec = _import(tmp_path, src, write_map(tmp_path / 'c.yaml', keyphasor=None, speed=const))
    np.testing.assert_allclose(rec.shaft_angle_rad, 2 * np.pi * 27.0 * t, rtol=1e-12)
    for changes, message in [
            ({'speed': const}, 'exactly one of keyphasor .* and speed'),
            ({'keyphasor': None}, 'exactly one of keyphasor .* and speed'),
            ({'keyphasor': None, 'speed': {'constant': 27.0}}, "speed: missing key 'unit'"),
            ({'keyphasor': None, 'speed': dict(const, channel='RPM')},
             'exactly one of channel .* and constant'),
            ({'keyphasor': None, 'speed': {'constant': 27.0, 'unit': 'rps'}},
             "'rps' is not one of rad/s, Hz, rpm")]:
        with pytest.raises(daq.DaqError, match=message):
            daq.load_daq_map(write_map(tmp_path / 'bad.yaml', **changes))


SPR = 32   # samples per revolution of the synchronous record [-]


def _synchronous(revs=120, w0=2 * np.pi * 25.0, alpha=2 * np.pi * 3.0):
    """Return samples at theta_n = 2 pi n / SPR of a run-up theta = w0 t + alpha t^2 / 2."""
    theta = 2 * np.pi * np.arange(revs * SPR) / SPR
    t = (np.sqrt(w0 ** 2 + 2 * alpha * theta) - w0) / alpha   # theta(t) = theta_n, closed form
    return t, theta, w0, alpha


def _orders(theta):
    """Probe signal of orders 1..4 (and a static part) [um], a function of the angle."""
    return 15.0 + 10.0 * np.cos(theta + 0.2) + 3.0 * np.cos(2 * theta - 1.0) \
        + 1.0 * np.cos(3 * theta + 0.5) + 0.5 * np.cos(4 * theta)


def test_synchronous_record_is_regridded_against_the_closed_form(tmp_path, capsys):
    """32 samples/rev over a run-up 25 -> ~31 Hz: uneven stamps, resampled band-limited."""
    t, theta, w0, alpha = _synchronous()
    cols = {'Time': t}
    for i in (1, 2, 3):
        cols[f'P{i}A'] = _orders(theta) * SQ        # x = y = orders / 2: 45 deg reads x + y
        cols[f'P{i}B'] = np.zeros_like(t)
    cols.update(FX=np.cos(theta), FY=np.sin(theta), SPD=w0 + alpha * t)
    src = tmp_path / 'sync.csv'
    np.savetxt(src, np.column_stack(list(cols.values())), delimiter=',',
               header=','.join(cols), comments='', fmt='%.17g')
    speed = {'channel': 'SPD', 'unit': 'rad/s'}
    even = write_map(tmp_path / 'even.yaml', keyphasor=None, speed=speed)
    assert cli.main(['import-daq', str(src), '--map', str(even), '--out',
                     str(tmp_path / 'refused')]) == 2
    assert 'uneven time step' in capsys.readouterr().err
    rec = _import(tmp_path, src, write_map(tmp_path / 'm.yaml', keyphasor=None, speed=speed,
                                           time={'column': 'Time', 'grid': 'uneven'}))
    assert 'resampled onto the even grid' in capsys.readouterr().err
    rate = 1.0 / np.diff(t).min()   # the highest local rate
    np.testing.assert_allclose(np.diff(rec.t_s), 1.0 / rate, rtol=1e-9)
    true_theta = w0 * rec.t_s + 0.5 * alpha * rec.t_s ** 2
    inner = slice(SPR, len(rec) - SPR)   # a revolution from each end: the line extension
    err = np.abs(rec.probes_m[:, 0] - 0.5 * _orders(true_theta) * UM)[inner]
    assert err.max() < 1e-4 * 10 * UM   # measured 3.8e-5 of the 1X amplitude
    np.testing.assert_allclose(rec.amb_force_n[inner], np.column_stack(
        [np.cos(true_theta), np.sin(true_theta)])[inner], rtol=0, atol=1e-4)
    # speed: 7e-9 inside, 1.8e-6 at the ends; angle (its integral): 1.7e-7 rad
    np.testing.assert_allclose(rec.shaft_speed_rad_s[inner], w0 + alpha * rec.t_s[inner],
                               rtol=1e-7)
    np.testing.assert_allclose(rec.shaft_speed_rad_s, w0 + alpha * rec.t_s, rtol=1e-5)
    np.testing.assert_allclose(rec.shaft_angle_rad, true_theta, rtol=0, atol=1e-6)
    # a keyphasor instead: pulses timed on the original stamps; the angle is linear between
    # pulses, so in a run-up it errs by up to alpha T^2 / 8 (T one revolution; 3.8e-3 rad)
    # between the first and last pulse (beyond them it is extrapolated)
    cols['KP'] = _pulse(theta, math.radians(NOTCH_DEG))
    np.savetxt(src, np.column_stack(list(cols.values())), delimiter=',',
               header=','.join(cols), comments='', fmt='%.17g')
    kp = _import(tmp_path, src, write_map(tmp_path / 'kp.yaml',
                                          time={'column': 'Time', 'grid': 'uneven'}))
    np.testing.assert_array_equal(kp.probes_m, rec.probes_m)
    revolution = 2 * np.pi / w0
    between = (true_theta > math.radians(NOTCH_DEG)) & (true_theta < theta[-1] - 2 * np.pi)
    np.testing.assert_allclose(kp.shaft_angle_rad[between], true_theta[between], rtol=0,
                               atol=alpha * revolution ** 2 / 8 * 1.05)
    # a missing sample: the step doubles, refused naming it
    with pytest.raises(daq.DaqError, match=r'time step .* at sample 500 .* more than 25% apart'):
        daq.uneven_time_base(np.delete(t, 500), 'x')
    # the same record as UFF 58b (binary: ASCII keeps 6 digits of an uneven abscissa) with
    # the time from the file: the same bag
    import pyuff
    sets = [pyuff.prepare_58(
        binary=int(name != 'NOTE'), id1=name, func_type=1, rsp_node=1, rsp_dir=1, ref_node=0,
        ref_dir=0, ord_data_type=4, data=values, x=t, abscissa_spacing=0, abscissa_min=0.0,
        abscissa_inc=0.0, abscissa_spec_data_type=17, ordinate_spec_data_type=8,
        orddenom_spec_data_type=0, z_axis_spec_data_type=0, rsp_ent_name='rig',
        ref_ent_name='none')
        for name, values in dict(NOTE=np.zeros_like(t), **cols).items() if name != 'Time']
    pyuff.UFF(str(tmp_path / 'sync.uff')).write_sets(sets, mode='overwrite')
    uff = _import(tmp_path, tmp_path / 'sync.uff', write_map(
        tmp_path / 'u.yaml', keyphasor=None, speed=speed,
        time={'waveform': True, 'grid': 'uneven'}))
    np.testing.assert_array_equal(uff.t_s, rec.t_s)
    np.testing.assert_allclose(uff.probes_m, rec.probes_m, rtol=0, atol=1e-18)


# -- acceptance (issue 23): simulate -> 4583.66 Hz as TDMS and UFF 58 -> import -> analyze -----
SYNC_RATE_HZ = 14400.0 / np.pi   # 32 samples per revolution at 900 rad/s: 4583.66 Hz


def _export_rate(record, rate_hz, up=64):
    """
    Return `record`'s channels at rate_hz, band-limited, with scipy (not the code under test).

    resample_poly up by an integer factor (band-limited: its FIR keeps the 1 kHz record's
    content and removes the images), then a cubic spline onto the new stamps (at 64 kHz a
    500 Hz tone's spline error is ~1e-8 of it); the unwrapped angle interpolated linearly
    (exact at the record's constant speed).
    """
    from scipy import interpolate
    from scipy import signal

    rate_in = (len(record) - 1) / (record.t_s[-1] - record.t_s[0])
    fine_t = record.t_s[0] + np.arange(len(record) * up) / (rate_in * up)
    t = record.t_s[0] + np.arange(int((record.t_s[-1] - record.t_s[0]) * rate_hz) + 1) / rate_hz
    both = np.hstack([record.probes_m, record.amb_force_n])
    fine = signal.resample_poly(both, up, 1, axis=0, padtype='line')
    values = interpolate.CubicSpline(fine_t, fine, axis=0)(t)
    angle = np.interp(t, record.t_s, record.shaft_angle_rad)
    speed = np.interp(t, record.t_s, record.shaft_speed_rad_s)
    n = record.probes_m.shape[1]
    return RigRecord(t, values[:, :n], values[:, n:], angle, speed)


def _write_tdms(path, cols, rate_hz):
    from nptdms import ChannelObject
    from nptdms import TdmsWriter

    with TdmsWriter(path) as writer:
        writer.write_segment([ChannelObject('DAQ', name, values, properties={
            'wf_increment': 1.0 / rate_hz, 'wf_start_offset': 0.0})
            for name, values in cols.items() if name != 'Time'])


def _write_uff(path, cols, rate_hz):
    import pyuff

    t = cols['Time']
    pyuff.UFF(str(path)).write_sets([pyuff.prepare_58(
        binary=0, id1=name, func_type=1, rsp_node=i + 1, rsp_dir=1, ref_node=0, ref_dir=0,
        ord_data_type=4, data=values, x=t, abscissa_spacing=1, abscissa_min=0.0,
        abscissa_inc=1.0 / rate_hz, abscissa_spec_data_type=17, ordinate_spec_data_type=8,
        orddenom_spec_data_type=0, z_axis_spec_data_type=0, rsp_ent_name='rig',
        ref_ent_name='none') for i, (name, values) in enumerate(cols.items()) if name != 'Time'],
        mode='overwrite')


@pytest.mark.slow
def test_round_trip_at_4583_hz_as_tdms_and_uff58(tmp_path, capsys):
    """
    Simulate, export at 4583.66 Hz (no fraction to 1 kHz) as TDMS and UFF 58, import, analyze.

    TDMS with a keyphasor, UFF 58 with a speed channel in rpm (its angle offset the
    simulated angle at t = 0), both with the file's own time base. Same located element,
    every statistic and score within 1 % of the simulated bag's. 12.01 s: the export at
    another rate ends up to one of its periods before the simulated record's last sample, and
    its 1 kHz resampling must still reach the last window's end, 11.999 s.
    """
    from rotor_crack_monitor import api

    bag = tmp_path / 'sim'
    assert cli.main(['simulate', '--crack-element', '16', '--crack-depth', '0.4',
                     '--duration', '12.01', '--noise-std', '1e-7', '--out', str(bag)]) == 0
    original = read_rig_record(bag)
    fast = _export_rate(original, SYNC_RATE_HZ)
    cols = export_columns(fast)
    cols['RPM'] = fast.shaft_speed_rad_s * 60.0 / (2 * np.pi)
    _write_tdms(tmp_path / 'run.tdms', cols, SYNC_RATE_HZ)
    _write_uff(tmp_path / 'run.uff', cols, SYNC_RATE_HZ)
    speed = {'channel': 'RPM', 'unit': 'rpm',
             'angle_offset_deg': math.degrees(float(original.shaft_angle_rad[0]))}
    maps = {'run.tdms': write_map(tmp_path / 'tdms.yaml', time={'waveform': True}),
            'run.uff': write_map(tmp_path / 'uff.yaml', time={'waveform': True},
                                 keyphasor=None, speed=speed)}
    ref = api.analyze(bag).to_dict()
    assert ref['located_element'] == 16 and ref['detected']
    for name, mp in maps.items():
        imported = _import(tmp_path, tmp_path / name, mp)
        rate = (len(imported) - 1) / imported.t_s[-1]
        assert rate == pytest.approx(SYNC_RATE_HZ, rel=2e-6)   # UFF: 6 digits of abscissa_inc
        res = api.analyze(tmp_path / f'bag_{pathlib.Path(name).stem}_{mp.stem}').to_dict()
        assert res['record_rate_hz'] == pytest.approx(SYNC_RATE_HZ, rel=2e-6)
        assert res['located_element'] == 16 and res['detected'], name
        assert res['n_windows'] == ref['n_windows']
        diff = np.abs(np.asarray(res['statistic']) / np.asarray(ref['statistic']) - 1.0)
        scores = np.abs(np.asarray(res['scores']) - np.asarray(ref['scores']))
        print(f'{name}: statistic within {diff.max():.3g}, scores within {scores.max():.3g}')
        np.testing.assert_allclose(res['statistic'], ref['statistic'], rtol=0.01)
        np.testing.assert_allclose(res['scores'], ref['scores'], rtol=0.01, atol=1e-3)
