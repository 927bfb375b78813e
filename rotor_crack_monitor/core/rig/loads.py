# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Known external loads of the rig: gravity, disk unbalance and the exciters' diagnostic forces.

Every load is a function of the time t [s] and the shaft angle phi [rad] (and speed) only,
so the observers can be given exactly the forces the simulated rig felt.

AMB waveforms (`AmbExcitation.waveform`)
    'off'        no force;
    'sine'       one tone A cos(2 pi f t + p) [N] (fields amplitude_n, frequency_hz, phase_rad,
                 direction);
    'multisine'  the sum of the listed `tones`.
Directions of a tone: 'x' (horizontal), 'y' (vertical), 'rotating' (a force of constant
magnitude A turning forward, in the sense of the spin: [A cos, A sin]).

Several exciters (`RigConfig.exciters`, AMBs or shakers): each has its own waveform, given
to `RigLoads` as a sequence in config order (`exciter_waveforms`); a single `AmbExcitation`
is the first exciter's, the others are off. The force [Fx1, Fy1, Fx2, Fy2, ...] (n, 2 P) has
P = `RigConfig.n_force_pairs` = max(1, number of exciters) pairs, zeros on a rotor without
an exciter.
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import non_negative

WAVEFORMS = ('off', 'sine', 'multisine')
DIRECTIONS = ('x', 'y', 'rotating')


def _check_direction(direction, path):
    if direction not in DIRECTIONS:
        raise ConfigError(f'{path}: unknown direction {direction!r} (known: '
                          f'{", ".join(DIRECTIONS)})')


@dataclass(frozen=True)
class AmbTone:
    """One sinusoidal component of the AMB force."""

    amplitude_n: float = field(metadata=non_negative('amplitude A [N]'))
    frequency_hz: float = field(metadata=non_negative('frequency f [Hz]'))
    phase_rad: float = field(default=0.0, metadata={'doc': 'phase p [rad] of A cos(2 pi f t + p)'})
    direction: str = field(default='x', metadata={'doc': "'x', 'y' or 'rotating'"})

    def __post_init__(self):
        """Check the ranges and the direction name."""
        check_fields(self)
        _check_direction(self.direction, 'direction')

    def phasor(self) -> np.ndarray:
        """Complex amplitude (2,) with force [Fx, Fy] = Re(phasor exp(i 2 pi f t)) [N]."""
        a = self.amplitude_n * np.exp(1j * self.phase_rad)
        return {'x': np.array([a, 0.0]), 'y': np.array([0.0, a]),
                'rotating': np.array([a, -1j * a])}[self.direction]

    def force(self, t_s) -> np.ndarray:
        """Force [Fx, Fy] [N], shape (n, 2), at times t [s] (n,)."""
        wt = 2.0 * np.pi * self.frequency_hz * np.asarray(t_s, dtype=float)
        return np.real(self.phasor()[None, :] * np.exp(1j * wt)[:, None])


