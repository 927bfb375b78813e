# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Parameter sets as dataclasses, loaded from YAML with strict validation.

Every key carries its SI unit in its name (``stiffness_n_per_m``). Node and element numbers
are 1-based, as in the paper (elements 1..n, nodes 1..n+1); code that indexes arrays converts
explicitly (``index = number - 1``).

Loading is strict: an unknown key, a missing key, a wrong type or an impossible value raises
`ConfigError` naming the dotted key path (``bearings[1].stiffness_n_per_m``).

One configuration model:

- a field's range and description are its metadata (`_spec`, `positive`, `non_negative`);
  `check_fields`, called from the ``__post_init__`` of every parameter set with ranges, checks
  them wherever the set is built (`from_dict`, code, ``dataclasses.replace``);
- `override` is the one way to change keys of a loaded set (the CLI options, the rig node's
  parameters, `demo`): by dotted key, through `from_dict`, so the value is checked as if it
  were in the file and an error names the key;
- a file may start with ``extends: BASE`` (`read_config`): it then states only what differs
  from BASE (a path relative to the file, or a packaged config name), merged over it key by
  key (a list or a scalar replaces), and the result is validated as a whole file is.
"""

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
from dataclasses import field
from functools import cached_property
from functools import lru_cache
import math
import numbers
from pathlib import Path
import re
import typing
import warnings

import numpy as np
import yaml


_YAML11_FLOAT = re.compile(r'[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+')
#: Fastest rotor speed a model takes [Hz] (6e6 rpm, above any machine): the eigensolvers fail
#: at absurd speeds (ARPACK at 1e200 Hz).
MAX_ROTOR_SPEED_HZ = 1e5


class FormatUpgradeWarning(UserWarning):
    """A file of an older format was read and upgraded; the message names the version."""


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


_RANGED = {}   # dataclass -> ((field name, metadata), ...) of its fields with a range


def _ranged_fields(cls) -> tuple:
    """Return (name, metadata) of the fields of dataclass `cls` whose metadata has a range."""
    out = _RANGED.get(cls)
    if out is None:
        out = tuple((f.name, f.metadata) for f in dataclasses.fields(cls)
                    if f.metadata.get('min') is not None or f.metadata.get('max') is not None)
        _RANGED[cls] = out
    return out


def check_fields(obj) -> None:
    """
    Raise ConfigError naming the field if a number of dataclass `obj` is outside its range.

    The range is the field's metadata (`_spec`). Every parameter set with ranged fields calls
    this from its ``__post_init__``, so a set built in code or by ``dataclasses.replace`` is
    checked as one loaded from YAML is (`from_dict` names the whole dotted key). None (an
    optional field left out) and non-numbers (tuples) are not checked here.
    """
    for name, meta in _ranged_fields(type(obj)):
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            continue
        if not math.isfinite(value):
            raise ConfigError(f'{name}: expected a finite number, got {value!r}')
        _check_range(value, meta, name)


@dataclass(frozen=True)
class Material:
    """Isotropic, linear-elastic shaft material."""

    youngs_modulus_pa: float = field(metadata=positive('Young modulus E [Pa]'))
    # down to -1 (exclusive): ROSS's mass-only sleeve materials have E = G, nu = -0.5
    poisson_ratio: float = field(metadata=_spec(-1.0, 0.5, exclusive_minimum=True,
                                                doc='Poisson ratio nu [-]'))
    density_kg_per_m3: float = field(metadata=positive('density rho [kg/m^3]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        check_fields(self)


@dataclass(frozen=True)
class ShaftSegment:
    """A uniform (solid or hollow) tube of the shaft, cut into `n_elements` equal elements."""

    length_m: float = field(metadata=positive('length of the section [m]'))
    outer_diameter_m: float = field(metadata=positive('outer diameter [m]'))
    material: str = field(metadata={'doc': 'name of a material in `materials`'})
    n_elements: int = field(metadata=_spec(1, 10000, doc='number of equal elements [-]'))
    inner_diameter_m: float = field(default=0.0, metadata=non_negative(
        'bore diameter [m]; 0 for a solid section'))

    def __post_init__(self):
        """Check the ranges and that the bore is inside the section."""
        check_fields(self)
        if self.inner_diameter_m >= self.outer_diameter_m:
            raise ConfigError('inner_diameter_m: must be below outer_diameter_m')

    @property
    def is_solid(self) -> bool:
        """True for a section without a bore."""
        return self.inner_diameter_m == 0.0


@dataclass(frozen=True)
class Sleeve:
    """A further layer on one element's span (a hub or a sleeve): its matrices add up."""

    element: int = field(metadata=_spec(1, None, doc='element number it sits on (1-based)'))
    outer_diameter_m: float = field(metadata=positive('outer diameter [m]'))
    material: str = field(metadata={'doc': 'name of a material in `materials`'})
    inner_diameter_m: float = field(default=0.0, metadata=non_negative('bore diameter [m]'))

    def __post_init__(self):
        """Check the ranges and that the bore is inside the sleeve."""
        check_fields(self)
        if self.inner_diameter_m >= self.outer_diameter_m:
            raise ConfigError('inner_diameter_m: must be below outer_diameter_m')


