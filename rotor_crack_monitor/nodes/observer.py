# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`observer`: one augmented-state observer for one candidate node q (paper Figure 4).

Subscribes to the three rig streams, assembles them into sample blocks
(`io.sync.RigBlockAssembler`), runs the monitor's observer bank (`core.monitor.scheduled.
build_bank`: speed-scheduled when `schedule.speed_range_hz` is set in the monitor config,
else the fixed `ObserverBank`) and publishes, under `/crack_monitor/qNN/`:

- `estimates`: blocks (n, 3) of t [s], x_hat_a [m], v_hat_a [m/s] (only while subscribed);
- `indicators`: one row per finished window (`io.contract.indicator_channels`): mean,
  absolute mean, mean absolute value and standard deviation of x_hat_a and v_hat_a, the 1X..4X
  coefficients of x_hat_a; and its health on `/diagnostics`.

One pipeline per process (`BankPipeline`): the input checks, block assembly, gap and speed
handling, the observer arithmetic (one bank over every candidate of the process) and the
indicator windows are done once; each candidate stays its own node (`Observer`) with its own
topics, parameters and `/diagnostics` status (the statuses of a process's observers go out
together, one DiagnosticArray a second), and only publishes its column. The standalone
`observer` executable is a pipeline of one candidate on the node's own subscriptions;
`observer_bank` hosts many. Within one process the shared decisions (a speed step, a new run
after silence) use the smallest `speed_step_hz` and `stale_timeout_s` of its observers.

The observer state starts from the first block it receives, so for windows that line up over
the bank every observer must see the record from the same first sample (the rig's and the
player's `wait_for_subscribers`); windows start on a grid of the rig clock (multiples of
hop_s, `core.monitor.indicators.IndicatorAccumulator`), so an observer restarted mid-run lines its
windows up with the others' again after settling.

Bad input never stops the node; each case is counted, named on the log and on `/diagnostics`
(WARN in the period it happened, OK again once good data flows):

- a block that breaks the contract (layout, channel labels, NaN/Inf, no samples, times not
  strictly increasing or not at the sample period) is rejected; a block of one topic that
  is a duplicate or older than the last one is rejected (`io.sync.RigBlockAssembler`);
- samples whose partner topic is missing are dropped (named per topic); a late topic, up to
  50 blocks late, loses nothing;
- gaps, speed steps and non-finite estimates are handled by the core's stream
  (`core.monitor.stream.BankStream`, the same code every offline run uses): a gap in the
  sample times (lost or rejected blocks) restarts the observers at the next block: state
  from the new samples, settling again, windows on the grid;
- a measured shaft speed outside the speed range the observers are valid over is flagged
  (`off-speed blocks`) for as long as it lasts, estimates still published; the windows carry
  the speed, and the localiser does not locate from them. The range: with a schedule, every
  sample of the block inside `schedule.speed_range_hz` (`bank.in_range`); without one, the
  block's mean speed within `speed_tolerance` of the design speed (one design, one speed);
- a speed step (the measured speed changing by more than `speed_step_hz` from one sample to
  the next, within a block or across blocks) restarts the observers at the step's sample
  (bank state, settling, windows), as a gap does: the samples before it are processed with
  the old state, none is lost; a step spread over several samples is a steep ramp and is
  not a step;
- rig streams at another sample rate than the observers' (`observer.sample_rate_hz` of the
  monitor config, 1 kHz; a DAQ at 2.56 kHz...): every block is rejected and the node reports
  ERROR on `/diagnostics` naming both rates and the remedy (the live observers do not
  resample: set `observer.sample_rate_hz` in `monitor_config` to the rig's rate to design
  the bank at that rate, or record the rig and run `analyze`, which resamples to 1 kHz);
- estimates that are not finite (e.g. absurd but finite inputs) restart the observer: only
  the candidates whose estimates are not finite (`ObserverBank.reset(mask)`, their windows
  afresh), the others carry on;
- channel health (`core.monitor.health`, done by the core's stream, docs/channel_health.md):
  every probe, force, angle and speed channel is OK or NOT OK (dead, clipped, outside the
  linear range, implausible; the angle frozen or inconsistent with the speed); a value per
  channel on `/diagnostics`, WARN naming the channels while one is NOT OK. A window over NOT
  OK samples is still published, its ``not_ok`` column the bit mask of those channels
  (`io.contract.INDICATOR_FIELDS`): the localiser does not judge it, exactly as `analyze`
  does not. Once the channels are OK again for a segment the observers restart (their state
  holds the NOT OK samples);
- no rig data for `stale_timeout_s` (rig stopped or killed) is STALE; data that then
  arrives is a new run (times may start again from zero) and restarts the observers.
"""

import array
import dataclasses
import json
import time

import numpy as np
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.event_handler import UnsupportedEventTypeError
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import String

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor import health as health_mod
from rotor_crack_monitor.core.monitor import scheduled
from rotor_crack_monitor.core.monitor import settings as settings_mod
from rotor_crack_monitor.core.monitor.settings import MonitorConfig
from rotor_crack_monitor.core.monitor.stream import BankStream
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.io.sync import RigBlockAssembler
from rotor_crack_monitor.nodes import common

CONFIG_PARAMS = (
    common.Param('rig_config', '', 'rig YAML; empty: the packaged rig.yaml', read_only=True),
    common.Param('monitor_config', '', 'monitor YAML; empty: the one rig_config names '
                 '(its top-level monitor_config, e.g. compressor_monitor.yaml), else the '
                 'packaged monitor.yaml', read_only=True),
)
# how a node is given other monitor settings, for the warnings of config.known_rig_monitor
MONITOR_REMEDY = '-p monitor_config:='

PARAMS = CONFIG_PARAMS + (
    common.Param('candidate', 16, 'candidate node q of this observer (1-based)', 1, 10000,
                 read_only=True),
    # sentinel defaults keep the monitor config's judge.speed_tolerance and
    # stream.speed_step_hz; per observer and settable at run time
    common.Param.from_field(MonitorConfig, 'judge.speed_tolerance', name='speed_tolerance',
                            note='here: the departure that raises WARN (estimates not valid); '
                                 '< 0 = the monitor config value', default=-1.0, minimum=-1.0,
                            unset=(-1.0,)),
    common.Param.from_field(MonitorConfig, 'stream.speed_step_hz', name='speed_step_hz',
                            note='0 = the monitor config value', default=0.0, minimum=0.0,
                            unset=(0.0,)),
    common.Param('stale_timeout_s', 2.0, 'no rig data for this long after data has flowed is '
                 'STALE; later data is a new run [s]', 0.1, 3600.0),
)
RUNTIME_PARAMS = ('speed_tolerance', 'speed_step_hz', 'stale_timeout_s')
TWO_PI = 2.0 * np.pi


class SharedModels:
    """
    The rig model, its reduction and the monitor config, built once per process.

    The monitor config is ``monitor_config`` when given, else the one the rig file names
    (`config.known_rig_monitor`, the rule `analyze`, `calibrate` and `report` follow), else
    the packaged monitor.yaml. `watch_rig_info` checks it against the graph's /rig/info,
    per namespace: one SharedModels can serve several machines' nodes in one process
    (`shared_models`).
    """

    def __init__(self, rig_config: str = '', monitor_config: str = ''):
        """Load the two config files (empty: as the class docstring) and build the models."""
        self.rig_config = rig_config or None
        self.explicit_monitor = bool(monitor_config)
        said = []
        if monitor_config:
            self.monitor_path = monitor_config
        else:
            self.monitor_path, said = config_mod.known_rig_monitor(
                self.rig_config, info_source='rig_config', remedy=MONITOR_REMEDY)
        self.rig = config_mod.load_rig(self.rig_config)
        self.monitor = settings_mod.load_monitor(self.monitor_path)
        self.model = build_model(self.rig)
        self.reduced = reduce_model(self.model, self.monitor.observer.n_modes)
        self._said = set()          # warnings logged by this process (each once)
        self._pending = list(said)  # logged by the first node that watches
        self._info_subs = {}        # resolved rig/info topic -> subscription
        self._info_seen = set()     # resolved rig/info topics whose message was checked

    def monitor_text(self) -> str:
        """Return where the monitor settings come from, for the log."""
        if self.explicit_monitor:
            return f'monitor settings {self.monitor_path} (monitor_config)'
        if self.monitor_path is not None:
            return f'monitor settings {self.monitor_path} (named by rig_config {self.rig_config})'
        return 'monitor settings: the packaged monitor.yaml'

    def watch_rig_info(self, node) -> None:
        """
        Log the settings' source on `node`, and warn once if the graph's /rig/info disagrees.

        Subscribes `node` to ``rig/info`` (latched; once per namespace: the first node of a
        machine that asks); the first message counts. Without an
        explicit ``monitor_config``: run metadata naming other monitor settings than the ones
        in use (the rig node or bag of another rig file), or a packaged rotor's rig whose
        /rig/info names none (a bag recorded before the key existed), is warned about once
        per process, naming the file to pass (`config.known_rig_monitor`).
        """
        node.get_logger().info(self.monitor_text())
        self._warn(node, self._pending)
        self._pending = []
        topic = node.resolve_topic_name(contract.RIG_INFO_NAME)
        if self.explicit_monitor or topic in self._info_subs:
            return
        self._info_subs[topic] = node.create_subscription(
            String, contract.RIG_INFO_NAME, lambda msg: self._on_info(node, msg),
            common.latched_qos())

    def _on_info(self, node, msg) -> None:
        topic = node.resolve_topic_name(contract.RIG_INFO_NAME)
        if topic in self._info_seen:   # latched, depth 1: a second only from another publisher
            return
        self._info_seen.add(topic)
        try:
            info = json.loads(msg.data)
        except ValueError:
            return
        if not isinstance(info, dict):
            return
        try:
            path, said = config_mod.known_rig_monitor(self.rig_config, info, topic,
                                                      MONITOR_REMEDY)
        except config_mod.ConfigError as exc:
            self._warn(node, [str(exc)])
            return
        if path is not None and path != self.monitor_path:
            said = [f'{topic} names the monitor settings {path}, this process judges with '
                    f'{self.monitor_path or "the packaged monitor.yaml"}: start it with '
                    f'{MONITOR_REMEDY}{path} (or a rig_config naming them)'] + said
        self._warn(node, said)
        node.get_logger().info(f'{topic}: monitor settings checked against the run metadata')

    def _warn(self, node, texts) -> None:
        for text in texts:
            if text not in self._said:
                self._said.add(text)
                node.get_logger().warning(text)


def shared_models(cache, rig_config: str = '', monitor_config: str = '') -> SharedModels:
    """
    Return the SharedModels of these two files, built once per `cache` ({}: per process).

    Several machines' nodes in one process (`monitor_host`) share the rig model and its
    reduction when they name the same files; `cache` None builds a new one.
    """
    if cache is None:
        return SharedModels(rig_config, monitor_config)
    key = (rig_config, monitor_config)
    if key not in cache:
        cache[key] = SharedModels(rig_config, monitor_config)
    return cache[key]


class BankPipeline:
    """
    The rig input and the observer bank of one process, shared by its `Observer` nodes.

    rclpy's cost is per message and per subscription, and the observers' checks, assembly and
    arithmetic are the same for every candidate: one subscription per stream (on `node`),
    each message decoded, checked and assembled once, one bank (`scheduled.build_bank`, the
    candidates in the given order) and one `IndicatorAccumulator` over all candidates, so the
    cost per message does not grow with the number of candidates beyond publishing. Observer
    j (`attach`) publishes column j. A candidate restarted alone (non-finite estimates) gets
    windows of its own until the next restart of the whole bank. `subscribe()` is called once
    every observer is attached, so a publisher that waits for its subscribers
    (`wait_for_subscribers`: one per process) starts only when the whole bank is ready.
    """

    def __init__(self, node: Node, shared: SharedModels, candidates):
        """Design the bank of `candidates` (node numbers, 1-based) and compile it."""
        self._node = node
        self._log = node.get_logger()
        monitor = dataclasses.replace(shared.monitor,
                                      candidates=tuple(int(q) for q in candidates))
        self.bank = scheduled.build_bank(shared.model, monitor, reduced=shared.reduced)
        self.bank.warm_up()  # compile before subscribing, not in the first block's callback
        self.monitor = monitor
        self.scheduled = isinstance(self.bank, scheduled.ScheduledObserverBank)
        self.candidates = [int(q) for q in self.bank.candidates]
        self.dt = self.bank.sample_period_s
        self.design_speed_rad_s = float(self.bank.designs[0].model.speed_rad_s)
        self.indicator_channels = contract.indicator_channels(monitor.indicators.n_harmonics)
        self.channel_names = health_mod.channel_names(shared.rig.n_probes,
                                                      shared.rig.n_force_pairs)
        self.stream = BankStream(self.bank, monitor.indicators, monitor.stream, monitor.health)
        # the force block carries one [Fx, Fy] per exciter of the rig config
        self.streams = tuple(contract.rig_streams(shared.rig).values())
        self.assembler = RigBlockAssembler(rig=shared.rig)
        c = len(self.candidates)
        self.observers = [None] * c
        # per-candidate counters and settings as arrays: the per-block work is vectorised
        self.off_speed_blocks = np.zeros(c, dtype=np.int64)
        self.speed_tolerance = np.zeros(c)
        self.listened = set()   # candidates whose estimates have subscribers
        self.rejected_blocks = 0
        self.rate_mismatch_blocks = 0   # blocks evenly spaced at another sample rate [-]
        self.rate_problem = None        # the last rate mismatch message
        self._period_faults = {}        # channel -> Faults of a segment since the last status
        self.last_data = None           # monotonic time of the last rig message [s]
        self._stale = False

    @property
    def samples_processed(self) -> np.ndarray:
        """Samples processed per candidate (c,) [-]."""
        return self.stream.samples_processed

    @property
    def gaps(self) -> int:
        """Restarts after a gap in the samples [-]."""
        return self.stream.gaps

    @property
    def speed_steps(self) -> int:
        """Restarts at a speed step [-]."""
        return self.stream.speed_steps

    @property
    def measured_speed_rad_s(self):
        """Mean measured speed of the last block [rad/s] (None before the first)."""
        return self.stream.measured_speed_rad_s

    def attach(self, observer: 'Observer') -> int:
        """Publish candidate `observer.candidate` through `observer`; return its column."""
        try:
            j = self.candidates.index(observer.candidate)
        except ValueError:
            raise ValueError(f'candidate {observer.candidate} is not in this bank '
                             f'{self.candidates}') from None
        self.observers[j] = observer
        observer.index = j
        self.parameters_changed()
        return j

    def parameters_changed(self):
        """Take the observers' current parameters (the smallest speed_step_hz governs)."""
        attached = [o for o in self.observers if o is not None]
        judge, stream = self.monitor.judge, self.monitor.stream
        for o in attached:
            tol = o.params['speed_tolerance']
            self.speed_tolerance[o.index] = tol if tol >= 0 else judge.speed_tolerance
        steps = [o.params['speed_step_hz'] or stream.speed_step_hz for o in attached]
        self.stream.speed_step_rad_s = TWO_PI * min(steps or [stream.speed_step_hz])

    def subscribe(self):
        """Create the subscriptions and the diagnostics timer (after the last `attach`)."""
        missing = [q for q, o in zip(self.candidates, self.observers) if o is None]
        if missing:
            raise ValueError(f'no observer node for candidates {missing}')
        # One status per observer node, all in one message a second: a timer and a message
        # per node would wake the executor 31 times a second, and a burst of 31 messages
        # overruns a depth-10 /diagnostics subscriber.
        self._diagnostics = common.DiagnosticsPublisher(self._node)
        self._node.create_timer(1.0, self._publish_diagnostics)
        for spec in self.streams:
            self._node.create_subscription(Float64MultiArray, spec.name,
                                           lambda msg, s=spec: self._on_message(s, msg),
                                           common.stream_subscriber_qos())

    def valid_range_text(self) -> str:
        """Return the speed range of a schedule, for diagnostics [Hz] ('' without one)."""
        if self.scheduled:
            return f'{self.bank.grid_hz[0]:.4f}..{self.bank.grid_hz[-1]:.4f}'
        return ''

    # -- state shared by every observer ------------------------------------------------------
    def silent_s(self):
        """Seconds since the last rig message [s], None before the first."""
        return None if self.last_data is None else time.monotonic() - self.last_data

    def _publish_diagnostics(self):
        self._diagnostics.publish([o.diagnostic_status() for o in self.observers])
        self._period_faults.clear()   # every observer's status has reported this period

    def mark_stale(self):
        """Mark the rig silent (an observer's stale_timeout_s): the next data is a new run."""
        self._stale = True

    def _problem_all(self, text, log=True):
        for o in self.observers:
            o.problems.append(text)
        if log:
            self._log.warning(text, throttle_duration_sec=1.0)  # diagnostics count all

    def restart_all(self, reason):
        """Start every observer afresh at the next sample (state, settling, window grid)."""
        self._restarted(self.stream.restart(reason))

    def _restarted(self, event):
        """Tell the observers of a restart of the stream (`core.monitor.stream.StreamEvent`)."""
        for j in (range(len(self.observers)) if event.candidates is None else event.candidates):
            self.observers[j].restarted(event.text, alone=event.candidates is not None)
        if event.candidates is None:
            self._log.warning(f'observers restarted: {event.text}', throttle_duration_sec=1.0)

    # -- input -------------------------------------------------------------------------------
    def _on_message(self, spec, msg):
        try:
            decoded = contract.decode_multiarray(msg)   # once for the whole bank
        except BlockDecodeError as exc:
            decoded = exc
        self.on_decoded(spec, decoded)

    def on_decoded(self, spec, decoded):
        """Take one decoded message ``(block, channels)``, or the BlockDecodeError it gave."""
        if self._stale:   # the rig was silent: this is a new run, times may start over
            self._stale = False
            self.assembler.reset()
            for o in self.observers:
                o.stale = False
            self.restart_all('rig data resumed after silence')
        self.last_data = time.monotonic()
        try:
            if isinstance(decoded, BlockDecodeError):
                raise decoded
            block, channels = decoded
            try:
                contract.check_stream_block(block, channels, spec, self.dt)
            except ValueError:
                # streams at another rate (the first thing wrong with such a block) are an
                # ERROR naming both rates; asked only of a block already found bad
                rate = _other_rate_hz(block, self.dt)
                if rate is not None:
                    self.rejected_blocks += 1
                    self.rate_mismatch_blocks += 1
                    self.rate_problem = rate_mismatch_message(rate, 1.0 / self.dt)
                    self._log.error(self.rate_problem, throttle_duration_sec=5.0)
                    return
                raise
            records = self.assembler.add(spec.topic, block)
        except (BlockDecodeError, ValueError) as exc:
            self.rejected_blocks += 1
            self._problem_all(common.rejected_block_message(spec.topic, exc))
            return
        for record in records:
            self._process(record)

    def _process(self, record):
        """Run the core's stream on the assembled samples; publish what comes out."""
        speed = np.asarray(record.shaft_speed_rad_s, dtype=float)
        self._check_speed(record, speed, float(np.mean(speed)))
        step = self.stream.process(record)
        for seg in step.health:
            if seg.faults:   # named in every period it happens (a 0.1 s burst included)
                self._problem_all(health_mod.faults_text(
                    {n: tuple(f.kind for f in got) for n, got in seg.faults.items()}))
                for name, got in seg.faults.items():
                    self._period_faults.setdefault(name, got)
        for event in step.events:
            self._restarted(event)
        for out, finite in step.outputs:
            if self.listened:   # estimates only to candidates with subscribers
                n = len(out)
                est = np.empty((finite.size, n, 3))   # (c, n, 3): t [s], x_hat_a, v_hat_a
                est[:, :, 0] = out.t_s
                est[:, :, 1] = out.aux_displacement.T
                est[:, :, 2] = out.aux_velocity.T
                for j in self.listened:
                    if finite[j]:
                        self.observers[j].publish_estimates(est[j])
        for window, columns in step.windows:
            rows = contract.indicators_to_rows(window.indicators, self.channel_names)
            for j in np.flatnonzero(columns):
                self.observers[j].publish_window(rows[j:j + 1])
        for j, window in step.own_windows:
            self.observers[j].publish_window(contract.indicators_to_rows(window.indicators,
                                                                         self.channel_names))

    def channel_values(self) -> dict:
        """
        Return the /diagnostics values of the rig channels: 'OK' or 'NOT OK: reasons'.

        Each channel's worst state over the status period: NOT OK when it is NOT OK now or
        was in a segment judged since the last status (with that segment's reasons), so a
        0.1 s burst between two 1 s statuses is in the channel values too, not only in the
        period's problems.
        """
        health = self.stream.health
        if health is None:
            return {}
        out, bad = {}, []
        for name, st in health.states.items():
            faults = st.faults if not st.ok else self._period_faults.get(name, ())
            if faults:
                bad.append(name)
            out[f'channel {name}'] = ('NOT OK: ' + '; '.join(f.text() for f in faults)
                                      if faults else 'OK')
        out['channels NOT OK'] = ','.join(bad)
        return out

    def _check_speed(self, record, speed, mean):
        """Count and name the blocks outside the observers' valid speed range."""
        if not self.scheduled:   # one design: the mean within each observer's tolerance
            design = self.design_speed_rad_s
            off = np.abs(mean - design) > self.speed_tolerance * abs(design)
            if off.any():
                self.off_speed_blocks += off
                for j in np.flatnonzero(off):
                    tol = self.speed_tolerance[j]
                    self.observers[j].problems.append(
                        f'shaft speed {mean / TWO_PI:.3f} Hz departs from the design speed '
                        f'{design / TWO_PI:.3f} Hz by more than {100 * tol:.3g} %: estimates '
                        'not valid')
            return
        inside = self.bank.in_range(speed)
        if inside.all():
            return
        self.off_speed_blocks += 1
        out = speed[~inside]
        worst = out[np.argmax(np.abs(out - mean))]
        self._problem_all(f'shaft speed {worst / TWO_PI:.3f} Hz at t = '
                          f'{record.t_s[np.argmax(~inside)]:.4f} s is outside the speed range '
                          f'{self.valid_range_text()} Hz of the observers (monitor '
                          'schedule.speed_range_hz): estimates not valid', log=False)


class Observer(Node):
    """Observer of one candidate node; see the module docstring for its topics."""

    def __init__(self, pipeline: BankPipeline = None, node_name: str = None,
                 known_elsewhere=(), **kwargs):
        """
        Declare parameters, attach to the process's pipeline (or build one of its own).

        :param pipeline: the process's `BankPipeline`, which must hold this node's
            `candidate`; None: design a bank of this one candidate, subscribed on this node.
        """
        super().__init__(node_name or 'observer', **kwargs)
        p = common.declare_parameters(self, PARAMS, known_elsewhere=known_elsewhere)
        self.candidate = p['candidate']
        self.params = {name: p[name] for name in RUNTIME_PARAMS}
        own = pipeline is None
        if own:
            shared = SharedModels(p['rig_config'], p['monitor_config'])
            shared.watch_rig_info(self)
            try:
                pipeline = BankPipeline(self, shared, [self.candidate])
            except ValueError as exc:
                raise ValueError(f'{self.get_name()}: {exc}') from exc
        self.pipeline = pipeline
        ns = contract.candidate_namespace(self.candidate)
        try:   # follow the subscribers: a count per block would cost 31 calls per block
            self.estimates_pub = self.create_publisher(
                Float64MultiArray, f'{ns}/estimates', common.stream_qos(),
                event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        except UnsupportedEventTypeError:   # an rmw without the event: always publish
            self.estimates_pub = self.create_publisher(Float64MultiArray, f'{ns}/estimates',
                                                       common.stream_qos())
            self._listened_always = True
        self._indicators_pub = self.create_publisher(Float64MultiArray, f'{ns}/indicators',
                                                     common.status_qos())
        self._estimate_msg = None   # reused while the block length stays the same
        self._window_msg = None     # reused: an indicator row has a fixed length
        self.windows_published = 0
        self.restarts = 0           # restarts of this observer for any reason [-]
        self.problems = []          # problems since the last diagnostics message
        self.stale = False
        self._reported_drops = 0
        self._reported_missing = {}
        self._reported_rate = 0
        self._status = common.NodeStatus(self)
        self.index = pipeline.attach(self)
        if getattr(self, '_listened_always', False):
            pipeline.listened.add(self.index)
        self.add_post_set_parameters_callback(self._on_parameters)
        if own:
            pipeline.subscribe()

    @property
    def samples_processed(self) -> int:
        """Samples of this candidate processed [-]."""
        return int(self.pipeline.samples_processed[self.index])

    @property
    def off_speed_blocks(self) -> int:
        """Blocks outside the observers' valid speed range [-]."""
        return int(self.pipeline.off_speed_blocks[self.index])

    def _on_matched(self, info):
        if info.current_count > 0:
            self.pipeline.listened.add(self.index)
        else:
            self.pipeline.listened.discard(self.index)

    def _on_parameters(self, parameters):
        for par in parameters:
            if par.name in self.params:
                self.params[par.name] = par.value
        self.pipeline.parameters_changed()

    def restarted(self, reason, alone):
        """Count a restart; `alone`: only this candidate (its windows start afresh)."""
        self.restarts += 1
        self.problems.append(f'observer restarted: {reason}')
        if alone:
            self.get_logger().warning(f'observer restarted: {reason}',
                                      throttle_duration_sec=1.0)

    def publish_estimates(self, est):
        """Publish one block est (n, 3): t [s], x_hat_a [m], v_hat_a [m/s]."""
        msg = self._estimate_msg
        if msg is None or msg.layout.dim[0].size != est.shape[0]:
            msg = self._estimate_msg = common.block_message(est, contract.ESTIMATE_CHANNELS)
        else:
            msg.data = array.array('d', est.tobytes())
        self.estimates_pub.publish(msg)

    def publish_window(self, row):
        """Publish one indicator row (1, k) of this candidate."""
        msg = self._window_msg
        if msg is None:   # one layout for every window: only the data changes
            msg = self._window_msg = common.block_message(row, self.pipeline.indicator_channels)
        else:
            msg.data = array.array('d', np.ascontiguousarray(row, dtype=float).tobytes())
        self._indicators_pub.publish(msg)
        self.windows_published += 1

    def diagnostic_status(self):
        """Return this observer's /diagnostics status for the last period (`BankPipeline`)."""
        pl = self.pipeline
        silent_s = pl.silent_s()
        if silent_s is not None and silent_s > self.params['stale_timeout_s']:
            self.stale = True
            pl.mark_stale()
        assembler = pl.assembler
        drops = assembler.dropped - self._reported_drops
        self._reported_drops = assembler.dropped
        missing_now = dict(assembler.missing)
        missing = [t for t, n in missing_now.items() if n > self._reported_missing.get(t, 0)]
        self._reported_missing = missing_now
        if drops:
            self.problems.append(f'{drops} incomplete blocks dropped (topics missing or late: '
                                 f'{", ".join(missing) or "none, time columns differ"})')
        not_ok = {} if pl.stream.health is None else pl.stream.health.not_ok()
        if not_ok:   # the state now, named until the channels are OK again
            self.problems.append(health_mod.faults_text(
                {n: tuple(f.kind for f in st.faults) for n, st in not_ok.items()}))
        rate_problem = pl.rate_problem if pl.rate_mismatch_blocks > self._reported_rate else None
        self._reported_rate = pl.rate_mismatch_blocks
        samples = self.samples_processed
        if self.stale:
            level = common.STALE
            message = f'no rig data for {silent_s:.1f} s'
        elif rate_problem:
            level = common.ERROR
            message = rate_problem
            self.problems.append(rate_problem)
        elif self.problems:
            level = common.WARN
            message = self.problems[-1]
            if len(self.problems) > 1:
                message += f' (and {len(self.problems) - 1} more problems)'
        else:
            level = common.OK
            message = 'waiting for rig data' if not samples else 'running'
        problems = ' | '.join(dict.fromkeys(self.problems))[:2000]   # distinct, in order
        self.problems = []
        speed = pl.measured_speed_rad_s
        design_hz = pl.design_speed_rad_s / TWO_PI
        return self._status.update(level, message, {
            'candidate node': self.candidate,
            'samples processed': samples,
            'windows published': self.windows_published,
            'rejected blocks': pl.rejected_blocks,
            'incomplete blocks dropped': assembler.dropped,
            'gaps': pl.gaps,
            'restarts': self.restarts,
            'speed steps': pl.speed_steps,
            'off-speed blocks': self.off_speed_blocks,
            'rate mismatch blocks': pl.rate_mismatch_blocks,
            'measured speed (Hz)': '' if speed is None else f'{speed / TWO_PI:.4f}',
            'design speed (Hz)': f'{design_hz:.4f}',
            'valid speed range (Hz)': pl.valid_range_text() or (
                f'{design_hz:.4f} +- {100 * pl.speed_tolerance[self.index]:.3g} %'),
            'problems this period': problems,
            **pl.channel_values(),
        })


def _other_rate_hz(block, sample_period_s, rel_tol=1e-3):
    """Return the rate [Hz] of a block evenly spaced at another period, else None."""
    t = np.asarray(block)[:, 0] if np.ndim(block) == 2 and np.shape(block)[1] else ()
    if len(t) < 2:
        return None
    steps = np.diff(t)
    step = float(np.median(steps))
    even = step > 0 and (np.abs(steps - step) <= rel_tol * step).all()
    if even and abs(step - sample_period_s) > rel_tol * sample_period_s:
        return 1.0 / step
    return None


def rate_mismatch_message(rate_hz, observer_rate_hz):
    """Return the diagnostic for rig streams at `rate_hz` and observers at another rate."""
    return (f'rig streams at {rate_hz:.6g} Hz, observers designed at {observer_rate_hz:.6g} '
            'Hz (monitor observer.sample_rate_hz): every block rejected. Set '
            f'observer.sample_rate_hz: {rate_hz:.6g} in monitor_config, or record the rig '
            'and run analyze (resamples offline)')


def main(args=None):
    """Run one observer (parameter `candidate`) until SIGINT/SIGTERM."""
    return common.run(lambda: [Observer()], args)


if __name__ == '__main__':
    raise SystemExit(main())
