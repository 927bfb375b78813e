# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A ROSS rotor file (``Rotor.save`` output, ``.toml`` or ``.json``) to a ``rig:`` mapping.

The formats are those of ross-rotordynamics 2.x and 3.x (``Rotor.save``/``Rotor.load``;
checked against 2.3.0 and 3.1.0): a top-level ``ross_version`` and ``parameters``
(``min_w``, ``max_w``, ``rated_w`` [rad/s]; in 3.x also the rotor's damping) and one table per
element named ``<Class>_<tag>``, holding the element's constructor arguments. ROSS is not
imported: the file is read with `tomllib`/`json`. The result is the plain mapping of
`docs/rotor_description.md` plus a list of warnings naming what could not be carried over.
The major version of ``ross_version`` decides what a bearing's ``frequency`` means (below);
a file without one is read as ROSS 2.

Mapping, and the decisions where ROSS and the rig description differ:

- **Nodes.** ROSS numbers nodes from 0; ROSS node n is our node n + 1, and a ROSS shaft
  element with ``n = k`` (nodes k, k+1) is our element k + 1. The ``n`` of the shaft elements
  must run 0, 1, 2, ... without gaps.
- **Shaft.** One section (``n_elements: 1``) per ROSS span, exact. Where several ROSS shaft
  elements share a span (a hub or a mass-only sleeve on the shaft) the one with the largest
  E*I is the load-carrying one, the element's section (where a crack is); the others become
  ``sleeves``. Ties go to the first in the file.
- **Materials** by their ROSS name; Poisson's ratio is E / (2 G_s) - 1, as ROSS derives it.
  The compressor's mass-only sleeves have E = G_s = 1 psi, so -0.5, which the loader accepts
  (it takes (-1, 0.5]); a ratio outside that is refused.
- **Disks** in the inertial form (``m``, ``Ip``, ``Id`` as ROSS stores them); no unbalance
  (ROSS has none) unless `ross_to_rig` is given one.
- **Bearings and seals** (``BearingElement``, ``SealElement``): full K, C (and M when it is
  not zero) tables over ``speed_hz`` = ROSS's table axis / (2 pi) (ROSS stores rad/s): the
  axis is ``speed`` in ROSS 3 and ``frequency`` in ROSS 2 (evaluated at the spin speed
  there). Omitted ROSS coefficients take ROSS's defaults (kyy = kxx, cyy = cxx, myy = mxx,
  the rest 0). ROSS's interpolation is kept, so the coefficients between table points are
  ROSS's: ``interpolation = "pchip"`` (ROSS 3's default, also for a 3.x file without the
  key) and ``"linear"`` as they are; a ROSS 2 file gets ``ross_spline``, ROSS 2's cubic
  smoothing spline (``scipy.interpolate.UnivariateSpline``, for 4 or more points). Unlike
  ROSS, the loader refuses a speed outside the tables instead of extrapolating.