@dataclass(frozen=True)
class Shaft:
    """The shaft: sections left to right, elements numbered across them, and sleeves."""

    sections: tuple[ShaftSegment, ...]
    sleeves: tuple[Sleeve, ...] = ()
    shear_deformation: bool = field(
        default=True, metadata={'doc': 'Timoshenko shear deformation on (else Euler-Bernoulli)'})

    def __post_init__(self):
        """Check that there is a section and that every sleeve sits on an element."""
        if not self.sections:
            raise ConfigError('sections: at least one section is needed')
        for i, sleeve in enumerate(self.sleeves):
            if sleeve.element > self.n_elements:
                raise ConfigError(f'sleeves[{i}].element: element {sleeve.element} is not on '
                                  f'the shaft (elements 1..{self.n_elements})')

    @property
    def n_elements(self) -> int:
        """Number of finite elements [-] over all sections."""
        return sum(s.n_elements for s in self.sections)

    @property
    def n_nodes(self) -> int:
        """Number of nodes [-] (n_elements + 1)."""
        return self.n_elements + 1

    @property
    def length_m(self) -> float:
        """Length of the shaft [m]."""
        return float(sum(s.length_m for s in self.sections))

    @cached_property
    def node_positions_m(self) -> np.ndarray:
        """Axial position z of each node [m], shape (n_nodes,), node 1 at z = 0."""
        parts, start = [np.zeros(1)], 0.0
        for s in self.sections:
            # linspace per section: one section gives exactly linspace(0, L, n + 1)
            parts.append(np.linspace(start, start + s.length_m, s.n_elements + 1)[1:])
            start += s.length_m
        return np.concatenate(parts)

    @cached_property
    def element_lengths_m(self) -> np.ndarray:
        """Length of each element [m], shape (n_elements,)."""
        return np.concatenate([np.full(s.n_elements, s.length_m / s.n_elements)
                               for s in self.sections])

    def section_of(self, element: int) -> ShaftSegment:
        """Return the section that element number `element` (1-based) belongs to."""
        if not 1 <= element <= self.n_elements:
            raise ValueError(f'element {element} is not on the shaft (1..{self.n_elements})')
        for s in self.sections:
            if element <= s.n_elements:
                return s
            element -= s.n_elements
        raise AssertionError('unreachable')  # pragma: no cover


@dataclass(frozen=True)
class Disk:
    """
    Rigid disk: an annulus of a material on the shaft, or given by its mass and inertias.

    Exactly one form: (outer_diameter_m, thickness_m, material), whose bore is the shaft's
    outer diameter at the node, or (mass_kg, polar_inertia_kg_m2, diametral_inertia_kg_m2).
    """

    node: int = field(metadata=_spec(1, None, doc='node number of the disk (1-based)'))
    unbalance_eccentricity_m: float = field(
        default=0.0, metadata=non_negative('mass-centre eccentricity of the disk [m]'))
    unbalance_phase_rad: float = field(
        default=0.0,
        metadata={'doc': 'angle of the unbalance from the shaft reference mark [rad]'})
    outer_diameter_m: typing.Optional[float] = field(
        default=None, metadata=positive('disk outer diameter [m] (geometric form)'))
    thickness_m: typing.Optional[float] = field(
        default=None, metadata=positive('disk thickness [m] (geometric form)'))
    material: typing.Optional[str] = field(
        default=None, metadata={'doc': 'name of a material in `materials` (geometric form)'})
    mass_kg: typing.Optional[float] = field(
        default=None, metadata=positive('disk mass [kg] (inertial form)'))
    polar_inertia_kg_m2: typing.Optional[float] = field(
        default=None, metadata=non_negative('polar moment of inertia Ip [kg m^2]'))
    diametral_inertia_kg_m2: typing.Optional[float] = field(
        default=None, metadata=non_negative('diametral moment of inertia Id [kg m^2]'))

    _GEOMETRIC = ('outer_diameter_m', 'thickness_m', 'material')
    _INERTIAL = ('mass_kg', 'polar_inertia_kg_m2', 'diametral_inertia_kg_m2')

    def __post_init__(self):
        """Check the ranges and that exactly one of the two forms is given, completely."""
        check_fields(self)
        geo = [getattr(self, k) is not None for k in self._GEOMETRIC]
        ine = [getattr(self, k) is not None for k in self._INERTIAL]
        if any(geo) and any(ine):
            raise ConfigError('give either the geometric form (' + ', '.join(self._GEOMETRIC)
                              + ') or the inertial form (' + ', '.join(self._INERTIAL) + ')')
        form = self._GEOMETRIC if any(geo) else self._INERTIAL
        missing = [k for k in form if getattr(self, k) is None]
        if missing:
            raise ConfigError(f'{missing[0]}: missing (a disk needs {", ".join(form)})')

    @property
    def is_geometric(self) -> bool:
        """True for the annulus form."""
        return self.outer_diameter_m is not None


_COEFFICIENTS = tuple(f'{kind}{ij}_{unit}'
                      for kind, unit in (('k', 'n_per_m'), ('c', 'n_s_per_m'), ('m', 'kg'))
                      for ij in ('xx', 'xy', 'yx', 'yy'))


INTERPOLATIONS = ('linear', 'pchip', 'ross_spline')   # of a bearing's speed_hz table


def _coefficient(doc):
    return field(default=(), metadata={'doc': doc + '; one value, or one per speed_hz'})


