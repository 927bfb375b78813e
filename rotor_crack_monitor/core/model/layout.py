# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Search for the rig's node layout (the paper's missing Figure 5).

The paper gives every number of the rig except where the disk, the two ball bearings and the
three probe pairs sit on the 32 nodes; the AMB is at node 12. This module searches a family of
layouts for the one whose first two forward critical speeds match the paper's 37.05 Hz and
229.05 Hz (its Campbell diagram, Fig 7). The probes do not change the dynamics; they are put
next to the bearings (inboard side) and at the AMB once the bearings are fixed.

Run the search (reproducible, about a minute on one core)::

    python -m rotor_crack_monitor.core.model.layout                # the plausible family
    python -m rotor_crack_monitor.core.model.layout --family wide  # every node for each part

The criterion is the synchronous (1X) forward whirl of the undamped rotor, computed exactly
and quickly from one real eigenproblem per plane (`synchronous_critical_speeds_hz`). The
bearings' 10 N s/m damping moves the criticals by far less than the node spacing does; the
chosen layout is checked with the damped, root-found `analysis.critical_speeds`. Results and
the choice are in docs/layout_search.md.
"""

import argparse
from dataclasses import dataclass
import sys

import numpy as np
import scipy.linalg

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import assemble
from rotor_crack_monitor.core.model.assembly import rig_disk
from rotor_crack_monitor.core.model.assembly import shaft_section
from rotor_crack_monitor.core.model.config import RigConfig
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE

TARGET_CRITICAL_SPEEDS_HZ = (37.05, 229.05)  # paper, section 7 / Fig 7


def _plane_dofs(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Global indices (2 n_nodes,) of the xz plane (x, beta) and yz plane (y, alpha)."""
    base = DOF_PER_NODE * np.arange(n_nodes)[:, None]
    xz = (base + np.array([elements.X, elements.BETA])[None, :]).ravel()
    yz = (base + np.array([elements.Y, elements.ALPHA])[None, :]).ravel()
    return xz, yz


