# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`calibrate` cannot be taught a wrong healthy state (issue 26, item 3), on the simulated rig.

Four 27 s records of one machine at 27 Hz with white probe noise, each its own noise seed:
three healthy and one with a 0.3 crack at element 16 (`simulate`), and a fifth without noise
(calibrate warns it looks noise-free, issue 23). A monitor with six
candidates, 1 s windows and a short minimum record keeps the test short; the code is
calibrate's own. The facts checked come from how the records were made, not from the code:
which record is cracked, which probes were zeroed or which angle frozen and from when.
"""

import dataclasses
import io
import json
import re
import sys

import numpy as np
import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.io import bag as bagio

pytestmark = pytest.mark.slow

BROKEN_FROM_S = 10.0   # the dead pair and the frozen angle start here [s]


def _variant(src, out, edit):
    """Write bag `out`: bag `src` with its record changed by `edit(record)`."""
    record = bagio.read_rig_record(src)
    bagio.write_rig_record(out, edit(record), 50, bagio.read_rig_info(src))
    return out


def _dead_pair(record):
    probes = record.probes_m.copy()
    probes[record.t_s >= BROKEN_FROM_S, 2:4] = 0.0    # y3, y4
    return dataclasses.replace(record, probes_m=probes)


def _frozen_angle(record):
    angle = record.shaft_angle_rad.copy()
    stuck = record.t_s >= BROKEN_FROM_S
    angle[stuck] = angle[stuck][0]
    return dataclasses.replace(record, shaft_angle_rad=angle)


@pytest.fixture(scope='module')
def records(tmp_path_factory):
    root = tmp_path_factory.mktemp('trusted')
    cfg = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    mon = cfg['monitor']
    mon['candidates'] = [4, 10, 14, 18, 24, 28]
    mon['indicators'].update(window_s=1.0, hop_s=1.0)
    # 24 independent windows per baseline: each record (26 windows) is checked against the
    # others
    mon['change'].update(min_windows_per_dimension=2.0, monte_carlo_draws=2000)
    paths = {'monitor': root / 'monitor.yaml'}
    paths['monitor'].write_text(yaml.safe_dump(cfg))
    for name, seed, depth, noise in (('h1', 1, 0.0, 1e-7), ('h2', 2, 0.0, 1e-7),
                                     ('h3', 3, 0.0, 1e-7), ('crack', 4, 0.3, 1e-7),
                                     ('quiet', 5, 0.0, 0.0)):
        paths[name] = root / name
        assert cli.main(['simulate', '--duration', '27', '--noise-std', str(noise), '--seed',
                         str(seed), '--crack-element', '16', '--crack-depth', str(depth),
                         '--out', str(paths[name])]) == 0
    paths['dead'] = _variant(paths['h3'], root / 'dead_pair', _dead_pair)
    paths['frozen'] = _variant(paths['h3'], root / 'frozen_angle', _frozen_angle)
    return paths


def _calibrate(records, names, out, *extra):
    return cli.main(['calibrate', *(str(records[n]) for n in names), '--config',
                     str(records['monitor']), '--out', str(out), *extra])


def test_a_cracked_record_among_healthy_ones_is_refused_naming_it(records, tmp_path, capsys):
    out = tmp_path / 'b.json'
    assert _calibrate(records, ['h1', 'h2', 'crack'], out) == 2
    err = capsys.readouterr().err
    assert f'{records["crack"]} looks changed against the other records (' in err
    assert 'windows above the glr threshold): a crack? calibrate on healthy records' in err
    assert err.count('looks changed') == 1, err   # the healthy ones are not named
    # two records that differ: either may be the cracked one; both named
    assert _calibrate(records, ['h1', 'crack'], out) == 2
    err = capsys.readouterr().err
    assert f'{records["h1"]} looks changed' in err and f'{records["crack"]} looks changed' in err
    assert 'either may be the changed one' in err
    assert not out.exists()


@pytest.fixture(scope='module')
def healthy(records, tmp_path_factory):
    """Calibrate on the three healthy records; return (baseline path, stderr, summary)."""
    out = tmp_path_factory.mktemp('healthy') / 'healthy.json'
    with pytest.MonkeyPatch.context() as mp:   # capsys is function-scoped: capture by hand
        err, stdout = io.StringIO(), io.StringIO()
        mp.setattr(sys, 'stderr', err)
        mp.setattr(sys, 'stdout', stdout)
        assert _calibrate(records, ['h1', 'h2', 'h3'], out, '--json') == 0
    return out, err.getvalue(), json.loads(stdout.getvalue())


def test_healthy_records_are_accepted_and_the_crack_is_found(records, healthy, capsys):
    """No false refusal of one machine's healthy records; the baseline finds the crack."""
    out, err, info = healthy
    assert 'looks changed' not in err and 'not compared' not in err
    # 0.1 um of noise: not noise-free, and no window above its own thresholds (issue 23)
    assert 'noise-free' not in err and 'exceed their own' not in err
    assert info['warnings'] == []
    assert info['windows'] >= 3 * 24
    assert cli.main(['analyze', str(records['crack']), '--baseline', str(out), '--json']) == 0
    cracked = json.loads(capsys.readouterr().out)
    assert cracked['detected'] and abs(cracked['located_element'] - 16) <= 1
    assert cli.main(['analyze', str(records['h1']), '--baseline', str(out), '--json']) == 0
    assert not json.loads(capsys.readouterr().out)['detected']


