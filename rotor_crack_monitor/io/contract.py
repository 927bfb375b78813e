# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The topic contract for high-rate sample streams (no rclpy import).

Every high-rate stream is a ``std_msgs/msg/Float64MultiArray`` carrying a block of samples,
row-major, shape ``(n_samples, n_channels)``:

* ``layout.dim[0]``: label ``sample``, size ``n``, stride ``n * c``;
* ``layout.dim[1]``: label ``name[unit],name[unit],...``, size ``c``, stride ``c``;
* ``layout.data_offset`` 0.

Column 0 is always ``t[s]``, the sample's time in seconds on the rig's clock (seconds since
the rig's time origin, not the epoch). The message has no header: the time column stamps
every sample. See ``docs/topic_contract.md``.
"""

import array
from dataclasses import dataclass
import re

import numpy as np

FLOAT64_MULTIARRAY = 'std_msgs/msg/Float64MultiArray'
STRING = 'std_msgs/msg/String'
SAMPLE_LABEL = 'sample'

_NAME_RE = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
_UNIT_RE = re.compile(r'[A-Za-z0-9_/^.*+-]+')
_CHANNEL_RE = re.compile(r'(?P<name>[A-Za-z_][A-Za-z0-9_]*)\[(?P<unit>[A-Za-z0-9_/^.*+-]+)\]')


class BlockDecodeError(ValueError):
    """A Float64MultiArray does not follow the block contract."""


@dataclass(frozen=True)
class Channel:
    """One column of a block: a name and its SI unit (``'1'`` for dimensionless)."""

    name: str
    unit: str

    def __post_init__(self):
        if not _NAME_RE.fullmatch(self.name or ''):
            raise ValueError(f'invalid channel name {self.name!r}: want [A-Za-z_][A-Za-z0-9_]*')
        if not _UNIT_RE.fullmatch(self.unit or ''):
            raise ValueError(
                f'invalid unit {self.unit!r} for channel {self.name!r}: want a non-empty '
                'unit of letters, digits and _/^.*+- (no spaces, brackets or commas)')

    @property
    def label(self):
        """Return ``name[unit]``."""
        return f'{self.name}[{self.unit}]'


TIME = Channel('t', 's')


@dataclass(frozen=True)
class BlockSpec:
    """A block stream: its topic and its channels (column 0 is always ``t[s]``)."""

    topic: str
    channels: tuple

    def __post_init__(self):
        channels = tuple(self.channels)
        object.__setattr__(self, 'channels', channels)
        if not channels or channels[0] != TIME:
            raise ValueError(f'{self.topic}: column 0 must be {TIME.label}')
        names = [c.name for c in channels]
        if len(set(names)) != len(names):
            raise ValueError(f'{self.topic}: duplicate channel names in {names}')

    @property
    def n_channels(self):
        """Return the number of columns, time included."""
        return len(self.channels)

    @property
    def label(self):
        """Return the ``layout.dim[1]`` label for this stream."""
        return format_channel_label(self.channels)

    @property
    def names(self):
        """Return the channel names in column order."""
        return tuple(c.name for c in self.channels)


def _ch(text):
    name, unit = text[:-1].split('[')
    return Channel(name, unit)


#: Displacement probes: pair 1 near bearing 1 (y1 horizontal, y2 vertical), pair 2 near the
#: AMB (y3, y4), pair 3 near bearing 2 (y5, y6). Metres.
PROBES = BlockSpec('/rig/probes', tuple(_ch(c) for c in (
    't[s]', 'y1[m]', 'y2[m]', 'y3[m]', 'y4[m]', 'y5[m]', 'y6[m]')))
#: Active magnetic bearing force on the shaft, horizontal and vertical. Newtons.
AMB_FORCE = BlockSpec('/rig/amb_force', tuple(_ch(c) for c in ('t[s]', 'fx[N]', 'fy[N]')))
#: Shaft rotation angle (rad, unwrapped) and speed (rad/s).
SHAFT = BlockSpec('/rig/shaft', tuple(_ch(c) for c in ('t[s]', 'angle[rad]', 'speed[rad/s]')))
#: The rig's block streams, by topic.
RIG_STREAMS = {s.topic: s for s in (PROBES, AMB_FORCE, SHAFT)}
#: Run metadata (rig config, crack, seed) as JSON in a std_msgs/msg/String, latched.
RIG_INFO_TOPIC = '/rig/info'

#: QoS for the rig block streams (publisher side). RELIABLE so that a subscriber that falls
#: briefly behind gets retransmissions instead of gaps (every observer needs every sample);
#: depth 50 blocks = 0.5 s at 100 blocks/s of slack; VOLATILE, no replay to late joiners.
QOS_BLOCK_STREAM = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 50,
    'durability': 'volatile',
}
#: QoS for block-stream subscribers that must lose nothing (observers, bank, localiser,
#: recorder): RELIABLE, matching QOS_BLOCK_STREAM. Not compatible with a BEST_EFFORT
#: (``sensor_data``) publisher: such a pairing delivers nothing and raises incompatible-QoS
#: events on both sides.
QOS_BLOCK_SUBSCRIBER = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 50,
    'durability': 'volatile',
}
#: QoS for subscribers that must work with any publisher (dashboards, or a node pointed at a
#: driver that publishes with the ``sensor_data`` profile): BEST_EFFORT matches RELIABLE
#: and BEST_EFFORT publishers, at the price of no retransmission. (Jazzy's BEST_AVAILABLE
#: is not used: it is resolved once, from the publishers already discovered when the
#: subscription is created, so the result depends on start order.)
QOS_BLOCK_SUBSCRIBER_ANY = {
    'reliability': 'best_effort',
    'history': 'keep_last',
    'depth': 50,
    'durability': 'volatile',
}
#: Latched topics (``/rig/info``): the last value is delivered to late joiners.
QOS_LATCHED = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 1,
    'durability': 'transient_local',
}


def format_channel_label(channels):
    """
    Return the ``layout.dim[1]`` label for ``channels``.

    :param channels: sequence of :class:`Channel`.
    :return: ``'name[unit],name[unit],...'``.
    """
    channels = list(channels)
    if not channels:
        raise ValueError('a block needs at least one channel')
    return ','.join(c.label for c in channels)


def parse_channel_label(label):
    """
    Parse a ``name[unit],name[unit],...`` label (strict: no spaces, no empty items).

    :param label: the ``layout.dim[1].label`` string.
    :return: list of :class:`Channel`.
    :raises ValueError: naming the malformed item.
    """
    if not isinstance(label, str) or not label:
        raise ValueError(f'empty or non-string channel label: {label!r}')
    channels = []
    for index, item in enumerate(label.split(',')):
        match = _CHANNEL_RE.fullmatch(item)
        if match is None:
            raise ValueError(
                f'malformed channel label item {index} {item!r} in {label!r}: '
                'want name[unit] (e.g. y1[m]), comma-separated, no spaces')
        channels.append(Channel(match['name'], match['unit']))
    names = [c.name for c in channels]
    if len(set(names)) != len(names):
        raise ValueError(f'duplicate channel names in label {label!r}')
    return channels


def _as_block(block, channels):
    """Return ``block`` as a C-contiguous float64 (n, c) array after shape checks."""
    arr = np.ascontiguousarray(block, dtype=np.float64)
    if arr.ndim != 2:
        raise ValueError(f'block must be 2-D (n_samples, n_channels), got shape {arr.shape}')
    if arr.shape[0] < 1:
        raise ValueError('block has no samples')
    if arr.shape[1] != len(channels):
        raise ValueError(
            f'block has {arr.shape[1]} columns but {len(channels)} channels are given '
            f'({format_channel_label(channels)})')
    return arr


def block_to_fields(block, channels):
    """
    Convert a block to Float64MultiArray fields without any ROS type.

    :param block: array-like (n_samples, n_channels), column 0 time in s.
    :param channels: sequence of :class:`Channel` (length n_channels).
    :return: ``(dims, data)`` with ``dims`` a tuple of two ``(label, size, stride)`` tuples
        and ``data`` an ``array.array('d')`` (the fast path for rclpy's ``msg.data``).
    """
    arr = _as_block(block, channels)
    n, c = arr.shape
    dims = ((SAMPLE_LABEL, n, n * c), (format_channel_label(channels), c, c))
    return dims, array.array('d', arr.tobytes())


def fill_multiarray(msg, block, channels, dim_cls, *, as_ndarray=False):
    """
    Fill a Float64MultiArray-shaped message in place with a block.

    Works for rclpy's ``std_msgs.msg.Float64MultiArray`` (``as_ndarray=False``: data is an
    ``array.array``, the fast assignment path) and for rosbags' dataclass
    (``as_ndarray=True``: rosbags serialises numpy arrays only).

    :param msg: object with ``.layout.dim``, ``.layout.data_offset`` and ``.data``.
    :param block: array-like (n_samples, n_channels).
    :param channels: sequence of :class:`Channel`.
    :param dim_cls: the MultiArrayDimension class, called as ``dim_cls(label=, size=, stride=)``.
    :param as_ndarray: store ``data`` as a 1-D float64 ndarray instead of ``array.array``.
    :return: ``msg``.
    """
    arr = _as_block(block, channels)
    n, c = arr.shape
    msg.layout.dim = [
        dim_cls(label=SAMPLE_LABEL, size=n, stride=n * c),
        dim_cls(label=format_channel_label(channels), size=c, stride=c),
    ]
    msg.layout.data_offset = 0
    if as_ndarray:
        msg.data = arr.reshape(-1).copy()
    else:
        msg.data = array.array('d', arr.tobytes())
    return msg


def _data_as_float64(data):
    """View message data as a 1-D float64 array, zero-copy where the buffer allows it."""
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data, dtype=np.float64).reshape(-1)
    if isinstance(data, array.array):
        if data.typecode != 'd':
            raise BlockDecodeError(f'data has typecode {data.typecode!r}, expected float64')
        return np.frombuffer(data, dtype=np.float64)
    if isinstance(data, (bytes, bytearray, memoryview)):
        if len(data) % 8:
            raise BlockDecodeError(f'data buffer of {len(data)} bytes is not float64-sized')
        return np.frombuffer(data, dtype=np.float64)
    try:
        return np.asarray(data, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise BlockDecodeError(f'data is not a float64 sequence: {exc}') from None


def decode_multiarray(msg, *, require_time=True):
    """
    Decode a Float64MultiArray block and validate its layout.

    The returned array is a view of the message buffer where possible (treat it as
    read-only; copy before modifying).

    :param msg: object with ``.layout.dim`` (each with ``label``, ``size``, ``stride``),
        ``.layout.data_offset`` and ``.data``.
    :param require_time: require column 0 to be ``t[s]``.
    :return: ``(block, channels)``: float64 array (n_samples, n_channels) and the list of
        :class:`Channel`.
    :raises BlockDecodeError: naming the first thing that is wrong.
    """
    try:
        layout = msg.layout
        dims = list(layout.dim)
        offset = layout.data_offset
        data = msg.data
    except AttributeError as exc:
        raise BlockDecodeError(f'not a Float64MultiArray-shaped message: {exc}') from None
    if len(dims) != 2:
        raise BlockDecodeError(f'expected 2 layout dims (sample, channels), got {len(dims)}')
    d0, d1 = dims
    if d0.label != SAMPLE_LABEL:
        raise BlockDecodeError(f'dim[0].label is {d0.label!r}, expected {SAMPLE_LABEL!r}')
    n, c = int(d0.size), int(d1.size)
    if n < 1 or c < 1:
        raise BlockDecodeError(f'empty block: dim sizes ({n}, {c})')
    if int(d0.stride) != n * c:
        raise BlockDecodeError(f'dim[0].stride is {d0.stride}, expected n*c = {n * c}')
    if int(d1.stride) != c:
        raise BlockDecodeError(f'dim[1].stride is {d1.stride}, expected c = {c}')
    if offset != 0:
        raise BlockDecodeError(f'layout.data_offset is {offset}, expected 0')
    try:
        channels = parse_channel_label(d1.label)
    except ValueError as exc:
        raise BlockDecodeError(f'dim[1].label: {exc}') from None
    if len(channels) != c:
        raise BlockDecodeError(
            f'dim[1].label lists {len(channels)} channels but dim[1].size is {c}')
    if require_time and channels[0] != TIME:
        raise BlockDecodeError(f'column 0 is {channels[0].label}, expected {TIME.label}')
    flat = _data_as_float64(data)
    if flat.size != n * c:
        raise BlockDecodeError(f'len(data) is {flat.size}, expected n*c = {n}*{c} = {n * c}')
    return flat.reshape(n, c), channels


def check_block(block, spec, *, previous_t=None):
    """
    Validate a block against a stream spec: shape, finite values, non-decreasing time.

    :param block: array (n_samples, n_channels).
    :param spec: :class:`BlockSpec`, or a sequence of :class:`Channel`.
    :param previous_t: time in s of the previous block's last sample; when given, the
        block's first sample must not be earlier.
    :raises ValueError: naming the problem.
    """
    channels = spec.channels if isinstance(spec, BlockSpec) else tuple(spec)
    where = spec.topic if isinstance(spec, BlockSpec) else 'block'
    arr = np.asarray(block)
    if arr.ndim != 2 or arr.shape[1] != len(channels) or arr.shape[0] < 1:
        raise ValueError(
            f'{where}: block shape {arr.shape}, expected (n >= 1, {len(channels)})')
    finite = np.isfinite(arr)
    if not finite.all():
        row, col = np.argwhere(~finite)[0]
        raise ValueError(
            f'{where}: non-finite value {arr[row, col]} at sample {row}, '
            f'channel {channels[col].label}')
    t = arr[:, 0]
    steps = np.diff(t)
    if (steps < 0).any():
        row = int(np.argmax(steps < 0)) + 1
        raise ValueError(
            f'{where}: time goes backwards at sample {row}: {t[row - 1]!r} -> {t[row]!r} s')
    if previous_t is not None and t[0] < previous_t:
        raise ValueError(
            f'{where}: block starts at {t[0]!r} s, before the previous block end '
            f'{previous_t!r} s')


def rig_record_blocks(record):
    """Return ``{topic: (n, c) block}`` of the three rig streams of a RigRecord (t first)."""
    t = np.asarray(record.t_s, dtype=np.float64)[:, None]
    return {
        PROBES.topic: np.hstack((t, np.asarray(record.probes_m, dtype=np.float64))),
        AMB_FORCE.topic: np.hstack((t, np.asarray(record.amb_force_n, dtype=np.float64))),
        SHAFT.topic: np.hstack((t, np.asarray(record.shaft_angle_rad, dtype=np.float64)[:, None],
                                np.asarray(record.shaft_speed_rad_s, dtype=np.float64)[:, None])),
    }
