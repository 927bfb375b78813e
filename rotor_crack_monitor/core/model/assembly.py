# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Global finite-element model of the rotor-bearing rig (paper eqs 1-4).

    M x'' + (Dd + Omega G) x' + K x = F,      y = Cx x

`build_model` assembles M, Dd, G (the paper's Cd) and K from a `RigConfig` (any rotor of
docs/rotor_description.md): Nelson shaft elements section by section, with the sleeves of an
element span added to its own matrices; rigid disks; bearings and seals with 2x2 stiffness,
damping and mass on x and y of their node (cross-coupled and non-symmetric in general), taken
at the rig's running speed; optional Rayleigh or modal damping of the rotor
(`modal_damping_matrix`). DOF layout: node number k
(1-based) owns global indices 6 (k - 1) + [z, x, y, theta, alpha, beta] (`elements.py`).

Speed-dependent bearings and seals (tables over speed) make K, Dd and M functions of the
speed: a model holds them at `config.speed_hz`, and `RotorModel.at_speed` rebuilds it at
another speed (the analyses at a speed use it; a model whose supports are constant is its own
`at_speed`).

The shaft is free axially and in torsion (nothing in the paper restrains them), so K has two
rigid-body modes; they are decoupled from bending and invisible to the lateral probes. Analyses
that need lateral modes use `lateral_dofs`.
"""

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.config import RigConfig
from rotor_crack_monitor.core.model.config import RIGID_MODE_RAD_PER_S
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE


@dataclass(frozen=True)
class BearingSupport:
    """Isotropic support at one node: stiffness [N/m] and damping [N s/m] on x and y."""

    node: int
    stiffness_n_per_m: float
    damping_n_s_per_m: float = 0.0

    def coefficients_at(self, speed_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """K [N/m], C [N s/m], M [kg], each (2, 2), as `config.Bearing.coefficients_at`."""
        return (self.stiffness_n_per_m * np.eye(2), self.damping_n_s_per_m * np.eye(2),
                np.zeros((2, 2)))


@dataclass(frozen=True)
class RotorMatrices:
    """
    Assembled matrices of a general rotor (no rig configuration), all (n_dof, n_dof), SI.

    The lower-level result of `assemble`; `RotorModel` adds the rig's actuators and sensors.
    The analyses in `analysis.py` accept either (they use only the attributes below).

    Attributes
    ----------
    n_nodes : number of nodes [-]
    mass : M [kg, kg m, kg m^2] (with the supports' mass coefficients)
    stiffness : K [N/m, N, N m]; non-symmetric with cross-coupled supports
    damping : Dd [N s/m, ...]
    gyroscopic : G; the damping at speed Omega [rad/s] is Dd + Omega G
    sections : (n_elements,) the load-carrying section of each element (not its sleeves)
    element_lengths_m : (n_elements,) [m]

    """

    n_nodes: int
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gyroscopic: np.ndarray
    sections: tuple
    element_lengths_m: np.ndarray

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom [-] (6 per node)."""
        return DOF_PER_NODE * self.n_nodes

    @cached_property
    def lateral_dofs(self) -> np.ndarray:
        """Global indices of the bending DOFs (x, y, alpha, beta of every node)."""
        return _lateral_dofs(self.n_nodes)

    def damping_at(self, speed_rad_s: float) -> np.ndarray:
        """Damping matrix D = Dd + Omega G [N s/m, ...] at spin speed Omega [rad/s]."""
        return self.damping + speed_rad_s * self.gyroscopic

    def at_speed(self, speed_rad_s: float) -> 'RotorMatrices':
        """Return the matrices at another speed [rad/s]: these (their supports are constant)."""
        return self

    def element_section(self, element: int) -> elements.ShaftSection:
        """Load-carrying section of element number `element` (1-based)."""
        self._check_element(element)
        return self.sections[element - 1]

    def element_length(self, element: int) -> float:
        """Length [m] of element number `element` (1-based)."""
        self._check_element(element)
        return float(self.element_lengths_m[element - 1])

    def element_dofs(self, element: int) -> np.ndarray:
        """Global indices (12,) of element number `element` (1-based): nodes e and e + 1."""
        self._check_element(element)
        start = DOF_PER_NODE * (element - 1)
        return np.arange(start, start + 2 * DOF_PER_NODE)

    def _check_element(self, element: int) -> None:
        n = self.n_nodes - 1
        if not 1 <= element <= n:
            raise ValueError(f'element {element} is not on the shaft (1..{n})')


def _lateral_dofs(n_nodes: int) -> np.ndarray:
    """Global indices (4 n_nodes,) of x, y, alpha, beta of every node, node by node."""
    local = np.array(elements.LATERAL)
    return (DOF_PER_NODE * np.arange(n_nodes)[:, None] + local[None, :]).ravel()


@dataclass(frozen=True)
class RotorModel(RotorMatrices):
    """
    The rig's assembled matrices (`RotorMatrices`) with its layout, actuators and sensors.

    The matrices (mass M, stiffness K of the intact rotor, damping Dd of supports plus
    Rayleigh, gyroscopic G, the paper's Cd) at `config.speed_hz` are inherited.

    Attributes
    ----------
    config : the rig it was built from (layout, probes, exciter, disks, speed)

    """

    config: RigConfig

    @property
    def element_length_m(self) -> float:
        """Length [m] of every shaft element; a ValueError if the elements differ."""
        lengths = self.element_lengths_m
        if np.ptp(lengths) > 1e-12 * lengths.max():
            raise ValueError('the elements of this shaft differ in length: use '
                             'element_length(element)')
        return float(lengths[0])

    @property
    def node_positions_m(self) -> np.ndarray:
        """Axial position z of each node [m], shape (n_nodes,), node 1 at z = 0."""
        return self.config.shaft.node_positions_m

    def element_midpoint_m(self, element: int) -> float:
        """Axial position [m] of the middle of element number `element` (1-based)."""
        self._check_element(element)
        z = self.node_positions_m
        return 0.5 * float(z[element - 1] + z[element])

    def at_speed(self, speed_rad_s: float) -> 'RotorModel':
        """Return the model at another speed [rad/s], rebuilt if a support depends on speed."""
        if not self.config.speed_dependent:
            return self
        return build_model(self.config.with_speed(speed_rad_s / (2.0 * np.pi)))

    def dof(self, node: int, local: int) -> int:
        """Global index of DOF `local` (elements.X, ...) at node number `node` (1-based)."""
        if not 1 <= node <= self.n_nodes:
            raise ValueError(f'node {node} is not on the shaft (1..{self.n_nodes})')
        return DOF_PER_NODE * (node - 1) + local

    @cached_property
    def probe_selection(self) -> np.ndarray:
        """
        Output matrix Cx (2P, n_dof): y = Cx x gives [y1..y{2P}] [m], P probe pairs.

        Probe pair p (0 .. P - 1 in config order) gives y_{2p+1}, y_{2p+2}: the displacement
        of its node along each probe's axis, x cos(a) + y sin(a) (x and y for [0, 90] deg).
        The paper rig has P = 3 (y1..y6).
        """
        c = np.zeros((self.config.n_probes, self.n_dof))
        for p, pair in enumerate(self.config.probes):
            for j, (cos, sin) in enumerate(pair.directions):
                c[2 * p + j, self.dof(pair.node, elements.X)] = cos
                c[2 * p + j, self.dof(pair.node, elements.Y)] = sin
        return c

    def force_selection(self, node: int) -> np.ndarray:
        """Input matrix (n_dof, 2) placing a lateral force [Fx, Fy] [N] at node `node`."""
        b = np.zeros((self.n_dof, 2))
        b[self.dof(node, elements.X), 0] = 1.0
        b[self.dof(node, elements.Y), 1] = 1.0
        return b

    @cached_property
    def amb_selection(self) -> np.ndarray:
        """
        Input matrix Bf (n_dof, 2 P) of the exciter forces [Fx1, Fy1, Fx2, Fy2, ...] [N].

        Columns 2 e, 2 e + 1 put exciter e's force (config order) on its node; P =
        `config.n_force_pairs` = max(1, number of exciters), so a rotor without an exciter
        has one zero pair (the zeros its force topic carries).
        """
        if not self.config.exciters:
            return np.zeros((self.n_dof, 2))
        return np.hstack([self.force_selection(e.node) for e in self.config.exciters])

    @cached_property
    def gravity_force(self) -> np.ndarray:
        """Gravity load vector (n_dof,) [N], along -y, from the rotor's consistent mass."""
        y_dofs = self.dof(1, elements.Y) + DOF_PER_NODE * np.arange(self.n_nodes)
        unit = np.zeros(self.n_dof)
        unit[y_dofs] = 1.0  # rigid translation along +y
        # the supports' mass coefficients are fluid inertia, which weighs nothing
        return -self.config.gravity_m_per_s2 * ((self.mass - self._support_mass) @ unit)

    @cached_property
    def _support_mass(self) -> np.ndarray:
        out = np.zeros_like(self.mass)
        _add_supports(None, None, out, self.config.bearings + self.config.seals,
                      self.config.speed_hz)
        return out

    @cached_property
    def disks(self) -> tuple:
        """Every rigid disk of the rig as an `elements.RigidDisk`, in config order."""
        return tuple(rig_disk(self.config, d) for d in self.config.disks)

    @cached_property
    def _unbalance_reference(self) -> int:
        """Index of the disk whose unbalance is the reference (the largest m e)."""
        me = [disk.mass_kg * d.unbalance_eccentricity_m
              for disk, d in zip(self.disks, self.config.disks)]
        return int(np.argmax(me)) if me else -1

    @property
    def unbalance_mass_eccentricity_kg_m(self) -> float:
        """Unbalance m e [kg m] of the reference disk (the largest; 0 without disks)."""
        i = self._unbalance_reference
        if i < 0:
            return 0.0
        return self.disks[i].mass_kg * self.config.disks[i].unbalance_eccentricity_m

    @property
    def unbalance_phase_rad(self) -> float:
        """Angle [rad] of the reference disk's unbalance from the shaft reference mark."""
        i = self._unbalance_reference
        return 0.0 if i < 0 else self.config.disks[i].unbalance_phase_rad

    def unbalance_force(self, angle_rad, speed_rad_s, accel_rad_s2=0.0) -> np.ndarray:
        """
        Unbalance load [N] of the reference disk for shaft angle(s) phi [rad].

        Returns shape (..., 2) = [Fx, Fy] for array-like angle; the force of a mass-centre
        offset e at angle phi + phase: m e (Omega^2 [cos, sin] + Omega' [-sin, cos]).
        `disk_selection` distributes it over every disk's unbalance.
        """
        me = self.unbalance_mass_eccentricity_kg_m
        phase = np.asarray(angle_rad) + self.unbalance_phase_rad
        w2 = np.asarray(speed_rad_s) ** 2
        cos, sin = np.cos(phase), np.sin(phase)
        if np.ndim(accel_rad_s2) == 0 and accel_rad_s2 == 0.0:   # constant speed: the same bits
            return np.stack([me * (w2 * cos), me * (w2 * sin)], axis=-1)
        fx = me * (w2 * cos - accel_rad_s2 * sin)
        fy = me * (w2 * sin + accel_rad_s2 * cos)
        return np.stack([fx, fy], axis=-1)

    @cached_property
    def disk_selection(self) -> np.ndarray:
        """
        Input matrix (n_dof, 2) of the unbalance: full load = disk_selection @ unbalance_force.

        Disk d carries (m_d e_d / m e) R(phase_d - phase) of the reference load, R the
        rotation (2, 2); with one unbalanced disk this is the unit force input at its node.
        """
        out = np.zeros((self.n_dof, 2))
        me = self.unbalance_mass_eccentricity_kg_m
        if me == 0.0:
            if self.config.disks:
                out += self.force_selection(self.config.disks[0].node)
            return out
        for disk, d in zip(self.disks, self.config.disks):
            ratio = disk.mass_kg * d.unbalance_eccentricity_m / me
            if ratio == 0.0:
                continue
            a = d.unbalance_phase_rad - self.unbalance_phase_rad
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            out += self.force_selection(d.node) @ (ratio * rot)
        return out


def _add_supports(k, d, m, supports, speed_hz: float) -> None:
    """Add each support's K, C, M (2, 2) on (x, y) of its node, in place (None: skip)."""
    for support in supports:
        kb, cb, mb = support.coefficients_at(speed_hz)
        i = DOF_PER_NODE * (support.node - 1) + np.array([elements.X, elements.Y])
        for target, block in ((k, kb), (d, cb), (m, mb)):
            if target is not None:
                target[np.ix_(i, i)] += block


def modal_damping_matrix(mass: np.ndarray, stiffness: np.ndarray, ratios=(),
                         default_ratio: float = 0.0) -> np.ndarray:
    """
    Return the damping matrix C [SI] that gives the undamped modes of (M, K) modal damping.

    The mathematics of ROSS 3.1's modal damping (``ross/rotor_assembly.py``,
    ``Rotor._compute_modal_damping``, called by ``Rotor._build_base_matrices`` with
    ``modal_damping_ratio`` and ``default_damping_ratio``; implemented here, not copied):
    the modes of K phi = w^2 M phi with w^2 >= 0 (a negative one, a rigid-body mode's
    round-off, is left out), slowest first; modes with w below 1 rpm
    (`config.RIGID_MODE_RAD_PER_S`) get zeta = 0, the next ones `ratios` in order, the rest
    `default_ratio`; then

        C = M Phi diag(2 zeta_i w_i) (Phi' M Phi)^-1 Phi' M,

    which is M Phi diag(2 zeta_i w_i) Phi' M for M-normalised modes. ROSS takes M and K of
    the whole rotor at standstill with its bearings and seals at speed 0 (``Rotor.M(0)``,
    ``Rotor.K(0)``) and all six DOFs per node, so axial and torsional modes are counted
    among the ratios as well (`assemble_elements` passes the same). Symmetric K: solved by
    `scipy.linalg.eigh`; otherwise (cross-coupled supports at standstill) by
    `scipy.linalg.eig` on the real parts, and C's real part is returned. Modes of one
    frequency (an isotropic rotor's x and y) are a plane whose basis is arbitrary: give them
    equal ratios, or C depends on the solver's basis (in ROSS as here).

    :param mass: M (n, n) [kg, kg m^2].
    :param stiffness: K (n, n) [N/m, N m/rad].
    :param ratios: damping ratios zeta [-] of the first flexible modes, slowest first.
    :param default_ratio: damping ratio zeta [-] of the flexible modes after them.
    :return: C (n, n) [N s/m, N m s/rad].
    """
    if np.array_equal(stiffness, stiffness.T):
        w2, phi = scipy.linalg.eigh(stiffness, mass)
    else:
        w2, phi = scipy.linalg.eig(stiffness, mass)
        w2 = w2.real
    keep = w2 >= 0.0
    w2, phi = w2[keep], phi[:, keep]
    order = np.argsort(w2, kind='stable')
    w, phi = np.sqrt(w2[order]), phi[:, order]
    zeta = np.full(w.shape, float(default_ratio))
    n_rigid = int(np.count_nonzero(w < RIGID_MODE_RAD_PER_S))
    given = np.concatenate([np.zeros(n_rigid), np.asarray(ratios, dtype=float)])[:w.size]
    zeta[:given.size] = given
    m_phi = mass @ phi
    c = (m_phi * (2.0 * zeta * w)) @ np.linalg.solve(phi.T @ m_phi, m_phi.T)
    return np.real(c)


def assemble_elements(spans, disks=(), supports=(), speed_hz: float = 0.0,
                      rayleigh_mass_per_s: float = 0.0,
                      rayleigh_stiffness_s: float = 0.0, modal_damping_ratios=(),
                      modal_default_damping_ratio: float = 0.0) -> RotorMatrices:
    """
    Assemble a shaft of elements with rigid disks and supports (bearings, seals).

    Parameters
    ----------
    spans : sequence
        One (layers, length_m) per element, left to right: `layers` a sequence of
        `elements.ShaftSection` whose matrices add up (the first is the load-carrying
        section, the others sleeves), length in [m].
    disks : iterable
        (node, elements.RigidDisk) pairs, node 1-based.
    supports : iterable
        Objects with `node` and `coefficients_at(speed_hz)` -> K, C, M (2, 2) [SI]
        (`BearingSupport`, `config.Bearing`).
    speed_hz : float
        Speed [Hz] the supports' coefficients are taken at.
    rayleigh_mass_per_s : float
        Coefficient a of the structural damping D = a M + b K [1/s], M including the disks.
    rayleigh_stiffness_s : float
        Coefficient b [s], K excluding the supports (whose own damping is added).
    modal_damping_ratios : sequence
        Damping ratios [-] of the first flexible modes of M, K with the supports at speed 0
        (`modal_damping_matrix`); the supports' own damping is added. Modal damping is on
        when these are given or `modal_default_damping_ratio` > 0 (with Rayleigh zero).
    modal_default_damping_ratio : float
        Damping ratio [-] of the flexible modes after those.

    """
    n_nodes = len(spans) + 1
    n_dof = DOF_PER_NODE * n_nodes
    m = np.zeros((n_dof, n_dof))
    k = np.zeros((n_dof, n_dof))
    g = np.zeros((n_dof, n_dof))
    cache = {}
    for e, (layers, length) in enumerate(spans):
        idx = slice(DOF_PER_NODE * e, DOF_PER_NODE * (e + 2))
        for layer in layers:
            key = (layer, length)
            if key not in cache:   # equal elements are built once
                cache[key] = elements.shaft_element(layer, length)
            el = cache[key]
            m[idx, idx] += el.mass
            k[idx, idx] += el.stiffness
            g[idx, idx] += el.gyroscopic

    for node, disk in disks:
        if not 1 <= node <= n_nodes:
            raise ValueError(f'disk node {node} is not on the shaft (1..{n_nodes})')
        m_disk, g_disk = disk.matrices()
        node_idx = slice(DOF_PER_NODE * (node - 1), DOF_PER_NODE * node)
        m[node_idx, node_idx] += m_disk
        g[node_idx, node_idx] += g_disk

    d = rayleigh_mass_per_s * m + rayleigh_stiffness_s * k
    supports = list(supports)
    for support in supports:
        if not 1 <= support.node <= n_nodes:
            raise ValueError(f'bearing node {support.node} is not on the shaft (1..{n_nodes})')
    if len(modal_damping_ratios) or modal_default_damping_ratio > 0.0:
        k_0, m_0 = k.copy(), m.copy()
        _add_supports(k_0, None, m_0, supports, 0.0)   # ROSS: the rotor at standstill
        d += modal_damping_matrix(m_0, k_0, modal_damping_ratios, modal_default_damping_ratio)
    _add_supports(k, d, m, supports, speed_hz)
    return RotorMatrices(n_nodes=n_nodes, mass=m, stiffness=k, damping=d, gyroscopic=g,
                         sections=tuple(layers[0] for layers, _length in spans),
                         element_lengths_m=np.array([length for _layers, length in spans]))


def assemble(section: elements.ShaftSection, n_elements: int, length_m: float,
             disks=(), bearings=(), rayleigh_mass_per_s: float = 0.0,
             rayleigh_stiffness_s: float = 0.0) -> RotorMatrices:
    """
    Assemble a uniform shaft of equal elements with rigid disks and bearings.

    `bearings` are `BearingSupport` items (or `config.Bearing`); the rest as
    `assemble_elements`, with constant supports.
    """
    spans = [((section,), length_m / n_elements)] * n_elements
    return assemble_elements(spans, disks, bearings, 0.0, rayleigh_mass_per_s,
                             rayleigh_stiffness_s)


def _tube(config: RigConfig, part) -> elements.ShaftSection:
    """Section of a shaft section or sleeve of the config (its tube and material)."""
    mat = config.materials[part.material]
    return elements.ShaftSection.tube(part.outer_diameter_m, part.inner_diameter_m,
                                      mat.youngs_modulus_pa, mat.poisson_ratio,
                                      mat.density_kg_per_m3,
                                      shear_deformation=config.shaft.shear_deformation)


def shaft_spans(config: RigConfig) -> list:
    """(layers, length_m) of every element of the rig's shaft (`assemble_elements`)."""
    shaft = config.shaft
    sleeves = {}
    for sleeve in shaft.sleeves:
        sleeves.setdefault(sleeve.element, []).append(_tube(config, sleeve))
    spans, e = [], 0
    for section in shaft.sections:
        own, length = _tube(config, section), section.length_m / section.n_elements
        for _ in range(section.n_elements):
            e += 1
            spans.append(((own, *sleeves.get(e, ())), length))
    return spans


def shaft_section(config: RigConfig, element: int = 1) -> elements.ShaftSection:
    """Return the load-carrying section of element `element` (1-based) of the rig."""
    return _tube(config, config.shaft.section_of(element))


def rig_disk(config: RigConfig, disk=None) -> elements.RigidDisk:
    """
    Return a rigid disk of the rig (config.disks[0] by default).

    The geometric form is an annulus whose bore is the shaft at its node (the shaft's
    elements carry that mass); the inertial form is taken as given.
    """
    disk = config.disks[0] if disk is None else disk
    if not disk.is_geometric:
        return elements.RigidDisk(disk.mass_kg, disk.diametral_inertia_kg_m2,
                                  disk.polar_inertia_kg_m2)
    return elements.RigidDisk.annulus(disk.outer_diameter_m,
                                      config.shaft_outer_diameter_at(disk.node),
                                      disk.thickness_m,
                                      config.materials[disk.material].density_kg_per_m3)


def build_model(config: RigConfig) -> RotorModel:
    """Assemble the global M, K, Dd and G of the rig described by `config` at its speed."""
    mats = assemble_elements(
        shaft_spans(config), disks=[(d.node, rig_disk(config, d)) for d in config.disks],
        supports=config.bearings + config.seals, speed_hz=config.speed_hz,
        rayleigh_mass_per_s=config.damping.rayleigh_mass_per_s,
        rayleigh_stiffness_s=config.damping.rayleigh_stiffness_s,
        modal_damping_ratios=config.damping.modal_damping_ratios,
        modal_default_damping_ratio=config.damping.modal_default_damping_ratio)
    return RotorModel(config=config,
                      **{f.name: getattr(mats, f.name) for f in dataclasses.fields(mats)})