@dataclass(frozen=True)
class AmbExcitation:
    """AMB diagnostic force waveform (module docstring); 'sine' uses the scalar fields."""

    waveform: str = field(default='off', metadata={'doc': "'off', 'sine' or 'multisine'"})
    amplitude_n: float = field(default=10.0, metadata=non_negative('sine amplitude [N]'))
    frequency_hz: float = field(default=70.0, metadata=non_negative('sine frequency [Hz]'))
    phase_rad: float = field(default=0.0, metadata={'doc': 'sine phase [rad]'})
    direction: str = field(default='x', metadata={'doc': "sine direction: 'x', 'y', 'rotating'"})
    tones: tuple[AmbTone, ...] = field(default=(), metadata={'doc': 'multisine tones'})

    def __post_init__(self):
        """Check the ranges, the waveform and direction names and that a multisine has tones."""
        check_fields(self)
        if self.waveform not in WAVEFORMS:
            raise ConfigError(f'waveform: unknown {self.waveform!r} (known: '
                              f'{", ".join(WAVEFORMS)})')
        _check_direction(self.direction, 'direction')
        if self.waveform == 'multisine' and not self.tones:
            raise ConfigError('tones: a multisine needs at least one tone')

    def active_tones(self) -> tuple:
        """Return the tones (tuple of `AmbTone`) that make up the waveform."""
        if self.waveform == 'off':
            return ()
        if self.waveform == 'sine':
            return (AmbTone(self.amplitude_n, self.frequency_hz, self.phase_rad, self.direction),)
        return tuple(self.tones)

    def force(self, t_s) -> np.ndarray:
        """AMB force [Fx, Fy] [N], shape (n, 2), at times t [s] (n,)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        out = np.zeros((t.shape[0], 2))
        for tone in self.active_tones():
            out += tone.force(t)
        return out


def exciter_waveforms(n_pairs: int, amb=None) -> tuple:
    """
    Return one `AmbExcitation` per force pair (`RigConfig.n_force_pairs`), in config order.

    :param amb: None (every exciter off), one `AmbExcitation` (the first exciter's; the
        others off) or a sequence of them, one per exciter (at most `n_pairs`; missing ones
        off).
    :raises ConfigError: a sequence longer than the rig's exciters, or not of waveforms.
    """
    if amb is None:
        amb = ()
    elif isinstance(amb, AmbExcitation):
        amb = (amb,)
    amb = tuple(amb)
    if len(amb) > n_pairs:
        raise ConfigError(f'exciter waveforms: {len(amb)} given for a rig with {n_pairs} '
                          'force pair(s)')
    for i, w in enumerate(amb):
        if not isinstance(w, AmbExcitation):
            raise ConfigError(f'exciter waveforms[{i}]: expected an AmbExcitation, got '
                              f'{type(w).__name__}')
    return amb + (AmbExcitation(),) * (n_pairs - len(amb))


class RigLoads:
    """
    The known loads of one rig as functions of t [s], phi [rad] and Omega [rad/s].

    Vectors are in the full DOF space (n_dof,) of `model`; `lateral` restricts them to
    `model.lateral_dofs` (the only DOFs any load acts on).
    """

    def __init__(self, model, amb=None):
        """
        Bind the loads to a `core.model.assembly.RotorModel` and the exciters' waveforms.

        :param amb: `exciter_waveforms`'s: an `AmbExcitation` (the first exciter's) or one
            per exciter in config order; None: all off.
        """
        self.model = model
        self.n_force_pairs = model.amb_selection.shape[1] // 2
        self.waveforms = exciter_waveforms(self.n_force_pairs, amb)
        self.amb = self.waveforms[0]   # the first exciter's (the paper's AMB)
        self.gravity = np.array(model.gravity_force)
        # the DOFs each point load acts on and its weights there: (k,) and (k, 2), the load
        # [Fx, Fy] times weights' (the unit matrix for one disk and for the exciter)
        self.disk_dofs = np.flatnonzero(model.disk_selection.any(axis=1))
        self.disk_weights = model.disk_selection[self.disk_dofs]
        # every exciter's DOFs, and weights (k, 2 P): exciter e's force on columns 2e, 2e + 1
        self.amb_dofs = np.flatnonzero(model.amb_selection.any(axis=1))   # empty without one
        self.amb_weights = model.amb_selection[self.amb_dofs]
        self.point_dofs = np.concatenate([self.disk_dofs, self.amb_dofs])   # of point_loads

    def unbalance(self, angle_rad, speed_rad_s, accel_rad_s2=0.0) -> np.ndarray:
        """Unbalance force [Fx, Fy] [N] at the disk, shape (n, 2) (speed, dOmega/dt (n,))."""
        return np.atleast_2d(self.model.unbalance_force(np.atleast_1d(angle_rad), speed_rad_s,
                                                        accel_rad_s2))

    def amb_force(self, t_s) -> np.ndarray:
        """
        Exciter forces [Fx1, Fy1, ...] [N], shape (n, 2 P); zero without an exciter.

        One exciter gives its waveform's (n, 2) force as it is.
        """
        if self.amb_dofs.size == 0:
            return np.zeros((np.atleast_1d(t_s).shape[0], 2))
        if self.n_force_pairs == 1:
            return self.amb.force(t_s)
        return np.hstack([w.force(t_s) for w in self.waveforms])

    def active_tones(self) -> list:
        """Return (exciter index, `AmbTone`) of every exciter's tones; none without one."""
        if self.amb_dofs.size == 0:
            return []
        return [(e, tone) for e, w in enumerate(self.waveforms) for tone in w.active_tones()]

    def point_loads(self, unbalance_n, amb_force_n) -> np.ndarray:
        """
        Point loads (n, k) [N] on `point_dofs` from the unbalance and exciter forces (n, 2 P).

        The unbalance is spread over every unbalanced disk (`disk_weights`), each exciter's
        force put on its node.
        """
        return np.hstack([unbalance_n @ self.disk_weights.T, amb_force_n @ self.amb_weights.T])

    def total(self, t_s, angle_rad, speed_rad_s, accel_rad_s2=0.0) -> np.ndarray:
        """All external loads F(t) [N], shape (n, n_dof), at times t (n,) and angles (n,)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        out = np.tile(self.gravity, (t.shape[0], 1))
        point = self.point_loads(self.unbalance(angle_rad, speed_rad_s, accel_rad_s2),
                                 self.amb_force(t))
        # add.at: a disk at the exciter's node shares its DOFs, and both loads count
        np.add.at(out, (slice(None), self.point_dofs), point)
        return out