- **Damping.** ROSS 3's rotor damping ``parameters.alpha/beta`` [1/s, s] (D = alpha M +
  beta K of the rotor without bearings) is the rig's ``damping`` exactly; ROSS then ignores
  the element and modal damping, and so does this (with a warning if they are given).
  Otherwise ROSS 3's modal damping (``parameters.modal_damping_ratio`` and
  ``default_damping_ratio``) is the rig's ``damping.modal_damping_ratios`` and
  ``modal_default_damping_ratio``, the damping matrix built from the same modes as ROSS's
  (`assembly.modal_damping_matrix`; the rig then needs its supports at 0 Hz, as ROSS uses
  them there). Otherwise the shaft elements' own alpha/beta (uniform) is carried over with
  a warning (ROSS damps the shaft elements only, the rig the disks' mass as well).
- **Speed**: the argument, else ROSS's ``rated_w``, else the middle of the speed range that
  every table covers.
- **Probes** (ROSS has none): by default three pairs, at bearing 1, at the node midway between
  the first two bearings and at bearing 2, or one pair at each node given (any number >= 1);
  **exciters** only at the nodes given.

Refused (`RossImportError`, because dropping them would change the dynamics): tapered shaft
elements (idl != idr or odl != odr), non-zero ``axial_force`` or ``torque``, elements with
``rotary_inertia`` or ``gyroscopic`` false, mixed ``shear_effects``, non-uniform element
Rayleigh damping, bearings linked to another node (``n_link``), ROSS 3 tables over whirl
``frequency`` (1-D or 2-D with ``speed``), magnetic bearings (ROSS 3 saves them as
``BearingElement_<tag>`` with their controller's fields and a whirl-frequency table; named
as such), and element types other than the four above (point masses, couplings, gears,
rolling bearings, ...). Carried over with a warning: non-zero axial coefficients (``kzz``,
``czz``, ``mzz``; we model lateral motion only), shear methods other than Cowper's, element
Rayleigh damping, a bearing's negative direct stiffness or damping (kxx, kyy, cxx, cyy; named
with the speeds where it is negative), and unknown fields, each once with the elements that
have it, and only where it holds something (not an absent, null or empty field). Ignored
silently: ``tag``, ``color``, ``scale_factor`` (drawing only), ``seal_leakage`` (a result),
``default_damping_ratio`` without modal damping (ROSS ignores it too). A refused file's
`RossImportError` carries the warnings gathered before the error.
"""

import json
import math
import pathlib
import tomllib

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import read_config_text

SUPPORTED_CLASSES = ('ShaftElement', 'DiskElement', 'BearingElement', 'SealElement')
_DRAWING_KEYS = {'tag', 'color', 'scale_factor'}
_SHAFT_KEYS = {'L', 'idl', 'odl', 'idr', 'odr', 'material', 'n', 'axial_force', 'torque',
               'shear_effects', 'rotary_inertia', 'gyroscopic', 'shear_method_calc',
               'alpha', 'beta'}
_MATERIAL_KEYS = {'name', 'rho', 'E', 'G_s', 'color'}
_DISK_KEYS = {'n', 'm', 'Id', 'Ip'}
_LATERAL = ('kxx', 'kxy', 'kyx', 'kyy', 'cxx', 'cxy', 'cyx', 'cyy', 'mxx', 'mxy', 'myx', 'myy')
_AXIAL = ('kzz', 'czz', 'mzz')
_BEARING_KEYS = set(_LATERAL) | set(_AXIAL) | {
    'n', 'frequency', 'speed', 'interpolation', 'n_link', 'seal_leakage'}
# Fields of ROSS's MagneticBearingElement, which ROSS 3 saves as a BearingElement_<tag> table.
_MAGNETIC_KEYS = ('g0', 'i0', 'ag', 'nw', 'kp_pid', 'kd_pid', 'ki_pid', 'k_amp', 'k_sense',
                  'n_f', 'sensors_axis_rotation', 'sensor_node', 'controller_transfer_function')
_PARAMETER_KEYS = {'min_w', 'max_w', 'rated_w', 'alpha', 'beta', 'modal_damping_ratio',
                   'default_damping_ratio'}
# ROSS's interpolation of a table -> the rig's; a file without the key is ROSS 2's spline
# (ROSS 2 had no choice) or ROSS 3's default, pchip.
_INTERPOLATIONS = {'pchip': 'pchip', 'linear': 'linear'}
_UNITS = {'k': 'n_per_m', 'c': 'n_s_per_m', 'm': 'kg'}
DEFAULT_PROBE_ANGLES_DEG = (0.0, 90.0)


class RossImportError(ValueError):
    """
    A ROSS file is malformed or holds something the rig description cannot carry.

    ``warnings`` holds the warnings `ross_to_rig` had gathered before the error (a list of
    strings, possibly empty), so that a refused file still shows them.
    """

    warnings = ()


class _Warnings(list):
    """The warnings of one import; unknown fields are gathered and reported once each."""

    def __init__(self):
        super().__init__()
        self.unknown = {}   # field -> names of the elements that carry it

    def unknown_field(self, key, where):
        self.unknown.setdefault(key, []).append(where)

    def flush(self):
        """Append one warning per unknown field, naming its elements; return self."""
        for key, where in self.unknown.items():
            if len(where) == 1:
                self.append(f'{where[0]}: field {key!r} is not carried over')
            else:
                names = ', '.join(where[:3]) + (', ...' if len(where) > 3 else '')
                self.append(f'field {key!r} is not carried over ({len(where)} elements: '
                            f'{names})')
        self.unknown = {}
        return self


def read_ross_file(path):
    """
    Parse a ROSS save file (``.toml`` or ``.json``, by its suffix) into a dict.

    :raises RossImportError: unreadable, larger than `config.MAX_CONFIG_BYTES`, not UTF-8,
        not TOML/JSON (or nested too deeply to parse), or not a ROSS rotor file.
    """
    path = pathlib.Path(path)
    suffix = path.suffix.lower()
    if suffix not in ('.json', '.toml'):
        raise RossImportError(f'{path}: not a ROSS file (expected .toml or .json)')
    try:
        text = read_config_text(path, 'ROSS rotor file')
    except ConfigError as exc:
        raise RossImportError(str(exc)) from None
    try:
        data = json.loads(text) if suffix == '.json' else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise RossImportError(f'{path}: not valid {suffix[1:].upper()}: {exc}') from None
    except RecursionError:
        raise RossImportError(f'{path}: not valid {suffix[1:].upper()}: nested too deeply '
                              'to read') from None
    if not isinstance(data, dict):
        raise RossImportError(f'{path}: not a ROSS rotor file (top level is not a table)')
    return data


def _number(value, where, *, minimum=None, strict=False, integer=False):
    """Check one numeric field; bools and non-finite values are errors."""
    kind = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kind):
        expected = 'an integer' if integer else 'a number'
        raise RossImportError(f'{where}: expected {expected}, got {value!r}')
    if not math.isfinite(value):
        raise RossImportError(f'{where}: must be finite, got {value!r}')
    if minimum is not None and (value <= minimum if strict else value < minimum):
        relation = '>' if strict else '>='
        raise RossImportError(f'{where}: must be {relation} {minimum}, got {value!r}')
    return int(value) if integer else float(value)


def _flag(value, where):
    if not isinstance(value, bool):
        raise RossImportError(f'{where}: expected true or false, got {value!r}')
    return value


def _required(element, key, where):
    if key not in element:
        raise RossImportError(f'{where}: missing field {key!r}')
    return element[key]


def _carries_something(value):
    """Return False for what ROSS writes for an unset field (null, an empty list or table)."""
    return value is not None and value != [] and value != {}


def _unknown_keys(element, known, where, warnings):
    for key in sorted(set(element) - known - _DRAWING_KEYS):
        if _carries_something(element[key]):
            warnings.unknown_field(key, where)


def _shaft_element(name, el, warnings):
    """Check one ROSS shaft element; return its plain description."""
    w = f'{name}'
    _unknown_keys(el, _SHAFT_KEYS, w, warnings)
    n = _number(_required(el, 'n', w), f'{w}.n', minimum=0, integer=True)
    length = _number(_required(el, 'L', w), f'{w}.L', minimum=0.0, strict=True)
    idl = _number(_required(el, 'idl', w), f'{w}.idl', minimum=0.0)
    odl = _number(_required(el, 'odl', w), f'{w}.odl', minimum=0.0, strict=True)
    idr = _number(el.get('idr', idl), f'{w}.idr', minimum=0.0)
    odr = _number(el.get('odr', odl), f'{w}.odr', minimum=0.0, strict=True)
    if idl != idr or odl != odr:
        raise RossImportError(
            f'{w}: tapered element (idl {idl} m, idr {idr} m, odl {odl} m, odr {odr} m) is '
            'not supported; split it into uniform elements in ROSS')
    if idl >= odl:
        raise RossImportError(f'{w}: idl {idl} m must be < odl {odl} m')
    for key in ('axial_force', 'torque'):
        value = _number(el.get(key, 0), f'{w}.{key}')
        if value != 0.0:
            raise RossImportError(
                f'{w}.{key} = {value:g}: axial force and torque stiffen the element and are '
                'not modelled; refusing rather than dropping them')
    for key in ('rotary_inertia', 'gyroscopic'):
        if not _flag(el.get(key, True), f'{w}.{key}'):
            raise RossImportError(f'{w}.{key} = false is not supported (always modelled)')
    shear = _flag(el.get('shear_effects', True), f'{w}.shear_effects')
    method = el.get('shear_method_calc', 'cowper')
    if not isinstance(method, str):
        raise RossImportError(f'{w}.shear_method_calc: expected a string, got {method!r}')
    if shear and method != 'cowper':
        warnings.append(f"{w}.shear_method_calc = {method!r}: the rig model uses Cowper's "
                        'shear coefficient')
    material = _required(el, 'material', w)
    if not isinstance(material, dict):
        raise RossImportError(f'{w}.material: expected a table (name, rho, E, G_s), got '
                              f'{material!r}')
    _unknown_keys(material, _MATERIAL_KEYS, f'{w}.material', warnings)
    mat_name = _required(material, 'name', f'{w}.material')
    if not isinstance(mat_name, str) or not mat_name:
        raise RossImportError(f'{w}.material.name: expected a name, got {mat_name!r}')
    mat = {key: _number(_required(material, key, f'{w}.material'), f'{w}.material.{key}',
                        minimum=0.0, strict=True) for key in ('rho', 'E', 'G_s')}
    return {'name': name, 'n': n, 'L': length, 'id': idl, 'od': odl, 'shear': shear,
            'alpha': _number(el.get('alpha', 0), f'{w}.alpha', minimum=0.0),
            'beta': _number(el.get('beta', 0), f'{w}.beta', minimum=0.0),
            'material_name': mat_name, 'material': mat,
            'ei': mat['E'] * math.pi * (odl ** 4 - idl ** 4) / 64.0}


def _coefficient_table(el, key, n_points, axis_key, where):
    """One coefficient as a list of n_points floats (a scalar is constant)."""
    value = el[key]
    if isinstance(value, list):
        if n_points is None and len(value) == 1:
            return [_number(value[0], f'{where}.{key}[0]')]
        if n_points is None:
            raise RossImportError(
                f'{where}.{key}: {len(value)} values, but the element has no table axis '
                "('speed' [rad/s], ROSS 2: 'frequency'); give one value, or the axis")
        if len(value) != n_points:
            raise RossImportError(f'{where}.{key}: expected {n_points} values (one per '
                                  f'{axis_key!r} point), got {len(value)}')
        return [_number(v, f'{where}.{key}[{i}]') for i, v in enumerate(value)]
    v = _number(value, f'{where}.{key}')
    return [v] * (n_points or 1)


def _table_axis(el, where, ross3):
    """
    Return (key, speeds [rad/s] or None) of a bearing's table over spin speed.

    ROSS 2 tabulates over ``frequency``, evaluated at the spin speed; ROSS 3 over ``speed``
    and, separately, over whirl ``frequency`` (an AMB's controller, a seal's 2-D table),
    which the rig's coefficients (functions of the spin speed) cannot carry: refused.
    """
    speed, frequency = el.get('speed'), el.get('frequency')
    if ross3 and frequency is not None:
        what = ('a 2-D table over spin speed and whirl frequency' if speed is not None
                else 'a table over whirl frequency')
        raise RossImportError(
            f"{where}.frequency: {what} (ROSS 3 'frequency' is the whirl frequency, not the "
            "spin speed); the rig's bearing coefficients depend on the spin speed only, so "
            'reading it as a speed table would change the dynamics; refusing it')
    if speed is not None and frequency is not None:
        raise RossImportError(f"{where}: both 'speed' and 'frequency' (a ROSS 3 2-D table) in "
                              'a ROSS 2 file')
    key = 'speed' if speed is not None else 'frequency'
    axis = el.get(key)
    if axis is None:
        return key, None
    if not isinstance(axis, list) or not axis:
        raise RossImportError(f'{where}.{key}: expected a list of rad/s, got {axis!r}')
    # ROSS speeds are rad/s; the rig description tabulates over Hz.
    axis = [_number(f, f'{where}.{key}[{i}]', minimum=0.0) for i, f in enumerate(axis)]
    if any(b <= a for a, b in zip(axis, axis[1:])):
        raise RossImportError(f'{where}.{key}: must be strictly increasing')
    return key, axis


def _interpolation(el, where, ross3):
    """Return the rig's interpolation for ROSS's: pchip, linear as given, else the version's."""
    value = el.get('interpolation')
    if value is None:
        return 'pchip' if ross3 else 'ross_spline'
    if value not in _INTERPOLATIONS:
        raise RossImportError(f"{where}.interpolation = {value!r}: not one of ROSS's "
                              + ', '.join(repr(v) for v in _INTERPOLATIONS))
    return _INTERPOLATIONS[value]


