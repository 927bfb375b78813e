# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Modal reduction of the rotor model (paper eqs 35-38).

    (-w_i^2 M + K) phi_i = 0,   Tr = [phi_1 ... phi_r],   x = Tr xr
    Mr = Tr' M Tr,  Kr = Tr' K Tr,  Dr = Tr' Dd Tr,  Gr = Tr' G Tr,  Fr = Tr' F,  Cr = C Tr

Decisions (the paper does not say):

- The basis is the r lowest *bending* modes of the non-rotating, undamped rotor. The axial and
  torsional rigid-body modes of the free shaft (0 Hz) are left out: they are decoupled from
  bending and invisible to the lateral probes, so keeping them would waste two of the paper's
  r = 6 modes on states that no sensor sees.
- The basis is real: the modes of the symmetric parts of K and M, (K + K')/2 and
  (M + M')/2. Cross-coupled bearings and seals (kxy != kyx) and the gyroscopic matrix make
  the rotating rotor non-symmetric, but they are kept exactly in the projected Kr, Dr, Gr:
  the Galerkin projection on a real basis that spans the bending modes of both planes
  represents them (the reduced model's eigenvalues against the full model's are checked in
  test/test_cross_coupled.py), so complex or state-space modes are not needed here.
- When the symmetric parts leave the xz and yz planes uncoupled (isotropic bearings, or
  bearings whose cross terms are skew, kxy = -kyx, as a fluid film's largely are) the modes
  are computed per plane. Each bending mode then comes as an (x, y) pair with a pure-x and a
  pure-y shape, instead of the arbitrary mixture an eigen-solver returns for a repeated
  eigenvalue. Tr columns are ordered by frequency, x before y: r = 6 gives
  [1x, 1y, 2x, 2y, 3x, 3y]. Otherwise (symmetric coupling of the planes) the modes come from
  all lateral DOFs at once, labelled 'xy'.
- Shapes are mass-normalised (on the symmetric mass), with the sign fixed so that the
  largest-magnitude entry of each shape is positive, so that Tr is reproducible.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import RotorModel
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE


@dataclass(frozen=True)
class ReducedModel:
    """
    The rotor in r modal coordinates xr (x = Tr xr).

    Attributes
    ----------
    basis : Tr, (n_dof, r), mass-normalised bending mode shapes
    natural_frequencies_hz : (r,) non-rotating natural frequencies [Hz]
    planes : (r,) 'x' or 'y', the bending plane of each mode
    mass, stiffness, damping, gyroscopic : (r, r) reduced Mr, Kr, Dr (from Dd), Gr

    """

    basis: np.ndarray
    natural_frequencies_hz: np.ndarray
    planes: tuple
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gyroscopic: np.ndarray

    @property
    def n_modes(self) -> int:
        """Number of retained modes r [-]."""
        return self.basis.shape[1]

    def damping_at(self, speed_rad_s: float) -> np.ndarray:
        """Reduced damping Dr + Omega Gr (r, r) at spin speed Omega [rad/s]."""
        return self.damping + speed_rad_s * self.gyroscopic

    def project_force(self, selection: np.ndarray) -> np.ndarray:
        """Reduced input matrix Tr' B, shape (r, m), of a full (n_dof, m) input matrix B."""
        return self.basis.T @ selection

    def project_output(self, selection: np.ndarray) -> np.ndarray:
        """Reduced output matrix C Tr, shape (p, r), of a full (p, n_dof) output matrix C."""
        return selection @ self.basis


def _plane_dofs(model: RotorModel, translation: int, rotation: int) -> np.ndarray:
    """Global indices of one bending plane: (translation, rotation) of every node."""
    base = DOF_PER_NODE * np.arange(model.n_nodes)[:, None]
    return (base + np.array([translation, rotation])[None, :]).ravel()


def _symmetric_part(a: np.ndarray) -> np.ndarray:
    """Return (A + A') / 2: A itself, bit for bit, when A is symmetric."""
    return 0.5 * (a + a.T)


def bending_modes(model: RotorModel, n_per_plane: int):
    """
    Lowest bending modes of the non-rotating rotor (symmetric parts of K and M).

    Returns a list of (frequency [Hz], plane, shape (n_dof,)) sorted by frequency, x before
    y; plane is 'x', 'y', or 'xy' when the planes are coupled (module docstring).
    """
    k_sym, m_sym = _symmetric_part(model.stiffness), _symmetric_part(model.mass)
    x_dofs = _plane_dofs(model, elements.X, elements.BETA)
    y_dofs = _plane_dofs(model, elements.Y, elements.ALPHA)
    coupling = max(np.abs(a[np.ix_(x_dofs, y_dofs)]).max() / np.abs(a).max()
                   for a in (k_sym, m_sym))
    planes = ((('x', x_dofs), ('y', y_dofs)) if coupling < 1e-12
              else (('xy', np.sort(np.concatenate([x_dofs, y_dofs]))),))
    modes = []
    for plane, dofs in planes:
        m = m_sym[np.ix_(dofs, dofs)]
        k = k_sym[np.ix_(dofs, dofs)]
        count = min(len(dofs), n_per_plane * (3 - len(planes)))
        w2, vecs = scipy.linalg.eigh(k, m, subset_by_index=[0, count - 1])
        for j in range(count):
            shape = np.zeros(model.n_dof)
            v = vecs[:, j]
            v = v / np.sqrt(v @ m @ v)
            shape[dofs] = v * np.sign(v[np.argmax(np.abs(v))])
            modes.append((np.sqrt(max(w2[j], 0.0)) / (2.0 * np.pi), plane, shape))
    modes.sort(key=lambda mode: (round(mode[0], 6), mode[1]))
    return modes


def reduce_model(model: RotorModel, n_modes: int = 6) -> ReducedModel:
    """Reduce `model` to its `n_modes` lowest bending modes (paper eqs 35-38)."""
    if n_modes < 1:
        raise ValueError(f'n_modes must be >= 1, got {n_modes}')
    n_plane = model.n_nodes * 2
    if n_modes > 2 * n_plane:
        raise ValueError(f'n_modes {n_modes} exceeds the {2 * n_plane} bending DOFs')
    modes = bending_modes(model, min(n_plane, (n_modes + 1) // 2 + 1))[:n_modes]
    basis = np.column_stack([shape for _f, _p, shape in modes])
    return ReducedModel(
        basis=basis,
        natural_frequencies_hz=np.array([f for f, _p, _s in modes]),
        planes=tuple(p for _f, p, _s in modes),
        mass=basis.T @ model.mass @ basis,
        stiffness=basis.T @ model.stiffness @ basis,
        damping=basis.T @ model.damping @ basis,
        gyroscopic=basis.T @ model.gyroscopic @ basis,
    )
