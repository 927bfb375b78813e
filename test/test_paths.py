# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Locating config/ in the source tree and in an installed (ament-indexed) prefix."""

import pathlib

import pytest

from rotor_crack_monitor import paths

SOURCE_ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_source_tree_is_found_for_an_editable_install(monkeypatch):
    monkeypatch.setenv('AMENT_PREFIX_PATH', '/nonexistent-prefix')
    assert paths.share_dir() == SOURCE_ROOT
    assert paths.config_path('rig.yaml') == SOURCE_ROOT / 'config' / 'rig.yaml'


def test_works_without_ament_prefix_path(monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert paths.share_dir() == SOURCE_ROOT


def test_installed_share_dir_wins(tmp_path, monkeypatch):
    marker = tmp_path / 'share' / 'ament_index' / 'resource_index' / 'packages'
    marker.mkdir(parents=True)
    (marker / 'rotor_crack_monitor').write_text('')
    config = tmp_path / 'share' / 'rotor_crack_monitor' / 'config'
    config.mkdir(parents=True)
    (config / 'rig.yaml').write_text('rig: {}\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert paths.share_dir() == tmp_path / 'share' / 'rotor_crack_monitor'
    assert paths.config_path('rig.yaml') == config / 'rig.yaml'


def test_missing_and_bad_names():
    with pytest.raises(paths.DataFileNotFoundError, match="'nope.yaml' not found.*rig.yaml"):
        paths.config_path('nope.yaml')
    for bad in ('../setup.py', '/etc/passwd', ''):
        with pytest.raises(ValueError, match='relative path'):
            paths.config_path(bad)


def test_nothing_found(monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    monkeypatch.setattr(paths, 'source_root', lambda: None)
    with pytest.raises(FileNotFoundError, match='AMENT_PREFIX_PATH'):
        paths.share_dir()
