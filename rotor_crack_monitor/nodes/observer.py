# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`observer`: one augmented-state observer for one candidate node q (paper Figure 4).

Subscribes to the three rig streams, assembles them into sample blocks
(`io.sync.RigBlockAssembler`), runs `core.bank.ObserverBank` for its single candidate and
publishes, under `/crack_monitor/qNN/`:

- `estimates`: blocks (n, 3) of t [s], x_hat_a [m], v_hat_a [m/s];
- `indicators`: one row per finished window (`io.contract.indicator_channels`): mean,
  absolute mean, mean absolute value and standard deviation of x_hat_a and v_hat_a, the 1X..4X
  coefficients of x_hat_a; and its health on `/diagnostics`.

The observer state starts from the first block it receives, so for windows that line up over
the bank every observer must see the record from the same first sample (the rig's and the
player's `wait_for_subscribers`).
"""

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core import bank as bank_mod
from rotor_crack_monitor.core import config as config_mod
from rotor_crack_monitor.core.indicators import IndicatorAccumulator
from rotor_crack_monitor.core.model import build_model
from rotor_crack_monitor.core.reduction import reduce_model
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
)


class SharedModels:
    """The rig model, its reduction and the monitor config, built once per process."""

    def __init__(self, rig_config: str = '', monitor_config: str = ''):
        """Load the two config files (empty: packaged defaults) and build the models."""
        self.rig = config_mod.load_rig(rig_config or None)
        self.monitor = bank_mod.load_monitor(monitor_config or None)
        self.model = build_model(self.rig)
        self.reduced = reduce_model(self.model, self.monitor.observer.n_modes)


class Observer(Node):
    """Observer of one candidate node; see the module docstring for its topics."""

    def __init__(self, shared: SharedModels = None, node_name: str = None, **kwargs):
        """Declare parameters, design the observer, subscribe to the rig streams."""
        p_name = node_name or 'observer'
        super().__init__(p_name, **kwargs)
        p = common.declare_parameters(self, PARAMS)
        self.candidate = p['candidate']
        if shared is None:
            shared = SharedModels(p['rig_config'], p['monitor_config'])
        monitor = shared.monitor
        try:
            self.bank = bank_mod.ObserverBank(shared.model, [self.candidate], monitor.auxiliary,
                                              monitor.observer, reduced=shared.reduced)
        except ValueError as exc:
            raise ValueError(f'{self.get_name()}: {exc}') from exc
        self.accumulator = IndicatorAccumulator(monitor.indicators, self.bank.sample_period_s)
        self._indicator_channels = contract.indicator_channels(monitor.indicators.n_harmonics)
        self.assembler = RigBlockAssembler()
        ns = contract.candidate_namespace(self.candidate)
        self._estimates_pub = self.create_publisher(Float64MultiArray, f'{ns}/estimates',
                                                    common.stream_qos())
        self._indicators_pub = self.create_publisher(Float64MultiArray, f'{ns}/indicators',
                                                     common.status_qos())
        for spec in (contract.PROBES, contract.AMB_FORCE, contract.SHAFT):
            self.create_subscription(Float64MultiArray, spec.topic,
                                     lambda msg, s=spec: self._on_block(s, msg),
                                     common.stream_subscriber_qos())
        self._diagnostics = common.DiagnosticsPublisher(self)
        self.samples_processed = 0
        self.windows_published = 0
        self.rejected_blocks = 0
        self._last_problem = ''
        self.create_timer(1.0, self._publish_diagnostics)

    def _on_block(self, spec, msg):
        try:
            block, _channels = contract.decode_multiarray(msg)
            contract.check_block(block, spec)
            records = self.assembler.add(spec.topic, block)
        except (BlockDecodeError, ValueError) as exc:
            self.rejected_blocks += 1
            self._last_problem = f'{spec.topic}: {exc}'
            self.get_logger().warning(f'rejected block: {self._last_problem}')
            return
        for record in records:
            self._process(record)

    def _process(self, record):
        out = self.bank.update(record)
        self.samples_processed += len(out)
        est = np.column_stack([out.t_s, out.aux_displacement[:, 0], out.aux_velocity[:, 0]])
        self._estimates_pub.publish(common.block_message(est, contract.ESTIMATE_CHANNELS))
        for window in self.accumulator.update(out):
            rows = contract.indicators_to_rows(window.indicators)
            self._indicators_pub.publish(common.block_message(rows, self._indicator_channels))
            self.windows_published += 1

    def _publish_diagnostics(self):
        problems = self.rejected_blocks + self.assembler.dropped
        level = common.WARN if problems else common.OK
        message = self._last_problem or ('waiting for rig data' if not self.samples_processed
                                         else 'running')
        self._diagnostics.publish([common.diagnostic_status(self, level, message, {
            'candidate node': self.candidate,
            'samples processed': self.samples_processed,
            'windows published': self.windows_published,
            'rejected blocks': self.rejected_blocks,
            'incomplete blocks dropped': self.assembler.dropped,
        })])


def main(args=None):
    """Run one observer (parameter `candidate`) until SIGINT/SIGTERM."""
    return common.run(lambda: [Observer()], args)


if __name__ == '__main__':
    raise SystemExit(main())
