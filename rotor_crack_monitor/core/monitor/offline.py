# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The monitor offline: a record through the same stream, windows and judge as the live graph.

`OfflineMonitor.run` feeds a `RigRecord` block by block to `stream.BankStream` (gaps, speed
steps, non-finite restarts as the live observers handle them) and joins its windows as the
localiser receives them (`stream.WindowJoiner`); `analyze_record` then judges every window
with `judge.Judge`, exactly as the live localiser does, and returns an `Analysis`: the
record's `judge.RecordVerdict` and the details of the window it reports. `analyze`,
`report`, `calibrate` and the benchmarks run this code.
"""

from dataclasses import dataclass
from dataclasses import field
import typing

import numpy as np

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor.bank import BankOutput
from rotor_crack_monitor.core.monitor.bank import ObserverBank
from rotor_crack_monitor.core.monitor.change import SpeedProbeMaps
from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.judge import Judge
from rotor_crack_monitor.core.monitor.judge import RecordVerdict
from rotor_crack_monitor.core.monitor.resample import at_rate
from rotor_crack_monitor.core.monitor.scheduled import build_bank
from rotor_crack_monitor.core.monitor.stream import BankStream
from rotor_crack_monitor.core.monitor.stream import select_indicators
from rotor_crack_monitor.core.monitor.stream import WindowJoiner

NO_BASELINE_WARNING = (
    'no baseline: the thresholds come from the configured probe noise '
    '(detector.probe_noise_m = {noise:g} m) and assume a rotor with no 2X..4X of its own; probe '
    "runout, shaft asymmetry or misalignment will raise alarms. Learn the machine's baseline "
    'with `rotor-crack-monitor calibrate` and pass it with --baseline')
BLOCK_SAMPLES = 1000   # samples per block fed to the stream offline [-]


@dataclass
class OfflineRun:
    """
    A record through the bank: complete windows, the stream's events, optionally the outputs.

    ``windows``: `Indicators` of every complete bank window in order (``not_ok``: the
    channels NOT OK over its samples); ``events``: the stream's `StreamEvent`s (restarts);
    ``outputs``: the `BankOutput` of the whole record (the columns not finite zeroed) when
    asked for, else None; ``channels``: `health.ChannelHealth.summary` of the record (empty
    with the checks disabled).
    """

    windows: list
    events: list
    outputs: typing.Optional[BankOutput] = None
    channels: list = field(default_factory=list)


@dataclass
class OfflineMonitor:
    """
    A bank with its input stream and windowing, for records at the monitor's sample rate.

    Attributes: ``bank`` (ObserverBank; a ScheduledObserverBank when ``monitor.schedule``
    has a speed range), ``monitor`` (MonitorConfig), ``window_samples`` [-],
    ``sample_period_s`` [s], ``probe_map`` (`change.SpeedProbeMaps`: at the design speed or
    each window's own, as ``change.probe_map_speed`` says; None for a bank of fewer candidates
    than the 2P probes of its P probe pairs, which it cannot be mapped back to).
    """

    bank: ObserverBank
    monitor: object
    window_samples: int
    sample_period_s: float
    probe_map: SpeedProbeMaps
    model: object = None

    @classmethod
    def build(cls, model, monitor, bank=None) -> 'OfflineMonitor':
        """Design the bank of `monitor` (MonitorConfig) on `model` (RotorModel), or use `bank`."""
        bank = build_bank(model, monitor) if bank is None else bank
        dt = bank.sample_period_s
        window = int(round(monitor.indicators.window_s / dt))
        pmap = None
        if len(bank.designs) >= bank.model.config.n_probes:
            pmap = SpeedProbeMaps(bank, monitor.indicators.n_harmonics,
                                  speed=monitor.change.probe_map_speed)
        return cls(bank, monitor, window, dt, pmap, model)

    @property
    def design_speed_rad_s(self) -> float:
        """The bank's design (anchor) speed [rad/s]."""
        return float(self.bank.designs[0].model.speed_rad_s)

    def run(self, record, progress=None, keep_outputs: bool = False,
            block_samples: int = BLOCK_SAMPLES) -> OfflineRun:
        """
        Run the bank over `record` from a fresh state, as the live graph does.

        :param progress: optional wrapper of the block iterator (e.g. `progress.progress`).
        :param keep_outputs: keep the bank's outputs (x_hat_a, v_hat_a) of the whole record.
        """
        blocks = record.blocks(block_samples)
        if progress is not None:
            blocks = progress(blocks, -(-len(record) // block_samples))
        events, outputs, channels = [], [] if keep_outputs else None, []
        windows = list(self.iter_windows(blocks, events, outputs, channels=channels))
        out = BankOutput.concatenate(outputs) if outputs else None
        return OfflineRun(windows, events, out, channels)

    def iter_windows(self, records, events: list = None, outputs: list = None,
                     block_samples: int = BLOCK_SAMPLES, channels: list = None):
        """
        Yield the complete bank windows (`Indicators`) of consecutive `RigRecord` pieces.

        The bank starts from a fresh state; pieces longer than `block_samples` are cut into
        blocks of that length. The stream's events are appended to `events`, the bank's
        outputs to `outputs` and, once the pieces are exhausted, the channel health summary
        (`health.ChannelHealth.summary`) to `channels` (when given).
        """
        self.bank.reset()
        stream = BankStream(self.bank, self.monitor.indicators, self.monitor.stream,
                            self.monitor.health)
        joiner = WindowJoiner(self.bank.n_candidates)
        for piece in records:
            for block in (piece.blocks(block_samples) if len(piece) > block_samples
                          else (piece,)):
                step = stream.process(block)
                if events is not None:
                    events += step.events
                if outputs is not None:
                    outputs += [out for out, _finite in step.outputs]
                for w, columns in step.windows:
                    cols = np.flatnonzero(columns)
                    yield from joiner.add(cols, w.indicators if columns.all()
                                          else select_indicators(w.indicators, cols))
                for j, w in step.own_windows:
                    yield from joiner.add([j], w.indicators)
        if channels is not None and stream.health is not None:
            channels += stream.health.summary()

    def windows(self, record, progress=None) -> list:
        """Return every complete bank window of a record: `run(record).windows`."""
        return self.run(record, progress).windows

    def probe_coefficients(self, windows) -> np.ndarray:
        """Return y (n, H, 2P) complex [m] of windows (`Indicators`; `change.SpeedProbeMaps`)."""
        if self.probe_map is None:
            n_probes = self.bank.model.config.n_probes
            raise ValueError(f'a baseline of {n_probes} probes needs >= {n_probes} candidates, '
                             f'the bank has {len(self.bank.designs)} (monitor.candidates)')
        return np.stack([self.probe_map.probe_coefficients(w) for w in windows])

    def judge(self, rig=None, baseline=None, matched=None) -> Judge:
        """Return a fresh `Judge` of this bank (against `baseline`, or absolute)."""
        model = self.model if self.model is not None else build_model(rig)
        return Judge(model, self.bank, self.monitor, rig, self.window_samples, baseline,
                     matched=matched)


@dataclass
class Analysis:
    """
    What `analyze_record` found: the record's verdict and the window it reports.

    ``verdict``: `RecordVerdict`; ``reported``: the `WindowVerdict` whose location and
    statistics the result shows (the last ERROR window, else the last judged one, else the
    last window; None for a record without windows) with its ``indicators``;
    ``localiser`` (name), ``bank_candidates`` (c,), ``record_rate_hz`` and
    ``monitor_rate_hz`` [Hz], ``baseline`` (summary dict or None), ``warnings`` (str),
    ``events`` (the stream's restarts, str), ``channels`` (per rig channel: name, state
    'OK' or 'NOT OK' (at some time in the record), reasons, not_ok_s, first_not_ok_t_s,
    last_not_ok_t_s, not_ok_windows; `channel_summary`) and, when asked for, ``outputs``
    (BankOutput).
    For a report: ``record`` (the RigRecord at the monitor's rate), ``monitor``, ``rig``,
    ``model`` and ``info`` (the bag's metadata, when read from a bag).
    """

    verdict: RecordVerdict
    reported: object
    indicators: typing.Optional[Indicators]
    localiser: str
    bank_candidates: list
    record_rate_hz: float
    monitor_rate_hz: float
    baseline: typing.Optional[dict]
    warnings: list = field(default_factory=list)
    events: list = field(default_factory=list)
    channels: list = field(default_factory=list)
    outputs: typing.Optional[BankOutput] = None
    record: object = None
    monitor: object = None
    rig: object = None
    model: object = None
    info: dict = field(default_factory=dict)

    @property
    def detected(self) -> bool:
        """Whether the record raised ERROR (the verdict's ``detected``)."""
        return self.verdict.detected

    @property
    def status(self) -> str:
        """'crack' (ERROR raised), 'no crack' or 'not judged' (no window could be judged)."""
        if self.verdict.detected:
            return 'crack'
        return 'not judged' if not self.verdict.judged_windows else 'no crack'

    def to_dict(self) -> dict:
        """Return the ``analyze --json`` object (keys in docs/commands.md), strict-JSON ready."""
        out = {'status': self.status}
        out.update(self.verdict.to_dict())
        rep = self.reported
        loc = None if rep is None else rep.location
        stats = {} if rep is None else rep.statistics
        statistic = None
        for key in ('chi2', 'glr_elements'):
            if key in stats:
                statistic = np.asarray(stats[key], float).tolist()
        if statistic is None and rep is not None and rep.judged:
            statistic = [rep.statistic]
        out.update(
            reported_window_t_end_s=None if rep is None else rep.t_end_s,
            scores=None if loc is None else np.asarray(loc.scores).tolist(),
            candidates=None if loc is None else np.asarray(loc.candidates).tolist(),
            ambiguous=None if loc is None else list(loc.ambiguous),
            top_element=None if loc is None else loc.top_element,
            statistic=statistic,
            threshold=None if rep is None else rep.threshold,
            localiser=self.localiser, record_rate_hz=self.record_rate_hz,
            monitor_rate_hz=self.monitor_rate_hz,
            bank_candidates=[int(q) for q in self.bank_candidates],
            indicators=None if self.indicators is None else self.indicators.as_dict(),
            baseline=self.baseline, events=list(self.events),
            channels=[dict(c) for c in self.channels], warnings=list(self.warnings))
        return out

    def to_json(self) -> str:
        """Return `to_dict` as strict JSON (no NaN or Infinity: `core.jsonsafe`)."""
        return jsonsafe.dumps(self.to_dict())


def _reported(verdicts, windows):
    """Return the (verdict, window) a result shows: last ERROR, else last judged, else last."""
    pairs = list(zip(verdicts, windows))
    for want in (lambda v: v.error, lambda v: v.judged, lambda v: True):
        hits = [p for p in pairs if want(p[0])]
        if hits:
            return hits[-1]
    return None, None


def no_window_message(record, monitor) -> str:
    """Why a record gave no complete indicator window, and what to do (analyze's refusal)."""
    ind = monitor.indicators
    dt = 1.0 / monitor.observer.sample_rate_hz
    start, last = IndicatorAccumulator(ind, dt).first_window_span_s(record.t_s[0])
    span = f'(t = {float(record.t_s[0]):.6g}..{float(record.t_s[-1]):.6g} s'
    if ind.order_domain:   # windows follow the measured angle, not the clock
        kept = np.asarray(record.shaft_angle_rad)[record.t_s >= start]
        revs = float(kept[-1] - kept[0]) / (2.0 * np.pi) if kept.size else 0.0
        return (f'no complete indicator window in the record {span}): order-domain windows '
                f'of window_revolutions = {ind.window_revolutions:g} rev start on multiples '
                f'of hop_revolutions = {ind.hop_revolutions:g} rev of the measured shaft '
                f'angle, from settle_s = {ind.settle_s:g} s after the first sample (t = '
                f'{start:.6g} s); the record turns {revs:.4g} rev after that, a window needs '
                'up to window_revolutions + hop_revolutions; record a longer run or shorten '
                'window_revolutions, hop_revolutions or settle_s (monitor.yaml indicators)')
    return (f'no complete indicator window in the record {span}, {len(record) * dt:.6g} s): '
            f'windows start on multiples of hop_s = {ind.hop_s:g} s of the rig clock, at '
            f'least settle_s = {ind.settle_s:g} s after the first sample, so the first window '
            f'starts at t = {start:.6g} s and needs samples up to t = {last:.6g} s (window_s = '
            f'{ind.window_s:g} s); record a longer run or shorten hop_s, settle_s or window_s '
            '(monitor.yaml indicators)')


def analyze_record(record, monitor, rig, baseline=None, progress=None,
                   keep_outputs: bool = False, offline: OfflineMonitor = None) -> Analysis:
    """
    Judge every window of a `RigRecord` as the live localiser would; return an `Analysis`.

    A record at another rate than ``observer.sample_rate_hz`` (a DAQ's 2.56 .. 25.6 kHz) is
    first resampled to it (`core.monitor.resample`: anti-alias FIR, interpolated shaft angle).

    :param monitor: MonitorConfig; ``rig``: RigConfig; ``baseline``: a `LearnedBaseline` or
        `TransientBaseline` already checked against both (`baseline.load_baseline`), or None
        for the configured-noise detector.
    :param offline: an `OfflineMonitor` of this model and monitor to reuse (benchmarks).
    :raises ValueError: a record too short for one window after settling, uneven or gapped
        sample times, or a rate that cannot be resampled.
    """
    record, rate_in = at_rate(record, monitor.observer.sample_rate_hz)
    if offline is None:
        offline = OfflineMonitor.build(build_model(rig), monitor)
    run = offline.run(record, progress, keep_outputs)
    if not run.windows:
        raise ValueError(no_window_message(record, monitor))
    judge = offline.judge(rig, baseline)
    verdicts = [v for ind in run.windows for v in judge.add(ind)]
    verdict = RecordVerdict.of(verdicts)
    rep, ind = _reported(verdicts, run.windows)
    warnings = []
    if baseline is None:
        warnings.append(NO_BASELINE_WARNING.format(noise=monitor.detector.probe_noise_m))
    channels = channel_summary(run.channels, run.windows)
    warnings += channel_warnings(channels, len(run.windows))
    for reason, n in verdict.not_judged_reasons().items():
        warnings.append(f'{n} of {len(verdicts)} windows not judged: {reason}')
    if run.events:
        more = f' (and {len(run.events) - 1} more)' if len(run.events) > 1 else ''
        warnings.append(f'observers restarted {len(run.events)} times: '
                        f'{run.events[0].text}{more}')
    return Analysis(
        verdict=verdict, reported=rep, indicators=ind,
        localiser=monitor.localiser.method if baseline is None else 'matched_change',
        bank_candidates=[int(q) for q in offline.bank.candidates], record_rate_hz=rate_in,
        monitor_rate_hz=monitor.observer.sample_rate_hz,
        baseline=None if baseline is None else baseline_summary(baseline, rep, monitor),
        warnings=warnings, events=[e.text for e in run.events], channels=channels,
        outputs=run.outputs,
        record=record, monitor=monitor, rig=rig, model=offline.model)


def channel_summary(channels, windows) -> list:
    """
    Return the ``channels`` of ``analyze --json``: the health summary with not_ok_windows.

    :param channels: `health.ChannelHealth.summary` of the record; ``windows``: its
        `Indicators` (``not_ok``: the channels NOT OK over each window's samples).
    """
    counts = {}
    for w in windows:
        for name, _kinds in w.not_ok:
            counts[name] = counts.get(name, 0) + 1
    return [dict(c, not_ok_windows=counts.get(c['name'], 0)) for c in channels]


def channel_warnings(channels, n_windows: int) -> list:
    """Return one warning per group of channels NOT OK alike: which, how long, why."""
    groups = {}
    for c in channels:
        if c['state'] == 'NOT OK':
            key = (tuple(r.split(':')[0] for r in c['reasons']), c['not_ok_s'],
                   c['first_not_ok_t_s'], c['last_not_ok_t_s'], c['not_ok_windows'])
            groups.setdefault(key, []).append(c)
    out = []
    for (kinds, not_ok_s, first, last, n_bad), group in groups.items():
        names = ', '.join(c['name'] for c in group)
        word = 'channel' if len(group) == 1 else 'channels'
        out.append(f'{word} {names} NOT OK for {not_ok_s:.4g} s (t = {first:.3f}..{last:.3f} '
                   f's): {"; ".join(group[0]["reasons"])}; {n_bad} of {n_windows} windows over '
                   'these samples not judged')
    return out


def baseline_summary(baseline, reported, monitor) -> dict:
    """
    Return the ``baseline`` object of ``analyze --json`` (kind, thresholds, statistics).

    A constant-speed baseline's also carries its envelope ``speed_range_hz`` (None for a
    file without it), the reported window's estimated probe gains ``probe_gain`` (2P,) [-]
    and ``probe_gain_se`` (2P,) [-], the coupling's 2X force ``coupling_force_n`` (|Fx|,
    |Fy|) [N] with ``coupling_wald`` [-], the tracked gains ``probe_gain_tracked`` (2P,) [-]
    and ``probe_gain_tracked_se`` (None without tracking), the 1X change ``onex_change`` [-] with
    ``onex_wald`` [-], and ``changes``: what of them is named, as text ('probe y3 gain +3.1
    %', '1X change 18 % (unbalance or bow)', `judge.WindowVerdict.changes`).
    """
    transient = isinstance(baseline, baselines.TransientBaseline)
    keys = baselines.TRANSIENT_STATISTICS if transient else baselines.STATISTICS
    stats = {} if reported is None else reported.statistics
    out = {'kind': 'transient' if transient else 'constant_speed',
           'alarm_statistic': monitor.change.alarm_statistic,
           'statistics': {k: stats.get(k) for k in keys},
           'thresholds': {k: baseline.thresholds[k] for k in keys},
           'sources': list(baseline.sources)}
    if transient:
        out['passes'] = baseline.n_passes
        out['speed_range_hz'] = list(baseline.speed_range_hz)
    else:
        out['learned_from_s'] = baseline.record_s
        for key in ('probe_gain', 'probe_gain_se', 'probe_gain_tracked',
                    'probe_gain_tracked_se'):
            value = stats.get(key)
            out[key] = None if value is None else np.asarray(value, float).tolist()
        force = stats.get('coupling_force_n')
        out['coupling_force_n'] = None if force is None else np.abs(force).tolist()
        out['coupling_wald'] = stats.get('coupling_wald')
        out['onex_change'] = stats.get('onex_change')
        out['onex_wald'] = stats.get('onex_wald')
        rng = baseline.speed_range_rad_s
        out['speed_range_hz'] = None if rng is None else [v / (2.0 * np.pi) for v in rng]
        out['changes'] = [] if reported is None else reported.changes
    return out
