# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Added bending compliance of a cracked element, ours and the published ones (issue 24).

Pure numerics for the comparison with the 3D elasticity reference
(``scripts/crack3d/crack3d_reference.py``, stored in ``test/data/crack3d/``); nothing here is
used by the simulator (the crack element itself, with its 3D table, is `crack.py`).

Added compliance
    The extra end-to-end rotation per unit pure end moment [rad/(N m)] of the cracked element
    over the intact one, about the axis parallel to the crack front (``par``: that bending opens
    the crack) and about the perpendicular axis (``perp``). For a Nelson (Timoshenko) element
    under a pure moment the shear force is zero, so the rotation is M l / (E I) whatever the
    shear parameter: added = l / (E (J0 - dJ)) - l / (E J0). `element_added_compliance` takes
    it from the element stiffness itself (node a clamped, moment at node b), which checks that.

Published compliances (strip method, Dimarogonas / Papadopoulos; C.A. Papadopoulos, "Some
comments on the calculation of the local flexibility of cracked shafts", JSV 278 (2004)
1205-1211, its table of c55, c44, c45 as stored in ROSS ``ross/faults/data/PAPADOPOULOS.csv``)
    c55: `crack.papadopoulos_c55`. c44 about the perpendicular axis uses Tada's tension factor
    F1; the table's c44 is half the full-width integral (research notes 1.2), i.e. one half of
    the front open; ``full_width=True`` gives the linear open crack (both halves), the
    counterpart of the 3D open-crack solution.

ROSS's Mayes crack as ROSS applies it (ross-rotordynamics 2.3.0, ``ross/faults/crack.py``,
``Crack.__init__``, ``Crack.mayes`` and ``Crack._compute_crack_stiffness_gasch_mayes``)
    The cantilever flexibility Co (tip [x, y, alpha, beta], shear parameter phi in the tip
    translation) gets c55 on alpha-alpha, c44 on beta-beta and c45 between; Kc = Co^-1 of that.
    Only the tip translational stiffnesses Kc[0, 0], Kc[1, 1] are steered and put back into the
    intact 2 x 2 cantilever stiffness (the coupling and rotational entries stay those of Ko);
    the element is T k T'. `ross_mayes_added_compliance` rebuilds that for the fully open
    crack and returns its pure-moment added compliance (stored ROSS numbers in
    ``test/data/crack3d/ross_mayes_oracle.json``).
"""

import numpy as np

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.rig import crack

_BENDING_B = {'perp': elements.DOF_PER_NODE + elements.BETA,    # deflection x, about eta
              'par': elements.DOF_PER_NODE + elements.ALPHA}   # deflection y, about xi


def papadopoulos_c44(depth_over_radius: float, full_width: bool = False) -> float:
    """
    Return the dimensionless compliance c44 [-] about the axis perpendicular to the front.

    (32/pi) int int xi^2 alpha F1(s)^2 over the crack (strip method); the published table
    (Papadopoulos 2004, ROSS PAPADOPOULOS.csv) holds half of it, which is the default here.
    Scale by (1 - nu^2) / (E R^3) for [rad/(N m)].
    """
    full = crack.strip_integral(depth_over_radius,
                                lambda xi, a, s, root: xi**2 * a * crack.tada_f1(s)**2)
    return full if full_width else 0.5 * full


def papadopoulos_c45(depth_over_radius: float) -> float:
    """Return the table's cross compliance c45 [-], (32/pi) int int |xi| sqrt(1-xi^2) a F1 F2."""
    return crack.strip_integral(depth_over_radius,
                                lambda xi, a, s, root: np.abs(xi) * root * a
                                * crack.tada_f1(s) * crack.tada_f2(s))


def strip_compliances(depth: float, radius_m: float, youngs_modulus_pa: float,
                      poisson_ratio: float, full_width: bool = True) -> tuple:
    """
    Return the strip-method local compliances (c_par, c_perp) [rad/(N m)] of an open crack.

    depth is mu = a / (2 R) [-]. c_par = c55 (1 - nu^2) / (E R^3); c_perp from c44 (both
    halves open with ``full_width``, the table's half otherwise).
    """
    crack._check_depth(depth)
    scale = (1.0 - poisson_ratio**2) / (youngs_modulus_pa * radius_m**3)
    m = 2.0 * depth
    return (crack.papadopoulos_c55(m) * scale,
            papadopoulos_c44(m, full_width=full_width) * scale)


