# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The monitor offline: the bank, its windows and the probe coefficients behind them.

One place where a `RigRecord` goes through the observer bank and the windowed indicators, as
the live graph does it (same `ObserverBank`, same `IndicatorAccumulator`), for `analyze`,
`calibrate` and the benchmarks.
"""

from dataclasses import dataclass

import numpy as np

from rotor_crack_monitor.core.monitor.bank import ObserverBank
from rotor_crack_monitor.core.monitor.change import BankProbeMap
from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
from rotor_crack_monitor.core.monitor.scheduled import build_bank


@dataclass
class OfflineMonitor:
    """
    A bank with its windowing, for records at the monitor's sample rate.

    Attributes: ``bank`` (ObserverBank; a ScheduledObserverBank when ``monitor.schedule``
    has a speed range), ``window_samples`` [-], ``sample_period_s`` [s],
    ``probe_map`` (BankProbeMap at the design speed; None for a bank of fewer candidates
    than the 2P probes of its P probe pairs, which it cannot be mapped back to).
    """

    bank: ObserverBank
    window_samples: int
    sample_period_s: float
    probe_map: BankProbeMap

    @classmethod
    def build(cls, model, monitor) -> 'OfflineMonitor':
        """Design the bank of `monitor` (MonitorConfig) on `model` (RotorModel)."""
        bank = build_bank(model, monitor)
        dt = bank.sample_period_s
        window = int(round(monitor.indicators.window_s / dt))
        pmap = None
        if len(bank.designs) >= bank.model.config.n_probes:
            pmap = BankProbeMap(bank.designs, float(bank.designs[0].model.speed_rad_s),
                                monitor.indicators.n_harmonics)
        return cls(bank, window, dt, pmap)

    def windows(self, record, monitor, detector: HarmonicDetector = None, progress=None,
                block_samples: int = 1000) -> list:
        """
        Run the bank over `record` from a fresh state; return its `WindowResult`s.

        :param progress: optional wrapper of the block iterator (e.g. `progress.progress`).
        """
        self.bank.reset()
        acc = IndicatorAccumulator(monitor.indicators, self.sample_period_s, detector)
        blocks = record.blocks(block_samples)
        if progress is not None:
            blocks = progress(blocks, -(-len(record) // block_samples))
        out = []
        for block in blocks:
            out += acc.update(self.bank.update(block))
        return out

    def probe_coefficients(self, windows) -> np.ndarray:
        """Return y (n, H, 2P) complex [m] of `WindowResult`s (`change.BankProbeMap`)."""
        if self.probe_map is None:
            n_probes = self.bank.model.config.n_probes
            raise ValueError(f'a baseline of {n_probes} probes needs >= {n_probes} candidates, '
                             f'the bank has {len(self.bank.designs)} (monitor.candidates)')
        return np.stack([self.probe_map.probe_coefficients(w.indicators) for w in windows])