def _all_thresholds(value):
    return lambda d: d['thresholds'].update(dict.fromkeys(d['thresholds'], value))


def _scaled_reference(factor):
    def edit(d):
        d['reference'] = (factor * np.asarray(d['reference'])).tolist()
    return edit


def _reference_2x_y3(amplitude_m):
    def edit(d):
        d['reference'][1][2] = [amplitude_m, 0.0]   # [re, im] of the 2X of y3
    return edit


def _indefinite_covariance(d):
    d['covariance'][1][0][0] = -d['covariance'][1][0][0]


def _one_number(d):
    d['covariance'][2][3][3] *= 1.0001


# edit of the file: the refusal (also with --accept-modified-baseline: the values are checked)
IMPLAUSIBLE = {
    'thresholds 1e30': (_all_thresholds(1e30), r'thresholds\.glr = 1e\+30, above [0-9.]+, the '
                        'most the null distribution gives'),
    'thresholds -1': (_all_thresholds(-1.0), r'thresholds\.glr = -1, must be finite and in '
                      r'\(0, inf\)'),
    'reference 2X of 5 mm': (_reference_2x_y3(5e-3), r'implausible reference: probe y3 '
                             r'carries 0\.003536 m RMS over 2X\.\.4X, above 0\.0026 m'),
    'covariance indefinite': (_indefinite_covariance, 'covariance of the 2X is not positive '
                              'definite'),
}


def _edit(path, out, edit):
    data = json.loads(path.read_text())
    edit(data)
    out.write_text(json.dumps(data))
    return out


@pytest.mark.parametrize('case', sorted(IMPLAUSIBLE))
def test_an_implausible_baseline_is_refused_even_when_accepted(
        records, healthy, tmp_path, capsys, case):
    edit, message = IMPLAUSIBLE[case]
    bad = _edit(healthy[0], tmp_path / 'edited.json', edit)
    for extra in ([], ['--accept-modified-baseline']):
        assert cli.main(['analyze', str(records['crack']), '--baseline', str(bad),
                         *extra]) == 2
        err = capsys.readouterr().err
        assert re.search(f'error: {re.escape(str(bad))}: .*{message}', err), err


