# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
What every node of the package shares: QoS, declared parameters, diagnostics, `main` runner.

Nodes stay thin: they declare parameters (with descriptions and ranges, validated on set),
convert messages to arrays with `rotor_crack_monitor.io.contract`, call the numerical core, and
publish. Nothing numerical lives here.
"""

import array
import dataclasses
from dataclasses import dataclass
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.io import contract

# Diagnostic levels as plain ints (DiagnosticStatus constants are bytes)
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT,
                'best_available': ReliabilityPolicy.BEST_AVAILABLE}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


def _qos(spec: dict) -> QoSProfile:
    """Build an rclpy QoSProfile from the plain description in `io.contract`."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(spec['depth']),
                      reliability=_RELIABILITY[spec['reliability']],
                      durability=_DURABILITY[spec['durability']])


def stream_qos() -> QoSProfile:
    """
    Return the QoS of block-stream publishers (rig, estimates).

    See `io.contract.QOS_BLOCK_STREAM`.
    """
    return _qos(contract.QOS_BLOCK_STREAM)


def stream_subscriber_qos() -> QoSProfile:
    """Return the QoS of block-stream subscribers; `io.contract.QOS_BLOCK_SUBSCRIBER` says why."""
    return _qos(contract.QOS_BLOCK_SUBSCRIBER)


def latched_qos() -> QoSProfile:
    """
    Return the QoS of once-published descriptions (`/rig/info`).

    Reliable, transient local, depth 1.
    """
    return _qos(contract.QOS_LATCHED)


def status_qos() -> QoSProfile:
    """
    Return the QoS of low-rate results (indicators, location, diagnostics).

    See `io.contract.QOS_RESULT`.
    """
    return _qos(contract.QOS_RESULT)


def rejected_block_message(topic: str, exc: Exception) -> str:
    """Return the status text of a block of stream `topic` refused with `exc` (topic once)."""
    text = str(exc)
    return f'rejected block: {text}' if text.startswith(topic) else \
        f'rejected block: {topic}: {text}'


def block_message(block, channels) -> Float64MultiArray:
    """Build the Float64MultiArray of a block (n, c) with the contract's layout."""
    msg = Float64MultiArray()
    contract.fill_multiarray(msg, block, channels, MultiArrayDimension)
    return msg


@dataclass(frozen=True)
class Param:
    """
    One declared parameter: name, default, description and admissible range.

    `minimum`/`maximum` become a FloatingPointRange (float default) or IntegerRange (int
    default); rclpy then rejects out-of-range sets with a message naming the bounds.

    A parameter that sets a key of a configuration file (`from_field`) names its parameter set
    (`config`: MonitorConfig, SimulationConfig, RigConfig) and the dotted `key`; its value
    reaches the set through `apply_parameters` (`core.model.config.override`: checked as the
    key in the file is), unless it is one of `unset` (the file's value is kept).
    docs/parameters.md is generated from these declarations (`rotor-crack-monitor params`).
    """

    name: str
    default: object
    description: str
    minimum: float | None = None
    maximum: float | None = None
    read_only: bool = False
    config: type | None = None
    key: str = ''
    unset: tuple = ()

    @classmethod
    def from_field(cls, config, key: str, name: str = None, note: str = '',
                   **changes) -> 'Param':
        """
        Return the parameter that sets dotted `key` of parameter set class `config`.

        Default, range and description are the field's (its metadata, `core.model.config`),
        `note` appended to the description; `changes` replaces any of them (a narrower range,
        read_only, a sentinel default with `unset`).
        ``Param.from_field(MonitorConfig, 'judge.danger_windows', name='danger_windows')``.
        """
        f = config_mod.field_at(config, key)
        meta = f.metadata
        default = config_mod.field_default(f)
        if default is dataclasses.MISSING:
            raise ValueError(f'{config.__name__}.{key} has no default: no parameter can '
                             'default to it')
        lo, hi = meta.get('min'), meta.get('max')
        doc = '; '.join(t for t in (meta.get('doc', ''), note) if t)
        param = cls(name or key.rsplit('.', 1)[-1], _ros_value(default), doc, lo, hi,
                    config=config, key=key)
        return dataclasses.replace(param, **changes)

    def descriptor(self) -> ParameterDescriptor:
        """Return the ParameterDescriptor announced to `ros2 param describe`."""
        d = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.minimum is not None or self.maximum is not None:
            lo = self.minimum if self.minimum is not None else -1e300
            hi = self.maximum if self.maximum is not None else 1e300
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(max(lo, -2**62)),
                                                to_value=int(min(hi, 2**62)), step=1)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                             to_value=float(hi), step=0.0)]
        return d

    def check(self, value, label: str = None) -> None:
        """
        Raise ValueError if `value` is outside the range rclpy would enforce for this parameter.

        For a caller that passes the value on to a node (`demo`) and must refuse it first;
        the message names `label` (an option, default the parameter) and the range.
        """
        lo, hi = self.minimum, self.maximum
        if (lo is not None and not value >= lo) or (hi is not None and not value <= hi):
            bounds = ' and '.join(t for t in (f'>= {lo:g}' if lo is not None else '',
                                              f'<= {hi:g}' if hi is not None else '') if t)
            raise ValueError(f'{label or self.name} {value!r}: out of range (the {self.name} '
                             f'parameter must be {bounds}: {self.description})')