def _solid_section(radius_m, youngs_modulus_pa, poisson_ratio, shear_deformation):
    return elements.ShaftSection.solid_circle(2.0 * radius_m, youngs_modulus_pa,
                                              poisson_ratio, 7850.0, shear_deformation)


def _tip_rotation(k12, axis):
    """Rotation of node b per unit end moment [rad/(N m)], node a clamped."""
    b = elements.DOF_PER_NODE + np.array([elements.X, elements.Y, elements.ALPHA,
                                          elements.BETA])
    flex = np.linalg.inv(k12[np.ix_(b, b)])
    i = int(np.nonzero(b == _BENDING_B[axis])[0][0])
    return float(flex[i, i])


def element_added_compliance(depth: float, radius_m: float, element_length_m: float,
                             youngs_modulus_pa: float, poisson_ratio: float,
                             route: str = crack.DEFAULT_ROUTE, steering: float = 1.0,
                             shear_deformation: bool = True) -> tuple:
    """
    Return our cracked element's added compliance (par, perp) [rad/(N m)] under a pure moment.

    The element is what `crack.crack_stiffness` builds: K0 - steering Kc, Kc the loss of the
    fully open crack (`crack.second_moment_losses`), steering f in [0, 1] (1 fully open).
    Computed from the element stiffness (node a clamped, unit moment at node b), so the
    Timoshenko shear parameter is in it.
    """
    section = _solid_section(radius_m, youngs_modulus_pa, poisson_ratio, shear_deformation)
    loss_par, loss_perp = crack.second_moment_losses(depth, radius_m, element_length_m,
                                                     youngs_modulus_pa, poisson_ratio, route)
    j0 = section.second_moment_m4
    intact = elements.shaft_element_stiffness(section, element_length_m)
    reduced = elements.shaft_element_stiffness(section, element_length_m,
                                               second_moment_xz_m4=j0 - loss_perp,
                                               second_moment_yz_m4=j0 - loss_par)
    k = intact - steering * (intact - reduced)
    return tuple(_tip_rotation(k, ax) - _tip_rotation(intact, ax) for ax in ('par', 'perp'))


def beam_added_compliance(loss_m4: float, second_moment_m4: float, element_length_m: float,
                          youngs_modulus_pa: float) -> float:
    """Return l / (E (J0 - dJ)) - l / (E J0) [rad/(N m)], the closed form of the above."""
    return (element_length_m / (youngs_modulus_pa * (second_moment_m4 - loss_m4))
            - element_length_m / (youngs_modulus_pa * second_moment_m4))


def ross_cantilever_stiffness(section, length_m: float, depth: float, radius_m: float,
                              poisson_ratio: float) -> tuple:
    """
    Return ROSS's cantilever tip stiffnesses (Ko, Kc), each (4, 4) [SI], intact and open.

    Tip [x, y, alpha, beta] of an element of length l [m] clamped at node a: the flexibility
    Co with the Timoshenko phi in the tip translation, and Cc = Co + the crack's c55 (alpha),
    c44 (beta, the table's half-width) and c45 (between), scaled (1 - nu^2) / (E R^3);
    `section` the element's `ShaftSection`, depth mu [-], R [m]. ROSS 2.3.0's
    ``Crack.__init__``, with the strip integrals for the table.
    """
    crack._check_depth(depth)
    e, ie = section.youngs_modulus_pa, section.second_moment_m4
    phi = section.shear_parameter(length_m, ie)
    co1, co2, co3 = length_m**3 * (1.0 + phi / 4.0) / 3.0, length_m**2 / 2.0, length_m
    co = np.array([[co1, 0.0, 0.0, co2], [0.0, co1, -co2, 0.0],
                   [0.0, -co2, co3, 0.0], [co2, 0.0, 0.0, co3]]) / (e * ie)
    m = 2.0 * depth
    c45 = papadopoulos_c45(m)
    cc = co.copy()
    cc[2:, 2:] += (1.0 - poisson_ratio**2) / (e * radius_m**3) * np.array(
        [[crack.papadopoulos_c55(m), c45], [c45, papadopoulos_c44(m)]])
    return np.linalg.inv(co), np.linalg.inv(cc)