@pytest.mark.parametrize('case', ['one number', 'reference x1000'])
def test_an_edit_only_the_digest_sees_is_refused_unless_accepted(
        records, healthy, tmp_path, capsys, case):
    """Values a machine could read (a 2X reference under 1 um made 1000 x): only the digest."""
    edit = {'one number': _one_number, 'reference x1000': _scaled_reference(1e3)}[case]
    edited = _edit(healthy[0], tmp_path / 'edited.json', edit)
    analyze = ['analyze', str(records['crack']), '--baseline', str(edited), '--json']
    assert cli.main(analyze) == 2
    assert (f'error: {edited}: modified since calibration (content digest differs): '
            'calibrate again, or accept it with --accept-modified-baseline') \
        in capsys.readouterr().err
    assert cli.main(analyze + ['--accept-modified-baseline']) == 0
    captured = capsys.readouterr()
    warned = [w for w in captured.err.splitlines() if 'accepted as asked' in w]
    assert warned == [f'warning: {edited}: modified since calibration (content digest '
                      'differs); accepted as asked: its values passed the checks on load, '
                      'what was edited is not known']   # once
    judged = json.loads(captured.out)
    assert judged['judged_windows'] > 0 and judged['baseline']['kind'] == 'constant_speed'


def test_a_baseline_without_digest_loads_saying_so(records, healthy, tmp_path, capsys):
    old = _edit(healthy[0], tmp_path / 'old.json', lambda d: d.pop('content_sha256'))
    assert cli.main(['analyze', str(records['h1']), '--baseline', str(old)]) == 0
    assert f'warning: {old}: no content digest (written before digests existed)' \
        in capsys.readouterr().err


@pytest.mark.parametrize('variant,faults', [
    ('dead', 'channels y3, y4 NOT OK: dead (flat)'),
    ('frozen', 'channel angle NOT OK: shaft angle frozen')])
def test_a_record_with_not_ok_channels_is_refused(records, tmp_path, capsys, variant, faults):
    out = tmp_path / f'{variant}.json'
    assert _calibrate(records, ['h1', 'h2', variant], out) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith(f'error: {records[variant]}: ') and faults in err, err
    # the time span: from the segment holding BROKEN_FROM_S - 1 s (its first window) to the end
    start, end = (float(t) for t in err.split('t = ')[1].split(' s)')[0].split('..'))
    assert BROKEN_FROM_S - 1.5 <= start <= BROKEN_FROM_S and end > 26.0
    assert '--leave-out-not-ok' in err and not out.exists()


def test_not_ok_windows_are_left_out_when_asked(records, tmp_path, capsys):
    out = tmp_path / 'left_out.json'
    assert _calibrate(records, ['h1', 'h2', 'dead'], out, '--leave-out-not-ok', '--json') == 0
    captured = capsys.readouterr()
    warning = [w for w in captured.err.splitlines() if str(records['dead']) in w]
    assert len(warning) == 1 and 'windows left out, over samples of NOT OK channels (' \
        'channels y3, y4 NOT OK: dead (flat)' in warning[0]
    # the dead pair's windows are not learned from: fewer windows than three whole records
    info = json.loads(captured.out)
    assert info['windows'] < 3 * 24
    data = json.loads(out.read_text())
    assert data['sources'] == [str(records[n]) for n in ('h1', 'h2', 'dead')]
    assert np.isfinite(np.asarray(data['covariance'])).all()


def test_a_record_without_noise_is_warned_about(records, tmp_path, capsys):
    """`simulate` without noise: every probe named noise-free; the baseline is written."""
    out = tmp_path / 'quiet.json'
    assert _calibrate(records, ['quiet'], out, '--json') == 0
    captured = capsys.readouterr()
    warned = [w for w in captured.err.splitlines() if 'noise-free' in w]
    assert len(warned) == 1 and warned[0].startswith(
        f'warning: {records["quiet"]}: probes y1, y2, y3, y4, y5, y6 look noise-free: their '
        'window-to-window scatter at 2X..4X is that of white probe noise of at most ')
    level = float(warned[0].split('at most ')[1].split(' m rms')[0])
    assert level < 1e-12   # numerical residue; 0.1 um of noise gives 1e-7 (above)
    info = json.loads(captured.out)
    assert info['warnings'] == [warned[0][len('warning: '):]]   # and for api users
    assert max(info['equivalent_white_noise_um_rms_at_2x']) < 1e-6
    assert out.exists()
