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
"""

from fractions import Fraction

import numpy as np
from scipy import signal

from rotor_crack_monitor.core.records import RigRecord

#: Largest numerator/denominator of the rate ratio [-] (25.6 kHz -> 1 kHz is 5/128).
MAX_RATIO_TERM = 10000
#: Relative tolerance on even sample spacing [-].
STEP_TOLERANCE = 1e-3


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
    :raises ValueError: uneven record, a rate ratio that is not a small fraction, or a record
        that gives fewer than two samples.
    """
    rate_in = record_rate_hz(record)
    if abs(rate_in - rate_hz) <= 1e-6 * rate_hz:
        return record
    up, down = rate_ratio(rate_in, rate_hz)
    probes = signal.resample_poly(record.probes_m, up, down, axis=0, padtype='line')
    force = signal.resample_poly(record.amb_force_n, up, down, axis=0, padtype='line')
    t_out = record.t_s[0] + np.arange(probes.shape[0]) / rate_hz
    keep = np.nonzero(t_out <= record.t_s[-1] + 1e-9 / rate_hz)[0]   # within the input span
    if keep.size < 2:
        raise ValueError(f'record of {len(record)} samples at {rate_in:g} Hz is too short to '
                         f'resample to {rate_hz:g} Hz')
    t_new = t_out[keep]
    return RigRecord(
        t_s=t_new,
        probes_m=np.ascontiguousarray(probes[keep]),
        amb_force_n=np.ascontiguousarray(force[keep]),
        shaft_angle_rad=np.interp(t_new, record.t_s, record.shaft_angle_rad),
        shaft_speed_rad_s=np.interp(t_new, record.t_s, record.shaft_speed_rad_s))


def at_rate(record: RigRecord, rate_hz: float) -> tuple:
    """
    Return (`record` at `rate_hz` [Hz], the record's own rate [Hz]).

    :raises ValueError: gapped or uneven sample times, or a rate that cannot be resampled.
    """
    rate_in = record_rate_hz(record)   # raises on a gap or uneven step
    return resample_record(record, rate_hz), rate_in
