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

Topic names: nodes use the *relative* names (``BlockSpec.name``, ``RIG_INFO_NAME``,
``LOCATION_NAME``, ``candidate_namespace``: ``rig/probes``, ``crack_monitor/q16/...``), which
ROS resolves in the node's namespace, so one namespace per machine (``--ros-args -r
__ns:=/compressor_a``) keeps several machines apart on one domain. ``/diagnostics`` is the
only absolute one. The ``topic`` attributes (``/rig/probes``, ...) are the names in the root
namespace: what a bag written offline holds, and the keys of the block assembler; a bag
recorded in a namespace holds ``<ns>/rig/probes`` (see ``rig_namespace``).
"""

import array
from dataclasses import dataclass
import re

import numpy as np

from rotor_crack_monitor.core.monitor.health import not_ok_from_mask
from rotor_crack_monitor.core.monitor.health import not_ok_mask

FLOAT64_MULTIARRAY = 'std_msgs/msg/Float64MultiArray'
STRING = 'std_msgs/msg/String'
SAMPLE_LABEL = 'sample'
#: Most samples in one block a writer makes [-] (the rig node, simulate, import-daq): 100 s
#: at 1 kHz, 8 MB for the probe block of three pairs.
MAX_BLOCK_SAMPLES = 100_000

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


#: Channel labels already parsed: a stream repeats one label in every message (bounded, so
#: that a stream of ever new labels cannot grow it) [-]; seeded with each stream's channels
MAX_PARSED_LABELS = 256
_PARSED_LABELS = {}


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
        # decoding this label then gives these very Channel objects (of the first spec of
        # the label: the packaged streams'), and checking a block's channels against the
        # spec compares identities instead of calling 7 dataclass __eq__
        if len(_PARSED_LABELS) < MAX_PARSED_LABELS:
            _PARSED_LABELS.setdefault(self.label, channels)

    @property
    def name(self):
        """Return the relative topic name nodes use (``rig/probes``), resolved in a namespace."""
        return relative_name(self.topic)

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


#: Displacement probes of the paper rig: pair 1 near bearing 1 (y1 horizontal, y2 vertical),
#: pair 2 near the AMB (y3, y4), pair 3 near bearing 2 (y5, y6). Metres. The stream of a rig
#: with three probe pairs; any number: `probes_spec`.
PROBES = BlockSpec('/rig/probes', tuple(_ch(c) for c in (
    't[s]', 'y1[m]', 'y2[m]', 'y3[m]', 'y4[m]', 'y5[m]', 'y6[m]')))
#: Active magnetic bearing force on the shaft, horizontal and vertical. Newtons. The stream
#: of a rig with one exciter or none (zeros); several: `amb_force_spec`.
AMB_FORCE = BlockSpec('/rig/amb_force', tuple(_ch(c) for c in ('t[s]', 'fx[N]', 'fy[N]')))
#: Shaft rotation angle (rad, unwrapped) and speed (rad/s).
SHAFT = BlockSpec('/rig/shaft', tuple(_ch(c) for c in ('t[s]', 'angle[rad]', 'speed[rad/s]')))
#: The rig's block streams, by topic (a rig with three probe pairs and one exciter or none;
#: any: `rig_streams`).
RIG_STREAMS = {s.topic: s for s in (PROBES, AMB_FORCE, SHAFT)}


def _pairs(rig, what: str) -> int:
    """Return the `what` ('force', 'probe') pairs of `rig`: a RigConfig or a count >= 1."""
    n = getattr(rig, f'n_{what}_pairs', rig)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f'{what} pairs: expected a rig config or a count >= 1, got {rig!r}')
    return int(n)


def amb_force_spec(rig=1) -> BlockSpec:
    """
    Return the `/rig/amb_force` stream of a rig: ``t[s]``, then [Fx, Fy] per exciter.

    :param rig: a `RigConfig` (its ``n_force_pairs``: max(1, number of exciters)) or the
        number of pairs. One pair is `AMB_FORCE` (``t[s],fx[N],fy[N]``, the paper's AMB, or
        zeros without an exciter); exciter e >= 2 (config order) adds ``fx_e[N],fy_e[N]``:
        ``t[s],fx[N],fy[N],fx_2[N],fy_2[N]`` for two (docs/topic_contract.md).
    """
    n = _pairs(rig, 'force')
    if n == 1:
        return AMB_FORCE
    names = ['t[s]', 'fx[N]', 'fy[N]']
    for e in range(2, n + 1):
        names += [f'fx_{e}[N]', f'fy_{e}[N]']
    return BlockSpec(AMB_FORCE.topic, tuple(_ch(c) for c in names))


def probes_spec(rig=3) -> BlockSpec:
    """
    Return the `/rig/probes` stream of a rig: ``t[s]``, then y1..y{2P} [m] of its P pairs.

    :param rig: a `RigConfig` (its ``n_probe_pairs`` P >= 1) or the number of pairs. Three
        pairs is `PROBES` (``t[s],y1[m],..,y6[m]``, the paper rig); pair p (config order)
        gives y_{2p-1}, y_{2p}: ``t[s],y1[m],y2[m],y3[m],y4[m]`` for two
        (docs/topic_contract.md).
    """
    n = _pairs(rig, 'probe')
    if n == 3:
        return PROBES
    return BlockSpec(PROBES.topic, (TIME,) + tuple(Channel(f'y{i}', 'm')
                                                   for i in range(1, 2 * n + 1)))


@dataclass(frozen=True)
class StreamLayout:
    """The channel counts of a rig's streams when no RigConfig is at hand (a bag's info)."""

    n_probe_pairs: int = 3   # pairs of probes on /rig/probes [-]
    n_force_pairs: int = 1   # [Fx, Fy] pairs on /rig/amb_force [-]


def rig_streams(rig=1) -> dict:
    """
    Return the three block streams of a rig (`probes_spec`, `amb_force_spec`), by topic.

    :param rig: a `RigConfig` or `StreamLayout` (its probe and force pairs), or the number
        of force pairs of a rig with the paper's three probe pairs.
    """
    probes = probes_spec(rig) if hasattr(rig, 'n_probe_pairs') else PROBES
    return {s.topic: s for s in (probes, amb_force_spec(rig), SHAFT)}


#: Run metadata (rig config, crack, seed) as JSON in a std_msgs/msg/String, latched.
RIG_INFO_TOPIC = '/rig/info'
RIG_INFO_NAME = 'rig/info'
#: The aggregated diagnostics topic: absolute, one for every machine (the ROS convention).
DIAGNOSTICS_TOPIC = '/diagnostics'

#: QoS for the rig block streams (publisher side). RELIABLE so that a subscriber that falls
#: briefly behind gets retransmissions instead of gaps (every observer needs every sample);
#: depth 50 blocks = 0.5 s at 100 blocks/s of slack; VOLATILE, no replay to late joiners.
QOS_BLOCK_STREAM = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 50,
    'durability': 'volatile',
}
#: QoS for block-stream subscribers that must lose nothing (observers, bank, order tracker):
#: RELIABLE, matching QOS_BLOCK_STREAM. Not compatible with a BEST_EFFORT (``sensor_data``)
#: publisher: such a pairing delivers nothing and raises incompatible-QoS events on both
#: sides. Depth 1000 blocks (10 s at 100 blocks/s): the middleware delivers a block into the
#: subscriber's queue as soon as the two have matched, and keep-last drops the oldest unread
#: one when the queue is full. A node is matched (the publisher's start gate counts it) before
#: it takes its first message, while it is still starting or in a slow first callback; with
#: depth 50 a subscriber that took nothing for 3.5 s of a 20 blocks/s rig lost its first 10
#: blocks (measured), which is how the first blocks went missing under load.
QOS_BLOCK_SUBSCRIBER = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 1000,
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
#: QoS for the result topics (indicators, location, /diagnostics), publishers and subscribers:
#: RELIABLE, KEEP_LAST 1000 (1000 windows: 100 s of windows at 10 x real time). A starved
#: process does not empty its transport's receive queue (Fast DDS's shared-memory port holds
#: 512 descriptors, then drops), and what was dropped there is resent from the *writer's*
#: history, which keeps only the last `depth` samples: at depth 10 (1 s of windows at 10 x)
#: the ten-hour soak lost 7 location rows in an overloaded recorder, and a recorder frozen
#: 2 s under 800 rows lost 280 (`test_result_qos`; depth 1000: none).
QOS_RESULT = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 1000,
    'durability': 'volatile',
}
#: Latched topics (``/rig/info``): the last value is delivered to late joiners.
QOS_LATCHED = {
    'reliability': 'reliable',
    'history': 'keep_last',
    'depth': 1,
    'durability': 'transient_local',
}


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
    label = d1.label
    channels = _PARSED_LABELS.get(label)
    if channels is None:
        try:
            channels = tuple(parse_channel_label(label))
        except ValueError as exc:
            raise BlockDecodeError(f'dim[1].label: {exc}') from None
        if len(_PARSED_LABELS) < MAX_PARSED_LABELS:
            _PARSED_LABELS[label] = channels
    channels = list(channels)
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


def check_stream_block(block, channels, spec, sample_period_s=None, rel_tol=1e-3):
    """
    Validate a decoded block of a rig stream strictly, as a live consumer must.

    On top of :func:`check_block` (shape, finite values): the channel labels must be the
    spec's (a block with the right count but another layout is rejected), the sample times
    strictly increasing (a repeated time is a duplicated sample), and, when
    ``sample_period_s`` [s] is given, evenly spaced at that period within ``rel_tol`` [-]
    (the observers are discretised at one sample period).

    :param block: array (n_samples, n_channels) from :func:`decode_multiarray`.
    :param channels: the decoded channels (list of :class:`Channel`).
    :param spec: the stream's :class:`BlockSpec`.
    :raises ValueError: naming the topic and what is wrong.
    """
    if tuple(channels) != spec.channels:
        raise ValueError(f'{spec.topic}: channels {format_channel_label(channels)!r}, '
                         f'expected {spec.label!r}{layout_hint(channels, spec)}')
    arr = np.asarray(block)
    if (sample_period_s is not None and arr.ndim == 2 and arr.shape[0] >= 2
            and arr.shape[1] == len(spec.channels) and np.isfinite(arr).all()):
        # The live case, a good block, in three reductions (a live bank checks 60 blocks a
        # second): the extreme steps bound every step. Anything else goes through the
        # checks below, which name what is wrong. (A finite sum would also prove finite
        # terms, but overflows with a warning on huge finite values and is no faster;
        # steps only of finite times: inf - inf warns too.)
        t = arr[:, 0]
        steps = t[1:] - t[:-1]
        tol = rel_tol * sample_period_s
        if (abs(steps.max() - sample_period_s) <= tol
                and abs(steps.min() - sample_period_s) <= tol):
            return
    check_block(block, spec)
    t = np.asarray(block)[:, 0]
    if t.size < 2:
        return
    steps = np.diff(t)
    if (steps <= 0).any():
        row = int(np.argmax(steps <= 0)) + 1
        raise ValueError(f'{spec.topic}: sample {row} repeats or precedes the previous one '
                         f'({float(t[row - 1])!r} -> {float(t[row])!r} s)')
    if sample_period_s is not None:
        bad = np.abs(steps - sample_period_s) > rel_tol * sample_period_s
        if bad.any():
            row = int(np.argmax(bad)) + 1
            raise ValueError(f'{spec.topic}: sample spacing {float(steps[row - 1])!r} s at sample '
                             f'{row}, expected {sample_period_s!r} s')


def layout_hint(channels, spec) -> str:
    """
    Return why a force or probe block's channel count is not the rig's ('' if it is).

    E.g. ``' (2 force pairs, the rig config has 1: one [Fx, Fy] per exciter, ...)'`` or
    ``' (3 probe pairs, 6 probes, the rig config has 2 pairs, 4 probes)'``; '' for another
    topic or the same count.
    """
    if len(channels) == len(spec.channels):
        return ''
    got = (len(channels) - 1) / 2
    if spec.topic == AMB_FORCE.topic:
        want = (len(spec.channels) - 1) // 2
        return (f' ({got:g} force pairs, the rig config has {want}: one [Fx, Fy] per exciter, '
                'one pair of zeros without one)')
    if spec.topic == PROBES.topic:
        want = len(spec.channels) - 1
        return (f' ({got:g} probe pairs, {len(channels) - 1} probes, the rig config has '
                f'{want // 2} pairs, {want} probes)')
    return ''


def rig_record_blocks(record):
    """
    Return ``{topic: (n, c) block}`` of the three rig streams of a RigRecord (t first).

    The force block has a pair of columns per exciter (`amb_force_spec` of the record's pairs),
    the probe block two per probe pair (`probes_spec`).
    """
    t = np.asarray(record.t_s, dtype=np.float64)[:, None]
    return {
        PROBES.topic: np.hstack((t, np.asarray(record.probes_m, dtype=np.float64))),
        AMB_FORCE.topic: np.hstack((t, np.asarray(record.amb_force_n, dtype=np.float64))),
        SHAFT.topic: np.hstack((t, np.asarray(record.shaft_angle_rad, dtype=np.float64)[:, None],
                                np.asarray(record.shaft_speed_rad_s, dtype=np.float64)[:, None])),
    }


# -- indicator and location topics -----------------------------------------------------------
#: Scalar fields of one candidate's window indicators, in row order after t[s] (the window
#: end); `core.monitor.indicators.Indicators` attribute names with their units. ``not_ok``:
#: the rig channels NOT OK over the window's samples as a bit mask (`core.monitor.health.
#: not_ok_mask`; 0: every channel OK); the localiser does not judge such a window.
INDICATOR_FIELDS = (
    ('t_start_s', 't_start', 's'), ('mean_x', 'mean_x', 'm'), ('abs_mean_x', 'abs_mean_x', 'm'),
    ('mean_abs_x', 'mean_abs_x', 'm'), ('std_x', 'std_x', 'm'), ('mean_v', 'mean_v', 'm/s'),
    ('abs_mean_v', 'abs_mean_v', 'm/s'), ('mean_abs_v', 'mean_abs_v', 'm/s'),
    ('std_v', 'std_v', 'm/s'), ('offset_x', 'offset_x', 'm'),
    ('speed_rad_s', 'speed', 'rad/s'), ('n_samples', 'n_samples', '1'),
    ('not_ok', 'not_ok', '1'),
)


def indicator_channels(n_harmonics: int) -> tuple:
    """
    Return the channels of an indicator row: t (window end), the scalars, then per order k.

    Order k contributes amp_kx[m] (|C_k|, for dashboards) and re_kx[m], im_kx[m] (the complex
    coefficient, so that a subscriber rebuilds exactly what the observer computed).
    """
    channels = [TIME] + [Channel(name, unit) for _attr, name, unit in INDICATOR_FIELDS]
    for k in range(1, n_harmonics + 1):
        channels += [Channel(f'amp_{k}x', 'm'), Channel(f're_{k}x', 'm'),
                     Channel(f'im_{k}x', 'm')]
    return tuple(channels)


def indicators_to_rows(ind, channel_names=()) -> np.ndarray:
    """
    Return the rows (c, n_channels) of a `core.monitor.indicators.Indicators` for its c candidates.

    Row j is candidate j's message body on its indicators topic. ``channel_names``: the rig's
    (`core.monitor.health.channel_names`), the bits of ``not_ok``.
    """
    c = np.asarray(ind.mean_x).shape[0]
    cols = [np.full(c, ind.t_end_s)]
    for attr, _name, _unit in INDICATOR_FIELDS:
        value = getattr(ind, attr)
        if attr == 'not_ok':
            value = not_ok_mask(value, channel_names)
        cols.append(np.broadcast_to(np.asarray(value, dtype=float), (c,)))
    h = np.asarray(ind.harmonics_x).reshape(c, -1)
    for k in range(h.shape[1]):
        cols += [np.abs(h[:, k]), h[:, k].real, h[:, k].imag]
    return np.column_stack(cols)


def indicators_from_rows(rows: np.ndarray, indicators_cls, channel_names=()):
    """
    Rebuild an `Indicators` (class `indicators_cls`) of c candidates from rows (c, k).

    Inverse of `indicators_to_rows` (``channel_names`` likewise, the names of ``not_ok``'s
    bits); the window limits, speed, sample count and NOT OK channels are taken from the
    first row (all candidates of one window share them).
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    n_fixed = 1 + len(INDICATOR_FIELDS)
    if (rows.shape[1] - n_fixed) % 3:
        raise BlockDecodeError(f'indicator rows have {rows.shape[1]} columns; expected '
                               f'{n_fixed} + 3 per harmonic order')
    values = {attr: rows[:, 1 + i] for i, (attr, _n, _u) in enumerate(INDICATOR_FIELDS)}
    harm = rows[:, n_fixed:].reshape(rows.shape[0], -1, 3)
    try:
        not_ok = not_ok_from_mask(float(values.pop('not_ok')[0]), channel_names)
    except ValueError as exc:
        raise BlockDecodeError(str(exc)) from None
    return indicators_cls(
        t_start_s=float(values.pop('t_start_s')[0]), t_end_s=float(rows[0, 0]),
        speed_rad_s=float(values.pop('speed_rad_s')[0]),
        n_samples=int(values.pop('n_samples')[0]), not_ok=not_ok,
        harmonics_x=harm[:, :, 1] + 1j * harm[:, :, 2], **values)


def candidate_namespace(node: int) -> str:
    """Relative topic namespace of candidate node q: crack_monitor/q07 (two digits, 1-based)."""
    return f'crack_monitor/q{node:02d}'


#: Auxiliary-state estimates of one candidate, blocks (n, 3).
ESTIMATE_CHANNELS = (TIME, Channel('xa', 'm'), Channel('va', 'm/s'))
LOCATION_TOPIC = '/crack_monitor/location'
LOCATION_NAME = 'crack_monitor/location'


def location_channels(candidates) -> tuple:
    """
    Return the channels of a location row: window end, verdict, location, per-candidate scores.

    detected and ambiguous are 0/1 flags; element is the located element (0: none); the
    scores sum to one over the localiser's candidates (`core.monitor.location.Location`):
    elements for the matched localiser, nodes for the paper's.
    """
    fixed = (TIME, Channel('detected', '1'), Channel('element', '1'),
             Channel('position', 'm'), Channel('confidence', '1'), Channel('ambiguous', '1'),
             Channel('statistic_max', '1'), Channel('threshold', '1'))
    return fixed + tuple(Channel(f'score_{q:02d}', '1') for q in candidates)


# -- order tracking topic ---------------------------------------------------------------------
#: kX vectors of the probes against speed, one row per block of shaft revolutions
#: (`core.monitor.order_tracking.OrderTracker`, the `order_tracker` node).
ORDERS_TOPIC = '/crack_monitor/orders'
ORDERS_NAME = 'crack_monitor/orders'
_ORDER_RE = re.compile(r'(?P<probe>[A-Za-z_][A-Za-z0-9_]*?)_(?P<k>[0-9]+)x_pp')


def order_channels(orders=(1, 2), probes=PROBES.names[1:]) -> tuple:
    """
    Return the channels of an order-tracking row.

    ``t`` (the block's last sample), ``t_mid`` (its mean sample time: `OrderTrack.t_s`),
    ``speed[Hz]`` (its mean measured speed), then for each order k and each probe p (default
    the paper rig's y1..y6; y1..y{2P}: ``probes_spec(rig).names[1:]``): ``p_kx_pp[m]`` the
    peak-to-peak amplitude 2 |C_k| and ``p_kx_lag[deg]`` the phase lag -arg C_k in
    [0, 360), the Bode convention of `report` (`OrderTrack.amplitude_pp_m`,
    `OrderTrack.lag_deg`); the vector is C_k = pp / 2 exp(-i lag).
    """
    channels = [TIME, Channel('t_mid', 's'), Channel('speed', 'Hz')]
    for k in orders:
        for p in probes:
            channels += [Channel(f'{p}_{int(k)}x_pp', 'm'), Channel(f'{p}_{int(k)}x_lag', 'deg')]
    return tuple(channels)


def orders_to_rows(track) -> np.ndarray:
    """
    Return the rows (w, n_channels) of an `OrderTrack` in `order_channels(track.orders)` order.

    Row j is block j's message body on the orders topic.
    """
    cols = [np.asarray(track.t_end_s, float), np.asarray(track.t_s, float),
            np.asarray(track.speed_hz, float)]
    for k in track.orders:
        amp, lag = track.amplitude_pp_m(k), track.lag_deg(k)                 # (w, c)
        for p in range(amp.shape[1]):
            cols += [amp[:, p], lag[:, p]]
    return np.column_stack(cols)


def orders_from_rows(rows, channels) -> dict:
    """
    Return the content of order-tracking rows (w, n) with their `channels`.

    :returns: ``t_end_s``, ``t_s`` (block mean time), ``speed_hz`` (w,) [s, s, Hz];
        ``orders`` (tuple), ``probes`` (names); ``vectors_m`` (w, n_orders, n_probes) complex
        C_k = pp / 2 exp(-i lag) [m], comparable with `OrderTrack.vectors_m`.
    :raises BlockDecodeError: the channels are not an order-tracking row's.
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    names = [c.name for c in channels]
    pairs = [(m['probe'], int(m['k'])) for m in map(_ORDER_RE.fullmatch, names) if m]
    orders = tuple(dict.fromkeys(k for _p, k in pairs))
    probes = tuple(dict.fromkeys(p for p, _k in pairs))
    if not pairs or tuple(channels) != order_channels(orders, probes):
        raise BlockDecodeError(f'not an order-tracking row: {format_channel_label(channels)}')
    col = {n: i for i, n in enumerate(names)}
    vec = np.empty((rows.shape[0], len(orders), len(probes)), complex)
    for i, k in enumerate(orders):
        for j, p in enumerate(probes):
            pp, lag = rows[:, col[f'{p}_{k}x_pp']], rows[:, col[f'{p}_{k}x_lag']]
            vec[:, i, j] = 0.5 * pp * np.exp(-1j * np.radians(lag))
    return {'t_end_s': rows[:, 0], 't_s': rows[:, 1], 'speed_hz': rows[:, 2], 'orders': orders,
            'probes': probes, 'vectors_m': vec}


def relative_name(topic: str) -> str:
    """Return `topic` relative (``/rig/probes`` -> ``rig/probes``): resolved in a namespace."""
    return topic.lstrip('/')


def resolve_name(name: str, namespace: str = '/') -> str:
    """
    Return the fully qualified topic name of `name` for a node in `namespace`.

    Absolute names (``/diagnostics``) stay as they are; relative ones are prefixed with the
    namespace (``rig/probes`` in ``/compressor_a`` -> ``/compressor_a/rig/probes``), as ROS
    resolves them (the ``~`` private names are not used here).
    """
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name


def rig_namespace(topics) -> str:
    """
    Return the namespace the rig streams of `topics` (fully qualified names) were under.

    ``/rig/probes`` gives ``/``; ``/compressor_a/rig/probes`` gives ``/compressor_a``.
    :raises ValueError: when no probe stream or probe streams of several namespaces are found
        (the message lists them).
    """
    suffix = PROBES.topic
    found = sorted({t[:-len(suffix)] or '/' for t in topics if t.endswith(suffix)})
    if len(found) != 1:
        raise ValueError(f'{"no" if not found else "several"} rig probe streams '
                         f'(*{suffix}) among the topics'
                         + (f': namespaces {", ".join(found)}' if found else ''))
    return found[0]


def strip_namespace(topic: str, namespace: str) -> str:
    """
    Return `topic` relative to `namespace` if it lies under it, else unchanged (absolute).

    ``/a/rig/probes`` in ``/a`` -> ``rig/probes``; ``/diagnostics`` in ``/a`` stays absolute.
    """
    prefix = namespace.rstrip('/') + '/'
    return topic[len(prefix):] if topic.startswith(prefix) else topic
