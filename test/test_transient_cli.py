# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`calibrate` on healthy coast-down bags and `analyze --baseline` on a cracked one (the rig).

Short 30 -> 24 Hz coast-downs of the simulated rig with white probe noise, six candidates and
a coarse threshold Monte Carlo so that the test stays short; the physics is the benchmark's
(`bench coastdown`, docs/transients.md). A 0.4 crack at element 16 must raise ERROR and be
located within one element; another healthy coast-down must not; one pass, or a monitor
without a speed range, is refused naming the remedy (exit 2).
"""

import json
import re

import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import packaged_config_path

PROFILE = 'ramp:30:24:12'


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('transient')
    cfg = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    mon = cfg['monitor']
    mon['candidates'] = [4, 10, 14, 18, 24, 28]
    mon['schedule']['speed_range_hz'] = [22.0, 31.0]
    mon['indicators'].update(window_revolutions=16.0, hop_revolutions=8.0)
    mon['change']['monte_carlo_draws'] = 2000
    mon['transient']['threshold_speeds'] = 3
    paths = {'monitor': root / 'monitor.yaml'}
    paths['monitor'].write_text(yaml.safe_dump(cfg))
    no_schedule = json.loads(json.dumps(cfg))
    no_schedule['monitor']['schedule']['speed_range_hz'] = []
    paths['fixed'] = root / 'fixed.yaml'
    paths['fixed'].write_text(yaml.safe_dump(no_schedule))
    for name, seed, depth in (('h1', 1, 0.0), ('h2', 2, 0.0), ('h3', 3, 0.0),
                              ('crack', 4, 0.4)):
        paths[name] = root / name
        assert cli.main(['simulate', '--duration', '13', '--speed-profile', PROFILE,
                         '--noise-std', '1e-7', '--seed', str(seed), '--crack-element', '16',
                         '--crack-depth', str(depth), '--out', str(paths[name])]) == 0
    paths['baseline'] = root / 'coast.json'
    assert cli.main(['calibrate', str(paths['h1']), str(paths['h2']), '--config',
                     str(paths['monitor']), '--out', str(paths['baseline'])]) == 0
    return paths


def test_calibrate_writes_a_transient_baseline(bags):
    data = json.loads(bags['baseline'].read_text())
    assert data['format'] == 'rotor_crack_monitor transient baseline'
    assert len(data['passes']) == 2
    speeds = [s for p in data['passes'] for s in p['speeds_hz']]
    assert 23.5 < min(speeds) and max(speeds) < 30.0


def test_analyze_a_coast_down_against_it(bags, capsys):
    capsys.readouterr()
    args = ['--config', str(bags['monitor']), '--baseline', str(bags['baseline']), '--json']
    assert cli.main(['analyze', str(bags['h3'])] + args) == 0
    healthy = json.loads(capsys.readouterr().out)
    assert cli.main(['analyze', str(bags['crack'])] + args) == 0
    cracked = json.loads(capsys.readouterr().out)
    assert healthy['baseline']['kind'] == 'transient'
    assert healthy['error_windows'] == 0 and healthy['detected'] is False
    assert healthy['located_element'] is None
    assert cracked['error_windows'] > 0 and cracked['detected'] is True
    assert abs(cracked['located_element'] - 16) <= 1
    assert not any('design speed' in w for w in cracked['warnings'])


def test_refusals(bags, tmp_path, capsys):
    assert cli.main(['calibrate', str(bags['h1']), '--config', str(bags['monitor']),
                     '--out', str(tmp_path / 'one.json')]) == 2
    assert 'at least 2' in capsys.readouterr().err
    assert cli.main(['calibrate', str(bags['h1']), str(bags['h2']), '--config',
                     str(bags['fixed']), '--out', str(tmp_path / 'fixed.json')]) == 2
    assert 'schedule.speed_range_hz' in capsys.readouterr().err
    assert not (tmp_path / 'one.json').exists() and not (tmp_path / 'fixed.json').exists()


def test_analyze_names_the_revolutions_a_short_record_lacks(bags):
    """Order-domain windows: the refusal counts shaft revolutions, not the seconds grid."""
    from rotor_crack_monitor.core.monitor.offline import analyze_record
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.rig.simulator import CrackSpec
    from rotor_crack_monitor.core.rig.simulator import simulate

    monitor = load_monitor(bags['monitor'])
    record = simulate(load_rig(), CrackSpec(16, 0.0), 1.3, speed_hz=27.0)
    with pytest.raises(ValueError, match='hop_revolutions') as err:
        analyze_record(record, monitor, load_rig())
    # after settle_s = 1 s, 0.3 s - one sample period at 27 Hz: 8.07 revolutions
    turned = float(re.search(r'turns ([0-9.]+) rev', str(err.value)).group(1))
    assert turned == pytest.approx(0.299 * 27.0, rel=2e-3)
