# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Linear analyses of the rotor: modes at a speed, Campbell diagram, critical speeds, FRFs.

All analyses work on the lateral DOFs only (`model.lateral_dofs`: x, y, alpha, beta of every
node). The axial and torsional DOFs are decoupled from bending in the Nelson element with
isotropic bearings, carry no gyroscopic coupling and are invisible to the lateral probes, so
leaving them out changes no lateral result and cuts the state from 384 to 256.

Eigenvalues are those of the damped state-space model

    z' = A z,   A = [[0, I], [-M^-1 K, -M^-1 (Dd + Omega G)]],   z = [q; q'],

s = -zeta w_n + i w_d. The natural frequency reported is the damped one, w_d / (2 pi) [Hz],
the quantity a Campbell diagram plots; the damping ratio is zeta = -Re(s) / |s|.

Whirl direction (decision): a mode is *forward* when, at the node of largest lateral motion,
its orbit turns in the sense of the spin (+z, from x towards y). With q(t) = Re(q e^{i w t}),
w > 0, the orbit sense is -Im(conj(q_x) q_y); `ModalResult.orbit_sense` gives it normalised
to [-1, 1] (+1 a circular forward orbit, -1 a circular backward one). In this DOF convention
(alpha = -dy/dz, beta = +dx/dz) the forward branches are the ones the gyroscopic moments
stiffen, i.e. that rise with speed; `test/test_analysis.py` checks this on an overhung disk.

Solver (decision): the lowest modes come from shift-invert Arnoldi (ARPACK) about s = 0 with
the explicit inverse A^-1 = [[-K^-1 D, -K^-1 M], [I, 0]] (one Cholesky factor of K per call;
LU when cross-coupled supports make K non-symmetric), which is about four times faster than
a dense eigen-decomposition of the 256-state matrix and agrees with it to ~1e-9 relative. A
singular K (a free rotor) or a request for most of the spectrum falls back to the dense
decomposition.
"""

from dataclasses import dataclass
import typing

import numpy as np
import scipy.linalg


TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class ModalResult:
    """
    Damped modes of the rotor at one spin speed, sorted by natural frequency.

    Attributes
    ----------
    speed_rad_s : spin speed Omega [rad/s]
    eigenvalues : (n_modes,) complex s [rad/s], Im(s) > 0
    natural_frequencies_hz : (n_modes,) damped natural frequencies Im(s) / (2 pi) [Hz]
    damping_ratios : (n_modes,) zeta = -Re(s) / |s| [-]
    mode_shapes : (n_dof, n_modes) complex displacement shapes on the full DOF vector (zero
        on the axial and torsional DOFs), scaled so that the largest lateral translation is 1
    orbit_sense : (n_modes,) normalised orbit sense at the node of largest motion [-],
        +1 circular forward, -1 circular backward
    forward : (n_modes,) bool, True for forward whirl (orbit_sense > 0)

    """

    speed_rad_s: float
    eigenvalues: np.ndarray
    natural_frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    mode_shapes: np.ndarray
    orbit_sense: np.ndarray
    forward: np.ndarray

    @property
    def whirl(self) -> tuple[str, ...]:
        """Whirl direction of each mode, 'forward' or 'backward'."""
        return tuple('forward' if f else 'backward' for f in self.forward)

    def frequencies_hz(self, whirl: str) -> np.ndarray:
        """Natural frequencies [Hz] of the 'forward' or 'backward' modes, ascending."""
        return self.natural_frequencies_hz[self._mask(whirl)]

    def _mask(self, whirl: str) -> np.ndarray:
        if whirl == 'forward':
            return self.forward
        if whirl == 'backward':
            return ~self.forward
        raise ValueError(f"whirl must be 'forward' or 'backward', got {whirl!r}")


class _Lateral(typing.NamedTuple):
    """Lateral-DOF blocks of a model: indices (n,), M, K, Dd, G each (n, n)."""

    dofs: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    gyroscopic: np.ndarray


def _at_speed(model, speed_rad_s: float):
    """Return the matrices at the speed (speed-dependent supports; `RotorModel.at_speed`)."""
    at_speed = getattr(model, 'at_speed', None)
    return model if at_speed is None else at_speed(float(speed_rad_s))


def _lateral(model) -> _Lateral:
    """Extract the lateral blocks of a `RotorModel` or `RotorMatrices`."""
    d = np.asarray(model.lateral_dofs)
    ix = np.ix_(d, d)
    return _Lateral(d, model.mass[ix], model.stiffness[ix], model.damping[ix],
                    model.gyroscopic[ix])


def _state_eigen(lat: _Lateral, speed_rad_s: float, n_modes: int, method: str):
    """Eigenvalues (k,) and displacement eigenvectors (n, k) of the lateral state model."""
    n = lat.mass.shape[0]
    d = lat.damping + speed_rad_s * lat.gyroscopic
    n_eig = 2 * n_modes + 4  # conjugate pairs, plus a margin for overdamped roots
    use_arpack = method == 'arpack' or (method == 'auto' and n_eig < (2 * n) // 3)
    if method not in ('auto', 'arpack', 'dense'):
        raise ValueError(f"method must be 'auto', 'arpack' or 'dense', got {method!r}")
    if use_arpack:
        k = lat.stiffness
        try:
            if np.array_equal(k, k.T):
                factor, solve = scipy.linalg.cho_factor(k), scipy.linalg.cho_solve
            else:   # cross-coupled supports: K is not symmetric
                factor, solve = scipy.linalg.lu_factor(k), scipy.linalg.lu_solve
                if np.any(np.abs(np.diag(factor[0])) <= 1e-14 * np.abs(k).max()):
                    raise np.linalg.LinAlgError('singular K')
        except (np.linalg.LinAlgError, scipy.linalg.LinAlgWarning):
            factor = None  # singular K: a free rotor has rigid-body modes at s = 0
        if factor is not None:
            a_inv = np.zeros((2 * n, 2 * n))
            a_inv[:n, :n] = -solve(factor, d)
            a_inv[:n, n:] = -solve(factor, lat.mass)
            a_inv[n:, :n] = np.eye(n)
            # here: 0.2-0.4 s of import the monitor does not need
            from scipy.sparse import linalg as sparse_linalg
            try:
                mu, vec = sparse_linalg.eigs(a_inv, k=min(n_eig, 2 * n - 2), which='LM',
                                             v0=np.ones(2 * n))
                return 1.0 / mu, vec[:n]
            except sparse_linalg.ArpackNoConvergence:
                pass  # fall through to the dense solver
    m_inv_k = np.linalg.solve(lat.mass, lat.stiffness)
    m_inv_d = np.linalg.solve(lat.mass, d)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-m_inv_k, -m_inv_d]])
    s, vec = scipy.linalg.eig(a)
    return s, vec[:n]


def _orbit_sense(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised orbit sense (k,) and node index (k,) of largest motion of shapes q (n, k)."""
    qx = q[0::4]  # lateral order per node: x, y, alpha, beta
    qy = q[1::4]
    amp = np.abs(qx) ** 2 + np.abs(qy) ** 2
    node = np.argmax(amp, axis=0)
    cols = np.arange(q.shape[1])
    a, b = qx[node, cols], qy[node, cols]
    sense = -2.0 * np.imag(np.conj(a) * b) / np.maximum(amp[node, cols], 1e-300)
    return sense, node


