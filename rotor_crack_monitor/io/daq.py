# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Data-acquisition exports (CSV, NPZ, NI TDMS, UFF 58) to a `RigRecord`: where field units end.

A map file (YAML, section ``daq_map``, strict: an unknown key is an error naming it) says
which columns hold what; `load_daq_map` reads it, `read_daq_export` reads the export and
`daq_to_record` converts to the rig streams in SI units (`docs/import_daq.md`):

- export: CSV (a header line of channel names), NPZ (one 1-D array per channel), NI TDMS
  (read with npTDMS; a channel is ``group/channel``, or ``channel`` where that name is
  unique) or universal file format 58 (read with pyuff; every time-response set, function
  type 1, is a channel named by its ``id1`` line);
- time: a time column (``s`` or ``ms``), the export's own time base (``waveform: true``:
  TDMS ``wf_start_offset``/``wf_increment``, UFF 58 abscissa) or a ``sample_rate_hz``
  (t = k / rate). ``grid: even`` (the default): the stamps must increase and lie on an even
  grid (every stamp within GRID_TOLERANCE sample periods of the least-squares line through
  all of them, `even_time_base`); the record gets that grid, from 0, so rounded stamps give
  the exact rate. ``grid: uneven`` (a synchronously sampled record, samples per revolution,
  whose rate follows the speed): the stamps must increase with no step more than
  UNEVEN_STEP_TOLERANCE off the one before (a missing or repeated sample is an error); every
  channel is resampled at import onto the even grid at the record's highest local rate (1 /
  the smallest step), by the band-limited interpolation of `core.monitor.resample.regrid`;
- probes: one or more pairs (P, in the rig config's order: y1, y2 | y3, y4 | ...; the paper
  rig's three), each two channels with their mounting angles and unit (``m``, ``um``,
  ``mils``, or ``V`` with ``sensitivity_mv_per_um`` or ``sensitivity_mv_per_mil``), an
  ``offset`` (in the channel unit, e.g. the gap voltage, or ``mean``) subtracted and a
  ``sign`` applied before scaling. Mounting angle convention (map format 2, the rig file's,
  `core.model.config.ProbePair`): degrees from +x (horizontal) towards +y (vertical up), so
  a probe at angle a reads u = x cos(a) + y sin(a); API 670 probes at 45 deg either side of
  vertical are [45, 135]. Each pair is solved for (x, y) exactly (any two non-parallel
  directions; `probe_rotation`) and written as the rig config's pair reads it (its
  ``angles_deg``; x and y for the default [0, 90]). A map without ``format: 2`` is format 1,
  whose angles were measured from +y towards +x (s = x sin(a) + y cos(a)): it is read as
  such, converted (a -> 90 - a) and the importer warns, naming the converted angles;
