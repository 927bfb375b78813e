# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Order tracking of probe records: kX vectors against speed, and the cascade.

What machinery-diagnostics users (ADRE, System 1) look at in a run-up or a coast-down:

- the **Bode plot**: amplitude (peak to peak) and phase lag of 1X, 2X, ... of each probe
  against the shaft speed; the **polar plot**: the same vectors in the complex plane;
- the **cascade**: amplitude spectra of short blocks stacked against speed, with the order
  lines kX = k * speed; a resonance shows where an order line crosses a natural frequency.

A breathing crack's signature in a transient is the 2X passing the first critical speed at
*half* its speed (3X at a third): `subharmonic_resonances`.

Decisions:

- Vectors are fitted on blocks of whole shaft revolutions of the measured (unwrapped) angle,
  ``revolutions`` per block, with the Hann-weighted least squares of
  `indicators.harmonic_fit` on that angle. So the kX vector is the order component whatever
  the speed does inside the block (a fixed-length block in seconds would smear it over a
  changing number of cycles); the block's speed is its mean measured speed. Blocks are
  tumbling (no overlap), so neighbouring points are independent.
- Phase lag is -arg C_k in [0, 360) deg, as `report.vector_trends` and API 670 instruments
  show it (a lag that grows through a resonance).
- The cascade is in frequency (Hz), not in order, because natural frequencies are fixed in
  Hz: blocks of ``block_s`` seconds, Hann, amplitude-corrected (`amplitude_spectrum`).
- Online (`OrderTracker`, the `order_tracker` node): the same blocks, anchored at the first
  sample fed, and the same fit (`_block_index`, `_fit_block`), emitted as soon as the first
  sample of the next block arrives; so any split of a record into consecutive blocks gives the
  rows `track_orders` gives on the whole record.
