# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Raw waveforms around events: a ring buffer of raw messages and the event window, without rclpy.

Condition monitoring keeps the trend continuously and the raw waveforms only around events.
`EventCapture` holds the last ``pre_s`` seconds of raw (CDR) messages of the event topics, by
receive time, in a ring buffer. A trigger at receive time ``t`` opens an event bag (a new
rosbag2 directory, written by `io.bagsplit.SplitBagWriter`, the main bag's writer) and writes
every buffered message received at ``t - pre_s`` or later; every message received up to
``t + post_s`` follows. A trigger while an event is open extends it: the same bag, its end moved
to ``trigger + post_s``. The event is closed by the first message (or `poll`) after its end.

Latched topics (``/rig/info``): their last message is kept apart from the ring buffer and
written first into every event bag (log time: the event's start), so each event names its rig.

Memory: the ring buffer holds at most ``pre_s`` seconds of messages and at most ``max_bytes``
bytes of CDR payload (the oldest dropped first; plus about 100 B of bookkeeping a message).
The rig streams at 1 kHz in blocks of 50 samples (probes 6 + 1 time channel, forces 2 + 1,
shaft 2 + 1: 13 float64 a sample, 109 kB/s of CDR, measured in test/test_events.py) need
about 110 kB per second of ``pre_s``: 2 s pre-trigger hold about 0.22 MB. An event bag is
closed early once ``max_bytes`` of messages are written to it (`truncated`).
"""

import collections
from dataclasses import dataclass
import pathlib
import time

from rotor_crack_monitor.io import bagsplit


@dataclass
class EventStatus:
    """What an `EventCapture` has done: events, triggers, bytes."""

    events_captured: int = 0       # event bags closed [-]
    triggers: int = 0              # triggers seen (opening or extending) [-]
    extensions: int = 0            # triggers that extended an open event [-]
    truncated: int = 0             # events closed early at max_bytes [-]
    messages_written: int = 0      # messages written to event bags [-]
    buffered_bytes: int = 0        # CDR bytes in the ring buffer now [B]
    buffered_messages: int = 0     # messages in the ring buffer now [-]
    last_event: str = ''           # directory of the last event bag ('' before the first)


def event_dir_name(t_ns: int, reason: str) -> str:
    """Return ``<UTC time>_<reason>`` for an event triggered at `t_ns` [ns since the epoch]."""
    stamp = time.strftime('%Y%m%d_%H%M%S', time.gmtime(t_ns // 1_000_000_000))
    ms = (t_ns // 1_000_000) % 1000
    safe = ''.join(c if c.isalnum() or c in '-_' else '-' for c in reason) or 'event'
    return f'{stamp}_{ms:03d}_{safe}'


class EventCapture:
    """
    The ring buffer and the open event (module docstring). Feed it messages and triggers.

    `add_topic` registers a topic; `add` a message with its receive time [ns]; `trigger`
    opens or extends an event; `poll` closes an event whose end has passed; `close` at
    shutdown closes an open event (its bag complete, possibly shorter than ``post_s``).
    """

    def __init__(self, events_dir, pre_s: float, post_s: float, max_bytes: int,
                 policy: bagsplit.SplitPolicy = None):
        """
        Prepare a capture writing event bags under `events_dir` (created at the first event).

        :param pre_s: seconds before a trigger kept and written [s], >= 0.
        :param post_s: seconds after the (last) trigger written [s], >= 0.
        :param max_bytes: bound of the ring buffer and of one event bag's messages [B], > 0.
        :param policy: split policy of each event bag (None: one file).
        """
        if not pre_s >= 0.0 or not post_s >= 0.0 or pre_s == float('inf') \
                or post_s == float('inf'):
            raise ValueError(f'pre_s {pre_s!r} s and post_s {post_s!r} s: must be finite '
                             'and >= 0')
        if not int(max_bytes) > 0:
            raise ValueError(f'max_bytes {max_bytes!r} B: must be > 0')
        self.events_dir = pathlib.Path(events_dir)
        self.pre_ns = int(round(pre_s * 1e9))
        self.post_ns = int(round(post_s * 1e9))
        self.max_bytes = int(max_bytes)
        self.policy = policy
        self._topics = {}                    # topic: (msgtype, qos, latched)
        self._latched = {}                   # topic: last raw message
        self._ring = collections.deque()     # (receive time [ns], topic, raw)
        self._writer = None
        self._end_ns = 0
        self._start_ns = 0
        self._event_bytes = 0
        self._reasons = []
        self.status = EventStatus()

    # -- feeding ---------------------------------------------------------------------------
    def add_topic(self, topic, msgtype, qos=None, *, latched=False):
        """Register an event topic (type name, contract QoS dict); also in an open event."""
        if topic in self._topics:
            return
        self._topics[topic] = (msgtype, qos, bool(latched))
        if self._writer is not None:
            self._writer.add_raw_connection(topic, msgtype, qos, latched=latched)

    def add(self, topic, raw, t_ns: int):
        """Take one raw message of a registered topic received at `t_ns` [ns]."""
        t_ns = int(t_ns)
        data = bytes(raw)
        if self._writer is not None and t_ns > self._end_ns:
            self._close_event()
        if self._topics[topic][2]:
            self._latched[topic] = data
        else:
            self._ring.append((t_ns, topic, data))
            self.status.buffered_bytes += len(data)
            self._evict(t_ns)
        if self._writer is not None:
            self._write(topic, data, t_ns)

    def trigger(self, t_ns: int, reason: str) -> str:
        """
        Trigger an event at receive time `t_ns` [ns]; return 'opened' or 'extended'.

        :raises bagsplit.BagError: the event directory cannot be created.
        """
        t_ns = int(t_ns)
        self.status.triggers += 1
        if self._writer is not None and t_ns <= self._end_ns:
            self._end_ns = max(self._end_ns, t_ns + self.post_ns)
            self.status.extensions += 1
            self._reasons.append(reason)
            self._writer.update_custom_data(self._custom())
            return 'extended'
        if self._writer is not None:
            self._close_event()
        self._open_event(t_ns, reason)
        return 'opened'

    def poll(self, now_ns: int) -> bool:
        """Close the open event if its end is before `now_ns` [ns]; return True if closed."""
        if self._writer is not None and int(now_ns) > self._end_ns:
            self._close_event()
            return True
        return False

    def flush(self):
        """Write the open event's pending chunk to its file (as the main bag's flush)."""
        if self._writer is not None:
            self._writer.flush()

    def close(self):
        """Close an open event (shutdown)."""
        if self._writer is not None:
            self._close_event()

    # -- state -----------------------------------------------------------------------------
    @property
    def current(self) -> str:
        """Return the directory of the event being written ('' when none)."""
        return str(self._writer.path) if self._writer is not None else ''

    @property
    def end_ns(self) -> int:
        """Return the receive time [ns] the open event ends at (0 when none)."""
        return self._end_ns if self._writer is not None else 0

    # -- internals -------------------------------------------------------------------------
    def _evict(self, now_ns):
        ring, status = self._ring, self.status
        while ring and (ring[0][0] < now_ns - self.pre_ns
                        or status.buffered_bytes > self.max_bytes):
            status.buffered_bytes -= len(ring.popleft()[2])
        status.buffered_messages = len(ring)

    def _custom(self):
        return {'rotor_crack_monitor.event.reasons': ','.join(self._reasons),
                'rotor_crack_monitor.event.start_ns': str(self._start_ns),
                'rotor_crack_monitor.event.end_ns': str(self._end_ns),
                'rotor_crack_monitor.event.pre_trigger_s': repr(self.pre_ns / 1e9),
                'rotor_crack_monitor.event.post_trigger_s': repr(self.post_ns / 1e9)}

    def _open_event(self, t_ns, reason):
        name = event_dir_name(t_ns, reason)
        path, n = self.events_dir / name, 0
        while path.exists():
            n += 1
            path = self.events_dir / f'{name}_{n}'
        self.events_dir.mkdir(parents=True, exist_ok=True)
        self._start_ns = t_ns - self.pre_ns
        self._end_ns = t_ns + self.post_ns
        self._reasons = [reason]
        self._event_bytes = 0
        writer = bagsplit.SplitBagWriter(path, self.policy, custom_data=self._custom())
        writer.__enter__()
        self._writer = writer
        for topic, (msgtype, qos, latched) in self._topics.items():
            writer.add_raw_connection(topic, msgtype, qos, latched=latched)
        first = next((t for t, _topic, _d in self._ring if t >= self._start_ns), t_ns)
        for topic, data in self._latched.items():
            self._write(topic, data, min(first, t_ns))
        for t, topic, data in list(self._ring):
            if t >= self._start_ns and self._writer is not None:
                self._write(topic, data, t)

    def _write(self, topic, data, t_ns):
        self._writer.write_raw(topic, data, t_ns)
        self.status.messages_written += 1
        self._event_bytes += len(data)
        if self._event_bytes >= self.max_bytes:
            self.status.truncated += 1
            self._close_event()

    def _close_event(self):
        writer, self._writer = self._writer, None
        writer.update_custom_data(self._custom())
        writer.close()
        self.status.events_captured += 1
        self.status.last_event = str(writer.path)


class SpeedTransient:
    """
    A speed-transient trigger: the shaft speed changing faster than a rate, on its rising edge.

    Fed the blocks of ``/rig/shaft`` (rig time [s], speed [rad/s]); the rate is the change of
    the block mean speed over the last ``span_s`` of rig time divided by that time [rad/s^2].
    `add` returns True once when ``|rate|`` reaches ``threshold_rad_s2``, and again only after
    it has fallen below (a run-up of a minute is one trigger, extended by nothing).
    """

    def __init__(self, threshold_rad_s2: float, span_s: float = 1.0):
        """:param threshold_rad_s2: |d speed / dt| that triggers [rad/s^2], > 0; span_s [s]."""
        if not threshold_rad_s2 > 0.0 or not span_s > 0.0:
            raise ValueError(f'threshold {threshold_rad_s2!r} rad/s^2 and span {span_s!r} s: '
                             'must be > 0')
        self.threshold = float(threshold_rad_s2)
        self.span_s = float(span_s)
        self._means = collections.deque()     # (block mean time [s], mean speed [rad/s])
        self._over = False
        self.rate_rad_s2 = 0.0                # the last rate estimate [rad/s^2]

    def add(self, t_s, speed_rad_s) -> bool:
        """Take one block (times [s], speeds [rad/s]); return True at a rising edge."""
        if len(t_s) == 0:
            return False
        t = float(sum(t_s) / len(t_s))
        self._means.append((t, float(sum(speed_rad_s) / len(speed_rad_s))))
        while len(self._means) > 2 and self._means[1][0] <= t - self.span_s:
            self._means.popleft()
        t0, w0 = self._means[0]
        if t - t0 < 0.5 * self.span_s:
            return False
        self.rate_rad_s2 = (self._means[-1][1] - w0) / (t - t0)
        over = abs(self.rate_rad_s2) >= self.threshold
        rising, self._over = over and not self._over, over
        return rising
