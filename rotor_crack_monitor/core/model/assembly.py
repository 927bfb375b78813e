# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Global finite-element model of the rotor-bearing rig (paper eqs 1-4).

    M x'' + (Dd + Omega G) x' + K x = F,      y = Cx x

`build_model` assembles M, Dd, G (the paper's Cd) and K from a `RigConfig`: Nelson shaft
elements, the rigid disk, the bearings (stiffness and damping on x and y of their node) and
optional Rayleigh damping of the shaft. DOF layout: node number k (1-based) owns global
indices 6 (k - 1) + [z, x, y, theta, alpha, beta] (`elements.py`).

The shaft is free axially and in torsion (nothing in the paper restrains them), so K has two
rigid-body modes; they are decoupled from bending and invisible to the lateral probes. Analyses
that need lateral modes use `lateral_dofs`.
"""

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.config import RigConfig
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE

N_PROBES = 6  # y1..y6: (x, y) at each of the three probe pairs


@dataclass(frozen=True)
class BearingSupport:
    """Isotropic support at one node: stiffness [N/m] and damping [N s/m] on x and y."""

    node: int
    stiffness_n_per_m: float
    damping_n_s_per_m: float = 0.0


@dataclass(frozen=True)
class RotorMatrices:
    """
    Assembled matrices of a general rotor (no rig configuration), all (n_dof, n_dof), SI.

    The lower-level result of `assemble`; `RotorModel` adds the rig's actuators and sensors.
    The analyses in `analysis.py` accept either (they use only the attributes below).

    Attributes
    ----------
    n_nodes : number of nodes [-]
    mass : M [kg, kg m, kg m^2]
    stiffness : K [N/m, N, N m]
    damping : Dd [N s/m, ...]
    gyroscopic : G; the damping at speed Omega [rad/s] is Dd + Omega G
    section : the shaft section

    """

    n_nodes: int
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gyroscopic: np.ndarray
    section: elements.ShaftSection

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


def _lateral_dofs(n_nodes: int) -> np.ndarray:
    """Global indices (4 n_nodes,) of x, y, alpha, beta of every node, node by node."""
    local = np.array(elements.LATERAL)
    return (DOF_PER_NODE * np.arange(n_nodes)[:, None] + local[None, :]).ravel()


@dataclass(frozen=True)
class RotorModel(RotorMatrices):
    """
    The rig's assembled matrices (`RotorMatrices`) with its layout, actuators and sensors.

    The matrices (mass M, stiffness K of the intact rotor, damping Dd of bearings plus
    Rayleigh, gyroscopic G, the paper's Cd) and the intact shaft section are inherited.

    Attributes
    ----------
    config : the rig it was built from (node layout, probes, AMB, disk, speed)

    """

    config: RigConfig

    @property
    def element_length_m(self) -> float:
        """Length of each shaft element [m]."""
        return self.config.shaft.element_length_m

    @cached_property
    def node_positions_m(self) -> np.ndarray:
        """Axial position z of each node [m], shape (n_nodes,), node 1 at z = 0."""
        return np.linspace(0.0, self.config.shaft.length_m, self.n_nodes)

    def element_midpoint_m(self, element: int) -> float:
        """Axial position [m] of the middle of element number `element` (1-based)."""
        self._check_element(element)
        return (element - 0.5) * self.element_length_m

    def dof(self, node: int, local: int) -> int:
        """Global index of DOF `local` (elements.X, ...) at node number `node` (1-based)."""
        if not 1 <= node <= self.n_nodes:
            raise ValueError(f'node {node} is not on the shaft (1..{self.n_nodes})')
        return DOF_PER_NODE * (node - 1) + local

    def element_dofs(self, element: int) -> np.ndarray:
        """Global indices (12,) of element number `element` (1-based): nodes e and e + 1."""
        self._check_element(element)
        start = DOF_PER_NODE * (element - 1)
        return np.arange(start, start + 2 * DOF_PER_NODE)

    def _check_element(self, element: int) -> None:
        n = self.config.shaft.n_elements
        if not 1 <= element <= n:
            raise ValueError(f'element {element} is not on the shaft (1..{n})')

    @cached_property
    def probe_selection(self) -> np.ndarray:
        """
        Output matrix Cx (6, n_dof): y = Cx x gives [y1..y6] [m].

        Probe pair p (0, 1, 2 in config order) gives y_{2p+1} = x and y_{2p+2} = y at its node.
        """
        c = np.zeros((N_PROBES, self.n_dof))
        for p, pair in enumerate(self.config.probes):
            c[2 * p, self.dof(pair.node, elements.X)] = 1.0
            c[2 * p + 1, self.dof(pair.node, elements.Y)] = 1.0
        return c

    def force_selection(self, node: int) -> np.ndarray:
        """Input matrix (n_dof, 2) placing a lateral force [Fx, Fy] [N] at node `node`."""
        b = np.zeros((self.n_dof, 2))
        b[self.dof(node, elements.X), 0] = 1.0
        b[self.dof(node, elements.Y), 1] = 1.0
        return b

    @cached_property
    def amb_selection(self) -> np.ndarray:
        """Input matrix Bf (n_dof, 2) of the AMB force [Fx, Fy] [N]."""
        return self.force_selection(self.config.amb.node)

    @cached_property
    def gravity_force(self) -> np.ndarray:
        """Gravity load vector (n_dof,) [N], along -y, from the consistent mass matrix."""
        y_dofs = self.dof(1, elements.Y) + DOF_PER_NODE * np.arange(self.n_nodes)
        unit = np.zeros(self.n_dof)
        unit[y_dofs] = 1.0  # rigid translation along +y
        return -self.config.gravity_m_per_s2 * (self.mass @ unit)

    @property
    def unbalance_mass_eccentricity_kg_m(self) -> float:
        """Unbalance m e [kg m] of the disk."""
        return self.disk.mass_kg * self.config.disk.unbalance_eccentricity_m

    @cached_property
    def disk(self) -> elements.RigidDisk:
        """The rigid disk of the rig."""
        return rig_disk(self.config)

    def unbalance_force(self, angle_rad, speed_rad_s, accel_rad_s2=0.0) -> np.ndarray:
        """
        Unbalance load [N] at the disk's lateral DOFs for shaft angle(s) phi [rad].

        Returns shape (..., 2) = [Fx, Fy] for array-like angle; the force of a mass-centre
        offset e at angle phi + phase: m e (Omega^2 [cos, sin] + Omega' [-sin, cos]).
        """
        me = self.unbalance_mass_eccentricity_kg_m
        phase = np.asarray(angle_rad) + self.config.disk.unbalance_phase_rad
        w2 = np.asarray(speed_rad_s) ** 2
        fx = me * (w2 * np.cos(phase) - accel_rad_s2 * np.sin(phase))
        fy = me * (w2 * np.sin(phase) + accel_rad_s2 * np.cos(phase))
        return np.stack([fx, fy], axis=-1)

    @cached_property
    def disk_selection(self) -> np.ndarray:
        """Input matrix (n_dof, 2) of a lateral force [Fx, Fy] [N] at the disk."""
        return self.force_selection(self.config.disk.node)


def assemble(section: elements.ShaftSection, n_elements: int, length_m: float,
             disks=(), bearings=(), rayleigh_mass_per_s: float = 0.0,
             rayleigh_stiffness_s: float = 0.0) -> RotorMatrices:
    """
    Assemble a uniform shaft of equal elements with rigid disks and isotropic bearings.

    Parameters
    ----------
    section : elements.ShaftSection
        Shaft cross-section and material.
    n_elements : int
        Number of equal shaft elements [-] (nodes 1..n_elements + 1).
    length_m : float
        Shaft length [m].
    disks : iterable
        (node, elements.RigidDisk) pairs, node 1-based.
    bearings : iterable
        `BearingSupport` items (or any object with node, stiffness_n_per_m and
        damping_n_s_per_m, such as `config.Bearing`).
    rayleigh_mass_per_s : float
        Coefficient a of the structural damping D = a M + b K [1/s], M including the disks.
    rayleigh_stiffness_s : float
        Coefficient b [s], K excluding the bearings (whose own damping is added).

    """
    n_nodes = n_elements + 1
    n_dof = DOF_PER_NODE * n_nodes
    m = np.zeros((n_dof, n_dof))
    k = np.zeros((n_dof, n_dof))
    g = np.zeros((n_dof, n_dof))
    shaft_el = elements.shaft_element(section, length_m / n_elements)
    for e in range(n_elements):
        idx = slice(DOF_PER_NODE * e, DOF_PER_NODE * (e + 2))
        m[idx, idx] += shaft_el.mass
        k[idx, idx] += shaft_el.stiffness
        g[idx, idx] += shaft_el.gyroscopic

    for node, disk in disks:
        if not 1 <= node <= n_nodes:
            raise ValueError(f'disk node {node} is not on the shaft (1..{n_nodes})')
        m_disk, g_disk = disk.matrices()
        node_idx = slice(DOF_PER_NODE * (node - 1), DOF_PER_NODE * node)
        m[node_idx, node_idx] += m_disk
        g[node_idx, node_idx] += g_disk

    d = rayleigh_mass_per_s * m + rayleigh_stiffness_s * k
    for bearing in bearings:
        if not 1 <= bearing.node <= n_nodes:
            raise ValueError(f'bearing node {bearing.node} is not on the shaft (1..{n_nodes})')
        for local in (elements.X, elements.Y):
            i = DOF_PER_NODE * (bearing.node - 1) + local
            k[i, i] += bearing.stiffness_n_per_m
            d[i, i] += bearing.damping_n_s_per_m
    return RotorMatrices(n_nodes=n_nodes, mass=m, stiffness=k, damping=d, gyroscopic=g,
                         section=section)


def shaft_section(config: RigConfig) -> elements.ShaftSection:
    """Return the intact shaft section of the rig described by `config`."""
    shaft = config.shaft
    mat = config.material
    return elements.ShaftSection.solid_circle(
        shaft.diameter_m, mat.youngs_modulus_pa, mat.poisson_ratio, mat.density_kg_per_m3,
        shear_deformation=shaft.shear_deformation)


def rig_disk(config: RigConfig) -> elements.RigidDisk:
    """Return the rigid disk of the rig described by `config` (an annulus on the shaft)."""
    return elements.RigidDisk.annulus(config.disk.outer_diameter_m, config.shaft.diameter_m,
                                      config.disk.thickness_m,
                                      config.material.density_kg_per_m3)


def build_model(config: RigConfig) -> RotorModel:
    """Assemble the global M, K, Dd and G of the rig described by `config`."""
    shaft = config.shaft
    mats = assemble(shaft_section(config), shaft.n_elements, shaft.length_m,
                    disks=[(config.disk.node, rig_disk(config))], bearings=config.bearings,
                    rayleigh_mass_per_s=config.damping.rayleigh_mass_per_s,
                    rayleigh_stiffness_s=config.damping.rayleigh_stiffness_s)
    return RotorModel(config=config,
                      **{f.name: getattr(mats, f.name) for f in dataclasses.fields(mats)})
