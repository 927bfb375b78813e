# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`order_tracker`: the 1X and 2X vectors of the probes (y1..y{2P}) against speed, live.

Subscribes to the three rig streams, assembles them into sample blocks
(`io.sync.RigBlockAssembler`), feeds them to `core.monitor.order_tracking.OrderTracker` (the
fit of `track_orders`, on blocks of `revolutions` shaft revolutions of the measured angle) and
publishes one row per completed block on `crack_monitor/orders` (`io.contract.order_channels`):
the block's last and mean sample times [s], its mean speed [Hz], and per order and probe the
peak-to-peak amplitude [m] and phase lag [deg], the Bode convention of `report`. The bridge
serves the topic like any other (its default `crack_monitor/*`), and the packaged Foxglove
layout plots it against speed; the recorder records it like any other.

Why a node of its own and not the bridge: the bridge re-logs raw CDR without decoding and
matches whatever QoS a publisher offers, while order tracking needs the decoded, synchronised
probe and shaft samples, every one of them (reliable); and the vectors should exist (and be
recorded) whether or not a Foxglove dashboard is connected.

The grid of blocks starts at the first sample received, so rows equal `track_orders` on the
samples from that one on. Bad input never stops the node; it is counted and named on the log
and on `/diagnostics` (WARN in that period):

- a block that breaks the contract, or a duplicate or older one, is rejected; samples whose
  partner topic is missing are dropped (`io.sync.RigBlockAssembler`);
- a gap in the sample times (more than 1.5 sample periods), or a shaft angle that does not
  increase (shaft at rest or turning backwards, a restarted source), restarts the tracker at
  the next block: the block being filled is discarded, never fitted across the gap;
- no rig data for `stale_timeout_s` is STALE; data that then arrives is a new run and
  restarts the tracker.
