# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""`rotor-crack-monitor simulate` end to end: bag contents read back with two readers."""

import json

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.rig import simulator as rig
from rotor_crack_monitor.io import bag


def _expected(depth, element=16, noise=0.0, seed=0, speed=None, duration=0.6):
    sim_cfg = rig.load_simulation()
    settings = rig.SimulationSettings(
        **{**sim_cfg.settings.__dict__, 'noise_std_m': noise, 'seed': seed})
    return rig.simulate(load_rig(), rig.CrackSpec(element, depth, sim_cfg.crack.phase_rad,
                                                  sim_cfg.crack.route),
                        duration, sim_cfg.amb, settings, speed)


def _read_with_mcap_ros2(path):
    """Concatenate the three rig streams with mcap_ros2 (independent of rosbags)."""
    (mcap_file,) = list(path.glob('*.mcap'))
    blocks = {'/rig/probes': [], '/rig/amb_force': [], '/rig/shaft': []}
    info = None
    with open(mcap_file, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages():
            if channel.topic == '/rig/info':
                info = json.loads(msg.data)
                continue
            dims = msg.layout.dim
            blocks[channel.topic].append(np.asarray(msg.data, dtype=float).reshape(
                dims[0].size, dims[1].size))
    return {k: np.concatenate(v) for k, v in blocks.items()}, info


def test_simulate_writes_a_bag_both_readers_agree(tmp_path, capsys):
    out = tmp_path / 'bag'
    rc = cli.main(['simulate', '--crack-element', '12', '--crack-depth', '0.3',
                   '--duration', '0.6', '--noise-std', '1e-6', '--seed', '5',
                   '--speed', '25', '--block-size', '37', '--out', str(out)])
    assert rc == 0
    assert 'wrote' in capsys.readouterr().out
    expected = _expected(0.3, 12, 1e-6, 5, 25.0)
    rec = bag.read_rig_record(out)
    for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
        np.testing.assert_array_equal(getattr(rec, name), getattr(expected, name))
    streams, info = _read_with_mcap_ros2(out)
    np.testing.assert_array_equal(streams['/rig/probes'][:, 0], expected.t_s)
    np.testing.assert_array_equal(streams['/rig/probes'][:, 1:], expected.probes_m)
    np.testing.assert_array_equal(streams['/rig/amb_force'][:, 1:], expected.amb_force_n)
    np.testing.assert_array_equal(streams['/rig/shaft'][:, 1], expected.shaft_angle_rad)
    np.testing.assert_array_equal(streams['/rig/shaft'][:, 2], expected.shaft_speed_rad_s)
    assert info['crack']['element'] == 12 and info['crack']['depth'] == 0.3
    assert info['settings']['seed'] == 5 and info['speed_hz'] == 25.0
    assert bag.read_rig_info(out) == info


def test_healthy_rotor_has_no_crack_harmonics(tmp_path):
    out = tmp_path / 'healthy'
    assert cli.main(['simulate', '--crack-depth', '0', '--duration', '1', '--speed', '25',
                     '--out', str(out)]) == 0
    rec = bag.read_rig_record(out)
    cracked = _expected(0.4, speed=25.0, duration=1.0)
    np.testing.assert_array_equal(rec.t_s, cracked.t_s)

    def amp(y, k):
        e = np.exp(-1j * k * 2 * np.pi * 25.0 * rec.t_s)
        return np.abs(e @ y) * 2 / len(y)
    two_x_healthy = amp(rec.probes_m, 2)
    two_x_cracked = amp(cracked.probes_m, 2)
    assert np.all(two_x_healthy < 1e-3 * two_x_cracked.max())
    assert np.all(two_x_cracked[2:4] > 1e-7)


@pytest.mark.parametrize('args, message', [
    (['--crack-depth', '0.7'], 'crack-depth'),
    (['--crack-element', '40'], 'not on the shaft'),
    (['--noise-std', '-1'], 'noise-std'),
    (['--duration', '0'], 'duration'),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / 'bag'
    argv = ['simulate', '--duration', '0.1', '--out', str(out)] + args
    assert cli.main(argv) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_record_is_written_part_by_part_in_whole_blocks(tmp_path, monkeypatch):
    """2.5 s in blocks of 37: parts of 27 blocks (999 samples), the same bag as at once."""
    parts = []
    write = bag.write_rig_records

    def spy(path, records, block_size, info=None):
        return write(path, (parts.append(len(r)) or r for r in records), block_size, info)
    monkeypatch.setattr(bag, 'write_rig_records', spy)
    out = tmp_path / 'bag'
    assert cli.main(['simulate', '--crack-depth', '0.4', '--duration', '2.5', '--noise-std',
                     '1e-6', '--seed', '3', '--block-size', '37', '--out', str(out)]) == 0
    assert parts == [999, 999, 502]
    expected = _expected(0.4, noise=1e-6, seed=3, duration=2.5)
    rec = bag.read_rig_record(out)
    np.testing.assert_array_equal(rec.t_s, expected.t_s)
    np.testing.assert_array_equal(rec.probes_m, expected.probes_m)
    sizes = [len(b) for _t, _l, b, _c in bag.read_blocks(out, ['/rig/probes'])]
    assert sizes == [37] * 67 + [2500 - 37 * 67]


def test_a_bag_larger_than_the_free_space_is_refused_before_simulating(tmp_path, capsys,
                                                                       monkeypatch):
    import shutil

    free = 10_000_000   # 10 MB: 96 s of the paper rig (13 columns at 1 kHz, 8 B each)
    monkeypatch.setattr(shutil, 'disk_usage', lambda path: shutil._ntuple_diskusage(
        2 * free, free, free))
    monkeypatch.setattr(rig, 'RigSimulator', lambda *a, **k: pytest.fail('simulated'))
    out = tmp_path / 'bag'
    assert cli.main(['simulate', '--duration', '100', '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (f'error: --duration 100 s: the bag would take 0.0104 GB (1e+05 samples at '
                   f'1000 Hz x 13 columns x 8 B), more than the 0.01 GB free on {tmp_path}\n')
    assert not out.exists()


def test_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / 'bag'
    out.mkdir()
    (out / 'keep').write_text('x')
    assert cli.main(['simulate', '--duration', '0.1', '--out', str(out)]) == 2
    assert 'already exists' in capsys.readouterr().err
    assert (out / 'keep').read_text() == 'x'


def test_failed_write_deletes_the_partial_bag(tmp_path, capsys, monkeypatch):
    out = tmp_path / 'bag'

    def broken(path, records, block_size, info=None):
        path.mkdir()
        (path / 'half.mcap').write_bytes(b'\x89MCAP')
        raise OSError('disk full')
    monkeypatch.setattr(bag, 'write_rig_records', broken)
    with pytest.raises(OSError, match='disk full'):
        cli.main(['simulate', '--duration', '0.05', '--out', str(out)])
    assert 'partial bag was deleted' in capsys.readouterr().err
    assert not out.exists()


def test_config_file_with_rig_and_simulation_sections(tmp_path):
    cfg = tmp_path / 'run.yaml'
    rig_text = (rig.default_simulation_path().parent / 'rig.yaml').read_text()
    cfg.write_text(rig_text.replace('speed_hz: 27.0', 'speed_hz: 21.0') + '\nsimulation:\n'
                   '  crack: {element: 20, depth: 0.25}\n  amb: {waveform: "off"}\n')
    out = tmp_path / 'bag'
    assert cli.main(['simulate', '--duration', '0.2', '--config', str(cfg),
                     '--out', str(out)]) == 0
    info = bag.read_rig_info(out)
    assert info['speed_hz'] == 21.0 and info['crack']['element'] == 20
    assert info['amb']['waveform'] == 'off'
    rec = bag.read_rig_record(out)
    assert np.all(rec.amb_force_n == 0.0)
    assert rec.shaft_speed_rad_s[0] == pytest.approx(2 * np.pi * 21.0)


def test_nuisances_preset_and_seed_reach_the_bag(tmp_path):
    from rotor_crack_monitor.core.rig import nuisances

    out = tmp_path / 'bag'
    assert cli.main(['simulate', '--duration', '0.3', '--nuisances', 'typical',
                     '--nuisance-seed', '3', '--out', str(out)]) == 0
    cfg = rig.load_simulation()
    typical = nuisances.NuisanceSettings(**{**nuisances.preset('typical').__dict__, 'seed': 3})
    expected = rig.simulate(load_rig(), cfg.crack, 0.3, cfg.amb, cfg.settings, None, typical)
    rec = bag.read_rig_record(out)
    np.testing.assert_array_equal(rec.probes_m, expected.probes_m)
    info = bag.read_rig_info(out)
    assert info['nuisances']['seed'] == 3
    assert info['nuisances']['runout']['peak_to_peak_m'] == [3e-6, 1.5e-6, 0.5e-6, 0.3e-6]
    truth = nuisances.ProbeNuisances(typical, 1000.0)
    np.testing.assert_array_equal(info['nuisance_truth']['sensitivity'], truth.sensitivity)
    np.testing.assert_array_equal(info['nuisance_truth']['runout'][1]['real_m'],
                                  truth.runout_m[:, 1].real)
    # the default config has no nuisances: an empty truth
    plain = tmp_path / 'plain'
    assert cli.main(['simulate', '--duration', '0.1', '--out', str(plain)]) == 0
    assert bag.read_rig_info(plain)['nuisance_truth'] == {}


def test_bad_nuisance_options_exit_2(tmp_path, capsys):
    out = tmp_path / 'bag'
    assert cli.main(['simulate', '--duration', '0.1', '--nuisances', 'awful',
                     '--out', str(out)]) == 2
    assert "invalid choice: 'awful'" in capsys.readouterr().err
    assert cli.main(['simulate', '--duration', '0.1', '--nuisance-seed', '-2',
                     '--out', str(out)]) == 2
    assert '--nuisance-seed' in capsys.readouterr().err
    assert not out.exists()
