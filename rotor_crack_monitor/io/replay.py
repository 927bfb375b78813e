# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A bag's messages replayed in a loop with a continuous rig clock (no rclpy).

A monitor rejects a rig block that is not newer than the last one (`io.sync`), so a bag
replayed again from its first message would be refused from the second pass on. Pass k
(0, 1, ...) of `LoopedReplay` therefore shifts the rig streams' time column (column 0,
``t[s]``) by k times the record's `period_s` (its sample span plus one sample period: the
first sample of pass k + 1 follows the last of pass k at exactly one sample period, so the
monitor sees no gap), and the unwrapped shaft angle by k times `angle_step_rad` (its advance
over the record plus one sample at the last speed: the angle stays continuous, so channel
health sees no jump). The signals themselves jump at the joint (the record's end and start
are different states): the observers take it as a disturbance and settle.

Only the rig block streams are rewritten (their CDR bytes patched in place: the float64
data of a `std_msgs/msg/Float64MultiArray` are the last 8 n c bytes of its CDR); the latched
``rig/info`` is replayed in the first pass only, and other topics are replayed unchanged in
every pass. Log times of pass k are shifted by k `period_s` too (the replay's timing).
"""

import numpy as np

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract

_RIG = {spec.name for spec in contract.RIG_STREAMS.values()}   # relative names
_SHAFT = contract.SHAFT.name


class LoopedReplay:
    """
    The messages of one bag, pass by pass.

    :param messages: [(topic, msgtype, log time [ns], CDR bytes)] in log-time order
        (`io.bag.read_raw`).
    :param names: {bag topic: name as published} (the player's `replay_names`), relative
        names for the rig streams.
    """

    def __init__(self, messages, names: dict):
        """Find the rig blocks, where their data lie in the CDR, and the loop's shifts."""
        self.messages = list(messages)
        if not self.messages:
            raise ValueError('no messages to replay')
        self.names = dict(names)
        ts = bagio.typestore()
        self._data = {}    # message index -> (offset of the data [B], (n, c))
        #: {message index: samples} of the rig/probes blocks [-]
        self.probe_samples = {}
        t_first = t_last = dt = None
        angle = {}         # first/last angle [rad], last speed [rad/s]
        for i, (topic, msgtype, _t, raw) in enumerate(self.messages):
            if self.names.get(topic) not in _RIG or msgtype != contract.FLOAT64_MULTIARRAY:
                continue
            try:
                msg = ts.deserialize_cdr(raw, msgtype)
            except Exception as exc:   # rosbags' SerdeError and what its parsers raise
                raise ValueError(f'{topic}: not a readable {msgtype}: {exc}') from exc
            data = np.asarray(msg.data, dtype=float)
            n, c = int(msg.layout.dim[0].size), int(msg.layout.dim[1].size)
            offset = len(raw) - 8 * data.size
            if data.size != n * c or not np.array_equal(
                    np.frombuffer(raw, '<f8', data.size, offset), data, equal_nan=True):
                raise ValueError(f'{topic}: a block whose data are not the end of its CDR')
            self._data[i] = (offset, (n, c))
            if self.names[topic] == contract.PROBES.name:
                self.probe_samples[i] = n
            block = data.reshape(n, c)
            if t_first is None or block[0, 0] < t_first:
                t_first = float(block[0, 0])
            if t_last is None or block[-1, 0] > t_last:
                t_last = float(block[-1, 0])
            if dt is None and n >= 2:
                dt = float(block[1, 0] - block[0, 0])
            if self.names[topic] == _SHAFT and c >= 3:
                angle.setdefault('first', float(block[0, 1]))
                angle['last'], angle['speed'] = float(block[-1, 1]), float(block[-1, 2])
        if self._data and dt is None:
            raise ValueError('no rig block of two samples or more: the sample period is unknown')
        #: shift of the rig clock and of the log times per pass [s]
        self.period_s = 0.0 if t_first is None else t_last - t_first + dt
        #: shift of the unwrapped shaft angle per pass [rad]
        self.angle_step_rad = (angle['last'] - angle['first'] + angle['speed'] * dt
                               if angle else 0.0)
        t_log = [m[2] for m in self.messages]
        # the log-time span of a pass: the rig clock's when there are rig blocks
        self.period_ns = (int(round(self.period_s * 1e9)) if self._data
                          else max(t_log) - min(t_log) + 1)

    def __len__(self):
        """Messages per pass [-]."""
        return len(self.messages)

    def message(self, k: int, i: int):
        """
        Return message `i` of pass `k`: (topic, log time [ns], CDR bytes), or None.

        None: a latched ``rig/info`` after the first pass (not replayed again).
        """
        topic, msgtype, t_ns, raw = self.messages[i]
        if k == 0:
            return topic, t_ns, raw
        if self.names.get(topic) == contract.RIG_INFO_NAME:
            return None
        t_ns += k * self.period_ns
        where = self._data.get(i)
        if where is None:
            return topic, t_ns, raw
        offset, shape = where
        block = np.frombuffer(raw, '<f8', shape[0] * shape[1], offset).reshape(shape).copy()
        block[:, 0] += k * self.period_s
        if self.names[topic] == _SHAFT:
            block[:, 1] += k * self.angle_step_rad
        return topic, t_ns, raw[:offset] + block.astype('<f8').tobytes()
