# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A bag of a known rig is judged with that rig's monitor settings (docs/commands.md).

`config/compressor.yaml` names ``monitor_config: compressor_monitor.yaml``; `simulate` copies
it into the bag's ``/rig/info``, and `analyze`, `report` and `calibrate` without ``--config``
use it; a bag of the paper's rig (whose file names none) keeps config/monitor.yaml. The
judging itself is replaced by a probe that records the settings it is handed (a compressor
bag long enough to judge takes minutes to simulate); the short bags are real `simulate` runs.
"""

import json

import numpy as np
import pytest
import yaml

from rotor_crack_monitor import api
from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.model.config import rig_monitor_config
from rotor_crack_monitor.core.monitor import learn
from rotor_crack_monitor.core.monitor import offline
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio


class Judged(Exception):
    """Raised by the probe in place of judging: carries the monitor settings it was given."""

    def __init__(self, monitor):
        super().__init__('judged')
        self.monitor = monitor


@pytest.fixture()
def probe(monkeypatch):
    """Replace the judging and the learning by a probe raising `Judged(monitor)`."""
    def judge(record, monitor, *args, **kwargs):
        raise Judged(monitor)
    monkeypatch.setattr(offline, 'analyze_record', judge)
    monkeypatch.setattr(learn, 'learn_from_records', judge)


def _simulate(out, *args):
    assert cli.main(['simulate', '--duration', '0.02', '--out', str(out), *map(str, args)]) == 0
    return out


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Short simulated bags: the compressor (its simulation file) and the paper's rig."""
    root = tmp_path_factory.mktemp('known_rigs')
    compressor = _simulate(root / 'compressor', '--rig-config',
                           packaged_config_path('compressor.yaml'), '--config',
                           packaged_config_path('compressor_simulation.yaml'))
    return {'compressor': compressor, 'paper': _simulate(root / 'paper')}


def _synthetic_bag(path, info, seconds=0.1):
    n = int(round(seconds * 1000))
    t = np.arange(n) * 1e-3
    angle = 2 * np.pi * 27.0 * t
    record = RigRecord(t_s=t, probes_m=np.column_stack([1e-5 * np.cos(angle + j)
                                                        for j in range(6)]),
                       amb_force_n=np.zeros((n, 2)), shaft_angle_rad=angle,
                       shaft_speed_rad_s=np.full(n, 2 * np.pi * 27.0))
    bagio.write_rig_record(path, record, 50, info=info)
    return path


def test_the_rig_files_name_their_monitor_settings():
    assert rig_monitor_config(packaged_config_path('compressor.yaml')) == \
        'compressor_monitor.yaml'
    assert rig_monitor_config() is None                      # the paper's rig.yaml: none
    compressor = load_monitor(packaged_config_path('compressor_monitor.yaml'))
    assert compressor != load_monitor()   # else the tests below could not tell them apart
    assert compressor.observer.sample_rate_hz == 2500.0


def test_simulate_carries_the_name_in_rig_info(bags):
    assert bagio.read_rig_info(bags['compressor'])['monitor_config'] == \
        'compressor_monitor.yaml'
    assert 'monitor_config' not in bagio.read_rig_info(bags['paper'])
    assert api.rig_monitor_path(bags['compressor']) == \
        packaged_config_path('compressor_monitor.yaml')
    assert api.rig_monitor_path(bags['paper']) is None


@pytest.mark.parametrize('command', ['analyze', 'report', 'calibrate'])
def test_a_compressor_bag_gets_the_compressor_monitor_settings(bags, probe, tmp_path, command):
    bag = str(bags['compressor'])
    call = {'analyze': lambda **kw: api.analyze(bag, **kw),
            'report': lambda **kw: api.report(bag, tmp_path / 'report', **kw),
            'calibrate': lambda **kw: api.calibrate([bag], **kw)}[command]
    with pytest.raises(Judged) as judged:
        call()
    assert judged.value.monitor == load_monitor(packaged_config_path('compressor_monitor.yaml'))
    with pytest.raises(Judged) as judged:   # --config still wins
        call(config=packaged_config_path('monitor.yaml'))
    assert judged.value.monitor == load_monitor()


