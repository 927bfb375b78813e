# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The observer bank: one augmented observer per candidate node, run together (paper section 6).

All candidates share the reduced model and the inputs; they differ only in the coupling Ka
(Kf at node q). The bank stacks their discrete matrices, (c, n, n) and (c, n, m + 2P_y) (m known
inputs, `observer.n_known_inputs`: 11 columns for the paper's rig), so that

    z_q[k+1] = Phi_q z_q[k] + Gamma0_q w[k] + Gamma1_q w[k+1]       q = 1..c

costs one GEMM per block for the input terms (all samples, all candidates) and one small
batched product per sample, in a numba kernel; the numpy loop is kept as its reference.

By default (`backend='auto'`) the recursion runs in each observer's modal coordinates
(`ModalForm`): Phi_q = V_q diag(lambda) V_q^-1, so a sample costs one complex multiply per
eigenvalue pair instead of an n x n product, and the input matrices absorb V_q^-1. Decision:
the modal form is used only while every cond(V_q) <= `MODAL_MAX_CONDITION`; its error then stays
far below the 1e-9 agreement with the per-observer loop that the bank promises (measured
4e-13 relative on the paper rig's 31 observers, cond(V_q) up to 5e6; test_bank checks it),
else the dense kernel runs. All backends give the same numbers to rounding, and blocks carry the
state, so any block split gives the one-shot result to rounding.

`MonitorConfig` gathers the parameter sets of the monitor (observer, auxiliary oscillator,
indicators, detector, localiser) and loads them strictly from `config/monitor.yaml`.
"""

from dataclasses import dataclass

import numba  # pinned: the compiled recursion reaches > 200x real time
import numpy as np

from rotor_crack_monitor.core.model import crackable
from rotor_crack_monitor.core.model.assembly import RotorModel
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.model.reduction import ReducedModel
from rotor_crack_monitor.core.monitor.observer import AuxiliaryParams
from rotor_crack_monitor.core.monitor.observer import design_observer
from rotor_crack_monitor.core.monitor.observer import observer_inputs
from rotor_crack_monitor.core.monitor.observer import ObserverSettings
from rotor_crack_monitor.core.monitor.observer import static_initial_state
from rotor_crack_monitor.core.records import check_harmonics_sampled
from rotor_crack_monitor.core.records import RigRecord


@dataclass
class BankOutput:
    """
    Estimates of the auxiliary states of every candidate over a block of n samples.

    Attributes
    ----------
    t_s : (n,) sample times [s]
    aux_displacement : (n, c) x_hat_a [m] of each candidate
    aux_velocity : (n, c) v_hat_a [m/s]
    shaft_angle_rad : (n,) measured shaft angle [rad] (for harmonic indicators)
    shaft_speed_rad_s : (n,) measured shaft speed [rad/s]

    """

    t_s: np.ndarray
    aux_displacement: np.ndarray
    aux_velocity: np.ndarray
    shaft_angle_rad: np.ndarray
    shaft_speed_rad_s: np.ndarray

    def __len__(self) -> int:
        """Return the number of samples n."""
        return int(self.t_s.shape[0])

    @staticmethod
    def concatenate(outputs) -> 'BankOutput':
        """Join consecutive outputs into one."""
        outputs = list(outputs)
        return BankOutput(*(np.concatenate([getattr(o, k) for o in outputs])
                            for k in ('t_s', 'aux_displacement', 'aux_velocity',
                                      'shaft_angle_rad', 'shaft_speed_rad_s')))


def _recursion_numpy(phi, drive, z):
    """z[k] = Phi z[k-1] + drive[k]; phi (c, n, n), drive (m, c, n), z (c, n) -> (m, c, n)."""
    out = np.empty_like(drive)
    zc = z[:, :, None].copy()
    buf = np.empty_like(zc)
    for k in range(drive.shape[0]):
        np.matmul(phi, zc, out=buf)
        buf[:, :, 0] += drive[k]
        out[k] = buf[:, :, 0]
        zc, buf = buf, zc
    return out


@numba.njit(cache=True, fastmath=True)
def _recursion_numba(phi, drive, z0):  # pragma: no cover - compiled
    """
    z[k] = Phi z[k-1] + drive[k], compiled; same arguments as `_recursion_numpy`.

    Candidate by candidate (the outer loop), so that one Phi (n, n) and its state stay in
    registers and L1 for the whole block; fastmath lets the n-term sums vectorise (only their
    summation order differs from the numpy loop, ~1e-15 relative). Measured 2.4x faster than
    the sample-outer loop for 31 x 14 states.
    """
    m, c, n = drive.shape
    out = np.empty_like(drive)
    zk = np.empty(n)
    zn = np.empty(n)
    for o in range(c):
        p = phi[o]
        for i in range(n):
            zk[i] = z0[o, i]
        for k in range(m):
            for i in range(n):
                s = drive[k, o, i]
                for j in range(n):
                    s += p[i, j] * zk[j]
                zn[i] = s
            for i in range(n):
                zk[i] = zn[i]
                out[k, o, i] = zn[i]
    return out


#: Largest eigenvector condition number of an observer for which the bank runs it in modal
#: coordinates (the error grows ~ cond eps; at 1e8 that is still ~1e-8 of the states).
MODAL_MAX_CONDITION = 1e8


@numba.njit(cache=True, fastmath=True)
def _recursion_modal(lam, drive, zeta, ca, cv, xa, va):  # pragma: no cover - compiled
    """
    zeta[k] = lambda zeta[k-1] + drive[k] per eigenvalue; x_a, v_a = Re(c' zeta) per candidate.

    lam, ca, cv (2, s c) [real, imaginary] of the eigenvalues and of the output rows, s-major
    (modal state j of candidate q at j c + q); drive (m, 2, s c); zeta (2, s c), advanced in
    place; xa, va (m, c) written. The recursion runs over all s c states in one loop, long
    enough for SIMD (a loop over the c candidates alone is too short for LLVM to vectorise:
    measured 2x slower for 31 candidates); the sums over s follow.
    """
    m = drive.shape[0]
    n_states = lam.shape[1]
    c = xa.shape[1]
    n_s = n_states // c
    lr, li, zr, zi = lam[0], lam[1], zeta[0], zeta[1]
    car, cai, cvr, cvi = ca[0], ca[1], cv[0], cv[1]
    pa = np.empty(n_states)
    pv = np.empty(n_states)
    for k in range(m):
        dr = drive[k, 0]
        di = drive[k, 1]
        for j in range(n_states):
            r = lr[j] * zr[j] - li[j] * zi[j] + dr[j]
            i = lr[j] * zi[j] + li[j] * zr[j] + di[j]
            zr[j] = r
            zi[j] = i
            pa[j] = car[j] * r - cai[j] * i
            pv[j] = cvr[j] * r - cvi[j] * i
        for q in range(c):
            sa = 0.0
            sv = 0.0
            for j in range(n_s):
                sa += pa[j * c + q]
                sv += pv[j * c + q]
            xa[k, q] = sa
            va[k, q] = sv


class ModalForm:
    """
    The bank's observers in modal coordinates, candidates last.

    Of each conjugate pair of eigenvalues of Phi_q only the one with Im > 0 is kept (its real
    part, doubled, gives the pair's contribution); real eigenvalues count once. With
    zeta = V^-1 z and the modal input matrices H0 = V^-1 Gamma0, H1 = V^-1 Gamma1, the bank
    carries zeta~[k] = zeta[k] - H1 w[k], which needs one input product per sample instead of
    two:

        zeta~[k] = lambda zeta~[k-1] + (lambda H1 + H0) w[k-1],
        x_a[k] = Re(c_a' zeta~[k]) + Re(c_a' H1) w[k]       (the same for v_a).

    `zeta` arrays (2, s, c) hold the real and imaginary parts of the s modal states of the c
    candidates (padded with zeros where a candidate has fewer).
    """

    def __init__(self, designs, aux_index: int, aux_velocity_index: int,
                 first_order_hold: bool = True):
        """
        Diagonalise every design; `condition` (c,) is cond(V_q) [-].

        :param first_order_hold: False: the inputs are held (zero-order), Gamma1 is not used.
        """
        c, n = len(designs), designs[0].phi.shape[0]
        parts = []
        for d in designs:
            lam, vec = np.linalg.eig(d.phi)
            keep = lam.imag >= 0.0   # numpy returns exact conjugate pairs of a real matrix
            weight = np.where(lam[keep].imag > 0.0, 2.0, 1.0)
            parts.append((lam[keep], vec[:, keep] * weight, np.linalg.inv(vec)[keep],
                          np.linalg.cond(vec)))
        n_s = max(p[0].size for p in parts)
        n_w = designs[0].gamma0.shape[1]
        self.condition = np.array([p[3] for p in parts])
        lam_c = np.zeros((c, n_s), dtype=complex)
        self.to_dense = np.zeros((c, n, n_s), dtype=complex)    # z = Re(to_dense zeta)
        self.from_dense = np.zeros((c, n_s, n), dtype=complex)  # zeta = from_dense z
        h0 = np.zeros((c, n_s, n_w), dtype=complex)
        self.h1 = np.zeros_like(h0)
        for q, ((lam, vec_w, inv, _), d) in enumerate(zip(parts, designs)):
            k = lam.size
            lam_c[q, :k] = lam
            self.to_dense[q, :, :k] = vec_w
            self.from_dense[q, :k] = inv
            h0[q, :k] = inv @ d.gamma0
            if first_order_hold:
                self.h1[q, :k] = inv @ d.gamma1
        self.lam = self._split(lam_c.T)
        out_rows = self.to_dense[:, [aux_index, aux_velocity_index], :]   # (c, 2, s)
        self.ca = self._split(out_rows[:, 0].T)
        self.cv = self._split(out_rows[:, 1].T)
        # one GEMM per block: (k, n_w) @ (n_w, 2 s c) -> drive (k, 2, s, c)
        drive = lam_c[:, :, None] * self.h1 + h0                           # (c, s, n_w)
        self.drive_matrix = np.ascontiguousarray(self._split(drive.transpose(2, 1, 0))
                                                 .transpose(1, 0, 2, 3).reshape(n_w, -1))
        # direct terms Re(c' H1) (n_w, 2 c): x_a in the first c columns, v_a in the last c
        direct = np.einsum('qrs,qsw->wrq', out_rows, self.h1).real
        self.direct = np.ascontiguousarray(direct.reshape(n_w, 2 * c))
        self.has_direct = bool(np.any(self.h1))

    @staticmethod
    def _split(x):
        """Real and imaginary parts stacked on a new first axis, contiguous."""
        return np.ascontiguousarray(np.stack([x.real, x.imag]))

    @property
    def n_modal_states(self) -> int:
        """Modal states per candidate s [-]."""
        return int(self.lam.shape[1])

    def zeta_of(self, z, w, indices) -> np.ndarray:
        """Carried states zeta~ (2, s, k) of dense states z (k, n) at inputs w (n_w,)."""
        zeta = np.einsum('qsn,qn->sq', self.from_dense[indices], z)
        zeta -= (self.h1[indices] @ w).T
        return self._split(zeta)

    def dense_of(self, zeta, w) -> np.ndarray:
        """Dense states (c, n) of carried states zeta~ (2, s, c) at inputs w (n_w,)."""
        full = zeta[0] + 1j * zeta[1] + (self.h1 @ w).T
        return np.einsum('qns,sq->qn', self.to_dense, full).real


class ObserverBank:
    """
    A bank of discrete observers, one per candidate node, fed with `RigRecord` blocks.

    Public attributes: `candidates` (c,) node numbers, `designs` (c ObserverDesign),
    `model`, `reduced`, `settings`, `aux`. `update(block) -> BankOutput`; `reset(mask=None)`.
    """

    def __init__(self, model: RotorModel, candidates=None, aux: AuxiliaryParams = None,
                 settings: ObserverSettings = None, reduced: ReducedModel = None,
                 backend: str = 'auto', speed_rad_s: float = None):
        """
        Design one observer per candidate.

        :param candidates: node numbers (1-based); None or empty = the solid-section
            elements (`core.model.crackable.crackable_elements`; the paper rig's 1..31).
        :param backend: 'auto' ('modal' when every observer is well conditioned, else
            'numba'), 'modal' (compiled, modal coordinates: `ModalForm`), 'numba' (compiled,
            dense Phi), 'numpy' (the reference loop).
        :raises ObserverDesignError: a candidate whose design fails (named in the message).
        """
        self.model = model
        self.aux = AuxiliaryParams() if aux is None else aux
        self.settings = ObserverSettings() if settings is None else settings
        self.reduced = reduce_model(model, self.settings.n_modes) if reduced is None else reduced
        if not candidates:
            candidates = crackable.crackable_elements(model.config)
        # the indicators' harmonics of the design speed must be sampled without aliasing
        check_harmonics_sampled(self.settings.sample_rate_hz,
                                model.config.speed_hz if speed_rad_s is None
                                else speed_rad_s / (2.0 * np.pi), 'observer.sample_rate_hz')
        self.candidates = np.array([int(q) for q in candidates])
        self.designs = [design_observer(model, self.reduced, int(q), self.aux, self.settings,
                                        speed_rad_s) for q in self.candidates]
        self.phi = np.ascontiguousarray(np.stack([d.phi for d in self.designs]))
        g0 = np.stack([d.gamma0 for d in self.designs])   # (c, n, n_w)
        g1 = np.stack([d.gamma1 for d in self.designs])
        c, n, m = g0.shape
        # one GEMM per block: (k, n_w) @ (n_w, c n)
        self._g0 = np.ascontiguousarray(g0.transpose(2, 0, 1).reshape(m, c * n))
        self._g1 = np.ascontiguousarray(g1.transpose(2, 0, 1).reshape(m, c * n))
        self._foh = self.settings.hold == 'foh'
        self._ia = self.designs[0].model.aux_index
        self._iv = self.designs[0].model.aux_velocity_index
        if backend not in ('auto', 'modal', 'numba', 'numpy'):
            raise ValueError(f"backend {backend!r}: use 'auto', 'modal', 'numba' or 'numpy'")
        self.modal = None
        if backend in ('auto', 'modal'):
            modal = ModalForm(self.designs, self._ia, self._iv, self._foh)
            worst = float(modal.condition.max())
            if worst <= MODAL_MAX_CONDITION:
                self.modal, backend = modal, 'modal'
            elif backend == 'modal':
                q = int(self.candidates[int(modal.condition.argmax())])
                raise ValueError(f'backend modal: the observer of candidate {q} has '
                                 f'cond(V) = {worst:.3g} > {MODAL_MAX_CONDITION:.0e}; use '
                                 "'numba'")
            else:
                backend = 'numba'
        self.backend = backend
        self._z = None
        self.reset()

    @property
    def n_candidates(self) -> int:
        """Number of candidates c [-]."""
        return int(self.candidates.size)

    @property
    def n_states(self) -> int:
        """States per observer n [-]."""
        return int(self.phi.shape[1])

    @property
    def sample_period_s(self) -> float:
        """Sample period the observers were discretised at [s]."""
        return self.designs[0].sample_period_s

    def reset(self, mask=None):
        """
        Forget the state; the next block starts a new run.

        :param mask: (c,) bool or candidate indices: only these candidates start afresh at
            the next sample (from the static initial state of that sample's inputs, as a full
            reset does); the others carry on unchanged. None: every candidate.
        """
        if mask is None or self._z is None:
            self._z = None
            self._w_last = None
            self._restart = None
            return
        restart = np.zeros(self.n_candidates, dtype=bool)
        restart[mask] = True
        # finite: a non-finite state would only raise warnings
        self._set_state(np.zeros((int(restart.sum()), self.n_states)), self._w_last,
                        np.flatnonzero(restart))
        self._restart = restart if self._restart is None else self._restart | restart

    def designs_at(self, speed_rad_s: float) -> list:
        """Return the designs the bank runs with at `speed_rad_s` [rad/s]: its own, one speed."""
        return self.designs

    @property
    def state(self):
        """Current states (c, n) at the last processed sample, or None."""
        if self._z is None:
            return None
        return self.modal.dense_of(self._z, self._w_last) if self.modal else self._z.copy()

    def warm_up(self) -> None:
        """
        Compile the numba recursion now (on a one-sample dummy), leaving the state as it is.

        A live observer calls this before it subscribes: on a fresh install the first compile
        takes seconds, during which its callbacks would not run and blocks would be lost.
        """
        if self.backend == 'numba':
            shape = (self.n_candidates, self.n_states)
            _recursion_numba(self.phi, np.zeros((1,) + shape), np.zeros(shape))
        elif self.modal:
            lam = self.modal.lam.reshape(2, -1)
            out = np.zeros((1, self.n_candidates))
            _recursion_modal(lam, np.zeros((1,) + lam.shape), np.zeros_like(lam), lam, lam,
                             out, out.copy())

    def _initial_state(self, w0, indices=None):
        """Return the static initial states (k, n) of candidates `indices` (None: all) at w0."""
        if indices is None:
            indices = range(self.n_candidates)
        u0 = w0[:self.designs[0].model.n_known_inputs]
        return np.stack([static_initial_state(self.designs[j], u0) for j in indices])

    def _set_state(self, z, w, indices=None):
        """Set the states of candidates `indices` (all: None) to z (k, n) at inputs w (n_w,)."""
        if indices is None:
            indices = np.arange(self.n_candidates)
            if self._z is None:
                self._z = (np.zeros_like(self.modal.lam) if self.modal
                           else np.empty((self.n_candidates, self.n_states)))
        if self.modal:
            self._z[:, :, indices] = self.modal.zeta_of(z, w, indices)
        else:
            self._z[indices] = z

    def update(self, record: RigRecord) -> BankOutput:
        """Process one block of samples; returns x_hat_a, v_hat_a (n, c) at each sample."""
        w = observer_inputs(self.model, record)
        n_s = w.shape[0]
        xa = np.empty((n_s, self.n_candidates))
        va = np.empty_like(xa)
        if n_s == 0:
            return self._output(record, xa, va)
        speeds = np.asarray(record.shaft_speed_rad_s, dtype=float)
        start = 0
        if self._z is None:
            z0 = self._initial_state(w[0])
            self._set_state(z0, w[0])
            xa[0], va[0] = z0[:, self._ia], z0[:, self._iv]
            self._w_last = w[0]
            start = 1
        elif self._restart is not None:   # reset(mask): the first sample, then as usual
            xa[:1], va[:1] = self._propagate(self._w_last[None, :], w[:1], speeds[:1])
            idx = np.flatnonzero(self._restart)
            z0 = self._initial_state(w[0], idx)
            self._set_state(z0, w[0], idx)
            xa[0, idx], va[0, idx] = z0[:, self._ia], z0[:, self._iv]
            self._w_last = w[0]
            start = 1
        self._restart = None
        if start < n_s:
            prev = np.vstack([self._w_last[None, :], w[start:-1]])   # w[k-1] of each sample
            xa[start:], va[start:] = self._propagate(prev, w[start:], speeds[start:])
            self._w_last = w[-1]
        return self._output(record, xa, va)

    def _propagate(self, prev, cur, speeds_rad_s):
        """
        Advance the state over m samples; return x_hat_a, v_hat_a (m, c) at each.

        :param prev, cur: (m, n_w) observer inputs w[k-1], w[k]; ``speeds_rad_s`` (m,) the
            measured speeds (unused by the fixed bank; a scheduled bank follows them).
        """
        m = prev.shape[0]
        if self.modal:
            mf = self.modal
            xa = np.empty((m, self.n_candidates))
            va = np.empty_like(xa)
            flat = (2, mf.lam.shape[1] * mf.lam.shape[2])
            _recursion_modal(mf.lam.reshape(flat), (prev @ mf.drive_matrix).reshape((m,) + flat),
                             self._z.reshape(flat), mf.ca.reshape(flat), mf.cv.reshape(flat),
                             xa, va)
            if mf.has_direct:
                direct = cur @ mf.direct
                xa += direct[:, :self.n_candidates]
                va += direct[:, self.n_candidates:]
            return xa, va
        drive = prev @ self._g0
        if self._foh:
            drive += cur @ self._g1
        drive = drive.reshape(m, self.n_candidates, self.n_states)
        if self.backend == 'numba':
            return self._advance(_recursion_numba(self.phi, drive, self._z))
        return self._advance(_recursion_numpy(self.phi, drive, self._z))

    def _advance(self, states):
        """Keep the last of dense states (m, c, n); return their x_hat_a, v_hat_a (m, c)."""
        self._z = states[-1].copy()
        return states[:, :, self._ia], states[:, :, self._iv]

    def _output(self, record, xa, va):
        return BankOutput(t_s=np.asarray(record.t_s, float).copy(),
                          aux_displacement=xa, aux_velocity=va,
                          shaft_angle_rad=np.asarray(record.shaft_angle_rad, float).copy(),
                          shaft_speed_rad_s=np.asarray(record.shaft_speed_rad_s, float).copy())
