# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Finite-element matrices of the rotor: Timoshenko shaft element, rigid disk, bearing.

Degrees of freedom (the same at every node, indices into a node's 6-vector)::

    0  z      axial displacement                         [m]
    1  x      lateral displacement, horizontal           [m]
    2  y      lateral displacement, vertical (up)        [m]
    3  theta  torsion, rotation about z                  [rad]
    4  alpha  bending rotation about x  (alpha = -dy/dz) [rad]
    5  beta   bending rotation about y  (beta  = +dx/dz) [rad]

The frame is right-handed with the spin Omega about +z. Element matrices are 12 x 12 in the
order [node a (6 DOF), node b (6 DOF)].

The shaft element is Nelson's (1980) cylindrical Timoshenko element (translational and rotary
inertia, gyroscopic matrix, shear-deformable bending stiffness) with the classical axial and
torsional bar matrices. Each bending plane is written in the textbook form with
q = [w_a, w'_a, w_b, w'_b]; the yz plane maps onto it with alpha = -dy/dz, which flips the
sign of the rotation rows and columns (`_YZ_SIGN`).

The bending stiffness takes a separate second moment of area for each plane so that an element
weakened by a crack (different loss about the two axes) is the same element with other
numbers (see `crack.py`).
"""

from dataclasses import dataclass

import numpy as np

DOF_PER_NODE = 6
AXIAL, X, Y, TORSION, ALPHA, BETA = range(DOF_PER_NODE)
LATERAL = (X, Y, ALPHA, BETA)

# Element-local indices (0..11) of each bending plane in the textbook order [w_a, w'_a, w_b, w'_b]
_XZ = np.array([X, BETA, DOF_PER_NODE + X, DOF_PER_NODE + BETA])
_YZ = np.array([Y, ALPHA, DOF_PER_NODE + Y, DOF_PER_NODE + ALPHA])
_YZ_SIGN = np.array([1.0, -1.0, 1.0, -1.0])  # alpha = -dy/dz
_AXIAL = np.array([AXIAL, DOF_PER_NODE + AXIAL])
_TORSION = np.array([TORSION, DOF_PER_NODE + TORSION])


def cowper_shear_coefficient(poisson_ratio: float, diameter_ratio: float = 0.0) -> float:
    """
    Return Cowper's (1966) shear coefficient kappa [-] of a circular tube.

    kappa = 6 (1 + nu) (1 + m^2)^2 / ((7 + 6 nu) (1 + m^2)^2 + (20 + 12 nu) m^2), m the
    ratio of the inner to the outer diameter; m = 0 (solid) gives 6 (1 + nu) / (7 + 6 nu),
    0.886 for steel (nu = 0.3).
    """
    m2 = diameter_ratio ** 2
    a = (1.0 + m2) ** 2
    return 6.0 * (1.0 + poisson_ratio) * a / ((7.0 + 6.0 * poisson_ratio) * a
                                              + (20.0 + 12.0 * poisson_ratio) * m2)


@dataclass(frozen=True)
class ShaftSection:
    """
    Cross-section and material of a uniform shaft element.

    Attributes
    ----------
    youngs_modulus_pa : E [Pa]
    shear_modulus_pa : G [Pa]
    density_kg_per_m3 : rho [kg/m^3]
    area_m2 : A [m^2]
    second_moment_m4 : I of the intact section about a diameter [m^4]; polar moment is 2 I
    shear_coefficient : kappa [-]; 0 (or shear_deformation False) gives Euler-Bernoulli

    """

    youngs_modulus_pa: float
    shear_modulus_pa: float
    density_kg_per_m3: float
    area_m2: float
    second_moment_m4: float
    shear_coefficient: float
    shear_deformation: bool = True

    @classmethod
    def tube(cls, outer_diameter_m: float, inner_diameter_m: float, youngs_modulus_pa: float,
             poisson_ratio: float, density_kg_per_m3: float,
             shear_deformation: bool = True) -> 'ShaftSection':
        """Section of a circular tube [m] (inner diameter 0: a solid shaft)."""
        ro, ri = 0.5 * outer_diameter_m, 0.5 * inner_diameter_m
        return cls(
            youngs_modulus_pa=youngs_modulus_pa,
            shear_modulus_pa=youngs_modulus_pa / (2.0 * (1.0 + poisson_ratio)),
            density_kg_per_m3=density_kg_per_m3,
            area_m2=np.pi * (ro**2 - ri**2),
            second_moment_m4=np.pi * (ro**4 - ri**4) / 4.0,
            shear_coefficient=cowper_shear_coefficient(poisson_ratio, ri / ro),
            shear_deformation=shear_deformation,
        )

    @classmethod
    def solid_circle(cls, diameter_m: float, youngs_modulus_pa: float, poisson_ratio: float,
                     density_kg_per_m3: float, shear_deformation: bool = True) -> 'ShaftSection':
        """Section of a solid circular shaft of the given diameter [m]."""
        return cls.tube(diameter_m, 0.0, youngs_modulus_pa, poisson_ratio, density_kg_per_m3,
                        shear_deformation)

    def shear_parameter(self, length_m: float, second_moment_m4: float) -> float:
        """Timoshenko shear parameter Phi = 12 E I / (kappa G A L^2) [-] (0 without shear)."""
        if not self.shear_deformation:
            return 0.0
        return (12.0 * self.youngs_modulus_pa * second_moment_m4
                / (self.shear_coefficient * self.shear_modulus_pa * self.area_m2 * length_m**2))


def _bending_stiffness(ei: float, length: float, phi: float) -> np.ndarray:
    """Textbook Timoshenko bending stiffness (4, 4) [N/m, N, N m] for q = [w, w', w, w']."""
    L = length
    k = np.array([
        [12.0, 6.0 * L, -12.0, 6.0 * L],
        [6.0 * L, (4.0 + phi) * L**2, -6.0 * L, (2.0 - phi) * L**2],
        [-12.0, -6.0 * L, 12.0, -6.0 * L],
        [6.0 * L, (2.0 - phi) * L**2, -6.0 * L, (4.0 + phi) * L**2],
    ])
    return ei / ((1.0 + phi) * L**3) * k


def _translational_mass(rho_a: float, length: float, phi: float) -> np.ndarray:
    """Textbook Timoshenko translational mass (4, 4) [kg, kg m, kg m^2]."""
    L, p = length, phi
    m1 = 156.0 + 294.0 * p + 140.0 * p**2
    m2 = (22.0 + 38.5 * p + 17.5 * p**2) * L
    m3 = 54.0 + 126.0 * p + 70.0 * p**2
    m4 = (13.0 + 31.5 * p + 17.5 * p**2) * L
    m5 = (4.0 + 7.0 * p + 3.5 * p**2) * L**2
    m6 = (3.0 + 7.0 * p + 3.5 * p**2) * L**2
    m = np.array([
        [m1, m2, m3, -m4],
        [m2, m5, m4, -m6],
        [m3, m4, m1, -m2],
        [-m4, -m6, -m2, m5],
    ])
    return rho_a * L / (420.0 * (1.0 + p)**2) * m


def _rotary_inertia(rho_i: float, length: float, phi: float) -> np.ndarray:
    """Textbook Timoshenko rotary inertia (4, 4) for a rotary inertia per length rho*I [kg m]."""
    L, p = length, phi
    r1 = 36.0
    r2 = (3.0 - 15.0 * p) * L
    r3 = (4.0 + 5.0 * p + 10.0 * p**2) * L**2
    r4 = (-1.0 - 5.0 * p + 5.0 * p**2) * L**2
    m = np.array([
        [r1, r2, -r1, r2],
        [r2, r3, -r2, r4],
        [-r1, -r2, r1, -r2],
        [r2, r4, -r2, r3],
    ])
    return rho_i / (30.0 * L * (1.0 + p)**2) * m


@dataclass(frozen=True)
class ElementMatrices:
    """Mass M, gyroscopic G (multiply by Omega [rad/s]) and stiffness K, each (12, 12), SI."""

    mass: np.ndarray
    gyroscopic: np.ndarray
    stiffness: np.ndarray


def shaft_element_stiffness(section: ShaftSection, length_m: float,
                            second_moment_xz_m4: float | None = None,
                            second_moment_yz_m4: float | None = None) -> np.ndarray:
    """
    Stiffness (12, 12) [SI] of a shaft element, optionally with reduced second moments.

    Parameters
    ----------
    section : ShaftSection
        The intact section (axial and torsional stiffness always use it).
    length_m : float
        Element length [m].
    second_moment_xz_m4 : float or None
        I [m^4] resisting bending in the xz plane (deflection x); default the intact I.
    second_moment_yz_m4 : float or None
        I [m^4] resisting bending in the yz plane (deflection y); default the intact I.

    Notes
    -----
    The shear parameter Phi is evaluated with each plane's own I (a weakened section is also
    less shear-dominated), which is what inverting the cracked flexibility of the cantilever
    element gives.

    """
    i0 = section.second_moment_m4
    i_xz = i0 if second_moment_xz_m4 is None else second_moment_xz_m4
    i_yz = i0 if second_moment_yz_m4 is None else second_moment_yz_m4
    e = section.youngs_modulus_pa
    k = np.zeros((12, 12))
    kxz = _bending_stiffness(e * i_xz, length_m, section.shear_parameter(length_m, i_xz))
    kyz = _bending_stiffness(e * i_yz, length_m, section.shear_parameter(length_m, i_yz))
    k[np.ix_(_XZ, _XZ)] += kxz
    k[np.ix_(_YZ, _YZ)] += _YZ_SIGN[:, None] * kyz * _YZ_SIGN[None, :]
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    k[np.ix_(_AXIAL, _AXIAL)] += e * section.area_m2 / length_m * bar
    polar = 2.0 * i0
    k[np.ix_(_TORSION, _TORSION)] += section.shear_modulus_pa * polar / length_m * bar
    return k


def shaft_element(section: ShaftSection, length_m: float) -> ElementMatrices:
    """Nelson Timoshenko shaft element: mass, gyroscopic and stiffness, each (12, 12)."""
    rho = section.density_kg_per_m3
    i0 = section.second_moment_m4
    phi = section.shear_parameter(length_m, i0)
    mt = _translational_mass(rho * section.area_m2, length_m, phi)
    mr = _rotary_inertia(rho * i0, length_m, phi)
    plane = mt + mr
    m = np.zeros((12, 12))
    m[np.ix_(_XZ, _XZ)] += plane
    m[np.ix_(_YZ, _YZ)] += _YZ_SIGN[:, None] * plane * _YZ_SIGN[None, :]
    bar_mass = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0 * length_m
    m[np.ix_(_AXIAL, _AXIAL)] += rho * section.area_m2 * bar_mass
    m[np.ix_(_TORSION, _TORSION)] += rho * 2.0 * i0 * bar_mass

    # Gyroscopic: kinetic energy Omega * rho * Ip * integral(alpha' beta) dz with Ip = 2 I, so
    # the coupling is twice the rotary inertia, skew between the planes (module docstring).
    g = np.zeros((12, 12))
    coupling = 2.0 * mr
    g[np.ix_(_YZ, _XZ)] = -_YZ_SIGN[:, None] * coupling
    g[np.ix_(_XZ, _YZ)] = coupling * _YZ_SIGN[None, :]
    return ElementMatrices(mass=m, gyroscopic=g, stiffness=shaft_element_stiffness(section,
                                                                                   length_m))


@dataclass(frozen=True)
class RigidDisk:
    """
    Rigid disk: mass [kg], diametral and polar moments of inertia [kg m^2].

    The gyroscopic term follows from the polar kinetic energy Ip Omega alpha' beta.
    """

    mass_kg: float
    diametral_inertia_kg_m2: float
    polar_inertia_kg_m2: float

    @classmethod
    def annulus(cls, outer_diameter_m: float, inner_diameter_m: float, thickness_m: float,
                density_kg_per_m3: float) -> 'RigidDisk':
        """Disk as a steel annulus; the bore is the shaft, whose mass its elements carry."""
        ro, ri, h = 0.5 * outer_diameter_m, 0.5 * inner_diameter_m, thickness_m
        mass = density_kg_per_m3 * np.pi * (ro**2 - ri**2) * h
        polar = 0.5 * mass * (ro**2 + ri**2)
        diametral = mass * (3.0 * (ro**2 + ri**2) + h**2) / 12.0
        return cls(mass, diametral, polar)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the node's mass and gyroscopic matrices, each (6, 6) [SI]."""
        m = np.diag([self.mass_kg, self.mass_kg, self.mass_kg, self.polar_inertia_kg_m2,
                     self.diametral_inertia_kg_m2, self.diametral_inertia_kg_m2])
        g = np.zeros((6, 6))
        g[ALPHA, BETA] = self.polar_inertia_kg_m2
        g[BETA, ALPHA] = -self.polar_inertia_kg_m2
        return m, g
