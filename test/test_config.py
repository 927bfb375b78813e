# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Strict loading of the rig configuration: bad files name the offending key."""

import copy

import numpy as np
import pytest
import yaml

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import default_rig_path
from rotor_crack_monitor.core.model.config import FormatUpgradeWarning
from rotor_crack_monitor.core.model.config import load_rig


@pytest.fixture
def rig_dict():
    return yaml.safe_load(default_rig_path().read_text())


def write(tmp_path, data):
    path = tmp_path / 'rig.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_default_rig_has_the_papers_numbers():
    rig = load_rig()
    assert rig.shaft.n_elements == 31 and rig.shaft.n_nodes == 32
    assert rig.shaft.length_m == pytest.approx(0.6914)
    steel = rig.materials['steel']
    assert steel.youngs_modulus_pa == pytest.approx(201.1e9)  # YAML 1.1 '201.1e9'
    assert rig.exciter.node == 12
    assert [b.stiffness_n_per_m for b in rig.bearings] == [3.4e6, 3.4e6]
    assert len(rig.probes) == 3


def test_the_first_rig_form_loads_as_the_same_rig(tmp_path):
    """Rig files, bags and baselines written before the general description still load."""
    legacy = {'rig': {
        'material': {'youngs_modulus_pa': 201.1e9, 'poisson_ratio': 0.3,
                     'density_kg_per_m3': 7850.0},
        'shaft': {'length_m': 0.6914, 'diameter_m': 0.015875, 'n_elements': 31,
                  'shear_deformation': True},
        'disk': {'node': 20, 'outer_diameter_m': 0.127, 'thickness_m': 0.031,
                 'unbalance_eccentricity_m': 1e-3, 'unbalance_phase_rad': 0.0},
        'bearings': [{'node': 8, 'stiffness_n_per_m': 3.4e6, 'damping_n_s_per_m': 10.0},
                     {'node': 32, 'stiffness_n_per_m': 3.4e6, 'damping_n_s_per_m': 10.0}],
        'amb': {'node': 12},
        'probes': [{'name': 'bearing_1', 'node': 9}, {'name': 'amb', 'node': 12},
                   {'name': 'bearing_2', 'node': 31}],
        'speed_hz': 27.0, 'gravity_m_per_s2': 9.81}}
    with pytest.warns(FormatUpgradeWarning, match='first rig form'):   # never silently
        assert load_rig(write(tmp_path, legacy)) == load_rig()
    with pytest.raises(ConfigError, match='shaft.colour_m'):
        legacy['rig']['shaft']['colour_m'] = 1.0
        load_rig(write(tmp_path, legacy))


def mutate(data, path, value):
    """Set data[path...] = value (path: keys and list indices); value None deletes."""
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node[key]
    if value is None:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


TABLE = {'node': 8, 'speed_hz': [30.0, 50.0], 'kxx_n_per_m': [1e6, 2e6],
         'kyy_n_per_m': [1e6, 2e6], 'kxy_n_per_m': [1e5]}


def test_a_key_given_twice_is_refused_naming_the_key_and_both_lines(tmp_path):
    """A plain PyYAML load keeps the last value: the rig would run at the second speed."""
    text = default_rig_path().read_text()
    lines = text.splitlines()
    i = next(n for n, line in enumerate(lines) if line.strip().startswith('speed_hz:'))
    lines.insert(i + 1, lines[i].replace('27.0', '54.0'))
    path = tmp_path / 'rig.yaml'
    path.write_text('\n'.join(lines) + '\n')
    assert yaml.safe_load(path.read_text())['rig']['speed_hz'] == 54.0   # what it did
    with pytest.raises(ConfigError, match=rf'rig\.yaml: not valid YAML \(line {i + 2}, column '
                                          rf"\d+: duplicate key 'speed_hz' \(first at line "
                                          rf'{i + 1}\)\)'):
        load_rig(path)
    path.write_text('rig: {speed_hz: 27.0, speed_hz: 27.0}\n')   # even with equal values
    with pytest.raises(ConfigError, match="duplicate key 'speed_hz'"):
        load_rig(path)