@dataclass(frozen=True)
class Bearing:
    """
    Bearing or seal on the lateral displacements (x, y) of one node.

    The force on the shaft is -(K q + C q' + M q''), q = [x, y], with K, C, M (2, 2) whose
    entries are constant or tabulated over `speed_hz` and interpolated (`interpolation`,
    default linear).
    `stiffness_n_per_m` and `damping_n_s_per_m` are the isotropic shorthand (kxx = kyy,
    cxx = cyy, no cross terms) and exclude the full form.
    """

    node: int = field(metadata=_spec(1, None, doc='node number of the bearing (1-based)'))
    name: str = field(default='', metadata={'doc': 'label of the bearing'})
    stiffness_n_per_m: typing.Optional[float] = field(
        default=None, metadata=non_negative('isotropic radial stiffness [N/m]'))
    damping_n_s_per_m: typing.Optional[float] = field(
        default=None, metadata=non_negative('isotropic radial damping [N s/m]'))
    speed_hz: tuple[float, ...] = field(default=(), metadata={
        'doc': 'speeds [Hz] of the coefficient tables, increasing; empty: constant'})
    interpolation: str = field(default='linear', metadata={
        'doc': 'between table speeds: linear; pchip (ROSS 3: scipy PchipInterpolator, '
               'shape-preserving cubic through 3+ points, linear through 2); or ross_spline '
               '(ROSS 2: a cubic smoothing spline, scipy UnivariateSpline with s = n, for 4+ '
               'points; a polynomial through 2 or 3)'})
    kxx_n_per_m: tuple[float, ...] = _coefficient('K_xx [N/m]')
    kxy_n_per_m: tuple[float, ...] = _coefficient('K_xy [N/m] (x force per y displacement)')
    kyx_n_per_m: tuple[float, ...] = _coefficient('K_yx [N/m]')
    kyy_n_per_m: tuple[float, ...] = _coefficient('K_yy [N/m]')
    cxx_n_s_per_m: tuple[float, ...] = _coefficient('C_xx [N s/m]')
    cxy_n_s_per_m: tuple[float, ...] = _coefficient('C_xy [N s/m]')
    cyx_n_s_per_m: tuple[float, ...] = _coefficient('C_yx [N s/m]')
    cyy_n_s_per_m: tuple[float, ...] = _coefficient('C_yy [N s/m]')
    mxx_kg: tuple[float, ...] = _coefficient('M_xx [kg]')
    mxy_kg: tuple[float, ...] = _coefficient('M_xy [kg]')
    myx_kg: tuple[float, ...] = _coefficient('M_yx [kg]')
    myy_kg: tuple[float, ...] = _coefficient('M_yy [kg]')

    def __post_init__(self):
        """Check the ranges, the forms, the table's speeds and each coefficient's length."""
        check_fields(self)
        full = [k for k in _COEFFICIENTS + ('speed_hz',) if getattr(self, k)]
        short = [k for k in ('stiffness_n_per_m', 'damping_n_s_per_m')
                 if getattr(self, k) is not None]
        if full and short:
            raise ConfigError(f'{short[0]}: the isotropic shorthand excludes the full form '
                              f'({full[0]})')
        if self.interpolation not in INTERPOLATIONS:
            raise ConfigError(f'interpolation: {self.interpolation!r} is not one of '
                              + ', '.join(repr(v) for v in INTERPOLATIONS))
        speeds = np.asarray(self.speed_hz, dtype=float)
        if speeds.size and (np.any(speeds < 0.0) or np.any(speeds > MAX_ROTOR_SPEED_HZ)
                            or np.any(np.diff(speeds) <= 0.0)):
            raise ConfigError(f'speed_hz: must be >= 0 and <= {MAX_ROTOR_SPEED_HZ:g} Hz, and '
                              'strictly increasing')
        for key in _COEFFICIENTS:
            n = len(getattr(self, key))
            if n > 1 and n != speeds.size:
                raise ConfigError(f'{key}: {n} values for {speeds.size} speed_hz entries '
                                  '(give one value, or one per speed)')

    def with_stiffness_scaled(self, factor: float) -> 'Bearing':
        """Return this bearing with every stiffness coefficient times `factor` [-]."""
        if self.stiffness_n_per_m is not None:
            return dataclasses.replace(self, stiffness_n_per_m=self.stiffness_n_per_m * factor)
        return dataclasses.replace(self, **{
            k: tuple(v * factor for v in getattr(self, k)) for k in _COEFFICIENTS
            if k.startswith('k')})

    @property
    def label(self) -> str:
        """Return the name, or 'node N' when unnamed."""
        return self.name or f'node {self.node}'

    @property
    def is_speed_dependent(self) -> bool:
        """True when a coefficient is tabulated over speed."""
        return any(len(getattr(self, k)) > 1 for k in _COEFFICIENTS)

    @property
    def speed_range_hz(self) -> tuple[float, float]:
        """Speeds [Hz] the tables cover; (0, inf) for constant coefficients."""
        if not self.is_speed_dependent:
            return 0.0, math.inf
        return float(self.speed_hz[0]), float(self.speed_hz[-1])

    def covers(self, speed_hz: float) -> bool:
        """Return whether the tables cover the speed [Hz] (to 1e-9 of their top: rounding)."""
        lo, hi = self.speed_range_hz
        return lo - 1e-9 * hi <= speed_hz <= hi + 1e-9 * hi

    def coefficients_at(self, speed_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return K [N/m], C [N s/m], M [kg], each (2, 2), at the shaft speed [Hz].

        :raises ConfigError: the speed is outside the tables (no extrapolation).
        """
        if not self.covers(speed_hz):
            lo, hi = self.speed_range_hz
            raise ConfigError(f'bearing {self.label!r}: speed {speed_hz:g} Hz is outside its '
                              f'speed_hz table ({lo:g}..{hi:g} Hz)')
        if self.stiffness_n_per_m is not None or self.damping_n_s_per_m is not None:
            k, c = self.stiffness_n_per_m or 0.0, self.damping_n_s_per_m or 0.0
            return k * np.eye(2), c * np.eye(2), np.zeros((2, 2))

        def value(key):
            v = getattr(self, key)
            if len(v) == 0:
                return 0.0
            if len(v) == 1:
                return float(v[0])
            if self.interpolation == 'linear' or (self.interpolation == 'pchip'
                                                  and len(v) == 2):
                return float(np.interp(speed_hz, self.speed_hz, v))
            import scipy.interpolate   # only for a rotor that asks for it
            if self.interpolation == 'pchip':
                # ROSS 3's tables: passes through the points and does not overshoot them
                return float(scipy.interpolate.PchipInterpolator(self.speed_hz, v)(speed_hz))
            if len(v) >= 4:
                return float(scipy.interpolate.UnivariateSpline(self.speed_hz, v)(speed_hz))
            return float(scipy.interpolate.interp1d(self.speed_hz, v,
                                                    kind=len(v) - 1)(speed_hz))
        out = np.array([value(k) for k in _COEFFICIENTS]).reshape(3, 2, 2)
        return out[0], out[1], out[2]


@dataclass(frozen=True)
class ProbePair:
    """
    Two proximity probes at one node, each reading the displacement along its axis.

    A probe at angle a reads u = x cos(a) + y sin(a), a from +x (horizontal) towards +y (up):
    the default [0, 90] deg is the x and y pair; API 670 mounting is [45, 135] deg.
    """

    name: str = field(metadata={'doc': 'label of the probe pair'})
    node: int = field(metadata=_spec(1, None, doc='node number of the probes (1-based)'))
    angles_deg: tuple[float, ...] = field(default=(0.0, 90.0), metadata={
        'doc': 'mounting angle of each probe from +x towards +y [deg]'})

    def __post_init__(self):
        """Check the node number and that the two probes' axes are not parallel."""
        check_fields(self)
        if len(self.angles_deg) != 2:
            raise ConfigError(f'angles_deg: a pair has two probes, got {len(self.angles_deg)}')
        if abs(math.sin(math.radians(self.angles_deg[1] - self.angles_deg[0]))) < 0.1:
            raise ConfigError('angles_deg: the two probes are (nearly) parallel; they cannot '
                              'resolve the orbit')

    @property
    def directions(self) -> np.ndarray:
        """(2, 2) [cos a, sin a] of each probe [-]; exact 0 and 1 at multiples of 90 deg."""
        rad = np.radians(np.asarray(self.angles_deg, dtype=float))
        out = np.stack([np.cos(rad), np.sin(rad)], axis=1)
        return np.where(np.abs(out) < 1e-12, 0.0, out)


@dataclass(frozen=True)
class Exciter:
    """A force input [Fx, Fy] at one node: an active magnetic bearing or a shaker."""

    name: str = field(default='amb', metadata={'doc': 'label of the exciter'})
    node: int = field(default=1, metadata=_spec(1, None, doc='node number (1-based)'))

    def __post_init__(self):
        """Check the fields' ranges."""
        check_fields(self)


#: Modes slower than this [rad/s] (1 rpm) are rigid-body modes: no modal damping (ROSS's rule).
RIGID_MODE_RAD_PER_S = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class Damping:
    """
    Structural damping of the rotor, added to the bearings' and seals' damping.

    Either Rayleigh damping D = a M + b K (M, K of the rotor without its supports) or modal
    damping (ROSS 3's ``modal_damping_ratio``): the flexible undamped modes of the rotor at
    standstill, supports included, slowest first, get the damping ratios
    `modal_damping_ratios` and the modes after them `modal_default_damping_ratio`
    (`assembly.modal_damping_matrix`). Modal damping is on when either is given; the two
    kinds are exclusive.
    """

    rayleigh_mass_per_s: float = field(default=0.0, metadata=non_negative(
        'coefficient a of D = a M + b K [1/s]'))
    rayleigh_stiffness_s: float = field(default=0.0, metadata=non_negative(
        'coefficient b of D = a M + b K [s]'))
    modal_damping_ratios: tuple[float, ...] = field(default=(), metadata=_spec(
        0.0, 1.0, doc='damping ratios zeta [-] of the first flexible modes at standstill '
        '(supports included, rigid-body modes below 1 rpm skipped), slowest first'))
    modal_default_damping_ratio: float = field(default=0.0, metadata=_spec(
        0.0, 1.0, doc='damping ratio zeta [-] of the flexible modes after '
        'modal_damping_ratios'))

    def __post_init__(self):
        """Check the fields' ranges (each modal ratio too); Rayleigh and modal exclude."""
        check_fields(self)
        meta = next(f.metadata for f in dataclasses.fields(self)
                    if f.name == 'modal_damping_ratios')
        for i, ratio in enumerate(self.modal_damping_ratios):
            if not math.isfinite(ratio):
                raise ConfigError(f'modal_damping_ratios[{i}]: expected a finite number, got '
                                  f'{ratio!r}')
            _check_range(ratio, meta, f'modal_damping_ratios[{i}]')
        if self.modal and (self.rayleigh_mass_per_s or self.rayleigh_stiffness_s):
            raise ConfigError('modal_damping_ratios: give Rayleigh (rayleigh_*) or modal '
                              '(modal_*) damping, not both')

    @property
    def modal(self) -> bool:
        """True when the rotor has modal damping (a ratio given, or a default ratio > 0)."""
        return bool(self.modal_damping_ratios) or self.modal_default_damping_ratio > 0.0


@dataclass(frozen=True)
class RigConfig:
    """The rotor-bearing rig: materials, shaft, disks, supports, exciters and sensors."""

    materials: dict[str, Material]
    shaft: Shaft
    disks: tuple[Disk, ...]
    bearings: tuple[Bearing, ...]
    probes: tuple[ProbePair, ...]
    seals: tuple[Bearing, ...] = ()
    exciters: tuple[Exciter, ...] = ()
    damping: Damping = field(default_factory=Damping)
    speed_hz: float = field(default=27.0, metadata=_spec(0.0, MAX_ROTOR_SPEED_HZ,
                                                         doc='running speed [Hz]'))
    gravity_m_per_s2: float = field(default=9.81, metadata=non_negative(
        'gravity, acting along -y [m/s^2]'))

    def __post_init__(self):
        """Check the ranges and the cross-field constraints (node numbers, materials, counts)."""
        check_fields(self)
        n_nodes = self.shaft.n_nodes
        nodes = [(f'disks[{i}].node', d.node) for i, d in enumerate(self.disks)]
        for key in ('bearings', 'seals', 'exciters', 'probes'):
            nodes += [(f'{key}[{i}].node', x.node) for i, x in enumerate(getattr(self, key))]
        for key, node in nodes:
            if not 1 <= node <= n_nodes:
                raise ConfigError(f'{key}: node {node} is not on the shaft (nodes 1..{n_nodes})')
        names = [(f'shaft.sections[{i}].material', s.material)
                 for i, s in enumerate(self.shaft.sections)]
        names += [(f'shaft.sleeves[{i}].material', s.material)
                  for i, s in enumerate(self.shaft.sleeves)]
        names += [(f'disks[{i}].material', d.material) for i, d in enumerate(self.disks)
                  if d.material is not None]
        for key, name in names:
            if name not in self.materials:
                raise ConfigError(f'{key}: unknown material {name!r} (materials: '
                                  f'{", ".join(sorted(self.materials)) or "none"})')
        if len(self.bearings) < 1:
            raise ConfigError('bearings: at least one bearing is needed')
        seen = {}
        for i, e in enumerate(self.exciters):
            if e.name in seen:
                raise ConfigError(f'exciters[{i}].name: {e.name!r} is already the name of '
                                  f'exciters[{seen[e.name]}] (each exciter needs its own)')
            seen[e.name] = i
        if len(self.probes) < 1:
            raise ConfigError('probes: at least one pair is needed (the channels y1..y{2P} '
                              'of /rig/probes, docs/topic_contract.md)')
        for i, d in enumerate(self.disks):
            if d.is_geometric and d.outer_diameter_m <= self.shaft_outer_diameter_at(d.node):
                raise ConfigError(f'disks[{i}].outer_diameter_m: must exceed the shaft '
                                  'diameter at its node')
        self.check_speed(self.speed_hz, 'speed_hz')
        if self.damping.modal:
            for key in ('bearings', 'seals'):
                for i, b in enumerate(getattr(self, key)):
                    if not b.covers(0.0):
                        raise ConfigError(
                            f'damping.modal_damping_ratios: the modes are those at standstill, '
                            f'but {key}[{i}] ({b.label!r}) has no coefficients at 0 Hz (its '
                            f'table: {b.speed_range_hz[0]:g}..{b.speed_range_hz[1]:g} Hz)')

    def shaft_outer_diameter_at(self, node: int) -> float:
        """Largest outer diameter [m] of the sections meeting at `node` (a disk's bore)."""
        elements = [e for e in (node - 1, node) if 1 <= e <= self.shaft.n_elements]
        return max(self.shaft.section_of(e).outer_diameter_m for e in elements)

    def check_speed(self, speed_hz: float, key: str = 'speed_hz') -> None:
        """Raise ConfigError naming `key` if a bearing or seal table does not cover the speed."""
        for group in ('bearings', 'seals'):
            for i, b in enumerate(getattr(self, group)):
                if not b.covers(speed_hz):
                    lo, hi = b.speed_range_hz
                    raise ConfigError(f'{key}: {speed_hz:g} Hz is outside the speed_hz table '
                                      f'of {group}[{i}] ({b.label}: {lo:g}..{hi:g} Hz)')

    @property
    def speed_range_hz(self) -> tuple[float, float]:
        """Speeds [Hz] every bearing and seal table covers; (0, inf) if all are constant."""
        ranges = [b.speed_range_hz for b in self.bearings + self.seals]
        return max(r[0] for r in ranges), min(r[1] for r in ranges)

    @property
    def speed_dependent(self) -> bool:
        """True when a bearing or seal coefficient is tabulated over speed."""
        return any(b.is_speed_dependent for b in self.bearings + self.seals)

    @property
    def exciter(self) -> typing.Optional[Exciter]:
        """Return the first of the exciters, the paper's AMB; None for a machine without one."""
        return self.exciters[0] if self.exciters else None

    @property
    def n_force_pairs(self) -> int:
        """
        Return the number of [Fx, Fy] pairs on /rig/amb_force: max(1, number of exciters).

        A rotor without an exciter keeps one pair of zeros (docs/topic_contract.md), so its
        force stream and observer inputs are those of a rig with one idle exciter.
        """
        return max(1, len(self.exciters))

    @property
    def n_probe_pairs(self) -> int:
        """Return the number P >= 1 of probe pairs: /rig/probes carries y1..y{2P} [m]."""
        return len(self.probes)

    @property
    def n_probes(self) -> int:
        """Return the number 2P of probes (channels y1..y{2P} of /rig/probes) [-]."""
        return 2 * len(self.probes)

    def with_speed(self, speed_hz: float) -> 'RigConfig':
        """Return a copy running at another speed [Hz]."""
        return dataclasses.replace(self, speed_hz=speed_hz)

    _FIRST_FORM = ('material', 'disk', 'amb')   # the keys only the first rig form has

    @staticmethod
    def upgrade(data, source=''):
        """
        Return the mapping of a rig in the first (uniform shaft, one disk, one AMB) form.

        Rig files, bags' ``/rig/info`` and baselines written before the general description
        (docs/rotor_description.md) keep loading: ``material``, ``shaft.length_m``,
        ``shaft.diameter_m``, ``disk`` and ``amb`` become their general equivalents, which
        give the same model, with a `FormatUpgradeWarning` naming the form and `source` (the
        file, when known). Any other mapping is returned unchanged.
        """
        if not isinstance(data, dict) or not (set(RigConfig._FIRST_FORM) & set(data)):
            return data
        old = ', '.join(k for k in RigConfig._FIRST_FORM if k in data)
        warnings.warn(FormatUpgradeWarning(
            f'{source + ": " if source else ""}first rig form (uniform shaft, one disk, one '
            f'AMB; keys {old}) upgraded to the general rotor description '
            '(docs/rotor_description.md), which gives the same model'), stacklevel=2)
        out = {k: v for k, v in data.items() if k not in ('material', 'disk', 'amb')}
        if 'material' in data:
            out['materials'] = {'steel': data['material']}
        shaft = data.get('shaft')
        if isinstance(shaft, dict) and 'sections' not in shaft:
            legacy = ('length_m', 'diameter_m', 'n_elements')
            section = {'length_m': shaft.get('length_m'),
                       'outer_diameter_m': shaft.get('diameter_m'),
                       'n_elements': shaft.get('n_elements'), 'material': 'steel'}
            out['shaft'] = {'sections': [{k: v for k, v in section.items() if v is not None}],
                            **{k: v for k, v in shaft.items() if k not in legacy}}
        if 'disk' in data:
            disk = data['disk']
            out['disks'] = [dict(disk, material='steel') if isinstance(disk, dict) else disk]
        if 'amb' in data:
            out['exciters'] = [dict(data['amb'], name='amb') if isinstance(data['amb'], dict)
                               else data['amb']]
        return out


def _coerce(value, typ, path):
    """Convert a YAML value to the annotated type, or raise ConfigError naming `path`."""
    origin = typing.get_origin(typ)
    if origin is typing.Union:   # Optional[X]: YAML null or an X
        (inner,) = [a for a in typing.get_args(typ) if a is not type(None)]
        return None if value is None else _coerce(value, inner, path)
    if origin is dict:
        (key_type, item_type) = typing.get_args(typ)
        if not isinstance(value, dict):
            raise ConfigError(f'{path}: expected a mapping, got {type(value).__name__}')
        for key in value:
            if not isinstance(key, key_type):
                raise ConfigError(f'{path}: key {key!r} is not a {key_type.__name__}')
        return {k: _coerce(v, item_type, f'{path}.{k}') for k, v in value.items()}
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
    if hasattr(cls, 'upgrade'):   # a parameter set with an older form (RigConfig.upgrade)
        data = cls.upgrade(data)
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
        # 'field: why' (or 'field[i].sub: why') from a __post_init__ becomes 'path.field: why'
        # (the key's dotted path)
        text = str(exc)
        head = re.match(r'[A-Za-z_]\w*', text.split(':', 1)[0])
        if path and head is not None and head.group(0) in fields:
            raise ConfigError(f'{path}.{text}') from None
        raise ConfigError(f'{path + ": " if path else ""}{text}') from None


def _plain(value):
    """Return `value` as YAML would give it: dataclasses as mappings, sequences as lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
        return [_plain(v) for v in value]   # tuples, lists, array.array (ROS parameters)
    return value


def to_dict(obj) -> dict:
    """Inverse of `from_dict`: a plain mapping (tuples as lists) for YAML or JSON."""
    return _plain(obj)


def rig_from_dict(data, source='') -> RigConfig:
    """
    Build a `RigConfig` from a mapping (e.g. the ``rig`` of a bag's ``/rig/info`` JSON).

    Validation is that of `load_rig` (`from_dict`): a ConfigError names ``source`` and the key;
    a rig of the first form is upgraded with a warning naming ``source``.
    """
    try:
        return from_dict(RigConfig, RigConfig.upgrade(data, source))
    except ConfigError as exc:
        raise ConfigError(f'{source}: {exc}' if source else str(exc)) from None


_KEY_PART = re.compile(r'([A-Za-z_]\w*)((?:\[\d+\])*)')


def _key_parts(key: str) -> list:
    """Split a dotted key (``bearings[0].stiffness_n_per_m``) into names and list indices."""
    parts = []
    for segment in str(key).split('.'):
        match = _KEY_PART.fullmatch(segment)
        if match is None:
            raise ConfigError(f'{key}: not a dotted key (such as crack.depth or '
                              'bearings[0].stiffness_n_per_m)')
        parts.append(match.group(1))
        parts += [int(i) for i in re.findall(r'\[(\d+)\]', match.group(2))]
    return parts


def _set_key(data: dict, key: str, value) -> None:
    """Set dotted `key` of the plain mapping `data` to `value` (missing mappings are made)."""
    parts = _key_parts(key)
    node, where = data, ''
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ConfigError(f'{key}: {where} is not a list')
            if not 0 <= part < len(node):
                raise ConfigError(f'{key}: {where} has {len(node)} items (indices 0..'
                                  f'{len(node) - 1})')
            where = f'{where}[{part}]'
        else:
            if not isinstance(node, dict):
                raise ConfigError(f'{key}: {where} is not a mapping')
            where = f'{where}.{part}' if where else part
            if not last and part not in node:
                node[part] = {}   # a new entry of a mapping-typed key (exciters.NAME)
        if last:
            node[part] = value
        else:
            node = node[part]


def override(cfg, overrides: dict, labels: dict = None):
    """
    Return parameter set `cfg` with the keys in `overrides` ({dotted key: value}) changed.

    The one way the CLI options, the rig node's parameters and `demo` change a loaded
    configuration: the values go through `from_dict` as if they were in the file (types,
    ranges and the cross-field checks; a mapping or a dataclass replaces the key's whole
    value), in the order given. A ConfigError names the dotted key, after ``labels[key]``
    when given (the option or parameter the value came from: ``--crack-depth: crack.depth:
    0.7 is out of range (must be <= 0.5)``).
    """
    if not overrides:
        return cfg
    labels = labels or {}
    data = to_dict(cfg)
    for key, value in overrides.items():
        try:
            _set_key(data, key, _plain(value))
        except ConfigError as exc:
            raise ConfigError(f'{labels[key]}: {exc}' if key in labels else str(exc)) from None
    try:
        return from_dict(type(cfg), data)
    except ConfigError as exc:
        text = str(exc)
        for key in sorted(overrides, key=len, reverse=True):   # the most specific key first
            if key in labels and re.match(rf'(unknown key |missing key )?{re.escape(key)}\b',
                                          text):
                raise ConfigError(f'{labels[key]}: {text}') from None
        raise


def _strip_optional(typ):
    """Return X of Optional[X], else `typ`."""
    if typing.get_origin(typ) is typing.Union:
        (typ,) = [a for a in typing.get_args(typ) if a is not type(None)]
    return typ


def field_at(cls, key: str):
    """
    Return the dataclass Field that dotted `key` names in parameter set `cls`.

    ``field_at(MonitorConfig, 'judge.danger_windows')``; through a list or a mapping of sets
    give the item (``bearings[0].node``, ``exciters.shaker.waveform``).
    """
    typ, found = cls, None
    for part in _key_parts(key):
        typ = _strip_optional(typ)
        origin = typing.get_origin(typ)
        if origin is tuple and isinstance(part, int):
            typ = typing.get_args(typ)[0]
        elif origin is dict and isinstance(part, str):
            typ = typing.get_args(typ)[1]   # `part` is the entry's name
        elif dataclasses.is_dataclass(typ) and isinstance(part, str):
            fields = {f.name: f for f in dataclasses.fields(typ)}
            if part not in fields:
                raise ConfigError(f'{key}: unknown key {part!r} (known: '
                                  f'{", ".join(sorted(fields))})')
            found, typ = fields[part], typing.get_type_hints(typ)[part]
        else:
            raise ConfigError(f'{key}: {part!r} does not name a field')
    if found is None:
        raise ConfigError(f'{key}: names no field')
    return found


def field_default(f):
    """Return the default of dataclass Field `f` (dataclasses.MISSING if it has none)."""
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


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


def deep_merge(base: dict, over: dict) -> dict:
    """Return `base` with `over` merged in: mappings key by key, anything else replaces."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


EXTENDS = 'extends'   # the top-level key naming the file a config file varies


def _base_path(path: Path, name) -> Path:
    """Return the file `extends: name` of `path` names (beside it, else a packaged one)."""
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f'{path}: {EXTENDS}: expected a file name, got {name!r}')
    local = path.parent / name
    if local.is_file() and local.resolve() != path.resolve():
        return local
    if Path(name).name == name:   # a bare name: a packaged config file (a my/monitor.yaml
        # with `extends: monitor.yaml` varies the packaged one)
        try:
            return packaged_config_path(name)
        except (OSError, ValueError):
            pass
    if local.is_file():
        raise ConfigError(f'{path}: {EXTENDS}: {name!r} is the file itself')
    raise ConfigError(f'{path}: {EXTENDS}: {name!r} not found (neither {local} nor a packaged '
                      'config file)')


#: Largest configuration file read [B] (rig, monitor and simulation YAML, DAQ map, ROSS rotor,
#: speed profile, bag metadata): 28 x the largest packaged one (config/compressor.yaml,
#: 37 kB); a file of this size parses in under 4 s. A larger file is refused unread.
MAX_CONFIG_BYTES = 1 << 20


def read_config_text(path, what='configuration file', max_bytes: int = MAX_CONFIG_BYTES) -> str:
    """
    Return the text of a configuration file, read only if at most `max_bytes` [B].

    At most `max_bytes` + 1 bytes are read, so a device or a growing file cannot exhaust
    memory. `what` names the file in the errors.

    :raises ConfigError: unreadable (the OS's reason), larger than `max_bytes`, or not UTF-8
        text; the message names the file.
    """
    path = Path(path)
    try:
        with open(path, 'rb') as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read the {what} ({exc.strerror})') from None
    if len(raw) > max_bytes:
        raise ConfigError(f'{path}: more than {max_bytes} bytes, the most a {what} may have '
                          f'({max_bytes / 2**20:g} MiB); refused unread')
    try:
        return raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{path}: the {what} is not UTF-8 text (byte {exc.start}: '
                          f'{exc.reason})') from None


class _StrictLoader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):
    """A YAML safe loader (libyaml's when installed) that refuses duplicate mapping keys."""

    def construct_mapping(self, node, deep=False):
        """Refuse a key given twice in one mapping (PyYAML would keep the last silently)."""
        if isinstance(node, yaml.MappingNode):
            first = {}
            for key_node, _value in node.value:
                if key_node.tag == 'tag:yaml.org,2002:merge':
                    continue   # `<<: *base` then a key: an intended override, not a duplicate
                key = self.construct_object(key_node, deep=True)
                try:
                    seen = key in first
                except TypeError:
                    continue   # an unhashable key: the base constructor names it
                if seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f'duplicate key {key!r} (first at line {first[key] + 1})',
                        key_node.start_mark)
                first[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep)


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """Return a YAML error as one line: ``line L, column C: problem (context)``."""
    mark = getattr(exc, 'problem_mark', None)
    problem = getattr(exc, 'problem', None)
    if mark is None or problem is None:
        return ' '.join(str(exc).split())
    context = getattr(exc, 'context', None)
    return (f'line {mark.line + 1}, column {mark.column + 1}: {problem}'
            + (f' ({context})' if context else ''))


