# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The localiser's decision logic, window by window: configured-noise, learning or monitoring.

`WindowJudge` takes the bank's complete windows (`Indicators` over every candidate) in order
and returns `Verdict`s. Its mode (``mode``):

- ``absolute``: no baseline; the bank chi-square detector with the configured probe noise
  and the localiser of ``localiser.method`` (today's monitor; runout or asymmetry alarm it);
- ``learning``: the first ``learn_s`` seconds of windows (of the rig clock, from the first
  window) are the healthy machine's; their probe coefficients are kept, no verdict is given;
  then `learn()` (seconds of Monte Carlo: the node runs it in a thread) learns the baseline
  exactly as ``calibrate`` does and saves it;
- ``monitoring``: change against the baseline (`change.ChangeMonitor`). Windows that arrive
  while `learn()` runs are kept and judged as soon as it has finished.
"""

from dataclasses import dataclass
import threading

import numpy as np

from rotor_crack_monitor.core.model.crackable import crackable_elements
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import transient
from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
from rotor_crack_monitor.core.monitor.localise import build_localiser
from rotor_crack_monitor.core.monitor.location import Location

MODES = ('absolute', 'learning', 'monitoring')
# consecutive detected windows that raise ERROR and publish a location (the localiser's
# `danger_windows` default; README, Alarm rate)
DANGER_WINDOWS = 5


@dataclass
class Verdict:
    """One judged window: detection, statistic against its threshold, location."""

    t_end_s: float
    detected: bool
    statistic_max: float
    threshold: float
    location: Location
    statistics: dict


class WindowJudge:
    """
    Detection and location of each complete bank window (module docstring).

    :param model: RotorModel; ``bank``: its ObserverBank; ``monitor``: MonitorConfig;
    :param rig: RigConfig (tied to a learned baseline).
    :param window_samples: na of the windows [-].
    :param baseline: a `LearnedBaseline` (monitoring from the start) or None.
    :param learn_s: learn the baseline from the first `learn_s` seconds [s] (0: do not).
    :param save_path: where `learn()` writes the learned baseline (None: not saved).
    """

    def __init__(self, model, bank, monitor, rig, window_samples: int, baseline=None,
                 learn_s: float = 0.0, save_path=None):
        """Build the probe map; the detectors are built at the first window's speed."""
        if baseline is not None and learn_s > 0:
            raise ValueError('give a baseline or learn one (learn_baseline_s > 0), not both')
        self.model, self.bank, self.monitor, self.rig = model, bank, monitor, rig
        self.window_samples = int(window_samples)
        self.design_speed_rad_s = float(bank.designs[0].model.speed_rad_s)
        self.probe_map = None   # only a baseline needs the probe coefficients (>= 6 candidates)
        if baseline is not None or learn_s > 0:
            self.probe_map = change.BankProbeMap(bank.designs, self.design_speed_rad_s,
                                                 monitor.indicators.n_harmonics)
        self.learn_s = float(learn_s)
        self.save_path = save_path
        self.baseline = baseline
        self.mode = 'monitoring' if baseline is not None else (
            'learning' if learn_s > 0 else 'absolute')
        self._learning_y, self._learning_t0, self._learning_t = [], None, None
        self._backlog = []
        self.learn_error = None
        self._lock = threading.Lock()
        self._detector = self._localiser = self._change = None
        self._matched = None
        self._last_judged_t = None   # end of the last judged window [s]

    # -- learning ---------------------------------------------------------------------------
    @property
    def learned_s(self) -> float:
        """Rig time covered by the learning windows so far [s]."""
        if self._learning_t0 is None:
            return 0.0
        return float(self._learning_t - self._learning_t0 + self.monitor.indicators.hop_s)

    @property
    def ready_to_learn(self) -> bool:
        """Whether enough windows have been collected and `learn()` should run now."""
        return self.mode == 'learning' and self.learned_s >= self.learn_s

    def _change_monitor(self):
        """Return the change monitor of the baseline's kind (constant speed or transient)."""
        if isinstance(self.baseline, baselines.TransientBaseline):
            maps = transient.SpeedMaps(self._matched_localiser(), self.bank,
                                       self.monitor.indicators.n_harmonics,
                                       self.monitor.transient.speed_resolution_hz)
            return transient.TransientMonitor(self.baseline, maps,
                                              self.monitor.detector.harmonics,
                                              self.monitor.change)
        return change.ChangeMonitor(self.baseline, self._matched_localiser(),
                                    self.monitor.detector.harmonics, self.monitor.change)

    def _judge_transient(self, ind) -> Verdict:
        """
        Judge a window against a transient baseline: at its speed, or not at all.

        A window outside the speeds the healthy passes covered is not judged (``judged`` 0
        in its statistics, never detected) and restarts the location's evidence, as does a
        gap (consecutive windows are `hop_revolutions` apart in the order domain, so the
        gap test is on the window start: it must not precede the last end).
        """
        mon = self._change
        name = self.monitor.change.alarm_statistic
        last, self._last_judged_t = self._last_judged_t, ind.t_end_s
        if last is not None and not (ind.t_start_s <= last < ind.t_end_s):
            mon.reset_evidence()
        if not mon.in_range(ind):
            mon.reset_evidence()
            loc = Location(None, float('nan'), mon.elements.copy(),
                           np.full(mon.elements.size, 1.0 / mon.elements.size), 0.0, False,
                           (), int(mon.elements[0]))
            return Verdict(ind.t_end_s, False, float('nan'), mon.threshold, loc,
                           {'judged': 0, 'glr': float('nan'), 'hotelling': float('nan')})
        detected, stats = mon.detect(ind)
        loc = mon.locate(ind, detected)
        return Verdict(ind.t_end_s, detected, float(stats[name]), mon.threshold, loc,
                       {'judged': 1, 'glr': stats['glr'], 'hotelling': stats['hotelling']})

    def _matched_localiser(self):
        if self._matched is None:
            self._matched = change.matched_localiser(self.model, self.bank.designs,
                                                     self.monitor, self.window_samples,
                                                     self.design_speed_rad_s)
        return self._matched

    def learn(self) -> bool:
        """
        Learn the baseline from the collected windows, save it, switch to monitoring.

        Return True on success. On a `BaselineError` (too few windows for the covariance)
        `learn_error` holds the reason, False is returned, and the judge collects more
        windows (the windows that arrived meanwhile included) before it is due again.
        """
        with self._lock:
            y = np.stack(self._learning_y)
            record_s = self.learned_s
        try:
            base = change.learn_for_monitor(y, self.monitor, self.rig, self._matched_localiser(),
                                            self.design_speed_rad_s, record_s,
                                            ('online learning',))
        except baselines.BaselineError as exc:
            with self._lock:
                self.learn_error = str(exc)
                self.learn_s = record_s + 10.0 * self.monitor.indicators.window_s
                backlog, self._backlog = self._backlog, []
            for ind in backlog:
                self.add(ind)
            return False
        if self.save_path is not None:
            base.save(self.save_path)
        with self._lock:
            self.baseline, self.learn_error = base, None
            self.mode = 'monitoring'
        return True

    # -- judging ----------------------------------------------------------------------------
    def add(self, ind) -> list:
        """Take one complete window; return the `Verdict`s now available (oldest first)."""
        with self._lock:
            if self.mode == 'learning':
                if self.ready_to_learn:   # learn() is due or running: judge this one later
                    self._backlog.append(ind)
                    return []
                if self._learning_t0 is None:
                    self._learning_t0 = ind.t_end_s
                self._learning_t = ind.t_end_s
                self._learning_y.append(self.probe_map.probe_coefficients(ind))
                return []
            pending, self._backlog = self._backlog + [ind], []
        return [self._judge(i) for i in pending]

    def _judge(self, ind) -> Verdict:
        if self.mode == 'absolute':
            if self._detector is None:   # the noise model at the measured speed
                self._detector = HarmonicDetector(self.bank.designs, self.monitor.detector,
                                                  self.window_samples, ind.speed_rad_s)
                self._localiser = build_localiser(
                    self.model, self.bank, self.monitor.localiser,
                    self.monitor.detector.probe_noise_m, self.window_samples, ind.speed_rad_s,
                    crackable_elements(self.model.config, self.monitor.candidate_span))
            detected, stat = self._detector.detect(ind)
            loc = self._localiser.locate(ind, detected)
            return Verdict(ind.t_end_s, detected, float(np.max(stat)),
                           float(self._detector.threshold), loc, {'chi2': float(np.max(stat))})
        if self._change is None:
            self._change = self._change_monitor()
        if isinstance(self.baseline, baselines.TransientBaseline):
            return self._judge_transient(ind)
        # the location averages consecutive windows: a gap (restart, invalid windows) or a
        # jump back (replay) starts the average afresh; order-domain windows end a number of
        # revolutions apart, so their spacing in time follows the speed
        hop = self.monitor.indicators.hop_time_s(ind.speed_rad_s)
        if self._last_judged_t is not None and not (
                0.0 < ind.t_end_s - self._last_judged_t < 1.5 * hop):
            self._change.reset_evidence()
        self._last_judged_t = ind.t_end_s
        y = self.probe_map.probe_coefficients(ind)
        detected, stats = self._change.detect(y)
        loc = self._change.locate(y, detected)
        name = self.monitor.change.alarm_statistic
        return Verdict(ind.t_end_s, detected, float(stats[name]), self._change.threshold, loc,
                       {k: stats[k] for k in baselines.STATISTICS})


def persistent_verdicts(judge: WindowJudge, windows, danger_windows: int = DANGER_WINDOWS):
    """
    Judge `windows` (Indicators, in order) against the judge's baseline, with the ERROR rule.

    Yields (window, verdict, error) per window; ``error`` is True when the verdict completes
    `danger_windows` consecutive detected windows (the localiser's ERROR); a window not
    detected, or not judged, breaks the run. Offline use (`analyze`, `bench coastdown`).

    :raises ValueError: a judge without a baseline (learning gives no verdict per window).
    """
    if judge.mode != 'monitoring':
        raise ValueError(f'persistent_verdicts needs a judge with a baseline, not {judge.mode}')
    streak = 0
    for ind in windows:
        for verdict in judge.add(ind):   # monitoring: one verdict per window
            streak = streak + 1 if verdict.detected else 0
            yield ind, verdict, streak >= danger_windows
