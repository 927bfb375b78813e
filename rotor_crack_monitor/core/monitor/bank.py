# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The observer bank: one augmented observer per candidate node, run together (paper section 6).

All candidates share the reduced model and the inputs; they differ only in the coupling Ka
(Kf at node q). The bank stacks their discrete matrices, (c, n, n) and (c, n, m + 6) (m known
inputs, `observer.n_known_inputs`: 11 columns for the paper's rig), so that

    z_q[k+1] = Phi_q z_q[k] + Gamma0_q w[k] + Gamma1_q w[k+1]       q = 1..c

costs one GEMM per block for the input terms (all samples, all candidates) and one small
batched product per sample. The per-sample recursion runs in a numba kernel (measured ~3 us
per sample for 31 x 14 states on a slow machine); the numpy loop is kept as its reference,
and both give the same numbers to rounding. Blocks carry the state, so any block split gives the
one-shot result.

`MonitorConfig` gathers the parameter sets of the monitor (observer, auxiliary oscillator,
indicators, detector, localiser) and loads them strictly from `config/monitor.yaml`.
"""

from dataclasses import dataclass
from dataclasses import field

import numba  # pinned: the compiled recursion reaches > 200x real time
import numpy as np

from rotor_crack_monitor.core.model import config as cfg
from rotor_crack_monitor.core.model.assembly import RotorModel
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.model.reduction import ReducedModel
from rotor_crack_monitor.core.monitor.change import ChangeSettings
from rotor_crack_monitor.core.monitor.indicators import DetectorSettings
from rotor_crack_monitor.core.monitor.indicators import IndicatorSettings
from rotor_crack_monitor.core.monitor.localise import LocaliserSettings
from rotor_crack_monitor.core.monitor.observer import AuxiliaryParams
from rotor_crack_monitor.core.monitor.observer import design_observer
from rotor_crack_monitor.core.monitor.observer import observer_inputs
from rotor_crack_monitor.core.monitor.observer import ObserverDesign
from rotor_crack_monitor.core.monitor.observer import ObserverSettings
from rotor_crack_monitor.core.monitor.observer import static_initial_state
from rotor_crack_monitor.core.monitor.speed_grid import ScheduleSettings
from rotor_crack_monitor.core.monitor.transient import TransientSettings
from rotor_crack_monitor.core.rig import crack as crack_mod
from rotor_crack_monitor.core.rig.records import RigRecord
from rotor_crack_monitor.core.rig.simulator import check_harmonics_sampled


@dataclass(frozen=True)
class MonitorConfig:
    """The crack monitor's parameter sets (`config/monitor.yaml`, section `monitor`)."""

    observer: ObserverSettings = field(default_factory=ObserverSettings)
    auxiliary: AuxiliaryParams = field(default_factory=AuxiliaryParams)
    candidates: tuple[int, ...] = field(default=(), metadata={
        'doc': 'candidate node numbers (1-based); empty = the solid-section elements of '
               '`candidate_span` (core.rig.crack.crackable_elements)'})
    candidate_span: str = field(default='shaft', metadata={
        'doc': "with no candidates: 'shaft' (every solid element; the paper's 1..31) or "
               "'between_bearings'"})
    indicators: IndicatorSettings = field(default_factory=IndicatorSettings)
    detector: DetectorSettings = field(default_factory=DetectorSettings)
    localiser: LocaliserSettings = field(default_factory=LocaliserSettings)
    change: ChangeSettings = field(default_factory=ChangeSettings)
    schedule: ScheduleSettings = field(default_factory=ScheduleSettings)
    transient: TransientSettings = field(default_factory=TransientSettings)

    def __post_init__(self):
        """Check the candidate span's name."""
        if self.candidate_span not in crack_mod.SPANS:
            raise cfg.ConfigError(f'candidate_span: unknown {self.candidate_span!r} (known: '
                                  f'{", ".join(crack_mod.SPANS)})')


def monitor_candidates(monitor: MonitorConfig, rig) -> tuple[int, ...]:
    """Return the candidate nodes of `monitor` on `rig`: the listed ones, else the span's."""
    if monitor.candidates:
        return tuple(int(q) for q in monitor.candidates)
    return crack_mod.crackable_elements(rig, monitor.candidate_span)


def load_monitor(path=None) -> MonitorConfig:
    """Load the monitor configuration (strict; `ConfigError` names the key)."""
    return cfg.load_section(MonitorConfig, 'monitor.yaml', 'monitor', path)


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
            elements (`crack.crackable_elements`; the paper rig's 1..31).
        :param backend: 'auto' or 'numba' (compiled), 'numpy' (the reference loop).
        :raises ObserverDesignError: a candidate whose design fails (named in the message).
        """
        self.model = model
        self.aux = AuxiliaryParams() if aux is None else aux
        self.settings = ObserverSettings() if settings is None else settings
        self.reduced = reduce_model(model, self.settings.n_modes) if reduced is None else reduced
        if not candidates:
            candidates = crack_mod.crackable_elements(model.config)
        # the indicators' harmonics of the design speed must be sampled without aliasing
        check_harmonics_sampled(self.settings.sample_rate_hz,
                                model.config.speed_hz if speed_rad_s is None
                                else speed_rad_s / (2.0 * np.pi), 'observer.sample_rate_hz')
        self.candidates = np.array([int(q) for q in candidates])
        self.designs = [design_observer(model, self.reduced, int(q), self.aux, self.settings,
                                        speed_rad_s) for q in self.candidates]
        self.phi = np.ascontiguousarray(np.stack([d.phi for d in self.designs]))
        g0 = np.stack([d.gamma0 for d in self.designs])   # (c, n, 11)
        g1 = np.stack([d.gamma1 for d in self.designs])
        c, n, m = g0.shape
        # one GEMM per block: (k, 11) @ (11, c n)
        self._g0 = np.ascontiguousarray(g0.transpose(2, 0, 1).reshape(m, c * n))
        self._g1 = np.ascontiguousarray(g1.transpose(2, 0, 1).reshape(m, c * n))
        self._foh = self.settings.hold == 'foh'
        self._ia = self.designs[0].model.aux_index
        self._iv = self.designs[0].model.aux_velocity_index
        if backend == 'auto':
            backend = 'numba'
        if backend not in ('numba', 'numpy'):
            raise ValueError(f"backend {backend!r}: use 'auto', 'numba' or 'numpy'")
        self.backend = backend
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
        self._z[restart] = 0.0   # finite: a non-finite state would only raise warnings
        self._restart = restart if self._restart is None else self._restart | restart

    def designs_at(self, speed_rad_s: float) -> list:
        """Return the designs the bank runs with at `speed_rad_s` [rad/s]: its own, one speed."""
        return self.designs

    @property
    def state(self):
        """Current states (c, n) at the last processed sample, or None."""
        return None if self._z is None else self._z.copy()

    def warm_up(self) -> None:
        """
        Compile the numba recursion now (on a one-sample dummy), leaving the state as it is.

        A live observer calls this before it subscribes: on a fresh install the first compile
        takes seconds, during which its callbacks would not run and blocks would be lost.
        """
        if self.backend == 'numba':
            shape = (self.n_candidates, self.n_states)
            _recursion_numba(self.phi, np.zeros((1,) + shape), np.zeros(shape))

    def _initial_state(self, u0, indices=None):
        if indices is None:
            indices = range(self.n_candidates)
        return np.stack([static_initial_state(self.designs[j], u0) for j in indices])

    def update(self, record: RigRecord) -> BankOutput:
        """Process one block of samples; returns x_hat_a, v_hat_a (n, c) at each sample."""
        w = observer_inputs(self.model, record)
        n_s = w.shape[0]
        c, n = self.n_candidates, self.n_states
        states = np.empty((n_s, c, n))
        if n_s == 0:
            return self._output(record, states)
        speeds = np.asarray(record.shaft_speed_rad_s, dtype=float)
        start = 0
        if self._z is None:
            self._z = self._initial_state(w[0, :self.designs[0].model.n_known_inputs])
            states[0] = self._z
            self._w_last = w[0]
            start = 1
        elif self._restart is not None:   # reset(mask): the first sample, then as usual
            states[0] = self._propagate(self._w_last[None, :], w[:1], speeds[:1])[0]
            idx = np.flatnonzero(self._restart)
            states[0, idx] = self._initial_state(w[0, :self.designs[0].model.n_known_inputs],
                                                 idx)
            self._z = states[0].copy()
            self._w_last = w[0]
            start = 1
        self._restart = None
        if start < n_s:
            prev = np.vstack([self._w_last[None, :], w[start:-1]])   # w[k-1] of each sample
            states[start:] = self._propagate(prev, w[start:], speeds[start:])
            self._z = states[-1].copy()
            self._w_last = w[-1]
        return self._output(record, states)

    def _propagate(self, prev, cur, speeds_rad_s):
        """
        States (m, c, n) of m samples from the state self._z.

        :param prev, cur: (m, n_w) observer inputs w[k-1], w[k]; ``speeds_rad_s`` (m,) the
            measured speeds (unused by the fixed bank; a scheduled bank follows them).
        """
        drive = prev @ self._g0
        if self._foh:
            drive += cur @ self._g1
        drive = drive.reshape(prev.shape[0], self.n_candidates, self.n_states)
        if self.backend == 'numba':
            return _recursion_numba(self.phi, drive, self._z)
        return _recursion_numpy(self.phi, drive, self._z)

    def _output(self, record, states):
        return BankOutput(t_s=np.asarray(record.t_s, float).copy(),
                          aux_displacement=states[:, :, self._ia].copy(),
                          aux_velocity=states[:, :, self._iv].copy(),
                          shaft_angle_rad=np.asarray(record.shaft_angle_rad, float).copy(),
                          shaft_speed_rad_s=np.asarray(record.shaft_speed_rad_s, float).copy())


def design_list(bank: ObserverBank) -> list[ObserverDesign]:
    """Return the bank's per-candidate designs (for reports)."""
    return list(bank.designs)