def _ros_value(value):
    """Return a field default as a ROS parameter value (tuples as lists)."""
    return list(value) if isinstance(value, tuple) else value


def config_overrides(config_cls, params, values: dict, labels: dict = None) -> tuple:
    """
    Return ({dotted key: value}, {dotted key: label}) of the `params` that set `config_cls`.

    `values` are the parameters' values ({name: value}, `declare_parameters`); a value in a
    parameter's `unset` keeps the file's. A label names the parameter (``parameter
    crack_depth``, or ``labels[name]``) in the error messages of
    `core.model.config.override`.
    """
    labels = labels or {}
    chosen = [p for p in params if p.config is config_cls and p.key and p.name in values
              and not any(values[p.name] == u for u in p.unset)]
    return ({p.key: values[p.name] for p in chosen},
            {p.key: labels.get(p.name, f'parameter {p.name}') for p in chosen})


def apply_parameters(cfg, params, values: dict, skip=(), labels: dict = None):
    """
    Return parameter set `cfg` with the values of the `params` that set its keys.

    The one override path (`core.model.config.override`): each value is checked as the key in
    the YAML file is, and a ConfigError names the parameter and the key (``parameter
    crack_depth: crack.depth: 0.7 is out of range (must be <= 0.5)``). Parameters named in
    `skip` are left out; `labels` ({name: label}) renames parameters in the messages.
    """
    overrides, names = config_overrides(type(cfg), [p for p in params if p.name not in skip],
                                        values, labels)
    return config_mod.override(cfg, overrides, names)


def unknown_overrides(node, known_elsewhere=()) -> list:
    """
    Return the names given to `node` (params file, -p) that it does not declare, sorted.

    rclpy silently ignores such overrides, so a misspelt key in a params file would go
    unnoticed; `known_elsewhere` lists names declared by other nodes sharing the process (a
    '/**' section reaches every node). rclpy's own `qos_overrides.*` are not reported.
    """
    overrides = getattr(node, '_parameter_overrides', {})  # rclpy keeps no public accessor
    return sorted(name for name in overrides
                  if not node.has_parameter(name) and name not in known_elsewhere
                  and not name.startswith('qos_overrides.'))


def declare_parameters(node, params, validate=None, known_elsewhere=()) -> dict:
    """
    Declare `params` (a sequence of Param) on `node` and return {name: value}.

    `validate(values: dict) -> str | None` is called on every later set with the would-be
    values; a returned message rejects the set (the node keeps its old values). A value of
    the wrong type or out of range, or an override the node does not declare (a misspelt
    key; see `unknown_overrides`), raises ValueError naming the parameter.
    """
    for p in params:
        try:
            node.declare_parameter(p.name, p.default, p.descriptor())
        except ParameterException as exc:
            raise ValueError(f'{node.get_name()}: parameter {p.name}: {exc}') from None
    unknown = unknown_overrides(node, known_elsewhere)
    if unknown:
        raise ValueError(f'{node.get_name()}: unknown parameter(s) {", ".join(unknown)} '
                         f'(declared: {", ".join(p.name for p in params)})')
    values = {p.name: node.get_parameter(p.name).value for p in params}
    if validate is not None:
        problem = validate(values)
        if problem:
            raise ValueError(f'{node.get_name()}: {problem}')

        def on_set(changes):
            trial = dict(values)
            trial.update({c.name: c.value for c in changes})
            reason = validate(trial)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            values.update({c.name: c.value for c in changes})
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(on_set)
    return values