def _bearing(name, el, n_nodes_ross, warnings, ross3):
    """
    Check one ROSS bearing or seal.

    :return: (ross node, tag, speeds [rad/s] or None, coefficients, rig interpolation).
    """
    w = name
    magnetic = [key for key in _MAGNETIC_KEYS if _carries_something(el.get(key))]
    if magnetic:
        raise RossImportError(
            f'{w}: a magnetic bearing (ROSS MagneticBearingElement, saved as a '
            f'BearingElement; fields {", ".join(magnetic[:4])}, ...): its stiffness and '
            "damping are its controller's response over whirl frequency, which the rig's "
            'bearings (coefficients over spin speed) cannot carry; refusing rather than '
            'reading it as a speed table. Replace it in ROSS by a BearingElement with its '
            'equivalent stiffness and damping at the running speed')
    _unknown_keys(el, _BEARING_KEYS, w, warnings)
    n = _number(_required(el, 'n', w), f'{w}.n', minimum=0, integer=True)
    if n >= n_nodes_ross:
        raise RossImportError(f'{w}.n = {n}: not a shaft node (ROSS nodes 0..'
                              f'{n_nodes_ross - 1})')
    if el.get('n_link') is not None:
        raise RossImportError(f'{w}.n_link = {el["n_link"]!r}: a bearing linked to another '
                              'node (support mass) is not supported')
    for key in ('kxx', 'cxx'):
        _required(el, key, w)
    axis_key, frequency = _table_axis(el, w, ross3)
    n_points = None if frequency is None else len(frequency)
    interpolation = _interpolation(el, w, ross3)
    defaults = {'kyy': 'kxx', 'cyy': 'cxx', 'myy': 'mxx'}
    table = {}
    for key in _LATERAL + _AXIAL:
        if key in el:
            table[key] = _coefficient_table(el, key, n_points, axis_key, w)
        elif key in defaults and defaults[key] in table:
            table[key] = list(table[defaults[key]])
        else:
            table[key] = [0.0] * (n_points or 1)
    for key in _AXIAL:
        if any(v != 0.0 for v in table[key]):
            warnings.append(f'{w}.{key}: axial coefficients are not carried over (the rig '
                            'model is lateral only)')
    tag = el.get('tag', name.split('_', 1)[1] if '_' in name else name)
    return n, str(tag), frequency, table, interpolation