def _split_repeated_pairs(s: np.ndarray, q: np.ndarray, rtol: float = 1e-7) -> np.ndarray:
    """
    Rotate each repeated eigenvalue pair's shapes into its forward and backward whirls.

    At standstill (or for any exactly repeated pair) the eigen-solver returns an arbitrary
    basis of the pair's plane, e.g. pure x and pure y motion, whose orbit sense means nothing.
    Within the pair, the combinations that extremise the forward share of the translation,
    sum |q_x + i q_y|^2 / (2 sum |q_x|^2 + |q_y|^2), are the circular forward and backward
    whirls (a 2 x 2 Hermitian eigenproblem); they replace the pair, forward first.
    """
    q = q.copy()
    i = 0
    while i < len(s) - 1:
        if abs(s[i]) > 1e-6 and abs(s[i + 1] - s[i]) <= rtol * abs(s[i]):
            v = q[:, i:i + 2]
            tx, ty = v[0::4], v[1::4]
            fwd = 0.5 * (tx + 1j * ty)  # forward circular component per node
            p = fwd.conj().T @ fwd
            t = tx.conj().T @ tx + ty.conj().T @ ty
            _w, c = scipy.linalg.eigh(p, t)
            q[:, i:i + 2] = v @ c[:, ::-1]  # most forward first
            i += 2
        else:
            i += 1
    return q


