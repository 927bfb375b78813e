# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Data-acquisition exports (CSV, NPZ) to a `RigRecord`: the edge where field units end.

A map file (YAML, section ``daq_map``, strict: an unknown key is an error naming it) says
which columns hold what; `load_daq_map` reads it, `read_daq_table` reads the export and
`daq_to_record` converts to the rig streams in SI units (`docs/import_daq.md`):

- time: a time column (``s`` or ``ms``) or a ``sample_rate_hz`` (t = k / rate). A column must
  increase and lie on an even grid (every stamp within GRID_TOLERANCE sample periods of the
  least-squares line through all of them, `even_time_base`); the record gets that grid,
  from 0, so rounded stamps give the exact rate;
- probes: one or more pairs (P, in the rig config's order: y1, y2 | y3, y4 | ...; the paper
  rig's three), each two channels with their mounting angles and unit (``m``, ``um``,
  ``mils``, or ``V`` with ``sensitivity_mv_per_um`` or ``sensitivity_mv_per_mil``), an
  ``offset`` (in the channel unit, e.g. the gap voltage, or ``mean``) subtracted and a
  ``sign`` applied before scaling. Mounting angle convention: degrees in the model's (x, y)
  plane, x horizontal, y vertical up, measured from +y (vertical) towards +x, so a probe at
  angle a reads s = x sin(a) + y cos(a); API 670 probes at +45 and -45 deg give
  s1 = (x + y)/sqrt(2), s2 = (y - x)/sqrt(2). Each pair is solved for (x, y) exactly (any
  two non-parallel directions; `probe_rotation`);
