# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`localiser`: aggregate every candidate's window indicators into a crack location.

Subscribes to `/crack_monitor/qNN/indicators` of each candidate, joins the rows of one window
(same window end time) into the bank's window (`core.monitor.stream.WindowJoiner`) and hands
it to the judge (`core.monitor.judge.Judge`: gating, detection, the ERROR rule, location: the
same code `analyze` runs offline). Each judged window gives one row on
`/crack_monitor/location` (`io.contract.location_channels`); the node's status on
`/diagnostics`:

- OK: no crack detected; WARN: crack detected in the latest window (alert);
- ERROR: detected in ``judge.danger_windows`` consecutive windows (danger); only then does
  the location row carry the element and position (0 and nan before);
- STALE: some candidates have not reported for `stale_timeout_s` (named in the message); the
  location is not updated from an incomplete bank, never guessed. A candidate that reports
  again (an observer restarted) is matched by window end time: its windows lie on the rig
  clock's hop_s grid, so the bank is complete again after the restarted observer's settling
  and first window.

Windows the judge does not judge (over samples of a rig channel NOT OK: the row's
``not_ok`` bit mask, docs/channel_health.md; non-finite indicators; a mean speed outside the
range the observers are valid over: the schedule's, or ``judge.speed_tolerance`` of the
design speed; outside a transient baseline's speeds) publish no row: they are counted and
named on `/diagnostics` (WARN "... not located: <reason>") and break the ERROR streak.

Baseline: without one the detector is the bank chi-square with the configured probe noise
(`/diagnostics` says so: runout or asymmetry will alarm); ``baseline`` loads a learned one
(`rotor-crack-monitor calibrate`, refused under another rig or monitor configuration, exit
2); ``learn_baseline_s`` learns it from the first seconds of a run the user declares healthy
(in a thread: seconds of Monte Carlo), saves it to ``baseline_out`` and then monitors the
change; the mode is on `/diagnostics`. A baseline file implausible or modified since
calibration (its content digest differs) is refused, exit 2; ``accept_modified_baseline``
loads a modified one, with a warning in the log and on `/diagnostics` (its values are checked
all the same). Indicator messages that break the contract or carry
another column layout, and non-finite window times, are rejected, counted and named.

Restart without loss (``state_file``): the judge's state (`Judge.state`: mode, ERROR streak,
the location's evidence windows, the learning windows and progress, a baseline learned
online) is written atomically to ``state_file`` after the windows are judged (every window,
or every ``state_period_s``, and at a clean stop; `core.monitor.persist`), and resumed at
start-up: a localiser killed in ERROR is in ERROR again at its first window after the
restart, not after ``danger_windows`` new ones. With ``state_period_s`` 0 the state is
written before the window's location row is published: what a subscriber saw is on disk. A
state file that is damaged, of another
machine (namespace) or configuration (rig, monitor, candidates, baseline), or older than
``state_max_age_s`` is refused with the reason in the log and a WARN on `/diagnostics`
(until ``danger_windows`` windows were located afresh), renamed ``<file>.refused-<UTC>``
(nothing is lost) and the node starts fresh.
"""

import dataclasses
import datetime
from pathlib import Path
import threading
import time
import warnings

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import health as health_mod
from rotor_crack_monitor.core.monitor import persist
from rotor_crack_monitor.core.monitor import scheduled
from rotor_crack_monitor.core.monitor import settings as settings_mod
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.judge import Judge
from rotor_crack_monitor.core.monitor.settings import MonitorConfig
from rotor_crack_monitor.core.monitor.stream import WindowJoiner
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.observer import CONFIG_PARAMS
from rotor_crack_monitor.nodes.observer import shared_models

PARAMS = CONFIG_PARAMS + (
    common.Param('candidates', [0], 'candidate nodes to expect; [0]: as observer_bank',
                 read_only=True),
    common.Param('stale_timeout_s', 5.0, 'a candidate silent this long is STALE [s]',
                 0.1, 3600.0),
    # the judge's settings, from the monitor config's schema; the sentinel default keeps
    # the monitor config's value (one override path: common.apply_parameters)
    common.Param.from_field(MonitorConfig, 'judge.danger_windows', name='danger_windows',
                            note='0 = the monitor config value', default=0, minimum=0,
                            unset=(0,), read_only=True),
    common.Param.from_field(MonitorConfig, 'judge.speed_tolerance', name='speed_tolerance',
                            note='< 0 = the monitor config value', default=-1.0, minimum=-1.0,
                            unset=(-1.0,), read_only=True),
    common.Param('baseline', '', 'learned baseline file (`rotor-crack-monitor calibrate`): '
                 "detect and locate the change against it; '' = none", read_only=True),
    common.Param('accept_modified_baseline', False, 'load the baseline file even though it '
                 'was modified since calibration (its content digest differs; refused '
                 'otherwise), with a warning; its values are checked all the same',
                 read_only=True),
    common.Param('learn_baseline_s', 0.0, 'learn the baseline from the first this many '
                 'seconds of windows (the run must be healthy), save it to baseline_out, then '
                 'monitor [s]; 0 = do not learn', 0.0, 1e6, read_only=True),
    common.Param('baseline_out', '', "file the learned baseline is saved to; '' = "
                 'baseline_<UTC time>.json in the working directory (never overwritten)',
                 read_only=True),
    common.Param('state_file', '', 'file the judge state (streak, location evidence, '
                 'learning progress, learned baseline) is written to atomically and resumed '
                 "from at start-up; '' = none (a restart starts afresh)", read_only=True),
    common.Param('state_period_s', 0.0, 'write the state file at most this often [s]; 0 = '
                 'after every window, before its location row is published (a long '
                 'learn_baseline_s makes each write larger: ~1 kB per learning window)',
                 0.0, 3600.0, read_only=True),
    common.Param('state_max_age_s', 600.0, 'a state file written longer ago than this is not '
                 'resumed (its evidence is not the machine now) [s]', 1.0, 1e7,
                 read_only=True),
)


class Localiser(Node):
    """Crack location from the bank's indicators; see the module docstring."""

    def __init__(self, models: dict = None, known_elsewhere=(), **kwargs):
        """
        Declare parameters, design the bank (for the detector), subscribe to indicators.

        :param models: {files: SharedModels} shared by the machines of a process
            (`observer.shared_models`); None: the node's own.
        :param known_elsewhere: parameter names declared by other nodes of the process.
        :param kwargs: rclpy Node's (``namespace``: one machine's).
        """
        super().__init__('localiser', **kwargs)
        p = common.declare_parameters(self, PARAMS, known_elsewhere=known_elsewhere)
        shared = shared_models(models, p['rig_config'], p['monitor_config'])
        shared.watch_rig_info(self)
        self.monitor = common.apply_parameters(shared.monitor, PARAMS, p)
        candidates = [q for q in p['candidates'] if q] or \
            list(settings_mod.monitor_candidates(shared.monitor, shared.rig))
        # the bank the observers run (scheduled when the monitor has a speed range), as
        # offline: the judge maps windows back to the probes with its designs
        self.bank = scheduled.build_bank(
            shared.model, dataclasses.replace(self.monitor, candidates=tuple(candidates)),
            reduced=shared.reduced)
        self.candidates = [int(q) for q in self.bank.candidates]
        self.design_speed_rad_s = float(self.bank.designs[0].model.speed_rad_s)
        self._expected = contract.indicator_channels(self.monitor.indicators.n_harmonics)
        self._channel_names = health_mod.channel_names(shared.rig.n_probes,
                                                       shared.rig.n_force_pairs)
        self.rejected = 0
        self.off_speed_windows = 0   # windows not judged (off-speed, non-finite, NOT OK) [-]
        self.not_ok_windows = 0      # of which over samples of NOT OK channels [-]
        self._problems = []   # problems since the last diagnostics message
        self._window_samples = int(round(self.monitor.indicators.window_s
                                         / self.bank.sample_period_s))
        baseline = None
        self._baseline_note = ''   # the mode text's note on the baseline file
        if p['baseline']:
            if p['learn_baseline_s'] > 0:
                raise ValueError('localiser: give baseline or learn_baseline_s, not both')
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter('always')
                baseline = baselines.load_baseline(   # constant-speed or transient (its kind)
                    p['baseline'], *baselines.fingerprint(shared.rig, self.monitor),
                    self.monitor.health, p['accept_modified_baseline'])
            for w in caught:   # an accepted modified file, a file without a digest: said
                self.get_logger().warning(str(w.message))
                if issubclass(w.category, baselines.ModifiedBaselineWarning):
                    self._baseline_note = ' (modified since calibration, accepted)'
        self._state_path = Path(p['state_file']) if p['state_file'] else None
        self._state_period_s = p['state_period_s']
        self._identity = persist.identity(common.machine_id(self), shared.rig, self.monitor,
                                          self.candidates, baseline, p['learn_baseline_s'])
        loaded, refused = self._read_state(p['state_max_age_s'])
        save = None
        if p['learn_baseline_s'] > 0:
            stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
            save = Path(p['baseline_out'] or f'baseline_{stamp}.json')
            learned = loaded is not None and loaded.judge.get('mode') == 'monitoring'
            if save.exists() and not learned:   # resumed after learning: its own file
                raise ValueError(f'localiser: baseline_out {save} exists (never overwritten)')
        self.judge = Judge(shared.model, self.bank, self.monitor, shared.rig,
                           self._window_samples, baseline, p['learn_baseline_s'], save)
        self._state_written = time.monotonic()
        self._state_dirty = False
        self._state_text = 'off (no state_file)' if self._state_path is None else \
            f'fresh (no state file {self._state_path} yet)'
        self._state_warning = ''   # a refused state: WARN until evidence is back
        if loaded is not None:
            try:
                self.judge.restore(loaded.judge)
            except persist.StateError as exc:
                loaded, refused = None, str(exc)
        if refused:
            self._refuse_state(refused)
        elif loaded is not None:
            self._state_text = (f'resumed from {self._state_path} written {loaded.age_s:.1f} s '
                                f'ago ({loaded.written_utc}): mode {self.judge.mode}, '
                                f'{self.judge.streak} consecutive detections')
            self.get_logger().info(self._state_text)
        self._baseline_name = p['baseline'] or (str(save) if save else '')
        if loaded is not None and save is not None and self.judge.mode == 'monitoring':
            self._baseline_name = 'learned online (resumed from the state file)'
        self._learner = None   # thread running judge.learn()
        self._channels = None
        self._joiner = WindowJoiner(len(self.candidates))
        self._column = {q: j for j, q in enumerate(self.candidates)}
        self._last_seen = dict.fromkeys(self.candidates)
        self._started = time.monotonic()
        self.location = None
        self.verdict = None
        self.windows_located = 0
        self._pub = self.create_publisher(Float64MultiArray, contract.LOCATION_NAME,
                                          common.status_qos())
        for q in self.candidates:
            self.create_subscription(
                Float64MultiArray, f'{contract.candidate_namespace(q)}/indicators',
                lambda msg, q=q: self._on_indicators(q, msg), common.status_qos())
        self._diagnostics = common.DiagnosticsPublisher(self)
        self.create_timer(1.0, self._publish_diagnostics)
        if self.judge.ready_to_learn:   # resumed with the learning windows complete
            self._start_learning()

    # -- state file ---------------------------------------------------------------------------
    def _read_state(self, max_age_s: float):
        """Return (LoadedState or None, refusal reason or '') of the state file."""
        path = self._state_path
        if path is None:
            return None, ''
        for name in persist.remove_stale_temporaries(path):
            self.get_logger().info(f'removed {name}, left by a writer killed while writing')
        if not path.exists():
            return None, ''
        try:
            return persist.load_state(path, self._identity, max_age_s, time.time()), ''
        except persist.StateError as exc:
            return None, str(exc)

    def _refuse_state(self, reason: str):
        """Log a refused state file, keep it aside, start fresh with a WARN."""
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
        aside = self._state_path.with_name(f'{self._state_path.name}.refused-{stamp}')
        try:
            self._state_path.replace(aside)
            kept = f'kept as {aside}'
        except OSError as exc:
            kept = f'could not be kept aside ({exc.strerror}): it will be overwritten'
        self._state_warning = (f'state not resumed: {reason}; {kept}; starting fresh (an '
                               f'alarm needs {self.judge.danger_windows} new windows)')
        self._state_text = self._state_warning
        self.get_logger().warning(self._state_warning)

    def _save_state(self, force: bool = False):
        """Write the state file if due (`state_period_s`) or `force`; a failure is a problem."""
        if self._state_path is None or not (self._state_dirty or force):
            return
        now = time.monotonic()
        if not force and now - self._state_written < self._state_period_s:
            return
        self._state_dirty = False   # first: a learning that ends meanwhile marks it again
        try:
            persist.save_state(self._state_path, self._identity, self.judge.state(), time.time())
        except OSError as exc:
            self._state_dirty = True
            self._problem(f'state file {self._state_path} not written: {exc}')
            return
        self._state_written = now

    def close(self):
        """Write the state a last time (a clean stop; `common.spin_nodes` calls this)."""
        self._save_state(force=self._state_dirty)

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
            try:
                ind = contract.indicators_from_rows(row[None, :], Indicators,
                                                    self._channel_names)
            except BlockDecodeError as exc:
                self.rejected += 1
                self._problem(f'q{q:02d}: rejected indicators: {exc}')
                continue
            for window in self._joiner.add([self._column[q]], ind):
                self._judge(window)

    def _judge(self, ind):
        verdicts = self.judge.add(ind)
        self._state_dirty = True
        self._save_state()   # before publishing: what was published is on disk
        for verdict in verdicts:
            if verdict.judged:
                self._publish(verdict)
            else:
                self.off_speed_windows += 1
                self.not_ok_windows += ' NOT OK' in verdict.reason   # health.faults_text
                self._problem(f'window ending at {verdict.t_end_s:.3f} s not located: '
                              f'{verdict.reason}')
        if self.judge.ready_to_learn and self._learner is None:
            self._start_learning()

    def _start_learning(self):
        self._learner = threading.Thread(target=self._learn, daemon=True)
        self._learner.start()

    def _learn(self):
        ok = self.judge.learn()
        self._state_dirty = True   # written at the next window or diagnostics period
        self._learner = None
        if ok:
            self.get_logger().info(f'baseline learned from {self.judge.learned_s:.0f} s and '
                                   f'saved to {self.judge.save_path}; monitoring')
        else:
            self._problem(f'baseline not learned yet: {self.judge.learn_error}')

    def _publish(self, verdict):
        loc = verdict.location
        self.location, self.verdict = loc, verdict
        self.windows_located += 1
        # the element and position only at ERROR (the judge's rule): a single window exceeds
        # the threshold at the false-alarm rate (3.6 an hour at 1e-3), danger_windows in a
        # row is what a user acts on (docs/real_machines.md#alarm-rate)
        element = float(verdict.element or 0)
        position = float('nan') if verdict.position_m is None else verdict.position_m
        row = [verdict.t_end_s, float(verdict.detected), element, position,
               float(loc.confidence), float(bool(loc.ambiguous)),
               verdict.statistic, verdict.threshold, *map(float, loc.scores)]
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
        return f'monitoring against the baseline {self._baseline_name}{self._baseline_note}'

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
            if self.judge.streak:
                message += (f' (resumed with {self.judge.streak} consecutive detections: '
                            'ERROR at the next detected window)' if self.judge.streak
                            >= self.judge.danger_windows else
                            f' (resumed with {self.judge.streak} consecutive detections)')
        elif not loc.detected:
            level, message = common.OK, 'no crack detected'
        elif self.verdict.error:
            level = common.ERROR
            message = (f'crack detected near element {self.verdict.element} '
                       f'(z = {self.verdict.position_m:.3f} m), confidence '
                       f'{loc.confidence:.2f}')
        else:
            level = common.WARN
            message = (f'change detected in {self.verdict.streak} consecutive windows (the '
                       f'location is published after {self.judge.danger_windows})')
        if self.judge.mode == 'absolute' and not stale:
            message += f' ({self._mode_text()})'
        changes = [] if self.verdict is None or stale else self.verdict.changes
        if changes:   # what a nuisance explains: the things a vibration engineer asks next
            message += f'; explained by nuisances: {"; ".join(changes)}'
        if self._state_warning and self.windows_located >= self.judge.danger_windows:
            self._state_warning = ''   # fresh evidence is as good as resumed evidence now
        if self._state_warning:
            self._problems.append(self._state_warning)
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
                  'windows over NOT OK channels': self.not_ok_windows,
                  'consecutive detections': self.judge.streak,
                  'stale candidates': ','.join(map(str, stale)),
                  'problems this period': problems,
                  'mode': self.judge.mode, 'baseline': self._mode_text(),
                  'state': self._state_text,
                  'changes explained by nuisances': '; '.join(changes) or '-'}
        if loc is not None:
            values.update({'located element': loc.element, 'position (m)': loc.position_m,
                           'confidence (-)': f'{loc.confidence:.3f}',
                           'statistic max (-)': f'{self.verdict.statistic:.4g}',
                           'threshold (-)': f'{self.verdict.threshold:.4g}'})
        self._diagnostics.publish([common.diagnostic_status(self, level, message, values)])
        self._save_state()   # a period that elapsed without windows (learning finished)


def main(args=None):
    """Run the localiser until SIGINT/SIGTERM."""
    return common.run(lambda: [Localiser()], args)


if __name__ == '__main__':
    raise SystemExit(main())
