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
    t_s : (w,) block centres [s]
    speed_hz : (w,) mean measured shaft speed of each block [Hz]
    orders : the orders k tracked [-]
    vectors_m : (w, n_orders, c) complex C_k, x ~ sum Re(C_k e^{i k phi}) [m]
    revolutions : shaft revolutions per block [-]

    """

    t_s: np.ndarray
    speed_hz: np.ndarray
    orders: tuple
    vectors_m: np.ndarray
    revolutions: float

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
    t = np.asarray(t_s, float)
    x = np.asarray(x, float)
    x = x[:, None] if x.ndim == 1 else x
    phi = np.asarray(angle_rad, float)
    speed = np.asarray(speed_rad_s, float)
    orders = tuple(int(k) for k in orders)
    n = t.size
    if x.shape[0] != n or phi.shape != (n,) or speed.shape != (n,):
        raise ValueError(f'need t (n,), x (n, c), angle (n,), speed (n,); got {t.shape}, '
                         f'{x.shape}, {phi.shape}, {speed.shape}')
    if not orders or min(orders) < 1:
        raise ValueError(f'orders must be >= 1, got {orders}')
    if not revolutions > 0.0:
        raise ValueError(f'revolutions must be > 0, got {revolutions!r}')
    if n < 2 or np.any(np.diff(phi) <= 0.0):
        raise ValueError('the shaft angle must increase (the shaft turning forward): order '
                         'tracking needs it; at rest there is nothing to track')
    # block b holds the samples with angle in [phi0 + b R 2 pi, phi0 + (b + 1) R 2 pi)
    span = 2.0 * np.pi * revolutions
    block = np.floor((phi - phi[0]) / span).astype(int)
    n_blocks = int(block[-1])          # the last block is incomplete unless exact
    if n_blocks < 1:
        raise ValueError(f'the record turns {(phi[-1] - phi[0]) / (2 * np.pi):.2f} '
                         f'revolutions, fewer than one block of {revolutions:g}')
    edges = np.searchsorted(block, np.arange(n_blocks + 1))
    kmax = max(orders)
    t_c, f_c, vec = [], [], []
    for b in range(n_blocks):
        sl = slice(edges[b], edges[b + 1])
        _off, coef = harmonic_fit(x[sl], phi[sl], kmax)                  # (c, kmax)
        t_c.append(float(np.mean(t[sl])))
        f_c.append(float(np.mean(speed[sl])) / (2.0 * np.pi))
        vec.append(coef[:, [k - 1 for k in orders]].T)                   # (n_orders, c)
    return OrderTrack(t_s=np.asarray(t_c), speed_hz=np.asarray(f_c), orders=orders,
                      vectors_m=np.asarray(vec), revolutions=float(revolutions))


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