def _negative_direct(name, node, frequency, table, warnings):
    """
    Warn of negative direct stiffness or damping in a bearing's table, naming the speeds.

    A bearing film or a support pushes the journal back and damps it: kxx, kyy, cxx, cyy < 0
    is almost always a sign or unit slip in the source. It is carried over as given (a
    negative direct term is admissible in the model); a seal's is not warned of, since
    annular seals can have negative direct stiffness.
    """
    for key in ('kxx', 'kyy', 'cxx', 'cyy'):
        values = table[key]
        bad = [i for i, v in enumerate(values) if v < 0.0]
        if not bad:
            continue
        what = 'stiffness' if key[0] == 'k' else 'damping'
        unit = 'N/m' if key[0] == 'k' else 'N s/m'
        where = ('at every speed' if frequency is None or len(bad) == len(values) else
                 'at ' + ', '.join(f'{frequency[i] / (2.0 * math.pi):.6g}' for i in bad) + ' Hz')
        warnings.append(f'{name} (node {node + 1}): negative direct {what} {key} {where} '
                        f'(down to {min(values[i] for i in bad):.6g} {unit}); carried over '
                        'as given: check the sign and unit in the source')


def _rig_bearing(node, tag, frequency, table, interpolation):
    """Return a bearing or seal in the rig description's full form."""
    out = {'node': node, 'name': tag}
    if frequency is not None and len(frequency) > 1:
        out['speed_hz'] = [f / (2.0 * math.pi) for f in frequency]
        out['interpolation'] = interpolation
    has_mass = any(v != 0.0 for key in _LATERAL if key[0] == 'm' for v in table[key])
    for key in _LATERAL:
        if key[0] == 'm' and not has_mass:
            continue  # M is optional in the rig description: leave a zero one out
        values = table[key]
        if 'speed_hz' not in out or len(set(values)) == 1:
            values = values[:1]
        out[f'{key}_{_UNITS[key[0]]}'] = values
    return out


