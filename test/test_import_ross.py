# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
import-ross against ROSS's own files and numbers.

test/data: ROSS 2.3's from scripts/ross_oracle.py, ROSS 3.1's from scripts/ross3_oracle.py.
"""

import json
import math
import pathlib
import tomllib

import numpy as np
import pytest
import scipy.linalg
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model import analysis
from rotor_crack_monitor.core.model import assembly
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import Bearing
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import Damping
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import rig_from_dict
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


# ROSS 3 (test/data/ross3, saved and computed by scripts/ross3_oracle.py with ROSS 3.1).
ROSS3 = ROOT / 'test' / 'data' / 'ross3'
ORACLE3 = json.loads((ROOT / 'test' / 'data' / 'ross3_oracle.json').read_text())
CRITICAL_RTOL = 2e-6    # issue 23: forward critical speeds
FREQUENCY_RTOL = 1e-6   # issue 23: natural frequencies


DAMPED_SPEED_HZ = 50.0   # rotor_example_with_damping has no rated_w and constant bearings


def _import3(name, **kwargs):
    if name.startswith(('damped', 'modal')):
        kwargs.setdefault('speed_hz', DAMPED_SPEED_HZ)
    return ross_import.ross_to_rig(ross_import.read_ross_file(ROSS3 / name), **kwargs)


@pytest.fixture(scope='module', params=['compressor', 'stepped_hollow', 'damped', 'modal'])
def ross3(request):
    name = request.param
    rig, warnings = _import3(f'{name}.toml')
    return name, ORACLE3['rotors'][name], build_model(rig_from_dict(rig)), rig, warnings


def test_ross3_oracle_is_ross_3_1():
    assert ORACLE3['ross_version'].startswith('3.1')
    assert all(ross_import.ross_version(ross_import.read_ross_file(ROSS3 / f'{name}.toml'))
               == ORACLE3['ross_version'] for name in ORACLE3['rotors'])


def test_ross3_natural_frequencies_equal_ross_3_1(ross3):
    name, oracle, model, _rig, _warnings = ross3
    for case in oracle['modal']:
        n = len(case['wd_hz'])
        modes = analysis.modal_analysis(model, case['speed_rad_per_s'], n_modes=n + 2)
        wd = modes.natural_frequencies_hz[:n]
        wn = np.abs(modes.eigenvalues[:n]) / (2 * np.pi)
        np.testing.assert_allclose(wd, case['wd_hz'], rtol=FREQUENCY_RTOL, err_msg=name)
        np.testing.assert_allclose(wn, case['wn_hz'], rtol=FREQUENCY_RTOL, err_msg=name)
        # the damping ratios carry the rotor's Rayleigh damping (damped: 25x without it)
        np.testing.assert_allclose(modes.damping_ratios[:n], case['damping_ratio'],
                                   rtol=1e-4, atol=1e-9, err_msg=name)


@pytest.mark.parametrize('name', ['compressor', 'stepped_hollow', 'modal'])
def test_ross3_forward_critical_speed_equals_ross_3_1(name):
    rig, _warnings = _import3(f'{name}.toml')
    theirs = ORACLE3['rotors'][name]['critical_speeds']['forward_wd_hz']
    ours = analysis.critical_speeds(build_model(rig_from_dict(rig)), n_forward=1,
                                    n_backward=0)
    assert theirs is not None and len(ours.forward_hz) == 1
    assert ours.forward_hz[0] == pytest.approx(theirs, rel=CRITICAL_RTOL)


def test_ross3_tables_and_interpolation_are_carried_over(ross3):
    name, _oracle, _model, rig, warnings = ross3
    source = tomllib.loads((ROSS3 / f'{name}.toml').read_text())
    for ours in rig['bearings'] + rig['seals']:
        theirs = [el for key, el in source.items() if key.split('_')[0] in (
            'BearingElement', 'SealElement') and el['tag'] == ours['name']][0]
        if 'speed' in theirs:
            assert ours['speed_hz'] == pytest.approx([w / (2 * math.pi)
                                                      for w in theirs['speed']])
            assert ours['interpolation'] == theirs['interpolation']
            assert ours['kxy_n_per_m'] == theirs['kxy']
        else:
            assert 'speed_hz' not in ours and ours['kxx_n_per_m'] == theirs['kxx']
    if name == 'stepped_hollow':   # a pchip bearing, a linear seal, cross-coupled
        assert [b['interpolation'] for b in rig['bearings']] == ['pchip', 'pchip']
        assert rig['seals'][0]['interpolation'] == 'linear'
        assert rig['bearings'][0]['kxy_n_per_m'][-1] > 0 > rig['bearings'][0]['kyx_n_per_m'][-1]
        assert rig['speed_hz'] == pytest.approx(900.0 / (2 * math.pi))   # rated_w
    params = source['parameters']
    modal = {} if 'modal_damping_ratio' not in params else {
        'modal_damping_ratios': params['modal_damping_ratio'],
        'modal_default_damping_ratio': params['default_damping_ratio']}
    assert rig['damping'] == {'rayleigh_mass_per_s': params['alpha'],
                              'rayleigh_stiffness_s': params['beta'], **modal}
    assert bool(modal) == (name == 'modal')
    # nothing is lost from ROSS 3's own files but the unbalance ROSS does not store
    assert [w for w in warnings if 'unbalance' not in w] == []


def test_ross2_file_still_reads_its_frequency_as_speed_with_the_ross2_spline(imported):
    rig, _warnings = imported
    assert {b['interpolation'] for b in rig['bearings'] + rig['seals']} == {'ross_spline'}
    assert rig['damping'] == {'rayleigh_mass_per_s': 0.0, 'rayleigh_stiffness_s': 0.0}


def test_ross3_whirl_frequency_table_is_refused_ross2_frequency_is_speed():
    data = tomllib.loads((ROSS3 / 'stepped_hollow.toml').read_text())
    journal = data['BearingElement_Journal 0']
    journal['frequency'] = journal.pop('speed')
    with pytest.raises(ross_import.RossImportError,
                       match=r'BearingElement_Journal 0.frequency: a table over whirl '
                             r"frequency \(ROSS 3 'frequency' is the whirl frequency"):
        ross_import.ross_to_rig(data)
    journal['speed'] = list(journal['frequency'])
    with pytest.raises(ross_import.RossImportError, match='a 2-D table over spin speed'):
        ross_import.ross_to_rig(data)
    del journal['speed']
    as_ross3, _w = _import3('stepped_hollow.toml')
    data['ross_version'] = '2.3.0'   # ROSS 2: 'frequency' is the spin speed
    for key in [k for k in data if k.split('_')[0] in ('BearingElement', 'SealElement')]:
        data[key]['frequency'] = data[key].pop('speed', data[key].get('frequency'))
    as_ross2, _w = ross_import.ross_to_rig(data)
    assert [b['speed_hz'] for b in as_ross2['bearings']] == [
        b['speed_hz'] for b in as_ross3['bearings']]
    assert as_ross2['bearings'][1]['interpolation'] == 'pchip'   # as the file says


def test_table_without_its_axis_says_so():
    data = tomllib.loads((ROSS3 / 'compressor.toml').read_text())
    del data['BearingElement_Bearing 0']['speed']
    with pytest.raises(ross_import.RossImportError) as exc:
        ross_import.ross_to_rig(data)
    assert str(exc.value).startswith(
        "BearingElement_Bearing 0.kxx: 8 values, but the element has no table axis ('speed' "
        "[rad/s], ROSS 2: 'frequency')")


def test_unknown_interpolation_is_refused():
    data = tomllib.loads((ROSS3 / 'compressor.toml').read_text())
    data['SealElement_Seal 1']['interpolation'] = 'cubic'
    with pytest.raises(ross_import.RossImportError,
                       match="SealElement_Seal 1.interpolation = 'cubic': not one of ROSS's "
                             "'pchip', 'linear'"):
        ross_import.ross_to_rig(data)


def test_magnetic_bearing_is_named_and_refused():
    with pytest.raises(ross_import.RossImportError) as exc:
        _import3('magnetic.toml')
    text = str(exc.value)
    assert text.startswith('BearingElement_Magnetic 0: a magnetic bearing (ROSS '
                           'MagneticBearingElement, saved as a BearingElement; fields g0, '
                           'i0, ag, nw, ...)')
    assert 'whirl frequency' in text and 'refusing' in text


MODAL_RTOL = 1e-9   # damping ratios, log decrements of the modal rotor (measured 2e-11)


def test_ross3_modal_damping_ratios_equal_ross_3_1():
    """Modal damping of ROSS's rotor_example: wd, wn, zeta and log dec are ROSS 3.1's."""
    oracle = ORACLE3['rotors']['modal']
    rig, _warnings = _import3('modal.toml')
    model = build_model(rig_from_dict(rig))
    ratios = oracle['parameters']['modal_damping_ratio']
    assert rig['damping']['modal_damping_ratios'] == ratios
    for case in oracle['modal']:
        n = len(case['wd_hz'])
        modes = analysis.modal_analysis(model, case['speed_rad_per_s'], n_modes=n)
        wn = np.abs(modes.eigenvalues)
        zeta = modes.damping_ratios
        log_dec = 2 * np.pi * zeta / np.sqrt(1 - zeta ** 2)
        where = f"modal at {case['speed_rad_per_s']} rad/s"
        np.testing.assert_allclose(modes.natural_frequencies_hz, case['wd_hz'],
                                   rtol=FREQUENCY_RTOL, err_msg=where)
        np.testing.assert_allclose(wn / (2 * np.pi), case['wn_hz'], rtol=FREQUENCY_RTOL,
                                   err_msg=where)
        np.testing.assert_allclose(zeta, case['damping_ratio'], rtol=MODAL_RTOL, err_msg=where)
        np.testing.assert_allclose(log_dec, case['log_dec'], rtol=MODAL_RTOL, err_msg=where)
    # at standstill each mode has its own ratio (the 7th mode, torsional, is not lateral:
    # ROSS counts it among the ratios, and so do we, so the 7th lateral one has the 8th)
    standstill = oracle['modal'][0]
    assert standstill['speed_rad_per_s'] == 0.0
    lateral = ratios[:6] + ratios[7:8]
    np.testing.assert_allclose(standstill['damping_ratio'][:7], lateral, rtol=1e-9)
    # without the modal damping (the importer refused it before): no damping at all
    bare = dict(rig, damping={'rayleigh_mass_per_s': 0.0, 'rayleigh_stiffness_s': 0.0})
    undamped = analysis.modal_analysis(build_model(rig_from_dict(bare)), 0.0, n_modes=4)
    np.testing.assert_allclose(undamped.damping_ratios, 0.0, atol=1e-12)


def test_modal_damping_is_ignored_when_rayleigh_or_element_damping_is_given_as_in_ross():
    data = tomllib.loads((ROSS3 / 'damped.toml').read_text())
    data['parameters']['modal_damping_ratio'] = [0.02, 0.03]
    # ROSS uses alpha/beta then: so do we
    rig, warnings = ross_import.ross_to_rig(data, speed_hz=DAMPED_SPEED_HZ)
    assert 'parameters.modal_damping_ratio ignored, as ROSS ignores it when the rotor has ' \
           'parameters.alpha/beta' in warnings
    assert rig['damping'] == {'rayleigh_mass_per_s': 8.0501, 'rayleigh_stiffness_s': 1e-5}
    data['parameters'].update(alpha=0.0, beta=0.0)
    rig, warnings = ross_import.ross_to_rig(data, speed_hz=DAMPED_SPEED_HZ)
    assert rig['damping'] == {'rayleigh_mass_per_s': 0.0, 'rayleigh_stiffness_s': 0.0,
                              'modal_damping_ratios': [0.02, 0.03],
                              'modal_default_damping_ratio': 0.0}
    # modal and element damping: ROSS 3.1 keeps neither (alpha M + beta K with both 0)
    for key in [k for k in data if k.startswith('ShaftElement')]:
        data[key].update(alpha=1.0, beta=2e-6)
    rig, warnings = ross_import.ross_to_rig(data, speed_hz=DAMPED_SPEED_HZ)
    assert rig['damping'] == {'rayleigh_mass_per_s': 0.0, 'rayleigh_stiffness_s': 0.0}
    assert any('ROSS 3.1 then uses neither' in w for w in warnings)


def test_modal_damping_with_a_table_not_at_standstill_is_refused():
    data = tomllib.loads((ROSS3 / 'stepped_hollow.toml').read_text())
    data['parameters']['modal_damping_ratio'] = [0.02]
    with pytest.raises(ross_import.RossImportError,
                       match=r'^parameters.modal_damping_ratio: ROSS builds modal damping from '
                             r'the modes at standstill, with the bearings at speed 0, but '
                             r"'Journal 0' \(node 2\) is tabulated from 100 rad/s only"):
        ross_import.ross_to_rig(data)
    rig, _warnings = _import3('stepped_hollow.toml')   # and a rig file saying so
    rig['damping'] = {'modal_damping_ratios': [0.02]}
    with pytest.raises(ConfigError, match=r'^damping.modal_damping_ratios: the modes are those '
                                          r'at standstill, but bearings\[0\] \(.Journal 0.\) '
                                          r'has no coefficients at 0 Hz'):
        rig_from_dict(rig)


@pytest.mark.parametrize('damping, message', [
    ({'modal_damping_ratios': [0.02, 1.5]},
     r'^damping.modal_damping_ratios\[1\]: 1.5 is out of range \(must be <= 1.0\)'),
    ({'modal_damping_ratios': [-0.1]},
     r'^damping.modal_damping_ratios\[0\]: -0.1 is out of range \(must be >= 0.0\)'),
    ({'modal_default_damping_ratio': 2.0},
     r'^damping.modal_default_damping_ratio: 2.0 is out of range \(must be <= 1.0\)'),
    ({'modal_damping_ratios': [0.02], 'rayleigh_mass_per_s': 1.0},
     r'^damping.modal_damping_ratios: give Rayleigh \(rayleigh_\*\) or modal \(modal_\*\) '
     r'damping, not both$'),
])
def test_modal_damping_fields_are_checked(damping, message):
    rig, _warnings = _import3('modal.toml')
    with pytest.raises(ConfigError, match=message):
        rig_from_dict(dict(rig, damping=damping))
    with pytest.raises(ConfigError):   # built in code, as loaded
        Damping(**damping)


def test_modal_damping_matrix_gives_each_mode_its_ratio():
    """Phi' C Phi = diag(2 zeta w) on M-normalised modes; rigid modes (< 1 rpm) undamped."""
    m = np.diag([2.0, 1.0, 3.0])
    k = np.array([[0.0, 0.0, 0.0], [0.0, 4e4, -1e4], [0.0, -1e4, 9e4]])   # DOF 0 is free
    c = assembly.modal_damping_matrix(m, k, ratios=[0.1], default_ratio=0.03)
    w2, phi = scipy.linalg.eigh(k, m)
    np.testing.assert_allclose(phi.T @ c @ phi,
                               np.diag(2 * np.array([0.0, 0.1, 0.03]) * np.sqrt(np.abs(w2))),
                               atol=1e-9)
    np.testing.assert_allclose(c, c.T, atol=1e-9)
    # cross-coupled (non-symmetric K, real modes): each mode is one of M^-1 C's, 2 zeta w
    k[1, 2], k[2, 1] = -2e4, 0.0
    c = assembly.modal_damping_matrix(m, k, ratios=[0.1, 0.2])
    w2, phi = scipy.linalg.eig(k, m)
    w2, phi = w2.real, phi.real
    for zeta, i in zip([0.0, 0.1, 0.2], np.argsort(w2)):
        np.testing.assert_allclose(np.linalg.solve(m, c @ phi[:, i]),
                                   2 * zeta * np.sqrt(abs(w2[i])) * phi[:, i], atol=1e-9)


