# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The judge: complete bank windows in, window verdicts and the record verdict out. No ROS.

The one place where the monitor decides, for the live localiser (`nodes/localiser.py` only
decodes, joins and publishes), `analyze`, `report`, `calibrate`'s online twin and every
benchmark. `Judge.add` takes the bank's complete windows (`Indicators` over every candidate)
in order and returns a `WindowVerdict` per window:

1. **Gating**: a window over samples of a rig channel that was NOT OK
   (`core.monitor.health`: dead, clipped or out-of-range probe, implausible force or speed,
   shaft angle inconsistent with the speed; `Indicators.not_ok`, reason 'channels y3, y4
   NOT OK: dead (flat)'), whose indicators are not finite, whose mean speed lies outside the
   speeds the observers are valid at (`SpeedGate`: the schedule's range, or
   ``judge.speed_tolerance`` of the design speed without one), or outside the speeds a
   transient baseline was learned over, is *not judged*: no detection, no location, the
   reason stated. It breaks the ERROR streak and restarts the location's evidence (a gap in
   what was judged).
2. **Detection** in the judge's mode (``mode``):
   - ``absolute``: no baseline; the bank chi-square detector with the configured probe noise
     and the localiser of ``localiser.method``, both at the first judged window's speed
     (runout or asymmetry alarm it);
   - ``learning``: the first ``learn_s`` seconds of judged windows (of the rig clock) are the
     healthy machine's; their probe coefficients are kept, no verdict is given; then
     `learn()` (seconds of Monte Carlo: the node runs it in a thread) learns the baseline
     exactly as ``calibrate`` does and saves it;
   - ``monitoring``: change against the baseline (`change.ChangeMonitor`, or
     `transient.TransientMonitor` for a transient baseline). Windows that arrive while
     `learn()` runs are kept and judged as soon as it has finished.
3. **The ERROR rule**: ``judge.danger_windows`` consecutive detected windows raise ERROR;
   only an ERROR window carries the located element and position (a single window exceeds
   its threshold at the false-alarm rate: persistence is what a user acts on).