def test_a_merge_key_override_is_not_a_duplicate(tmp_path):
    path = tmp_path / 'm.yaml'
    path.write_text('base: &b {x: 1, y: 2}\nmine:\n  <<: *b\n  x: 3\n')
    assert config_mod.parse_yaml(path) == {'base': {'x': 1, 'y': 2}, 'mine': {'x': 3, 'y': 2}}


def test_an_oversize_file_is_refused_unparsed(tmp_path, monkeypatch):
    path = tmp_path / 'big.yaml'
    path.write_bytes(b'#' * config_mod.MAX_CONFIG_BYTES + b'\n')   # one comment line
    monkeypatch.setattr(yaml, 'load', lambda *a, **k: pytest.fail('parsed'))
    with pytest.raises(ConfigError, match=r'big\.yaml: more than 1048576 bytes'):
        load_rig(path)
    with pytest.raises(ConfigError, match=r'more than 1048576 bytes'):
        load_rig('/dev/zero')   # endless: read up to the bound only


@pytest.mark.parametrize('content, message', [
    (b'rig: \xff\xfe\n', r'not UTF-8 text \(byte 5: invalid start byte\)'),
    (b'[' * 3000 + b']' * 3000, 'not valid YAML'),   # nesting deeper than the parser's stack
    (b'rig:\n\t speed_hz: 1\n', r'not valid YAML \(line 2, column 1: .*token'),
])
def test_undecodable_or_unparsable_files_are_one_line_errors(tmp_path, content, message):
    path = tmp_path / 'x.yaml'
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message) as exc:
        load_rig(path)
    assert '\n' not in str(exc.value) and str(path) in str(exc.value)


@pytest.mark.parametrize('path, value, key_in_message', [
    (('rig', 'shaft', 'colour_m'), 3.0, 'shaft.colour_m'),                          # unknown key
    (('rig', 'shaft', 'sections', 0, 'n_elements'), 31.5, 'sections[0].n_elements'),  # type
    (('rig', 'shaft', 'sections', 0, 'length_m'), -0.1, 'sections[0].length_m'),    # negative
    (('rig', 'shaft', 'sections', 0, 'inner_diameter_m'), 0.02,
     'sections[0].inner_diameter_m'),                                               # bore > od
    (('rig', 'shaft', 'sections', 0, 'material'), 'brass', 'sections[0].material'),
    (('rig', 'materials', 'steel', 'density_kg_per_m3'), 'steel', 'density_kg_per_m3'),
    (('rig', 'bearings', 1, 'stiffness_n_per_m'), -3.4e6, 'bearings[1].stiffness_n_per_m'),
    (('rig', 'bearings', 1, 'kxy_n_per_m'), [1.0], 'bearings[1].stiffness_n_per_m'),  # both
    (('rig', 'bearings', 1), dict(TABLE, kxy_n_per_m=[1.0, 2.0, 3.0]),
     'bearings[1].kxy_n_per_m'),                                                    # length
    (('rig', 'bearings', 1), dict(TABLE, speed_hz=[50.0, 10.0]), 'bearings[1].speed_hz'),
    (('rig', 'bearings', 1), TABLE, 'speed_hz: 27 Hz is outside'),                  # table
    (('rig', 'disks', 0, 'node'), 33, 'disks[0].node'),                             # off shaft
    (('rig', 'disks', 0, 'mass_kg'), 3.0, 'disks[0]'),                              # two forms
    (('rig', 'disks', 0, 'thickness_m'), None, 'disks[0].thickness_m'),             # missing
    (('rig', 'probes', 2, 'node'), 0, 'probes[2].node'),                            # off shaft
    (('rig', 'probes', 2, 'angles_deg'), [45.0, 225.0], 'probes[2].angles_deg'),    # parallel
    (('rig', 'probes'), [], 'probes: at least one pair'),                         # none
    (('rig', 'exciters', 0, 'node'), 40, 'exciters[0].node'),
    (('rig', 'exciters'), [{'node': 12}, {'node': 14}], 'exciters[1].name'),      # both 'amb'
    (('rig', 'exciters'), [{'name': 'amb', 'node': 12}, {'name': 'shaker', 'node': 40}],
     'exciters[1].node'),                                                           # off shaft
    (('rig', 'materials', 'steel', 'poisson_ratio'), 0.7, 'poisson_ratio'),         # impossible
])
def test_bad_values_raise_config_error_naming_the_key(tmp_path, rig_dict, path, value,
                                                      key_in_message):
    with pytest.raises(ConfigError) as info:
        load_rig(write(tmp_path, mutate(rig_dict, path, value)))
    assert key_in_message in str(info.value)
    assert isinstance(info.value, ValueError)  # the CLI maps it to exit code 2


