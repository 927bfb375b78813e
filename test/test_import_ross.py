# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""import-ross against ROSS's own file and numbers (test/data, from scripts/ross_oracle.py)."""

import json
import math
import pathlib
import tomllib

import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.io import ross_import

ROOT = pathlib.Path(__file__).resolve().parent.parent
TOML = ROOT / 'config' / 'ross' / 'compressor_example.toml'
ORACLE = json.loads((ROOT / 'test' / 'data' / 'ross_compressor_oracle.json').read_text())


@pytest.fixture(scope='module')
def source():
    return tomllib.loads(TOML.read_text())


@pytest.fixture(scope='module')
def imported(source):
    return ross_import.ross_to_rig(ross_import.read_ross_file(TOML))


def _of(source, cls):
    return [v for k, v in source.items() if k.split('_')[0] == cls]


def _tube_mass_kg(rig, material, outer_m, inner_m, length_m):
    rho = rig['materials'][material]['density_kg_per_m3']
    return rho * math.pi / 4.0 * (outer_m ** 2 - inner_m ** 2) * length_m


def test_counts_match_the_source_and_ross(source, imported):
    rig, _warnings = imported
    shaft = _of(source, 'ShaftElement')
    spans = {el['n'] for el in shaft}
    assert len(shaft) == ORACLE['n_shaft_elements'] == 91
    assert len(rig['shaft']['sections']) == len(spans) == ORACLE['n_nodes'] - 1
    assert all(s['n_elements'] == 1 for s in rig['shaft']['sections'])
    assert len(rig['shaft']['sections']) + len(rig['shaft']['sleeves']) == len(shaft)
    assert len(rig['disks']) == ORACLE['n_disks'] == 7
    # ROSS node n is our node n + 1.
    assert [b['node'] for b in rig['bearings']] == [n + 1 for n in ORACLE['bearing_nodes_ross']]
    assert ORACLE['bearing_nodes_ross'] == [7, 48]
    assert [s['node'] for s in rig['seals']] == [n + 1 for n in ORACLE['seal_nodes_ross']]
    assert len(rig['seals']) == 12
    assert sorted(d['node'] for d in rig['disks']) == sorted(
        d['n'] + 1 for d in _of(source, 'DiskElement'))


def test_total_mass_equals_ross(imported):
    rig, _warnings = imported
    sections = rig['shaft']['sections']
    mass = sum(_tube_mass_kg(rig, s['material'], s['outer_diameter_m'], s['inner_diameter_m'],
                             s['length_m']) for s in sections)
    mass += sum(_tube_mass_kg(rig, s['material'], s['outer_diameter_m'], s['inner_diameter_m'],
                              sections[s['element'] - 1]['length_m'])
                for s in rig['shaft']['sleeves'])
    mass += sum(d['mass_kg'] for d in rig['disks'])
    assert mass == pytest.approx(ORACLE['mass_kg'], rel=1e-6)
    assert sum(s['length_m'] for s in sections) == pytest.approx(ORACLE['length_m'], rel=1e-12)


def test_load_carrying_layer_is_the_stiffest(source, imported):
    rig, _warnings = imported
    for k, section in enumerate(rig['shaft']['sections']):
        layers = [el for el in _of(source, 'ShaftElement') if el['n'] == k]
        ei = max(el['material']['E'] * (el['odl'] ** 4 - el['idl'] ** 4) for el in layers)
        mat = rig['materials'][section['material']]
        assert mat['youngs_modulus_pa'] * (section['outer_diameter_m'] ** 4
                                           - section['inner_diameter_m'] ** 4) == ei


def test_bearing_tables_are_the_source_values_in_hz(source, imported):
    rig, _warnings = imported
    ross = sorted(_of(source, 'BearingElement'), key=lambda b: b['n'])
    for ours, theirs in zip(rig['bearings'], ross):
        assert ours['speed_hz'] == pytest.approx([f / (2 * math.pi) for f in theirs['frequency']])
        assert ours['kxy_n_per_m'] == theirs['kxy']
        assert ours['cyx_n_s_per_m'] == theirs['cyx']
        assert 'mxx_kg' not in ours  # all-zero mass coefficients are left out