def ross_mayes_added_compliance(depth: float, radius_m: float, element_length_m: float,
                                youngs_modulus_pa: float, poisson_ratio: float) -> tuple:
    """
    Return the added compliance (par, perp) [rad/(N m)] of ROSS's open Mayes crack element.

    Rebuilds ROSS 2.3.0's construction (module docstring) with the table coefficients from
    the strip integrals (c55, half-width c44, c45) and the element's Timoshenko phi (Cowper
    kappa). par is ROSS's alpha (yz plane, c55), perp its beta (xz plane, c44). A negative or
    huge value means ROSS's open element is not positive definite under a pure moment.
    """
    section = _solid_section(radius_m, youngs_modulus_pa, poisson_ratio, True)
    ko, kc = ross_cantilever_stiffness(section, element_length_m, depth, radius_m,
                                       poisson_ratio)

    def rotation(k_tip, k_cross, k_rot):
        # the element T k T' under a pure moment: the cantilever's rotational flexibility
        return k_tip / (k_tip * k_rot - k_cross**2)

    intact = rotation(ko[0, 0], ko[0, 3], ko[3, 3])
    perp = rotation(kc[0, 0], ko[0, 3], ko[3, 3]) - intact   # x-z plane, beta, c44
    par = rotation(kc[1, 1], ko[1, 2], ko[2, 2]) - intact    # y-z plane, alpha, c55
    return float(par), float(perp)


class RossMayesCrack:
    """
    ROSS 2.3's breathing Mayes crack element, as an angle-dependent loss on our element.

    For comparing crack models on one rotor (`bench detectability --compare-crack-model`),
    never for simulating: it fails the 3D check (module docstring). ROSS's construction
    (``Crack.mayes`` and ``_compute_crack_stiffnes_gasch_mayes``): the rotating-frame tip
    stiffnesses
    ke = ko - f dk_x, kn = ko - f dk_y, f = (1 - cos psi) / 2, dk_x = Ko[0,0] - Kc[0,0] (c44),
    dk_y = Ko[1,1] - Kc[1,1] (c55), are turned to fixed axes, T' diag(ke, kn) T, and only the
    diagonal of that is kept: each plane's tip translational stiffness is lowered by
    dk_x(psi) = f (cos^2 psi dk_x + sin^2 psi dk_y) in x-z and dk_y(psi) = f (sin^2 psi dk_x +
    cos^2 psi dk_y) in y-z. In element DOFs the loss is dk_x(psi) t t' + dk_y(psi) s s', t and
    s the cantilever tip deflections x_b - x_a - l beta_a and y_b - y_a + l alpha_a (ROSS's
    Toxy, Toyz; beta = dx/dz, alpha = -dy/dz, as ours). psi = phi - phase; closed at psi = 0
    and open at pi with c55 on y, as our crack (`crack.py`).

    Attributes: ``element``, ``depth``, ``phase_rad``, ``lateral_index`` (8,) into the
    model's lateral DOFs, ``tip_losses`` (dk_x, dk_y) [N/m] of the open crack.
    """

    def __init__(self, model, element: int, depth: float, phase_rad: float = 0.0):
        """Build the loss for `element` (1-based) of `model` with a crack of depth mu [-]."""
        segment = model.config.shaft.section_of(element)
        length = model.element_length(element)
        ko, kc = ross_cantilever_stiffness(
            model.element_section(element), length, depth, 0.5 * segment.outer_diameter_m,
            model.config.materials[segment.material].poisson_ratio)
        self.element, self.depth, self.phase_rad = int(element), float(depth), float(phase_rad)
        self.tip_losses = (float(ko[0, 0] - kc[0, 0]), float(ko[1, 1] - kc[1, 1]))
        # lateral order [x_a, y_a, alpha_a, beta_a, x_b, y_b, alpha_b, beta_b]
        self._t = np.array([-1.0, 0.0, 0.0, -length, 1.0, 0.0, 0.0, 0.0])
        self._s = np.array([0.0, -1.0, length, 0.0, 0.0, 1.0, 0.0, 0.0])
        dofs = model.element_dofs(element)[crack.LATERAL_LOCAL]
        self.lateral_index = np.searchsorted(model.lateral_dofs, dofs)

    @property
    def is_zero(self) -> bool:
        """True for a healthy rotor (depth 0)."""
        return self.depth == 0.0

    def loss(self, angle_rad: float) -> np.ndarray:
        """Return the (8, 8) stiffness loss [SI] in fixed axes at shaft angle phi [rad]."""
        psi = angle_rad - self.phase_rad
        f = crack.breathing(psi)
        c2, s2 = np.cos(psi)**2, np.sin(psi)**2
        dkx, dky = self.tip_losses
        return (f * (c2 * dkx + s2 * dky) * np.outer(self._t, self._t)
                + f * (s2 * dkx + c2 * dky) * np.outer(self._s, self._s))
