# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`calibrate` and `analyze --baseline` from the command line: the file, and every refusal.

The healthy machine here is synthetic (probes = 1X..4X runout + white noise, no rotor
response): the baseline must then hold the runout as its reference and the noise as its
scatter, and a crack-like change of a few nm at 2X/3X must be detected while the same record
is not. Bad baseline files, another configuration and a short record: exit 2, nothing written.
"""

import json
import shutil

import numpy as np
import pytest

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio

OMEGA = 2 * np.pi * 27.0
SIGMA = 3e-7
RUNOUT = 1e-6 * np.array([[1.5, 1.2, 0.9, 1.1, 1.4, 1.0],
                          [0.75, 0.6, 0.8, 0.7, 0.5, 0.9],
                          [0.25, 0.2, 0.3, 0.2, 0.25, 0.3],
                          [0.15, 0.1, 0.12, 0.14, 0.1, 0.15]]) * np.exp(
    1j * np.arange(24).reshape(4, 6))


def machine(duration_s, seed, extra_2x=None):
    """Return a record of the synthetic rotor: runout, noise and an optional extra 2X [m]."""
    n = int(round(duration_s * 1000))
    t = np.arange(n) * 1e-3
    phi = OMEGA * t
    runout = RUNOUT.copy()
    if extra_2x is not None:
        runout[1] = runout[1] + extra_2x
    probes = np.real(np.exp(1j * np.outer(phi, np.arange(1, 5))) @ runout)
    probes = probes + np.random.default_rng(seed).normal(0.0, SIGMA, probes.shape)
    return RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((n, 2)),
                     shaft_angle_rad=phi, shaft_speed_rad_s=np.full(n, OMEGA))


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('calibrate')
    paths = {}
    for name, dur, seed, extra in (('healthy', 250.0, 1, None), ('short', 100.0, 2, None),
                                   ('later', 12.0, 3, None),
                                   ('changed', 12.0, 4, 5e-8 * np.ones(6))):
        paths[name] = root / name
        bagio.write_rig_record(paths[name], machine(dur, seed, extra), 500)
    paths['baseline'] = root / 'baseline.json'
    assert cli.main(['calibrate', str(paths['healthy']), '--out',
                     str(paths['baseline'])]) == 0
    return paths


def test_calibrate_learns_runout_and_noise(bags, capsys):
    data = json.loads(bags['baseline'].read_text())
    ref = np.asarray(data['reference'])
    ref = ref[..., 0] + 1j * ref[..., 1]
    np.testing.assert_allclose(ref[1:], RUNOUT[1:], atol=2e-9)   # 2X..4X: the runout
    white = np.asarray(data['probe_noise_m'])[1:] / np.sqrt(3.0 / 2000)
    np.testing.assert_allclose(white, SIGMA, rtol=0.15)          # closed form 3 sigma^2 / na
    assert set(data['thresholds']) == {'glr', 'hotelling', 't1x'}
    assert data['rig']['speed_hz'] == 27.0


def test_analyze_against_the_baseline(bags, capsys):
    assert cli.main(['analyze', str(bags['later']), '--baseline', str(bags['baseline']),
                     '--json']) == 0
    quiet = json.loads(capsys.readouterr().out)
    # absolute detector: the runout alone is ~1e3 x the configured noise
    assert cli.main(['analyze', str(bags['later']), '--json']) == 0
    absolute = json.loads(capsys.readouterr().out)
    assert absolute['detected'] and absolute['warnings'][-1].startswith('no baseline')
    assert not quiet['detected'] and quiet['detected_windows'] == 0
    assert quiet['baseline']['alarm_statistic'] == 'glr'
    assert cli.main(['analyze', str(bags['changed']), '--baseline', str(bags['baseline']),
                     '--json']) == 0
    changed = json.loads(capsys.readouterr().out)
    # 50 nm of 2X on every probe is ~6 x the 2X scatter per window: detected every window
    assert changed['detected'] and changed['detected_windows'] == changed['n_windows']
    assert changed['baseline']['statistics']['hotelling'] > changed['baseline'][
        'thresholds']['hotelling']


def test_bad_baselines_and_records_are_refused(bags, tmp_path, capsys):
    bad = tmp_path / 'bad.json'
    for text in ('', '{"format": 1}', bags['baseline'].read_text()[:1000]):
        bad.write_text(text)
        assert cli.main(['analyze', str(bags['later']), '--baseline', str(bad)]) == 2
        assert 'error:' in capsys.readouterr().err
    assert cli.main(['analyze', str(bags['later']), '--baseline',
                     str(tmp_path / 'missing.json')]) == 2
    assert 'cannot read the baseline' in capsys.readouterr().err
    # another monitor configuration: the same file is refused, naming the key
    other = tmp_path / 'monitor.yaml'
    other.write_text(packaged_config_path('monitor.yaml').read_text().replace(
        'hop_s: 1.0', 'hop_s: 0.5'))
    assert cli.main(['analyze', str(bags['later']), '--baseline', str(bags['baseline']),
                     '--config', str(other)]) == 2
    assert 'indicators.hop_s' in capsys.readouterr().err
    # a short calibration record: refused with how much more is needed, no file written
    out = tmp_path / 'short.json'
    assert cli.main(['calibrate', str(bags['short']), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert 'record at least' in err and 's more of the healthy machine' in err
    assert not out.exists()
    # an existing file is never overwritten
    before = bags['baseline'].read_text()
    assert cli.main(['calibrate', str(bags['healthy']), '--out', str(bags['baseline'])]) == 2
    assert 'never overwritten' in capsys.readouterr().err
    assert bags['baseline'].read_text() == before


def test_report_judges_as_analyze_against_the_baseline(bags, tmp_path, capsys):
    """`report --baseline` writes the verdict `analyze --baseline` prints, to the key."""
    for name in ('later', 'changed'):
        capsys.readouterr()
        assert cli.main(['analyze', str(bags[name]), '--baseline', str(bags['baseline']),
                         '--json']) == 0
        analysis = json.loads(capsys.readouterr().out)
        out = tmp_path / f'report_{name}'
        assert cli.main(['report', str(bags[name]), '--baseline', str(bags['baseline']),
                         '--out', str(out)]) == 0
        written = json.loads((out / 'analysis.json').read_text())
        assert written == analysis
        assert written['baseline']['kind'] == 'constant_speed'
        page = (out / 'report.html').read_text()
        headline = 'Crack detected' if analysis['detected'] else 'No crack detected'
        assert headline in page
    # the healthy record is not a crack against its baseline; the changed one is
    assert not json.loads((tmp_path / 'report_later' / 'analysis.json').read_text())['detected']
    assert json.loads((tmp_path / 'report_changed' / 'analysis.json').read_text())['detected']


def test_a_record_given_twice_is_refused(bags, tmp_path, capsys):
    """The same bag twice, or a copy of it: its windows would count twice as independent."""
    copy = tmp_path / 'copy_of_healthy'
    shutil.copytree(bags['healthy'], copy)
    out = tmp_path / 'twice.json'
    for again in (bags['healthy'], copy):
        assert cli.main(['calibrate', str(bags['healthy']), str(bags['later']), str(again),
                         '--out', str(out)]) == 2
        assert (f'error: {again} is {bags["healthy"]} again (same samples)'
                in capsys.readouterr().err)
        assert not out.exists()


def test_extend_learns_as_one_calibration_of_all_the_records(bags, tmp_path, capsys):
    """
    ``--extend FILE BAG`` gives the baseline that calibrating on FILE's records and BAG does.

    The independent number: the same records given at once. FILE is not changed; a record of
    FILE given again, a changed record and a file without its windows are refused.
    """
    both, extended = tmp_path / 'both.json', tmp_path / 'extended.json'
    assert cli.main(['calibrate', str(bags['healthy']), str(bags['short']),
                     '--out', str(both)]) == 0
    before = bags['baseline'].read_text()
    assert cli.main(['calibrate', str(bags['short']), '--extend', str(bags['baseline']),
                     '--out', str(extended)]) == 0
    assert 'from 350 s of 2 records' in capsys.readouterr().out
    assert bags['baseline'].read_text() == before
    a, b = (json.loads(p.read_text()) for p in (both, extended))
    for key in ('reference', 'covariance', 'thresholds', 'healthy_quantiles', 'n_windows',
                'n_independent', 'record_s', 'speed_range_rad_s', 'sources', 'records'):
        assert a[key] == b[key], key
    assert [r['name'] for r in b['records']] == [str(bags['healthy']), str(bags['short'])]
    refused = tmp_path / 'refused.json'
    assert cli.main(['calibrate', str(bags['healthy']), '--extend', str(bags['baseline']),
                     '--out', str(refused)]) == 2
    assert (f'{bags["healthy"]} is {bags["healthy"]} (in the baseline extended) again'
            in capsys.readouterr().err)
    assert cli.main(['calibrate', str(bags['changed']), '--extend', str(bags['baseline']),
                     '--out', str(refused)]) == 2
    err = capsys.readouterr().err
    assert str(bags['changed']) in err and 'a crack?' in err
    old = json.loads(before)
    del old['records']
    baselines.write_file(tmp_path / 'old.json', old)
    assert cli.main(['calibrate', str(bags['short']), '--extend', str(tmp_path / 'old.json'),
                     '--out', str(refused)]) == 2
    assert 'holds no calibration windows' in capsys.readouterr().err
    cut = json.loads(before)   # a record's bytes not its shape: refused on load, named
    cut['records'][0]['shape'][0] += 1
    baselines.write_file(tmp_path / 'cut.json', cut)
    assert cli.main(['analyze', str(bags['later']), '--baseline', str(tmp_path / 'cut.json')]) == 2
    assert f"malformed calibration record '{bags['healthy']}'" in capsys.readouterr().err
    assert not refused.exists()