def test_default_speed_and_probes(imported):
    rig, warnings = imported
    # Middle of the range every table covers: 418.88 .. 1151.92 rad/s.
    assert rig['speed_hz'] == pytest.approx((418.87902047863906 + 1151.9173063162575)
                                            / (4 * math.pi))
    assert [p['node'] for p in rig['probes']] == [8, 28, 49]
    assert rig['exciters'] == []
    # ROSS's sleeve material (E = G_s = 1 psi) is carried over as it is: nu = -0.5
    assert rig['materials']['shaft_mat_2']['poisson_ratio'] == pytest.approx(-0.5)
    assert [w for w in warnings if 'unbalance' not in w] == []   # ROSS files carry none


def test_packaged_compressor_yaml_is_this_import(imported):
    text = (ROOT / 'config' / 'compressor.yaml').read_text()
    assert text.startswith('# Converted from config/ross/compressor_example.toml (written by '
                           'ROSS 2.0.0)')
    rig = yaml.safe_load(text)['rig']
    ours, _warnings = imported
    for key in ('materials', 'shaft', 'bearings', 'seals'):
        assert rig[key] == ours[key]
    assert rig['speed_hz'] == pytest.approx(900.0 / (2 * math.pi))
    assert rig['exciters'] == [{'name': 'exciter', 'node': 56}]