**Restart** (`state`, `restore`; the file around it: `core.monitor.persist`): a judge's
state (mode, streak, the location's evidence, the learning windows, a baseline learned
online, the detector's speed) is plain JSON; a judge of the same configuration restored from
it gives the verdicts the original would have given on the same windows. The windows missed
while a localiser was down do not restart the location's evidence (the machine did not
change in the seconds of a restart; the state's age is bounded, `persist`); a window before
the last one judged (a replay, a rig restarted) does, as without a restart.

`RecordVerdict` sums a record's window verdicts up into the one verdict every command
reports: detected when some window raised ERROR, the location of the last ERROR window, the
time of the first.
"""

from dataclasses import dataclass
from dataclasses import field
import threading
import typing

import numpy as np

from rotor_crack_monitor.core.model.crackable import crackable_elements
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import persist
from rotor_crack_monitor.core.monitor import transient
from rotor_crack_monitor.core.monitor.health import faults_text
from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
from rotor_crack_monitor.core.monitor.localise import build_localiser
from rotor_crack_monitor.core.monitor.location import Location
from rotor_crack_monitor.core.monitor.speed_grid import in_speed_range

MODES = ('absolute', 'learning', 'monitoring')
LEVELS = ('OK', 'WARN', 'ERROR', 'NOT_JUDGED')
TWO_PI = 2.0 * np.pi


class SpeedGate:
    """
    Whether a speed lies where the observers are valid; the reason when it does not.

    With a speed schedule (``schedule.speed_range_hz``) its range; without one, within
    `tolerance` (default ``judge.speed_tolerance``) of the design speed: the observers and the
    noise model are designed at one speed.
    """

    def __init__(self, monitor, design_speed_rad_s: float, tolerance: float = None):
        """Keep the schedule and the design speed [rad/s]."""
        self.schedule = monitor.schedule
        self.design_speed_rad_s = float(design_speed_rad_s)
        self.tolerance = float(monitor.judge.speed_tolerance if tolerance is None
                               else tolerance)

    def reason(self, speed_rad_s: float) -> str:
        """Why a speed [rad/s] is outside the valid range ('' inside)."""
        speed = float(speed_rad_s)
        if self.schedule.enabled:
            if in_speed_range(self.schedule, speed):
                return ''
            low, high = self.schedule.speed_range_hz
            return (f'shaft speed {speed / TWO_PI:.3f} Hz outside the speed range '
                    f'{low:.4f}..{high:.4f} Hz of the observers (monitor '
                    'schedule.speed_range_hz)')
        design = self.design_speed_rad_s
        if abs(speed - design) <= self.tolerance * abs(design):
            return ''
        return (f'shaft speed {speed / TWO_PI:.3f} Hz departs from the design speed '
                f'{design / TWO_PI:.3f} Hz by more than {100 * self.tolerance:.3g} % '
                '(judge.speed_tolerance)')


@dataclass
class WindowVerdict:
    """
    One window, judged or not: detection, statistic, level and (at ERROR) the location.

    ``level``: 'OK' (not detected), 'WARN' (detected, fewer than danger_windows in a row),
    'ERROR' (danger_windows in a row: ``element`` and ``position_m`` are published) or
    'NOT_JUDGED' (``reason`` says why). ``location`` is the localiser's result for the
    window (scores, confidence; None when not judged); ``statistic`` [-] the alarm
    statistic (nan when not judged) against ``threshold`` [-]; ``streak`` the consecutive
    detected windows ending here [-].
    """

    t_start_s: float
    t_end_s: float
    speed_rad_s: float
    judged: bool
    detected: bool
    statistic: float
    threshold: float
    streak: int
    level: str
    location: typing.Optional[Location] = None
    reason: str = ''
    statistics: dict = field(default_factory=dict)

    @property
    def error(self) -> bool:
        """Whether this window is in ERROR (the location is published)."""
        return self.level == 'ERROR'

    @property
    def element(self) -> typing.Optional[int]:
        """Return the element published at ERROR (1-based), else None."""
        return self.location.element if self.error and self.location is not None else None

    @property
    def position_m(self) -> typing.Optional[float]:
        """The published position [m] at ERROR, else None."""
        return float(self.location.position_m) if self.element is not None else None

    @property
    def changes(self) -> list:
        """
        Return what a nuisance explains in this window, as text ('probe y3 gain +3.1 %').

        The probe gains beyond `change.GAIN_CHANGE_SE` standard errors, the coupling's 2X
        force and the 1X change beyond the same tail (`change.nuisance_changes`), against a
        baseline whether or not they are nuisances of the statistics; [] when not judged.
        The one wording of ``analyze --json`` (``baseline.changes``), the report and the
        localiser's /diagnostics.
        """
        return change.nuisance_changes(self.statistics)

    def row(self) -> dict:
        """Return the window's row of the record table (JSON-ready; SI units in the keys)."""
        loc = self.location
        return {'t_start_s': self.t_start_s, 't_end_s': self.t_end_s,
                'speed_hz': self.speed_rad_s / TWO_PI, 'judged': self.judged,
                'statistic': self.statistic, 'threshold': self.threshold,
                'detected': self.detected, 'level': self.level, 'element': self.element,
                'position_m': self.position_m,
                'top_element': None if loc is None else loc.top_element,
                'confidence': None if loc is None else float(loc.confidence),
                'reason': self.reason}


class Judge:
    """
    Gating, detection, the ERROR rule and location of each complete window (module docstring).

    :param model: RotorModel; ``bank``: its ObserverBank (or scheduled bank);
        ``monitor``: MonitorConfig (its ``judge`` settings unless overridden here);
    :param rig: RigConfig (tied to a learned baseline).
    :param window_samples: na of the windows [-].
    :param baseline: a `LearnedBaseline` or `TransientBaseline` (monitoring from the start)
        or None.
    :param learn_s: learn the baseline from the first `learn_s` seconds [s] (0: do not).
    :param save_path: where `learn()` writes the learned baseline (None: not saved).
    :param danger_windows: ERROR after this many detected windows in a row [-] (None:
        ``monitor.judge.danger_windows``); ``speed_tolerance`` likewise (`SpeedGate`).
    :param matched: the bank's `MatchedLocaliser` if already designed (None: designed when
        first needed, `change.matched_localiser`).
    """

    def __init__(self, model, bank, monitor, rig, window_samples: int, baseline=None,
                 learn_s: float = 0.0, save_path=None, danger_windows: int = None,
                 speed_tolerance: float = None, matched=None):
        """Build the probe maps (`change.probe_map_speed`); the detectors at the first window."""
        if baseline is not None and learn_s > 0:
            raise ValueError('give a baseline or learn one (learn_baseline_s > 0), not both')
        self.model, self.bank, self.monitor, self.rig = model, bank, monitor, rig
        self.window_samples = int(window_samples)
        self.design_speed_rad_s = float(bank.designs[0].model.speed_rad_s)
        self.gate = SpeedGate(monitor, self.design_speed_rad_s, speed_tolerance)
        self.danger_windows = int(monitor.judge.danger_windows if danger_windows is None
                                  else danger_windows)
        self.probe_map = None   # only a baseline needs the probe coefficients (>= 6 candidates)
        if baseline is not None or learn_s > 0:
            self.probe_map = change.SpeedProbeMaps(bank, monitor.indicators.n_harmonics,
                                                   speed=monitor.change.probe_map_speed)
        self.learn_s = float(learn_s)
        self.learns_online = learn_s > 0   # the baseline is learned here (state keeps it)
        self.save_path = save_path
        self.baseline = baseline
        self.mode = 'monitoring' if baseline is not None else (
            'learning' if learn_s > 0 else 'absolute')
        self._learning_y, self._learning_t0, self._learning_t = [], None, None
        self._learning_speeds = []   # the learning windows' mean speeds [rad/s]
        self._backlog = []
        self.learn_error = None
        self._lock = threading.Lock()
        self._detector = self._localiser = self._change = None
        self._matched = matched
        self._last_judged_t = None   # end of the last judged window [s]
        self._detector_speed = None  # speed the absolute detector is designed at [rad/s]
        self._resumed = False        # restored, no window judged since (`restore`)
        self.streak = 0              # consecutive detected windows [-]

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
            speeds = np.array(self._learning_speeds)
            record_s = self.learned_s
        try:
            # its windows kept, so that `calibrate --extend` can grow it (learn.py, item 6)
            base = change.learn_for_monitor(
                y, self.monitor, self.rig, self._matched_localiser(), self.design_speed_rad_s,
                record_s, ('online learning',), speeds_rad_s=speeds,
                records=[baselines.CalibrationRecord('online learning', '', speeds, y)])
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
        """Take one complete window; return the `WindowVerdict`s now available (in order)."""
        reason = self._not_judged(ind)
        with self._lock:
            if self.mode == 'learning':
                if self.ready_to_learn:   # learn() is due or running: judge this one later
                    self._backlog.append(ind)
                    return []
                if reason:
                    return [self._verdict(ind, None, reason)]
                if self._learning_t0 is None:
                    self._learning_t0 = ind.t_end_s
                self._learning_t = ind.t_end_s
                self._learning_y.append(self.probe_map.probe_coefficients(ind))
                self._learning_speeds.append(float(ind.speed_rad_s))
                return []
            pending, self._backlog = self._backlog + [ind], []
        return [self._verdict(i, None if (r := self._not_judged(i)) else self._judge(i), r)
                for i in pending]

    def _not_judged(self, ind) -> str:
        """Why a window cannot be judged ('' when it can): gating, module docstring 1."""
        not_ok = getattr(ind, 'not_ok', ())
        if not_ok:
            return faults_text(not_ok)
        arrays = (ind.harmonics_x, ind.mean_x, ind.std_x, ind.mean_v, ind.std_v)
        if not all(np.isfinite(a).all() for a in arrays):
            return 'non-finite indicators'
        off = self.gate.reason(ind.speed_rad_s)
        if off:
            return off
        if isinstance(self.baseline, baselines.LearnedBaseline):
            return self.baseline.envelope_reason(ind.speed_rad_s,
                                                 self.monitor.change.envelope_margin)
        if isinstance(self.baseline, baselines.TransientBaseline) \
                and not self.baseline.in_range(ind.speed_rad_s):
            lo, hi = self.baseline.speed_range_hz
            return (f'shaft speed {abs(ind.speed_rad_s) / TWO_PI:.3f} Hz outside the speeds '
                    f'the transient baseline was learned over ({lo:.2f}-{hi:.2f} Hz)')
        return ''

    def _verdict(self, ind, judged, reason: str) -> WindowVerdict:
        """Return the verdict with the ERROR rule; `judged`: `_judge`'s result or None."""
        if judged is None:
            self.streak = 0
            self._last_judged_t = None   # the evidence restarts at the next judged window
            if self._change is not None:
                self._change.reset_evidence()
            return WindowVerdict(ind.t_start_s, ind.t_end_s, ind.speed_rad_s, False, False,
                                 float('nan'), float('nan'), 0, 'NOT_JUDGED', None, reason)
        detected, statistic, threshold, loc, stats = judged
        self.streak = self.streak + 1 if detected else 0
        level = ('ERROR' if self.streak >= self.danger_windows else 'WARN') if detected \
            else 'OK'
        return WindowVerdict(ind.t_start_s, ind.t_end_s, ind.speed_rad_s, True, bool(detected),
                             float(statistic), float(threshold), self.streak, level, loc, '',
                             stats)

    def _judge(self, ind) -> tuple:
        """Detect and locate one judged window: (detected, statistic, threshold, loc, stats)."""
        if self.mode == 'absolute':
            if self._detector is None:   # the noise model at the measured speed
                if self._detector_speed is None:   # (a resumed judge: the one it had)
                    self._detector_speed = float(ind.speed_rad_s)
                speed = self._detector_speed
                self._detector = HarmonicDetector(self.bank.designs, self.monitor.detector,
                                                  self.window_samples, speed)
                self._localiser = build_localiser(
                    self.model, self.bank, self.monitor.localiser,
                    self.monitor.detector.probe_noise_m, self.window_samples, speed,
                    crackable_elements(self.model.config, self.monitor.candidate_span))
            detected, stat = self._detector.detect(ind)
            loc = self._localiser.locate(ind, detected)
            return (detected, float(np.max(stat)), float(self._detector.threshold), loc,
                    {'chi2': np.asarray(stat, float)})
        if self._change is None:
            self._change = self._change_monitor()
        name = self.monitor.change.alarm_statistic
        # the location averages consecutive windows: a gap (restart, windows not judged) or
        # a jump back (replay) starts the average afresh; order-domain windows end a number
        # of revolutions apart, so their spacing in time follows the speed (a transient's
        # windows are consecutive when one starts before the last one ended)
        last, self._last_judged_t = self._last_judged_t, ind.t_end_s
        # resumed: the windows missed while down are no gap in the machine's data
        resumed, self._resumed = self._resumed and last is not None and last < ind.t_end_s, \
            False
        if isinstance(self.baseline, baselines.TransientBaseline):
            if last is not None and not resumed and not (ind.t_start_s <= last < ind.t_end_s):
                self._change.reset_evidence()
            detected, stats = self._change.detect(ind)
            loc = self._change.locate(ind, detected)
            keys = baselines.TRANSIENT_STATISTICS
        else:
            hop = self.monitor.indicators.hop_time_s(ind.speed_rad_s)
            if last is not None and not resumed and not (0.0 < ind.t_end_s - last < 1.5 * hop):
                self._change.reset_evidence()
            y = self.probe_map.probe_coefficients(ind)
            known_1x = self.probe_map.known_1x(self.model, ind.speed_rad_s)
            detected, stats = self._change.detect(y, ind.speed_rad_s, known_1x, ind.t_end_s)
            loc = self._change.locate(y, detected, ind.speed_rad_s)
            keys = baselines.STATISTICS
        return (detected, float(stats[name]), float(self._change.threshold), loc,
                {k: stats[k] for k in keys + ('glr_elements', 'probe_gain', 'probe_gain_se',
                                              'probe_gain_tracked', 'probe_gain_tracked_se',
                                              'coupling_force_n', 'coupling_wald',
                                              'onex_change', 'onex_wald')
                 if k in stats})

    # -- restart ----------------------------------------------------------------------------
    def state(self) -> dict:
        """
        Return the judge's state as plain JSON (module docstring, Restart).

        Keys: ``mode``, ``streak`` [-], ``last_judged_t_s`` [s] (None), ``detector_speed_rad_s``
        [rad/s] (None), ``learn_s`` [s], ``learn_error``, ``learning`` (``t0_s``, ``t_s`` [s],
        ``y``: the learning windows' probe coefficients (H, 2P) complex [m] as [re, im],
        ``speeds_rad_s``: their mean speeds [rad/s]),
        ``backlog`` (windows waiting for `learn()`), ``evidence`` (the location's windows:
        changes (H, 2P) complex [m], or chi-squares (n_el,) [-] against a transient
        baseline), ``gain_tracker`` (`change.GainTracker.state`, None without one) and
        ``learned_baseline`` (the baseline learned online, its file's dict without the
        calibration windows, ``records``, which only ``calibrate --extend`` reads, from the
        saved file).
        """
        with self._lock:
            evidence = [] if self._change is None else self._change.evidence
            tracker = getattr(self._change, 'gains', None)
            transient_kind = isinstance(self.baseline, baselines.TransientBaseline)
            return {
                'mode': self.mode, 'streak': int(self.streak),
                'last_judged_t_s': self._last_judged_t,
                'detector_speed_rad_s': self._detector_speed,
                'learn_s': self.learn_s, 'learn_error': self.learn_error,
                'learning': {'t0_s': self._learning_t0, 't_s': self._learning_t,
                             'y': [persist.complex_to_json(y) for y in self._learning_y],
                             'speeds_rad_s': list(self._learning_speeds)},
                'backlog': [persist.indicators_to_json(i) for i in self._backlog],
                'evidence': [np.asarray(e, float).tolist() if transient_kind
                             else persist.complex_to_json(e) for e in evidence],
                'gain_tracker': None if tracker is None else tracker.state(),
                # without its calibration windows: they are 1.8 MB per hour of learning and
                # the state is written with every window; the saved baseline keeps them
                'learned_baseline': ({**self.baseline.to_dict(), 'records': []}
                                     if self.learns_online and self.mode == 'monitoring'
                                     else None)}

    def restore(self, state: dict) -> None:
        """
        Resume the `state` of a judge of this configuration (a fresh judge, nothing added).

        Every value is checked before any is taken: a `persist.StateError` naming the first
        wrong one leaves the judge as it was.
        """
        if self._last_judged_t is not None or self.streak or self._learning_y:
            raise ValueError('restore a fresh judge only (this one has judged windows)')
        try:
            new = self._restored(state)
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, persist.StateError):
                raise
            raise persist.StateError(f'state: malformed judge state ({exc!r} missing or '
                                     'wrong)') from None
        evidence, tracker = new.pop('evidence'), new.pop('gain_tracker')
        with self._lock:
            for key, value in new.items():
                setattr(self, key, value)
            self._resumed = True
        if evidence or tracker:   # the change monitor now, so that it holds them
            self._change = self._change_monitor()
            self._change.restore_evidence(evidence)
            if tracker and self._change.gains is not None:
                self._change.gains.restore(tracker, self._change.n_probes)

    def _restored(self, state: dict) -> dict:
        """Check a `state` dict; return {attribute: value} to set and 'evidence'."""
        mode = state['mode']
        allowed = (('learning', 'monitoring') if self.learns_online else
                   ('monitoring',) if self.baseline is not None else ('absolute',))
        if mode not in allowed:
            raise persist.StateError(f'state: mode {mode!r}, this judge runs {allowed[0]!r}')
        streak = int(state['streak'])
        if streak < 0:
            raise persist.StateError(f'state: streak {streak} < 0')
        new = {'mode': mode, 'streak': streak,
               '_last_judged_t': _finite_or_none(state['last_judged_t_s'], 'last_judged_t_s'),
               '_detector_speed': _finite_or_none(state['detector_speed_rad_s'],
                                                  'detector_speed_rad_s')}
        baseline = self.baseline
        if self.learns_online:
            learn_s = float(state['learn_s'])
            if not learn_s >= self.learn_s:
                raise persist.StateError(f'state: learn_s {learn_s:g} s < the '
                                         f'{self.learn_s:g} s to learn')
            error = state['learn_error']
            new.update(learn_s=learn_s, learn_error=None if error is None else str(error))
            learned = state['learned_baseline']
            if mode == 'monitoring':
                if not isinstance(learned, dict):
                    raise persist.StateError('state: monitoring with no learned baseline')
                baseline = baselines.LearnedBaseline.from_dict(learned, 'state (learned '
                                                               'baseline)', self.monitor.health)
                baselines.check_configurations(baseline, 'state (learned baseline)',
                                               *baselines.fingerprint(self.rig, self.monitor))
                new['baseline'] = baseline
            else:
                h, p2 = self.probe_map.n_harmonics, self.probe_map.n_probes
                learning = state['learning']
                ys = [persist.complex_from_json(y, (h, p2), 'learning window')
                      for y in learning['y']]
                t0 = _finite_or_none(learning['t0_s'], 'learning t0_s')
                t1 = _finite_or_none(learning['t_s'], 'learning t_s')
                speeds = [_finite_or_none(v, 'learning speed') for v in learning['speeds_rad_s']]
                if (t0 is None) != (not ys) or (t1 is None) != (not ys) \
                        or len(speeds) != len(ys) or None in speeds:
                    raise persist.StateError('state: learning windows and times disagree')
                new.update(_learning_y=ys, _learning_t0=t0, _learning_t=t1,
                           _learning_speeds=speeds)
            c, h_ind = self.bank.n_candidates, self.monitor.indicators.n_harmonics
            new['_backlog'] = [persist.indicators_from_json(i, c, h_ind)
                               for i in state['backlog']]
        if mode != 'monitoring' and state['evidence']:
            raise persist.StateError(f'state: location evidence in mode {mode!r}')
        evidence = []
        if mode == 'monitoring':
            if isinstance(baseline, baselines.TransientBaseline):
                n_el = len(crackable_elements(self.model.config, self.monitor.candidate_span))
                evidence = [persist.real_from_json(e, (n_el,), 'evidence window')
                            for e in state['evidence']]
            else:
                shape = np.shape(baseline.reference)
                evidence = [persist.complex_from_json(e, shape, 'evidence window')
                            for e in state['evidence']]
        new['evidence'] = evidence
        # a state written before the tracker existed has none; checked here, taken in restore
        tracker = state.get('gain_tracker')
        if tracker is not None:
            if mode != 'monitoring' or isinstance(baseline, baselines.TransientBaseline):
                raise persist.StateError(f'state: a gain tracker in mode {mode!r} or against '
                                         'a transient baseline')
            try:
                change.GainTracker.checked_state(tracker, baseline.n_probes)
            except (KeyError, TypeError, ValueError) as exc:
                raise persist.StateError(f'state: {exc}') from None
        new['gain_tracker'] = tracker
        return new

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