- exciter force: ``fx``, ``fy`` columns in ``N`` (or ``kN``) of the AMB, a list of such
  mappings (one per exciter, in the rig config's order, for a rig with several), or
  ``amb: none`` (zeros for every exciter; the importer says so). Given the rig config
  (`daq_to_record`'s ``rig``), a list of another length is an error;
- shaft, from one of:
  ``keyphasor``: a once-per-revolution channel (volts): a pulse is where it crosses
  ``threshold_v`` on the ``edge`` (rising/falling), its time interpolated linearly between
  the two samples. The shaft angle is notch_angle + 2 pi (k + (t - t_k) / (t_k+1 - t_k))
  between pulses k, k+1 (linear; extrapolated with the first/last revolution's speed before
  the first and after the last pulse) and the speed 2 pi / (t_k+1 - t_k) over that
  revolution. Exact for a constant speed; with speed jitter inside a revolution the angle
  error is the integral of the speed's departure from the revolution mean: a 1X speed ripple
  of relative amplitude eps errs by up to 2 eps rad (2 mrad for 0.1 %), and the speed is the
  revolution mean.
  ``speed``: a speed ``channel`` or a ``constant`` speed (``unit`` rad/s, Hz or rpm); the
  angle is its cumulative trapezoid integral from ``angle_offset_deg`` at the record's first
  sample. Without a keyphasor the absolute phase is unknown: the offset is the assumption.
  The monitor reads the angle's phase in two places: the model's unbalance force (a known
  input of the observers) and the complex harmonic vectors a learned baseline stores. A
  constant phase error is absorbed by a baseline only if calibration and monitoring share
  it, which records integrated from independent offsets do not (`docs/import_daq.md`).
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
SPEED_UNITS_RAD_S = {'rad/s': 1.0, 'Hz': 2.0 * math.pi, 'rpm': 2.0 * math.pi / 60.0}
GRID_TOLERANCE = 0.05   # largest distance of a stamp from the even time grid [periods]
UNEVEN_STEP_TOLERANCE = 0.25   # largest change of an uneven record's step from the last [-]
MAP_FORMAT = 2          # probe angles from +x towards +y, as the rig file (format 1: from +y)
EXPORT_TYPES = ('.csv', '.npz', '.tdms', '.uff', '.unv')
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

    Probe at angle a (degrees from +x towards +y, the rig file's convention) reads
    s = x cos(a) + y sin(a).

    :raises DaqError: parallel (or anti-parallel) probe directions.
    """
    a = np.radians(np.asarray(angles_deg, dtype=float))
    u = np.column_stack([np.cos(a), np.sin(a)])   # rows: probe directions in (x, y)
    if abs(np.linalg.det(u)) < 1e-6:
        raise DaqError(f'probe angles {list(angles_deg)} deg are parallel: cannot resolve x, y')
    return np.linalg.inv(u)


def format_1_angles_deg(angles_deg):
    """Return format-1 map angles (from +y towards +x) [deg] in format 2 (from +x to +y)."""
    return [90.0 - float(a) for a in angles_deg]


def load_daq_map(path):
    """
    Read and check a map file (section ``daq_map``); return it as a plain dict.

    The dict's ``warnings`` (list of str) say what was read another way than written: a map
    without ``format: 2`` has its format-1 probe angles converted (module docstring).

    :raises DaqError: unreadable or oversize file, invalid YAML or a duplicate key
        (`core.model.config.parse_yaml`), unknown or missing key, bad value (named).
    """
    path = pathlib.Path(path)
    try:
        doc = parse_yaml(path, 'DAQ channel map')
    except ConfigError as exc:
        raise DaqError(str(exc)) from None
    doc = _strict(str(path), doc or {}, ['daq_map'])
    m = _strict(f'{path}: daq_map', doc['daq_map'], ['probes', 'amb'],
                ['format', 'time', 'sample_rate_hz', 'delimiter', 'keyphasor', 'speed'])
    where = f'{path}: daq_map'
    out = {'delimiter': m.get('delimiter', ','), 'warnings': []}
    fmt = m.get('format', 1)
    if fmt not in (1, MAP_FORMAT) or isinstance(fmt, bool):
        raise DaqError(f'{where}.format: expected {MAP_FORMAT} (or 1, the former probe-angle '
                       f'convention), got {fmt!r}')
    if not isinstance(out['delimiter'], str) or len(out['delimiter']) != 1:
        raise DaqError(f'{where}.delimiter: expected one character, got {out["delimiter"]!r}')
    if ('time' in m) == ('sample_rate_hz' in m):
        raise DaqError(f'{where}: give exactly one of time (a column, or waveform: true) and '
                       'sample_rate_hz')
    if 'time' in m:
        out['time'] = _time_map(f'{where}.time', m['time'])
    else:
        out['sample_rate_hz'] = _number(f'{where}.sample_rate_hz', m['sample_rate_hz'], True)
    out['probes'] = _probes_map(where, m['probes'], fmt, out['warnings'])
    out['amb'] = _amb_map(where, m['amb'])
    if ('keyphasor' in m) == ('speed' in m):
        raise DaqError(f'{where}: give exactly one of keyphasor (a once-per-revolution '
                       'channel) and speed (a speed channel or a constant speed)')
    if 'keyphasor' in m:
        k = _strict(f'{where}.keyphasor', m['keyphasor'], ['channel', 'threshold_v'],
                    ['edge', 'notch_angle_deg'])
        out['keyphasor'] = {
            'channel': _column(f'{where}.keyphasor.channel', k['channel']),
            'threshold_v': _number(f'{where}.keyphasor.threshold_v', k['threshold_v']),
            'edge': _choice(f'{where}.keyphasor.edge', k.get('edge', 'rising'),
                            ('rising', 'falling')),
            'notch_angle_rad': math.radians(_number(f'{where}.keyphasor.notch_angle_deg',
                                                    k.get('notch_angle_deg', 0.0)))}
    else:
        out['speed'] = _speed_map(f'{where}.speed', m['speed'])
    return out


def _time_map(where, t):
    """Check ``daq_map.time``: {column, unit} or {waveform: true}, and the grid."""
    t = _strict(where, t, [], ['column', 'unit', 'waveform', 'grid'])
    grid = _choice(f'{where}.grid', t.get('grid', 'even'), ('even', 'uneven'))
    if t.get('waveform', False) is True:
        if 'column' in t or 'unit' in t:
            raise DaqError(f"{where}: waveform: true takes the export's own time base [s]; "
                           'give no column or unit with it')
        return {'waveform': True, 'grid': grid}
    if 'waveform' in t and t['waveform'] is not False:
        raise DaqError(f'{where}.waveform: expected true or false, got {t["waveform"]!r}')
    if 'column' not in t:
        raise DaqError(f"{where}: missing key 'column' (or waveform: true)")
    return {'column': _column(f'{where}.column', t['column']),
            'unit': _choice(f'{where}.unit', t.get('unit', 's'), TIME_UNITS_S), 'grid': grid}


def _probes_map(where, probes, fmt, warnings):
    """Check ``daq_map.probes``; format-1 angles are converted and warned about."""
    if not isinstance(probes, list) or len(probes) < 1:
        raise DaqError(f'{where}.probes: expected a list of one or more probe pairs (y1, y2 | '
                       f'y3, y4 | ...), got {probes!r}')
    out = []
    for i, pair in enumerate(probes):
        pw = f'{where}.probes[{i}]'
        p = _strict(pw, pair, ['channels', 'angles_deg', 'unit'],
                    ['sensitivity_mv_per_um', 'sensitivity_mv_per_mil', 'offset', 'sign'])
        chans, angles = p['channels'], p['angles_deg']
        if not isinstance(chans, list) or len(chans) != 2:
            raise DaqError(f'{pw}.channels: expected two channel names, got {chans!r}')
        if not isinstance(angles, list) or len(angles) != 2:
            raise DaqError(f'{pw}.angles_deg: expected two angles [deg], got {angles!r}')
        angles = [_number(f'{pw}.angles_deg', a) for a in angles]
        if fmt == 1:
            written, angles = angles, format_1_angles_deg(angles)
            warnings.append(
                f'{pw}.angles_deg: the map has no format: {MAP_FORMAT}, so its angles '
                f'{[_fmt_deg(a) for a in written]} deg are read in the former convention '
                "of format 1 (from +y towards +x) and converted to the rig file's (from +x "
                f'towards +y): {[_fmt_deg(a) for a in angles]} deg; write these with '
                f'format: {MAP_FORMAT} to silence this warning')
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
        out.append({
            'channels': [_column(f'{pw}.channels', c) for c in chans],
            'angles_deg': angles, 'rotation': _rotation(pw, angles),
            'scale_m': scale * sign, 'offset': offset, 'unit': unit})
    return out


def _fmt_deg(a):
    """Return an angle [deg] as written in a map: 45 rather than 45.0."""
    return int(a) if float(a).is_integer() else a


def _amb_map(where, amb):
    """Check ``daq_map.amb``: none, one fx/fy mapping, or a list of them."""
    if amb in ('none', None):
        return None
    listed = isinstance(amb, list)
    if listed and not amb:
        raise DaqError(f'{where}.amb: an empty list; give none for a rig without exciters')
    out = []
    for i, a in enumerate(amb if listed else [amb]):
        aw = f'{where}.amb[{i}]' if listed else f'{where}.amb'
        a = _strict(aw, a, ['fx', 'fy'], ['unit'])
        unit = _choice(f'{aw}.unit', a.get('unit', 'N'), FORCE_UNITS_N)
        out.append({'fx': _column(f'{aw}.fx', a['fx']), 'fy': _column(f'{aw}.fy', a['fy']),
                    'scale_n': FORCE_UNITS_N[unit]})
    return out


def _speed_map(where, sp):
    """Check ``daq_map.speed``: a channel or a constant, its unit, the angle offset."""
    sp = _strict(where, sp, ['unit'], ['channel', 'constant', 'angle_offset_deg'])
    if ('channel' in sp) == ('constant' in sp):
        raise DaqError(f'{where}: give exactly one of channel (a speed channel) and constant '
                       '(a known constant speed)')
    unit = _choice(f'{where}.unit', sp['unit'], SPEED_UNITS_RAD_S)
    out = {'scale_rad_s': SPEED_UNITS_RAD_S[unit], 'unit': unit,
           'angle_offset_rad': math.radians(_number(f'{where}.angle_offset_deg',
                                                    sp.get('angle_offset_deg', 0.0)))}
    if 'channel' in sp:
        out['channel'] = _column(f'{where}.channel', sp['channel'])
    else:
        out['constant'] = _number(f'{where}.constant', sp['constant'], True)
    return out


def _rotation(where, angles):
    try:
        return probe_rotation([_number(f'{where}.angles_deg', a) for a in angles])
    except DaqError as exc:
        raise DaqError(f'{where}: {exc}') from None


def read_daq_table(path, delimiter=','):
    """
    Read a DAQ export into ``{channel name: (n,) float array}`` (`read_daq_export`).

    :raises DaqError: as `read_daq_export`.
    """
    return read_daq_export(path, delimiter)[0]


def read_daq_export(path, delimiter=','):
    """
    Read a DAQ export into (channels, waveform times).

    ``channels``: ``{name: (n,) float array}``; ``waveform``: ``{name: (n,) time [s]}`` for
    the channels whose file carries their time base (TDMS waveform properties, UFF 58
    abscissa), empty for CSV and NPZ. CSV: one header line of channel names (lines starting
    with ``#`` before it are skipped), then one row per sample; empty fields read as NaN
    (reported by `daq_to_record`). NPZ: one 1-D array per channel, all of one length. TDMS
    (npTDMS): every channel as ``group/channel``, and as ``channel`` where no other group
    has that name. UFF (pyuff; ``.uff`` or ``.unv``): every dataset 58 of function type 1
    (time response) as its ``id1`` line; other datasets are left out.

    :raises DaqError: unreadable file, unknown extension, ragged rows, non-numeric fields,
        a UFF without time responses or with two named alike.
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
        return table, {}
    if suffix == '.tdms':
        return _read_tdms(path)
    if suffix in ('.uff', '.unv'):
        return _read_uff(path)
    if suffix != '.csv':
        raise DaqError(f'{path}: unknown export type {suffix!r} (use '
                       f'{", ".join(EXPORT_TYPES)})')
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
    return {name: data[:, j] for j, name in enumerate(header)}, {}


def _read_tdms(path):
    """Read an NI TDMS file with npTDMS (`read_daq_export`)."""
    import nptdms

    try:
        tdms = nptdms.TdmsFile.read(path)
        table, waveform, groups = {}, {}, {}
        for group in tdms.groups():
            for channel in group.channels():
                name = f'{group.name}/{channel.name}'
                table[name] = np.asarray(channel[:], dtype=float)
                if 'wf_increment' in channel.properties:
                    waveform[name] = np.asarray(channel.time_track(), dtype=float)
                groups.setdefault(channel.name, []).append(name)
    except Exception as exc:  # noqa: B902 - npTDMS raises many kinds on a bad file
        raise DaqError(f'{path}: cannot read TDMS: {exc}') from None
    for bare, names in groups.items():
        if len(names) == 1 and bare not in table:
            table[bare] = table[names[0]]
            if names[0] in waveform:
                waveform[bare] = waveform[names[0]]
    if not table:
        raise DaqError(f'{path}: no channels in the TDMS file')
    return table, waveform


def _read_uff(path):
    """Read the time responses (dataset 58, function type 1) of a UFF with pyuff."""
    import pyuff

    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:  # noqa: B902 - pyuff raises many kinds on a bad file
        raise DaqError(f'{path}: cannot read UFF: {exc}') from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    table, waveform = {}, {}
    for i, ds in enumerate(sets):
        if ds.get('type') != 58 or ds.get('func_type') != 1:
            continue
        name = str(ds.get('id1', '')).strip()
        if not name:
            raise DaqError(f'{path}: dataset {i + 1} (58, time response) has no id1 name')
        if name in table:
            raise DaqError(f'{path}: two time responses named {name!r} (id1 of dataset '
                           f'{i + 1}); each channel needs a name of its own')
        if np.iscomplexobj(ds['data']):
            raise DaqError(f'{path}: time response {name!r} (dataset {i + 1}) holds complex '
                           'values; a DAQ channel is real')
        table[name] = np.asarray(ds['data'], dtype=float)
        waveform[name] = np.asarray(ds['x'], dtype=float)
    if not table:
        raise DaqError(f'{path}: no time responses (dataset 58, function type 1) in the UFF')
    return table, waveform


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


def _increasing_steps(t, source):
    """Return the steps [s] of stamps ``t``; refuse fewer than two or a step <= 0."""
    if t.size < 2:
        raise DaqError(f'{source}: {t.size} samples; need at least 2')
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise DaqError(f'{source}: time not increasing at sample {i} (t = {float(t[i - 1])!r} '
                       f'-> {float(t[i])!r} s)')
    return steps


def uneven_time_base(t, source):
    """
    Return the rate [Hz] of the even grid an uneven (synchronous) record is resampled onto.

    The rate is 1 / the smallest step, the record's highest local rate, so that the
    resampling (`core.monitor.resample.regrid`) interpolates everywhere and never needs an
    anti-alias filter.

    :raises DaqError: fewer than two samples, a step <= 0, or a step more than
        UNEVEN_STEP_TOLERANCE off the step before it (a missing or repeated sample: a
        synchronous record's rate follows the speed, smoothly), naming the sample.
    """
    t = np.asarray(t, dtype=float)
    steps = _increasing_steps(t, source)
    change = np.abs(steps[1:] / steps[:-1] - 1.0)
    if (change > UNEVEN_STEP_TOLERANCE).any():
        j = int(np.argmax(change > UNEVEN_STEP_TOLERANCE)) + 1   # steps[j] vs steps[j - 1]
        raise DaqError(f'{source}: time step {float(steps[j])!r} s at sample {j + 1} (t = '
                       f'{float(t[j + 1])!r} s) after a step of {float(steps[j - 1])!r} s: '
                       f'more than {UNEVEN_STEP_TOLERANCE:.0%} apart (a missing or repeated '
                       "sample?); an uneven record's rate must follow the speed smoothly")
    return 1.0 / float(steps.min())


def even_time_base(t, source):
    """
    Return ``(t0 [s], dt [s], departure [-])``: the even grid t0 + k dt the stamps `t` lie on.

    The grid is the least-squares line through every stamp against its index k, so the
    stamps' rounding averages out: stamps rounded to 9 significant digits give the rate to
    ~1e-11 relative (`analyze` needs 1e-9 to find a rational ratio to the observers' rate), where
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
    steps = _increasing_steps(t, source)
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
                       f'{GRID_TOLERANCE:g}); the observers need evenly spaced samples (a '
                       'synchronously sampled record: give time.grid: uneven to resample it)')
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


def daq_to_record(table, daq_map, source='export', rig=None, waveform=None):
    """
    Convert a DAQ table (`read_daq_export`) with its map (`load_daq_map`) to a `RigRecord`.

    :param rig: the rig config the export was taken on (`RigConfig`), or None: its exciters
        fix the force pairs (``amb: none`` gives that many zero pairs; a map with another
        number of exciters is an error), its probe pairs the probe channels (a map with
        another number of pairs is an error) and their axes (each pair written as read along
        the rig's ``angles_deg``). None: the map's pairs as x, y (one force pair for
        ``none``).
    :param waveform: ``{channel: (n,) time [s]}`` of the export (`read_daq_export`), for a
        map's ``time: {waveform: true}``.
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
    used = {}   # channel name -> what it is, in the map's order

    def get(name, what):
        used.setdefault(name, what)
        return _get(table, name, what, source)

    probes = []   # (n, 2) per pair: x, y [m] (or the rig pair's axes)
    for i, pair in enumerate(daq_map['probes']):
        raw = []
        for c, name in enumerate(pair['channels']):
            x = get(name, f'probe pair {i + 1} channel {c + 1}')
            off = float(np.mean(x)) if pair['offset'] == 'mean' else pair['offset']
            raw.append((x - off) * pair['scale_m'])
        xy = np.column_stack(raw) @ pair['rotation'].T
        probes.append(xy if rig is None else xy @ rig.probes[i].directions.T)
    force = None if mapped is None else [
        get(a[k], f'AMB force {k}' if len(mapped) == 1 else f'exciter {e + 1} force {k}')
        * a['scale_n'] for e, a in enumerate(mapped) for k in ('fx', 'fy')]
    kp, sp = daq_map.get('keyphasor'), daq_map.get('speed')
    volts = get(kp['channel'], 'keyphasor') if kp else None
    speed_in = None
    if sp and 'channel' in sp:
        speed_in = get(sp['channel'], 'speed') * sp['scale_rad_s']
    tm = daq_map.get('time')
    stamps = None
    if tm and 'column' in tm:
        stamps = get(tm['column'], 'time') * TIME_UNITS_S[tm['unit']]
    elif tm:
        stamps = _waveform_time(waveform or {}, used, source)
    n = _one_length(used, table, source)

    # time base: the even grid t (from 0), and t_in, the samples' own times on it
    if tm is None:
        t = t_in = np.arange(n) / daq_map['sample_rate_hz']
    elif tm['grid'] == 'even':
        _t0, dt, departure = even_time_base(stamps, source)
        if stamps[0] != 0.0:
            notes.append(f'time shifted by {-stamps[0]!r} s to start at 0 (bag times are '
                         '>= 0)')
        notes.append(f'time stamps replaced by the even grid k / {1.0 / dt!r} Hz fitted to '
                     f'all of them (least squares; largest departure {departure:.2g} sample '
                     'periods)')
        t = t_in = np.arange(n) * dt
    else:
        rate = uneven_time_base(stamps, source)
        steps = np.diff(stamps)
        t_in = stamps - stamps[0]
        columns = probes + [np.column_stack(force)] if force else list(probes)
        if speed_in is not None:
            columns.append(speed_in[:, None])
        from rotor_crack_monitor.core.monitor.resample import regrid   # scipy: only here
        t, on_grid = regrid(stamps, np.hstack(columns), rate)
        if speed_in is not None:
            speed_in, on_grid = on_grid[:, -1], on_grid[:, :-1]
        probes = [on_grid[:, 2 * i:2 * i + 2] for i in range(len(probes))]
        if force:
            force = list(on_grid[:, 2 * len(probes):].T)
        notes.append(f'uneven time stamps (steps {float(steps.min())!r} to '
                     f'{float(steps.max())!r} s) resampled onto the even grid k / {rate!r} Hz '
                     '(1 / the smallest step), band-limited (core.monitor.resample.regrid)')
        if stamps[0] != 0.0:
            notes.append(f'time shifted by {-stamps[0]!r} s to start at 0 (bag times are '
                         '>= 0)')
    m = t.size
    if force is None:
        force = np.zeros((m, 2 * (pairs or 1)))
        notes.append('amb: none: AMB force fx, fy written as zeros (no AMB excitation known '
                     'to the observers)')
    else:
        force = np.column_stack(force)
    if kp:
        pulses = keyphasor_pulses(t_in, volts, kp['threshold_v'], kp['edge'])
        angle, speed = keyphasor_angle(t, pulses, kp['notch_angle_rad'], source)
        shaft = f'{pulses.size} keyphasor pulses'
    else:
        angle, speed = speed_angle(t, speed_in if speed_in is not None else
                                   np.full(m, sp['constant'] * sp['scale_rad_s']),
                                   sp['angle_offset_rad'])
        source_of = 'speed channel' if speed_in is not None else 'constant speed'
        shaft = (f'shaft angle integrated from the {source_of} (cumulative trapezoid) from '
                 'angle_offset_deg = '
                 f'{math.degrees(sp["angle_offset_rad"]):g} at t = 0: no keyphasor, so the '
                 'absolute phase is that assumption')
    rate = (m - 1) / t[-1] if m > 1 else float('nan')
    notes.append(f'{m} samples at {rate:.6g} Hz; {shaft}, mean speed '
                 f'{float(np.mean(speed)) / (2 * np.pi):.4f} Hz')
    return RigRecord(t_s=t, probes_m=np.hstack(probes), amb_force_n=force,
                     shaft_angle_rad=angle, shaft_speed_rad_s=speed), notes


def speed_angle(t, speed_rad_s, angle_offset_rad=0.0):
    """
    Return (shaft angle [rad], speed [rad/s]) at times ``t`` [s] from a speed [rad/s].

    The angle is the cumulative trapezoid integral of the speed from ``angle_offset_rad``
    at t[0]: exact for a constant speed and for one varying linearly between samples.
    """
    from scipy.integrate import cumulative_trapezoid

    speed = np.asarray(speed_rad_s, dtype=float)
    return angle_offset_rad + cumulative_trapezoid(speed, t, initial=0.0), speed


def _waveform_time(waveform, used, source):
    """Return the export's own time [s] of the used channels; refuse if they disagree."""
    missing = [name for name in used if name not in waveform]
    if missing:
        raise DaqError(f'{source}: time: waveform: true, but channel {missing[0]!r} carries no '
                       'time base (TDMS wf_increment, UFF 58 abscissa); give time: {column} '
                       'or sample_rate_hz')
    names = list(used)
    first = waveform[names[0]]
    for name in names[1:]:
        other = waveform[name]
        if other.shape != first.shape or not np.array_equal(other, first):
            raise DaqError(f'{source}: channels {names[0]!r} and {name!r} have different time '
                           'bases (start, increment or length); the map reads one record')
    return first


def _one_length(used, table, source):
    """Return the common length of the used channels; refuse channels of different lengths."""
    lengths = {name: table[name].shape[0] for name in used}
    if len(set(lengths.values())) > 1:
        raise DaqError(f'{source}: channels of different lengths: '
                       + ', '.join(f'{k} ({v})' for k, v in lengths.items()))
    return next(iter(lengths.values()))