- exciter force: ``fx``, ``fy`` columns in ``N`` (or ``kN``) of the AMB, a list of such
  mappings (one per exciter, in the rig config's order, for a rig with several), or
  ``amb: none`` (zeros for every exciter; the importer says so). Given the rig config
  (`daq_to_record`'s ``rig``), a list of another length is an error;
- shaft: a once-per-revolution keyphasor channel (volts): a pulse is where it crosses
  ``threshold_v`` on the ``edge`` (rising/falling), its time interpolated linearly between
  the two samples. The shaft angle is notch_angle + 2 pi (k + (t - t_k) / (t_k+1 - t_k))
  between pulses k, k+1 (linear; extrapolated with the first/last revolution's speed before
  the first and after the last pulse) and the speed 2 pi / (t_k+1 - t_k) over that
  revolution. Exact for a constant speed; with speed jitter inside a revolution the angle
  error is the integral of the speed's departure from the revolution mean: a 1X speed ripple
  of relative amplitude eps errs by up to 2 eps rad (2 mrad for 0.1 %), and the speed is the
  revolution mean.
"""

import csv
import io
import math
import pathlib

import numpy as np

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import parse_yaml
from rotor_crack_monitor.core.records import RigRecord

LENGTH_UNITS_M = {'m': 1.0, 'mm': 1e-3, 'um': 1e-6, 'mils': 25.4e-6}
FORCE_UNITS_N = {'N': 1.0, 'kN': 1e3}
TIME_UNITS_S = {'s': 1.0, 'ms': 1e-3}
GRID_TOLERANCE = 0.05   # largest distance of a stamp from the even time grid [periods]
MIN_PULSES = 3          # keyphasor pulses needed (two revolutions) [-]
PULSE_INTERVAL_TOLERANCE = 0.5  # interval off the median by more than this fraction [-]


class DaqError(ValueError):
    """A map file or DAQ export is unusable; the message names the file and the problem."""


def _strict(where, mapping, required, optional=()):
    """Return ``mapping`` checked for unknown and missing keys."""
    if not isinstance(mapping, dict):
        raise DaqError(f'{where}: expected a mapping, got {type(mapping).__name__}')
    allowed = set(required) | set(optional)
    for key in mapping:
        if key not in allowed:
            raise DaqError(f'{where}: unknown key {key!r} (allowed: '
                           f'{", ".join(sorted(allowed))})')
    for key in required:
        if key not in mapping:
            raise DaqError(f'{where}: missing key {key!r}')
    return mapping


def _number(where, value, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise DaqError(f'{where}: expected a number, got {value!r}')
    if positive and value <= 0:
        raise DaqError(f'{where}: must be > 0, got {value!r}')
    return float(value)


def _choice(where, value, choices):
    if value not in choices:
        raise DaqError(f'{where}: {value!r} is not one of {", ".join(map(str, choices))}')
    return value


def _column(where, value):
    if not isinstance(value, str) or not value:
        raise DaqError(f'{where}: expected a channel name, got {value!r}')
    return value


def probe_rotation(angles_deg):
    """
    Return the 2x2 matrix R with (x, y) = R (s_a, s_b) for probes at ``angles_deg``.

    Probe at angle a (degrees from +y towards +x) reads s = x sin(a) + y cos(a).

    :raises DaqError: parallel (or anti-parallel) probe directions.
    """
    a = np.radians(np.asarray(angles_deg, dtype=float))
    u = np.column_stack([np.sin(a), np.cos(a)])   # rows: probe directions in (x, y)
    if abs(np.linalg.det(u)) < 1e-6:
        raise DaqError(f'probe angles {list(angles_deg)} deg are parallel: cannot resolve x, y')
    return np.linalg.inv(u)


def load_daq_map(path):
    """
    Read and check a map file (section ``daq_map``); return it as a plain dict.

    :raises DaqError: unreadable or oversize file, invalid YAML or a duplicate key
        (`core.model.config.parse_yaml`), unknown or missing key, bad value (named).
    """
    path = pathlib.Path(path)
    try:
        doc = parse_yaml(path, 'DAQ channel map')
    except ConfigError as exc:
        raise DaqError(str(exc)) from None
    doc = _strict(str(path), doc or {}, ['daq_map'])
    m = _strict(f'{path}: daq_map', doc['daq_map'],
                ['probes', 'amb', 'keyphasor'], ['time', 'sample_rate_hz', 'delimiter'])
    where = f'{path}: daq_map'
    out = {'delimiter': m.get('delimiter', ',')}
    if not isinstance(out['delimiter'], str) or len(out['delimiter']) != 1:
        raise DaqError(f'{where}.delimiter: expected one character, got {out["delimiter"]!r}')
    if ('time' in m) == ('sample_rate_hz' in m):
        raise DaqError(f'{where}: give exactly one of time (a column) and sample_rate_hz')
    if 'time' in m:
        t = _strict(f'{where}.time', m['time'], ['column'], ['unit'])
        out['time'] = {'column': _column(f'{where}.time.column', t['column']),
                       'unit': _choice(f'{where}.time.unit', t.get('unit', 's'),
                                       TIME_UNITS_S)}
    else:
        out['sample_rate_hz'] = _number(f'{where}.sample_rate_hz', m['sample_rate_hz'], True)
    probes = m['probes']
    if not isinstance(probes, list) or len(probes) < 1:
        raise DaqError(f'{where}.probes: expected a list of one or more probe pairs (y1, y2 | '
                       f'y3, y4 | ...), got {probes!r}')
    out['probes'] = []
    for i, pair in enumerate(probes):
        pw = f'{where}.probes[{i}]'
        p = _strict(pw, pair, ['channels', 'angles_deg', 'unit'],
                    ['sensitivity_mv_per_um', 'sensitivity_mv_per_mil', 'offset', 'sign'])
        chans, angles = p['channels'], p['angles_deg']
        if not isinstance(chans, list) or len(chans) != 2:
            raise DaqError(f'{pw}.channels: expected two channel names, got {chans!r}')
        if not isinstance(angles, list) or len(angles) != 2:
            raise DaqError(f'{pw}.angles_deg: expected two angles [deg], got {angles!r}')
        unit = _choice(f'{pw}.unit', p['unit'], list(LENGTH_UNITS_M) + ['V'])
        sens = [k for k in ('sensitivity_mv_per_um', 'sensitivity_mv_per_mil') if k in p]
        if unit == 'V':
            if len(sens) != 1:
                raise DaqError(f'{pw}: unit V needs exactly one of sensitivity_mv_per_um, '
                               'sensitivity_mv_per_mil')
            s = _number(f'{pw}.{sens[0]}', p[sens[0]], True)
            # m per V: (1000 mV/V) / (mV per length unit) * (m per length unit)
            scale = 1000.0 / s * (1e-6 if sens[0] == 'sensitivity_mv_per_um' else 25.4e-6)
        else:
            if sens:
                raise DaqError(f'{pw}.{sens[0]}: only for unit V (unit is {unit})')
            scale = LENGTH_UNITS_M[unit]
        offset = p.get('offset', 0.0)
        if offset != 'mean':
            offset = _number(f'{pw}.offset', offset)
        sign = p.get('sign', 1)
        if sign not in (1, -1) or isinstance(sign, bool):
            raise DaqError(f'{pw}.sign: expected 1 or -1, got {sign!r}')
        out['probes'].append({
            'channels': [_column(f'{pw}.channels', c) for c in chans],
            'angles_deg': [_number(f'{pw}.angles_deg', a) for a in angles],
            'rotation': _rotation(pw, angles), 'scale_m': scale * sign, 'offset': offset,
            'unit': unit})
    amb = m['amb']
    if amb in ('none', None):
        out['amb'] = None
    else:
        listed = isinstance(amb, list)
        if listed and not amb:
            raise DaqError(f'{where}.amb: an empty list; give none for a rig without exciters')
        out['amb'] = []
        for i, a in enumerate(amb if listed else [amb]):
            aw = f'{where}.amb[{i}]' if listed else f'{where}.amb'
            a = _strict(aw, a, ['fx', 'fy'], ['unit'])
            unit = _choice(f'{aw}.unit', a.get('unit', 'N'), FORCE_UNITS_N)
            out['amb'].append({'fx': _column(f'{aw}.fx', a['fx']),
                               'fy': _column(f'{aw}.fy', a['fy']),
                               'scale_n': FORCE_UNITS_N[unit]})
    k = _strict(f'{where}.keyphasor', m['keyphasor'], ['channel', 'threshold_v'],
                ['edge', 'notch_angle_deg'])
    out['keyphasor'] = {
        'channel': _column(f'{where}.keyphasor.channel', k['channel']),
        'threshold_v': _number(f'{where}.keyphasor.threshold_v', k['threshold_v']),
        'edge': _choice(f'{where}.keyphasor.edge', k.get('edge', 'rising'),
                        ('rising', 'falling')),
        'notch_angle_rad': math.radians(_number(f'{where}.keyphasor.notch_angle_deg',
                                                k.get('notch_angle_deg', 0.0)))}
    return out


def _rotation(where, angles):
    try:
        return probe_rotation([_number(f'{where}.angles_deg', a) for a in angles])
    except DaqError as exc:
        raise DaqError(f'{where}: {exc}') from None


def read_daq_table(path, delimiter=','):
    """
    Read a DAQ export into ``{channel name: (n,) float array}``.

    CSV: one header line of channel names (lines starting with ``#`` before it are
    skipped), then one row per sample; empty fields read as NaN (reported by
    `daq_to_record`). NPZ: one 1-D array per channel, all of one length.

    :raises DaqError: unreadable file, unknown extension, ragged rows, non-numeric fields.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise DaqError(f'{path}: no such file')
    suffix = path.suffix.lower()
    if suffix == '.npz':
        try:
            with np.load(path, allow_pickle=False) as z:
                table = {k: np.asarray(z[k], dtype=float) for k in z.files}
        except Exception as exc:  # noqa: B902 - any unreadable archive is bad input
            raise DaqError(f'{path}: cannot read NPZ: {exc}') from None
        lengths = {k: v.shape for k, v in table.items()}
        if any(len(s) != 1 for s in lengths.values()) or len(set(lengths.values())) > 1:
            raise DaqError(f'{path}: NPZ arrays must be 1-D and of one length, got {lengths}')
        return table
    if suffix != '.csv':
        raise DaqError(f'{path}: unknown export type {suffix!r} (use .csv or .npz)')
    try:
        with open(path, newline='', encoding='utf-8') as fh:
            skipped = 0
            header = None
            for line in fh:
                skipped += 1
                if line.strip() and not line.lstrip().startswith('#'):
                    header = next(csv.reader([line], delimiter=delimiter))
                    break
            body = fh.read()
    except OSError as exc:
        raise DaqError(f'{path}: cannot read ({exc.strerror})') from None
    except UnicodeDecodeError as exc:
        raise DaqError(f'{path}: not UTF-8 text (byte {exc.start}: {exc.reason})') from None
    if header is None:
        raise DaqError(f'{path}: no header line of channel names')
    header = [h.strip() for h in header]
    if len(set(header)) != len(header):
        raise DaqError(f'{path}: duplicate channel names in the header {header}')
    try:   # fast path: numpy's parser (NaN written as 'nan' reads as NaN)
        data = np.loadtxt(io.StringIO(body), delimiter=delimiter, dtype=float, ndmin=2)
        if data.shape[1] != len(header):
            raise ValueError('field count')
    except ValueError:   # slow path: find and name the bad line, empty fields read as NaN
        data = _parse_rows(path, body, header, delimiter, skipped)
    if data.shape[0] == 0:
        raise DaqError(f'{path}: no data rows')
    return {name: data[:, j] for j, name in enumerate(header)}


def _parse_rows(path, body, header, delimiter, skipped):
    """Parse CSV rows one by one; empty fields are NaN; name the first bad line."""
    rows = []
    for lineno, row in enumerate(csv.reader(io.StringIO(body), delimiter=delimiter),
                                 skipped + 1):
        if not row:
            continue
        if len(row) != len(header):
            raise DaqError(f'{path}: line {lineno} has {len(row)} fields, the header '
                           f'{len(header)}')
        try:
            rows.append([float(v) if v.strip() else math.nan for v in row])
        except ValueError:
            raise DaqError(f'{path}: line {lineno}: non-numeric field in {row}') from None
    return np.array(rows, dtype=float).reshape(len(rows), len(header))


def _get(table, name, what, source):
    if name not in table:
        raise DaqError(f'{source}: channel {name!r} ({what}) not in the export (has '
                       f'{", ".join(sorted(table))})')
    x = table[name]
    bad = ~np.isfinite(x)
    if bad.any():
        i = int(np.argmax(bad))
        raise DaqError(f'{source}: channel {name!r} ({what}) has a non-finite value '
                       f'({x[i]}) at sample {i}')
    return x


def even_time_base(t, source):
    """
    Return ``(t0 [s], dt [s], departure [-])``: the even grid t0 + k dt the stamps `t` lie on.

    The grid is the least-squares line through every stamp against its index k, so the
    stamps' rounding averages out: stamps rounded to 9 significant digits give the rate to
    ~1e-11 relative (`analyze` needs 1e-9 to find the ratio to the observers' rate), where
    the first and last stamp alone give ~1e-9. `departure` is the largest distance of a stamp
    from the grid in sample periods; above GRID_TOLERANCE the samples are not evenly spaced.
    A missing or repeated sample moves the stamps after it by a whole period, so some stamp
    is at least half a period off any line; rounding moves a stamp by less than its last
    digit (5e-7 s at 9 digits below 1000 s: 1.3 % of a 25.6 kHz period).

    :raises DaqError: fewer than two samples, a step <= 0 (non-monotonic time), or a stamp
        more than GRID_TOLERANCE periods off the grid, naming the sample of the largest
        departure from the median step.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise DaqError(f'{source}: {t.size} samples; need at least 2')
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise DaqError(f'{source}: time not increasing at sample {i} (t = {float(t[i - 1])!r} '
                       f'-> {float(t[i])!r} s)')
    k = np.arange(t.size, dtype=float) - 0.5 * (t.size - 1)   # centred: no cancellation
    t_mid = float(np.mean(t))
    dt = float(np.dot(k, t - t_mid) / np.dot(k, k))
    departure = float(np.max(np.abs(t - t_mid - k * dt)) / dt)
    if departure > GRID_TOLERANCE:
        med = float(np.median(steps))
        i = int(np.argmax(np.abs(steps - med))) + 1
        raise DaqError(f'{source}: uneven time step {float(steps[i - 1])!r} s at sample {i} '
                       f'(t = {float(t[i])!r} s; median step {med!r} s): stamps up to '
                       f'{departure:.3g} sample periods off an even time grid (at most '
                       f'{GRID_TOLERANCE:g}); the observers need evenly spaced samples')
    return t_mid + k[0] * dt, dt, departure


def keyphasor_pulses(t, volts, threshold_v, edge='rising'):
    """
    Return the times [s] where ``volts`` crosses ``threshold_v`` on ``edge``.

    A crossing between samples i and i+1 (v_i < threshold <= v_i+1 for a rising edge) is
    placed by linear interpolation between them.
    """
    v = np.asarray(volts, float) - threshold_v
    if edge == 'falling':
        v = -v
    i = np.nonzero((v[:-1] < 0) & (v[1:] >= 0))[0]
    frac = -v[i] / (v[i + 1] - v[i])
    return t[i] + frac * (t[i + 1] - t[i])


def keyphasor_angle(t, pulses, notch_angle_rad=0.0, source='keyphasor'):
    """
    Return (shaft angle [rad], speed [rad/s]) at times ``t`` from keyphasor pulse times.

    The angle is notch_angle_rad + 2 pi k at pulse k, linear in between (and extrapolated
    with the first and last revolution's speed); the speed is 2 pi over each revolution's
    duration (the derivative of that angle).

    :raises DaqError: fewer than MIN_PULSES pulses, or a revolution whose duration is off
        the median by more than PULSE_INTERVAL_TOLERANCE (a missed or a spurious pulse).
    """
    pulses = np.asarray(pulses, float)
    if pulses.size < MIN_PULSES:
        raise DaqError(f'{source}: {pulses.size} keyphasor pulses found; need at least '
                       f'{MIN_PULSES} (check the channel, threshold_v and edge)')
    rev = np.diff(pulses)
    med = float(np.median(rev))
    bad = np.abs(rev - med) > PULSE_INTERVAL_TOLERANCE * med
    if bad.any():
        i = int(np.argmax(bad))
        kind = 'missed' if rev[i] > med else 'spurious'
        raise DaqError(f'{source}: keyphasor revolution of {rev[i]!r} s between pulses at '
                       f'{pulses[i]!r} and {pulses[i + 1]!r} s (median {med!r} s): a {kind} '
                       'pulse? check threshold_v and edge')
    k = np.arange(pulses.size, dtype=float)
    # index of the revolution each sample falls in, clipped to the first/last one
    j = np.clip(np.searchsorted(pulses, t, side='right') - 1, 0, pulses.size - 2)
    frac = (t - pulses[j]) / rev[j]
    angle = notch_angle_rad + 2.0 * np.pi * (k[j] + frac)
    speed = 2.0 * np.pi / rev[j]
    return angle, speed


def daq_to_record(table, daq_map, source='export', rig=None):
    """
    Convert a DAQ table (`read_daq_table`) with its map (`load_daq_map`) to a `RigRecord`.

    :param rig: the rig config the export was taken on (`RigConfig`), or None: its exciters
        fix the force pairs (``amb: none`` gives that many zero pairs; a map with another
        number of exciters is an error) and its probe pairs the probe channels (a map with
        another number of pairs is an error). None: the map's pairs (one for ``none``).
    :return: (record, notes): notes is a list of str (e.g. AMB force set to zero).
    :raises DaqError: a missing channel, NaN, bad time base, too few keyphasor pulses, a
        force or probe map that does not match the rig's exciters or probe pairs.
    """
    if rig is not None and len(daq_map['probes']) != rig.n_probe_pairs:
        raise DaqError(f'{source}: the map gives {len(daq_map["probes"])} probe pair(s) '
                       f'(daq_map.probes), the rig config has {rig.n_probe_pairs} (one '
                       'mapping per probe pair, in its order)')
    pairs = None if rig is None else rig.n_force_pairs
    mapped = daq_map['amb']
    if pairs is not None and mapped is not None and len(mapped) != pairs:
        raise DaqError(f'{source}: the map gives the force of {len(mapped)} exciter(s) '
                       f'(daq_map.amb), the rig config has {len(rig.exciters)} (one fx, fy '
                       'mapping per exciter, in its order)')
    notes = []
    lengths = {v.shape[0] for v in table.values()}
    n = lengths.pop() if len(lengths) == 1 else None
    if n is None:
        raise DaqError(f'{source}: channels of different lengths')
    if 'time' in daq_map:
        tm = daq_map['time']
        stamps = _get(table, tm['column'], 'time', source) * TIME_UNITS_S[tm['unit']]
        _t0, dt, departure = even_time_base(stamps, source)
        if stamps[0] != 0.0:
            notes.append(f'time shifted by {-stamps[0]!r} s to start at 0 (bag times are '
                         '>= 0)')
        notes.append(f'time stamps replaced by the even grid k / {1.0 / dt!r} Hz fitted to '
                     f'all of them (least squares; largest departure {departure:.2g} sample '
                     'periods)')
    else:
        dt = 1.0 / daq_map['sample_rate_hz']
    t = np.arange(n) * dt
    rate = 1.0 / dt
    probes = np.empty((n, 2 * len(daq_map['probes'])))   # y1..y{2P}
    for i, pair in enumerate(daq_map['probes']):
        raw = []
        for c, name in enumerate(pair['channels']):
            x = _get(table, name, f'probe pair {i + 1} channel {c + 1}', source)
            off = float(np.mean(x)) if pair['offset'] == 'mean' else pair['offset']
            raw.append((x - off) * pair['scale_m'])
        probes[:, 2 * i:2 * i + 2] = np.column_stack(raw) @ pair['rotation'].T
    if mapped is None:
        force = np.zeros((n, 2 * (pairs or 1)))
        notes.append('amb: none: AMB force fx, fy written as zeros (no AMB excitation known '
                     'to the observers)')
    else:
        force = np.column_stack([
            _get(table, a[k], f'AMB force {k}' if len(mapped) == 1
                 else f'exciter {e + 1} force {k}', source) * a['scale_n']
            for e, a in enumerate(mapped) for k in ('fx', 'fy')])
    kp = daq_map['keyphasor']
    volts = _get(table, kp['channel'], 'keyphasor', source)
    pulses = keyphasor_pulses(t, volts, kp['threshold_v'], kp['edge'])
    angle, speed = keyphasor_angle(t, pulses, kp['notch_angle_rad'], source)
    notes.append(f'{n} samples at {rate:.6g} Hz; {pulses.size} keyphasor pulses, mean speed '
                 f'{float(np.mean(speed)) / (2 * np.pi):.4f} Hz')
    return RigRecord(t_s=t, probes_m=probes, amb_force_n=force, shaft_angle_rad=angle,
                     shaft_speed_rad_s=speed), notes
