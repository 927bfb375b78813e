# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Channel health: every probe, exciter force, shaft angle and speed channel OK or NOT OK. No ROS.

Machinery protection (API 670) gives every transducer channel an OK / NOT OK state and
bypasses a NOT OK channel: it can neither alarm nor trip, and the system says so. Here the
states come from the data alone (docs/channel_health.md):

- probes: dead (flat: peak-to-peak below ``flat_pp_m``), clipped (many samples at exactly the
  span's max or min, in runs), outside the linear range (|y| > ``linear_range_m``),
  implausible amplitude (peak-to-peak above ``plausible_pp_m``) or value (|y| >
  ``implausible_m``: not a displacement), not finite;
- exciter forces: |F| > ``max_force_n`` or not finite (a flat force is a rig without an
  exciter: OK);
- shaft speed: not finite, negative or above ``max_speed_hz`` (physical plausibility only:
  whether the observers are valid at the speed is the judge's `SpeedGate`);
- shaft angle: its advance must be the integral of the measured speed (frozen: less than
  ``frozen_fraction`` of it; missing or extra pulses: off by more than ``angle_tolerance``).

`ChannelHealth` is fed the same `RigRecord` pieces as `stream.BankStream` and judges the
channels per *segment* of ``span_s`` on the rig clock (segment m holds the samples k with
round(t / dt) // S = m, S = round(span_s / dt)); so the states, and which windows they
touch, do not depend on how the samples were cut into pieces (a live 50-sample block or an
offline 1000-sample block give the same). A channel is NOT OK from the segment it failed in
and OK again after one good segment (`ChannelState`). `window_faults` gives the NOT OK
channels over a window's samples: the complete segments it overlaps (the first one whole:
conservative), and the samples of the last one up to the window's end when the window ends
inside it (order-domain windows).

What NOT OK does is decided by the stream (restart after recovery) and the judge (a window
that needs a NOT OK channel is not judged): `stream`, `judge`.
"""

from collections import OrderedDict
from dataclasses import dataclass
from dataclasses import field
import math
import typing

import numpy as np

from rotor_crack_monitor.core.model import config as config_mod

TWO_PI = 2.0 * np.pi
HISTORY_SEGMENTS = 2400   # judged segments kept for the windows still open (20 min at 0.5 s)
MASK_BITS = 52            # channels a float64 bit mask names one by one (integers exact < 2^53)

# the short names of the faults: stable texts (a window's reason groups by them)
DEAD = 'dead (flat)'
CLIPPED = 'clipped'
OUT_OF_RANGE = 'outside the linear range'
IMPLAUSIBLE_AMPLITUDE = 'implausible amplitude'
IMPLAUSIBLE_VALUE = 'implausible value'
NOT_FINITE = 'not finite'
NEGATIVE = 'negative'
TOO_FAST = 'above the plausible speed'
FROZEN = 'shaft angle frozen'
INCONSISTENT = 'inconsistent with the speed'


@dataclass(frozen=True)
class HealthSettings:
    """
    Thresholds of the channel checks (`config/monitor.yaml`, `health:`), SI units.

    Each default says where it comes from; docs/channel_health.md has the table.
    """

    enabled: bool = field(default=True, metadata={
        'doc': 'check the channels; false: every channel is taken as OK (as before the '
               'checks existed)'})
    span_s: float = field(default=0.5, metadata=config_mod._spec(
        1e-3, 60.0, doc='length of the segments the channels are judged over [s] (0.5 s: 13 '
                        'revolutions at 27 Hz, divides the 1 s hop and the 2 s window)'))
    min_samples: int = field(default=10, metadata=config_mod._spec(
        2, None, doc='samples a segment needs for the flat, clipped and angle checks [-] '
                     '(the value checks apply to any sample)'))
    flat_pp_m: float = field(default=1e-9, metadata=config_mod.non_negative(
        'a probe whose peak-to-peak over a segment is at most this is dead (flat) [m] (1 nm: '
        'below the 39 nm step of a 16-bit +-10 V DAQ on a 7.87 V/mm probe, so only a '
        'constant or absent signal)'))
    clip_fraction: float = field(default=0.05, metadata=config_mod._spec(
        0.0, 1.0, exclusive_minimum=True, doc='fraction of a segment at exactly its max (or '
        'min) above which a probe is clipped [-] (a sine clipped at 99 % of its amplitude '
        'spends 5 % there; an unclipped one a sample per period at most)'))
    clip_run_samples: int = field(default=3, metadata=config_mod._spec(
        2, None, doc='and some run of this many consecutive samples there [-] (a periodic '
                     'peak repeats once a period, a rail holds)'))
    linear_range_m: float = field(default=2e-3, metadata=config_mod.positive(
        'a probe reading |y| above this is outside its linear range [m] (2 mm: the linear '
        'range of the API 670 standard proximity probe, 80 mils; a per-probe rig-file field '
        'should replace it)'))
    plausible_pp_m: float = field(default=4e-3, metadata=config_mod.positive(
        'a probe peak-to-peak above this over a segment is an implausible amplitude [m] (4 '
        'mm: twice the linear range, a reading spanning more than the probe can read on '
        'both sides; the simulated rig reaches 3.6 mm near its critical speed, 33 Hz)'))
    implausible_m: float = field(default=1.0, metadata=config_mod.positive(
        'a probe value |y| above this is never a shaft displacement [m]'))
    max_force_n: float = field(default=1e6, metadata=config_mod.positive(
        'an exciter force |F| above this is implausible [N] (1 MN: far above any magnetic '
        'bearing or shaker)'))
    max_speed_hz: float = field(default=1000.0, metadata=config_mod.positive(
        'a measured shaft speed above this is implausible [Hz] (60 000 rpm)'))
    angle_tolerance: float = field(default=0.02, metadata=config_mod._spec(
        0.0, 1.0, doc='relative mismatch of the angle advance against the integral of the '
                      'speed over a segment above which the angle is inconsistent [-] (2 %: '
                      'one missing pulse in 50)'))
    angle_tolerance_rad: float = field(default=0.1, metadata=config_mod.non_negative(
        'absolute allowance of that mismatch [rad] (interpolated keyphasor angle, '
        'standstill)'))
    frozen_fraction: float = field(default=0.01, metadata=config_mod._spec(
        0.0, 1.0, doc='an angle advancing less than this fraction of the integral of the '
                      'speed is frozen [-]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)


@dataclass(frozen=True)
class Fault:
    """One reason a channel is NOT OK: ``kind`` (a stable short text) and its ``detail``."""

    kind: str
    detail: str

    def text(self) -> str:
        """Return 'kind: detail'."""
        return f'{self.kind}: {self.detail}'


@dataclass(frozen=True)
class SegmentHealth:
    """
    The channels over one segment: ``faults`` {channel: (Fault, ...)} of the NOT OK ones.

    ``index``: segment number m on the rig clock; ``t_start_s``, ``t_end_s``: its first and
    last sample [s]; ``recovered``: the channels the bank reads (probes, forces, speed) that
    were NOT OK since the bank's last restart, when all of them are OK in this segment: the
    bank restarts after its last sample (`stream.BankStream`); empty otherwise.
    """

    index: int
    t_start_s: float
    t_end_s: float
    n_samples: int
    faults: dict
    recovered: tuple = ()

    @property
    def restart_after(self) -> bool:
        """Whether the bank restarts after this segment (channels recovered)."""
        return bool(self.recovered)


@dataclass
class ChannelState:
    """
    A channel's state and its history since the monitor started.

    ``ok``: the state after the last judged segment; ``faults``: its reasons then (empty when
    OK); ``since_t_s``: since when in that state [s]; ``not_ok_s``: time NOT OK in total [s];
    ``first_not_ok_t_s``, ``last_not_ok_t_s`` [s]; ``kinds``: {kind: the first detail} of
    every fault seen.
    """

    name: str
    ok: bool = True
    faults: tuple = ()
    since_t_s: float = float('nan')
    not_ok_segments: int = 0
    not_ok_s: float = 0.0
    first_not_ok_t_s: float = float('nan')
    last_not_ok_t_s: float = float('nan')
    kinds: dict = field(default_factory=dict)

    @property
    def state(self) -> str:
        """'OK' or 'NOT OK' (now)."""
        return 'OK' if self.ok else 'NOT OK'

    @property
    def ever_not_ok(self) -> bool:
        """Whether the channel was NOT OK at some time."""
        return self.not_ok_segments > 0

    def reason(self) -> str:
        """Return the current reasons ('' when OK)."""
        return '; '.join(f.text() for f in self.faults)


def channel_names(n_probes: int, n_force_pairs: int) -> tuple:
    """
    Return the channel names: the rig topics' (docs/topic_contract.md).

    y1..y{2P} (probes), fx, fy, fx_2, fy_2, ... (exciters), angle, speed.
    """
    forces = []
    for e in range(1, n_force_pairs + 1):
        suffix = '' if e == 1 else f'_{e}'
        forces += [f'fx{suffix}', f'fy{suffix}']
    return tuple(f'y{i}' for i in range(1, n_probes + 1)) + tuple(forces) + ('angle', 'speed')


def faults_text(faults) -> str:
    """
    Return a window's reason from its NOT OK channels ``{channel: kinds}`` ('' when none).

    'channels y3, y4 NOT OK: dead (flat)'; channels of different faults in groups; without
    kinds (a window from the indicator topic: `not_ok_from_mask`) 'channels y3, y4 NOT OK'.
    """
    groups = OrderedDict()
    for name, kinds in dict(faults).items():
        groups.setdefault(tuple(kinds), []).append(name)
    parts = []
    for kinds, names in groups.items():
        word = 'channel' if len(names) == 1 else 'channels'
        detail = f': {", ".join(kinds)}' if kinds else ''
        parts.append(f'{word} {", ".join(names)} NOT OK{detail}')
    return '; '.join(parts)


def not_ok_mask(not_ok, names) -> float:
    """
    Return the bit mask of a window's NOT OK channels, as the indicator topic carries it.

    Bit i: channel ``names[i]`` (`channel_names`) NOT OK; channels from the `MASK_BITS`-th on
    (and names not in `names`) share bit `MASK_BITS`. 0.0: every channel OK.
    """
    index = {n: i for i, n in enumerate(names)}
    mask = 0
    for name, _kinds in not_ok:
        mask |= 1 << min(index.get(name, MASK_BITS), MASK_BITS)
    return float(mask)


def not_ok_from_mask(mask: float, names) -> tuple:
    """Return `Indicators.not_ok` (channels, no kinds) of a `not_ok_mask` [-]."""
    if not np.isfinite(mask) or mask < 0 or mask != int(mask) or mask >= 2.0 ** (MASK_BITS + 1):
        raise ValueError(f'not_ok: {mask!r} is not a channel bit mask')
    bits = int(mask)
    out = []
    for i in range(MASK_BITS + 1):
        if bits >> i & 1:
            if i < min(len(names), MASK_BITS):
                out.append(names[i])
            else:
                out.append(f'#{i + 1}' + (' (or later)' if i == MASK_BITS else ''))
    return tuple((name, ()) for name in out)


def _longest_run(mask: np.ndarray) -> int:
    """Return the longest run of True in a 1-d bool array."""
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((stops - starts).max())


def _probe_faults(name, x, s: HealthSettings, span_text) -> list:
    out = []
    finite = np.isfinite(x)
    if not finite.all():
        out.append(Fault(NOT_FINITE, f'{int((~finite).sum())} samples not finite'))
        x = x[finite]
    if not x.size:
        return out
    big = float(np.max(np.abs(x)))
    if big > s.linear_range_m:
        out.append(Fault(OUT_OF_RANGE, f'|{name}| up to {big:.3g} m > {s.linear_range_m:g} m '
                                       f'{span_text}'))
    if big > s.implausible_m:
        out.append(Fault(IMPLAUSIBLE_VALUE, f'|{name}| up to {big:.3g} m > '
                                            f'{s.implausible_m:g} m: not a displacement'))
    if x.size < s.min_samples or big > s.implausible_m:   # no displacement: no shape either
        return out
    hi, lo = float(np.max(x)), float(np.min(x))
    pp = hi - lo
    if pp <= s.flat_pp_m:
        out.append(Fault(DEAD, f'peak-to-peak {pp:.3g} m <= {s.flat_pp_m:g} m {span_text}'))
        return out
    for side, value in (('max', hi), ('min', lo)):
        at = x == value
        fraction = float(at.mean())
        if fraction >= s.clip_fraction and _longest_run(at) >= s.clip_run_samples:
            out.append(Fault(CLIPPED, f'{100 * fraction:.3g} % of the samples at exactly the '
                                      f'{side} {value:.6g} m {span_text}'))
            break
    if pp > s.plausible_pp_m:
        out.append(Fault(IMPLAUSIBLE_AMPLITUDE, f'peak-to-peak {pp:.3g} m > '
                                                f'{s.plausible_pp_m:g} m {span_text}'))
    return out


def _force_faults(name, f, s: HealthSettings) -> list:
    out = []
    finite = np.isfinite(f)
    if not finite.all():
        out.append(Fault(NOT_FINITE, f'{int((~finite).sum())} samples not finite'))
        f = f[finite]
    if f.size and float(np.max(np.abs(f))) > s.max_force_n:
        out.append(Fault(IMPLAUSIBLE_VALUE, f'|{name}| up to {float(np.max(np.abs(f))):.3g} N '
                                            f'> {s.max_force_n:g} N'))
    return out


def _speed_faults(w, s: HealthSettings) -> list:
    out = []
    finite = np.isfinite(w)
    if not finite.all():
        out.append(Fault(NOT_FINITE, f'{int((~finite).sum())} samples not finite'))
        w = w[finite]
    if not w.size:
        return out
    if float(np.min(w)) < 0.0:
        out.append(Fault(NEGATIVE, f'speed down to {float(np.min(w)) / TWO_PI:.4g} Hz'))
    if float(np.max(w)) > TWO_PI * s.max_speed_hz:
        out.append(Fault(TOO_FAST, f'speed up to {float(np.max(w)) / TWO_PI:.4g} Hz > '
                                   f'{s.max_speed_hz:g} Hz'))
    return out


def _angle_faults(t, phi, w, s: HealthSettings) -> list:
    """Check the angle against the integral of the speed over consecutive samples t (m,)."""
    if not np.isfinite(phi).all():
        return [Fault(NOT_FINITE, f'{int((~np.isfinite(phi)).sum())} samples not finite')]
    if t.size < s.min_samples or not np.isfinite(w).all():
        return []
    advance = float(phi[-1] - phi[0])
    expected = float(np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(t)))   # trapezoid [rad]
    span = f'over {float(t[-1] - t[0]):.3g} s'
    if abs(expected) > s.angle_tolerance_rad and abs(advance) <= s.frozen_fraction * abs(
            expected):
        return [Fault(FROZEN, f'the angle advances {advance:.4g} rad {span} while the speed '
                              f'({float(np.mean(w)) / TWO_PI:.4g} Hz) integrates to '
                              f'{expected:.4g} rad')]
    if abs(advance - expected) > s.angle_tolerance * abs(expected) + s.angle_tolerance_rad:
        off = f' ({100 * (advance / expected - 1):+.3g} %)' if expected else ''
        return [Fault(INCONSISTENT, f'the angle advances {advance:.4g} rad {span}, the speed '
                                    f'integrates to {expected:.4g} rad{off}: missing or '
                                    'extra pulses')]
    return []


def assess(names, t, probes, forces, angle, speed, settings: HealthSettings,
           previous=None) -> dict:
    """
    Return ``{channel: (Fault, ...)}`` of the NOT OK channels over consecutive samples.

    :param names: `channel_names` of the columns; ``t`` (n,) [s], ``probes`` (n, 2P) [m],
        ``forces`` (n, 2F) [N], ``angle`` (n,) [rad], ``speed`` (n,) [rad/s].
    :param previous: ``(t, angle, speed)`` of the sample just before (the angle's advance
        starts there) or None.
    """
    s = settings
    n_p, n_f = probes.shape[1], forces.shape[1]
    span = f'over {float(t[-1] - t[0]) + 0.0:.3g} s' if t.size > 1 else 'in one sample'
    out = {}
    for j in range(n_p):
        got = _probe_faults(names[j], probes[:, j], s, span)
        if got:
            out[names[j]] = tuple(got)
    for j in range(n_f):
        got = _force_faults(names[n_p + j], forces[:, j], s)
        if got:
            out[names[n_p + j]] = tuple(got)
    tt, phi, w = t, angle, speed
    if previous is not None:
        tt, phi, w = (np.concatenate(([p], a)) for p, a in zip(previous, (t, angle, speed)))
    got = _angle_faults(tt, phi, w, s)
    if got:
        out['angle'] = tuple(got)
    got = _speed_faults(speed, s)
    if got:
        out['speed'] = tuple(got)
    return out


class ChannelHealth:
    """
    Channel states over consecutive `RigRecord` pieces, segment by segment (module docstring).

    :param sample_period_s: dt of the samples [s].
    :param settings: `HealthSettings`.
    """

    def __init__(self, sample_period_s: float, settings: HealthSettings = None):
        """Start with no channel known (the first piece names them)."""
        self.settings = HealthSettings() if settings is None else settings
        self.dt = float(sample_period_s)
        self.segment_samples = max(1, int(round(self.settings.span_s / self.dt)))
        self.reset()

    def reset(self):
        """Forget everything: a new run (the sample times may start again)."""
        self.names = None
        self.states = OrderedDict()     # channel -> ChannelState
        self.history = OrderedDict()    # segment index -> SegmentHealth
        self._raw = None                # recent samples: k, t, probes, forces, angle, speed
        self._next = None               # first segment not judged yet
        self._last_k = None
        self._carry = None              # (k, t, angle, speed) of the last judged sample
        self._dirty = {}                # bank channels NOT OK since the bank's last restart

    @property
    def bank_channels(self) -> tuple:
        """The channels the observer bank reads (probes, forces, speed; not the angle)."""
        return tuple(n for n in (self.names or ()) if n != 'angle')

    def not_ok(self) -> dict:
        """Return ``{channel: ChannelState}`` of the channels NOT OK now."""
        return {n: st for n, st in self.states.items() if not st.ok}

    def update(self, record) -> list:
        """Take the next samples (`RigRecord`); return the `SegmentHealth`s they complete."""
        n = len(record)
        if n == 0:
            return []
        t = np.asarray(record.t_s, float)
        k = np.rint(t / self.dt).astype(np.int64)
        if self._last_k is not None and k[0] <= self._last_k:
            self.reset()   # the times went back: a new run
        if self.names is None:
            self.names = channel_names(record.probes_m.shape[1], record.amb_force_n.shape[1]
                                       // 2)
            self.states = OrderedDict((nm, ChannelState(nm)) for nm in self.names)
        new = (k, t, np.asarray(record.probes_m, float), np.asarray(record.amb_force_n, float),
               np.asarray(record.shaft_angle_rad, float),
               np.asarray(record.shaft_speed_rad_s, float))
        raw = new if self._raw is None else tuple(np.concatenate((a, b))
                                                  for a, b in zip(self._raw, new))
        self._last_k = int(k[-1])
        seg = raw[0] // self.segment_samples
        if self._next is None:
            self._next = int(seg[0])
        last = int(k[-1] // self.segment_samples)
        done_to = last if k[-1] == (last + 1) * self.segment_samples - 1 else last - 1
        completed = []
        for m in np.unique(seg[(seg >= self._next) & (seg <= done_to)]):
            completed.append(self._judge_segment(int(m), raw, seg == m))
        self._next = max(self._next, done_to + 1)
        keep = n + self.segment_samples + 1   # the last piece and the segment before it
        self._raw = tuple(a[-keep:] for a in raw)
        return completed

    def _previous(self, raw, first_k):
        """(t, angle, speed) of the sample k = first_k - 1 when known, else None."""
        if self._carry is not None and self._carry[0] == first_k - 1:
            return self._carry[1:]
        hit = np.flatnonzero(raw[0] == first_k - 1)
        if hit.size:
            i = int(hit[0])
            return raw[1][i], raw[4][i], raw[5][i]
        return None

    def _assess(self, raw, mask) -> tuple:
        k, t, probes, forces, angle, speed = (a[mask] for a in raw)
        faults = assess(self.names, t, probes, forces, angle, speed, self.settings,
                        self._previous(raw, int(k[0])))
        return k, t, angle, speed, faults

    def _judge_segment(self, m, raw, mask) -> SegmentHealth:
        k, t, angle, speed, faults = self._assess(raw, mask)
        self._carry = (int(k[-1]), float(t[-1]), float(angle[-1]), float(speed[-1]))
        t0, t1 = float(t[0]), float(t[-1])
        length = (int(k[-1] - k[0]) + 1) * self.dt
        for name, st in self.states.items():
            got = faults.get(name, ())
            if bool(got) == st.ok or math.isnan(st.since_t_s):   # a change of state
                st.since_t_s = t0
            st.ok, st.faults = not got, tuple(got)
            if got:
                st.not_ok_segments += 1
                st.not_ok_s += length
                st.last_not_ok_t_s = t1
                if math.isnan(st.first_not_ok_t_s):
                    st.first_not_ok_t_s = t0
                for f in got:
                    st.kinds.setdefault(f.kind, f.detail)
        bad = [name for name in self.bank_channels if name in faults]
        recovered = ()
        if bad:
            self._dirty.update(dict.fromkeys(bad))
        elif self._dirty:
            recovered = tuple(n for n in self.names if n in self._dirty)
            self._dirty = {}
        out = SegmentHealth(m, t0, t1, int(t.size), faults, recovered)
        self.history[m] = out
        while len(self.history) > HISTORY_SEGMENTS:
            self.history.popitem(last=False)
        return out

    def window_faults(self, t_start_s: float, t_end_s: float) -> dict:
        """
        Return ``{channel: (kind, ...)}`` of the channels NOT OK over a window's samples.

        The window's first and last sample times [s]; its samples must have been given to
        `update` (the stream asks as the window completes).
        """
        if self.names is None:
            return {}
        S = self.segment_samples
        ks, ke = int(round(t_start_s / self.dt)), int(round(t_end_s / self.dt))
        found = OrderedDict()
        last = ke // S
        whole = last if ke == (last + 1) * S - 1 else last - 1
        parts = [self.history[m].faults for m in range(ks // S, whole + 1) if m in self.history]
        if whole < last and self._raw is not None:   # the window ends inside segment `last`
            k = self._raw[0]
            mask = (k >= max(ks, last * S)) & (k <= ke)
            if mask.any():
                parts.append(self._assess(self._raw, mask)[-1])
        for faults in parts:
            for name, got in faults.items():
                kinds = found.setdefault(name, [])
                kinds += [f.kind for f in got if f.kind not in kinds]
        return OrderedDict((n, tuple(found[n])) for n in self.names if n in found)

    def summary(self) -> list:
        """
        Return per channel {name, state, reasons, not_ok_s, first/last_not_ok_t_s}.

        ``state``: 'NOT OK' when the channel was NOT OK at some time, else 'OK';
        ``reasons``: 'kind: first detail' of every fault seen.
        """
        out = []
        for st in self.states.values():
            out.append({'name': st.name, 'state': 'NOT OK' if st.ever_not_ok else 'OK',
                        'reasons': [f'{k}: {d}' for k, d in st.kinds.items()],
                        'not_ok_s': st.not_ok_s,
                        'first_not_ok_t_s': (None if math.isnan(st.first_not_ok_t_s)
                                             else st.first_not_ok_t_s),
                        'last_not_ok_t_s': (None if math.isnan(st.last_not_ok_t_s)
                                            else st.last_not_ok_t_s)})
        return out


def optional_settings(settings) -> typing.Optional[HealthSettings]:
    """Return `settings` when the checks are enabled, else None (None: the defaults)."""
    settings = HealthSettings() if settings is None else settings
    return settings if settings.enabled else None