def _materials(spans, warnings):
    """Materials by ROSS name, Poisson's ratio from E and G_s; refuse clashing names."""
    materials, users = {}, {}
    for layers in spans:
        for i, el in enumerate(layers):
            name, mat = el['material_name'], el['material']
            if name in materials and materials[name]['_ross'] != mat:
                raise RossImportError(f'{el["name"]}.material: {name!r} has other properties '
                                      "than an earlier element's material of that name")
            materials.setdefault(name, {'_ross': mat})
            users.setdefault(name, []).append((el['name'], i == 0))
    out = {}
    for name, entry in materials.items():
        mat = entry['_ross']
        nu = mat['E'] / (2.0 * mat['G_s']) - 1.0
        if not -1.0 < nu <= 0.5:
            used = users[name][0][0]
            raise RossImportError(
                f'material {name!r} (used by {used}): E / (2 G_s) - 1 = {nu:g} is not a '
                "Poisson's ratio in (-1, 0.5]")
        out[name] = {'youngs_modulus_pa': mat['E'], 'poisson_ratio': nu,
                     'density_kg_per_m3': mat['rho']}
    return out


def _parse_elements(data):
    """Group the file's element tables by class; refuse unsupported classes."""
    groups = {cls: [] for cls in SUPPORTED_CLASSES}
    for name, el in data.items():
        if name in ('ross_version', 'parameters') or name.startswith('_'):
            continue
        cls = name.split('_')[0]
        if cls not in groups:
            raise RossImportError(
                f'{name}: element type {cls!r} is not supported (supported: '
                f'{", ".join(SUPPORTED_CLASSES)}); it would change the dynamics if dropped')
        if not isinstance(el, dict):
            raise RossImportError(f'{name}: expected a table of element fields, got {el!r}')
        groups[cls].append((name, el))
    if not groups['ShaftElement']:
        raise RossImportError('no ShaftElement: not a ROSS rotor file')
    return groups


