# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Locate the package's data files (``config/``; ``launch/`` where installed by colcon).

One lookup (`share_dir`), three layouts, first found wins:

* ament index (``colcon build``, or ``pip install`` with ``AMENT_PREFIX_PATH`` naming the
  prefix): the package is registered and its files are under
  ``<prefix>/share/rotor_crack_monitor``;
* installed package (a wheel or ``pip install .``; no environment variable needed): the copy
  of ``config/`` that setup.py puts inside the package, ``rotor_crack_monitor/data/config``,
  found with ``importlib.resources``;
* source tree (``pip install -e .``, which installs no data files): the directory above the
  ``rotor_crack_monitor`` package, when it contains ``config/``.
"""

import pathlib

PACKAGE_NAME = 'rotor_crack_monitor'
# The folder inside the package that holds the packaged copy of config/ (setup.py).
PACKAGE_DATA_DIR = 'data'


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


def package_data_dir():
    """
    Return the data directory inside the installed package (holding ``config/``), or None.

    :return: ``pathlib.Path`` of ``rotor_crack_monitor/data`` when it has ``config/``; None
        in the source tree (nothing is copied there) or when the package is not on a file
        system (a zip: the files could not be opened by path).
    """
    from importlib import resources

    data = resources.files(PACKAGE_NAME) / PACKAGE_DATA_DIR
    if isinstance(data, pathlib.Path) and (data / 'config').is_dir():
        return data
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
    Return the directory that holds ``config/`` for this package (module docstring).

    The ament index's share directory when the package is registered there, else the data
    directory inside the installed package, else the source tree root.

    :return: ``pathlib.Path`` of the share directory.
    :raises DataFileNotFoundError: when none of them exists.
    """
    installed = _installed_share_dir()
    if installed is not None and installed.is_dir():
        return installed
    for found in (package_data_dir(), source_root()):
        if found is not None:
            return found
    package = pathlib.Path(__file__).resolve().parent
    raise DataFileNotFoundError(
        f'cannot find the {PACKAGE_NAME} data files: the package is not registered in the '
        f'ament index (AMENT_PREFIX_PATH), and neither {package / PACKAGE_DATA_DIR / "config"} '
        f'(an installed package) nor {package.parent / "config"} (the source tree) exists')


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
