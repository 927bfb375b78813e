# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Assemble the three rig streams into `RigRecord` blocks (no rclpy).

The rig publishes one block on each of `/rig/probes`, `/rig/amb_force` and `/rig/shaft` for
the same samples (the same `t[s]` column). Messages of the three topics can arrive in any
order, so a subscriber hands each decoded block to `RigBlockAssembler.add` and gets back the
`RigRecord`s that became complete, oldest first. Blocks are matched on their first sample
time (bit-identical on the three topics, since one rig writes them).

A block that never finds its partners (a topic missing or lost) is dropped, and counted in
`dropped` (and per missing topic in `missing`), as soon as it is known to be dead or once
`max_pending` newer blocks are waiting, so that memory stays bounded and the caller can
report it. Known dead: each topic is delivered in order (reliable QoS, one publisher), so
when a newer block of a topic has arrived, an older incomplete block that lacks that topic
will never get it. A late topic (its blocks arrive after the others', fewer than
`max_pending` blocks late) loses nothing.

Errors (`ValueError`, naming the topic): an unknown topic, a block with no samples, a block
that is not newer than the last one of its topic (duplicate or out of order) or than the last
assembled sample. The assembler state is unchanged by a rejected block.
"""

from collections import OrderedDict

import numpy as np

from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io.contract import AMB_FORCE
from rotor_crack_monitor.io.contract import PROBES
from rotor_crack_monitor.io.contract import rig_streams
from rotor_crack_monitor.io.contract import SHAFT

TOPICS = (PROBES.topic, AMB_FORCE.topic, SHAFT.topic)


class RigBlockAssembler:
    """Match the per-topic blocks of the rig streams into complete RigRecords."""

    def __init__(self, max_pending: int = 50, rig=1):
        """
        Keep at most `max_pending` incomplete sample blocks [-] waiting for partners.

        :param rig: the rig config fixing the probe and force blocks' columns
            (`contract.rig_streams`: y1..y{2P} of P probe pairs, one [Fx, Fy] per exciter), or
            the number of force pairs of a rig with three probe pairs.
        """
        if max_pending < 1:
            raise ValueError(f'max_pending must be >= 1, got {max_pending}')
        self.max_pending = max_pending
        self.specs = rig_streams(rig)
        self._pending = OrderedDict()  # first sample time [s] -> {topic: block (n, c)}
        self.dropped = 0               # incomplete blocks given up [-]
        self.missing = dict.fromkeys(TOPICS, 0)  # dropped blocks lacking each topic [-]
        self.last_t_s = None           # time of the last sample handed out [s]
        self._last_key = {}            # topic -> first sample time of its newest block [s]

    def reset(self):
        """Forget pending blocks and the time order (a new run, e.g. a restarted rig)."""
        self._pending.clear()
        self._last_key.clear()
        self.last_t_s = None

    def add(self, topic: str, block: np.ndarray) -> list:
        """
        Add one decoded block (n, c) of `topic` (with its t column); return completed records.

        Raises ValueError (module docstring) for a block it cannot use; the state is then
        unchanged.
        """
        if topic not in TOPICS:
            raise ValueError(f'not a rig stream: {topic!r} (expected one of {TOPICS})')
        block = np.asarray(block)
        n_channels = self.specs[topic].n_channels
        if block.ndim != 2 or block.shape[1] != n_channels:
            raise ValueError(f'{topic}: block shape {block.shape}, expected (n, {n_channels})')
        if block.shape[0] == 0:
            raise ValueError(f'{topic}: block has no samples')
        key = float(block[0, 0])
        if not np.isfinite(key):
            raise ValueError(f'{topic}: block starts at a non-finite time {key!r}')
        last = self._last_key.get(topic)
        if last is not None and key <= last:
            raise ValueError(f'{topic}: block starting at t = {key!r} s is a duplicate or out '
                             f'of order (last block of this topic started at {last!r} s)')
        if self.last_t_s is not None and key <= self.last_t_s:
            raise ValueError(f'{topic}: block starting at t = {key!r} s is not newer than the '
                             f'last assembled sample (t = {self.last_t_s!r} s)')
        self._last_key[topic] = key
        parts = self._pending.setdefault(key, {})
        parts[topic] = block
        if len(self._pending) > 1 and next(reversed(self._pending)) != key:
            # Blocks of different topics may arrive in any order: keep pending sorted by time
            self._pending = OrderedDict(sorted(self._pending.items()))
        done = []
        while self._pending:
            first_key, first = next(iter(self._pending.items()))
            if self.last_t_s is not None and first_key <= self.last_t_s:
                self._pending.popitem(last=False)   # overlapped by an assembled block
                self.dropped += 1
                continue
            if len(first) == len(TOPICS):
                self._pending.popitem(last=False)
                record = self._record(first)
                if record is not None:
                    done.append(record)
                continue
            lacking = [t for t in TOPICS if t not in first]
            dead = any(self._last_key.get(t, -np.inf) > first_key for t in lacking)
            if dead or len(self._pending) > self.max_pending:
                self._pending.popitem(last=False)
                self.dropped += 1
                for t in lacking:
                    self.missing[t] += 1
            else:
                break
        return done

    def _record(self, parts: dict):
        """
        Build the RigRecord from the three blocks of one set of samples.

        Return None if the blocks disagree.
        """
        probes, amb, shaft = (parts[t] for t in TOPICS)
        t = probes[:, 0]
        if not (amb.shape[0] == shaft.shape[0] == t.shape[0]
                and np.array_equal(amb[:, 0], t) and np.array_equal(shaft[:, 0], t)):
            self.dropped += 1
            return None
        self.last_t_s = float(t[-1])
        return RigRecord(t_s=t.copy(), probes_m=probes[:, 1:].copy(),
                         amb_force_n=amb[:, 1:].copy(), shaft_angle_rad=shaft[:, 1].copy(),
                         shaft_speed_rad_s=shaft[:, 2].copy())

    @property
    def n_pending(self) -> int:
        """Number of incomplete sample blocks waiting for partners [-]."""
        return len(self._pending)