def machine_id(node) -> str:
    """
    Return the hardware_id of `node`'s statuses: the package, plus the namespace if any.

    ``rotor_crack_monitor`` in the root namespace, ``rotor_crack_monitor/compressor_a`` in
    ``/compressor_a``: the one aggregated /diagnostics topic tells the machines apart.
    """
    namespace = node.get_namespace().rstrip('/')
    return f'rotor_crack_monitor{namespace}'


def diagnostic_status(node, level: int, message: str, values: dict,
                      hardware_id: str = None) -> DiagnosticStatus:
    """
    Build a DiagnosticStatus named after the node's fully qualified name (``a/localiser``).

    The hardware_id is `machine_id(node)` unless given. The values carry their units in the
    keys.
    """
    status = DiagnosticStatus()
    status.level = bytes([level])
    status.name = f'{node.get_fully_qualified_name().lstrip("/")}'
    status.message = message
    status.hardware_id = machine_id(node) if hardware_id is None else hardware_id
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return status


class NodeStatus:
    """
    One node's DiagnosticStatus, built once and refreshed in place every period.

    An observer bank sends 31 statuses of 14 values a second: building the messages anew
    (434 KeyValue objects) cost more CPU than publishing them. Same message as
    `diagnostic_status`; reuse is safe because `publish` serialises before it returns.
    """

    def __init__(self, node, hardware_id: str = None):
        """Name the status after `node` (hardware_id as in `diagnostic_status`)."""
        self._status = diagnostic_status(node, OK, '', {}, hardware_id)
        self._keys = ()

    def update(self, level: int, message: str, values: dict) -> DiagnosticStatus:
        """Return the status with this level, message and values (keys with units)."""
        status = self._status
        status.level = _LEVEL_BYTES[level]
        status.message = message
        keys = tuple(values)
        if keys == self._keys:   # the usual case: same keys, new values
            for kv, value in zip(status.values, values.values()):
                kv.value = str(value)
        else:
            status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
            self._keys = keys
        return status


_LEVEL_BYTES = {level: bytes([level]) for level in (OK, WARN, ERROR, STALE)}


class DiagnosticsPublisher:
    """Publishes DiagnosticArray on /diagnostics for one node."""

    def __init__(self, node):
        """Create the /diagnostics publisher on `node`."""
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS_TOPIC,
                                          status_qos())

    def publish(self, statuses) -> None:
        """Publish a list of DiagnosticStatus stamped with the node's clock."""
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = list(statuses)
        self._pub.publish(msg)


def as_float_array(values) -> array.array:
    """Return array.array('d') of values: the cheap way to fill a float64[] field."""
    return array.array('d', values)


#: What rclpy raises when the context is shut down (SIGINT, SIGTERM) under a node being built
#: or a callback running: a stop request, not a failure, once `rclpy.ok()` is False. Any
#: RuntimeError: rclpy's RCLError and InvalidHandle are RuntimeErrors, and the EventsExecutor's
#: spin_once once raised a bare pybind11 one ('Unable to convert call argument 0 to Python
#: object') at a bank's SIGINT (1 stop in some hundreds).
STOP_RACES = (RuntimeError, ExternalShutdownException)


class StopRequest:
    """
    What SIGINT and SIGTERM do in every executable: ask the spin loop to stop, raise nothing.

    While the nodes are being built no executor exists, and the signal shuts the context down
    so a long build (a bank of observers) stops at its next rclpy call. Once `spinning`, the
    signal only sets `requested`: the EventsExecutor registers middleware callbacks for a
    node's entities in one pass that reads Python attributes and creates wait sets on the
    context, and a context shut down in that pass (rclpy's own handler runs in any thread; a
    Python handler at any line, as KeyboardInterrupt does) leaves callbacks it no longer tracks,
    so the executor aborts the process when destroyed ("Destroying callback manager with
    callbacks remaining", exit -6). Measured: 4 in 40 starts stopped in their first 30 ms.
    The context is shut down after the executor, by `spin_nodes`.
    """

    def __init__(self):
        """Not requested, not spinning."""
        self.requested = False
        self.spinning = False

    def __call__(self, *_signal_args):
        """Signal handler."""
        self.requested = True
        if not self.spinning:
            rclpy.try_shutdown()