def modal_analysis(model, speed_rad_s: float, n_modes: int = 8,
                   method: str = 'auto') -> ModalResult:
    """
    Damped modes of the lateral state-space model at spin speed Omega [rad/s].

    Overdamped (real) eigenvalues are dropped; rigid-body modes (s = 0) of a free rotor come
    back with frequency 0 and are kept.

    Parameters
    ----------
    model : RotorModel or RotorMatrices
        Anything with mass, stiffness, damping, gyroscopic and lateral_dofs.
    speed_rad_s : float
        Spin speed Omega [rad/s].
    n_modes : int
        Number of lowest oscillatory modes returned (each of a forward/backward pair counts
        as one).
    method : str
        'auto' (shift-invert ARPACK when possible), 'arpack' or 'dense'.

    """
    if n_modes < 1:
        raise ValueError(f'n_modes must be >= 1, got {n_modes}')
    lat = _lateral(_at_speed(model, speed_rad_s))
    s, q = _state_eigen(lat, float(speed_rad_s), n_modes, method)
    scale = np.maximum(np.abs(s), 1.0)
    keep = s.imag >= -1e-9 * scale  # one of each conjugate pair (and zero modes)
    keep &= ~((np.abs(s.imag) <= 1e-9 * scale) & (np.abs(s) > 1e-6))  # overdamped
    s, q = s[keep], q[:, keep]
    order = np.argsort(s.imag, kind='stable')[:n_modes]
    s, q = s[order], q[:, order]
    q = _split_repeated_pairs(s, q)
    sense, _node = _orbit_sense(q)
    # scale by the largest lateral translation (x or y), its phase made real
    trans = np.concatenate([q[0::4], q[1::4]])
    peak = trans[np.argmax(np.abs(trans), axis=0), np.arange(q.shape[1])]
    q = q / np.where(np.abs(peak) > 0, peak, 1.0)
    shapes = np.zeros((model.mass.shape[0], q.shape[1]), dtype=complex)
    shapes[lat.dofs] = q
    with np.errstate(invalid='ignore', divide='ignore'):
        zeta = np.where(np.abs(s) > 0, -s.real / np.abs(s), 0.0)
    return ModalResult(
        speed_rad_s=float(speed_rad_s),
        eigenvalues=s,
        natural_frequencies_hz=s.imag / TWO_PI,
        damping_ratios=zeta,
        mode_shapes=shapes,
        orbit_sense=sense,
        forward=sense > 0.0,
    )


@dataclass(frozen=True)
class CampbellResult:
    """
    Natural frequencies over a speed range, with whirl direction.

    Attributes
    ----------
    speeds_hz : (n_speeds,) spin speeds [Hz]
    frequencies_hz : (n_speeds, n_modes) damped natural frequencies [Hz], ascending per row
    forward : (n_speeds, n_modes) bool, True where the mode whirls forward
    damping_ratios : (n_speeds, n_modes) [-]

    """

    speeds_hz: np.ndarray
    frequencies_hz: np.ndarray
    forward: np.ndarray
    damping_ratios: np.ndarray

    def branches(self, whirl: str, n_branches: int | None = None) -> np.ndarray:
        """
        Return the (n_speeds, n_branches) whirl branches [Hz] of 'forward' or 'backward'.

        Column j is the (j+1)-th lowest mode of that whirl at each speed (NaN where fewer
        were found).
        """
        mask = self.forward if whirl == 'forward' else ~self.forward
        if whirl not in ('forward', 'backward'):
            raise ValueError(f"whirl must be 'forward' or 'backward', got {whirl!r}")
        counts = mask.sum(axis=1)
        n = int(counts.min() if n_branches is None else n_branches)
        out = np.full((len(self.speeds_hz), n), np.nan)
        for i in range(len(self.speeds_hz)):
            f = self.frequencies_hz[i, mask[i]][:n]
            out[i, :len(f)] = f
        return out


def campbell(model, speeds_hz, n_modes: int = 8, method: str = 'auto') -> CampbellResult:
    """Campbell diagram: `modal_analysis` at each speed of `speeds_hz` (n_speeds,) [Hz]."""
    speeds_hz = np.asarray(speeds_hz, dtype=float)
    freqs = np.full((len(speeds_hz), n_modes), np.nan)
    fwd = np.zeros((len(speeds_hz), n_modes), dtype=bool)
    zeta = np.full((len(speeds_hz), n_modes), np.nan)
    for i, f_spin in enumerate(speeds_hz):
        res = modal_analysis(model, TWO_PI * f_spin, n_modes, method)
        k = len(res.natural_frequencies_hz)
        freqs[i, :k] = res.natural_frequencies_hz
        fwd[i, :k] = res.forward
        zeta[i, :k] = res.damping_ratios
    return CampbellResult(speeds_hz=speeds_hz, frequencies_hz=freqs, forward=fwd,
                          damping_ratios=zeta)


class CriticalSpeeds(typing.NamedTuple):
    """Critical speeds [Hz]: crossings of the whirl branches with the harmonic line."""

    forward_hz: np.ndarray
    backward_hz: np.ndarray