def test_rotor_rayleigh_overrides_element_damping_as_in_ross():
    data = tomllib.loads((ROSS3 / 'damped.toml').read_text())
    for key in [k for k in data if k.startswith('ShaftElement')]:
        data[key].update(alpha=1.0, beta=2e-6)
    rig, warnings = ross_import.ross_to_rig(data, speed_hz=DAMPED_SPEED_HZ)
    assert rig['damping'] == {'rayleigh_mass_per_s': 8.0501, 'rayleigh_stiffness_s': 1e-5}
    assert any(w.startswith('shaft elements: alpha/beta (element damping) ignored')
               for w in warnings)


def test_json_with_nulls_imports_as_the_toml():
    """Unset fields, null in ROSS's JSON, carry nothing: nothing is warned."""
    source = json.loads((ROSS3 / 'damped.json').read_text())
    assert source['BearingElement_Bearing 0']['speed'] is None   # the nulls are there
    assert source['BearingElement_Bearing 0']['radial_clearance'] is None
    from_json, warnings = _import3('damped.json')
    from_toml, _warnings = _import3('damped.toml')
    assert from_json == from_toml
    assert [w for w in warnings if 'unbalance' not in w] == []


def test_unknown_field_is_warned_once_where_it_holds_something():
    data = tomllib.loads((ROSS3 / 'compressor.toml').read_text())
    seals = [k for k in data if k.startswith('SealElement')]
    for key in seals:
        data[key]['radial_clearance'] = 2e-4
    data['BearingElement_Bearing 0']['radial_clearance'] = None   # JSON null: nothing
    data['BearingElement_Bearing 13']['swirl'] = []               # empty: nothing
    data['parameters']['speed_profile'] = 'ramp'
    _rig, warnings = ross_import.ross_to_rig(data)
    unknown = [w for w in warnings if 'not carried over' in w]
    assert unknown == [
        "parameters: field 'speed_profile' is not carried over",
        f"field 'radial_clearance' is not carried over ({len(seals)} elements: "
        f'{", ".join(seals[:3])}, ...)']


