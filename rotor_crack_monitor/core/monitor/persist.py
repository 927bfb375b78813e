# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The localiser's state file: what a restart needs to resume the judge. No ROS.

A localiser killed mid-run (crash, update, power) loses its evidence: the ERROR streak, the
windows averaged for the location, the baseline learning progress. With a state file it
resumes them: the judge's state (`Judge.state`: mode, streak, location evidence, learning
windows, the baseline learned online) is written after the windows are judged and read
back at start-up (`Judge.restore`). Decisions:

- **Strict JSON with a format, a version and a content digest** (``content_sha256``, the
  baseline files' `baseline.content_digest`): a file that does not parse, lacks a key, has
  another format version or whose digest differs (truncated, bit flip, edited) is refused
  whole (`StateError`), never half read.
- **Atomic write** (`jsonsafe.write`: a temporary file in the same directory, fsync,
  `os.replace`, fsync of the directory): a process killed while writing leaves the old file
  or the new one, never a mix; a temporary file left by a kill is removed at the next load.
- **Identity** (`identity`): the machine (namespace), the rig and monitor fingerprints a
  baseline is tied to (`baseline.fingerprint`, as SHA-256), the candidates, and the
  baseline in use (a file's content digest, or the seconds to learn online). A state of
  another machine or configuration is refused, naming what differs: its evidence is not
  this machine's.
- **Age**: a state written more than ``max_age_s`` ago (wall clock) is refused: the evidence
  of an hour ago is not the machine now (a crack grows, a load or a temperature changed),
  and a streak resumed across such a gap would raise ERROR from one new window.
"""

from dataclasses import dataclass
import datetime
import hashlib
import json
import math
from pathlib import Path
import typing

import numpy as np

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor.indicators import Indicators

FORMAT = 'rotor_crack_monitor localiser state'
FORMAT_VERSION = 1
MAX_STATE_BYTES = 64 << 20   # the largest state file read [B] (a learned baseline inside)
DIGEST_KEY = baselines.DIGEST_KEY


class StateError(ValueError):
    """A state file that cannot be resumed; the message says why (one line)."""


def config_digest(obj) -> str:
    """Return the SHA-256 (hex) of a plain configuration dict's canonical strict JSON."""
    text = jsonsafe.dumps(obj, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode('utf-8')).hexdigest()


def baseline_digest(baseline) -> typing.Optional[str]:
    """Return the content digest of a baseline (`baseline.content_digest` of its dict)."""
    return None if baseline is None else baselines.content_digest(baseline.to_dict())


def identity(machine: str, rig, monitor, candidates, baseline=None,
             learn_s: float = 0.0) -> dict:
    """
    Return what a state must belong to: machine, configurations, candidates, baseline.

    :param machine: the machine's name (the node's namespace, `nodes.common.machine_id`).
    :param rig: RigConfig; ``monitor``: MonitorConfig (their `baseline.fingerprint`s).
    :param candidates: the bank's candidate nodes (1-based).
    :param baseline: the baseline loaded from a file (None: none or learned online).
    :param learn_s: seconds of windows to learn the baseline from online [s] (0: none).
    """
    rig_fp, mon_fp = baselines.fingerprint(rig, monitor)
    if baseline is not None:
        used = f'file {baseline_digest(baseline)}'
    elif learn_s > 0:
        used = f'learned online from {float(learn_s):g} s'
    else:
        used = 'none'
    return {'machine': str(machine), 'rig_sha256': config_digest(rig_fp),
            'monitor_sha256': config_digest(mon_fp),
            'candidates': [int(q) for q in candidates], 'baseline': used}


_WHAT = {'machine': 'machine', 'rig_sha256': 'rig configuration',
         'monitor_sha256': 'monitor configuration', 'candidates': 'candidates',
         'baseline': 'baseline'}


def identity_differences(stored: dict, want: dict) -> list:
    """Return the texts naming what differs between two identities ([] when none)."""
    out = []
    for key, what in _WHAT.items():
        have, need = stored.get(key), want.get(key)
        if have != need:
            if key.endswith('sha256'):
                out.append(f'{what} (digest {str(have)[:12]} here, {str(need)[:12]} now)')
            else:
                out.append(f'{what} ({have!r} here, {need!r} now)')
    return out


def save_state(path, ident: dict, judge_state: dict, now_s: float) -> Path:
    """
    Write the state file atomically: identity, judge state, time, content digest.

    :param now_s: the wall-clock time of writing, UNIX seconds [s].
    """
    data = {'format': FORMAT, 'format_version': FORMAT_VERSION,
            'written_unix_s': float(now_s),
            'written_utc': datetime.datetime.fromtimestamp(
                float(now_s), datetime.timezone.utc).isoformat(timespec='seconds'),
            'identity': ident, 'judge': judge_state}
    # the canonical text `baseline.content_digest` hashes, made once (a state with hundreds
    # of learning windows is ~1 kB per window: plain and dumps dominate the write)
    body = jsonsafe.dumps(data, sort_keys=True, separators=(',', ':'))
    digest = hashlib.sha256(body.encode('utf-8')).hexdigest()
    return jsonsafe.write_text(path, f'{body[:-1]},"{DIGEST_KEY}":"{digest}"}}\n')


@dataclass
class LoadedState:
    """A state file read and checked: the judge's state and its age [s]."""

    judge: dict
    age_s: float
    written_utc: str


def remove_stale_temporaries(path) -> list:
    """Remove temporary files a killed writer left beside `path`; return their names."""
    path = Path(path)
    gone = []
    for tmp in path.parent.glob(f'.{path.name}.*.tmp'):
        tmp.unlink(missing_ok=True)
        gone.append(tmp.name)
    return gone


def load_state(path, ident: dict, max_age_s: float, now_s: float) -> LoadedState:
    """
    Read and check a state file; `StateError` saying why it cannot be resumed.

    Checked in this order: readable strict JSON of the format and version, the content
    digest, the identity (`identity`: names what differs), the age against `max_age_s` [s]
    (`now_s`: wall clock, UNIX seconds).
    """
    path = Path(path)
    try:
        text = config_mod.read_config_text(path, 'state file', MAX_STATE_BYTES)
    except config_mod.ConfigError as exc:
        raise StateError(str(exc)) from None
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except ValueError as exc:
        raise StateError(f'{path}: not a state file (invalid JSON: {exc})') from None
    if not isinstance(data, dict) or data.get('format') != FORMAT:
        raise StateError(f'{path}: not a localiser state file (no "format": "{FORMAT}")')
    if data.get('format_version') != FORMAT_VERSION:
        raise StateError(f'{path}: state format_version {data.get("format_version")!r}, this '
                         f'version reads {FORMAT_VERSION}')
    if data.get(DIGEST_KEY) != baselines.content_digest(data):
        raise StateError(f'{path}: content digest differs (truncated, damaged or edited)')
    try:
        stored, judge, written = data['identity'], data['judge'], float(data['written_unix_s'])
        stamp = str(data['written_utc'])
    except (KeyError, TypeError, ValueError) as exc:
        raise StateError(f'{path}: malformed state file ({exc!r} missing or wrong)') from None
    if not isinstance(stored, dict) or not isinstance(judge, dict):
        raise StateError(f'{path}: malformed state file (identity or judge not an object)')
    diff = identity_differences(stored, ident)
    if diff:
        raise StateError(f'{path}: state of another machine or configuration (differs in '
                         f'{"; ".join(diff)}); its evidence is not this one\'s')
    age = float(now_s) - written
    if not math.isfinite(age) or age < 0.0:
        raise StateError(f'{path}: written at {stamp}, after now (the clock went back): its '
                         'age is unknown')
    if age > max_age_s:
        raise StateError(f'{path}: written {age:.0f} s ago ({stamp}), more than '
                         f'state_max_age_s = {max_age_s:g} s: evidence that old is not the '
                         'machine now')
    return LoadedState(judge, age, stamp)


def _refuse_constant(name):
    raise ValueError(f'{name} is not JSON')


# -- arrays and windows as JSON -------------------------------------------------------------
def complex_to_json(a) -> list:
    """Return a complex array as nested [re, im] pairs."""
    a = np.asarray(a, complex)
    return np.stack([a.real, a.imag], axis=-1).tolist()


def complex_from_json(data, shape: tuple = None, what: str = 'array') -> np.ndarray:
    """Return the complex array of `complex_to_json` output; StateError if not `shape`."""
    try:
        a = np.asarray(data, float)
    except (TypeError, ValueError):
        raise StateError(f'state: {what} is not an array of numbers') from None
    if a.ndim < 1 or a.shape[-1] != 2 or (shape is not None and a.shape[:-1] != tuple(shape)):
        raise StateError(f'state: {what} has shape {a.shape[:-1]}, expected {shape}')
    if not np.isfinite(a).all():
        raise StateError(f'state: {what} holds non-finite numbers')
    return a[..., 0] + 1j * a[..., 1]


def real_from_json(data, shape: tuple, what: str) -> np.ndarray:
    """Return a finite float array of `shape`; StateError if it is not."""
    try:
        a = np.asarray(data, float)
    except (TypeError, ValueError):
        raise StateError(f'state: {what} is not an array of numbers') from None
    if a.shape != tuple(shape) or not np.isfinite(a).all():
        raise StateError(f'state: {what} has shape {a.shape} or non-finite numbers, expected '
                         f'{tuple(shape)}')
    return a


_PER_CANDIDATE = ('mean_x', 'abs_mean_x', 'mean_abs_x', 'std_x', 'mean_v', 'abs_mean_v',
                  'mean_abs_v', 'std_v', 'offset_x')


def indicators_to_json(ind: Indicators) -> dict:
    """Return one window's `Indicators` as plain JSON (every field; harmonics as pairs)."""
    out = {k: np.asarray(getattr(ind, k), float).tolist() for k in _PER_CANDIDATE}
    out.update(t_start_s=float(ind.t_start_s), t_end_s=float(ind.t_end_s),
               speed_rad_s=float(ind.speed_rad_s), n_samples=int(ind.n_samples),
               revolutions=float(ind.revolutions),
               harmonics_x=complex_to_json(ind.harmonics_x),
               not_ok=[[name, list(kinds)] for name, kinds in ind.not_ok])
    return out


def indicators_from_json(data: dict, n_candidates: int, n_harmonics: int) -> Indicators:
    """Rebuild `indicators_to_json` output for a bank of c candidates and H harmonics."""
    c = int(n_candidates)
    try:
        per = {k: real_from_json(data[k], (c,), k) for k in _PER_CANDIDATE}
        rev = data['revolutions']
        return Indicators(
            t_start_s=float(data['t_start_s']), t_end_s=float(data['t_end_s']),
            speed_rad_s=float(data['speed_rad_s']), n_samples=int(data['n_samples']),
            revolutions=float('nan') if rev is None else float(rev),
            harmonics_x=complex_from_json(data['harmonics_x'], (c, int(n_harmonics)),
                                          'harmonics_x'),
            not_ok=tuple((str(name), tuple(str(k) for k in kinds))
                         for name, kinds in data['not_ok']), **per)
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, StateError):
            raise
        raise StateError(f'state: malformed window ({exc!r} missing or wrong)') from None