def _branch_frequency_hz(model, speed_hz: float, whirl: str, index: int) -> float:
    """Natural frequency [Hz] of the `index`-th (0-based) branch of a whirl at a speed."""
    n_modes = 2 * index + 6  # enough for the index-th branch even if others cross below it
    f = modal_analysis(model, TWO_PI * speed_hz, n_modes).frequencies_hz(whirl)
    return float(f[index]) if index < len(f) else np.nan


def critical_speeds(model, n_forward: int = 2, n_backward: int = 2, harmonic: float = 1.0,
                    max_speed_hz: float | None = None, xtol_hz: float = 1e-6) -> CriticalSpeeds:
    """
    Critical speeds [Hz]: speeds Omega where a whirl branch f_j(Omega) meets harmonic * Omega.

    Each branch's crossing is bracketed (from Omega = 0, or the lowest speed the bearing and
    seal tables cover, upwards, doubling the upper end from the branch's frequency there,
    never above the tables) and solved with Brent's method on
    g(Omega) = f_j(Omega) - harmonic * Omega to `xtol_hz`; no grid reading. Returns the first
    `n_forward` forward and `n_backward` backward critical speeds (fewer if a branch never
    crosses below `max_speed_hz`, default 8 times the branch's frequency at standstill).
    """
    from scipy import optimize   # here, not at start-up (critical speeds only)
    if harmonic <= 0:
        raise ValueError(f'harmonic must be positive, got {harmonic}')
    # speed-dependent bearings and seals are known only over their tables: search there
    config = getattr(model, 'config', None)
    low_hz, high_hz = (0.0, np.inf) if config is None else config.speed_range_hz
    result = {}
    for whirl, count in (('forward', n_forward), ('backward', n_backward)):
        found = []
        for j in range(count):
            def g(speed_hz, j=j, whirl=whirl):
                return _branch_frequency_hz(model, speed_hz, whirl, j) - harmonic * speed_hz
            f0 = _branch_frequency_hz(model, low_hz, whirl, j)
            if not np.isfinite(f0) or f0 <= 0:
                break
            cap = 8.0 * f0 / harmonic if max_speed_hz is None else max_speed_hz
            cap = min(cap, high_hz)
            if low_hz > 0.0 and g(low_hz) <= 0:
                break  # the branch crosses below the tables' lowest speed: not known here
            lo, hi = low_hz, max(low_hz, min(f0 / harmonic, cap))
            g_hi = g(hi)
            while g_hi > 0 and hi < cap:
                lo, hi = hi, min(2.0 * hi, cap)
                g_hi = g(hi)
            if not g_hi <= 0:
                break
            found.append(optimize.brentq(g, lo, hi, xtol=xtol_hz))
        result[whirl] = np.array(found)
    return CriticalSpeeds(forward_hz=result['forward'], backward_hz=result['backward'])


def _is_reduced(system) -> bool:
    """Tell whether `system` is a `ReducedModel` (it carries a modal basis)."""
    return hasattr(system, 'basis')


def _harmonic_solve(m, k, d_of_speed, speed_rad_s, freqs_hz, b, c, chunk=64):
    """C (K - w^2 M + i w D) ^-1 B for each w = 2 pi f; returns (n_freq, p, m_in) complex."""
    w = TWO_PI * np.asarray(freqs_hz, dtype=float)
    d = d_of_speed(speed_rad_s)
    out = np.empty((len(w), c.shape[0], b.shape[1]), dtype=complex)
    for start in range(0, len(w), chunk):
        ws = w[start:start + chunk, None, None]
        dyn = k[None] - ws ** 2 * m[None] + 1j * ws * d[None]
        x = np.linalg.solve(dyn, np.broadcast_to(b, (len(ws),) + b.shape).astype(complex))
        out[start:start + chunk] = c[None] @ x
    return out


