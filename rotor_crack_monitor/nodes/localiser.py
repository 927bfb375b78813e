# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`localiser`: aggregate every candidate's window indicators into a crack location.

Subscribes to `/crack_monitor/qNN/indicators` of each candidate. When all candidates have
reported the same window (same window end time), it runs the detector
(`core.monitor.indicators.HarmonicDetector`, chi-square on the 2X..4X coefficients of
x_hat_a) and the localiser (`core.monitor.localise.build_localiser`: the matched localiser by
default, the paper's as an option), and publishes one row on
`/crack_monitor/location` (`io.contract.location_channels`) and a status on `/diagnostics`:

- OK: no crack detected; WARN: crack detected in the latest window (alert);
- ERROR: detected in `danger_windows` consecutive windows (danger);
- STALE: some candidates have not reported for `stale_timeout_s` (named in the message); the
  location is not updated from an incomplete bank, never guessed. A candidate that reports
  again (an observer restarted) is matched by window end time: its windows lie on the rig
  clock's hop_s grid, so the bank is complete again after the restarted observer's settling
  and first window.

Bad input is rejected, counted and named (WARN in the period it happened, unless STALE):
indicator messages that break the contract or carry another column layout, non-finite window
times, and windows whose measured speed departs from the design speed by more than
`speed_tolerance` (the detector's noise model and the observers are designed at one speed:
such windows are not located rather than located wrongly).
"""

import time

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.monitor import bank as bank_mod
from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.localise import build_localiser
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.observer import CONFIG_PARAMS
from rotor_crack_monitor.nodes.observer import SharedModels

MAX_PENDING_WINDOWS = 20  # incomplete windows kept while waiting for late candidates [-]

PARAMS = CONFIG_PARAMS + (
    common.Param('candidates', [0], 'candidate nodes to expect; [0]: as observer_bank',
                 read_only=True),
    common.Param('stale_timeout_s', 5.0, 'a candidate silent this long is STALE [s]',
                 0.1, 3600.0),
    common.Param('danger_windows', 3, 'consecutive detections that raise ERROR [-]', 1, 1000),
    common.Param('speed_tolerance', 0.05, 'relative departure of the measured speed of a '
                 'window from the design speed beyond which it is not located [-]', 0.0, 10.0),
)


class Localiser(Node):
    """Crack location from the bank's indicators; see the module docstring."""

    def __init__(self, **kwargs):
        """Declare parameters, design the bank (for the detector), subscribe to indicators."""
        super().__init__('localiser', **kwargs)
        p = common.declare_parameters(self, PARAMS)
        shared = SharedModels(p['rig_config'], p['monitor_config'])
        self.monitor = shared.monitor
        candidates = [q for q in p['candidates'] if q] or list(shared.monitor.candidates) or \
            list(range(1, shared.rig.shaft.n_elements + 1))
        self.bank = bank_mod.ObserverBank(shared.model, candidates, self.monitor.auxiliary,
                                          self.monitor.observer, reduced=shared.reduced)
        self.candidates = [int(q) for q in self.bank.candidates]
        self.design_speed_rad_s = float(self.bank.designs[0].model.speed_rad_s)
        self._expected = contract.indicator_channels(self.monitor.indicators.n_harmonics)
        self.rejected = 0
        self.off_speed_windows = 0
        self._problems = []   # problems since the last diagnostics message
        self._model = shared.model
        self.localiser = None  # built with the detector, at the first window's speed
        self._window_samples = int(round(self.monitor.indicators.window_s
                                         / self.bank.sample_period_s))
        self.detector = None  # built at the first window, at its measured speed
        self._channels = None
        self._pending = {}    # window end [s] -> {candidate: row}
        self._last_seen = dict.fromkeys(self.candidates)
        self._started = time.monotonic()
        self.location = None
        self.windows_located = 0
        self._consecutive = 0
        self._pub = self.create_publisher(Float64MultiArray, contract.LOCATION_NAME,
                                          common.status_qos())
        for q in self.candidates:
            self.create_subscription(
                Float64MultiArray, f'{contract.candidate_namespace(q)}/indicators',
                lambda msg, q=q: self._on_indicators(q, msg), common.status_qos())
        self._diagnostics = common.DiagnosticsPublisher(self)
        self.create_timer(1.0, self._publish_diagnostics)

    def _problem(self, text):
        self._problems.append(text)
        self.get_logger().warning(text, throttle_duration_sec=1.0)  # diagnostics count all

    def _on_indicators(self, q, msg):
        try:
            rows, channels = contract.decode_multiarray(msg)
            if tuple(channels) != self._expected:
                got = contract.format_channel_label(channels)
                want = contract.format_channel_label(self._expected)
                raise BlockDecodeError(f'channels {got!r}, expected {want!r}')
            if not np.isfinite(rows[:, :2]).all():
                raise BlockDecodeError('non-finite window time')
        except BlockDecodeError as exc:
            self.rejected += 1
            self._problem(f'q{q:02d}: rejected indicators: {exc}')
            return
        self._last_seen[q] = time.monotonic()
        for row in rows:
            self._pending.setdefault(float(row[0]), {})[q] = row
        for t_end in sorted(self._pending):
            if len(self._pending[t_end]) == len(self.candidates):
                self._locate(self._pending.pop(t_end))
        while len(self._pending) > MAX_PENDING_WINDOWS:
            self._pending.pop(min(self._pending))

    def _locate(self, rows_by_candidate):
        rows = np.stack([rows_by_candidate[q] for q in self.candidates])
        ind = contract.indicators_from_rows(rows, Indicators)
        tol = self.get_parameter('speed_tolerance').value
        if abs(ind.speed_rad_s - self.design_speed_rad_s) > tol * abs(self.design_speed_rad_s):
            self.off_speed_windows += 1
            self._problem(f'window ending at {ind.t_end_s:.3f} s not located: shaft speed '
                          f'{ind.speed_rad_s / (2 * np.pi):.3f} Hz departs from the design '
                          f'speed {self.design_speed_rad_s / (2 * np.pi):.3f} Hz by more than '
                          f'{100 * tol:.3g} %')
            return
        if not all(np.isfinite(v).all() for v in (ind.harmonics_x, ind.mean_x, ind.std_x)):
            self.rejected += 1
            self._problem(f'window ending at {ind.t_end_s:.3f} s not located: non-finite '
                          'indicators')
            return
        if self.detector is None:
            self.detector = HarmonicDetector(self.bank.designs, self.monitor.detector,
                                             self._window_samples, ind.speed_rad_s)
            self.localiser = build_localiser(self._model, self.bank, self.monitor.localiser,
                                             self.monitor.detector.probe_noise_m,
                                             self._window_samples, ind.speed_rad_s)
        detected, statistic = self.detector.detect(ind)
        loc = self.localiser.locate(ind, detected)
        self._consecutive = self._consecutive + 1 if detected else 0
        self.location, self.statistic = loc, statistic
        self.windows_located += 1
        row = [ind.t_end_s, float(detected), float(loc.element or 0),
               float(loc.position_m), float(loc.confidence), float(bool(loc.ambiguous)),
               float(np.max(statistic)), float(self.detector.threshold),
               *map(float, loc.scores)]
        if self._channels is None:  # scores are over the localiser's candidates
            self._channels = contract.location_channels(loc.candidates)
        self._pub.publish(common.block_message(np.array([row]), self._channels))

    def _stale(self) -> list:
        timeout = self.get_parameter('stale_timeout_s').value
        now = time.monotonic()
        return [q for q, seen in self._last_seen.items()
                if (seen if seen is not None else self._started) < now - timeout]

    def _publish_diagnostics(self):
        stale = self._stale()
        loc = self.location
        if stale:
            level = common.STALE
            message = f'no indicators from candidates {stale}'
        elif loc is None:
            level, message = common.OK, 'waiting for the first complete window'
        elif not loc.detected:
            level, message = common.OK, 'no crack detected'
        else:
            danger = self._consecutive >= self.get_parameter('danger_windows').value
            level = common.ERROR if danger else common.WARN
            message = (f'crack detected near element {loc.element} '
                       f'(z = {loc.position_m:.3f} m), confidence {loc.confidence:.2f}')
        if self._problems:
            level = max(level, common.WARN)
            more = len(self._problems) - 1
            message = (self._problems[-1] + (f' (and {more} more problems)' if more else '')
                       + f'; {message}')
        problems = ' | '.join(dict.fromkeys(self._problems))[:2000]   # distinct, in order
        self._problems = []
        values = {'windows located': self.windows_located,
                  'rejected indicator messages': self.rejected,
                  'off-speed windows': self.off_speed_windows,
                  'consecutive detections': self._consecutive,
                  'stale candidates': ','.join(map(str, stale)),
                  'problems this period': problems}
        if loc is not None:
            values.update({'located element': loc.element, 'position (m)': loc.position_m,
                           'confidence (-)': f'{loc.confidence:.3f}',
                           'statistic max (-)': f'{np.max(self.statistic):.4g}',
                           'threshold (-)': f'{self.detector.threshold:.4g}'})
        self._diagnostics.publish([common.diagnostic_status(self, level, message, values)])


def main(args=None):
    """Run the localiser until SIGINT/SIGTERM."""
    return common.run(lambda: [Localiser()], args)


if __name__ == '__main__':
    raise SystemExit(main())
