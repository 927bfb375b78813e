# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter sets as dataclasses, loaded from YAML with strict validation.

Every key carries its SI unit in its name (``stiffness_n_per_m``). Node and element numbers
are 1-based, as in the paper (elements 1..n, nodes 1..n+1); code that indexes arrays converts
explicitly (``index = number - 1``).

Loading is strict: an unknown key, a missing key, a wrong type or an impossible value raises
`ConfigError` naming the dotted key path (``bearings[1].stiffness_n_per_m``).
"""

import dataclasses
from dataclasses import dataclass
from dataclasses import field
import math
from pathlib import Path
import re
import typing

import yaml


_YAML11_FLOAT = re.compile(r'[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+')


class ConfigError(ValueError):
    """A parameter file or parameter set is invalid; the message names the key."""


def _spec(minimum=None, maximum=None, *, exclusive_minimum=False, doc=''):
    """Field metadata: the admissible range of a number and its description."""
    return {'min': minimum, 'max': maximum, 'excl_min': exclusive_minimum, 'doc': doc}


def positive(doc=''):
    """Field metadata for a strictly positive number."""
    return _spec(0.0, None, exclusive_minimum=True, doc=doc)


def non_negative(doc=''):
    """Field metadata for a number >= 0."""
    return _spec(0.0, None, doc=doc)


@dataclass(frozen=True)
class Material:
    """Isotropic, linear-elastic shaft material."""

    youngs_modulus_pa: float = field(metadata=positive('Young modulus E [Pa]'))
    poisson_ratio: float = field(metadata=_spec(0.0, 0.5, doc='Poisson ratio nu [-]'))
    density_kg_per_m3: float = field(metadata=positive('density rho [kg/m^3]'))


@dataclass(frozen=True)
class Shaft:
    """Uniform solid shaft divided into equal Timoshenko elements."""

    length_m: float = field(metadata=positive('shaft length [m]'))
    diameter_m: float = field(metadata=positive('shaft diameter [m]'))
    n_elements: int = field(metadata=_spec(1, 10000, doc='number of finite elements [-]'))
    shear_deformation: bool = field(
        default=True, metadata={'doc': 'Timoshenko shear deformation on (else Euler-Bernoulli)'})

    @property
    def n_nodes(self) -> int:
        """Number of nodes [-] (n_elements + 1)."""
        return self.n_elements + 1

    @property
    def element_length_m(self) -> float:
        """Length of one element [m]."""
        return self.length_m / self.n_elements


@dataclass(frozen=True)
class Disk:
    """Rigid disk (an annulus on the shaft) carrying the unbalance."""

    node: int = field(metadata=_spec(1, None, doc='node number of the disk (1-based)'))
    outer_diameter_m: float = field(metadata=positive('disk outer diameter [m]'))
    thickness_m: float = field(metadata=positive('disk thickness [m]'))
    unbalance_eccentricity_m: float = field(
        metadata=non_negative('mass-centre eccentricity of the disk [m]'))
    unbalance_phase_rad: float = field(
        default=0.0,
        metadata={'doc': 'angle of the unbalance from the shaft reference mark [rad]'})


@dataclass(frozen=True)
class Bearing:
    """Isotropic bearing acting on both lateral displacements of a node."""

    node: int = field(metadata=_spec(1, None, doc='node number of the bearing (1-based)'))
    stiffness_n_per_m: float = field(metadata=non_negative('radial stiffness [N/m]'))
    damping_n_s_per_m: float = field(metadata=non_negative('radial damping [N s/m]'))


@dataclass(frozen=True)
class ProbePair:
    """A horizontal (x) and vertical (y) proximity probe at one node."""

    name: str = field(metadata={'doc': 'label of the probe pair'})
    node: int = field(metadata=_spec(1, None, doc='node number of the probes (1-based)'))


@dataclass(frozen=True)
class Amb:
    """Active magnetic bearing used as a force actuator."""

    node: int = field(metadata=_spec(1, None, doc='node number of the AMB (1-based)'))


@dataclass(frozen=True)
class Damping:
    """Structural (Rayleigh) damping of the shaft, added to the bearings' damping."""

    rayleigh_mass_per_s: float = field(default=0.0, metadata=non_negative(
        'coefficient a of D = a M + b K [1/s]'))
    rayleigh_stiffness_s: float = field(default=0.0, metadata=non_negative(
        'coefficient b of D = a M + b K [s]'))


@dataclass(frozen=True)
class RigConfig:
    """The rotor-bearing rig: geometry, material, supports, actuator and sensors."""

    material: Material
    shaft: Shaft
    disk: Disk
    bearings: tuple[Bearing, ...]
    amb: Amb
    probes: tuple[ProbePair, ...]
    damping: Damping = field(default_factory=Damping)
    speed_hz: float = field(default=27.0, metadata=non_negative('running speed [Hz]'))
    gravity_m_per_s2: float = field(default=9.81, metadata=non_negative(
        'gravity, acting along -y [m/s^2]'))

    def __post_init__(self):
        """Check the cross-field constraints (node numbers on the shaft)."""
        n_nodes = self.shaft.n_nodes
        nodes = [('disk.node', self.disk.node), ('amb.node', self.amb.node)]
        nodes += [(f'bearings[{i}].node', b.node) for i, b in enumerate(self.bearings)]
        nodes += [(f'probes[{i}].node', p.node) for i, p in enumerate(self.probes)]
        for key, node in nodes:
            if not 1 <= node <= n_nodes:
                raise ConfigError(f'{key}: node {node} is not on the shaft (nodes 1..{n_nodes})')
        if len(self.bearings) < 1:
            raise ConfigError('bearings: at least one bearing is needed')
        if self.disk.outer_diameter_m <= self.shaft.diameter_m:
            raise ConfigError('disk.outer_diameter_m: must exceed shaft.diameter_m')

    def with_speed(self, speed_hz: float) -> 'RigConfig':
        """Return a copy running at another speed [Hz]."""
        return dataclasses.replace(self, speed_hz=speed_hz)


