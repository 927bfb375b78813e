# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Breathing transverse crack in one shaft element (paper section 3, eqs 5-7).

Depth
    mu = a / (2 R) as in the paper ("40 % crack" is mu = 0.4), 0 <= mu <= 0.5. The circle
    segment formulas and the Papadopoulos compliance use m = a / R = 2 mu.

Crack-fixed (rotating) axes
    xi along the crack front, eta along the depth, pointing from the shaft centre to the crack
    mouth. The frame is at inertial angle psi = phi - phase from (x, y), phi the shaft angle
    [rad] (the angle of the disk unbalance when its phase is 0) and phase the crack phase
    [rad]. Decision: the crack is fully open at psi = pi, where the mouth points down (-y), the
    tension side of a shaft sagging under gravity, and closed at psi = 0 (mouth up); this makes
    the cosine steering f = (1 - cos psi) / 2 (eq 7) agree with gravity-dominated breathing.

Which axis is weakened
    dJ_par, the loss of the second moment about the axis parallel to the front (xi), resists
    bending whose neutral axis is parallel to the front, i.e. deflection along eta (the crack
    depth direction): the eta-z plane. dJ_perp (about eta) weakens deflection along xi, much
    less (the 3D compliance about it is 5-19 % of c_par for 0.1 <= a/D <= 0.5). In crack
    axes the element is Nelson's element with I_xz = J0 - dJ_perp (deflection xi) and
    I_yz = J0 - dJ_par (deflection eta).

