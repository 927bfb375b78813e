# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`observer`: one augmented-state observer for one candidate node q (paper Figure 4).

Subscribes to the three rig streams, assembles them into sample blocks
(`io.sync.RigBlockAssembler`), runs `core.monitor.bank.ObserverBank` for its single candidate and
publishes, under `/crack_monitor/qNN/`:

- `estimates`: blocks (n, 3) of t [s], x_hat_a [m], v_hat_a [m/s];
- `indicators`: one row per finished window (`io.contract.indicator_channels`): mean,
  absolute mean, mean absolute value and standard deviation of x_hat_a and v_hat_a, the 1X..4X
  coefficients of x_hat_a; and its health on `/diagnostics`.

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
- a gap in the sample times (lost or rejected blocks) restarts the observer at the next
  block: state from the new samples, settling again, windows on the grid;
- a measured shaft speed off the design speed by more than `speed_tolerance` (the observer
  is designed at one speed; its estimates are not valid elsewhere) is flagged for as long as
  it lasts; the windows carry the speed, and the localiser does not locate from them;
- rig streams at another sample rate than the observers' (`observer.sample_rate_hz` of the
  monitor config, 1 kHz; a DAQ at 2.56 kHz...): every block is rejected and the node reports
  ERROR on `/diagnostics` naming both rates and the remedy (the live observers do not
  resample: set `observer.sample_rate_hz` in `monitor_config` to the rig's rate to design
  the bank at that rate, or record the rig and run `analyze`, which resamples to 1 kHz);
- estimates that are not finite (e.g. absurd but finite inputs) restart the observer;
- no rig data for `stale_timeout_s` (rig stopped or killed) is STALE; data that then
  arrives is a new run (times may start again from zero) and restarts the observer.