def _coerce(value, typ, path):
    """Convert a YAML value to the annotated type, or raise ConfigError naming `path`."""
    origin = typing.get_origin(typ)
    if dataclasses.is_dataclass(typ):
        hook = getattr(typ, 'from_config', None)  # a type with its own YAML forms (presets)
        return hook(value, path) if hook is not None else from_dict(typ, value, path)
    if origin is tuple:
        (item_type, _ellipsis) = typing.get_args(typ)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f'{path}: expected a list, got {type(value).__name__}')
        return tuple(_coerce(v, item_type, f'{path}[{i}]') for i, v in enumerate(value))
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f'{path}: expected true or false, got {value!r}')
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f'{path}: expected an integer, got {value!r}')
        return value
    if typ is float:
        if isinstance(value, str) and _YAML11_FLOAT.fullmatch(value.strip()):
            # PyYAML (YAML 1.1) reads 201.1e9 (no exponent sign) as a string; accept it
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{path}: expected a number, got {value!r}')
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f'{path}: expected a finite number, got {value!r}')
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ConfigError(f'{path}: expected a string, got {value!r}')
        return value
    raise TypeError(f'{path}: unsupported field type {typ!r}')  # a bug in the dataclass


def _check_range(value, meta, path):
    """Raise ConfigError if a number is outside the range in the field metadata."""
    lo, hi = meta.get('min'), meta.get('max')
    if lo is not None and (value < lo or (meta.get('excl_min') and value == lo)):
        relation = '>' if meta.get('excl_min') else '>='
        raise ConfigError(f'{path}: {value!r} is out of range (must be {relation} {lo})')
    if hi is not None and value > hi:
        raise ConfigError(f'{path}: {value!r} is out of range (must be <= {hi})')


def from_dict(cls, data, path=''):
    """
    Build dataclass `cls` from a mapping, strictly.

    Unknown keys, missing required keys, wrong types and out-of-range numbers raise
    `ConfigError` with the dotted key path.
    """
    if not isinstance(data, dict):
        raise ConfigError(f'{path or "<root>"}: expected a mapping, got {type(data).__name__}')
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        where = f'{path}.' if path else ''
        raise ConfigError(f'unknown key {where}{unknown[0]} (known: {", ".join(sorted(fields))})')
    kwargs = {}
    for name, f in fields.items():
        key_path = f'{path}.{name}' if path else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f'missing key {key_path}')
            continue
        value = _coerce(data[name], hints[name], key_path)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            _check_range(value, f.metadata, key_path)
        kwargs[name] = value
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f'{path + ": " if path else ""}{exc}') from None


def to_dict(obj) -> dict:
    """Inverse of `from_dict`: a plain mapping (tuples as lists) for YAML or JSON."""
    def plain(value):
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value
    return {k: plain(v) for k, v in dataclasses.asdict(obj).items()}


def rig_from_dict(data, source='') -> RigConfig:
    """
    Build a `RigConfig` from a mapping (e.g. the ``rig`` of a bag's ``/rig/info`` JSON).

    Validation is that of `load_rig` (`from_dict`): a ConfigError names ``source`` and the key.
    """
    try:
        return from_dict(RigConfig, data)
    except ConfigError as exc:
        raise ConfigError(f'{source}: {exc}' if source else str(exc)) from None


def config_differences(a, b) -> list:
    """
    Return the dotted key paths at which two parameter sets differ.

    `a` and `b` are dataclasses or their plain forms (`to_dict`, or JSON read back). A list of
    different length is one difference at its key (``bearings``); otherwise lists (and tuples)
    are compared item by item (``bearings[0].stiffness_n_per_m``).
    """
    def walk(x, y, path):
        if isinstance(x, dict) and isinstance(y, dict):
            out = []
            for key in sorted(set(x) | set(y)):
                sub = f'{path}.{key}' if path else key
                out += walk(x.get(key), y.get(key), sub) if key in x and key in y else [sub]
            return out
        if isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)) and len(x) == len(y):
            return [d for i, (u, v) in enumerate(zip(x, y)) for d in walk(u, v, f'{path}[{i}]')]
        return [] if x == y else [path]

    def plain(x):
        return to_dict(x) if dataclasses.is_dataclass(x) else x
    return walk(plain(a), plain(b), '')


def load_yaml(path, cls=RigConfig, section=None):
    """
    Load dataclass `cls` from a YAML file (optionally from one top-level `section`).

    Raises ConfigError naming the file and the key for any problem.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML ({exc})') from None
    if section is not None:
        if not isinstance(data, dict) or section not in data:
            raise ConfigError(f'{path}: missing section {section!r}')
        data = data[section]
    try:
        return from_dict(cls, data)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None


def packaged_config_path(file_name: str) -> Path:
    """Return the path of a packaged file under `config/` (installed share dir or source tree)."""
    from rotor_crack_monitor.paths import config_path  # no ROS import
    return config_path(file_name)


def load_section(cls, file_name: str, section: str, path=None):
    """Load dataclass `cls` from `section` of `path`, or of the packaged config/`file_name`."""
    return load_yaml(packaged_config_path(file_name) if path is None else path, cls,
                     section=section)


def default_rig_path() -> Path:
    """Return the path of the packaged `config/rig.yaml` (the paper's rig)."""
    return packaged_config_path('rig.yaml')


def load_rig(path=None) -> RigConfig:
    """Load the rig configuration, the paper's rig by default."""
    return load_section(RigConfig, 'rig.yaml', 'rig', path)