def _spans(shaft):
    """Shaft elements grouped by span, load-carrying first; check the numbering."""
    by_n = {}
    for el in shaft:
        by_n.setdefault(el['n'], []).append(el)
    n_spans = max(by_n) + 1
    missing = sorted(set(range(n_spans)) - set(by_n))
    if missing:
        raise RossImportError(f'shaft elements: no element with n = {missing[0]} (the ROSS '
                              f'spans must run 0..{n_spans - 1} without gaps)')
    spans = []
    for n in range(n_spans):
        layers = by_n[n]
        for el in layers[1:]:
            if el['L'] != layers[0]['L']:
                raise RossImportError(f'{el["name"]}.L = {el["L"]} m: differs from '
                                      f'{layers[0]["name"]} on the same span n = {n}')
        carrying = max(layers, key=lambda el: el['ei'])  # max() keeps the first of ties
        spans.append([carrying] + [el for el in layers if el is not carrying])
    shear = {el['shear'] for el in shaft}
    if len(shear) > 1:
        raise RossImportError('shaft elements: shear_effects differs between elements '
                              '(the rig description has one shear_deformation)')
    damping = {(el['alpha'], el['beta']) for el in shaft}
    if len(damping) > 1:
        raise RossImportError('shaft elements: alpha/beta (element Rayleigh damping) differ '
                              'between elements; the rig description has one damping')
    return spans, shear.pop(), damping.pop()


def _check_node(node, n_nodes, what):
    if isinstance(node, bool) or not isinstance(node, int) or not 1 <= node <= n_nodes:
        raise RossImportError(f'{what}: node {node!r} is not on the rotor (nodes 1..{n_nodes})')
    return node


def ross_to_rig(data, *, probe_nodes=None, probe_angles_deg=None, exciter_nodes=(),
                speed_hz=None, unbalance=None):
    """
    Convert a parsed ROSS rotor file into the ``rig:`` mapping.

    Node arguments are in our numbering (1-based; ROSS node n is node n + 1).

    :param data: the dict `read_ross_file` returns.
    :param probe_nodes: the nodes of the probe pairs (one pair each, >= 1); default three:
        bearing 1, the node midway between the first two bearings, bearing 2.
    :param probe_angles_deg: the two axes of every probe pair [deg from +x towards +y];
        default (0, 90).
    :param exciter_nodes: nodes of the exciters (AMBs or shakers), named 'exciter',
        'exciter_2', ...; default none.
    :param speed_hz: running speed [Hz]; default ROSS's ``rated_w``, else the middle of the
        range every bearing and seal table covers.
    :param unbalance: ``(node, eccentricity_m)`` for the disk at that node; default none.
    :return: ``(rig, warnings)``: the mapping (plain dicts, lists, floats) and the list of
        things not carried over, each naming the element and field.
    :raises RossImportError: malformed file or unsupported content, naming the element;
        its ``warnings`` are those gathered before the error.
    """
    warnings = _Warnings()
    try:
        rig = _convert(data, warnings, probe_nodes, probe_angles_deg, exciter_nodes,
                       speed_hz, unbalance)
    except RossImportError as exc:
        exc.warnings = list(warnings.flush())
        raise
    return rig, list(warnings.flush())


def _major_version(data):
    """Return the major version of the ROSS that wrote the file; None when unknown."""
    try:
        return int(str(data.get('ross_version', '')).split('.')[0])
    except ValueError:
        return None