def parse_yaml(path, what='configuration file'):
    """
    Return the parsed YAML of `path`: the one YAML reader of every configuration file.

    Read with `read_config_text` (size bound, UTF-8), parsed safely; a key given twice in a
    mapping, a nesting too deep for the parser, or invalid YAML is a ConfigError naming the
    file, the line and the key.
    """
    text = read_config_text(path, what)
    try:
        return yaml.load(text, Loader=_StrictLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML ({_yaml_problem(exc)})') from None
    except RecursionError:
        raise ConfigError(f'{path}: not valid YAML (nested too deeply to read)') from None


def read_config(path, _chain=()) -> object:
    """
    Return the parsed YAML of config file `path`, its ``extends:`` base merged under it.

    ``extends: monitor.yaml`` at the top of a file makes it a variant: the base (a path
    relative to the file, else a packaged config name; it may extend another) is read, and
    the file's keys are merged over it (`deep_merge`: mappings key by key, a list or a scalar
    replaces). A missing or unreadable base, or a cycle of ``extends``, is a ConfigError naming
    the file; the file itself is read by `parse_yaml`.
    """
    path = Path(path)
    data = parse_yaml(path)
    if not isinstance(data, dict) or EXTENDS not in data:
        return data
    data = dict(data)
    name = data.pop(EXTENDS)
    base_path = _base_path(path, name)
    chain = _chain + (path.resolve(),)
    if base_path.resolve() in chain:
        loop = ' -> '.join(str(p) for p in chain + (base_path.resolve(),))
        raise ConfigError(f'{path}: {EXTENDS}: {name!r} makes a cycle ({loop})')
    base = read_config(base_path, chain)
    if not isinstance(base, dict):
        raise ConfigError(f'{path}: {EXTENDS}: {base_path} is not a mapping of sections')
    return deep_merge(base, data)


def load_yaml(path, cls=RigConfig, section=None):
    """
    Load dataclass `cls` from a YAML file (optionally from one top-level `section`).

    The file may extend another (`read_config`). Raises ConfigError naming the file and the
    dotted key from the file's top (``monitor.detector.false_alarm_rate``) for any problem; a
    rig of the first form is upgraded with a warning naming the file.
    """
    path = Path(path)
    data = read_config(path)
    if section is not None:
        if not isinstance(data, dict) or section not in data:
            raise ConfigError(f'{path}: missing section {section!r}')
        data = data[section]
    try:
        if hasattr(cls, 'upgrade'):
            data = cls.upgrade(data, str(path))
        return from_dict(cls, data, section or '')   # keys named from the file's top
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


#: The top-level key of a rig file naming the monitor settings made for that rotor (a packaged
#: config file, e.g. ``monitor_config: compressor_monitor.yaml``). Outside the ``rig:``
#: section, so it is not part of the RigConfig (nor of a baseline's rig fingerprint).
MONITOR_CONFIG_KEY = 'monitor_config'


def packaged_monitor_path(name, source) -> Path:
    """
    Return the path of packaged monitor file `name` (a file name under config/).

    :param source: what names it, for the error (a file and key, or a bag's /rig/info).
    :raises ConfigError: not a bare file name, or no such packaged file.
    """
    if not isinstance(name, str) or not name or Path(name).name != name:
        raise ConfigError(f'{source}: expected the file name of a packaged monitor config '
                          f'(under config/, e.g. compressor_monitor.yaml), got {name!r}')
    try:
        return packaged_config_path(name)
    except (OSError, ValueError) as exc:
        raise ConfigError(f'{source}: {exc}') from None


def rig_monitor_config(path=None):
    """
    Return the ``monitor_config`` file name rig file `path` names, or None (packaged rig.yaml).

    Read with the file's ``extends:`` base (a variant of the compressor keeps its monitor
    settings); the name is checked to be a packaged config file.

    :raises ConfigError: the file is unreadable, or the name is not a packaged config file.
    """
    path = default_rig_path() if path is None else Path(path)
    data = read_config(path)
    if not isinstance(data, dict) or data.get(MONITOR_CONFIG_KEY) is None:
        return None
    name = data[MONITOR_CONFIG_KEY]
    packaged_monitor_path(name, f'{path}: {MONITOR_CONFIG_KEY}')
    return name


@lru_cache(maxsize=1)
def _packaged_rigs_with_monitors() -> tuple:
    """
    Return ((path, monitor name, RigConfig), ...) of the packaged rigs naming monitor settings.

    Read once per process: every bag of a rig without ``monitor_config`` is compared with
    them (`known_rig_monitor`), and the packaged files do not change while it runs.
    """
    from rotor_crack_monitor.paths import PACKAGED_RIGS   # no ROS import
    out = []
    for rig_file, _simulation, _monitor in PACKAGED_RIGS.values():
        path = packaged_config_path(rig_file)
        name = rig_monitor_config(path)
        if name is not None:
            out.append((path, name, load_rig(path)))
    return tuple(out)


def known_rig_monitor(rig_config=None, info=None, info_source: str = '/rig/info',
                      remedy: str = '--config ') -> tuple:
    """
    Return ``(path or None, warnings)``: the monitor YAML made for a rig; the one rule.

    Used by `api.rig_monitor_path` (analyze, report, calibrate) and the live observer and
    localiser nodes when no monitor config is given (docs/commands.md, "Monitor settings of a
    known rig"):

    1. the ``monitor_config`` rig file `rig_config` names;
    2. else the ``monitor_config`` of run metadata `info` (a bag's or the graph's /rig/info);
    3. else None (config/monitor.yaml, as before the key existed), with a warning when the rig
       (``rig`` of `info`, else `rig_config`'s) is a packaged rotor whose rig file names
       monitor settings (a bag recorded, or a rig file written, before the key existed): the
       warning names the file to pass with `remedy` (what precedes a path: ``--config ``,
       ``-p monitor_config:=``), and is the same whichever of the two told the rig.

    :param info: dict or None; ``info_source``: what it is, for messages (``BAG: /rig/info``).
    :raises ConfigError: a name that is not a packaged config file (the message names where
        it comes from and says to give `remedy`).
    """
    if rig_config is not None:
        name = rig_monitor_config(rig_config)
        if name is not None:
            return packaged_monitor_path(name, f'{rig_config}: {MONITOR_CONFIG_KEY}'), []
    info = info or {}
    if info.get(MONITOR_CONFIG_KEY) is not None:
        return packaged_monitor_path(info[MONITOR_CONFIG_KEY],
                                     f'{info_source} {MONITOR_CONFIG_KEY} (give '
                                     f'{remedy.strip()} to choose the monitor settings)'), []
    try:
        rig = (rig_from_dict(info['rig']) if info.get('rig') is not None
               else None if rig_config is None else load_rig(rig_config))
    except ConfigError:
        return None, []   # an invalid rig is refused where the model is built
    if rig is None:
        return None, []
    for path, name, packaged in _packaged_rigs_with_monitors():
        if not config_differences(rig, packaged):
            return None, [f'the rig is that of {path}, whose monitor settings are {name}, '
                          f'but its run metadata and rig file do not name them (recorded or '
                          f'written before {MONITOR_CONFIG_KEY} existed): judging with '
                          f'monitor.yaml; give {remedy}{packaged_monitor_path(name, path)}']
    return None, []
