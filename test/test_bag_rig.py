# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bags describe themselves: ``analyze`` and ``report`` use the rig configuration of /rig/info.

A bag simulated with a softer first bearing is analysed with its own model (the same result as
``--rig-config`` of that rig, not the packaged rig's); ``--rig-config`` overrides it with a
warning naming the differing field; an invalid rig in /rig/info is an error naming the key.
Also: ``report`` on a bag whose /rig/info has ``"crack": null``, and the window-grid error of
``analyze`` (windows start on multiples of hop_s after settle_s).
"""

import json

import numpy as np
import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import default_rig_path
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig.simulator import load_simulation
from rotor_crack_monitor.core.rig.simulator import RigSimulator
from rotor_crack_monitor.core.rig.simulator import run_info
from rotor_crack_monitor.io import bag as bagio

SOFT_N_PER_M = 1.7e6   # bearing 1 at half the paper's 3.4e6 N/m


def _synthetic(duration_s):
    n = int(round(duration_s * 1000))
    t = np.arange(n) * 1e-3
    angle = 2 * np.pi * 27.0 * t
    probes = np.column_stack([1e-5 * np.cos(angle + j) for j in range(6)])
    return RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                     shaft_angle_rad=angle, shaft_speed_rad_s=np.full(n, 2 * np.pi * 27.0))


def _monitor_yaml(path, candidates=(8, 16, 24), **indicators):
    """Write the packaged monitor.yaml with fewer candidates (a faster bank); return path."""
    data = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    data['monitor']['candidates'] = list(candidates)
    data['monitor']['indicators'].update(indicators)
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope='module')
def soft(tmp_path_factory):
    """Simulate 3 s (one window) of a rig with a softer bearing 1; return (bag, rig YAML)."""
    root = tmp_path_factory.mktemp('soft')
    _monitor_yaml(root / 'monitor.yaml')
    data = yaml.safe_load(default_rig_path().read_text())
    data['rig']['bearings'][0]['stiffness_n_per_m'] = SOFT_N_PER_M
    rig_yaml = root / 'soft_rig.yaml'
    rig_yaml.write_text(yaml.safe_dump(data))
    sim_cfg = load_simulation()
    sim = RigSimulator(load_rig(rig_yaml), sim_cfg.crack, sim_cfg.amb, sim_cfg.settings)
    bag = root / 'soft_bag'
    bagio.write_rig_record(bag, sim.advance(3000), 100, info=run_info(sim))
    return bag, rig_yaml


def _analyze(capsys, bag, *args):
    code = cli.main(['analyze', str(bag), *map(str, args), '--json', '--config',
                     str(bag.parent / 'monitor.yaml')])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out), out.err


def test_analyze_uses_the_bags_rig(soft, capsys):
    """Default: the bag's own rig; --rig-config of the packaged rig differs, with a warning."""
    bag, rig_yaml = soft
    own, err = _analyze(capsys, bag)
    assert [w[:12] for w in own['warnings']] == ['no baseline:']   # no rig warning
    assert '--rig-config' not in err
    explicit, err = _analyze(capsys, bag, '--rig-config', rig_yaml)
    assert explicit == own and '--rig-config' not in err   # same rig: no rig warning
    packaged, err = _analyze(capsys, bag, '--rig-config', default_rig_path())
    assert not np.allclose(packaged['statistic'], own['statistic'], rtol=1e-6, atol=0.0)
    rig_warnings = [w for w in packaged['warnings'] if '--rig-config' in w]
    assert len(rig_warnings) == 1
    assert 'bearings[0].stiffness_n_per_m' in rig_warnings[0]
    assert 'bearings[1]' not in rig_warnings[0]                # only the differing field
    assert 'warning: ' in err and 'bearings[0].stiffness_n_per_m' in err


@pytest.mark.slow
def test_report_uses_the_bags_rig(soft, tmp_path, capsys):
    """report: the same rule as analyze (its analysis.json is analyze --json of the bag)."""
    bag, _rig_yaml = soft
    own, _err = _analyze(capsys, bag)
    small = ['--config', str(bag.parent / 'monitor.yaml')]
    assert cli.main(['report', str(bag), '--out', str(tmp_path / 'own'), *small]) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / 'own' / 'analysis.json').read_text()) == own
    assert cli.main(['report', str(bag), '--out', str(tmp_path / 'packaged'), *small,
                     '--rig-config', str(default_rig_path())]) == 0
    assert 'bearings[0].stiffness_n_per_m' in capsys.readouterr().err
    res = json.loads((tmp_path / 'packaged' / 'analysis.json').read_text())
    assert any('bearings[0].stiffness_n_per_m' in w for w in res['warnings'])


def test_invalid_rig_in_bag_is_an_error(tmp_path, capsys):
    """A /rig/info rig that YAML loading would reject: exit 2 naming /rig/info and the key."""
    data = yaml.safe_load(default_rig_path().read_text())['rig']
    data['bearings'][1]['stiffness_n_per_m'] = -1.0
    bag = tmp_path / 'bad_rig'
    bagio.write_rig_record(bag, _synthetic(3.0), 100, info={'rig': data})
    assert cli.main(['analyze', str(bag)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and '/rig/info' in err
    assert 'bearings[1].stiffness_n_per_m' in err and 'out of range' in err


@pytest.mark.slow
def test_report_on_bag_with_null_crack(tmp_path, capsys):
    """/rig/info with "crack": null (no crack information): the report is written."""
    bag = tmp_path / 'null_crack'
    bagio.write_rig_record(bag, _synthetic(3.0), 100, info={'source': 'test', 'crack': None})
    assert cli.main(['report', str(bag), '--out', str(tmp_path / 'out'), '--config',
                     str(_monitor_yaml(tmp_path / 'monitor.yaml'))]) == 0
    assert (tmp_path / 'out' / 'report.html').stat().st_size > 0


def test_window_grid_error_names_first_window(tmp_path, capsys):
    """window_s = hop_s = 30 s on a 32 s record: the first window starts at 30 s, ends at 60 s."""
    monitor_yaml = _monitor_yaml(tmp_path / 'monitor.yaml', [16], window_s=30.0, hop_s=30.0)
    bag = tmp_path / 'short'
    bagio.write_rig_record(bag, _synthetic(32.0), 1000)
    assert cli.main(['analyze', str(bag), '--config', str(monitor_yaml)]) == 2
    err = capsys.readouterr().err
    assert 'shorter than settle_s + window_s' not in err
    for word in ('hop_s = 30 s', 'settle_s = 1 s', 'first window starts at t = 30 s',
                 'up to t = 59.999 s', 't = 0..31.999 s'):
        assert word in err, (word, err)