@pytest.mark.parametrize('command', ['analyze', 'calibrate'])
def test_a_paper_rig_bag_keeps_monitor_yaml(bags, probe, command):
    bag = str(bags['paper'])
    with pytest.raises(Judged) as judged:
        api.analyze(bag) if command == 'analyze' else api.calibrate([bag])
    assert judged.value.monitor == load_monitor()


def test_a_rig_config_naming_settings_decides(bags, probe, tmp_path):
    """--rig-config of a file naming monitor settings: those, for a bag that names none."""
    data = yaml.safe_load(packaged_config_path('rig.yaml').read_text())
    data['monitor_config'] = 'compressor_monitor.yaml'
    rig_yaml = tmp_path / 'rig.yaml'
    rig_yaml.write_text(yaml.safe_dump(data))
    assert load_rig(rig_yaml) == load_rig()     # the key is not part of the rig model
    with pytest.raises(Judged) as judged:
        api.analyze(str(bags['paper']), rig_config=rig_yaml)
    assert judged.value.monitor.observer.sample_rate_hz == 2500.0


def test_a_variant_of_the_compressor_keeps_its_settings(tmp_path):
    variant = tmp_path / 'variant.yaml'
    variant.write_text('extends: compressor.yaml\nrig:\n  speed_hz: 140.0\n')
    assert rig_monitor_config(variant) == 'compressor_monitor.yaml'


def test_an_unknown_name_is_an_error_saying_to_give_config(tmp_path, capsys):
    bag = _synthetic_bag(tmp_path / 'bag', {'monitor_config': 'nope_monitor.yaml'})
    assert cli.main(['analyze', str(bag)]) == 2
    err = capsys.readouterr().err
    assert '/rig/info monitor_config' in err and 'nope_monitor.yaml' in err
    assert '--config' in err
    bad = _synthetic_bag(tmp_path / 'bad', {'monitor_config': '../setup.py'})
    with pytest.raises(ConfigError, match='file name of a packaged monitor config'):
        api.rig_monitor_path(bad)
    rig_yaml = tmp_path / 'rig.yaml'
    rig_yaml.write_text(json.dumps({'monitor_config': 'nope.yaml', **yaml.safe_load(
        packaged_config_path('rig.yaml').read_text())}))
    with pytest.raises(ConfigError, match=r'rig\.yaml: monitor_config.*nope\.yaml'):
        rig_monitor_config(rig_yaml)


def test_an_old_bag_of_a_known_rig_keeps_monitor_yaml_and_names_the_file(
        bags, tmp_path, capsys):
    """/rig/info from before monitor_config: config/monitor.yaml as before, and a warning."""
    info = bagio.read_rig_info(bags['compressor'])
    del info['monitor_config']
    old = tmp_path / 'old'
    bagio.write_rig_record(old, bagio.read_rig_record(bags['compressor']), 50, info)
    said = []
    assert api.rig_monitor_path(old, warnings=said) is None
    monitor = packaged_config_path('compressor_monitor.yaml')
    assert said == [f'the rig is that of {packaged_config_path("compressor.yaml")}, whose '
                    'monitor settings are compressor_monitor.yaml, but its run metadata and '
                    'rig file do not name them (recorded or written before monitor_config '
                    f'existed): judging with monitor.yaml; give --config {monitor}']
    # the same through analyze: config/monitor.yaml cannot observe the compressor's 4X at
    # 1 kHz (exit 2, as before), and the error now says which file to give
    assert cli.main(['analyze', str(old)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: observer.sample_rate_hz: 1000 Hz puts 4X') and \
        err.rstrip().endswith(f'; {said[0]}'), err
    # a paper-rig bag without the key: no warning (monitor.yaml is its own)
    said = []
    assert api.rig_monitor_path(bags['paper'], warnings=said) is None and said == []