def test_several_exciters_load_in_order_and_duplicate_names_are_refused(tmp_path, rig_dict):
    two = mutate(rig_dict, ('rig', 'exciters'), [{'name': 'amb', 'node': 12},
                                                 {'name': 'shaker', 'node': 20}])
    rig = load_rig(write(tmp_path, two))
    assert [(e.name, e.node) for e in rig.exciters] == [('amb', 12), ('shaker', 20)]
    assert rig.exciter.name == 'amb' and rig.n_force_pairs == 2
    assert load_rig(write(tmp_path, mutate(rig_dict, ('rig', 'exciters'), []))).n_force_pairs == 1
    same = mutate(rig_dict, ('rig', 'exciters'), [{'name': 'a', 'node': 12},
                                                  {'name': 'b', 'node': 20},
                                                  {'name': 'a', 'node': 25}])
    with pytest.raises(ConfigError, match=r"exciters\[2\]\.name: 'a' is already the name of "
                                          r'exciters\[0\]'):
        load_rig(write(tmp_path, same))


def test_unreadable_or_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match='cannot read'):
        load_rig(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('rig: [unclosed\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_rig(bad)
    other = tmp_path / 'other.yaml'
    other.write_text('not_rig: {}\n')
    with pytest.raises(ConfigError, match="missing section 'rig'"):
        load_rig(other)


@pytest.mark.parametrize('path, value, key_in_message', [
    (('rig', 'shaft', 'sections', 0, 'taper_m'), 0.1, 'sections[0].taper_m'),      # unknown
    (('rig', 'shaft', 'sections', 0, 'length_m'), -0.5, 'sections[0].length_m'),   # negative
    (('rig', 'probes', 1, 'node'), 40, 'probes[1].node'),                          # no node
    (('rig', 'bearings', 0), {'node': 8, 'speed_hz': [50.0, 80.0], 'kxx_n_per_m': [1e6, 2e6]},
     'speed_hz: 27 Hz is outside the speed_hz table of bearings[0]'),              # table
])
def test_a_bad_rotor_file_is_exit_2_naming_the_field(tmp_path, rig_dict, capsys, path, value,
                                                     key_in_message):
    from rotor_crack_monitor import cli
    rc = cli.main(['campbell', '--config', str(write(tmp_path, mutate(rig_dict, path, value))),
                   '--out', str(tmp_path / 'out'), '--no-plots'])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith('error: ') and key_in_message in err and 'Traceback' not in err


def test_a_bearing_scaled_in_stiffness_scales_k_only():
    rig = load_rig()
    short = rig.bearings[0]
    full = rig_from_dict_bearing({'node': 8, 'speed_hz': [20.0, 40.0],
                                  'kxx_n_per_m': [1e6, 3e6], 'kxy_n_per_m': [2e5],
                                  'cxx_n_s_per_m': [50.0]})
    for bearing in (short, full):
        k, c, m = bearing.coefficients_at(27.0)
        k2, c2, m2 = bearing.with_stiffness_scaled(1.1).coefficients_at(27.0)
        np.testing.assert_allclose(k2, 1.1 * k, rtol=1e-15)
        assert np.array_equal(c2, c) and np.array_equal(m2, m)
    # between the table points: linear, kxx(27) = 1e6 + 7/20 * 2e6
    assert full.coefficients_at(27.0)[0][0, 0] == pytest.approx(1.7e6, rel=1e-15)


def rig_from_dict_bearing(data):
    from rotor_crack_monitor.core.model.config import Bearing
    from rotor_crack_monitor.core.model.config import from_dict
    return from_dict(Bearing, data, 'bearings[0]')