"""

from dataclasses import dataclass

import numpy as np

from rotor_crack_monitor.core.monitor.indicators import amplitude_spectrum
from rotor_crack_monitor.core.monitor.indicators import harmonic_fit


@dataclass(frozen=True)
class OrderTrack:
    """
    kX vectors of c channels over w blocks of whole revolutions.

    Attributes
    ----------
    t_s : (w,) block centres: mean sample time [s]
    speed_hz : (w,) mean measured shaft speed of each block [Hz]
    orders : the orders k tracked [-]
    vectors_m : (w, n_orders, c) complex C_k, x ~ sum Re(C_k e^{i k phi}) [m]
    revolutions : shaft revolutions per block [-]
    t_end_s : (w,) time of each block's last sample [s]

    """

    t_s: np.ndarray
    speed_hz: np.ndarray
    orders: tuple
    vectors_m: np.ndarray
    revolutions: float
    t_end_s: np.ndarray = None

    def amplitude_pp_m(self, order: int) -> np.ndarray:
        """Peak-to-peak amplitude 2 |C_k| (w, c) of order k [m]."""
        return 2.0 * np.abs(self.vectors_m[:, self.orders.index(order)])

    def lag_deg(self, order: int) -> np.ndarray:
        """Phase lag -arg C_k (w, c) of order k in [0, 360) [deg]."""
        return np.mod(-np.degrees(np.angle(self.vectors_m[:, self.orders.index(order)])),
                      360.0)


def track_orders(t_s, x, angle_rad, speed_rad_s, orders=(1, 2, 3),
                 revolutions: float = 8.0) -> OrderTrack:
    """
    Fit the kX vectors of x on consecutive blocks of `revolutions` shaft revolutions.

    :param t_s: (n,) sample times [s].
    :param x: (n,) or (n, c) signals, e.g. the six probes [m].
    :param angle_rad: (n,) measured shaft angle, unwrapped [rad].
    :param speed_rad_s: (n,) measured shaft speed [rad/s].
    :param orders: orders k >= 1 to track.
    :param revolutions: revolutions per block [-] (> 0).
    :raises ValueError: bad shapes, a non-increasing angle, or fewer than one block.
    """
    t, x, phi, speed, orders = _check_inputs(t_s, x, angle_rad, speed_rad_s, orders)
    span = _span(revolutions)
    if t.size < 2 or np.any(np.diff(phi) <= 0.0):
        raise ValueError(_NOT_TURNING)
    block = _block_index(phi, phi[0], span)
    n_blocks = int(block[-1])          # the last block is incomplete unless exact
    if n_blocks < 1:
        raise ValueError(f'the record turns {(phi[-1] - phi[0]) / (2 * np.pi):.2f} '
                         f'revolutions, fewer than one block of {revolutions:g}')
    edges = np.searchsorted(block, np.arange(n_blocks + 1))
    fits = [_fit_block(t[edges[b]:edges[b + 1]], x[edges[b]:edges[b + 1]],
                       phi[edges[b]:edges[b + 1]], speed[edges[b]:edges[b + 1]], orders)
            for b in range(n_blocks)]
    return _track(fits, orders, revolutions)


_NOT_TURNING = ('the shaft angle must increase (the shaft turning forward): order tracking '
                'needs it; at rest there is nothing to track')


def _check_inputs(t_s, x, angle_rad, speed_rad_s, orders):
    """Return the inputs as float arrays (x as (n, c)) and the orders as a tuple of ints."""
    t = np.asarray(t_s, float)
    x = np.asarray(x, float)
    x = x[:, None] if x.ndim == 1 else x
    phi = np.asarray(angle_rad, float)
    speed = np.asarray(speed_rad_s, float)
    orders = tuple(int(k) for k in orders)
    n = t.size
    if t.shape != (n,) or x.ndim != 2 or x.shape[0] != n or phi.shape != (n,) \
            or speed.shape != (n,):
        raise ValueError(f'need t (n,), x (n, c), angle (n,), speed (n,); got {t.shape}, '
                         f'{x.shape}, {phi.shape}, {speed.shape}')
    if not orders or min(orders) < 1:
        raise ValueError(f'orders must be >= 1, got {orders}')
    return t, x, phi, speed, orders


def _span(revolutions) -> float:
    """Return the angle of one block of `revolutions` [rad]; refuse revolutions <= 0."""
    if not revolutions > 0.0:
        raise ValueError(f'revolutions must be > 0, got {revolutions!r}')
    return 2.0 * np.pi * revolutions


def _block_index(phi, phi0, span):
    """
    Block of each sample: b holds the angles in [phi0 + b span, phi0 + (b + 1) span).

    Elementwise, so a sample gets the same block whichever array it arrives in.
    """
    return np.floor((phi - phi0) / span).astype(int)


def _fit_block(t, x, phi, speed, orders):
    """
    Fit the kX vectors of one block of samples.

    :returns: (mean time [s], last time [s], mean speed [Hz], (n_orders, c) complex C_k [m]).
    """
    _off, coef = harmonic_fit(x, phi, max(orders))                       # (c, kmax)
    return (float(np.mean(t)), float(t[-1]), float(np.mean(speed)) / (2.0 * np.pi),
            coef[:, [k - 1 for k in orders]].T)


def _track(fits, orders, revolutions, n_channels=0) -> OrderTrack:
    """Assemble `_fit_block` results into an OrderTrack (w may be 0)."""
    vec = (np.asarray([f[3] for f in fits]) if fits
           else np.zeros((0, len(orders), n_channels), complex))
    return OrderTrack(t_s=np.asarray([f[0] for f in fits], float),
                      speed_hz=np.asarray([f[2] for f in fits], float), orders=tuple(orders),
                      vectors_m=vec, revolutions=float(revolutions),
                      t_end_s=np.asarray([f[1] for f in fits], float))


class OrderTracker:
    """
    `track_orders` fed block by block: the kX vectors of every completed block of revolutions.

    The block grid is anchored at the first sample fed after construction or `reset`; a block
    is fitted and returned when the first sample of a later block arrives (so the record's
    last, incomplete block is never returned, as in `track_orders`). Blocks that received no
    sample (a gap in the record longer than a block) give no row.
    """

    def __init__(self, orders=(1, 2), revolutions: float = 8.0):
        """Track `orders` (k >= 1) on blocks of `revolutions` shaft revolutions [-] (> 0)."""
        self.orders = tuple(int(k) for k in orders)
        if not self.orders or min(self.orders) < 1:
            raise ValueError(f'orders must be >= 1, got {self.orders}')
        self.revolutions = float(revolutions)
        self._span = _span(self.revolutions)
        self.reset()

    def reset(self):
        """Forget the grid and the buffered samples: the next sample starts block 0."""
        self._phi0 = None
        self._block = None      # index of the block being filled [-]
        self._parts = []        # its samples so far: [(t, x, phi, speed)]
        self._last_phi = None   # angle of the last sample fed [rad]

    @property
    def n_buffered(self) -> int:
        """Samples of the block being filled [-]."""
        return sum(p[0].size for p in self._parts)

    def update(self, t_s, x, angle_rad, speed_rad_s) -> OrderTrack:
        """
        Feed consecutive samples; return the OrderTrack of the blocks they complete (w >= 0).

        :param t_s: (n,) sample times [s]; ``x`` (n,) or (n, c) signals [m].
        :param angle_rad: (n,) measured shaft angle, unwrapped, increasing over all the
            samples fed since the last reset [rad].
        :param speed_rad_s: (n,) measured shaft speed [rad/s].
        :raises ValueError: bad shapes, a channel count that changed, or an angle that does
            not increase (the state is then unchanged; `reset` to start afresh).
        """
        t, x, phi, speed, _ = _check_inputs(t_s, x, angle_rad, speed_rad_s, self.orders)
        if self._parts and x.shape[1] != self._parts[0][1].shape[1]:
            raise ValueError(f'{x.shape[1]} channels, the block being filled has '
                             f'{self._parts[0][1].shape[1]}')
        steps = np.diff(phi if self._last_phi is None else np.concatenate(([self._last_phi],
                                                                          phi)))
        if np.any(steps <= 0.0):
            raise ValueError(_NOT_TURNING)
        if t.size == 0:
            return _track([], self.orders, self.revolutions, x.shape[1])
        if self._phi0 is None:
            self._phi0 = float(phi[0])
            self._block = 0
        self._last_phi = float(phi[-1])
        block = _block_index(phi, self._phi0, self._span)
        fits = []
        # the samples of each block present here, in order (block is non-decreasing)
        starts = np.flatnonzero(np.diff(block, prepend=block[0] - 1))
        for lo, hi in zip(starts, np.append(starts[1:], t.size)):
            if block[lo] != self._block:
                if self._parts:
                    fits.append(_fit_block(*(np.concatenate(a) for a in zip(*self._parts)),
                                           self.orders))
                self._parts = []
                self._block = int(block[lo])
            self._parts.append((t[lo:hi], x[lo:hi], phi[lo:hi], speed[lo:hi]))
        return _track(fits, self.orders, self.revolutions, x.shape[1])


def cascade(t_s, x, speed_rad_s, block_s: float = 1.0):
    """
    Amplitude spectra of tumbling blocks of one signal against speed (the cascade).

    :param t_s: (n,) sample times, uniform [s]; ``x`` (n,) one signal [m].
    :param speed_rad_s: (n,) measured shaft speed [rad/s].
    :param block_s: block length [s] (frequency resolution 1 / block_s).
    :returns: (speed_hz (w,), freqs_hz (f,), amplitude_m (w, f)) [Hz, Hz, m].
    """
    t = np.asarray(t_s, float)
    x = np.asarray(x, float)
    speed = np.asarray(speed_rad_s, float)
    if x.shape != t.shape or speed.shape != t.shape or t.size < 2:
        raise ValueError(f'need t, x, speed of one shape (n,), n >= 2; got {t.shape}, '
                         f'{x.shape}, {speed.shape}')
    dt = float(t[1] - t[0])
    m = int(round(block_s / dt))
    if m < 4 or m > t.size:
        raise ValueError(f'block_s = {block_s!r} s gives {m} samples of {t.size}: need '
                         f'4 .. {t.size}')
    w = t.size // m
    spectra = [amplitude_spectrum(x[i * m:(i + 1) * m], dt) for i in range(w)]
    speeds = [float(np.mean(speed[i * m:(i + 1) * m])) / (2.0 * np.pi) for i in range(w)]
    return np.asarray(speeds), spectra[0][0], np.asarray([s[1] for s in spectra])


def subharmonic_resonances(critical_hz: float, orders=(2, 3)) -> dict:
    """Speeds [Hz] at which order k excites a natural frequency `critical_hz`: f_c / k."""
    return {int(k): float(critical_hz) / int(k) for k in orders}