Depth to the reductions (the crack element; issue 24: checked against 3D elasticity)
    Eq 5's compliance equivalence about each axis separately: an element of length l whose
    second moment about an axis is J0 - dJ has the extra end rotation l / (E (J0 - dJ)) -
    l / (E J0) per unit moment, which equals the crack's local compliance c about that axis
    when dJ / J0 = q / (1 + q), q = E J0 c / l. So the cracked element carries exactly the
    crack's compliance whatever its length, about both axes, and the loss converges with
    the mesh.
    c_par = c55 (1 - nu^2) / (E R^3), c55 the Dimarogonas-Papadopoulos strip compliance
        (`papadopoulos_c55`); eq 5's F(mu) = (pi / 4) c55 is this in the
        paper's form, q = (R / l) (1 - nu^2) F. It is +1.9 .. +5.5 % of the 3D elasticity
        far field for a/D 0.1..0.5 (docs/crack_model.md).
    c_perp = r(a/D) c_par, r the ratio perp / par of the 3D far-field compliances
        (`CRACK3D_*`, from scripts/crack3d, stored in test/data/crack3d), interpolated
        linearly in a/D with r(0) = 0. Why the 3D ratio: no published formula is close (the
        strip method's c44 overstates the 3D perp by 26 % at a/D 0.1 up to 3.7x at 0.5, the
        Papadopoulos table's c44 is half of that by convention), and the rule used before
        (dJ_perp = dJ_par x the circle-segment ratio) was not compliance-equivalent: -35 ..
        +129 % of 3D, varying with l. The ratio carries c55's small offset into perp, so the
        axis difference c_par - c_perp is within the same +2..+6 % of 3D. Linear in a/D
        because the ratio is smooth and concave (second differences <= 0.015): between the
        3D points a cubic differs from it by < 2 % of c_perp (tested), and it needs no
        scipy.interpolate at start-up.
    The 3D reference is at nu = 0.3; the (1 - nu^2) factor of c55 carries other Poisson
    ratios (steel 0.27..0.30), as the strip method does.

    ``route`` names this model ('compliance', the only one). Earlier routes are refused by
    name: 'mayes_davies' (the same c_par, the segment-ratio rule for perp), 'segment' (the
    circle-segment loss on the whole element: its added compliance grows with l, 4-12x the
    3D value at l = 3 D) and 'mayes_davies_face' (F = segment dJ_par / J0, the paper's
    literal "change at the crack face", not compliance-consistent). Bags record the route
    in /rig/info, so a record made with an earlier model says so.

Stiffness
    Kc (12, 12), crack axes: Nelson element with the intact J minus the element with the reduced
    second moments (shear parameter recomputed per plane; `elements.shaft_element_stiffness`).
    Only the 8 lateral DOFs [x_a, y_a, alpha_a, beta_a, x_b, y_b, alpha_b, beta_b] change
    (rank <= 4). The element stiffness in inertial axes at shaft angle phi is
    K0 - f(phi) T(psi) Kc T(psi)', T = blockdiag of R(psi) = [[c, -s], [s, c]] acting on each
    (x, y) and (alpha, beta) pair (a rotation vector turns like a displacement).
"""

from dataclasses import dataclass

import numpy as np

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE

ROUTES = ('compliance',)
DEFAULT_ROUTE = 'compliance'
# earlier routes, refused with the reason (module docstring, docs/crack_model.md)
REMOVED_ROUTES = {
    'mayes_davies': 'its perpendicular axis was not compliance-equivalent (-35 .. +129 % of '
                    '3D elasticity, varying with the element length)',
    'segment': 'its added compliance grows with the element length (4-12x 3D elasticity at '
               'l = 3 D)',
    'mayes_davies_face': 'its F is a geometric ratio, not the crack compliance',
}

# 3D elasticity far-field added compliances x E R^3 at nu = 0.3 (open crack, L/D = 3 segment,
# Richardson-extrapolated; scripts/crack3d/crack3d_reference.py, stored in
# test/data/crack3d/crack3d_reference.json, which test_crack3d checks these against)
CRACK3D_A_OVER_D = (0.1, 0.2, 0.3, 0.4, 0.5)
CRACK3D_PAR_E_R3 = (0.12685, 0.62533, 1.6347, 3.4894, 6.9575)
CRACK3D_PERP_E_R3 = (0.0068811, 0.066131, 0.23881, 0.60287, 1.2945)
MAX_DEPTH = 0.5  # mu = a / (2 R); the strip compliance is singular beyond half the diameter

# Element-local (0..11) indices of the 8 lateral DOFs, node-major [x, y, alpha, beta] x 2
LATERAL_LOCAL = np.array([elements.X, elements.Y, elements.ALPHA, elements.BETA,
                          DOF_PER_NODE + elements.X, DOF_PER_NODE + elements.Y,
                          DOF_PER_NODE + elements.ALPHA, DOF_PER_NODE + elements.BETA])

# Rotation generator: T(psi) = cos(psi) I + sin(psi) J on the 8 lateral DOFs
_J8 = np.kron(np.eye(4), np.array([[0.0, -1.0], [1.0, 0.0]]))


def _check_depth(depth):
    if not 0.0 <= depth <= MAX_DEPTH:
        raise ValueError(f'crack depth mu = a/(2R) must be in [0, {MAX_DEPTH}], got {depth!r}')


def tada_f2(s):
    """Tada bending factor F2(s) [-] of an edge-cracked strip, s = depth / height."""
    lam = 0.5 * np.pi * s
    lam = np.where(lam == 0.0, 1e-300, lam)
    return (np.sqrt(np.tan(lam) / lam) * (0.923 + 0.199 * (1.0 - np.sin(lam))**4)
            / np.cos(lam))


def tada_f1(s):
    """Tada tension factor F1(s) [-] of an edge-cracked strip, s = depth / height."""
    lam = 0.5 * np.pi * s
    lam = np.where(lam == 0.0, 1e-300, lam)
    return (np.sqrt(np.tan(lam) / lam) * (0.752 + 2.02 * s + 0.37 * (1.0 - np.sin(lam))**3)
            / np.cos(lam))


def strip_integral(depth_over_radius: float, kernel, n_points: int = 64) -> float:
    """
    Return (32/pi) int_{-b}^{b} int_0^{amax(xi)} kernel(xi, a, s, root) da dxi [-].

    The strip method's compliance integral over a straight-front crack of depth m = a/R <= 1
    (research notes 1.2): amax = sqrt(1 - xi^2) - (1 - m), b = sqrt(m (2 - m)), s = a / (2
    root) the strip's relative depth, root = sqrt(1 - xi^2). `kernel` must be even in xi.
    Gauss-Legendre in both directions (outer xi = b sin(theta), which is smooth at the ends).
    """
    m = float(depth_over_radius)
    if not 0.0 <= m <= 1.0:
        raise ValueError(f'a/R must be in [0, 1], got {m!r}')
    if m == 0.0:
        return 0.0
    nodes, weights = np.polynomial.legendre.leggauss(n_points)
    b = np.sqrt(m * (2.0 - m))
    theta = 0.25 * np.pi * (nodes + 1.0)  # [0, pi/2], symmetric half of xi in [-b, b]
    w_theta = 0.25 * np.pi * weights
    xi = b * np.sin(theta)
    dxi = b * np.cos(theta)
    root = np.sqrt(1.0 - xi**2)
    amax = root - (1.0 - m)
    alpha = 0.5 * amax[:, None] * (nodes[None, :] + 1.0)
    w_alpha = 0.5 * amax[:, None] * weights[None, :]
    s = alpha / (2.0 * root[:, None])
    inner = (w_alpha * kernel(xi[:, None], alpha, s, root[:, None])).sum(axis=1)
    return float(32.0 / np.pi * 2.0 * np.sum(w_theta * dxi * inner))


def papadopoulos_c55(depth_over_radius: float, n_points: int = 64) -> float:
    """
    Return the dimensionless bending compliance c55 [-] of a straight-front crack.

    Strip method (research notes 1.2, `strip_integral`):
    c55 = (32/pi) int_{-b}^{b} int_0^{amax(xi)} (1 - xi^2) a F2(a / (2 sqrt(1 - xi^2)))^2
    da dxi, m = a/R <= 1. The local rotational compliance is c55 (1 - nu^2) / (E R^3)
    [rad/(N m)].
    """
    return strip_integral(depth_over_radius,
                          lambda xi, a, s, root: (1.0 - xi**2) * a * tada_f2(s)**2, n_points)


def perpendicular_ratio(depth: float) -> float:
    """
    Return r = c_perp / c_par [-] of an open crack of depth mu = a / (2 R) [-].

    The ratio of the 3D elasticity far-field compliances (`CRACK3D_*`), linear in a/D = mu
    between the 3D points, r(0) = 0; mu is at most 0.5, the last 3D point.
    """
    _check_depth(depth)
    a_over_d = (0.0,) + CRACK3D_A_OVER_D
    ratio = (0.0,) + tuple(p / q for p, q in zip(CRACK3D_PERP_E_R3, CRACK3D_PAR_E_R3))
    return float(np.interp(depth, a_over_d, ratio))


def local_compliances(depth: float, radius_m: float, youngs_modulus_pa: float,
                      poisson_ratio: float) -> tuple:
    """
    Return the open crack's local compliances (c_par, c_perp) [rad/(N m)].

    c_par = c55 (1 - nu^2) / (E R^3) about the axis parallel to the front (the one that opens
    the crack), c_perp = `perpendicular_ratio` x c_par; depth mu = a / (2 R) [-], R [m],
    E [Pa]. Module docstring.
    """
    _check_depth(depth)
    c_par = papadopoulos_c55(2.0 * depth) * (1.0 - poisson_ratio**2) \
        / (youngs_modulus_pa * radius_m**3)
    return c_par, perpendicular_ratio(depth) * c_par


def compliance_equivalent_loss(compliance_rad_per_n_m: float, second_moment_m4: float,
                               element_length_m: float, youngs_modulus_pa: float) -> float:
    """
    Return the loss dJ [m^4] that gives an element of length l [m] the added compliance c.

    dJ / J0 = q / (1 + q), q = E J0 c / l, c [rad/(N m)], J0 [m^4], E [Pa]: the element's extra
    end rotation under a pure moment, l / (E (J0 - dJ)) - l / (E J0), is then c whatever l is.
    """
    q = youngs_modulus_pa * second_moment_m4 * compliance_rad_per_n_m / element_length_m
    return second_moment_m4 * q / (1.0 + q)


def check_route(route: str) -> None:
    """Raise ValueError for a route that is not the crack model's, naming why if removed."""
    if route in ROUTES:
        return
    if route in REMOVED_ROUTES:
        raise ValueError(f'crack route {route!r} was removed: {REMOVED_ROUTES[route]}; the '
                         f'crack model is {DEFAULT_ROUTE!r} (docs/crack_model.md)')
    raise ValueError(f'unknown crack route {route!r} (known: {", ".join(ROUTES)})')


def second_moment_losses(depth: float, radius_m: float, element_length_m: float,
                         youngs_modulus_pa: float, poisson_ratio: float,
                         route: str = DEFAULT_ROUTE) -> tuple:
    """
    Return (dJ_par, dJ_perp) [m^4] of the element of length l [m] holding a crack of depth mu.

    Each the compliance-equivalent loss of `local_compliances` (module docstring); both are 0
    for mu = 0. R [m], E [Pa].
    """
    check_route(route)
    _check_depth(depth)
    if depth == 0.0:
        return 0.0, 0.0
    j0 = np.pi * radius_m**4 / 4.0
    return tuple(compliance_equivalent_loss(c, j0, element_length_m, youngs_modulus_pa)
                 for c in local_compliances(depth, radius_m, youngs_modulus_pa,
                                            poisson_ratio))


def breathing(angle_rad, phase_rad: float = 0.0):
    """Return the steering f = (1 - cos(phi - phase)) / 2 [-] (0 closed, 1 open), eq 7."""
    return 0.5 * (1.0 - np.cos(np.asarray(angle_rad) - phase_rad))


@dataclass(frozen=True)
class CrackStiffness:
    """
    Stiffness loss of a fully open crack in one element, in crack-fixed axes.

    Attributes
    ----------
    element : element number (1-based)
    depth : mu = a / (2 R) [-]
    phase_rad : crack phase [rad]: f = (1 - cos(phi - phase)) / 2, crack axes at phi - phase
    route : depth-to-stiffness route (module docstring)
    loss_parallel_m4, loss_perpendicular_m4 : dJ_par, dJ_perp [m^4]
    kc12 : (12, 12) element stiffness loss Kc [SI], crack axes, element DOF order
    kc8 : (8, 8) its lateral block, order [x_a, y_a, alpha_a, beta_a, x_b, y_b, alpha_b, beta_b]
    dofs : (8,) global DOF indices (0-based) of the kc8 rows, for the full model
    lateral_index : (8,) indices of the kc8 rows in the lateral subsystem (`model.lateral_dofs`)

    """

    element: int
    depth: float
    phase_rad: float
    route: str
    loss_parallel_m4: float
    loss_perpendicular_m4: float
    kc12: np.ndarray
    kc8: np.ndarray
    dofs: np.ndarray
    lateral_index: np.ndarray

    @property
    def is_zero(self) -> bool:
        """True for a healthy rotor (depth 0)."""
        return not np.any(self.kc8)

    def rotation_terms(self) -> tuple:
        """
        Return (KA, KB, KC), each (8, 8): T(psi) kc8 T(psi)' = KA + cos 2psi KB + sin 2psi KC.

        With T = cos psi I + sin psi J the quadratic form splits into a constant and a 2psi
        part; the integrator and the harmonic balance use this to avoid rotating every step.
        """
        k, j = self.kc8, _J8
        jkj = j @ k @ j.T
        return 0.5 * (k + jkj), 0.5 * (k - jkj), 0.5 * (j @ k + k @ j.T)

    def weights(self, angle_rad) -> np.ndarray:
        """Return f(psi) (1, cos 2psi, sin 2psi), shape (n, 3), at shaft angles phi [rad]."""
        psi = np.atleast_1d(np.asarray(angle_rad, dtype=float)) - self.phase_rad
        f = 0.5 * (1.0 - np.cos(psi))
        return np.stack([f, f * np.cos(2.0 * psi), f * np.sin(2.0 * psi)], axis=1)

    def rotated(self, angle_rad: float) -> np.ndarray:
        """Open-crack loss T(psi) kc8 T(psi)' (8, 8) in inertial axes at shaft angle phi [rad]."""
        psi = angle_rad - self.phase_rad
        t = np.cos(psi) * np.eye(8) + np.sin(psi) * _J8
        return t @ self.kc8 @ t.T

    def loss(self, angle_rad: float) -> np.ndarray:
        """Stiffness loss f(phi) T kc8 T' (8, 8) [SI] at shaft angle phi [rad]: K = K0 - loss."""
        return float(breathing(angle_rad, self.phase_rad)) * self.rotated(angle_rad)

    def loss_full(self, angle_rad: float, n_dof: int) -> np.ndarray:
        """Return the same loss scattered into an (n_dof, n_dof) matrix of the full model."""
        out = np.zeros((n_dof, n_dof))
        out[np.ix_(self.dofs, self.dofs)] = self.loss(angle_rad)
        return out

    def fourier_coefficients(self) -> np.ndarray:
        """
        Return C (7, 8, 8) complex with loss(phi) = sum_{j=-3..3} C[j + 3] exp(i j phi).

        The loss is a trigonometric polynomial of degree 3 in phi (f is degree 1, the rotation
        degree 2), so 16 samples give the coefficients exactly (to round-off).
        """
        n = 16
        phi = 2.0 * np.pi * np.arange(n) / n
        samples = np.array([self.loss(p) for p in phi])
        spec = np.fft.fft(samples, axis=0) / n
        return np.array([spec[j % n] for j in range(-3, 4)])


def crack_stiffness(model, element: int, depth: float, phase_rad: float = 0.0,
                    route: str = DEFAULT_ROUTE) -> CrackStiffness:
    """
    Build the open-crack stiffness loss of element number `element` (1-based) of `model`.

    Parameters
    ----------
    model : core.model.assembly.RotorModel
        The rotor (its section, element length and DOF map).
    element : int
        Cracked element, 1..n_elements.
    depth : float
        mu = a / (2 R) [-], 0..0.5.
    phase_rad : float
        Crack phase [rad] relative to the shaft angle (module docstring).
    route : str
        'compliance', the crack model (module docstring).

    """
    n_el = model.config.shaft.n_elements
    if isinstance(element, bool) or not isinstance(element, (int, np.integer)) \
            or not 1 <= element <= n_el:
        raise ValueError(f'crack element {element!r} is not on the shaft (1..{n_el})')
    _check_depth(depth)
    section = model.element_section(element)
    length = model.element_length(element)
    segment = model.config.shaft.section_of(element)
    if not segment.is_solid:
        # the flexibility integral (Dimarogonas / Mayes-Davies) is that of a solid circle;
        # a hollow section's crack front and its closure are other physics
        raise ValueError(f'crack element {element} is in a hollow section (bore '
                         f'{segment.inner_diameter_m:g} m): the crack model is that of a '
                         'solid circular section')
    radius = 0.5 * segment.outer_diameter_m
    material = model.config.materials[segment.material]
    loss_par, loss_perp = second_moment_losses(depth, radius, length,
                                               material.youngs_modulus_pa,
                                               material.poisson_ratio, route)
    j0 = section.second_moment_m4
    intact = elements.shaft_element_stiffness(section, length)
    cracked = elements.shaft_element_stiffness(section, length,
                                               second_moment_xz_m4=j0 - loss_perp,
                                               second_moment_yz_m4=j0 - loss_par)
    kc12 = intact - cracked
    kc8 = kc12[np.ix_(LATERAL_LOCAL, LATERAL_LOCAL)]
    kc8 = 0.5 * (kc8 + kc8.T)
    dofs = model.element_dofs(element)[LATERAL_LOCAL]
    lateral = model.lateral_dofs
    lateral_index = np.searchsorted(lateral, dofs)
    if not np.array_equal(lateral[lateral_index], dofs):  # pragma: no cover - layout bug
        raise RuntimeError('crack DOFs are not lateral DOFs of the model')
    return CrackStiffness(element=int(element), depth=float(depth), phase_rad=float(phase_rad),
                          route=route, loss_parallel_m4=float(loss_par),
                          loss_perpendicular_m4=float(loss_perp), kc12=kc12, kc8=kc8,
                          dofs=dofs, lateral_index=lateral_index)
