# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bring a `RigRecord` sampled at a data-acquisition rate to the monitor's rate.

Decision (issue 14): the observers stay designed at `observer.sample_rate_hz` (1 kHz) and a
record at any other rate is resampled to it here, rather than designing the bank at the
record's rate, because the detector's noise model is white per sample
(`detector.probe_noise_m` at the sample rate): a bank designed at the record's rate scales the
statistic and its calibration with the rate (2.55x at 2560 Hz) and costs the rate ratio in CPU
(25.6x at 25.6 kHz), while a resampled record gives the 1 kHz record's statistics
(`test/test_resample.py`; measurements: docs/results/acquisition_rates.md).

Probes and AMB forces go through `scipy.signal.resample_poly` (polyphase FIR, Kaiser
window, zero phase: output sample k is at t0 + k / rate_out) with the rational ratio
up/down = rate_out/rate_in (2560 -> 1000 Hz is 25/64); the FIR's cut-off at the output
Nyquist frequency is the anti-alias filter. The ends are extended with a fitted line
(``padtype='line'``) instead of zeros, so the whole span is kept (the same window grid as a
1 kHz record) and only the first and last ~10 ms see the extension. The shaft angle is
unwrapped, so it is linearly interpolated onto the new times (filtering a wrapped angle
would smear its 2 pi jumps); the speed is interpolated the same way.