def test_cli_prints_the_warnings_gathered_before_an_error(tmp_path, capsys):
    data = tomllib.loads((ROSS3 / 'magnetic.toml').read_text())
    data['ShaftElement_Shaft Element 0']['temperature'] = 300.0
    path = _write(tmp_path, json.dumps(data), 'rotor.json')
    assert cli.main(['import-ross', str(path), '--out', str(tmp_path / 'r.yaml')]) == 2
    err = capsys.readouterr().err
    assert ("import-ross: warning: ShaftElement_Shaft Element 0: field 'temperature' is not "
            'carried over') in err
    assert 'BearingElement_Magnetic 0: a magnetic bearing' in err
    assert not (tmp_path / 'r.yaml').exists()


@pytest.mark.parametrize('points', [3, 6])
def test_pchip_bearing_is_scipy_pchip_through_the_points(points):
    import scipy.interpolate
    speeds = [10.0 * (i + 1) ** 1.5 for i in range(points)]
    kxx = [1e6 * (1.0 + 0.5 * math.sin(i)) for i in range(points)]
    bearing = Bearing(node=1, speed_hz=tuple(speeds), kxx_n_per_m=tuple(kxx),
                      cxx_n_s_per_m=(5.0,), interpolation='pchip')
    mid = 0.3 * speeds[0] + 0.7 * speeds[1]
    assert bearing.coefficients_at(mid)[0][0, 0] == pytest.approx(
        float(scipy.interpolate.PchipInterpolator(speeds, kxx)(mid)), rel=1e-14)
    assert bearing.coefficients_at(mid)[0][0, 0] != pytest.approx(
        float(np.interp(mid, speeds, kxx)), rel=1e-6)   # not linear between the points
    assert [bearing.coefficients_at(s)[0][0, 0] for s in speeds] == pytest.approx(kxx,
                                                                                  rel=1e-14)
    two = Bearing(node=1, speed_hz=(10.0, 20.0), kxx_n_per_m=(1.0, 3.0), cxx_n_s_per_m=(0.0,),
                  interpolation='pchip')
    assert two.coefficients_at(12.5)[0][0, 0] == 1.5   # ROSS: linear through two points