def synchronous_plane_matrices(matrices) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Real xz-plane matrices (K, M, P), each (2 n_nodes, 2 n_nodes), of an isotropic rotor.

    For circular synchronous whirl at speed Omega, y = -/+ i x and alpha = +/- i beta for
    forward/backward whirl (alpha = -dy/dz). Substituting into the xz rows of
    (K - Omega^2 M + i Omega^2 G) q = 0 gives the real symmetric problems

        forward:  K v = Omega^2 (M - P) v        backward: K v = Omega^2 (M + P) v

    with P = G_xz,yz S, S = diag(1, -1, ...) (P holds the polar inertias: Ip of a disk on its
    beta DOF, so the disk enters as Id - Ip forward, the textbook result). `matrices` is a
    `RotorModel` or `RotorMatrices`; the bearings must be isotropic (they are in the config).
    """
    n_nodes = matrices.mass.shape[0] // DOF_PER_NODE
    xz, yz = _plane_dofs(n_nodes)
    sign = np.tile([1.0, -1.0], n_nodes)
    k = matrices.stiffness[np.ix_(xz, xz)]
    m = matrices.mass[np.ix_(xz, xz)]
    p = matrices.gyroscopic[np.ix_(xz, yz)] * sign[None, :]
    return k, m, p


def _positive_roots_hz(k: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """Smallest n values Omega [Hz] with K v = Omega^2 B v, Omega^2 real positive."""
    lam = scipy.linalg.eigvals(k, b)
    lam = lam[np.isfinite(lam)]
    # B = M - P is indefinite (the disk's Id - Ip < 0): its negative eigenvalues are no whirl
    keep = (lam.real > 0.0) & (np.abs(lam.imag) <= 1e-9 * np.abs(lam))
    return np.sort(np.sqrt(lam[keep].real))[:n] / (2.0 * np.pi)


def synchronous_critical_speeds_hz(matrices, n: int = 2, whirl: str = 'forward') -> np.ndarray:
    """
    Undamped synchronous critical speeds [Hz], shape (<= n,), of an isotropic rotor.

    `whirl` is 'forward' or 'backward'. Exact for the undamped rotor (no grid, no root-find);
    `analysis.critical_speeds` is the general, damped counterpart.
    """
    if whirl not in ('forward', 'backward'):
        raise ValueError(f"whirl must be 'forward' or 'backward', got {whirl!r}")
    k, m, p = synchronous_plane_matrices(matrices)
    return _positive_roots_hz(k, m - p if whirl == 'forward' else m + p, n)


@dataclass(frozen=True)
class LayoutCandidate:
    """
    One layout and how well it matches the paper's critical speeds.

    Attributes
    ----------
    bearing_nodes : (node of bearing 1, node of bearing 2), 1-based
    disk_node : node of the disk, 1-based
    critical_speeds_hz : first two forward critical speeds [Hz]
    relative_errors : (2,) f / f_paper - 1 [-]

    """

    bearing_nodes: tuple[int, int]
    disk_node: int
    critical_speeds_hz: tuple[float, float]
    relative_errors: tuple[float, float]

    @property
    def max_abs_error(self) -> float:
        """Largest |relative error| of the two critical speeds [-]."""
        return max(abs(e) for e in self.relative_errors)


@dataclass(frozen=True)
class LayoutFamily:
    """
    Nodes (1-based) tried for each part; candidates are the combinations with b1 < b2.

    With `disk_inboard_of_amb` the AMB must lie between the bearings and the disk between the
    AMB and bearing 2 (b1 < amb < disk < b2).
    """

    name: str
    bearing_1_nodes: tuple[int, ...]
    bearing_2_nodes: tuple[int, ...]
    disk_nodes: tuple[int, ...]
    disk_inboard_of_amb: bool = False


def plausible_family(config: RigConfig) -> LayoutFamily:
    """
    Return the family the paper's description suggests (the AMB between the bearings).

    Bearing 1 in the first quarter of the shaft but before the AMB (nodes 1..8), bearing 2 in
    the last quarter (nodes 25..32), the disk between the AMB and bearing 2.
    """
    n = config.shaft.n_nodes
    quarter = n // 4
    amb = config.exciter.node
    return LayoutFamily(
        name='plausible',
        bearing_1_nodes=tuple(range(1, min(quarter, amb - 1) + 1)),
        bearing_2_nodes=tuple(range(n - quarter + 1, n + 1)),
        disk_nodes=tuple(range(amb + 1, n + 1)),
        disk_inboard_of_amb=True,
    )


def wide_family(config: RigConfig) -> LayoutFamily:
    """Every node for each part (overhung disks included), bearing 1 before bearing 2."""
    nodes = tuple(range(1, config.shaft.n_nodes + 1))
    return LayoutFamily(name='wide', bearing_1_nodes=nodes, bearing_2_nodes=nodes,
                        disk_nodes=nodes)


def search(config: RigConfig, family: LayoutFamily,
           targets_hz=TARGET_CRITICAL_SPEEDS_HZ) -> list[LayoutCandidate]:
    """
    Evaluate every layout of `family`; return candidates sorted by their largest error.

    Material, geometry and bearing numbers stay those of `config` (the paper's); only node
    numbers vary. Both bearings take the first bearing's stiffness (the paper's are equal).
    The shaft is assembled once; each candidate adds the disk and bearings to the plane
    matrices, which keeps a 16 000-layout sweep to about a minute.
    """
    shaft = config.shaft
    bare = assemble(shaft_section(config), shaft.n_elements, shaft.length_m)
    k0, m0, p0 = synchronous_plane_matrices(bare)
    disk = rig_disk(config)
    kb = config.bearings[0].stiffness_n_per_m
    targets = np.asarray(targets_hz, dtype=float)
    amb = config.exciter.node
    out = []
    for d in family.disk_nodes:
        # plane index of node n: x -> 2 (n - 1), beta -> 2 (n - 1) + 1
        m_d = m0.copy()
        m_d[2 * (d - 1), 2 * (d - 1)] += disk.mass_kg
        m_d[2 * d - 1, 2 * d - 1] += disk.diametral_inertia_kg_m2 - disk.polar_inertia_kg_m2
        b_fwd = m_d - p0
        for b1 in family.bearing_1_nodes:
            for b2 in family.bearing_2_nodes:
                if b2 <= b1:
                    continue
                if family.disk_inboard_of_amb and not b1 < amb < d < b2:
                    continue
                k = k0.copy()
                k[2 * (b1 - 1), 2 * (b1 - 1)] += kb
                k[2 * (b2 - 1), 2 * (b2 - 1)] += kb
                f = _positive_roots_hz(k, b_fwd, len(targets))
                if len(f) < len(targets):
                    continue
                err = f / targets - 1.0
                out.append(LayoutCandidate((b1, b2), d, tuple(float(v) for v in f),
                                           tuple(float(v) for v in err)))
    out.sort(key=lambda c: (c.max_abs_error, float(np.hypot(*c.relative_errors))))
    return out


def probe_nodes_for(config: RigConfig, bearing_nodes) -> tuple[int, int, int]:
    """
    Probe-pair nodes for a bearing layout: inboard next to each bearing, and at the AMB.

    Probes measure the shaft beside a bearing, not inside it; inboard (towards the span) is
    where a probe bracket fits and where the shaft moves more.
    """
    b1, b2 = bearing_nodes
    n = config.shaft.n_nodes
    near_1 = b1 + 1 if b1 < n else b1 - 1
    near_2 = b2 - 1 if b2 > 1 else b2 + 1
    return near_1, config.exciter.node, near_2


def _format(c: LayoutCandidate, config: RigConfig) -> str:
    """One table row for a candidate."""
    z = config.shaft.node_positions_m[c.disk_node - 1]
    b1, b2 = c.bearing_nodes
    return (f'bearings {b1:2d},{b2:2d}  disk {c.disk_node:2d} (z = {z:.3f} m)'
            f'  f1 = {c.critical_speeds_hz[0]:8.3f} Hz ({100 * c.relative_errors[0]:+6.2f} %)'
            f'  f2 = {c.critical_speeds_hz[1]:8.3f} Hz ({100 * c.relative_errors[1]:+6.2f} %)')


def main(argv=None) -> int:
    """Command line: run the search and print the best candidates and the configured one."""
    from rotor_crack_monitor.core.model.analysis import critical_speeds
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig

    parser = argparse.ArgumentParser(
        prog='python -m rotor_crack_monitor.core.model.layout',
        description='Search the rig node layout (docs/layout_search.md).')
    parser.add_argument('--config', default=None, help='rig YAML (default: config/rig.yaml)')
    parser.add_argument('--family', choices=('plausible', 'wide'), default='plausible')
    parser.add_argument('--top', type=int, default=12, help='number of candidates to print')
    args = parser.parse_args(argv)
    config = load_rig(args.config)
    family = plausible_family(config) if args.family == 'plausible' else wide_family(config)
    found = search(config, family)
    print(f'family {family.name}: {len(found)} layouts; targets {TARGET_CRITICAL_SPEEDS_HZ} Hz')
    for c in found[:args.top]:
        print('  ' + _format(c, config))
    within = [c for c in found if c.max_abs_error <= 0.01]
    print(f'{len(within)} layouts within 1 % on both')
    model = build_model(config)
    fwd, bwd = critical_speeds(model, n_forward=2, n_backward=2)
    print(f'configured layout: disk {config.disks[0].node}, bearings '
          f'{[b.node for b in config.bearings]}, probes {[p.node for p in config.probes]}, '
          f'AMB {config.exciter.node}')
    print('  damped forward criticals [Hz]: ' + ', '.join(f'{f:.3f}' for f in fwd)
          + '   backward: ' + ', '.join(f'{f:.3f}' for f in bwd))
    return 0


if __name__ == '__main__':
    sys.exit(main())
