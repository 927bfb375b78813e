# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bad parameters and config files: a clear error naming the key, exit code 2, no traceback.

Every node executable is started as its own process with a bad params file (or a params file
pointing at a bad config YAML), exactly as `ros2 run ... --params-file`; `analyze` is run
through the CLI entry point with the same bad config files.
"""

import copy
import pathlib

from graph_helpers import NodeProcess
import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.paths import config_path

pytestmark = pytest.mark.ros


def _config(tmp_path, name, edit):
    """Write a copy of the packaged config `name` changed by `edit(data)`; return its path."""
    data = yaml.safe_load(config_path(name).read_text())
    data = copy.deepcopy(data)
    edit(data)
    path = tmp_path / f'bad_{name}'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _set(path, value):
    def edit(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return edit


MONITOR_CASES = {
    # name: (edit of monitor.yaml, words the error must contain)
    'unknown_key': (_set(('monitor', 'observer', 'n_mdoes'), 6), ['n_mdoes']),
    'wrong_type': (_set(('monitor', 'indicators', 'window_s'), 'two'), ['window_s', 'number']),
    'impossible': (_set(('monitor', 'auxiliary', 'mass_kg'), -1.0), ['mass_kg', 'range']),
    'unobservable': (lambda d: d['monitor']['auxiliary'].update(
        coupling_x_n_per_m=0.0, coupling_y_n_per_m=0.0), ['observab']),
}

RIG_CASES = {
    'negative_stiffness': (lambda d: d['rig']['bearings'][0].update(stiffness_n_per_m=-3.4e6),
                           ['bearings[0].stiffness_n_per_m']),
    'node_off_shaft': (_set(('rig', 'disks', 0, 'node'), 40), ['disks[0].node', '40']),
}


def _expect_clean_failure(proc, words):
    code = proc.wait(60.0)
    log = proc.log()
    proc.stop()
    assert code == 2, log
    assert 'Traceback' not in log, log
    for word in words:
        assert word in log, (word, log)


@pytest.mark.parametrize('case', sorted(MONITOR_CASES))
def test_observer_rejects_bad_monitor_config(tmp_path, case):
    """Observer with a bad monitor.yaml: exit 2 naming the key (or the unobservable design)."""
    edit, words = MONITOR_CASES[case]
    path = _config(tmp_path, 'monitor.yaml', edit)
    _expect_clean_failure(NodeProcess('observer', {'monitor_config': path}, tmp_path), words)


@pytest.mark.parametrize('case', sorted(RIG_CASES))
def test_rig_rejects_bad_rig_config(tmp_path, case):
    """Rig node with a bad rig.yaml: exit 2 naming the key."""
    edit, words = RIG_CASES[case]
    path = _config(tmp_path, 'rig.yaml', edit)
    _expect_clean_failure(NodeProcess('rig', {'rig_config': path}, tmp_path), words)


@pytest.mark.parametrize('module,params,words', [
    ('observer', {'cnadidate': 3}, ['unknown parameter', 'cnadidate']),
    ('observer', {'candidate': 'sixteen'}, ['candidate', 'STRING']),
    ('observer', {'candidate': 40}, ['40', 'not on the shaft']),
    ('observer_bank', {'candidates': [3, 40]}, ['candidates', '40']),
    ('rig', {'crack_depth': 0.9}, ['crack_depth', 'out of range']),
    ('rig', {'nuisances': 'awful'}, ['nuisances', "unknown preset 'awful'"]),
    ('rig', {'crack_depth_final': 0.3}, ['crack_depth_final', 'duration_s']),
    ('rig', {'speed_profile': 'ramp:20:-5:10'}, ['speed_profile', 'negative speed']),
    ('localiser', {'stale_timout_s': 1.0}, ['unknown parameter', 'stale_timout_s']),
    ('localiser', {'state_max_age_s': 0.0}, ['state_max_age_s']),
    ('recorder', {'flush_period_s': -1.0}, ['flush_period_s']),
    ('player', {'bag': ''}, ['bag']),
    ('order_tracker', {'orders': [2, 1]}, ['orders', 'strictly increasing']),
    ('order_tracker', {'revolutions': 0.5}, ['revolutions', 'out of range']),
])
def test_nodes_reject_bad_parameters(tmp_path, module, params, words):
    """Unknown keys, wrong types, out-of-range values: exit 2 naming the parameter."""
    _expect_clean_failure(NodeProcess(module, params, tmp_path), words)


@pytest.mark.parametrize('case', sorted(MONITOR_CASES))
def test_analyze_rejects_bad_monitor_config(tmp_path, capsys, case):
    """`analyze --config` with a bad monitor.yaml: `error: ...` naming the key, exit 2."""
    edit, words = MONITOR_CASES[case]
    path = _config(tmp_path, 'monitor.yaml', edit)
    bag = pathlib.Path(__file__).parent.parent / 'bags' / 'healthy_27hz'
    assert cli.main(['analyze', str(bag), '--config', path]) == 2
    err = capsys.readouterr().err
    # one error line; before it at most 'warning:' lines (the sample bag's rig is of the first
    # form, upgraded with a warning)
    lines = err.splitlines()
    assert lines[-1].startswith('error: ') and 'Traceback' not in err, err
    assert all(line.startswith('warning: ') for line in lines[:-1]), err
    for word in words:
        assert word in lines[-1], (word, err)


def _edited_baseline(tmp_path):
    """Save a baseline of the default rig and monitor; return a copy with one number edited."""
    import json

    import numpy as np

    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor import baseline as baselines
    from rotor_crack_monitor.core.monitor.settings import load_monitor

    rig_fp, mon_fp = baselines.fingerprint(load_rig(), load_monitor())
    # plausible values (a 0.1 um 2X, 10 nm scatter, thresholds of the null's size): only the
    # digest can tell the edit
    base = baselines.LearnedBaseline(
        reference=np.full((4, 6), 1e-7 + 0j), covariance=np.stack([np.eye(12) * 1e-16] * 4),
        n_windows=240, n_independent=120, record_s=241.0, speed_rad_s=2 * np.pi * 27.0,
        false_alarm_rate=1e-3, thresholds={'glr': 40.0, 'hotelling': 80.0, 't1x': 41.0},
        healthy_quantiles={}, calibration_exceedance={}, rig=rig_fp, monitor=mon_fp)
    data = json.loads(base.save(tmp_path / 'calibrated.json').read_text())
    data['covariance'][1][0][0] *= 1.0001
    edited = tmp_path / 'edited.json'
    edited.write_text(json.dumps(data))
    return edited


def test_localiser_refuses_an_edited_baseline_unless_accepted(tmp_path):
    """A baseline file edited since calibration: exit 2 naming it; accepted: a warning."""
    edited = str(_edited_baseline(tmp_path))
    _expect_clean_failure(NodeProcess('localiser', {'baseline': edited}, tmp_path),
                          [edited, 'modified since calibration', 'accept_modified_baseline'])
    node = NodeProcess('localiser', {'baseline': edited, 'accept_modified_baseline': True},
                       tmp_path, node_name='localiser_accepting')
    try:
        node.wait_for_output('accepted as asked', 120.0)
    finally:
        assert node.stop() == 0, node.log()
