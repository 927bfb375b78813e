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
- ERROR: detected in `danger_windows` consecutive windows (danger); only then does the
  location row carry the element and position (0 and nan before): a single window exceeds
  its threshold at the false-alarm rate, the persistence rule is what a user acts on;
- STALE: some candidates have not reported for `stale_timeout_s` (named in the message); the
  location is not updated from an incomplete bank, never guessed. A candidate that reports
  again (an observer restarted) is matched by window end time: its windows lie on the rig
  clock's hop_s grid, so the bank is complete again after the restarted observer's settling
  and first window.

Baseline (`core.monitor.online.WindowJudge`): without one the detector is the bank chi-square
with the configured probe noise (`/diagnostics` says so: runout or asymmetry will alarm);
``baseline`` loads a learned one (`rotor-crack-monitor calibrate`, refused under another
rig or monitor configuration, exit 2); ``learn_baseline_s`` learns it from the first seconds
of a run the user declares healthy (in a thread: seconds of Monte Carlo), saves it to
``baseline_out`` and then monitors the change; the mode is on `/diagnostics`.

Bad input is rejected, counted and named (WARN in the period it happened, unless STALE):
indicator messages that break the contract or carry another column layout, non-finite window
times, and windows whose measured speed lies outside the speed range the observers are valid
over (`off-speed windows`: not located rather than located wrongly). The range: with a speed
schedule in the monitor config (`schedule.speed_range_hz`), the window's mean speed inside it
(as the observers' `bank.in_range`); without one, within `speed_tolerance` of the design
speed (the observers and the detector's noise model are designed at one speed).
"""

import datetime
from pathlib import Path
import threading
import time

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.monitor import bank as bank_mod
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import settings as settings_mod
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.online import DANGER_WINDOWS
from rotor_crack_monitor.core.monitor.online import WindowJudge
from rotor_crack_monitor.core.monitor.scheduled import ScheduledObserverBank
from rotor_crack_monitor.core.monitor.speed_grid import in_speed_range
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
    common.Param('danger_windows', DANGER_WINDOWS, 'consecutive detected windows that raise '
                 'ERROR and publish the location [-]', 1, 1000),
    common.Param('speed_tolerance', 0.05, 'without a speed schedule in the monitor config: '
                 'relative departure of the measured speed of a window from the design speed '
                 'beyond which it is not located [-]; with one, windows outside its '
                 'speed_range_hz are not located', 0.0, 10.0),
    common.Param('baseline', '', 'learned baseline file (`rotor-crack-monitor calibrate`): '
                 "detect and locate the change against it; '' = none", read_only=True),
    common.Param('learn_baseline_s', 0.0, 'learn the baseline from the first this many '
                 'seconds of windows (the run must be healthy), save it to baseline_out, then '
                 'monitor [s]; 0 = do not learn', 0.0, 1e6, read_only=True),
    common.Param('baseline_out', '', "file the learned baseline is saved to; '' = "
                 'baseline_<UTC time>.json in the working directory (never overwritten)',
                 read_only=True),
)


class Localiser(Node):
    """Crack location from the bank's indicators; see the module docstring."""

    def __init__(self, **kwargs):
        """Declare parameters, design the bank (for the detector), subscribe to indicators."""
        super().__init__('localiser', **kwargs)
        p = common.declare_parameters(self, PARAMS)
        shared = SharedModels(p['rig_config'], p['monitor_config'])
        self.monitor = shared.monitor
        candidates = [q for q in p['candidates'] if q] or \
            list(settings_mod.monitor_candidates(shared.monitor, shared.rig))
        self.bank = bank_mod.ObserverBank(shared.model, candidates, self.monitor.auxiliary,
                                          self.monitor.observer, reduced=shared.reduced)
        self.candidates = [int(q) for q in self.bank.candidates]
        self.design_speed_rad_s = float(self.bank.designs[0].model.speed_rad_s)
        self._expected = contract.indicator_channels(self.monitor.indicators.n_harmonics)
        self.rejected = 0
        self.off_speed_windows = 0
        self._problems = []   # problems since the last diagnostics message
        self._window_samples = int(round(self.monitor.indicators.window_s
                                         / self.bank.sample_period_s))
        baseline = None
        if p['baseline']:
            if p['learn_baseline_s'] > 0:
                raise ValueError('localiser: give baseline or learn_baseline_s, not both')
            baseline = baselines.load_baseline(   # constant-speed or transient (file's kind)
                p['baseline'], *baselines.fingerprint(shared.rig, self.monitor))
        if isinstance(baseline, baselines.TransientBaseline):
            # windows are mapped back to the probes with the bank as the observers run it at
            # each window's speed: the scheduled designs (seconds of design at start-up)
            self.bank = ScheduledObserverBank(
                shared.model, self.candidates, self.monitor.auxiliary, self.monitor.observer,
                reduced=shared.reduced, schedule=self.monitor.schedule)
        save = None
        if p['learn_baseline_s'] > 0:
            stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
            save = Path(p['baseline_out'] or f'baseline_{stamp}.json')
            if save.exists():
                raise ValueError(f'localiser: baseline_out {save} exists (never overwritten)')
        self.judge = WindowJudge(shared.model, self.bank, self.monitor, shared.rig,
                                 self._window_samples, baseline, p['learn_baseline_s'], save)
        self._baseline_name = p['baseline'] or (str(save) if save else '')
        self._learner = None   # thread running judge.learn()
        self._channels = None
        self._pending = {}    # window end [s] -> {candidate: row}
        self._last_seen = dict.fromkeys(self.candidates)
        self._started = time.monotonic()
        self.location = None
        self.verdict = None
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
        off = self._off_speed(ind.speed_rad_s)
        if off:
            self.off_speed_windows += 1
            self._problem(f'window ending at {ind.t_end_s:.3f} s not located: {off}')
            return
        if not all(np.isfinite(v).all() for v in (ind.harmonics_x, ind.mean_x, ind.std_x)):
            self.rejected += 1
            self._problem(f'window ending at {ind.t_end_s:.3f} s not located: non-finite '
                          'indicators')
            return
        for verdict in self.judge.add(ind):
            self._publish(verdict)
        if self.judge.ready_to_learn and self._learner is None:
            self._learner = threading.Thread(target=self._learn, daemon=True)
            self._learner.start()

    def _off_speed(self, speed_rad_s) -> str:
        """Why a window speed [rad/s] is outside the observers' valid range ('' if inside)."""
        schedule = self.monitor.schedule
        if schedule.enabled:
            if in_speed_range(schedule, speed_rad_s):
                return ''
            low, high = schedule.speed_range_hz
            return (f'shaft speed {speed_rad_s / (2 * np.pi):.3f} Hz outside the speed range '
                    f'{low:.4f}..{high:.4f} Hz of the observers (monitor '
                    'schedule.speed_range_hz)')
        tol = self.get_parameter('speed_tolerance').value
        design = self.design_speed_rad_s
        if abs(speed_rad_s - design) <= tol * abs(design):
            return ''
        return (f'shaft speed {speed_rad_s / (2 * np.pi):.3f} Hz departs from the design speed '
                f'{design / (2 * np.pi):.3f} Hz by more than {100 * tol:.3g} %')

    def _learn(self):
        ok = self.judge.learn()
        self._learner = None
        if ok:
            self.get_logger().info(f'baseline learned from {self.judge.learned_s:.0f} s and '
                                   f'saved to {self.judge.save_path}; monitoring')
        else:
            self._problem(f'baseline not learned yet: {self.judge.learn_error}')

    def _publish(self, verdict):
        loc = verdict.location
        self._consecutive = self._consecutive + 1 if verdict.detected else 0
        self.location, self.verdict = loc, verdict
        self.windows_located += 1
        # The location is published once the persistence rule confirms the detection: a
        # single window exceeds the threshold at the false-alarm rate (3.6 an hour at 1e-3),
        # danger_windows in a row is what a user acts on (README, Alarm rate).
        confirmed = self._consecutive >= self.get_parameter('danger_windows').value
        element = float(loc.element or 0) if confirmed else 0.0
        position = float(loc.position_m) if confirmed else float('nan')
        row = [verdict.t_end_s, float(verdict.detected), element, position,
               float(loc.confidence), float(bool(loc.ambiguous)),
               verdict.statistic_max, verdict.threshold, *map(float, loc.scores)]
        if self._channels is None:  # scores are over the localiser's candidates
            self._channels = contract.location_channels(loc.candidates)
        self._pub.publish(common.block_message(np.array([row]), self._channels))

    def _mode_text(self) -> str:
        judge = self.judge
        if judge.mode == 'absolute':
            return ('no baseline: thresholds from the configured probe noise '
                    f'({self.monitor.detector.probe_noise_m:g} m); runout, shaft asymmetry or '
                    'misalignment will raise alarms')
        if judge.mode == 'learning':
            text = (f'learning the baseline: {judge.learned_s:.0f} of {judge.learn_s:.0f} s '
                    'of healthy windows')
            return text + (f' ({judge.learn_error})' if judge.learn_error else '')
        return f'monitoring against the baseline {self._baseline_name}'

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
        elif self.judge.mode == 'learning':
            level, message = common.OK, self._mode_text()
        elif loc is None:
            level, message = common.OK, 'waiting for the first complete window'
        elif not loc.detected:
            level, message = common.OK, 'no crack detected'
        else:
            need = self.get_parameter('danger_windows').value
            if self._consecutive >= need:
                level = common.ERROR
                message = (f'crack detected near element {loc.element} '
                           f'(z = {loc.position_m:.3f} m), confidence {loc.confidence:.2f}')
            else:
                level = common.WARN
                message = (f'change detected in {self._consecutive} consecutive windows (the '
                           f'location is published after {need})')
        if self.judge.mode == 'absolute' and not stale:
            message += f' ({self._mode_text()})'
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
                  'problems this period': problems,
                  'mode': self.judge.mode, 'baseline': self._mode_text()}
        if loc is not None:
            values.update({'located element': loc.element, 'position (m)': loc.position_m,
                           'confidence (-)': f'{loc.confidence:.3f}',
                           'statistic max (-)': f'{self.verdict.statistic_max:.4g}',
                           'threshold (-)': f'{self.verdict.threshold:.4g}'})
        self._diagnostics.publish([common.diagnostic_status(self, level, message, values)])


def main(args=None):
    """Run the localiser until SIGINT/SIGTERM."""
    return common.run(lambda: [Localiser()], args)


if __name__ == '__main__':
    raise SystemExit(main())