def _finite_or_none(value, what: str):
    """Return a state's float (None stays None); StateError if not finite."""
    if value is None:
        return None
    value = float(value)
    if not np.isfinite(value):
        raise persist.StateError(f'state: {what} = {value} is not finite')
    return value


@dataclass
class RecordVerdict:
    """
    The verdict of a record: what the live localiser would have raised over it.

    ``detected``: some window raised ERROR (danger_windows consecutive detected windows);
    ``located_element`` / ``position_m`` [m] / ``confidence`` [-]: the location published
    at the last ERROR window (None when none); ``first_alarm_t_s`` [s]: the rig time (window
    end) of the first ERROR window (None when none); ``windows``: every `WindowVerdict`.
    """

    detected: bool
    located_element: typing.Optional[int]
    position_m: typing.Optional[float]
    confidence: typing.Optional[float]
    first_alarm_t_s: typing.Optional[float]
    windows: list

    @classmethod
    def of(cls, verdicts) -> 'RecordVerdict':
        """Sum up a record's `WindowVerdict`s (in order)."""
        verdicts = list(verdicts)
        errors = [v for v in verdicts if v.error]
        last = errors[-1] if errors else None
        return cls(detected=bool(errors),
                   located_element=None if last is None else last.element,
                   position_m=None if last is None else last.position_m,
                   confidence=None if last is None else float(last.location.confidence),
                   first_alarm_t_s=float(errors[0].t_end_s) if errors else None,
                   windows=verdicts)

    @property
    def judged_windows(self) -> int:
        """Windows judged [-] (the others were gated out; `WindowVerdict.reason`)."""
        return sum(v.judged for v in self.windows)

    @property
    def detected_windows(self) -> int:
        """Windows whose statistic exceeded the threshold [-]."""
        return sum(v.detected for v in self.windows)

    @property
    def error_windows(self) -> int:
        """Windows in ERROR [-]."""
        return sum(v.error for v in self.windows)

    @property
    def last_alarm(self) -> typing.Optional[WindowVerdict]:
        """The last ERROR window (its location is the record's), None when none."""
        errors = [v for v in self.windows if v.error]
        return errors[-1] if errors else None

    def not_judged_reasons(self) -> dict:
        """{reason: windows} of the windows not judged."""
        out = {}
        for v in self.windows:
            if not v.judged:
                out[v.reason] = out.get(v.reason, 0) + 1
        return out

    def to_dict(self) -> dict:
        """Return the verdict keys of ``analyze --json`` (docs/commands.md): JSON-ready."""
        return {'detected': self.detected, 'located_element': self.located_element,
                'position_m': self.position_m, 'confidence': self.confidence,
                'first_alarm_t_s': self.first_alarm_t_s, 'n_windows': len(self.windows),
                'judged_windows': self.judged_windows,
                'detected_windows': self.detected_windows,
                'error_windows': self.error_windows,
                'not_judged': self.not_judged_reasons(),
                'windows': [v.row() for v in self.windows]}