def spin_nodes(nodes, stop: StopRequest, executor_cls=None) -> int:
    """
    Spin `nodes` until `stop` is requested, then destroy them, the executor and the context.

    The order matters: the context is shut down last, once the executor holds no callbacks.
    Uses the EventsExecutor (cheap with many nodes in one process) and loops on spin_once,
    because EventsExecutor.spin() ignores SIGINT in this rclpy (research notes); spin_once
    returns after a callback or 0.1 s, so a stop takes at most 0.1 s plus a callback.
    """
    stop.spinning = True
    if executor_cls is None:
        from rclpy.experimental import EventsExecutor as executor_cls
    executor = executor_cls()
    for node in nodes:
        executor.add_node(node)
    # the nodes that can finish (rig, player), found once: spin_once returns after every
    # message, and a bank has 32 nodes to ask
    finishing = [node for node in nodes if hasattr(type(node), 'finished')]
    try:
        while rclpy.ok() and not stop.requested:
            executor.spin_once(timeout_sec=0.1)
            if any(node.finished for node in finishing):
                break
    except ExternalShutdownException:
        pass
    except STOP_RACES:
        if rclpy.ok():
            raise
        # the context was shut down under a running callback (by a stop during the build, or
        # by a caller of our own): a stop, not an error
    finally:
        # a stop request from here on (a finished rig stopped by its launcher) finds the
        # process stopping already; ignored, because the interpreter's finalisation puts the
        # default SIGINT handling back and a SIGINT then kills the process (exit -2)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        for node in nodes:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


def run(make_nodes, args=None) -> int:
    """
    `main(args=None)` body of every executable: init, build nodes, spin, clean shutdown.

    `make_nodes()` returns a list of nodes. A ValueError while building them (a bad parameter,
    a config file with an unknown key or an impossible value, an unobservable observer design,
    an unreadable bag) is reported on the log, naming what is wrong, and gives exit code 2
    instead of a traceback. SIGINT and SIGTERM are handled by `StopRequest` (installed after
    rclpy's handler, which it replaces; it also undoes a shell's `node &` ignoring SIGINT, as
    rclpy's did).
    """
    rclpy.init(args=args)
    stop = StopRequest()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop)
    try:
        nodes = make_nodes()
    except STOP_RACES:
        if rclpy.ok():
            raise
        rclpy.try_shutdown()   # stopped while the nodes were being built
        return 0
    except ValueError as exc:
        if not rclpy.ok():   # a stop during the build can surface as any error
            return 0
        rclpy.logging.get_logger('rotor_crack_monitor').error(str(exc))
        rclpy.try_shutdown()
        return 2
    return spin_nodes(nodes, stop)


class StartGate:
    """
    When a publisher of recorded or simulated streams may start, and when it may exit.

    Start: every publisher in `publishers` has at least `wait_for` matched subscriptions
    (subscribers create their subscriptions a few ms apart, and a block published before the
    last one matches is lost to it), and that has held for `delay_s` (a publisher sees a match
    before the subscriber is ready to receive). Exit: `linger_s` after `done()`, so reliable
    transports deliver the last messages before the process ends. Given `node`, the start is
    logged with the subscribers matched on the first publisher's topic (which nodes the count
    was made of: a dashboard or a process that just died counts too).
    """

    def __init__(self, publishers, wait_for: int, delay_s: float, linger_s: float = 1.0,
                 node=None):
        """Gate on `publishers` (rclpy Publisher list), `wait_for` [-], `delay_s` [s]."""
        self._node = node
        self._publishers = list(publishers)
        self._wait_for = int(wait_for)
        self._delay_s = float(delay_s)
        self._linger_s = float(linger_s)
        self._ready_at = None
        self._done_at = None
        self.started_at = None  # time.monotonic() of the start [s]

    def ready(self) -> bool:
        """Return True once started; start when the subscribers have matched long enough."""
        if self.started_at is not None:
            return True
        now = time.monotonic()
        if not all(p.get_subscription_count() >= self._wait_for for p in self._publishers):
            self._ready_at = None
            return False
        self._ready_at = self._ready_at or now
        if now - self._ready_at < self._delay_s:
            return False
        self.started_at = now
        if self._node is not None and self._wait_for > 0:
            topic = self._publishers[0].topic_name
            names = sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                           for i in self._node.get_subscriptions_info_by_topic(topic))
            self._node.get_logger().info(
                f'starting: {len(names)} subscriber(s) matched on {topic}: {", ".join(names)}')
        return True

    def done(self) -> None:
        """Mark the last message published; `finished` turns True `linger_s` later."""
        if self._done_at is None:
            self._done_at = time.monotonic()

    @property
    def is_done(self) -> bool:
        """Return True once `done()` was called."""
        return self._done_at is not None

    @property
    def finished(self) -> bool:
        """Return True when the publisher may exit."""
        return self._done_at is not None and time.monotonic() - self._done_at > self._linger_s
