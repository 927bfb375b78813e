# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The rig's measured signals as arrays: what the rig publishes and what the observers read.

One `RigRecord` holds n consecutive samples of the three rig streams (probes, exciter
forces, shaft angle and speed) on a common time base. A block published on the topics is a
`RigRecord` of a few dozen samples; a bag read back is one long `RigRecord`.
"""

from dataclasses import dataclass

import numpy as np

from rotor_crack_monitor.core.model.config import ConfigError

# Highest shaft harmonic the crack indicators use (the detector's 2X..4X, MonitorConfig): the
# published samples must carry it below Nyquist, or 4X aliases onto a lower frequency
HIGHEST_HARMONIC = 4


@dataclass(frozen=True)
class RigRecord:
    """
    n samples of the rig's outputs, SI units.

    Attributes
    ----------
    t_s : (n,) sample times on the rig clock [s], strictly increasing
    probes_m : (n, 2 P) displacements y1..y{2P} [m] of P >= 1 probe pairs in config order;
        (y1, y2) = (x, y) at probe pair 1, ... (P = `RigConfig.n_probe_pairs`; (n, 6) on the
        paper rig)
    amb_force_n : (n, 2 P) exciter forces [Fx1, Fy1, Fx2, Fy2, ...] [N], one pair per
        exciter in config order (P = `RigConfig.n_force_pairs`; (n, 2) for the paper's AMB)
    shaft_angle_rad : (n,) shaft angle phi [rad], unwrapped (continuous)
    shaft_speed_rad_s : (n,) shaft speed Omega [rad/s]

    """

    t_s: np.ndarray
    probes_m: np.ndarray
    amb_force_n: np.ndarray
    shaft_angle_rad: np.ndarray
    shaft_speed_rad_s: np.ndarray

    def __post_init__(self):
        """Check that every array has n rows and the documented shape."""
        n = np.shape(self.t_s)[0] if np.ndim(self.t_s) == 1 else -1
        force = np.shape(self.amb_force_n)
        columns = 2 * max(1, force[1] // 2) if len(force) == 2 else 2   # (n, 2 P), P >= 1
        probes = np.shape(self.probes_m)
        n_probes = 2 * max(1, probes[1] // 2) if len(probes) == 2 else 2   # (n, 2 P), P >= 1
        shapes = {'t_s': (n,), 'probes_m': (n, n_probes), 'amb_force_n': (n, columns),
                  'shaft_angle_rad': (n,), 'shaft_speed_rad_s': (n,)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if n < 0 or np.shape(value) != shape:
                raise ValueError(f'RigRecord.{name}: shape {np.shape(value)}, expected '
                                 f'{shape} (n = number of samples'
                                 + {'amb_force_n': ', two columns per exciter)',
                                    'probes_m': ', two columns per probe pair)'}.get(name, ')'))

    def __len__(self) -> int:
        """Return the number of samples n."""
        return int(self.t_s.shape[0])

    @property
    def sample_period_s(self) -> float:
        """Return the median sample period [s] (nan for fewer than two samples)."""
        if len(self) < 2:
            return float('nan')
        return float(np.median(np.diff(self.t_s)))

    def samples(self, start: int, stop: int) -> 'RigRecord':
        """Return samples start..stop-1 as a new record (views, no copy)."""
        return RigRecord(self.t_s[start:stop], self.probes_m[start:stop],
                         self.amb_force_n[start:stop], self.shaft_angle_rad[start:stop],
                         self.shaft_speed_rad_s[start:stop])

    def blocks(self, block_size: int):
        """Yield consecutive records of `block_size` samples (the last may be shorter)."""
        if block_size < 1:
            raise ValueError(f'block_size must be >= 1, got {block_size}')
        for start in range(0, len(self), block_size):
            yield self.samples(start, min(start + block_size, len(self)))

    @staticmethod
    def concatenate(records) -> 'RigRecord':
        """Join consecutive records into one."""
        records = list(records)
        if not records:
            raise ValueError('no records to concatenate')
        return RigRecord(*(np.concatenate([getattr(r, name) for r in records])
                           for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad',
                                        'shaft_speed_rad_s')))

    @property
    def n_force_pairs(self) -> int:
        """Return the number P of exciter force pairs [Fx, Fy] in `amb_force_n`."""
        return int(self.amb_force_n.shape[1]) // 2

    @property
    def n_probe_pairs(self) -> int:
        """Return the number P of probe pairs in `probes_m` (y1..y{2P})."""
        return int(self.probes_m.shape[1]) // 2


def check_harmonics_sampled(sample_rate_hz: float, speed_hz: float,
                            key: str = 'sample_rate_hz') -> None:
    """
    Raise ConfigError naming `key` if `HIGHEST_HARMONIC` x speed_hz [Hz] is not below Nyquist.

    The crack indicators read the shaft harmonics up to `HIGHEST_HARMONIC` x the running speed
    from the samples; at or above sample_rate_hz / 2 a harmonic folds onto another frequency.
    """
    top_hz = HIGHEST_HARMONIC * speed_hz
    if not top_hz < 0.5 * sample_rate_hz:
        raise ConfigError(
            f'{key}: {sample_rate_hz:g} Hz puts {HIGHEST_HARMONIC}X of the running speed '
            f'{speed_hz:g} Hz ({top_hz:g} Hz) at or above the Nyquist frequency '
            f'{0.5 * sample_rate_hz:g} Hz; need {key} > {2.0 * top_hz:g} Hz')
