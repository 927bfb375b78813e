# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Strict JSON for every file and stdout the project writes.

Python's `json` writes NaN and Infinity by default, which is not JSON (RFC 8259):
`JSON.parse`, `jq` and most strict parsers reject the whole document. Decision: a number
that is not finite is written as ``null`` (an absent value: "not located", "not judged"),
numpy scalars and arrays as plain numbers and lists, and the encoder runs with
``allow_nan=False`` so that anything missed raises instead of writing invalid JSON.
"""

import json
import math
import os
from pathlib import Path

import numpy as np


def plain(obj):
    """Return `obj` with numpy types as Python ones and non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj, **kwargs) -> str:
    """Return strict JSON text of `obj` (`plain` first; ``allow_nan=False``)."""
    return json.dumps(plain(obj), allow_nan=False, **kwargs)


def write(path, obj, indent=None) -> Path:
    """
    Write `obj` as strict JSON to `path` atomically; return the path.

    `write_text` of `dumps(obj)`: a reader (or a crash, a power cut) never sees a
    half-written file, only the old content or the new one.
    """
    return write_text(path, dumps(obj, indent=indent) + '\n')


def write_text(path, text: str) -> Path:
    """
    Write `text` to `path` atomically; return the path.

    A temporary file beside it is written, flushed, fsynced and renamed over `path`, and the
    directory is fsynced: the old content or the new one, never a mix (a temporary file
    ``.<name>.<pid>.tmp`` is left only by a process killed while writing).
    """
    path = Path(path)
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    try:
        with open(tmp, 'w', encoding='utf-8') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(path)
        _fsync_directory(path.parent)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _fsync_directory(directory: Path) -> None:
    """Make a rename in `directory` durable (POSIX; a no-op where directories cannot open)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
