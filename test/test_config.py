# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Strict loading of the rig configuration: bad files name the offending key."""

import copy

import pytest
import yaml

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import default_rig_path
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
    assert rig.material.youngs_modulus_pa == pytest.approx(201.1e9)  # YAML 1.1 '201.1e9'
    assert rig.amb.node == 12
    assert [b.stiffness_n_per_m for b in rig.bearings] == [3.4e6, 3.4e6]
    assert len(rig.probes) == 3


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


@pytest.mark.parametrize('path, value, key_in_message', [
    (('rig', 'shaft', 'colour_m'), 3.0, 'shaft.colour_m'),                         # unknown key
    (('rig', 'shaft', 'n_elements'), 31.5, 'shaft.n_elements'),                    # wrong type
    (('rig', 'material', 'density_kg_per_m3'), 'steel', 'density_kg_per_m3'),      # wrong type
    (('rig', 'bearings', 1, 'stiffness_n_per_m'), -3.4e6, 'bearings[1].stiffness_n_per_m'),
    (('rig', 'disk', 'node'), 33, 'disk.node'),                                    # off shaft
    (('rig', 'probes', 2, 'node'), 0, 'probes[2].node'),                           # off shaft
    (('rig', 'amb', 'node'), None, 'amb.node'),                                    # missing
    (('rig', 'material', 'poisson_ratio'), 0.7, 'poisson_ratio'),                  # impossible
])
def test_bad_values_raise_config_error_naming_the_key(tmp_path, rig_dict, path, value,
                                                      key_in_message):
    with pytest.raises(ConfigError) as info:
        load_rig(write(tmp_path, mutate(rig_dict, path, value)))
    assert key_in_message in str(info.value)
    assert isinstance(info.value, ValueError)  # the CLI maps it to exit code 2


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
