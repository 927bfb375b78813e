# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Settings and grid of the speed-scheduled observer bank (`scheduled.py`)."""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import positive

INTERPOLATIONS = ('linear', 'nearest')


@dataclass(frozen=True)
class ScheduleSettings:
    """Speed range and grid of the scheduled observer bank (`monitor.yaml`, `schedule`)."""

    speed_range_hz: tuple[float, ...] = field(default=(), metadata={
        'doc': '[low, high] speed range [Hz] the observers are valid over; empty: scheduling '
               "off (one design at the rig's speed)"})
    speed_grid_step_hz: float = field(default=2.5, metadata=positive(
        'largest step between grid speeds [Hz]; the grid holds the anchor speed'))
    interpolation: str = field(default='linear', metadata={
        'doc': "'linear' (discrete matrices between grid speeds) or 'nearest' (switching)"})
    switch_hysteresis_hz: float = field(default=0.1, metadata={
        'min': 0.0, 'doc': "'nearest': speed past the midpoint before a switch [Hz]"})
    continuation_step_hz: float = field(default=0.25, metadata=positive(
        'largest speed step of the gain continuation from the anchor design [Hz]'))

    def __post_init__(self):
        """Check the ranges, the speed range and the choice."""
        check_fields(self)
        if self.interpolation not in INTERPOLATIONS:
            raise ConfigError(f'interpolation {self.interpolation!r}: use one of '
                              f'{INTERPOLATIONS}')
        r = self.speed_range_hz
        if r and not (len(r) == 2 and 0.0 <= r[0] <= r[1]):
            raise ConfigError(f'speed_range_hz {list(r)!r}: give [low, high] with '
                              f'0 <= low <= high [Hz], or [] for no scheduling')

    @property
    def enabled(self) -> bool:
        """Whether a speed range is configured."""
        return bool(self.speed_range_hz)


def speed_grid_hz(low_hz: float, high_hz: float, step_hz: float, anchor_hz: float):
    """
    Grid speeds [Hz] (sorted): the anchor + k step inside (low, high), and low and high.

    The anchor (the fixed design's speed) is a grid point when it lies in the range, so the
    scheduled bank at that speed is today's bank. Points closer than 1e-6 Hz are merged.
    """
    if high_hz - low_hz < 1e-6:
        return np.array([float(low_hz)])
    k_lo = int(np.floor((low_hz - anchor_hz) / step_hz))
    k_hi = int(np.ceil((high_hz - anchor_hz) / step_hz))
    inner = anchor_hz + step_hz * np.arange(k_lo, k_hi + 1)
    inner = inner[(inner > low_hz + 1e-6) & (inner < high_hz - 1e-6)]
    return np.concatenate([[float(low_hz)], inner, [float(high_hz)]])


def in_speed_range(schedule: ScheduleSettings, speed_rad_s) -> np.ndarray:
    """
    Whether speeds [rad/s] lie in a schedule's range (bool array), without designing a bank.

    The same test as `ScheduledObserverBank.in_range` (whose grid ends are the range ends):
    for a window's mean speed in the localiser, which needs no scheduled bank of its own.
    """
    if not schedule.enabled:
        raise ConfigError('in_speed_range needs schedule.speed_range_hz')
    low, high = schedule.speed_range_hz
    if high - low < 1e-6:   # speed_grid_hz's one-point grid
        high = low
    s = np.asarray(speed_rad_s, dtype=float)
    two_pi = 2.0 * np.pi
    return (s >= two_pi * low * (1 - 1e-12)) & (s <= two_pi * high * (1 + 1e-12))
