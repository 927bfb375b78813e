# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Locating config/: the ament index, the installed package's copy, the source tree."""

import os
import pathlib
import shutil
import subprocess
import sys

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
    monkeypatch.setattr(paths, 'package_data_dir', lambda: None)
    with pytest.raises(FileNotFoundError, match='AMENT_PREFIX_PATH.*data/config'):
        paths.share_dir()


def test_source_tree_has_no_package_data_dir():
    assert paths.package_data_dir() is None   # setup.py copies config/ only into a build


_SHARE_DIR = 'from rotor_crack_monitor import paths; print(paths.share_dir())'


def _fake_installed_package(root, with_data):
    """Write a package of paths.py alone under root/site (as a wheel installs it)."""
    package = root / 'site' / 'rotor_crack_monitor'
    package.mkdir(parents=True)
    (package / '__init__.py').write_text('')
    shutil.copy2(pathlib.Path(paths.__file__), package / 'paths.py')
    if with_data:
        (package / 'data' / 'config').mkdir(parents=True)
        (package / 'data' / 'config' / 'rig.yaml').write_text('rig: {}\n')
    return package


@pytest.mark.parametrize('with_data', [True, False])
def test_installed_package_data_is_found_without_ament_prefix_path(tmp_path, with_data):
    """importlib.resources finds the package's data/ with no environment variable set."""
    package = _fake_installed_package(tmp_path, with_data)
    env = {k: v for k, v in os.environ.items() if k not in ('AMENT_PREFIX_PATH', 'PYTHONPATH')}
    env['PYTHONPATH'] = str(tmp_path / 'site')
    out = subprocess.run([sys.executable, '-c', _SHARE_DIR], env=env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=60)
    if with_data:
        assert out.returncode == 0, out.stderr
        assert out.stdout.strip() == str(package / 'data')
    else:   # and the site folder has no config/ above the package either
        assert out.returncode != 0
        assert 'cannot find the rotor_crack_monitor data files' in out.stderr
