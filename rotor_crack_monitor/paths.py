# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Locate the package's data files (``config/``, ``launch/``).

Two layouts are supported:

* installed (``colcon build``, or a non-editable ``pip install .`` with
  ``AMENT_PREFIX_PATH`` naming the prefix): the package is registered in the ament index and
  its files are under ``<prefix>/share/rotor_crack_monitor``;
* source tree (``pip install -e .``, which installs no data files): the directory above the
  ``rotor_crack_monitor`` package, when it contains ``config/``.
"""

import pathlib

PACKAGE_NAME = 'rotor_crack_monitor'


class DataFileNotFoundError(FileNotFoundError):
    """A data file (or the share directory holding it) cannot be found."""


def _installed_share_dir():
    """Return the ament-index share dir, or None when the package is not registered."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return pathlib.Path(get_package_share_directory(PACKAGE_NAME))
    except (LookupError, OSError, ValueError):
        # PackageNotFoundError is a KeyError; an unset AMENT_PREFIX_PATH raises OSError.
        return None


def source_root():
    """
    Return the source tree root (the directory holding ``config/``), or None.

    :return: ``pathlib.Path`` of the parent of the package directory if it has ``config/``.
    """
    root = pathlib.Path(__file__).resolve().parent.parent
    if (root / 'config').is_dir():
        return root
    return None


def share_dir():
    """
    Return the directory that holds ``config/`` (and ``launch/``) for this package.

    The installed share directory wins when the package is registered in the ament index;
    otherwise the source tree root is used.

    :return: ``pathlib.Path`` of the share directory.
    :raises DataFileNotFoundError: when neither location exists.
    """
    installed = _installed_share_dir()
    if installed is not None and installed.is_dir():
        return installed
    root = source_root()
    if root is not None:
        return root
    missing = pathlib.Path(__file__).resolve().parent.parent / 'config'
    raise DataFileNotFoundError(
        f'cannot find the {PACKAGE_NAME} data files: the package is not registered in the '
        'ament index (is AMENT_PREFIX_PATH set to the install prefix?) and '
        f'{missing} does not exist')


def config_path(name):
    """
    Return the path of a file under the package's ``config/`` directory.

    :param name: file name relative to ``config/``, e.g. ``'rig.yaml'``.
    :return: ``pathlib.Path`` of an existing file.
    :raises ValueError: when the name is not a relative path inside ``config/``.
    :raises DataFileNotFoundError: when the file does not exist.
    """
    rel = pathlib.PurePosixPath(name)
    if rel.is_absolute() or '..' in rel.parts or not rel.parts:
        raise ValueError(f'config name must be a relative path inside config/: {name!r}')
    config_dir = share_dir() / 'config'
    path = config_dir / rel
    if not path.is_file():
        available = sorted(p.name for p in config_dir.glob('*')) if config_dir.is_dir() else []
        raise DataFileNotFoundError(
            f'config file {name!r} not found in {config_dir} '
            f'(available: {", ".join(available) or "none"})')
    return path


# The packaged rotors, each with the simulation and monitor settings made for it (file names
# under config/): `demo --rig NAME`, `bench scale`.
PACKAGED_RIGS = {
    'paper': ('rig.yaml', 'simulation.yaml', 'monitor.yaml'),
    'compressor': ('compressor.yaml', 'compressor_simulation.yaml', 'compressor_monitor.yaml'),
}


def packaged_rig_files(name):
    """Return the (rig, simulation, monitor) config paths of packaged rotor `name`."""
    if name not in PACKAGED_RIGS:
        raise ValueError(f'unknown packaged rig {name!r} (known: {", ".join(PACKAGED_RIGS)})')
    return tuple(config_path(f) for f in PACKAGED_RIGS[name])
