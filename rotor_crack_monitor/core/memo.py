# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Results of pure library calls kept on disk, so that a command does not repeat them.

Used for the observers' pole placement (`observer.design_observer`): a bank of 24-41
observers spends 0.5 s in ``scipy.signal.place_poles``, and importing ``scipy.signal`` costs
0.4-0.6 s of CPU more (it imports scipy.stats, optimize, interpolate), in every command and
node start. The key is a SHA-256 of the call's exact inputs (array bytes, shapes, dtypes and
options) and of the library's version, so a hit returns what the call would return here:
nothing of our own code is cached, only what a library computes from those inputs.

Where: ``$ROTOR_CRACK_MONITOR_CACHE_DIR``, else ``$XDG_CACHE_HOME/rotor_crack_monitor``, else
``~/.cache/rotor_crack_monitor``; ``ROTOR_CRACK_MONITOR_CACHE_DIR=`` (set, empty) turns it off.
Each entry is one ``.npz`` of a few kB, written to a temporary name and renamed (two processes
writing the same entry both write whole files). Anything that goes wrong with the cache (no
home, read-only or full disk, a corrupt or foreign file) makes it a miss: the call is made.
"""

import hashlib
import os
import pathlib
import tempfile
import zipfile

import numpy as np

ENV_DIR = 'ROTOR_CRACK_MONITOR_CACHE_DIR'


def cache_dir():
    """Return the cache directory (pathlib.Path), or None when the cache is turned off."""
    configured = os.environ.get(ENV_DIR)
    if configured is not None:
        return pathlib.Path(configured) if configured else None
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return pathlib.Path(base) / 'rotor_crack_monitor'


def key(kind: str, arrays, options) -> str:
    """Return the hex SHA-256 of `kind`, the arrays' dtype, shape and bytes, and `options`."""
    h = hashlib.sha256(kind.encode())
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f'|{a.dtype.str}{a.shape}|'.encode())
        h.update(a.tobytes())
    h.update(repr(tuple(options)).encode())
    return h.hexdigest()


def _path(kind: str, digest: str):
    root = cache_dir()
    return None if root is None else root / kind / f'{digest}.npz'


def load(kind: str, digest: str, names) -> dict:
    """Return {name: array} of entry `digest`, or None (no entry, cache off, unreadable)."""
    path = _path(kind, digest)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if data.get('key') is None or str(data['key']) != digest:
                return None
            return {n: np.array(data[n]) for n in names}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def store(kind: str, digest: str, **arrays) -> bool:
    """Write entry `digest` atomically; return False when it could not be written."""
    path = _path(kind, digest)
    if path is None:
        return False
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix='.tmp_', suffix='.npz')
        try:
            with os.fdopen(fd, 'wb') as fh:
                np.savez(fh, key=np.array(digest), **arrays)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        return False
    return True