def _rotor_damping(params, shaft_damping, warnings):
    """
    Return the rig's ``damping`` mapping from ROSS's rotor-level and element damping.

    As ROSS 3.1 chooses (``ross/rotor_assembly.py``, ``Rotor._build_base_matrices``): the
    rotor's ``parameters.alpha/beta`` is D = a M + b K of the rotor without its bearings
    ([1/s], [s]), the rig's Rayleigh damping exactly, and ROSS then ignores the elements'
    and the modal damping, and so does this (warned if given). Without it, modal damping
    (``modal_damping_ratio``, a list, possibly empty, and ``default_damping_ratio`` for the
    modes after it) is the rig's ``modal_damping_ratios`` and
    ``modal_default_damping_ratio`` [-], built from the same modes (`assembly.
    modal_damping_matrix`). ROSS given modal and element damping uses neither (its rotor
    damping is alpha M + beta K = 0, with a warning), and so does this, saying so. Element
    damping alone is carried over as Rayleigh damping with a warning.
    """
    alpha, beta = (_number(0 if params.get(key) is None else params[key], f'parameters.{key}',
                           minimum=0.0) for key in ('alpha', 'beta'))
    modal = params.get('modal_damping_ratio')
    if alpha or beta:
        if any(shaft_damping):
            warnings.append('shaft elements: alpha/beta (element damping) ignored, as ROSS '
                            'ignores them when the rotor has parameters.alpha/beta')
        if _carries_something(modal):
            warnings.append('parameters.modal_damping_ratio ignored, as ROSS ignores it when '
                            'the rotor has parameters.alpha/beta')
        return {'rayleigh_mass_per_s': alpha, 'rayleigh_stiffness_s': beta}
    if modal is not None:
        if not isinstance(modal, list):
            modal = [modal]   # ROSS takes a scalar as one ratio (np.atleast_1d)
        ratios = [_number(v, f'parameters.modal_damping_ratio[{i}]', minimum=0.0)
                  for i, v in enumerate(modal)]
        default = params.get('default_damping_ratio')
        default = _number(0 if default is None else default,
                          'parameters.default_damping_ratio', minimum=0.0)
        if any(shaft_damping):
            warnings.append('shaft elements: alpha/beta (element damping) and '
                            'parameters.modal_damping_ratio both given: ROSS 3.1 then uses '
                            'neither (its rotor damping is alpha M + beta K = 0), nor does '
                            'the rig')
            return {'rayleigh_mass_per_s': 0.0, 'rayleigh_stiffness_s': 0.0}
        return {'rayleigh_mass_per_s': 0.0, 'rayleigh_stiffness_s': 0.0,
                'modal_damping_ratios': ratios, 'modal_default_damping_ratio': default}
    alpha, beta = shaft_damping
    if alpha or beta:
        warnings.append(f'shaft elements: alpha = {alpha:g} 1/s, beta = {beta:g} s carried '
                        'over as damping; ROSS damps the shaft elements only')
    return {'rayleigh_mass_per_s': alpha, 'rayleigh_stiffness_s': beta}