"""

import time

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor import bank as bank_mod
from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.io.sync import RigBlockAssembler
from rotor_crack_monitor.nodes import common

CONFIG_PARAMS = (
    common.Param('rig_config', '', 'rig YAML; empty: the packaged rig.yaml', read_only=True),
    common.Param('monitor_config', '', 'monitor YAML; empty: the packaged monitor.yaml',
                 read_only=True),
)
PARAMS = CONFIG_PARAMS + (
    common.Param('candidate', 16, 'candidate node q of this observer (1-based)', 1, 10000,
                 read_only=True),
    common.Param('speed_tolerance', 0.05, 'relative departure of the measured shaft speed from '
                 'the design speed that raises WARN [-]', 0.0, 10.0),
    common.Param('stale_timeout_s', 2.0, 'no rig data for this long after data has flowed is '
                 'STALE; later data is a new run [s]', 0.1, 3600.0),
)
GAP_FACTOR = 1.5  # a step between blocks above this many sample periods is a gap [-]


class SharedModels:
    """The rig model, its reduction and the monitor config, built once per process."""

    def __init__(self, rig_config: str = '', monitor_config: str = ''):
        """Load the two config files (empty: packaged defaults) and build the models."""
        self.rig = config_mod.load_rig(rig_config or None)
        self.monitor = bank_mod.load_monitor(monitor_config or None)
        self.model = build_model(self.rig)
        self.reduced = reduce_model(self.model, self.monitor.observer.n_modes)


RIG_STREAMS = (contract.PROBES, contract.AMB_FORCE, contract.SHAFT)


class SharedRigInput:
    """
    One subscription per rig stream for every observer node of a process (`observer_bank`).

    rclpy's cost is per message and per subscription (deserialisation and the executor's
    dispatch, ~0.4 CPU s per rig second for 31 x 3 subscriptions, against ~0.004 s for the
    observers' arithmetic): one subscription per stream, each message handed to every
    observer's `on_block`, keeps that cost independent of the number of candidates. The
    observers stay separate nodes with their own topics, parameters and diagnostics.
    `subscribe()` is called once every observer is built, so a publisher that waits for its
    subscribers (`wait_for_subscribers`: one per bank process) starts only when the whole bank
    is ready.
    """

    def __init__(self, node: Node):
        """Bind to the node that holds the subscriptions (the bank's own node)."""
        self._node = node
        self._observers = []

    def add(self, observer: 'Observer'):
        """Deliver the rig streams to `observer` too."""
        self._observers.append(observer)

    def subscribe(self):
        """Create the subscriptions (after the last `add`)."""
        for spec in RIG_STREAMS:
            self._node.create_subscription(Float64MultiArray, spec.name,
                                           lambda msg, s=spec: self._dispatch(s, msg),
                                           common.stream_subscriber_qos())

    def _dispatch(self, spec, msg):
        try:
            decoded = contract.decode_multiarray(msg)   # once for the whole bank
        except BlockDecodeError as exc:
            decoded = exc
        for observer in self._observers:
            observer.on_decoded(spec, decoded)


class Observer(Node):
    """Observer of one candidate node; see the module docstring for its topics."""

    def __init__(self, shared: SharedModels = None, node_name: str = None,
                 known_elsewhere=(), rig_input: SharedRigInput = None, **kwargs):
        """
        Declare parameters, design the observer, subscribe to the rig streams.

        :param rig_input: deliver the rig streams through this process-wide input instead of
            three subscriptions of this node's own.
        """
        p_name = node_name or 'observer'
        super().__init__(p_name, **kwargs)
        p = common.declare_parameters(self, PARAMS, known_elsewhere=known_elsewhere)
        self.candidate = p['candidate']
        if shared is None:
            shared = SharedModels(p['rig_config'], p['monitor_config'])
        monitor = shared.monitor
        try:
            self.bank = bank_mod.ObserverBank(shared.model, [self.candidate], monitor.auxiliary,
                                              monitor.observer, reduced=shared.reduced)
        except ValueError as exc:
            raise ValueError(f'{self.get_name()}: {exc}') from exc
        self.bank.warm_up()  # compile before subscribing, not in the first block's callback
        self.design_speed_rad_s = float(self.bank.designs[0].model.speed_rad_s)
        self.accumulator = IndicatorAccumulator(monitor.indicators, self.bank.sample_period_s)
        self._indicator_channels = contract.indicator_channels(monitor.indicators.n_harmonics)
        self.assembler = RigBlockAssembler()
        ns = contract.candidate_namespace(self.candidate)
        self._estimates_pub = self.create_publisher(Float64MultiArray, f'{ns}/estimates',
                                                    common.stream_qos())
        self._indicators_pub = self.create_publisher(Float64MultiArray, f'{ns}/indicators',
                                                     common.status_qos())
        if rig_input is not None:
            rig_input.add(self)
        else:
            for spec in RIG_STREAMS:
                self.create_subscription(Float64MultiArray, spec.name,
                                         lambda msg, s=spec: self.on_block(s, msg),
                                         common.stream_subscriber_qos())
        self._diagnostics = common.DiagnosticsPublisher(self)
        self.samples_processed = 0
        self.windows_published = 0
        self.rejected_blocks = 0
        self.gaps = 0               # observer restarts after a gap in the samples [-]
        self.restarts = 0           # observer restarts for any reason [-]
        self.off_speed_blocks = 0   # blocks whose mean speed is off the design speed [-]
        self.rate_mismatch_blocks = 0  # blocks evenly spaced at another sample rate [-]
        self._rate_problem = None   # rate mismatch seen since the last diagnostics message
        self.measured_speed_rad_s = None
        self._last_t = None         # last processed sample time [s]
        self._last_data = None      # monotonic time of the last rig block [s]
        self._stale = False
        self._problems = []         # problems since the last diagnostics message
        self._reported_drops = 0
        self._reported_missing = {}
        self.create_timer(1.0, self._publish_diagnostics)

    def _problem(self, text):
        self._problems.append(text)
        self.get_logger().warning(text, throttle_duration_sec=1.0)  # diagnostics count all

    def _restart(self, reason):
        """Start the observer afresh at the next sample (state, settling, window grid)."""
        self.bank.reset()
        self.accumulator.reset()
        self._last_t = None
        self.restarts += 1
        self._problem(f'observer restarted: {reason}')

    def on_block(self, spec, msg):
        """Take one message of rig stream `spec` (an `io.contract` stream)."""
        try:
            decoded = contract.decode_multiarray(msg)
        except BlockDecodeError as exc:
            decoded = exc
        self.on_decoded(spec, decoded)

    def on_decoded(self, spec, decoded):
        """Take one decoded message ``(block, channels)``, or the BlockDecodeError it gave."""
        now = time.monotonic()
        if self._stale:   # the rig was silent: this is a new run, times may start over
            self._stale = False
            self.assembler.reset()
            self._restart('rig data resumed after silence')
        self._last_data = now
        try:
            if isinstance(decoded, BlockDecodeError):
                raise decoded
            block, channels = decoded
            rate = _other_rate_hz(block, self.bank.sample_period_s)
            if rate is not None:
                self.rejected_blocks += 1
                self.rate_mismatch_blocks += 1
                self._rate_problem = rate_mismatch_message(rate, 1.0 / self.bank.sample_period_s)
                self.get_logger().error(self._rate_problem, throttle_duration_sec=5.0)
                return
            contract.check_stream_block(block, channels, spec, self.bank.sample_period_s)
            records = self.assembler.add(spec.topic, block)
        except (BlockDecodeError, ValueError) as exc:
            self.rejected_blocks += 1
            self._problem(f'rejected block: {spec.topic}: {exc}'
                          if not str(exc).startswith(spec.topic) else f'rejected block: {exc}')
            return
        for record in records:
            self._process(record)

    def _process(self, record):
        dt = self.bank.sample_period_s
        if self._last_t is not None and record.t_s[0] - self._last_t > GAP_FACTOR * dt:
            self.gaps += 1
            self._restart(f'gap of {record.t_s[0] - self._last_t - dt:.4g} s in the samples '
                          f'before t = {record.t_s[0]:.4f} s')
        speed = float(np.mean(record.shaft_speed_rad_s))
        self.measured_speed_rad_s = speed
        tol = self.get_parameter('speed_tolerance').value
        if abs(speed - self.design_speed_rad_s) > tol * abs(self.design_speed_rad_s):
            self.off_speed_blocks += 1
            self._problems.append(
                f'shaft speed {speed / (2 * np.pi):.3f} Hz departs from the design speed '
                f'{self.design_speed_rad_s / (2 * np.pi):.3f} Hz by more than '
                f'{100 * tol:.3g} %: estimates not valid')
        out = self.bank.update(record)
        if not (np.isfinite(out.aux_displacement).all() and np.isfinite(out.aux_velocity).all()):
            self._restart(f'estimates not finite at t = {record.t_s[0]:.4f} s (input out of '
                          'the range of the model)')
            return
        self._last_t = float(record.t_s[-1])
        self.samples_processed += len(out)
        est = np.column_stack([out.t_s, out.aux_displacement[:, 0], out.aux_velocity[:, 0]])
        self._estimates_pub.publish(common.block_message(est, contract.ESTIMATE_CHANNELS))
        for window in self.accumulator.update(out):
            rows = contract.indicators_to_rows(window.indicators)
            self._indicators_pub.publish(common.block_message(rows, self._indicator_channels))
            self.windows_published += 1

    def _publish_diagnostics(self):
        timeout = self.get_parameter('stale_timeout_s').value
        silent_s = None if self._last_data is None else time.monotonic() - self._last_data
        if silent_s is not None and silent_s > timeout:
            self._stale = True
        drops = self.assembler.dropped - self._reported_drops
        self._reported_drops = self.assembler.dropped
        missing_now = dict(self.assembler.missing)
        missing = [t for t, n in missing_now.items() if n > self._reported_missing.get(t, 0)]
        self._reported_missing = missing_now
        if drops:
            self._problems.append(f'{drops} incomplete blocks dropped (topics missing or late: '
                                  f'{", ".join(missing) or "none, time columns differ"})')
        if self._stale:
            level = common.STALE
            message = f'no rig data for {silent_s:.1f} s'
        elif self._rate_problem:
            level = common.ERROR
            message = self._rate_problem
            self._problems.append(self._rate_problem)
        elif self._problems:
            level = common.WARN
            message = self._problems[-1]
            if len(self._problems) > 1:
                message += f' (and {len(self._problems) - 1} more problems)'
        else:
            level = common.OK
            message = 'waiting for rig data' if not self.samples_processed else 'running'
        problems = ' | '.join(dict.fromkeys(self._problems))[:2000]   # distinct, in order
        self._problems = []
        self._rate_problem = None
        speed = self.measured_speed_rad_s
        self._diagnostics.publish([common.diagnostic_status(self, level, message, {
            'candidate node': self.candidate,
            'samples processed': self.samples_processed,
            'windows published': self.windows_published,
            'rejected blocks': self.rejected_blocks,
            'incomplete blocks dropped': self.assembler.dropped,
            'gaps': self.gaps,
            'restarts': self.restarts,
            'off-speed blocks': self.off_speed_blocks,
            'rate mismatch blocks': self.rate_mismatch_blocks,
            'measured speed (Hz)': '' if speed is None else f'{speed / (2 * np.pi):.4f}',
            'design speed (Hz)': f'{self.design_speed_rad_s / (2 * np.pi):.4f}',
            'problems this period': problems,
        })])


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
