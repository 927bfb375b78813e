# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Detection and location in speed transients (run-up, coast-down) against learned healthy passes.

At constant speed the machine's healthy state is one reference vector per harmonic and one
covariance (`change.py`). In a transient both depend on the speed, and strongly so: measured
on the simulated rig with the `typical` nuisances, coast-down 35 -> 12 Hz in 60 s
(docs/transients.md), the healthy probe 2X rises from 1-5 um to 145 um at half the first
critical (18.5 Hz) and the 3X to 73 um at a third of it. Two healthy coast-downs of the same
machine differ there by 36 um (2X) and 137 um (3X), while elsewhere they differ by 30-60 nm,
the probe noise. A 0.2 crack adds 40-700 nm of 2X over the whole coast-down: far above the
noise off the resonances and far below the pass-to-pass scatter on them.

Decisions:

1. **Probe space at the window's speed** (`SpeedMaps`): the bank's coefficients are mapped to
   the probe coefficients y_k with the transfer of the bank *as it runs at the window's mean
   speed* (`bank.designs_at`, the scheduled bank's blended matrices), and each element's
   predicted crack response is the rotor's frequency response at k Omega of that speed
   (`MatchedLocaliser.probe_predictions_at`). Both are computed exactly per window (cached at
   `speed_resolution_hz`), not interpolated from a grid: near a resonance they change by
   orders of magnitude within a grid step.
2. **Healthy passes, not one** (`learn_transient`): the reference y_ref,k(Omega) is the mean
   of P >= `min_passes` healthy transients of the same profile, each interpolated linearly in
   speed. One pass cannot tell its own scatter from the signature: a reference learned from one
   coast-down flags every resonance passage.
3. **Scatter model** (`_scatter`), per harmonic k and real coordinate i (Re and Im of the 2P
   probes, taken as independent: a few passes cannot carry a 4P x 4P covariance per speed):
   var = floor + (dOmega_k |d y_ref / d Omega|)^2, times 1 + 1/P for the reference's own
   scatter. The floor is the robust (median) pass-to-pass variance over all windows, the noise
   where nothing resonates; dOmega_k [Hz] is the speed offset between passes that explains the
   excess on the resonances (least squares on the squared slope of the mean pass). Two numbers
   per harmonic and coordinate learned from every window: tens of degrees of freedom, where
   variances per speed band had 1-3 and thresholds of 10^3..10^5 (measured).
4. **Statistics** as at constant speed, on the whitened change z = d / sd: ``glr`` (matched
   likelihood ratio of one element's 2X/3X load, max over elements, the alarm statistic) and
   ``hotelling`` (|z|^2 over 2X..4X). A resonance carries little weight: its scatter is large.
   **Thresholds** at the false-alarm rate per window by Monte Carlo with the estimation error
   of the scatter (each coordinate of z is N(0, 1) / sqrt(chi2_nu / nu), nu = ``floor_dof``),
   with the glr geometry of the whitened predictions at `threshold_speeds` speeds over the
   learned range; the largest of their quantiles is the threshold.
5. **Location** with the evidence of the last ``evidence_windows`` windows, each at its own
   speed and with its own load: the crack's load follows the speed (the breathing follows a 1X
   that grows 50x over a coast-down), so each window's residual chi-square is fitted alone
   and the sum over the windows, scaled by n_eff / n for the overlap of sliding windows
   (`change.effective_windows`), is the location's. Measured: one load fitted jointly to
   windows at different speeds put cracks at 16, 21 and 25 all at elements 10-17.

Windows outside the speeds every healthy pass covered are not judged (`in_range`).
"""

import datetime

import numpy as np

from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.baseline import real_form
from rotor_crack_monitor.core.monitor.baseline import TransientBaseline
from rotor_crack_monitor.core.monitor.change import BankProbeMap
from rotor_crack_monitor.core.monitor.settings import ChangeSettings
from rotor_crack_monitor.core.monitor.settings import TransientSettings

TWO_PI = 2.0 * np.pi


def is_transient(speeds_rad_s, settings: TransientSettings = None) -> bool:
    """Whether window speeds [rad/s] span more than `min_speed_span` of their mean."""
    s = np.abs(np.asarray(speeds_rad_s, float))
    settings = TransientSettings() if settings is None else settings
    return bool(s.size and (s.max() - s.min()) > settings.min_speed_span * s.mean())


class SpeedMaps:
    """
    The probe map and the matched predictions at a window's speed (module docstring, 1).

    :param matched: `MatchedLocaliser` of the bank (its element bases and settings).
    :param bank: ObserverBank or ScheduledObserverBank (`designs_at`).
    """

    def __init__(self, matched, bank, n_harmonics: int = 4, resolution_hz: float = 0.01):
        """Keep the pieces; maps are computed on demand."""
        self.matched = matched
        self.bank = bank
        self.n_harmonics = int(n_harmonics)
        self.resolution_rad_s = TWO_PI * float(resolution_hz)
        self._cache = {}

    def at(self, speed_rad_s: float):
        """Return (BankProbeMap, predictions {k: (n_el, 2P, n_u)}) at `speed_rad_s` [rad/s]."""
        key = int(round(float(speed_rad_s) / self.resolution_rad_s))
        if key not in self._cache:
            if len(self._cache) > 4096:   # a long run at ever new speeds: start over
                self._cache.clear()
            w = key * self.resolution_rad_s
            self._cache[key] = (BankProbeMap(self.bank.designs_at(w), w, self.n_harmonics),
                                self.matched.probe_predictions_at(w))
        return self._cache[key]

    def probe_coefficients(self, ind) -> np.ndarray:
        """Return y (H, 2P) complex [m] of one window, mapped at its speed."""
        return self.at(ind.speed_rad_s)[0].probe_coefficients(ind)


def _scatter(base: 'TransientBaseline'):
    """
    Learn ``floor``, ``floor_dof`` and ``speed_scatter_hz`` of `base` from its passes.

    Residuals r of every pass about the mean of the P passes at its own windows (variance
    (P - 1) / P of the scatter). Floor: median of r^2 over the windows / 0.4549 (the median of
    chi2_1), robust to the resonances; speed scatter per harmonic: least squares of
    r^2 - floor on the squared slope of the mean pass, clipped at 0.
    """
    p = base.n_passes
    lo, hi = base.speed_range_hz
    r, g = [], []
    for s, y in base.passes:
        for s_j, y_j in zip(s, y):
            if lo <= s_j <= hi:
                w = TWO_PI * s_j
                r.append(real_form(y_j - base.reference(w)))
                g.append(base.slope(w))
    r2 = np.array(r) ** 2 * p / (p - 1)                                  # (m, H, 4P)
    g2 = np.array(g) ** 2
    base.floor = np.median(r2, axis=0) / 0.4549
    if not np.all(base.floor > 0):
        raise BaselineError('healthy passes do not span every probe coefficient (zero '
                            'scatter): a probe is constant or missing, or the records are '
                            'identical')
    excess = r2 - base.floor
    base.speed_scatter_hz = np.sqrt(np.maximum(
        np.sum(excess * g2, axis=(0, 2)) / np.maximum(np.sum(g2 * g2, axis=(0, 2)), 1e-300),
        0.0))
    base.floor_dof = base.floor_degrees_of_freedom()   # the windows in range, as r2


def null_thresholds(baseline: TransientBaseline, maps: SpeedMaps, detector_harmonics,
                    glr_orders, draws: int, seed: int, n_speeds: int) -> dict:
    """
    Thresholds {glr, hotelling} [-] at the baseline's false-alarm rate (module docstring, 4).

    At each of `n_speeds` speeds over the learned range: z_i = N(0, 1) / sqrt(chi2_nu / nu)
    per coordinate (nu = ``floor_dof``, the degrees of freedom of the variance estimate), the
    glr on the whitened predictions there; the largest quantile over the speeds is kept.
    """
    rng = np.random.default_rng(seed)
    q = 1.0 - baseline.false_alarm_rate
    det = [int(k) - 1 for k in detector_harmonics]
    glr_idx = [int(k) - 1 for k in glr_orders]
    lo, hi = baseline.speed_range_hz
    out = {'glr': -np.inf, 'hotelling': -np.inf, 'glr_by_speed': [], 'speeds_hz': []}
    chunk = 2000
    for s_hz in np.linspace(lo, hi, n_speeds if hi > lo else 1):
        w = TWO_PI * s_hz
        var = baseline.change_variance(w)                                  # (H, 4P)
        nu = np.full(var.shape, baseline.floor_dof)
        a = _whitened_predictions(maps.at(w)[1], glr_orders, np.sqrt(var))   # (b, n_el, 4P, 2u)
        glr, hot = np.empty(draws), np.empty(draws)
        for i in range(0, draws, chunk):
            m = min(chunk, draws - i)
            z = rng.standard_normal((m,) + nu.shape)
            z /= np.sqrt(rng.chisquare(np.broadcast_to(nu, z.shape)) / nu)
            glr[i:i + m] = _glr_identity(z[:, glr_idx], a).max(axis=-1)
            hot[i:i + m] = np.sum(z[:, det] ** 2, axis=(1, 2))
        out['glr_by_speed'].append(float(np.quantile(glr, q)))
        out['speeds_hz'].append(float(s_hz))
        out['glr'] = max(out['glr'], out['glr_by_speed'][-1])
        out['hotelling'] = max(out['hotelling'], float(np.quantile(hot, q)))
    return out


def _whitened_predictions(predictions: dict, orders, sd: np.ndarray) -> np.ndarray:
    """Real forms of the predictions divided by the change's sd: (b, n_el, 4P, 2u)."""
    return np.stack([change._real_operator(predictions[k]) / sd[k - 1][None, :, None]
                     for k in orders])


def _glr_identity(z: np.ndarray, a: np.ndarray) -> np.ndarray:
    """GLR per element of whitened z (..., b, 4P) on whitened predictions a: (..., n_el)."""
    m = np.swapaxes(a, -1, -2) @ a                                         # (b, e, 2u, 2u)
    g = np.einsum('beij,...bi->...bej', a, z)                               # (..., b, e, 2u)
    f = np.linalg.solve(m, g[..., None])[..., 0]
    return np.sum(g * f, axis=(-3, -1))


def learn_transient(passes, *, maps: SpeedMaps, monitor, rig: dict, monitor_fp: dict,
                    sources=()) -> TransientBaseline:
    """
    Learn a `TransientBaseline` from healthy passes [(speeds (n,) [rad/s], y (n, H, 2P))].

    :param monitor: MonitorConfig (windows, detector harmonics and rate, transient and change
        settings); ``rig``, ``monitor_fp``: the configurations the file is tied to.
    :raises BaselineError: fewer passes than `transient.min_passes`, no common speed range,
        identical passes (the message says what to do).
    """
    settings = monitor.transient
    if len(passes) < settings.min_passes:
        raise BaselineError(
            f'{len(passes)} healthy transient(s); a transient baseline needs at least '
            f'{settings.min_passes} of the same profile (transient.min_passes): one pass '
            'cannot tell its own scatter from the signature')
    passes = [(np.abs(np.asarray(s, float)) / TWO_PI, np.asarray(y, complex))
              for s, y in passes]
    ind = monitor.indicators
    window_s, hop_s = _window_lengths(ind, passes)
    lo = max(float(s.min()) for s, _ in passes)
    hi = min(float(s.max()) for s, _ in passes)
    if not hi > lo:
        raise BaselineError('the healthy passes share no speed range: record transients of '
                            'the same profile')
    base = TransientBaseline(
        passes=passes, floor=None, floor_dof=0.0, speed_scatter_hz=None,
        false_alarm_rate=float(monitor.detector.false_alarm_rate), thresholds={},
        window_s=window_s, hop_s=hop_s, rig=rig, monitor=monitor_fp,
        sources=tuple(str(s) for s in sources),
        created_utc=datetime.datetime.now(datetime.timezone.utc).isoformat(
            timespec='seconds'))
    _scatter(base)
    base.thresholds = null_thresholds(base, maps, monitor.detector.harmonics,
                                      maps.matched.orders, monitor.change.monte_carlo_draws,
                                      monitor.change.seed, settings.threshold_speeds)
    return base


def _window_lengths(ind_settings, passes) -> tuple:
    """Window length and hop [s]: as configured, or (order domain) at the passes' mean speed."""
    if not ind_settings.order_domain:
        return float(ind_settings.window_s), float(ind_settings.hop_s)
    mean_hz = float(np.mean(np.concatenate([s for s, _ in passes])))
    return (ind_settings.window_revolutions / mean_hz,
            ind_settings.hop_revolutions / mean_hz)


class TransientMonitor:
    """
    Change statistics, thresholds and location of transient windows (module docstring).

    :param baseline: `TransientBaseline`; ``maps``: `SpeedMaps` of the bank.
    """

    def __init__(self, baseline: TransientBaseline, maps: SpeedMaps,
                 detector_harmonics=(2, 3, 4), settings: ChangeSettings = None):
        """Keep the pieces; nothing depends on a speed until a window comes."""
        self.baseline = baseline
        self.maps = maps
        self.matched = maps.matched
        self.n_probes = change.check_bank_probes(baseline.n_probes, self.matched)
        self.settings = ChangeSettings() if settings is None else settings
        self.detector_orders = tuple(int(k) for k in detector_harmonics)
        self.glr_orders = tuple(int(k) for k in self.matched.orders)
        self.elements = self.matched.elements
        self.threshold = float(baseline.thresholds[self.settings.alarm_statistic])
        self._history = []
        self._last = None   # (window, its `_window`): the window detect and locate share

    def in_range(self, ind) -> bool:
        """Whether the window's speed lies in the speeds the healthy passes covered."""
        return self.baseline.in_range(ind.speed_rad_s)

    def _window(self, ind):
        """(d (H, 2P), sd (H, 4P), predictions) of one window at its speed."""
        if self._last is not None and self._last[0] is ind:   # detect, then locate: once
            return self._last[1]
        pmap, pred = self.maps.at(ind.speed_rad_s)
        d = pmap.probe_coefficients(ind) - self.baseline.reference(ind.speed_rad_s)
        out = d, np.sqrt(self.baseline.change_variance(ind.speed_rad_s)), pred
        self._last = (ind, out)
        return out

    def statistics(self, ind) -> dict:
        """Return {'glr', 'hotelling'} [-] and 'glr_elements' (n_el,) of one window."""
        d, sd, pred = self._window(ind)
        z = real_form(d) / sd                                            # (H, 4P)
        glr = _glr_identity(z[[k - 1 for k in self.glr_orders]],
                            _whitened_predictions(pred, self.glr_orders, sd))
        return {'glr': float(glr.max()), 'glr_elements': glr,
                'hotelling': float(sum(z[k - 1] @ z[k - 1] for k in self.detector_orders))}

    def detect(self, ind):
        """Return (detected, statistics dict) of one window."""
        stats = self.statistics(ind)
        return bool(stats[self.settings.alarm_statistic] > self.threshold), stats

    def locate(self, ind, detected: bool):
        """Locate from the last `evidence_windows` windows, each at its speed (docstring, 5)."""
        self._history.append(self._window_chi2(ind))
        self._history = self._history[-self.settings.evidence_windows:]
        n = len(self._history)
        n_eff = change.effective_windows(n, self.baseline.window_s, self.baseline.hop_s)
        chi2 = np.sum(self._history, axis=0) * (n_eff / n)
        return self.matched.location_from_chi2(chi2, detected)

    def _window_chi2(self, ind) -> np.ndarray:
        """Residual chi-square (n_el,) of each element's own load fitted to one window."""
        d, sd, pred = self._window(ind)
        gamma = self.matched.settings.model_error
        chi2 = 0.0
        for k in self.glr_orders:
            dk = real_form(d[k - 1])
            w = 1.0 / np.sqrt(sd[k - 1] ** 2 + gamma ** 2 * float(dk @ dk) / self.n_probes)
            z = dk * w
            a = change._real_operator(pred[k]) * w[None, :, None]           # (n_el, 4P, 2u)
            g = np.einsum('eij,i->ej', a, z)
            coef = np.linalg.solve(np.einsum('eij,eik->ejk', a, a), g[..., None])[..., 0]
            chi2 = chi2 + float(z @ z) - np.einsum('ej,ej->e', g, coef)
        return chi2

    def reset_evidence(self):
        """Forget the windows of the location (a restart, a gap, a window out of range)."""
        self._history = []

    @property
    def evidence(self) -> list:
        """The residual chi-squares (n_el,) [-] of the windows the location sums."""
        return list(self._history)

    def restore_evidence(self, chi2s) -> None:
        """Take the chi-squares (n_el,) [-] of `evidence` back (a resumed state)."""
        self._history = [np.asarray(c, float) for c in chi2s][
            -self.settings.evidence_windows:]
