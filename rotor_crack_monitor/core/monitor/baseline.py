# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Baseline files: their formats, their checks and the one loader (`load_baseline`).

A baseline is what `calibrate` (or the localiser's online learning) learned of a healthy
machine: `LearnedBaseline` at one speed (`change.py` learns it and judges against it),
`TransientBaseline` over a speed transient (`transient.py`). Both are strict JSON files tied
to the rig and monitor configurations they were learned with (`fingerprint`): a monitor with
other settings refuses them, naming the keys that differ. A key the file lacks (added to the
configuration after the file was written) is read at its default, with a warning naming it.

A file cannot fool the monitor (docs/baseline.md, "Baselines that cannot be fooled"):

- **Values checked on load** (`from_dict`, both kinds): thresholds finite, > 0 and no larger
  than the null distribution allows (`threshold_bound`); covariance blocks symmetric positive
  definite; references and passes plausible for the probes (`plausible_rms_m`: no window the
  channel checks call OK carries more); counts, rates and degrees of freedom consistent.
  Each refusal names the field, its value and the bound.
- **Content digest**: `save` writes ``content_sha256``, the SHA-256 of the file's canonical
  strict JSON without it (`content_digest`); `load_baseline` refuses a file whose content
  no longer matches ("modified since calibration") unless ``accept_modified`` (then with a
  `ModifiedBaselineWarning`; the value checks still apply). A file written before digests
  existed loads with a `FormatUpgradeWarning`.

A constant-speed file also keeps its calibration windows (``records``: per record its name,
sample digest, window speeds and probe coefficients, `CalibrationRecord`), so that
``calibrate --extend FILE`` learns from them and new records as one calibration would from
all the records (docs/baseline.md, "Extending a baseline"), without the old bags. At the
default 2 s windows every 1 s that is 24 complex numbers per second of record; stored as
base64 of their float64 bytes (exact), 1.8 MB per hour of record (JSON numbers with the
file's indentation: 7 MB per hour); `MAX_BASELINE_BYTES` then allows 35 hours of records,
and a larger file is refused when written (`write_file`), not first when read.
"""

import base64
import contextlib
from dataclasses import dataclass
import hashlib
import json
import math
from pathlib import Path
import warnings

import numpy as np

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.monitor.health import HealthSettings
from rotor_crack_monitor.core.monitor.settings import ChangeSettings
from rotor_crack_monitor.core.monitor.settings import MonitorConfig

FORMAT = 'rotor_crack_monitor learned baseline'
FORMAT_VERSION = 1
STATISTICS = ('glr', 'hotelling', 't1x')
TRANSIENT_FORMAT = 'rotor_crack_monitor transient baseline'
TRANSIENT_FORMAT_VERSION = 1
TRANSIENT_STATISTICS = ('glr', 'hotelling')
TWO_PI = 2.0 * np.pi
MAX_BASELINE_BYTES = 64 << 20   # the largest baseline file read [B]
DIGEST_KEY = 'content_sha256'
ACCEPT_OPTION = ('--accept-modified-baseline (localiser parameter '
                 'accept_modified_baseline)')
# estimated harmonics may exceed the window's own content by the bank's probe-map error:
# 0.5 % at constant speed, up to 30 % on a transient's resonances (docs/transients.md)
PLAUSIBLE_MARGIN = 1.3
# a threshold above `threshold_bound` arises from a healthy Monte Carlo with this probability
THRESHOLD_BOUND_PROBABILITY = 1e-9


class BaselineError(ValueError):
    """A baseline file or calibration record is unusable; the message says why and what to do."""


class ModifiedBaselineWarning(UserWarning):
    """A baseline file modified since calibration was loaded because the user accepted it."""


@dataclass(frozen=True)
class CalibrationRecord:
    """
    One calibration record's windows as the baseline learned from them (``calibrate --extend``).

    ``name`` its source (bag path), ``digest`` the SHA-256 of its samples (`learn.record_digest`;
    '' when learned from windows only), ``speeds_rad_s`` (n,) the windows' mean speeds
    [rad/s], ``coefficients`` (n, H, 2P) complex the windows' probe coefficients [m].
    """

    name: str
    digest: str
    speeds_rad_s: np.ndarray
    coefficients: np.ndarray

    def to_dict(self) -> dict:
        """
        Return plain JSON types; the coefficients in base64 (module docstring).

        (n, H, 2P, [re, im]) little-endian float64 bytes, ``coefficients_f64le_base64``, with
        their ``shape``: exact, and a quarter of the indented JSON numbers' size.
        """
        y = np.stack([self.coefficients.real, self.coefficients.imag], axis=-1)
        return {'name': self.name, 'digest': self.digest,
                'speeds_rad_s': np.asarray(self.speeds_rad_s, float).tolist(),
                'shape': list(y.shape),
                'coefficients_f64le_base64': base64.b64encode(
                    np.ascontiguousarray(y, '<f8').tobytes()).decode('ascii')}

    @classmethod
    def from_dict(cls, data: dict, shape: tuple, source: str) -> 'CalibrationRecord':
        """Rebuild from `to_dict`; `BaselineError` unless (n, H, 2P) = (n,) + `shape`."""
        with reading_fields(source, 'calibration record'):
            name, digest = str(data['name']), str(data['digest'])
            speeds = np.asarray(data['speeds_rad_s'], float)
            dims = tuple(int(v) for v in data['shape'])
            raw = base64.b64decode(data['coefficients_f64le_base64'], validate=True)
            y = np.frombuffer(raw, '<f8')
        if (len(dims) != 4 or dims[1:] != tuple(shape) + (2,) or speeds.shape != dims[:1]
                or y.size != math.prod(dims)
                or not (np.isfinite(y).all() and np.isfinite(speeds).all())):
            raise BaselineError(f'{source}: malformed calibration record {name!r} '
                                f'(coefficients {dims[:-1]} of {y.size} numbers, speeds '
                                f'{speeds.shape}; the reference is {tuple(shape)})')
        y = y.reshape(dims).astype(float)
        return cls(name=name, digest=digest, speeds_rad_s=speeds,
                   coefficients=y[..., 0] + 1j * y[..., 1])


def real_form(y: np.ndarray) -> np.ndarray:
    """[Re y; Im y] along the last axis: (..., 2P) complex -> (..., 4P) real."""
    return np.concatenate([y.real, y.imag], axis=-1)


@dataclass
class LearnedBaseline:
    """
    A machine's healthy harmonic content and its scatter, with the thresholds learned from it.

    Arrays: ``reference`` (H, 2P) complex [m] of the P probe pairs it was learned on,
    ``covariance`` (H, 4P, 4P) [m^2] of [Re y_k; Im y_k], ``runout`` (H, 2P) complex [m] or
    None (P = 3 on the paper rig: (H, 6), (H, 12, 12)). ``thresholds`` and
    ``healthy_quantiles`` per statistic name [-]. ``rig`` and ``monitor`` are the
    configurations it was learned with (plain dicts; a monitor with others refuses it).

    The envelope: ``speed_range_rad_s`` (low, high) [rad/s] the calibration windows' mean
    speeds spanned (None in files written before it was stored: no envelope is checked), and
    ``speed_terms`` (m, H, 2P) complex [m] or None: the reference at a window's speed Omega is
    ``reference + sum_j speed_terms[j - 1] x^j``, x = (Omega - speed_rad_s) / speed_rad_s
    (``change.reference_speed_order`` m = 1, 2; `reference_at`).

    ``records``: the calibration windows it was learned from, per record (`CalibrationRecord`;
    () in files written before they were stored, and then it cannot be extended).
    """

    reference: np.ndarray
    covariance: np.ndarray
    n_windows: int
    n_independent: int
    record_s: float
    speed_rad_s: float
    false_alarm_rate: float
    thresholds: dict
    healthy_quantiles: dict
    calibration_exceedance: dict
    rig: dict
    monitor: dict
    runout: np.ndarray = None
    sources: tuple = ()
    created_utc: str = ''
    speed_range_rad_s: tuple = None
    speed_terms: np.ndarray = None
    records: tuple = ()

    @property
    def n_harmonics(self) -> int:
        """H, harmonics 1X..HX held [-]."""
        return int(self.reference.shape[0])

    def relative_speed(self, speed_rad_s) -> np.ndarray:
        """Return x = (Omega - speed_rad_s) / speed_rad_s [-] of speeds Omega [rad/s]."""
        return (np.abs(np.asarray(speed_rad_s, float)) - abs(self.speed_rad_s)) \
            / abs(self.speed_rad_s)

    def reference_at(self, speed_rad_s: float = None) -> np.ndarray:
        """Return the healthy reference (H, 2P) complex [m] at a speed [rad/s] (None: centre)."""
        if self.speed_terms is None or speed_rad_s is None:
            return self.reference
        x = float(self.relative_speed(speed_rad_s))
        return self.reference + sum(t * x ** (j + 1) for j, t in enumerate(self.speed_terms))

    def envelope_reason(self, speed_rad_s: float, margin: float) -> str:
        """
        Why a window speed [rad/s] is outside the learned envelope ('' inside or unknown).

        Inside: within `margin` x the baseline speed [-] of the speeds it was learned at.
        """
        if self.speed_range_rad_s is None:
            return ''
        lo, hi = self.speed_range_rad_s
        pad = float(margin) * abs(self.speed_rad_s)
        speed = abs(float(speed_rad_s))
        if lo - pad <= speed <= hi + pad:
            return ''
        return (f"outside the baseline's envelope ({speed / TWO_PI:.3f} Hz, learned "
                f'{lo / TWO_PI:.3f}-{hi / TWO_PI:.3f} Hz)')

    @property
    def n_probes(self) -> int:
        """2P, the probes (P pairs) it was learned on [-]."""
        return int(self.reference.shape[1])

    def probe_noise_m(self) -> np.ndarray:
        """Scatter (H, 2P) of each probe coefficient, sqrt((var Re + var Im) / 2) [m]."""
        var = np.diagonal(self.covariance, axis1=1, axis2=2)              # (H, 4P)
        return np.sqrt(0.5 * (var[:, :self.n_probes] + var[:, self.n_probes:]))

    def compensated_reference(self) -> np.ndarray:
        """
        Return the reference minus the slow-roll runout (H, 2P) complex [m] (as is if none).

        2X..HX only are the probes' own: the 1X reference holds the known unbalance input's
        image too (`change.BankProbeMap.known_1x`).
        """
        return self.reference - (0 if self.runout is None else self.runout)

    # -- file -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain JSON types; complex arrays as [re, im] pairs."""
        def cplx(a):
            return None if a is None else np.stack([a.real, a.imag], axis=-1).tolist()
        return {'format': FORMAT, 'format_version': FORMAT_VERSION,
                'created_utc': self.created_utc, 'sources': list(self.sources),
                'units': {'reference': 'm', 'covariance': 'm^2', 'runout': 'm',
                          'speed_range_rad_s': 'rad/s', 'speed_terms': 'm',
                          'records.speeds_rad_s': 'rad/s',
                          'records.coefficients_f64le_base64': 'm',
                          'record_s': 's', 'speed_rad_s': 'rad/s', 'thresholds': '-'},
                'speed_rad_s': self.speed_rad_s, 'record_s': self.record_s,
                'n_windows': self.n_windows, 'n_independent': self.n_independent,
                'n_probe_pairs': self.n_probes // 2,
                'false_alarm_rate': self.false_alarm_rate,
                'thresholds': self.thresholds, 'healthy_quantiles': self.healthy_quantiles,
                'calibration_exceedance': self.calibration_exceedance,
                'probe_noise_m': self.probe_noise_m().tolist(),
                'reference': cplx(self.reference), 'runout': cplx(self.runout),
                'speed_range_rad_s': (None if self.speed_range_rad_s is None
                                      else [float(v) for v in self.speed_range_rad_s]),
                'speed_terms': cplx(self.speed_terms),
                'covariance': self.covariance.tolist(),
                'rig': self.rig, 'monitor': self.monitor,
                'records': [r.to_dict() for r in self.records]}

    def save(self, path) -> Path:
        """Write the JSON file atomically, with its content digest (`write_file`)."""
        return write_file(path, self.to_dict())

    @classmethod
    def from_dict(cls, data: dict, source: str = 'baseline',
                  health: HealthSettings = None) -> 'LearnedBaseline':
        """
        Rebuild from `to_dict` output; `BaselineError` naming what is missing or wrong.

        The values are checked (module docstring; `check_learned_values`), the reference and
        runout against the probes of `health` (the monitor's channel checks; default
        `HealthSettings()`).
        """
        if not isinstance(data, dict) or data.get('format') != FORMAT:
            raise BaselineError(f'{source}: not a rotor_crack_monitor baseline file (no '
                                f'"format": "{FORMAT}")')
        check_format_version(data, FORMAT_VERSION, source)
        with reading_fields(source, 'baseline'):
            ref = np.asarray(data['reference'], float)
            reference = ref[..., 0] + 1j * ref[..., 1]
            cov = np.asarray(data['covariance'], float)
            run = data.get('runout')
            runout = None if run is None else (np.asarray(run, float)[..., 0]
                                               + 1j * np.asarray(run, float)[..., 1])
            rng = data.get('speed_range_rad_s')
            terms = data.get('speed_terms')
            terms = None if terms is None else (np.asarray(terms, float)[..., 0]
                                                + 1j * np.asarray(terms, float)[..., 1])
            out = cls(reference=reference, covariance=cov,
                      n_windows=int(data['n_windows']),
                      n_independent=int(data['n_independent']),
                      record_s=float(data['record_s']),
                      speed_rad_s=float(data['speed_rad_s']),
                      false_alarm_rate=float(data['false_alarm_rate']),
                      thresholds={k: float(v) for k, v in data['thresholds'].items()},
                      healthy_quantiles=dict(data['healthy_quantiles']),
                      calibration_exceedance=dict(data['calibration_exceedance']),
                      rig=dict(data['rig']), monitor=dict(data['monitor']), runout=runout,
                      sources=tuple(data.get('sources', ())),
                      created_utc=str(data.get('created_utc', '')),
                      speed_range_rad_s=None if rng is None else (float(rng[0]),
                                                                  float(rng[1])),
                      speed_terms=terms)
        check_probe_arrays(out, data, source)
        records = data.get('records', [])
        if not isinstance(records, list):
            raise BaselineError(f'{source}: malformed baseline (records: {type(records)})')
        out.records = tuple(CalibrationRecord.from_dict(r, reference.shape, source)
                            for r in records)
        if not (np.isfinite(out.covariance).all() and np.isfinite(out.reference).all()):
            raise BaselineError(f'{source}: malformed baseline (non-finite numbers)')
        check_thresholds(out.thresholds, STATISTICS, source)
        check_learned_values(out, source, health)
        return out

    @classmethod
    def load(cls, path, rig: dict = None, monitor: dict = None, health: HealthSettings = None,
             accept_modified: bool = False) -> 'LearnedBaseline':
        """
        Read a constant-speed baseline file: `load_baseline` of this kind only.

        :raises BaselineError: missing, unreadable, corrupt, implausible, modified since
            calibration, or learned with other configurations (the differing keys named).
        """
        return load_baseline(path, rig, monitor, health, accept_modified, kind=cls)


def check_probe_arrays(baseline: LearnedBaseline, data: dict, source: str) -> None:
    """
    Raise BaselineError unless the arrays are (H, 2P), (H, 4P, 4P), (H, 2P) for P >= 1 pairs.

    P is the file's ``n_probe_pairs`` (a file written before it was stored: the reference's).
    """
    ref, cov = baseline.reference, baseline.covariance
    h, n = ref.shape if ref.ndim == 2 else (-1, -1)
    pairs = data.get('n_probe_pairs', n // 2)
    if (n < 2 or n % 2 or pairs != n // 2 or cov.shape != (h, 2 * n, 2 * n)
            or (baseline.runout is not None and baseline.runout.shape != (h, n))
            or (baseline.speed_terms is not None and (baseline.speed_terms.ndim != 3 or
                                                      baseline.speed_terms.shape[1:] != (h, n)))
            or (baseline.speed_range_rad_s is not None
                and not 0.0 < baseline.speed_range_rad_s[0] <= baseline.speed_range_rad_s[1])):
        raise BaselineError(f'{source}: malformed baseline (array shapes {ref.shape}, '
                            f'{cov.shape}, n_probe_pairs {pairs!r})')


def check_probe_count(n_probes: int, source, rig=None) -> None:
    """
    Refuse a baseline of `n_probes` = 2P probes for a rig with another number of probe pairs.

    :param rig: the running rig, a `RigConfig` or its plain dict (`config.to_dict`); None:
        nothing to check.
    :raises BaselineError: naming both pair counts.
    """
    if rig is None:
        return
    probes = rig.get('probes') if isinstance(rig, dict) else rig.probes
    if probes is not None and 2 * len(probes) != n_probes:
        raise BaselineError(
            f'{source}: learned on {n_probes // 2} probe pairs ({n_probes} probes), the rig '
            f'has {len(probes)} ({2 * len(probes)} probes); calibrate again on this rig')


def check_format_version(data: dict, version: int, source: str) -> None:
    """Raise BaselineError unless the file's format_version is `version`."""
    if data.get('format_version') != version:
        raise BaselineError(f'{source}: format_version {data.get("format_version")!r}, '
                            f'this monitor reads {version}')


@contextlib.contextmanager
def reading_fields(source: str, kind: str):
    """Turn a missing or mistyped field met inside into BaselineError naming it."""
    try:
        yield
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        name = exc.args[0] if isinstance(exc, KeyError) else exc
        raise BaselineError(f'{source}: malformed {kind} ({name!r})') from None


def check_thresholds(thresholds: dict, statistics, source: str) -> None:
    """Raise BaselineError if a statistic of `statistics` has no threshold."""
    missing = [s for s in statistics if s not in thresholds]
    if missing:
        raise BaselineError(f'{source}: malformed baseline (no threshold for {missing})')


def independent_windows(n: int, window_s: float, hop_s: float) -> int:
    """Return the non-overlapping windows' worth of n windows of window_s every hop_s [-]."""
    return int(math.floor(n * min(1.0, hop_s / window_s) + 1e-9))


def required_windows(min_windows_per_dimension: float, n_probes: int) -> int:
    """
    Return the independent windows a constant-speed baseline of 2P = `n_probes` needs [-].

    ``change.min_windows_per_dimension`` x 4P, the dimension of one harmonic's covariance.
    """
    return int(math.ceil(float(min_windows_per_dimension) * 2 * n_probes))


def plausible_rms_m(health: HealthSettings = None) -> float:
    """
    Return the largest RMS [m] of a probe's harmonic content a baseline may hold.

    A window is learned from only when its probes are OK (`health`): every sample within
    ``linear_range_m`` and the peak-to-peak within ``plausible_pp_m``. The harmonic part of
    such a window has an RMS sqrt(sum_k |y_k|^2 / 2) at most min(linear_range_m,
    plausible_pp_m / 2) (Bessel's inequality: a projection is no larger than the signal, whose
    RMS about any level is at most its largest departure from it), times `PLAUSIBLE_MARGIN`
    for the estimation error. With the checks disabled, ``implausible_m`` (never a
    displacement).
    """
    health = HealthSettings() if health is None else health
    if not health.enabled:
        return PLAUSIBLE_MARGIN * health.implausible_m
    return PLAUSIBLE_MARGIN * min(health.linear_range_m, 0.5 * health.plausible_pp_m)


def _bound_text(health: HealthSettings) -> str:
    """Return where `plausible_rms_m` comes from, for a refusal."""
    health = HealthSettings() if health is None else health
    if not health.enabled:
        return f'health.implausible_m {health.implausible_m:g} m'
    return (f'health.linear_range_m {health.linear_range_m:g} m, health.plausible_pp_m '
            f'{health.plausible_pp_m:g} m')


def check_plausible_harmonics(y: np.ndarray, what: str, source: str,
                              health: HealthSettings = None, first: int = 2) -> None:
    """
    Refuse probe coefficients y (..., H, 2P) complex [m] no OK window can carry.

    Harmonics `first`..H are checked: the bank's coefficients mapped back to the probes are
    the probes' own 2X..HX, but their 1X carries a constant of the known unbalance input
    (`change`, 1), no probe reading; a slow-roll runout is the probes' own from 1X.

    :raises BaselineError: naming the field, the probe, its RMS and the bound
        (`plausible_rms_m`).
    """
    part = y[..., first - 1:, :]
    rms = np.sqrt(0.5 * np.sum(np.abs(part) ** 2, axis=-2))                # (..., 2P)
    bound = plausible_rms_m(health)
    if rms.size and float(rms.max()) > bound:
        probe = int(np.unravel_index(np.argmax(rms), rms.shape)[-1]) + 1
        raise BaselineError(
            f'{source}: implausible {what}: probe y{probe} carries {float(rms.max()):.4g} m RMS '
            f'over {first}X..{y.shape[-2]}X, above {bound:.4g} m, the most a window whose '
            f'probes are OK can carry ({_bound_text(health)}, x {PLAUSIBLE_MARGIN:g} for the '
            'estimation error); calibrate again')


def _check_positive(value, what: str, source: str, low: float = 0.0, high: float = math.inf,
                    closed: bool = False) -> None:
    """Refuse a value that is not finite inside (low, high) ([low, high) when `closed`)."""
    v = float(value)
    ok = math.isfinite(v) and (v >= low if closed else v > low) and v < high
    if not ok:
        interval = f'{"[" if closed else "("}{low:g}, {high:g})'
        raise BaselineError(f'{source}: implausible baseline: {what} = {v:.6g}, must be '
                            f'finite and in {interval}; calibrate again')


def _monte_carlo_exceedance(false_alarm_rate: float) -> float:
    """
    Return beta: a threshold Monte Carlo exceeds the null's (1 - beta) quantile rarely.

    The (1 - alpha) quantile of N draws lies above the true (1 - beta) quantile only when at
    least m = N - ceil((N - 1)(1 - alpha)) draws do: P = I_beta(m, N - m + 1), set to
    `THRESHOLD_BOUND_PROBABILITY` at the fewest draws allowed (``change.monte_carlo_draws``
    minimum 1000; more draws concentrate the quantile further).
    """
    from scipy import special   # here: thresholds only (0.03 s of import the start-up skips)

    draws = int(ChangeSettings.__dataclass_fields__['monte_carlo_draws'].metadata['min'])
    m = max(1, draws - math.ceil((draws - 1) * (1.0 - false_alarm_rate) - 1e-12))
    return float(special.betaincinv(m, draws - m + 1, THRESHOLD_BOUND_PROBABILITY))


def threshold_bound(false_alarm_rate: float, n_harmonics: int, dim: int,
                    n_independent: int = None, dof: float = None) -> float:
    """
    Return the largest threshold [-] a healthy Monte Carlo gives (`THRESHOLD_BOUND_PROBABILITY`).

    Every statistic (glr, hotelling, t1x) is at most the sum Q over the H harmonics of the
    whitened change's squared norm (a projection is no larger). With beta from
    `_monte_carlo_exceedance`:

    - constant speed (`n_independent` n): each harmonic's term is the Hotelling prediction
      form (n + 1) p (n - 1) / (n (n - p)) F(p, n - p), p = `dim` (4P); P(Q > H q(beta / H))
      <= beta by the union bound;
    - transient (`dof` nu): each of the m = H p whitened coordinates is N(0, 1) /
      sqrt(chi2_nu / nu); Q <= chi2_m / v0 unless some chi2_nu / nu < v0, so with v0 the
      beta / (2 m) quantile of chi2_nu / nu the bound is the chi2_m (1 - beta / 2) quantile
      over v0.
    """
    from scipy import special   # here: thresholds only (0.03 s of import the start-up skips)

    beta = _monte_carlo_exceedance(false_alarm_rate)
    h, p = int(n_harmonics), int(dim)
    if dof is None:
        n = int(n_independent)
        f = special.fdtri(p, n - p, 1.0 - beta / h)   # F(p, n - p) survival inverse
        return float(h * (n + 1) * p * (n - 1) / (n * (n - p)) * f)
    m = h * p
    v0 = 2.0 * special.gammaincinv(dof / 2.0, beta / (2 * m)) / dof   # chi2 quantile
    return float(special.chdtri(m, beta / 2) / v0)


def _check_threshold_values(baseline, statistics, bound: float, basis: str, source: str):
    """Refuse thresholds that are not finite and > 0, or above `bound` (`threshold_bound`)."""
    for name in statistics:
        value = baseline.thresholds[name]
        _check_positive(value, f'thresholds.{name}', source)
        if value > bound:
            raise BaselineError(
                f'{source}: implausible baseline: thresholds.{name} = {value:.6g}, above '
                f'{bound:.6g}, the most the null distribution gives ({basis}, false_alarm_rate '
                f'{baseline.false_alarm_rate:g}); calibrate again')


def check_learned_values(baseline: 'LearnedBaseline', source: str,
                         health: HealthSettings = None) -> None:
    """
    Refuse a constant-speed baseline whose values no calibration gives (module docstring).

    :raises BaselineError: naming the field, its value and the bound.
    """
    _check_positive(baseline.false_alarm_rate, 'false_alarm_rate', source, high=1.0)
    _check_positive(baseline.record_s, 'record_s', source)
    _check_positive(abs(baseline.speed_rad_s), '|speed_rad_s|', source)
    stored = _stored_section(baseline.monitor, 'change').get(
        'min_windows_per_dimension', ChangeSettings.min_windows_per_dimension)
    need = required_windows(stored, baseline.n_probes)
    if baseline.n_independent < need or baseline.n_independent > baseline.n_windows:
        raise BaselineError(
            f'{source}: implausible baseline: n_independent = {baseline.n_independent}, must '
            f'be {need} (change.min_windows_per_dimension x {2 * baseline.n_probes}) to '
            f'n_windows = {baseline.n_windows}; calibrate again')
    for k, block in enumerate(baseline.covariance, start=1):
        scale = float(np.max(np.abs(np.diagonal(block))))
        if not np.all(np.abs(block - block.T) <= 1e-9 * scale):
            raise BaselineError(f'{source}: implausible baseline: covariance of the {k}X is '
                                'not symmetric; calibrate again')
        try:
            np.linalg.cholesky(block)
        except np.linalg.LinAlgError:
            raise BaselineError(f'{source}: implausible baseline: covariance of the {k}X is '
                                'not positive definite (a covariance is); calibrate '
                                'again') from None
    _check_variances(np.diagonal(baseline.covariance, axis1=1, axis2=2), 'covariance', source,
                     health)
    check_plausible_harmonics(baseline.reference, 'reference', source, health)
    if baseline.runout is not None:
        check_plausible_harmonics(baseline.runout, 'runout', source, health, first=1)
    dim = int(baseline.covariance.shape[-1])
    bound = threshold_bound(baseline.false_alarm_rate, baseline.n_harmonics, dim,
                            n_independent=baseline.n_independent)
    _check_threshold_values(baseline, STATISTICS, bound, f'{baseline.n_independent} '
                            f'independent windows, {baseline.n_harmonics} harmonics of {dim} '
                            'coordinates', source)


def _check_variances(var: np.ndarray, what: str, source: str, health: HealthSettings):
    """
    Refuse a variance of a probe coordinate [m^2] above 2 `plausible_rms_m` ^2.

    |Re y_k| <= |y_k| <= sqrt(2) RMS of the window's harmonic content, so no coordinate of an
    OK window scatters more.
    """
    bound = 2.0 * plausible_rms_m(health) ** 2
    worst = float(np.max(var))
    if worst > bound:
        raise BaselineError(
            f'{source}: implausible baseline: a variance of {what} is {worst:.4g} m^2, above '
            f'{bound:.4g} m^2, the most a probe coefficient of a window whose probes are OK '
            f'can scatter ({_bound_text(health)}); calibrate again')


def _stored_section(monitor: dict, name: str) -> dict:
    """Return section `name` of a stored monitor configuration ({} when absent)."""
    section = monitor.get(name) if isinstance(monitor, dict) else None
    return section if isinstance(section, dict) else {}


def content_digest(data: dict) -> str:
    """
    Return the SHA-256 (hex) of a baseline file's content without its ``content_sha256``.

    Canonical strict JSON (`jsonsafe.dumps`, keys sorted, no spaces): the same for the dict
    `save` writes and for the one `json.loads` reads back (floats round-trip exactly).
    """
    body = {k: v for k, v in jsonsafe.plain(data).items() if k != DIGEST_KEY}
    text = jsonsafe.dumps(body, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode('utf-8')).hexdigest()


def write_file(path, data: dict) -> Path:
    """
    Write a baseline's `to_dict` output atomically (strict JSON) with its content digest.

    :raises BaselineError: the file would be larger than `MAX_BASELINE_BYTES`, which no
        reader takes (calibration records of more than about 35 hours): nothing is written.
    """
    data = jsonsafe.plain(data)
    data[DIGEST_KEY] = content_digest(data)
    text = jsonsafe.dumps(data, indent=1) + '\n'
    size = len(text.encode('utf-8'))
    if size > MAX_BASELINE_BYTES:
        windows = sum(len(r.get('speeds_rad_s', ())) for r in data.get('records', ()))
        raise BaselineError(
            f'{path}: not written: it would be {size / 2**20:.0f} MiB, more than the '
            f'{MAX_BASELINE_BYTES >> 20} MiB a baseline file is read up to (its calibration '
            f'records hold {windows} windows); calibrate the recent healthy records into a '
            'new baseline instead of extending this one')
    return jsonsafe.write_text(path, text)


def check_digest(data: dict, source, accept_modified: bool = False) -> None:
    """
    Refuse a file whose content differs from what was calibrated (`content_digest`).

    No digest (a file written before digests existed): a `FormatUpgradeWarning`. A digest
    that differs: `BaselineError`, or with `accept_modified` a `ModifiedBaselineWarning`.
    """
    stored = data.get(DIGEST_KEY)
    if stored is None:
        warnings.warn(config_mod.FormatUpgradeWarning(
            f'{source}: no content digest (written before digests existed): an edit since '
            'calibration cannot be detected; calibrate again to add one'), stacklevel=3)
        return
    if stored == content_digest(data):
        return
    if not accept_modified:
        raise BaselineError(f'{source}: modified since calibration (content digest differs): '
                            f'calibrate again, or accept it with {ACCEPT_OPTION}')
    warnings.warn(ModifiedBaselineWarning(
        f'{source}: modified since calibration (content digest differs); accepted as asked: '
        'its values passed the checks on load, what was edited is not known'), stacklevel=3)


def read_json(path: Path):
    """
    Return the parsed JSON of a baseline file (any kind); `BaselineError` saying why not.

    Read only if at most MAX_BASELINE_BYTES (a transient baseline of 20 passes of 1000
    windows is ~22 MB of JSON), so a device or a wrong file cannot exhaust memory.
    """
    try:
        text = config_mod.read_config_text(path, 'baseline file', MAX_BASELINE_BYTES)
    except config_mod.ConfigError as exc:
        raise BaselineError(str(exc)) from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise BaselineError(f'{path}: not a baseline file (invalid JSON: {exc})') from None


def check_configurations(baseline, path, rig: dict = None, monitor: dict = None) -> None:
    """
    Refuse a baseline (any kind) learned with other configurations than `rig`, `monitor`.

    :raises BaselineError: naming the differing keys (a key the file lacks is read at its
        default, `_with_defaults`).
    """
    for name, want in (('rig', rig), ('monitor', monitor)):
        if want is None:
            continue
        lacks = []
        diff = config_mod.config_differences(
            _stored_config(name, getattr(baseline, name), lacks, f'{path} ({name})'), want)
        if lacks and not diff:
            shown = ', '.join(lacks[:8]) + (f' and {len(lacks) - 8} more' if len(lacks) > 8
                                            else '')
            warnings.warn(config_mod.FormatUpgradeWarning(
                f'{path}: written by an older version (baseline format_version '
                f'{getattr(baseline, "format_version", 1)}) without the {name} keys {shown}; '
                'read at their defaults, the behaviour it was learned with'), stacklevel=2)
        if diff:
            shown = ', '.join(diff[:8]) + (f' and {len(diff) - 8} more' if len(diff) > 8
                                           else '')
            raise BaselineError(
                f'{path}: learned with another {name} configuration (differs in {shown});'
                ' calibrate again with this configuration')


def _stored_config(name: str, stored, lacks: list = None, source: str = ''):
    """
    Return a baseline's stored configuration in today's form, to compare with the running one.

    A rig is read as a rig file is (`config.rig_from_dict`: the first rig form upgraded, its
    defaults filled in; the first form with a warning naming `source`); a monitor configuration
    gets the defaults of keys it lacks. A rig that no longer loads is compared as stored (it
    then differs).
    """
    if name == 'rig' and isinstance(stored, dict):
        try:
            return config_mod.to_dict(config_mod.rig_from_dict(stored, source))
        except config_mod.ConfigError:
            return stored
    return _with_defaults(stored, _default_config(name), lacks)


def _default_config(name: str) -> dict:
    """Return the fingerprint of the default configuration `name` ({} for the rig)."""
    if name != 'monitor':
        return {}
    return fingerprint(None, MonitorConfig())[1]


def _with_defaults(stored: dict, defaults: dict, lacks: list = None, prefix: str = '') -> dict:
    """
    Return `stored` with the keys it lacks taken from `defaults` (recursively).

    A key added to the configuration after a baseline was written is read at its default, the
    behaviour the baseline was learned with (the defaults of new keys keep the old behaviour:
    e.g. ``schedule.speed_range_hz: []``, one design). The dotted names of the keys taken
    from `defaults` are appended to `lacks` (when given).
    """
    if not isinstance(stored, dict) or not isinstance(defaults, dict):
        return stored
    out = dict(stored)
    for key, value in defaults.items():
        if key in out:
            out[key] = _with_defaults(out[key], value, lacks, f'{prefix}{key}.')
        else:
            out[key] = value
            if lacks is not None:
                lacks.append(f'{prefix}{key}')
    return out


def fingerprint(rig, monitor) -> tuple:
    """
    Return the (rig, monitor) configurations a baseline is tied to, as plain dicts.

    Everything except ``detector.probe_noise_m`` (the baseline replaces the configured noise
    with the measured one, so restating the noise must not invalidate it),
    ``change.evidence_windows`` (how many windows the location averages),
    ``change.gain_tracking_s`` (how long the reported gains average), ``stream`` (gap and
    speed-step handling), ``judge`` (how judged windows become the verdict) and ``health``
    (the channel checks: a window with a NOT OK channel is never learned from): nothing
    learned depends on those.
    """
    rig_fp = None if rig is None else config_mod.to_dict(rig)
    if monitor is None:
        return rig_fp, None
    mon = config_mod.to_dict(monitor)
    mon.pop('stream', None)
    mon.pop('judge', None)
    mon.pop('health', None)
    mon['detector'] = {k: v for k, v in mon['detector'].items() if k != 'probe_noise_m'}
    mon['change'] = {k: v for k, v in mon.get('change', {}).items()
                     if k not in ('evidence_windows', 'gain_tracking_s')}
    return rig_fp, json.loads(jsonsafe.dumps(mon))


def _interp_pass(speeds_hz: np.ndarray, y: np.ndarray, s_hz: float) -> np.ndarray:
    """Linear interpolation in speed of one pass's y (n, H, 2P) at s_hz; (H, 2P) complex."""
    order = np.argsort(speeds_hz)
    s, yy = speeds_hz[order], y[order]
    j = int(np.clip(np.searchsorted(s, s_hz) - 1, 0, s.size - 2)) if s.size > 1 else 0
    if s.size == 1 or s[j + 1] == s[j]:
        return yy[j]
    a = float(np.clip((s_hz - s[j]) / (s[j + 1] - s[j]), 0.0, 1.0))
    return (1.0 - a) * yy[j] + a * yy[j + 1]


@dataclass
class TransientBaseline:
    """
    Healthy passes of a transient, their pass-to-pass scatter and the thresholds.

    ``passes``: [(speeds (n_p,) [Hz], y (n_p, H, 2P) complex [m])] of the P probe pairs it
    was learned on (six probes on the paper rig); ``floor`` (H, 4P) [m^2] the pass-to-pass
    variance of each real coordinate [Re y; Im y] where nothing resonates,
    with ``floor_dof`` [-] degrees of freedom; ``speed_scatter_hz`` (H,) [Hz] the speed
    offset between passes that explains the scatter on the resonances.
    """

    passes: list
    floor: np.ndarray
    floor_dof: float
    speed_scatter_hz: np.ndarray
    false_alarm_rate: float
    thresholds: dict
    window_s: float
    hop_s: float
    rig: dict
    monitor: dict
    sources: tuple = ()
    created_utc: str = ''

    @property
    def n_passes(self) -> int:
        """P, healthy passes [-]."""
        return len(self.passes)

    @property
    def n_probes(self) -> int:
        """2P, the probes (P pairs) it was learned on [-]."""
        return int(self.floor.shape[1]) // 2

    @property
    def speed_range_hz(self) -> tuple:
        """Speeds [Hz] every pass covered: (low, high)."""
        return (max(float(s.min()) for s, _ in self.passes),
                min(float(s.max()) for s, _ in self.passes))

    def in_range(self, speed_rad_s: float) -> bool:
        """Whether a window at `speed_rad_s` [rad/s] lies inside every pass's speeds."""
        lo, hi = self.speed_range_hz
        return lo <= abs(speed_rad_s) / TWO_PI <= hi

    def reference(self, speed_rad_s: float) -> np.ndarray:
        """Mean healthy y (H, 2P) complex [m] at `speed_rad_s` [rad/s] over the passes."""
        s_hz = abs(speed_rad_s) / TWO_PI
        return np.mean([_interp_pass(s, y, s_hz) for s, y in self.passes], axis=0)

    def slope(self, speed_rad_s: float) -> np.ndarray:
        """
        |d y_ref / d Omega| per real coordinate (H, 4P) [m/Hz] of the mean pass.

        The larger of the two one-sided differences over one window spacing: on the top of a
        resonance the central difference of Re and Im nearly vanishes while the response
        there is the most sensitive to a speed offset. Measured on the typical coast-down
        (docs/transients.md): with the central difference two windows of a healthy pass on
        the 2X peak exceeded the threshold (statistic 12909 and 157 against 35.6); with this
        slope the largest was 52; the smaller one-sided difference (or the larger of it and
        the central one) lowered the cracks' statistics further.
        """
        s_hz = abs(speed_rad_s) / TWO_PI
        h = self.slope_step_hz
        mid = self.reference(TWO_PI * s_hz)
        up = np.abs(real_form(self.reference(TWO_PI * (s_hz + h)) - mid))
        down = np.abs(real_form(mid - self.reference(TWO_PI * (s_hz - h))))
        return np.maximum(up, down) / h

    @property
    def slope_step_hz(self) -> float:
        """Speed step [Hz] of the slope's central difference: the passes' window spacing."""
        return float(np.median(np.concatenate([np.abs(np.diff(np.sort(s)))
                                               for s, _ in self.passes])))

    def change_variance(self, speed_rad_s: float) -> np.ndarray:
        """
        Variance (H, 4P) [m^2] of a new window's change d = y - y_ref at a speed [rad/s].

        floor + (speed_scatter_hz |d y_ref / d Omega|)^2, times 1 + 1/P for the reference's
        own scatter (module docstring, 2).
        """
        var = self.floor + (self.speed_scatter_hz[:, None] * self.slope(speed_rad_s)) ** 2
        return var * (1.0 + 1.0 / self.n_passes)

    # -- file -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain JSON types; complex arrays as [re, im] pairs."""
        return {'format': TRANSIENT_FORMAT, 'format_version': TRANSIENT_FORMAT_VERSION,
                'created_utc': self.created_utc, 'sources': list(self.sources),
                'units': {'speeds_hz': 'Hz', 'y': 'm', 'floor': 'm^2',
                          'speed_scatter_hz': 'Hz', 'window_s': 's'},
                'passes': [{'speeds_hz': s.tolist(),
                            'y': np.stack([y.real, y.imag], axis=-1).tolist()}
                           for s, y in self.passes],
                'floor': self.floor.tolist(), 'floor_dof': self.floor_dof,
                'speed_scatter_hz': self.speed_scatter_hz.tolist(),
                'false_alarm_rate': self.false_alarm_rate, 'thresholds': self.thresholds,
                'window_s': self.window_s, 'hop_s': self.hop_s,
                'rig': self.rig, 'monitor': self.monitor}

    save = LearnedBaseline.save   # atomic JSON write of `to_dict`, the same for both

    def floor_degrees_of_freedom(self) -> float:
        """
        Degrees of freedom [-] of the floor's median estimate from the windows in range.

        2/pi of the (P - 1) / P independent windows' worth of the pass windows inside
        `speed_range_hz` (`transient._scatter`).
        """
        lo, hi = self.speed_range_hz
        inside = sum(int(np.sum((s >= lo) & (s <= hi))) for s, _ in self.passes)
        p = self.n_passes
        return float(2.0 / np.pi * inside * (p - 1) / p * min(1.0, self.hop_s / self.window_s))

    @classmethod
    def from_dict(cls, data: dict, source: str = 'baseline',
                  health: HealthSettings = None) -> 'TransientBaseline':
        """
        Rebuild from `to_dict` output; `BaselineError` naming what is missing or wrong.

        The values are checked as a constant-speed baseline's are (`check_transient_values`).
        """
        check_format_version(data, TRANSIENT_FORMAT_VERSION, source)
        with reading_fields(source, 'transient baseline'):
            passes = []
            for p in data['passes']:
                y = np.asarray(p['y'], float)
                passes.append((np.asarray(p['speeds_hz'], float), y[..., 0] + 1j * y[..., 1]))
            out = cls(passes=passes, floor=np.asarray(data['floor'], float),
                      floor_dof=float(data['floor_dof']),
                      speed_scatter_hz=np.asarray(data['speed_scatter_hz'], float),
                      false_alarm_rate=float(data['false_alarm_rate']),
                      thresholds=dict(data['thresholds']),
                      window_s=float(data['window_s']), hop_s=float(data['hop_s']),
                      rig=dict(data['rig']), monitor=dict(data['monitor']),
                      sources=tuple(data.get('sources', ())),
                      created_utc=str(data.get('created_utc', '')))
        h = out.floor.shape[0] if out.floor.ndim == 2 else -1
        n = out.floor.shape[1] // 2 if out.floor.ndim == 2 else -1   # 2P probes
        shapes_ok = (n >= 2 and out.floor.shape == (h, 2 * n)
                     and out.speed_scatter_hz.shape == (h,)
                     and all(y.shape == (s.size, h, n) for s, y in out.passes))
        if not shapes_ok or len(out.passes) < 2:
            raise BaselineError(f'{source}: malformed transient baseline (array shapes or '
                                'fewer than 2 passes)')
        if not all(np.isfinite(a).all() for a in (out.floor, out.speed_scatter_hz)):
            raise BaselineError(f'{source}: malformed transient baseline (non-finite numbers)')
        check_thresholds(out.thresholds, TRANSIENT_STATISTICS, source)
        check_transient_values(out, source, health)
        return out


def check_transient_values(baseline: TransientBaseline, source: str,
                           health: HealthSettings = None) -> None:
    """
    Refuse a transient baseline whose values no calibration gives (module docstring).

    :raises BaselineError: naming the field, its value and the bound.
    """
    _check_positive(baseline.false_alarm_rate, 'false_alarm_rate', source, high=1.0)
    _check_positive(baseline.window_s, 'window_s', source)
    _check_positive(baseline.hop_s, 'hop_s', source)
    for i, (s, y) in enumerate(baseline.passes, start=1):
        if not (np.isfinite(s).all() and np.all(s >= 0) and np.isfinite(y).all()):
            raise BaselineError(f'{source}: implausible baseline: pass {i} holds speeds < 0 '
                                'or non-finite numbers; calibrate again')
        check_plausible_harmonics(y, f'pass {i}', source, health)
    _check_positive(float(np.min(baseline.floor)), 'min(floor)', source)
    _check_variances(baseline.floor, 'floor', source, health)
    _check_positive(float(np.min(baseline.speed_scatter_hz)), 'min(speed_scatter_hz)', source,
                    closed=True)
    want = baseline.floor_degrees_of_freedom()
    if not (want > 0 and abs(baseline.floor_dof - want) <= 1e-9 * want):
        raise BaselineError(
            f'{source}: implausible baseline: floor_dof = {baseline.floor_dof:.6g}, its passes '
            f'give {want:.6g} (transient._scatter); calibrate again')
    h, dim = baseline.floor.shape
    bound = threshold_bound(baseline.false_alarm_rate, h, dim, dof=baseline.floor_dof)
    _check_threshold_values(baseline, TRANSIENT_STATISTICS, bound,
                            f'{baseline.floor_dof:.4g} degrees of freedom, {h} harmonics of '
                            f'{dim} coordinates', source)


def load_baseline(path, rig: dict = None, monitor: dict = None, health: HealthSettings = None,
                  accept_modified: bool = False, kind=None):
    """
    Read a baseline file of either kind: `LearnedBaseline` or `TransientBaseline`.

    Checked in this order: the values (`from_dict`, the probes against `health`, the
    monitor's channel checks; default `HealthSettings()`), the content digest
    (`check_digest`: a file modified since calibration is refused unless
    `accept_modified`), the probe count and the configurations (differing keys named).

    :param kind: the class the file must be (None: the file's own kind).
    :raises BaselineError: saying why and what to do.
    """
    path = Path(path)
    data = read_json(path)
    if kind is None:
        kind = (TransientBaseline if isinstance(data, dict)
                and data.get('format') == TRANSIENT_FORMAT else LearnedBaseline)
    out = kind.from_dict(data, str(path), health)
    check_digest(data, path, accept_modified)
    check_probe_count(out.n_probes, path, rig)
    check_configurations(out, path, rig, monitor)
    return out


def stored_monitor(baseline) -> MonitorConfig:
    """
    Return the monitor configuration a baseline was learned with, as a `MonitorConfig`.

    What the fingerprint leaves out (the configured probe noise, the evidence windows, the
    stream, judge and health settings) is read at its default; keys the file lacks likewise
    (`_with_defaults`, with a `FormatUpgradeWarning` from the check on load).
    """
    stored = _with_defaults(baseline.monitor, _default_config('monitor'))
    try:
        return config_mod.from_dict(MonitorConfig, stored, 'monitor')
    except config_mod.ConfigError as exc:
        raise BaselineError(f'the monitor configuration stored in the baseline does not load '
                            f'({exc}); give the monitor configuration with --config') from None