def _write(tmp_path, text, name='rotor.toml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def _edited(source, edit):
    data = json.loads(json.dumps(source))
    edit(data)
    return data


def _drop_l(d):
    del d['ShaftElement_ShaftElement 5']['L']


def _negative_l(d):
    d['ShaftElement_ShaftElement 5']['L'] = -0.01


def _unknown_type(d):
    d['PointMass_Pm 0'] = {'n': 3, 'm': 2.0}


def _tapered(d):
    d['ShaftElement_ShaftElement 5']['odr'] = 0.09


def _torque(d):
    d['ShaftElement_ShaftElement 5']['torque'] = 100.0


def _string_kxx(d):
    d['BearingElement_Bearing 0']['kxx'][2] = 'stiff'


def _no_shaft(d):
    for key in [k for k in d if k.startswith('ShaftElement')]:
        del d[key]


@pytest.mark.parametrize('edit, message', [
    (_drop_l, "ShaftElement_ShaftElement 5: missing field 'L'"),
    (_negative_l, 'ShaftElement_ShaftElement 5.L: must be > 0.0'),
    (_unknown_type, "PointMass_Pm 0: element type 'PointMass' is not supported"),
    (_tapered, 'ShaftElement_ShaftElement 5: tapered element'),
    (_torque, 'ShaftElement_ShaftElement 5.torque = 100'),
    (_string_kxx, "BearingElement_Bearing 0.kxx[2]: expected a number, got 'stiff'"),
    (_no_shaft, 'no ShaftElement'),
])
def test_malformed_content_names_element_and_field(tmp_path, source, edit, message):
    path = _write(tmp_path, json.dumps(_edited(source, edit)), 'rotor.json')
    with pytest.raises(ross_import.RossImportError) as exc:
        ross_import.ross_to_rig(ross_import.read_ross_file(path))
    assert message in str(exc.value)


def test_negative_direct_stiffness_or_damping_of_a_bearing_is_warned(source, imported):
    """Named with the element, the coefficient and the speeds [Hz] of the negative points."""
    def edit(d):
        d['BearingElement_Bearing 0']['kxx'][1] = -2.0e6
        d['BearingElement_Bearing 0']['kxx'][3] = -1.0e6
        d['BearingElement_Bearing 13']['cyy'] = -5.0e3    # one value: every speed
        d['SealElement_Seal 1']['kxx'][0] = -3.0e5        # a seal may: not warned
    rig, warnings = ross_import.ross_to_rig(_edited(source, edit))
    f_hz = [w / (2 * math.pi) for w in source['BearingElement_Bearing 0']['frequency']]
    negative = [w for w in warnings if 'negative direct' in w]
    assert negative == [
        f'BearingElement_Bearing 0 (node 8): negative direct stiffness kxx at {f_hz[1]:.6g}, '
        f'{f_hz[3]:.6g} Hz (down to -2e+06 N/m); carried over as given: check the sign and '
        'unit in the source',
        'BearingElement_Bearing 13 (node 49): negative direct damping cyy at every speed '
        '(down to -5000 N s/m); carried over as given: check the sign and unit in the source']
    assert f'{f_hz[1]:.6g}' == '83.3333' and f'{f_hz[3]:.6g}' == '116.667'
    assert rig['bearings'][0]['kxx_n_per_m'][1] == -2.0e6   # carried over as given
    assert not any('negative' in w for w in imported[1])


def test_cli_prints_the_negative_stiffness_warning(tmp_path, source, capsys):
    def edit(d):
        d['BearingElement_Bearing 0']['kyy'][0] = -1.0
    path = _write(tmp_path, json.dumps(_edited(source, edit)), 'rotor.json')
    assert cli.main(['import-ross', str(path), '--out', str(tmp_path / 'r.yaml')]) == 0
    lines = [e for e in capsys.readouterr().err.splitlines() if 'negative' in e]
    assert lines == ['import-ross: warning: BearingElement_Bearing 0 (node 8): negative direct '
                     'stiffness kyy at 66.6667 Hz (down to -1 N/m); carried over as given: '
                     'check the sign and unit in the source']
    assert 'negative direct stiffness kyy' in (tmp_path / 'r.yaml').read_text()   # header


def test_truncated_file_is_an_error(tmp_path):
    text = TOML.read_text()
    path = _write(tmp_path, text[:len(text) // 3].rsplit('\n', 3)[0] + '\nkxx = [ 1.0,')
    with pytest.raises(ross_import.RossImportError, match='not valid TOML'):
        ross_import.read_ross_file(path)


def test_cli_writes_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / 'rig.yaml'
    argv = ['import-ross', str(TOML), '--out', str(out), '--probe-nodes', '8,20,49',
            '--probe-angles-deg', '45,135', '--exciter-node', '56', '--exciter-node', '15']
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    assert 'import-ross: warning:' in err
    rig = yaml.safe_load(out.read_text())['rig']
    assert [p['node'] for p in rig['probes']] == [8, 20, 49]
    assert rig['probes'][0]['angles_deg'] == [45.0, 135.0]
    assert rig['exciters'] == [{'name': 'exciter', 'node': 56},
                               {'name': 'exciter_2', 'node': 15}]
    assert load_rig(out).n_force_pairs == 2   # the output loads as a two-exciter rig
    before = out.read_text()
    assert cli.main(argv) == 2
    assert 'already exists; refusing to overwrite' in capsys.readouterr().err
    assert out.read_text() == before
    assert cli.main(argv + ['--force']) == 0


def test_cli_bad_file_exits_2(tmp_path, capsys):
    bad = _write(tmp_path, 'this is [not toml\n')
    assert cli.main(['import-ross', str(bad), '--out', str(tmp_path / 'r.yaml')]) == 2
    assert 'not valid TOML' in capsys.readouterr().err
    assert not (tmp_path / 'r.yaml').exists()


@pytest.mark.parametrize('extra, message', [
    (['--probe-nodes', '8,57,49'], 'node 57 is not on the rotor (nodes 1..56)'),
    (['--exciter-node', '0'], 'exciter: node 0 is not on the rotor'),
    (['--speed-hz', '10'], 'outside the range every bearing and seal table covers'),
    (['--probe-angles-deg', '0,180'], 'are parallel'),
])
def test_cli_bad_arguments_exit_2(tmp_path, capsys, extra, message):
    out = tmp_path / 'r.yaml'
    assert cli.main(['import-ross', str(TOML), '--out', str(out), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
