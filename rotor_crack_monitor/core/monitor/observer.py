# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Augmented reduced model, observability test, gain design and the discrete observer.

Paper eqs 8-17, 20-30, 39-44. The reduced rotor (r bending modes, `reduction.py`) is augmented
with an auxiliary oscillator ma xa'' + da xa' + ka xa = 0 coupled into the rotor through the
stiffness column Ka (the paper takes Da = 0):

    Mr xr'' + (Dr + Omega Gr) xr' + Kr xr + Kar xa = Fr,      Kar = Tr' Ka     (r,)
    ma xa'' + da xa' + ka xa = 0

State order z = [xr (r), xa, vr (r), va], n = 2 r + 2 (the paper's, eq 42), so

    Aer = [[0, I], [-Me^-1 Ke, -Me^-1 De]]   Me = diag(Mr, ma)   Ke = [[Kr, Kar], [0, ka]]
    Cer = [Cx Tr, 0, 0, 0]  (2P_y, n)        Ber = [0; Me^-1 [Tr' Bu; 0]]

Coupling vector. The paper writes Kf = [0, kfy, kfx, 0, 0, 0]' in its own node order. In this
project's node order [z, x, y, theta, alpha, beta] (`elements.py`) that is kfx on x and kfy on
y of candidate node q; the paper only ever uses kfx = kfy, so the mapping cannot change a
result. A state xa then acts on the rotor as the lateral force -[kfx, kfy] xa [N] at node q.

Known inputs u (3 + 2 P,) per sample: [1 (gravity switch) [-], unbalance Fx, Fy [N] at the
disk, then Fx, Fy [N] of each exciter at its node, in config order] (P =
`RigConfig.n_force_pairs` = max(1, number of exciters): 5 inputs for the paper's rig with its
one AMB, and for a rotor without an exciter, whose pair is zero; `n_known_inputs`). The
unbalance is rebuilt from the measured shaft angle and speed (`RotorModel.unbalance_force`),
the exciter forces are the measured ones. The outputs are the 2P_y probes y1..y{2P_y} of the
rig's P_y >= 1 probe pairs (`RigConfig.n_probe_pairs`; 6 on the paper rig). The observer

    z_hat' = (Aer - L Cer) z_hat + Ber u + L y

is discretised exactly at the sample period for piecewise-linear (first-order hold, default)
or piecewise-constant (zero-order hold) samples of u and y. Decision: first-order hold is the
default because a zero-order hold delays a sampled 27 Hz signal by half a sample (0.085 rad at
1 kHz), which the observer would misread as an unexplained force, i.e. as a crack; the
first-order hold removes that bias to second order (see docs/observer_design.md).

Scaling. The state is in SI units with mass-normalised modal coordinates (xr in m kg^0.5,
Mr = I), y in metres. The LQ weights of the paper (Q = diag(q1 I, q3, q2 I, q4) = 1e8 / 1,
R = 0.1 I) are used in these units; only the ratio Q / R shapes L, and with |Cx Tr| ~ 0.5
the base-state bandwidth is ~ sqrt(q1 / r1) ~ 3e4 rad/s, i.e. the base states follow the
probes almost algebraically and xa collects the force the base model cannot explain. The
PBH observability test is computed on a diagonally balanced, norm-scaled copy of (Aer, Cer)
so that its margin does not depend on the units of the states.
"""

from dataclasses import dataclass
from dataclasses import field
import warnings

import numpy as np
import scipy.linalg

from rotor_crack_monitor.core import memo
from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.assembly import RotorModel
from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.model.config import non_negative
from rotor_crack_monitor.core.model.config import positive
from rotor_crack_monitor.core.model.reduction import ReducedModel
from rotor_crack_monitor.core.records import RigRecord

GAIN_DESIGNS = ('lq', 'place')
HOLDS = ('foh', 'zoh')


class ObserverDesignError(ValueError):
    """The requested observer cannot be built (unobservable, unstable, bad parameters)."""


@dataclass(frozen=True)
class AuxiliaryParams:
    """
    The auxiliary oscillator and its coupling (paper eqs 9, 43-44).

    The unit of xa is nominal [m]; the force it puts on the rotor is -kf xa [N].
    """

    mass_kg: float = field(default=1.0, metadata=positive('ma [kg]'))
    stiffness_n_per_m: float = field(default=5.12e4, metadata=non_negative('ka [N/m]'))
    damping_n_s_per_m: float = field(default=0.0, metadata=non_negative('da [N s/m]'))
    coupling_x_n_per_m: float = field(default=1.0, metadata={'doc': 'kfx [N/m], on x of node q'})
    coupling_y_n_per_m: float = field(default=1.0, metadata={'doc': 'kfy [N/m], on y of node q'})

    def __post_init__(self):
        """Check the fields' ranges."""
        check_fields(self)


@dataclass(frozen=True)
class ObserverSettings:
    """Observer design and discretisation settings (paper section 7.2)."""

    n_modes: int = field(default=6, metadata={'min': 1, 'max': 60, 'doc': 'r [-]'})
    gain_design: str = field(default='place', metadata={'doc': "'place' or 'lq' (Riccati)"})
    q_displacement: float = field(default=1e8, metadata=positive('q1, weight of xr'))
    q_aux_displacement: float = field(default=1.0, metadata=positive('q3, weight of xa'))
    q_velocity: float = field(default=1e8, metadata=positive('q2, weight of vr'))
    q_aux_velocity: float = field(default=1.0, metadata=positive('q4, weight of va'))
    r_output: float = field(default=0.1, metadata=positive('r1, weight of each output'))
    pole_factor: float = field(default=4.0, metadata=positive(
        'pole placement: observer pole = factor Re(lambda) + j Im(lambda) [-]'))
    pole_min_damping_ratio: float = field(default=0.05, metadata={
        'min': 0.0, 'max': 1.0, 'doc': 'pole placement: least damping ratio of a requested '
        'pole (the undamped auxiliary mode would otherwise stay on the imaginary axis) [-]'})
    pole_min_decay_rate_per_s: float = field(default=5.0, metadata=non_negative(
        'pole placement: least decay rate -Re of a requested pole [1/s]'))
    lq_aux_unit: str = field(default='normalised', metadata={
        'doc': "LQ: unit of xa the weights q3, q4 apply to: 'normalised' (coupling force of "
               "one unit = first modal stiffness) or 'si' (the raw xa)"})
    sample_rate_hz: float = field(default=1000.0, metadata=positive('sample rate [Hz]'))
    hold: str = field(default='foh', metadata={'doc': "'foh' or 'zoh' sample hold"})
    static_correction: bool = field(default=True, metadata={
        'doc': 'correct the outputs for the static response of the truncated modes to the '
               "known loads (residual flexibility, module docstring); False: the paper's "
               'plain modal truncation'})
    min_observability: float = field(default=1e-8, metadata=positive(
        'least scaled PBH margin accepted [-]'))

    def __post_init__(self):
        """Check the ranges and the choices."""
        check_fields(self)
        if self.gain_design not in GAIN_DESIGNS:
            raise ObserverDesignError(f'gain_design {self.gain_design!r}: use one of '
                                      f'{GAIN_DESIGNS}')
        if self.lq_aux_unit not in ('normalised', 'si'):
            raise ObserverDesignError(f"lq_aux_unit {self.lq_aux_unit!r}: use 'normalised' or "
                                      "'si'")
        if self.hold not in HOLDS:
            raise ObserverDesignError(f'hold {self.hold!r}: use one of {HOLDS}')


@dataclass(frozen=True)
class AugmentedModel:
    """
    The reduced model augmented with the auxiliary oscillator at candidate node q.

    Attributes
    ----------
    a : Aer (n, n), n = 2 r + 2, state order [xr, xa, vr, va]
    b : Ber (n, m), the m = `n_known_inputs` known inputs [gravity switch [-], unbalance
        Fx, Fy [N], Fx, Fy [N] of each exciter]
    c : Cer (2P_y, n), probes y1..y{2P_y} of the P_y probe pairs [m] (6 on the paper rig)
    node : candidate node q (1-based)
    coupling : Kar = Tr' Ka (r,) [N/m per modal unit]
    aux : the auxiliary oscillator
    speed_rad_s : spin speed Omega [rad/s] the gyroscopic term was evaluated at

    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    node: int
    coupling: np.ndarray
    aux: AuxiliaryParams
    speed_rad_s: float

    @property
    def n_modes(self) -> int:
        """Number of retained modes r [-]."""
        return (self.a.shape[0] - 2) // 2

    @property
    def n_known_inputs(self) -> int:
        """Number of known inputs u [-] (`n_known_inputs` of the rotor)."""
        return self.b.shape[1]

    @property
    def n_states(self) -> int:
        """Number of states n = 2 r + 2 [-]."""
        return self.a.shape[0]

    @property
    def aux_index(self) -> int:
        """Index of xa in the state vector (va is at aux_index + r + 1)."""
        return self.n_modes

    @property
    def aux_velocity_index(self) -> int:
        """Index of va in the state vector."""
        return 2 * self.n_modes + 1


def coupling_vector(model: RotorModel, node: int, aux: AuxiliaryParams) -> np.ndarray:
    """Full coupling column Ka (n_dof,): kfx on x and kfy on y of node `node` (1-based)."""
    ka = np.zeros(model.n_dof)
    ka[model.dof(node, elements.X)] = aux.coupling_x_n_per_m
    ka[model.dof(node, elements.Y)] = aux.coupling_y_n_per_m
    return ka


def n_known_inputs(model: RotorModel) -> int:
    """
    Return the number of known inputs u [-]: 3 + 2 P.

    The gravity switch, the unbalance [Fx, Fy] and one [Fx, Fy] per force pair
    (`RotorModel.amb_selection`, P = max(1, number of exciters)): 5 for the paper's rig.
    """
    return 3 + model.amb_selection.shape[1]


def known_input_matrix(model: RotorModel, reduced: ReducedModel) -> np.ndarray:
    """Reduced input matrix Tr' [g, B_disk, B_amb] (r, `n_known_inputs`) of the inputs u."""
    full = np.column_stack([model.gravity_force, model.disk_selection, model.amb_selection])
    return reduced.project_force(full)


def residual_feedthrough(model: RotorModel, reduced: ReducedModel) -> np.ndarray:
    """
    Return D (2P_y, m): the probes' static response to the m known inputs from the left-out modes.

    D = Cx (K^-1 - Tr Kr^-1 Tr') [g, B_disk, B_amb] on the lateral DOFs (the mode-acceleration
    or residual-flexibility correction of a truncated modal model). The left-out modes are above
    270 Hz, so at the 27 Hz of the unbalance their response is static to within about 1 %.
    """
    lat = model.lateral_dofs
    full = np.column_stack([model.gravity_force, model.disk_selection, model.amb_selection])
    static = np.linalg.solve(model.stiffness[np.ix_(lat, lat)], full[lat])
    modal = reduced.basis[lat] @ np.linalg.solve(reduced.stiffness, reduced.basis.T @ full)
    return model.probe_selection[:, lat] @ (static - modal)


def augment(model: RotorModel, reduced: ReducedModel, node: int, aux: AuxiliaryParams,
            speed_rad_s: float = None, coupling: np.ndarray = None) -> AugmentedModel:
    """
    Build (Aer, Ber, Cer) for candidate node `node` (paper eqs 10-17, 40).

    :param speed_rad_s: spin speed [rad/s] of the gyroscopic term; the rig's speed by default.
    :param coupling: optional full Ka (n_dof,) replacing the paper's Kf at `node` (tests).
    """
    if speed_rad_s is None:
        speed_rad_s = 2.0 * np.pi * model.config.speed_hz
    r = reduced.n_modes
    ka_full = coupling_vector(model, node, aux) if coupling is None else np.asarray(coupling)
    kar = reduced.basis.T @ ka_full
    me = np.zeros((r + 1, r + 1))
    me[:r, :r] = reduced.mass
    me[r, r] = aux.mass_kg
    ke = np.zeros((r + 1, r + 1))
    ke[:r, :r] = reduced.stiffness
    ke[:r, r] = kar
    ke[r, r] = aux.stiffness_n_per_m
    de = np.zeros((r + 1, r + 1))
    de[:r, :r] = reduced.damping_at(speed_rad_s)
    de[r, r] = aux.damping_n_s_per_m
    me_inv = np.linalg.inv(me)
    n = 2 * (r + 1)
    a = np.zeros((n, n))
    a[:r + 1, r + 1:] = np.eye(r + 1)
    a[r + 1:, :r + 1] = -me_inv @ ke
    a[r + 1:, r + 1:] = -me_inv @ de
    b = np.zeros((n, n_known_inputs(model)))
    b[r + 1:r + 1 + r] = (me_inv[:r, :r] @ known_input_matrix(model, reduced))
    c = np.zeros((model.probe_selection.shape[0], n))
    c[:, :r] = reduced.project_output(model.probe_selection)
    return AugmentedModel(a=a, b=b, c=c, node=int(node), coupling=kar, aux=aux,
                          speed_rad_s=float(speed_rad_s))


def pbh_margin(a: np.ndarray, c: np.ndarray, n_modes: int = None, coupling=None,
               reference_rad_s: float = None):
    """
    Scaled Popov-Belevitch-Hautus observability margin of (A, C).

        margin = min over eigenvalues lambda of A of  sigma_min([lambda I - A; C])

    The margin of a pair depends on the units of its states, so it is computed in
    dimensionless units (decision, since the observability of the auxiliary mode must not
    depend on the arbitrary unit of xa):

    - time in units of 1 / w_ref (w_ref the first natural frequency of the reduced rotor),
      so velocities are scaled by w_ref;
    - xa (and va) in units that make the coupling force per unit xa equal to w_ref^2, i.e. the
      stiffness of the first mode: xa_scaled = xa |Kar| / w_ref^2 (kf only sets the unit of
      xa, so the margin does not depend on its size, only on the coupling's direction);
    - C divided by its 2-norm.

    0 means unobservable (to rounding, ~1e-16); the rig's designs give ~5e-2.
    For a pair that is not an augmented model (n_modes None) only the norm scaling is used.
    Returns (margin [-], per-eigenvalue margins (n,), eigenvalues (n,) of A [1/s]).
    """
    a = np.asarray(a, dtype=float)
    c = np.asarray(c, dtype=float)
    n = a.shape[0]
    lam = np.linalg.eigvals(a)
    if n_modes is None:
        w_ref = np.linalg.norm(a, 2) if reference_rad_s is None else reference_rad_s
        s = np.ones(n)
        a_s = a / w_ref
    else:
        r = n_modes
        w_ref = reference_rad_s
        kn = np.linalg.norm(coupling) if coupling is not None else 0.0
        sa = w_ref ** 2 / kn if kn > 0 else 1.0
        s = np.concatenate([np.ones(r), [sa], np.full(r, w_ref), [w_ref * sa]])
        a_s = a * s[None, :] / s[:, None] / w_ref
    c_s = c * s[None, :]
    nc = np.linalg.norm(c_s, 2)
    c_s = c_s / (nc if nc > 0 else 1.0)
    margins = np.empty(n)
    for i, mu in enumerate(lam / w_ref):
        stacked = np.vstack([mu * np.eye(n) - a_s, c_s.astype(complex)])
        margins[i] = np.linalg.svd(stacked, compute_uv=False)[-1]
    return float(margins.min()), margins, lam


def augmented_pbh_margin(aug: 'AugmentedModel', reference_rad_s: float):
    """Scaled PBH margin of an augmented model (see `pbh_margin`); returns the same tuple."""
    return pbh_margin(aug.a, aug.c, aug.n_modes, aug.coupling, reference_rad_s)


def requested_poles(a: np.ndarray, factor: float = 4.0, min_damping_ratio: float = 0.05,
                    min_decay_rate_per_s: float = 5.0):
    """
    Observer poles of eq 39: factor Re(lambda) + j Im(lambda) for each eigenvalue of A.

    Decision: the real part is at least min_damping_ratio |lambda| and min_decay_rate_per_s
    [1/s] to the left of the axis, because the paper's undamped auxiliary oscillator (da = 0)
    and the nearly undamped rotor modes have Re(lambda) ~ 0, so eq 39 alone would leave the
    observer marginally stable, and the 0.16 Hz auxiliary mode (ka = 1) would need tens of
    seconds to settle. Returns (n,) complex poles in conjugate pairs.
    """
    lam = np.linalg.eigvals(a)
    re = np.minimum(factor * lam.real, -min_damping_ratio * np.abs(lam))
    re = np.minimum(re, -min_decay_rate_per_s)
    poles = re + 1j * lam.imag
    # exact conjugate pairs for place_poles
    return np.where(np.abs(poles.imag) < 1e-12 * np.abs(poles), poles.real, poles)


@dataclass(frozen=True)
class ObserverDesign:
    """
    A designed observer for one candidate node, continuous and discrete.

    Attributes
    ----------
    model : the augmented model (Aer, Ber, Cer)
    gain : L (n, 2P_y), P_y probe pairs (n, 6) on the paper rig
    poles : (n,) continuous observer poles eig(Aer - L Cer) [1/s]
    observability_margin : scaled PBH margin of (Aer, Cer) [-]
    method : 'lq' or 'place', or 'fixed' (a given gain)
    riccati : P (n, n) of the LQ design, in the design coordinates (see lq_aux_unit)
    riccati_residual : |A P + P A' - P C' R^-1 C P + Q| relative to the size of its terms [-]
    pole_error : pole placement: largest relative distance of the achieved from the
        requested poles [-] (0 for LQ)
    requested_poles : (n,) poles asked of pole placement (None for LQ)
    sample_period_s : discretisation period [s]
    hold : 'foh' or 'zoh'
    phi : (n, n) state transition over one sample
    gamma0 : (n, m + 2P_y) input matrix of w[k] = [u (m), y (2P_y)] at the start of the step
        (m = `n_known_inputs`: 11 columns for the paper's rig)
    gamma1 : (n, m + 2P_y) input matrix of w[k+1] (zero for 'zoh')

    """

    model: AugmentedModel
    gain: np.ndarray
    poles: np.ndarray
    observability_margin: float
    method: str
    riccati: np.ndarray
    riccati_residual: float
    pole_error: float
    requested_poles: np.ndarray
    sample_period_s: float
    hold: str
    phi: np.ndarray
    gamma0: np.ndarray
    gamma1: np.ndarray

    @property
    def n_states(self) -> int:
        """Number of observer states n [-]."""
        return self.model.n_states


def lq_gain(a, c, q, r):
    """
    Linear-quadratic (Kalman-dual) gain from the filter Riccati equation (paper eq 41).

    With E = I and S = 0 the paper's equation is A P + P A' - P C' R^-1 C P + Q = 0; it is
    solved as the control CARE of (A', C'), and L = P C' R^-1 (n, p).
    Returns (L, P, residual relative to the size of its terms |AP| + |PA'| + |PC'R^-1CP| +
    |Q|).
    """
    p = scipy.linalg.solve_continuous_are(a.T, c.T, q, r)
    p = 0.5 * (p + p.T)
    r_inv = np.linalg.inv(r)
    gain = p @ c.T @ r_inv
    ap = a @ p
    pcp = p @ c.T @ r_inv @ c @ p
    res = ap + ap.T - pcp + q
    scale = 2.0 * np.linalg.norm(ap) + np.linalg.norm(pcp) + np.linalg.norm(q)
    return gain, p, float(np.linalg.norm(res) / scale)


def discretise(f: np.ndarray, g: np.ndarray, dt: float, hold: str = 'foh'):
    """
    Exact discretisation of z' = F z + G w over one step dt [s].

    'zoh' (w constant over the step): z[k+1] = Phi z[k] + Gamma0 w[k].
    'foh' (w linear over the step): z[k+1] = Phi z[k] + Gamma0 w[k] + Gamma1 w[k+1],
    from one matrix exponential of [[F, G, 0], [0, 0, I], [0, 0, 0]] dt.
    Returns (Phi (n, n), Gamma0 (n, m), Gamma1 (n, m)).
    """
    n, m = g.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = f
    big[:n, n:n + m] = g
    big[n:n + m, n + m:] = np.eye(m)
    e = scipy.linalg.expm(big * dt)
    phi = e[:n, :n]
    p1 = e[:n, n:n + m]        # int_0^dt e^{F (dt - s)} G ds
    p2 = e[:n, n + m:] / dt    # int_0^dt e^{F (dt - s)} G s / dt ds
    if hold == 'zoh':
        return phi, p1, np.zeros_like(p1)
    if hold == 'foh':
        return phi, p1 - p2, p2
    raise ObserverDesignError(f'hold {hold!r}: use one of {HOLDS}')


def output_row_space(c):
    """
    Return U_r' (r, p) when the outputs C (p, n) have rank r < p, else None.

    More probes than the reduced model has displacement coordinates (four pairs on r = 6
    modes: rank 6 of 8) make C rank deficient, and pole placement cannot use it as it is.
    Placing on y_r = U_r' y (U_r: the left singular vectors of C's nonzero singular values,
    the least-squares combination of the probes) and mapping the gain back, L = L_r U_r', gives
    the same closed loop, A - L C = A - L_r (U_r' C); the probe combinations the model cannot
    explain get no gain.
    """
    u, sv, _ = np.linalg.svd(c, full_matrices=False)
    rank = int(np.sum(sv > sv[0] * max(c.shape) * np.finfo(float).eps))
    return None if rank == c.shape[0] else np.ascontiguousarray(u[:, :rank].T)


def design_observer(model: RotorModel, reduced: ReducedModel, node: int,
                    aux: AuxiliaryParams = None, settings: ObserverSettings = None,
                    speed_rad_s: float = None, coupling: np.ndarray = None,
                    gain: np.ndarray = None) -> ObserverDesign:
    """
    Design the observer of candidate node `node` (1-based) and discretise it.

    :param gain: optional L (n, 2P_y) to use instead of designing one (the speed-scheduled bank
        keeps the gain of its anchor speed, `scheduled.py`); its method is reported as
        'fixed'; stability at this speed is still checked.
    :raises ObserverDesignError: (Aer, Cer) unobservable (scaled PBH margin below
        settings.min_observability), a gain that does not stabilise, or a pole placement
        that misses its poles by more than 1e-6 (relative).
    """
    aux = AuxiliaryParams() if aux is None else aux
    settings = ObserverSettings() if settings is None else settings
    if reduced.n_modes != settings.n_modes:
        raise ObserverDesignError(f'reduced model has {reduced.n_modes} modes, settings ask '
                                  f'for {settings.n_modes}')
    aug = augment(model, reduced, node, aux, speed_rad_s, coupling)
    w_ref = 2.0 * np.pi * float(reduced.natural_frequencies_hz[0])
    margin, _m, _lam = augmented_pbh_margin(aug, w_ref)
    if not margin >= settings.min_observability:
        raise ObserverDesignError(
            f'candidate node {node}: (Aer, Cer) is not observable (scaled PBH margin '
            f'{margin:.3g} < {settings.min_observability:.3g}); the auxiliary state does not '
            f"reach the probes (coupling Kar = Tr' Ka has norm "
            f'{np.linalg.norm(aug.coupling):.3g})')
    r = aug.n_modes
    riccati = None
    residual = 0.0
    pole_error = 0.0
    wanted = None
    method = settings.gain_design
    if gain is not None:
        gain = np.array(gain, dtype=float)
        if gain.shape != (aug.n_states, aug.c.shape[0]):
            raise ObserverDesignError(f'candidate node {node}: gain shape {gain.shape}, '
                                      f'expected {(aug.n_states, aug.c.shape[0])}')
        method = 'fixed'
    elif settings.gain_design == 'lq':
        q = np.diag(np.concatenate([np.full(r, settings.q_displacement),
                                    [settings.q_aux_displacement],
                                    np.full(r, settings.q_velocity),
                                    [settings.q_aux_velocity]]))
        rr = settings.r_output * np.eye(aug.c.shape[0])
        # z = S z_s: weights apply to z_s; S = I except for xa, va in the normalised unit
        s = np.ones(aug.n_states)
        if settings.lq_aux_unit == 'normalised':
            s[[aug.aux_index, aug.aux_velocity_index]] = w_ref ** 2 / np.linalg.norm(aug.coupling)
        try:
            gain_s, riccati, residual = lq_gain(aug.a * s[None, :] / s[:, None],
                                                aug.c * s[None, :], q, rr)
            gain = gain_s * s[:, None]
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ObserverDesignError(f'candidate node {node}: Riccati solve failed ({exc})') \
                from None
    else:
        wanted = requested_poles(aug.a, settings.pole_factor, settings.pole_min_damping_ratio,
                                 settings.pole_min_decay_rate_per_s)
        gain, pole_error = placed_gain(aug.a, aug.c, wanted, node)
    poles = np.linalg.eigvals(aug.a - gain @ aug.c)
    if wanted is not None and pole_error > 1e-6:
        raise ObserverDesignError(f'candidate node {node}: pole placement missed the '
                                  f'requested poles by {pole_error:.3g} (relative)')
    if not np.all(poles.real < 0):
        raise ObserverDesignError(f'candidate node {node}: observer not stable '
                                  f'(max Re pole {poles.real.max():.3g} 1/s)')
    dt = 1.0 / settings.sample_rate_hz
    f = aug.a - gain @ aug.c
    b_obs = aug.b
    if settings.static_correction:
        # y = Cer z + D u: the observer compares the probes with Cer z + D u, i.e. its input
        # matrix for u becomes B - L D (the y columns are unchanged)
        b_obs = aug.b - gain @ residual_feedthrough(model, reduced)
    g = np.hstack([b_obs, gain])
    phi, gamma0, gamma1 = discretise(f, g, dt, settings.hold)
    return ObserverDesign(model=aug, gain=gain, poles=poles, observability_margin=margin,
                          method=method, riccati=riccati,
                          riccati_residual=residual, pole_error=pole_error,
                          requested_poles=wanted, sample_period_s=dt, hold=settings.hold,
                          phi=phi, gamma0=gamma0, gamma1=gamma1)


def placed_gain(a: np.ndarray, c: np.ndarray, wanted: np.ndarray, node: int = 0) -> tuple:
    """
    Return (L (n, p), relative pole error [-]): eig(A - L C) placed at `wanted` (YT method).

    ``scipy.signal.place_poles`` on (A', C') (on the row space of C when C is rank deficient,
    `output_row_space`), then the largest relative distance of the achieved poles from the
    wanted ones after optimal matching. Both are pure functions of (A, C, wanted) and SciPy,
    so they are memoised on disk (`core.memo`): a hit skips the placement and the imports of
    scipy.signal and scipy.optimize (0.5-1 s of CPU at every start).

    :param a, c: (n, n) and (p, n) augmented system and output matrices.
    :param wanted: (n,) complex poles [1/s].
    :raises ObserverDesignError: the placement failed (not cached).
    """
    import scipy
    digest = memo.key('place_poles', (a, c, wanted), ('YT', 2, scipy.__version__))
    hit = memo.load('place_poles', digest, ('gain', 'pole_error'))
    if hit is not None:
        return hit['gain'], float(hit['pole_error'])
    import scipy.signal   # here: only a cache miss pays its import
    combine = output_row_space(c)
    c_place = c if combine is None else combine @ c
    try:
        with warnings.catch_warnings():
            # YT's robustness iteration is cut short on purpose (2 sweeps, ~30 ms instead
            # of ~0.7 s); the poles themselves are exact and checked by the caller
            warnings.simplefilter('ignore', UserWarning)
            res = scipy.signal.place_poles(a.T, c_place.T, wanted, method='YT', maxiter=2)
    except ValueError as exc:
        raise ObserverDesignError(f'candidate node {node}: pole placement failed ({exc})') \
            from None
    gain = res.gain_matrix.T if combine is None else res.gain_matrix.T @ combine
    pole_error = _pole_distance(np.linalg.eigvals(a - gain @ c), wanted)
    memo.store('place_poles', digest, gain=gain, pole_error=np.array(pole_error))
    return gain, pole_error


def _pole_distance(achieved: np.ndarray, wanted: np.ndarray) -> float:
    """Largest relative distance between two pole sets after optimal matching."""
    from scipy.optimize import linear_sum_assignment
    cost = np.abs(achieved[:, None] - wanted[None, :])
    rows, cols = linear_sum_assignment(cost)
    return float(np.max(cost[rows, cols] / np.maximum(np.abs(wanted[cols]), 1e-12)))


def known_inputs(model: RotorModel, record: RigRecord) -> np.ndarray:
    """
    Known input samples u (n, m) of a record, m = `n_known_inputs`.

    Columns: gravity switch (1) [-], unbalance Fx, Fy [N] rebuilt from the measured shaft
    angle and speed, the measured Fx, Fy [N] of each exciter.

    :raises ValueError: the record's force pairs are not the rotor's.
    """
    n = len(record)
    m = n_known_inputs(model)
    force = np.asarray(record.amb_force_n)
    if force.shape[1] != m - 3:
        raise ValueError(f'the record has {force.shape[1] // 2} exciter force pair(s) '
                         f'(amb_force_n {force.shape}), the rotor {(m - 3) // 2}')
    u = np.empty((n, m))
    u[:, 0] = 1.0
    u[:, 1:3] = model.unbalance_force(record.shaft_angle_rad, record.shaft_speed_rad_s)
    u[:, 3:] = force
    return u


def known_input_phasors(model: RotorModel, speed_rad_s: float) -> np.ndarray:
    """
    Return the 1X phasors U (m,) complex of the known inputs at a constant speed [N].

    u ~ Re(U e^{i phi}) (`indicators.harmonic_fit`'s convention): the unbalance [Fx, Fy]
    (`known_inputs`' columns 1, 2; U = u(phi = 0) - i u(phi = pi / 2) of a pure 1X). The
    gravity switch is constant and the exciters' diagnostic tone is not a shaft order, so
    their 1X is 0; a force locked to the shaft angle at an exciter (a synchronous AMB
    controller) would need its measured 1X here.
    """
    out = np.zeros(n_known_inputs(model), dtype=complex)
    f0, f90 = model.unbalance_force(np.array([0.0, 0.5 * np.pi]), float(speed_rad_s))
    out[1:3] = f0 - 1j * f90
    return out


def observer_inputs(model: RotorModel, record: RigRecord) -> np.ndarray:
    """Observer input samples w (n, m + 2P_y) = [u (m), y (2P_y)] of a record (11: the paper)."""
    return np.hstack([known_inputs(model, record), np.asarray(record.probes_m, dtype=float)])


def static_initial_state(design: ObserverDesign, u0: np.ndarray) -> np.ndarray:
    """
    Return the initial state (n,) at rest under the constant part of u0 (m,), xa = 0.

    Starting at the gravity sag shortens the start-up transient of the observer.
    """
    aug = design.model
    r = aug.n_modes
    z = np.zeros(aug.n_states)
    # a rest state of the base equations with xa = 0: 0 = A[vr rows, xr] xr + B[vr rows] u
    a21 = aug.a[r + 1:2 * r + 1, :r]
    bu = aug.b[r + 1:2 * r + 1] @ np.asarray(u0, dtype=float)
    z[:r] = np.linalg.solve(a21, -bu)
    return z


@dataclass
class ObserverOutput:
    """
    Observer estimates over a block of n samples.

    Attributes
    ----------
    t_s : (n,) sample times [s]
    states : (n, n_states) z_hat, state order [xr, xa, vr, va]
    aux_displacement : (n,) x_hat_a [m]
    aux_velocity : (n,) v_hat_a [m/s]

    """

    t_s: np.ndarray
    states: np.ndarray
    aux_displacement: np.ndarray
    aux_velocity: np.ndarray


class StreamingObserver:
    """
    One discrete observer that consumes `RigRecord` blocks and carries its state.

    Block boundaries do not change the numbers: feeding a record in any block sizes gives
    the same estimates as one call over the whole record (the first-order hold needs the
    previous sample, which is carried over).
    """

    def __init__(self, model: RotorModel, design: ObserverDesign, initial_state=None):
        """
        Start an observer.

        :param initial_state: (n,) z_hat at the first sample; None starts at the gravity sag
            (`static_initial_state`).
        """
        self.rotor = model
        self.design = design
        self._initial = None if initial_state is None else np.asarray(initial_state, float)
        self.reset()

    def reset(self):
        """Forget the state; the next block starts a new run."""
        self._z = None
        self._w_last = None

    @property
    def state(self):
        """Current z_hat (n,) at the last sample processed (None before the first)."""
        return None if self._z is None else self._z.copy()

    def update(self, record: RigRecord) -> ObserverOutput:
        """Process one block; returns the estimates at each of its samples."""
        w = observer_inputs(self.rotor, record)
        d = self.design
        n = w.shape[0]
        out = np.empty((n, d.n_states))
        z = self._z
        w_prev = self._w_last
        for k in range(n):
            if z is None:
                z = (static_initial_state(d, w[k, :d.model.n_known_inputs])
                     if self._initial is None
                     else self._initial.copy())
            else:
                z = d.phi @ z + d.gamma0 @ w_prev + d.gamma1 @ w[k]
            out[k] = z
            w_prev = w[k]
        self._z = z
        self._w_last = w_prev
        i, j = d.model.aux_index, d.model.aux_velocity_index
        return ObserverOutput(t_s=np.asarray(record.t_s, float).copy(), states=out,
                              aux_displacement=out[:, i].copy(), aux_velocity=out[:, j].copy())