def frequency_response(system, freqs_hz, input_matrix: np.ndarray, output_matrix: np.ndarray,
                       speed_rad_s: float = 0.0) -> np.ndarray:
    """
    Receptance H(f) = C (K - w^2 M + i w (Dd + Omega G))^-1 B [m/N], (n_freq, p, m_in) complex.

    A full model is solved on its lateral DOFs when B and C touch no other DOF (they are
    decoupled); a reduced model uses Tr' B and C Tr. The convention is q = Re(X e^{i w t})
    for a force Re(F e^{i w t}).

    Parameters
    ----------
    system : RotorModel, RotorMatrices or ReducedModel
        The full model or its reduction.
    freqs_hz : array_like
        (n_freq,) excitation frequencies f [Hz] (w = 2 pi f).
    input_matrix : numpy.ndarray
        B (n_dof, m_in) on the FULL DOF vector (e.g. `model.amb_selection`).
    output_matrix : numpy.ndarray
        C (p, n_dof) on the FULL DOF vector (e.g. `model.probe_selection`).
    speed_rad_s : float
        Spin speed Omega [rad/s] (gyroscopic term).

    """
    b = np.asarray(input_matrix, dtype=float)
    c = np.asarray(output_matrix, dtype=float)
    if _is_reduced(system):
        return _harmonic_solve(system.mass, system.stiffness, system.damping_at, speed_rad_s,
                               freqs_hz, system.project_force(b), system.project_output(c))
    system = _at_speed(system, speed_rad_s)
    n_dof = system.mass.shape[0]
    if b.shape[0] != n_dof or c.shape[1] != n_dof:
        raise ValueError(f'input (n_dof, m) and output (p, n_dof) need n_dof = {n_dof}, got '
                         f'{b.shape} and {c.shape}')
    dofs = np.asarray(system.lateral_dofs)
    other = np.setdiff1d(np.arange(n_dof), dofs)
    if np.any(b[other]) or np.any(c[:, other]):
        dofs = np.arange(n_dof)  # axial/torsional input or output: solve on everything
    ix = np.ix_(dofs, dofs)

    def damping_at(speed):
        return system.damping[ix] + speed * system.gyroscopic[ix]
    return _harmonic_solve(system.mass[ix], system.stiffness[ix], damping_at, speed_rad_s,
                           freqs_hz, b[dofs], c[:, dofs])


def unbalance_response(system, model, speeds_hz, output_matrix: np.ndarray) -> np.ndarray:
    """
    Return the synchronous unbalance response amplitudes [m], (n_speeds, p) complex.

    The disk's mass-centre offset e at phase phi gives F = m e Omega^2 [1, -i] e^{i phi} on
    (x, y) of the disk node (x = cos, y = sin of Omega t + phi); the response is solved at
    w = Omega with the gyroscopic term at Omega. `system` is the full `model` or its
    `ReducedModel`; `model` supplies the disk and unbalance. Output y = Re(Y e^{i Omega t}).
    """
    speeds_hz = np.asarray(speeds_hz, dtype=float)
    me = model.unbalance_mass_eccentricity_kg_m
    phase = np.exp(1j * model.unbalance_phase_rad)
    sel = model.disk_selection  # (n_dof, 2) = [Fx, Fy]
    out = np.empty((len(speeds_hz), output_matrix.shape[0]), dtype=complex)
    for i, f in enumerate(speeds_hz):
        w = TWO_PI * f
        h = frequency_response(system, [f], sel, output_matrix, speed_rad_s=w)[0]
        out[i] = h @ (me * w ** 2 * phase * np.array([1.0, -1.0j]))
    return out


@dataclass(frozen=True)
class Fig6Comparison:
    """
    Full versus reduced receptance from the AMB force to the probes (paper Fig 6).

    Attributes
    ----------
    freqs_hz : (n_freq,) [Hz]
    speed_rad_s : spin speed of the comparison [rad/s]
    full, reduced : (n_freq, 2P, 2) complex receptances [m/N], probes y1..y{2P} by AMB (Fx, Fy)
    n_modes : r of the reduced model

    """

    freqs_hz: np.ndarray
    speed_rad_s: float
    full: np.ndarray
    reduced: np.ndarray
    n_modes: int


def fig6_comparison(model, reduced=None, freqs_hz=None, speed_rad_s: float | None = None,
                    n_modes: int = 6) -> Fig6Comparison:
    """
    Receptances of the full and reduced models from the AMB force to the 2P probes.

    Defaults: `reduced = reduce_model(model, n_modes)`, 0.5..400 Hz in 800 steps, the
    configured running speed.
    """
    from rotor_crack_monitor.core.model.reduction import reduce_model

    if reduced is None:
        reduced = reduce_model(model, n_modes)
    if freqs_hz is None:
        freqs_hz = np.linspace(0.5, 400.0, 800)
    if speed_rad_s is None:
        speed_rad_s = TWO_PI * model.config.speed_hz
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    b, c = model.amb_selection, model.probe_selection
    return Fig6Comparison(
        freqs_hz=freqs_hz,
        speed_rad_s=float(speed_rad_s),
        full=frequency_response(model, freqs_hz, b, c, speed_rad_s),
        reduced=frequency_response(reduced, freqs_hz, b, c, speed_rad_s),
        n_modes=reduced.n_modes,
    )