"""

import time

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.monitor.order_tracking import OrderTracker
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.contract import BlockDecodeError
from rotor_crack_monitor.io.sync import RigBlockAssembler
from rotor_crack_monitor.nodes import common

GAP_FACTOR = 1.5    # a step between blocks longer than this many sample periods is a gap [-]
MAX_ORDER = 16      # highest order accepted [-]

PARAMS = (
    common.Param('revolutions', 8.0, 'shaft revolutions per row, i.e. per point of the Bode '
                 'and polar plots [-]; the vectors are fitted over them', 1.0, 1000.0,
                 read_only=True),
    common.Param('orders', [1, 2], f'orders k tracked (1X, 2X, ...) [-]: strictly increasing, '
                 f'1 .. {MAX_ORDER}', read_only=True),
    common.Param('stale_timeout_s', 2.0, 'no rig data for this long after data has flowed is '
                 'STALE; later data is a new run [s]', 0.1, 3600.0),
    common.Param('rig_config', '', 'rig YAML (its probe pairs and exciters fix the /rig/probes '
                 'and /rig/amb_force channels); '
                 'empty: the packaged rig.yaml', read_only=True),
)


def check_params(values: dict):
    """Return why the parameter `values` are unusable, or None."""
    orders = list(values['orders'])
    if not orders or any(not 1 <= k <= MAX_ORDER for k in orders) \
            or any(b <= a for a, b in zip(orders, orders[1:])):
        return (f'orders {orders}: want a strictly increasing list of orders in '
                f'1 .. {MAX_ORDER}, e.g. [1, 2]')
    return None


class OrderTrackerNode(Node):
    """Live order tracking of the probes; see the module docstring for its topics."""

    def __init__(self, **kwargs):
        """Declare parameters, subscribe to the rig streams, advertise the orders topic."""
        super().__init__('order_tracker', **kwargs)
        p = common.declare_parameters(self, PARAMS, check_params)
        self.tracker = OrderTracker(orders=p['orders'], revolutions=p['revolutions'])
        # the rig fixes the probe channels y1..y{2P} (one row column pair per probe) and the
        # force block's [Fx, Fy] per exciter (unused here, but checked)
        rig = config_mod.load_rig(p['rig_config'] or None)
        self._streams = contract.rig_streams(rig)
        self._channels = contract.order_channels(self.tracker.orders,
                                                 contract.probes_spec(rig).names[1:])
        self.assembler = RigBlockAssembler(rig=rig)
        self._pub = self.create_publisher(Float64MultiArray, contract.ORDERS_NAME,
                                          common.stream_qos())
        for spec in self._streams.values():
            self.create_subscription(Float64MultiArray, spec.name,
                                     lambda msg, s=spec: self.on_block(s, msg),
                                     common.stream_subscriber_qos())
        self._diagnostics = common.DiagnosticsPublisher(self)
        self.rows_published = 0
        self.rejected_blocks = 0
        self.restarts = 0
        self.speed_hz = None        # mean speed of the last row [Hz]
        self._last_t = None         # last sample fed to the tracker [s]
        self._dt = None             # sample period seen in the blocks [s]
        self._last_data = None      # monotonic time of the last rig block [s]
        self._stale = False
        self._problems = []
        self._reported_drops = 0
        self.create_timer(1.0, self._publish_diagnostics)

    def _problem(self, text):
        self._problems.append(text)
        self.get_logger().warning(text, throttle_duration_sec=1.0)

    def _restart(self, reason):
        self.tracker.reset()
        self._last_t = None
        self.restarts += 1
        self._problem(f'order tracking restarted: {reason}')

    def on_block(self, spec, msg):
        """Take one message of rig stream `spec` (an `io.contract` stream)."""
        if self._stale:   # the rig was silent: a new run, its times may start over
            self._stale = False
            self.assembler.reset()
            self._restart('rig data resumed after silence')
        self._last_data = time.monotonic()
        try:
            block, channels = contract.decode_multiarray(msg)
            contract.check_stream_block(block, channels, spec)
            records = self.assembler.add(spec.topic, block)
        except (BlockDecodeError, ValueError) as exc:
            self.rejected_blocks += 1
            self._problem(common.rejected_block_message(spec.topic, exc))
            return
        for record in records:
            self._process(record)

    def _process(self, record):
        t = record.t_s
        if t.size > 1:
            self._dt = float(np.median(np.diff(t)))
        if self._last_t is not None and self._dt is not None \
                and t[0] - self._last_t > GAP_FACTOR * self._dt:
            self._restart(f'gap of {t[0] - self._last_t - self._dt:.4g} s in the samples '
                          f'before t = {t[0]:.4f} s')
        try:
            track = self.tracker.update(t, record.probes_m, record.shaft_angle_rad,
                                        record.shaft_speed_rad_s)
        except ValueError as exc:
            self._restart(f'{exc} (t = {t[0]:.4f} .. {t[-1]:.4f} s)')
            return
        self._last_t = float(t[-1])
        for row in contract.orders_to_rows(track):
            self._pub.publish(common.block_message(row[None, :], self._channels))
            self.rows_published += 1
            self.speed_hz = float(row[2])

    def _publish_diagnostics(self):
        timeout = self.get_parameter('stale_timeout_s').value
        silent_s = None if self._last_data is None else time.monotonic() - self._last_data
        if silent_s is not None and silent_s > timeout:
            self._stale = True
        drops = self.assembler.dropped - self._reported_drops
        self._reported_drops = self.assembler.dropped
        if drops:
            self._problems.append(f'{drops} incomplete blocks dropped (a rig topic missing or '
                                  'late)')
        if self._stale:
            level, message = common.STALE, f'no rig data for {silent_s:.1f} s'
        elif self._problems:
            level, message = common.WARN, self._problems[-1]
            if len(self._problems) > 1:
                message += f' (and {len(self._problems) - 1} more problems)'
        else:
            level = common.OK
            message = 'running' if self.rows_published else 'waiting for rig data'
        problems = ' | '.join(dict.fromkeys(self._problems))[:2000]
        self._problems = []
        self._diagnostics.publish([common.diagnostic_status(self, level, message, {
            'orders': ','.join(f'{k}X' for k in self.tracker.orders),
            'revolutions per row': f'{self.tracker.revolutions:g}',
            'rows published': self.rows_published,
            'rejected blocks': self.rejected_blocks,
            'incomplete blocks dropped': self.assembler.dropped,
            'restarts': self.restarts,
            'speed of the last row (Hz)': '' if self.speed_hz is None else f'{self.speed_hz:.4f}',
            'problems this period': problems,
        })])


def main(args=None):
    """Run the order tracker until SIGINT/SIGTERM."""
    return common.run(lambda: [OrderTrackerNode()], args)


if __name__ == '__main__':
    raise SystemExit(main())