def _convert(data, warnings, probe_nodes, probe_angles_deg, exciter_nodes, speed_hz,
             unbalance):
    """`ross_to_rig`'s work; warnings are appended to ``warnings``."""
    major = _major_version(data)
    ross3 = major is not None and major >= 3
    params = data.get('parameters') or {}
    if not isinstance(params, dict):
        raise RossImportError(f'parameters: expected a table, got {params!r}')
    _unknown_keys(params, _PARAMETER_KEYS, 'parameters', warnings)
    groups = _parse_elements(data)
    shaft = [_shaft_element(name, el, warnings) for name, el in groups['ShaftElement']]
    spans, shear, shaft_damping = _spans(shaft)
    n_nodes = len(spans) + 1
    materials = _materials(spans, warnings)

    sections, sleeves = [], []
    for k, layers in enumerate(spans):
        main = layers[0]
        sections.append({'length_m': main['L'], 'outer_diameter_m': main['od'],
                         'inner_diameter_m': main['id'], 'material': main['material_name'],
                         'n_elements': 1})
        for el in layers[1:]:
            sleeves.append({'element': k + 1, 'outer_diameter_m': el['od'],
                            'inner_diameter_m': el['id'], 'material': el['material_name']})

    disks = []
    for name, el in groups['DiskElement']:
        _unknown_keys(el, _DISK_KEYS, name, warnings)
        n = _number(_required(el, 'n', name), f'{name}.n', minimum=0, integer=True)
        if n >= n_nodes:
            raise RossImportError(f'{name}.n = {n}: not a shaft node (ROSS nodes 0..'
                                  f'{n_nodes - 1})')
        disks.append({'node': n + 1,
                      'mass_kg': _number(_required(el, 'm', name), f'{name}.m', minimum=0.0),
                      'polar_inertia_kg_m2': _number(_required(el, 'Ip', name), f'{name}.Ip',
                                                     minimum=0.0),
                      'diametral_inertia_kg_m2': _number(_required(el, 'Id', name),
                                                         f'{name}.Id', minimum=0.0),
                      'unbalance_eccentricity_m': 0.0, 'unbalance_phase_rad': 0.0})
    disks.sort(key=lambda d: d['node'])
    if unbalance is not None:
        node, eccentricity_m = unbalance
        hit = [d for d in disks if d['node'] == node]
        if not hit:
            raise RossImportError(f'unbalance: no disk at node {node!r} (disks at nodes '
                                  f'{", ".join(str(d["node"]) for d in disks) or "none"})')
        hit[0]['unbalance_eccentricity_m'] = _number(eccentricity_m, 'unbalance eccentricity',
                                                     minimum=0.0)
    elif disks:
        warnings.append('disks: no unbalance (ROSS files carry none); every '
                        'unbalance_eccentricity_m is 0')

    supports = {'BearingElement': [], 'SealElement': []}
    for cls in supports:
        for name, el in groups[cls]:
            node, tag, frequency, table, interpolation = _bearing(
                name, el, n_nodes, warnings, ross3)
            if cls == 'BearingElement':
                _negative_direct(name, node, frequency, table, warnings)
            supports[cls].append((node, tag, frequency, table, interpolation))
        supports[cls].sort(key=lambda b: b[0])
    if not supports['BearingElement']:
        raise RossImportError('no BearingElement: the rotor has no support')
    tables = [b for cls in supports.values() for b in cls if b[2] is not None and len(b[2]) > 1]
    bearings = [_rig_bearing(n + 1, *rest) for n, *rest in supports['BearingElement']]
    seals = [_rig_bearing(n + 1, *rest) for n, *rest in supports['SealElement']]

    low_hz = max((b[2][0] for b in tables), default=None)
    high_hz = min((b[2][-1] for b in tables), default=None)
    if tables:
        low_hz, high_hz = low_hz / (2 * math.pi), high_hz / (2 * math.pi)
        if low_hz > high_hz:
            raise RossImportError('bearings/seals: their speed tables have no common range')
    damping = _rotor_damping(params, shaft_damping, warnings)
    if 'modal_damping_ratios' in damping:
        for node, tag, frequency, *_rest in supports['BearingElement'] + supports['SealElement']:
            if frequency is not None and len(frequency) > 1 and frequency[0] > 0.0:
                raise RossImportError(
                    f'parameters.modal_damping_ratio: ROSS builds modal damping from the '
                    f'modes at standstill, with the bearings at speed 0, but {tag!r} (node '
                    f'{node + 1}) is tabulated from {frequency[0]:g} rad/s only (ROSS '
                    'extrapolates there, the rig does not); refusing')
    if speed_hz is None and params.get('rated_w') is not None:
        speed_hz = _number(params['rated_w'], 'parameters.rated_w', minimum=0.0,
                           strict=True) / (2 * math.pi)
    if speed_hz is None:
        if not tables:
            raise RossImportError('no speed: the file has no rated_w and no bearing table; '
                                  'give the speed')
        speed_hz = 0.5 * (low_hz + high_hz)
    speed_hz = _number(speed_hz, 'speed [Hz]', minimum=0.0, strict=True)
    if tables and not low_hz <= speed_hz <= high_hz:
        raise RossImportError(f'speed {speed_hz:g} Hz is outside the range every bearing and '
                              f'seal table covers ({low_hz:g} .. {high_hz:g} Hz)')

    angles = list(DEFAULT_PROBE_ANGLES_DEG if probe_angles_deg is None else probe_angles_deg)
    if len(angles) != 2:
        raise RossImportError(f'probe angles: expected two, got {len(angles)}')
    angles = [_number(a, 'probe angle [deg]') for a in angles]
    if math.isclose(math.sin(math.radians(angles[1] - angles[0])), 0.0, abs_tol=1e-9):
        raise RossImportError(f'probe angles {angles[0]:g}, {angles[1]:g} deg are parallel')
    if probe_nodes is None:
        first, second = bearings[0]['node'], bearings[min(1, len(bearings) - 1)]['node']
        probe_nodes = [first, (first + second) // 2, second]
        names = ['bearing_1', 'midspan', 'bearing_2']
    else:
        probe_nodes = list(probe_nodes)
        if len(probe_nodes) < 1:
            raise RossImportError('probe nodes: expected one or more, got none')
        names = [f'node_{node}' for node in probe_nodes]
    probes = [{'name': name, 'node': _check_node(node, n_nodes, f'probe {name}'),
               'angles_deg': angles} for name, node in zip(names, probe_nodes)]
    exciters = []
    for i, node in enumerate(exciter_nodes or ()):
        name = 'exciter' if i == 0 else f'exciter_{i + 1}'
        exciters.append({'name': name, 'node': _check_node(node, n_nodes, name)})

    rig = {
        'materials': materials,
        'shaft': {'shear_deformation': shear, 'sections': sections, 'sleeves': sleeves},
        'disks': disks,
        'bearings': bearings,
        'seals': seals,
        'exciters': exciters,
        'probes': probes,
        'damping': damping,
        'speed_hz': speed_hz,
        'gravity_m_per_s2': 9.81,
    }
    return rig


def ross_version(data):
    """Return the ``ross_version`` a file was written by, or ``'unknown'``."""
    return str(data.get('ross_version', 'unknown'))