Any other ratio (issue 23: a synchronously sampled 4583.66 Hz record, 32 samples per revolution
at 900 rad/s, is 1000/4583.66 = pi/14.4, no fraction): `bandlimited_interp`, one
Kaiser-windowed sinc evaluated at each output sample's own time, t0 + k / rate_out. Its cut-off
is the lower of the two Nyquist frequencies (as resample_poly's FIR), so the one sum is both
the anti-alias low-pass at the record's rate and the band-limited interpolation onto the
monitor's time grid. Decision: this rather than resample_poly with a rational approximation
up/down plus a fractional correction, because resample_poly's output grid, k down / (up
rate_in), drifts from the monitor's grid by a growing fraction of a sample, and correcting that
is again a band-limited interpolation at the same near-Nyquist bandwidth: two filters where
this one does both, exactly on the monitor's grid. The exact small fractions keep resample_poly
(the same filter family, a polyphase FIR and 20x faster at 25.6 kHz: 0.07 s against 1.5 s CPU
for 20 s of 8 channels; its measured results in docs/results/acquisition_rates.md stand), and
`test/test_resample.py` checks the two agree at 2560 Hz. The kernel: half-width
HALF_WIDTH_PERIODS periods of the lower rate, Kaiser beta KAISER_BETA (measured at a 1 kHz
output: pass band to 420 Hz within 4e-5, transition band about 430..570 Hz, stop band from 580
Hz at -82 dB or lower), each output sample's weights normalised to sum 1 (a constant, e.g. the
probes' static deflection, comes through exact, not scaled by the kernel's ripple at that
fraction); the ends are extended with the line through the first and last sample, as
resample_poly's ``padtype='line'``. Measured against the closed form (a sum of sines at 27, 81
and 300 Hz resampled from 4583.66 Hz against the same sines evaluated on the 1 kHz grid,
`test/test_resample.py::test_any_ratio_against_the_closed_form`): 5.4e-5 of the largest
amplitude (resample_poly at 2560 Hz: 1.0e-3); single tones 9e-6..4.6e-5 of theirs from 27 to
420 Hz, -30 dB at 450 and 550 Hz (the transition band, centred on the Nyquist frequency as
resample_poly's), a 700 Hz tone that would alias to 300 Hz stopped to 2.9e-5. CPU: 0.14 s for
12 s of 8 channels at 4583.66 Hz.
"""

from fractions import Fraction
import math

import numpy as np

from rotor_crack_monitor.core.records import RigRecord

#: Largest numerator/denominator of the rate ratio [-] (25.6 kHz -> 1 kHz is 5/128).
MAX_RATIO_TERM = 10000
#: Relative tolerance on even sample spacing [-].
STEP_TOLERANCE = 1e-3
#: Half-width of the band-limited interpolation kernel [periods of the lower rate].
HALF_WIDTH_PERIODS = 16
#: Kaiser window shape of that kernel [-] (8: stop band below -80 dB).
KAISER_BETA = 8.0
#: Kernel taps evaluated at once (bounds the memory of `bandlimited_interp`) [-].
_CHUNK_TAPS = 400_000


def bandlimited_interp(x, positions, cutoff: float, half_width: float,
                       beta: float = KAISER_BETA) -> np.ndarray:
    """
    Return x evaluated at fractional sample positions by windowed-sinc interpolation.

    y(u) = sum_n x[n] h(u - n) / sum_n h(u - n), h(d) = sinc(2 cutoff d) kaiser(d / half_width)
    over the taps |u - n| < half_width; samples outside 0..n-1 count as zero (extend the
    signal first, as `resample_record` does, to keep the ends). ``cutoff`` below 0.5 is the
    low-pass of a rate reduction: output samples spaced by s input samples need cutoff
    0.5 / s (and half_width scaled by s to keep the transition band).

    :param x: (n,) or (n, c) samples at the integer positions 0..n-1 (units kept).
    :param positions: (m,) positions to evaluate at [input samples].
    :param cutoff: -6 dB frequency of the kernel [cycles per input sample], in (0, 0.5].
    :param half_width: kernel half-width [input samples], >= 1.
    :param beta: Kaiser window shape [-].
    :return: (m,) or (m, c) values (units of x).
    """
    x = np.asarray(x, dtype=float)
    flat = x.ndim == 1
    x2 = x[:, None] if flat else x
    u = np.asarray(positions, dtype=float)
    if not 0.0 < cutoff <= 0.5 or half_width < 1.0:
        raise ValueError(f'cutoff must be in (0, 0.5] cycles per sample and half_width >= 1 '
                         f'sample, got {cutoff!r}, {half_width!r}')
    h = int(math.ceil(half_width))
    offsets = np.arange(-h + 1, h + 1)
    out = np.empty((u.size, x2.shape[1]))
    chunk = max(1, _CHUNK_TAPS // offsets.size)
    from scipy import special   # here: only a record at another rate is resampled
    norm = special.i0(beta)
    for s in range(0, u.size, chunk):
        uc = u[s:s + chunk]
        idx = np.floor(uc).astype(np.int64)[:, None] + offsets
        d = uc[:, None] - idx
        r = np.clip(1.0 - (d / half_width) ** 2, 0.0, None)
        w = np.sinc(2.0 * cutoff * d) * special.i0(beta * np.sqrt(r)) / norm
        w[r <= 0.0] = 0.0
        w /= w.sum(axis=1, keepdims=True)
        inside = (idx >= 0) & (idx < x2.shape[0])
        w[~inside] = 0.0
        out[s:s + chunk] = np.einsum('mk,mkc->mc', w, x2[np.clip(idx, 0, x2.shape[0] - 1)])
    return out[:, 0] if flat else out


def bandlimited_at(x, positions, step: float = 1.0) -> np.ndarray:
    """
    Return evenly spaced x band-limited and evaluated at fractional sample positions.

    The module docstring's kernel (`bandlimited_interp`) cut off at 0.5 / step cycles per
    sample, half-width HALF_WIDTH_PERIODS step samples; the ends extended by the line
    through the first and last sample (subtracted before, added back after), as
    resample_poly's ``padtype='line'``.

    :param x: (n,) or (n, c) samples at the positions 0..n-1 (units kept).
    :param positions: (m,) positions to evaluate at [input samples].
    :param step: output spacing [input samples]: above 1 a rate reduction by that factor
        (the cut-off at the output's Nyquist frequency), 1 (or less) an interpolation at the
        input's Nyquist frequency.
    :return: (m,) or (m, c) values (units of x).
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    step = max(1.0, float(step))
    u = np.asarray(positions, dtype=float)

    def line(frac):
        return x[0] + (x[-1] - x[0]) * (frac if x.ndim == 1 else frac[:, None])

    y = bandlimited_interp(x - line(np.linspace(0.0, 1.0, n)), u, 0.5 / step,
                           HALF_WIDTH_PERIODS * step)
    return y + line(np.clip(u / (n - 1), 0.0, 1.0))


def regrid(stamps, x, rate_hz):
    """
    Return (t [s], x on t): uneven samples band-limited onto the even grid t = k / rate_hz.

    Decision (issue 23): the samples are evenly spaced in their index (a synchronous record:
    evenly in shaft angle), so the band-limited interpolation of this module
    (`bandlimited_at`, the windowed sinc) runs on the index, at the fractional index of each
    grid time: a C2 cubic spline of index against stamp, monotone for increasing stamps
    whose steps change smoothly (`io.daq.uneven_time_base` checks it). At ``rate_hz`` >= 1 /
    the smallest step the grid is nowhere sparser than the samples: an interpolation, with no
    anti-alias filter needed. Content is band-limited in the index: in orders for a
    synchronous record (32 samples per revolution carry up to 16X).

    :param stamps: (n,) increasing sample times [s].
    :param x: (n,) or (n, c) samples (units kept).
    :param rate_hz: the even grid's rate [Hz]; t runs from 0 (= stamps[0]) to at most
        stamps[-1] - stamps[0].
    """
    from scipy.interpolate import CubicSpline

    rel = np.asarray(stamps, dtype=float) - float(stamps[0])
    t = np.arange(int(math.floor(rel[-1] * rate_hz * (1.0 + 1e-12))) + 1) / rate_hz
    index = np.clip(CubicSpline(rel, np.arange(rel.size, dtype=float))(t), 0.0, rel.size - 1)
    return t, bandlimited_at(x, index, 1.0)


def rate_ratio(rate_in_hz: float, rate_out_hz: float) -> tuple[int, int]:
    """
    Return (up, down), the smallest integers with rate_out / rate_in = up / down.

    :raises ValueError: rates not positive, or no ratio with terms <= MAX_RATIO_TERM within
        1e-9 (relative) of rate_out / rate_in.
    """
    if not (rate_in_hz > 0 and rate_out_hz > 0):
        raise ValueError(f'sample rates must be > 0 Hz, got {rate_in_hz!r} -> {rate_out_hz!r}')
    exact = rate_out_hz / rate_in_hz
    frac = Fraction(exact).limit_denominator(MAX_RATIO_TERM)
    if frac.numerator > MAX_RATIO_TERM or abs(float(frac) - exact) > 1e-9 * exact:
        raise ValueError(f'cannot resample {rate_in_hz!r} Hz to {rate_out_hz!r} Hz: the ratio '
                         f'is not a fraction up/down with terms <= {MAX_RATIO_TERM}')
    return frac.numerator, frac.denominator


def record_rate_hz(record: RigRecord) -> float:
    """
    Return the sample rate [Hz] of an evenly spaced record.

    :raises ValueError: fewer than two samples, or steps that depart from the median step by
        more than STEP_TOLERANCE (a gap or uneven sampling), naming the first one.
    """
    if len(record) < 2:
        raise ValueError(f'record of {len(record)} samples has no sample rate')
    steps = np.diff(record.t_s)
    dt = float(np.median(steps))
    bad = np.abs(steps - dt) > STEP_TOLERANCE * dt
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f'record has a gap or uneven step of {float(steps[i])!r} s after t = '
                         f'{float(record.t_s[i])!r} s (sample period {dt!r} s): the observers '
                         'need evenly spaced samples; analyze the parts separately')
    # the mean step over the record is the rate to the precision of the time stamps
    return float((len(record) - 1) / (record.t_s[-1] - record.t_s[0]))


def resample_record(record: RigRecord, rate_hz: float) -> RigRecord:
    """
    Return `record` at `rate_hz` (anti-alias filtered; see the module docstring).

    A record already at `rate_hz` (within 1e-6) is returned unchanged.

    :param record: evenly spaced `RigRecord`.
    :param rate_hz: output sample rate [Hz].
    :raises ValueError: uneven record, or a record that gives fewer than two samples.
    """
    rate_in = record_rate_hz(record)
    if abs(rate_in - rate_hz) <= 1e-6 * rate_hz:
        return record
    try:
        up, down = rate_ratio(rate_in, rate_hz)
    except ValueError:   # no small fraction: the windowed sinc at the output times
        up = down = None
    if up is not None:
        from scipy import signal   # here: 0.4-0.6 s of import that on-rate records skip
        probes = signal.resample_poly(record.probes_m, up, down, axis=0, padtype='line')
        force = signal.resample_poly(record.amb_force_n, up, down, axis=0, padtype='line')
        n_out = probes.shape[0]
    else:
        n_out = int(math.floor((len(record) - 1) * rate_hz / rate_in)) + 1
    t_out = record.t_s[0] + np.arange(n_out) / rate_hz
    keep = np.nonzero(t_out <= record.t_s[-1] + 1e-9 / rate_hz)[0]   # within the input span
    if keep.size < 2:
        raise ValueError(f'record of {len(record)} samples at {rate_in:g} Hz is too short to '
                         f'resample to {rate_hz:g} Hz')
    t_new = t_out[keep]
    if up is None:
        both = bandlimited_at(np.hstack([record.probes_m, record.amb_force_n]),
                              (t_new - record.t_s[0]) * rate_in, rate_in / rate_hz)
        probes, force = both[:, :record.probes_m.shape[1]], both[:, record.probes_m.shape[1]:]
        keep = slice(None)
    return RigRecord(
        t_s=t_new,
        probes_m=np.ascontiguousarray(probes[keep]),
        amb_force_n=np.ascontiguousarray(force[keep]),
        shaft_angle_rad=np.interp(t_new, record.t_s, record.shaft_angle_rad),
        shaft_speed_rad_s=np.interp(t_new, record.t_s, record.shaft_speed_rad_s))


def at_rate(record: RigRecord, rate_hz: float) -> tuple:
    """
    Return (`record` at `rate_hz` [Hz], the record's own rate [Hz]).

    :raises ValueError: gapped or uneven sample times, or too short a record.
    """
    rate_in = record_rate_hz(record)   # raises on a gap or uneven step
    return resample_record(record, rate_hz), rate_in
