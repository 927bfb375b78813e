# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Crack indicators from the auxiliary-state estimates (paper eqs 31-32, Figs 14-17).

Per candidate and per window of na samples (taken after the observer transient):

- mean, std of x_hat_a and v_hat_a (eqs 31-32; std with 1 / na, as the paper writes it);
- the paper's "absolute mean values". Decision: the paper's eq 31 is the plain mean, and its
  Figs 14-15 plot a non-negative quantity per candidate, so the reported "absolute mean" is
  |mean| (`abs_mean_*`). The mean of |x| (`mean_abs_*`) is computed as well; it mixes the
  oscillation into the level (for a pure sine it is 2 / pi times the amplitude) and is only
  reported.
- harmonic amplitudes 1X..HX of x_hat_a: a weighted least-squares fit of
  c0 + sum_k Re(C_k e^{i k phi}) against the measured shaft angle phi, with a Hann weight.
  Fitting the harmonics of the measured angle makes the amplitudes exact for any window
  length and for a drifting speed (no bin leakage); the Hann weight keeps non-harmonic
  content (the auxiliary mode, AMB tones) from leaking into the fit.

Detection statistic (`HarmonicDetector`). For each candidate

    T_q = sum over k in harmonics (default 2X, 3X, 4X) of |C_k - C_k,ref|^2 / s_k^2

with s_k^2 the variance of Re C_k (= of Im C_k) caused by white probe noise of standard
deviation sigma_n [m] on each of the 2P probes (six on the paper rig), computed
analytically from the discrete observer: S(theta) = sigma_n^2 sum_p |H_p(e^{i theta})|^2
(H_p the transfer from probe p to x_hat_a) and Var(Re C_k) = 2 (sum w^2) / (sum w)^2
S(k Omega dt) (`_coef_variance`).
Under the healthy hypothesis (a linear rotor forced at 0X and 1X only, plus noise) the C_k of
k >= 2 are zero-mean Gaussian, so T_q ~ chi-square with 2 len(harmonics) degrees of freedom.
The threshold is the chi-square quantile for a bank-wide false-alarm rate alpha per window,
split over the c candidates (Bonferroni): thr = chi2.isf(alpha / c, 2 h). C_k,ref is zero or
the values measured on a healthy calibration record (`HarmonicDetector.calibrate`), which
absorbs any harmonic content of the healthy machine. `empirical_threshold` gives the
alternative: a quantile of T over healthy windows.

Windows (`IndicatorAccumulator`): fixed length window_s, a new window every hop_s (tumbling
when hop_s = window_s, sliding when hop_s < window_s), the first settle_s after the first
sample skipped (observer start-up transient), windows starting on multiples of hop_s of the
rig clock (so that observers started at different times share window ends).

Order domain (`window_revolutions` > 0, issue 12): a window is the samples whose measured
shaft angle lies in [A, A + 2 pi window_revolutions), A a multiple of 2 pi hop_revolutions
(the angle grid plays the rig clock's part), so a window holds the same number of shaft
revolutions at any speed and a speed change never discards one. The harmonics are fitted on
the measured angle (as in the time domain) with the Hann weight taken over the window's angle
span, and the window reports its mean measured speed and its revolutions. The detector's
noise variance follows the window's length and, with a speed grid, its speed
(`HarmonicDetector(..., speed_grid=...)`).
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model.config import check_fields
from rotor_crack_monitor.core.model.config import non_negative
from rotor_crack_monitor.core.model.config import positive


@dataclass(frozen=True)
class IndicatorSettings:
    """Windowing of the indicators."""

    window_s: float = field(default=2.0, metadata=positive('window length [s]'))
    hop_s: float = field(default=1.0, metadata=positive(
        'time between window starts [s]; = window_s tumbling, < window_s sliding'))
    settle_s: float = field(default=1.0, metadata=non_negative(
        'observer transient skipped after the first sample [s]'))
    n_harmonics: int = field(default=4, metadata={'min': 1, 'max': 20,
                                                  'doc': 'harmonics 1X..nX fitted [-]'})
    window_revolutions: float = field(default=0.0, metadata={
        'min': 0.0, 'doc': 'window length in shaft revolutions [rev]; 0: window_s (seconds)'})
    hop_revolutions: float = field(default=27.0, metadata=positive(
        'revolutions between window starts [rev] (with window_revolutions > 0)'))

    def __post_init__(self):
        """Check the fields' ranges."""
        check_fields(self)

    @property
    def order_domain(self) -> bool:
        """Whether windows are measured in shaft revolutions."""
        return self.window_revolutions > 0.0

    def hop_time_s(self, speed_rad_s: float) -> float:
        """
        Time between window ends at shaft speed `speed_rad_s` [rad/s] [s].

        hop_s in the time domain; hop_revolutions / speed in the order domain (27 revolutions
        are 1 s at 27 Hz but 1.8 s at 15 Hz). inf at zero speed (no order window ends).
        """
        if not self.order_domain:
            return self.hop_s
        speed = abs(float(speed_rad_s))
        return 2.0 * np.pi * self.hop_revolutions / speed if speed > 0.0 else float('inf')


@dataclass(frozen=True)
class DetectorSettings:
    """The harmonic chi-square detector."""

    probe_noise_m: float = field(default=1e-7, metadata=positive(
        'standard deviation of the white noise of each probe [m]'))
    false_alarm_rate: float = field(default=1e-3, metadata={
        'min': 1e-12, 'max': 0.5, 'doc': 'bank-wide false-alarm probability per window [-]'})
    harmonics: tuple[int, ...] = field(default=(2, 3, 4), metadata={
        'doc': 'harmonic orders k of x_hat_a in the statistic'})

    def __post_init__(self):
        """Check the fields' ranges."""
        check_fields(self)


def hann(n: int) -> np.ndarray:
    """Periodic Hann weights (n,) [-]."""
    return 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)


def harmonic_fit(x: np.ndarray, angle_rad: np.ndarray, n_harmonics: int = 4,
                 weights: np.ndarray = None):
    """
    Weighted least-squares fit x ~ c0 + sum_k Re(C_k e^{i k phi}), k = 1..n_harmonics.

    :param x: (n,) or (n, c) signal(s).
    :param angle_rad: (n,) shaft angle phi [rad].
    :param weights: (n,) weights; Hann by default.
    :returns: (offset (c,), coefficients (c, n_harmonics) complex); |C_k| is the amplitude.
    """
    x = np.asarray(x, dtype=float)
    squeeze = x.ndim == 1
    x2 = x[:, None] if squeeze else x
    phi = np.asarray(angle_rad, dtype=float)
    w = hann(phi.size) if weights is None else np.asarray(weights, dtype=float)
    k = np.arange(1, n_harmonics + 1)
    basis = np.hstack([np.ones((phi.size, 1)), np.cos(np.outer(phi, k)),
                       np.sin(np.outer(phi, k))])
    sw = np.sqrt(w)[:, None]
    sol, *_ = np.linalg.lstsq(basis * sw, x2 * sw, rcond=None)
    offset = sol[0]
    coef = (sol[1:1 + n_harmonics] - 1j * sol[1 + n_harmonics:]).T   # (c, H)
    return (offset[0], coef[0]) if squeeze else (offset, coef)


def amplitude_spectrum(x: np.ndarray, dt_s: float):
    """
    Hann-windowed amplitude spectrum of x (n,) or (n, c): (freqs (m,) [Hz], amp (m, ...)).

    Amplitude-corrected: a sine of amplitude A on a bin shows A.
    """
    x = np.asarray(x, dtype=float)
    w = hann(x.shape[0])
    shape = (-1,) + (1,) * (x.ndim - 1)
    spec = np.fft.rfft((x - x.mean(axis=0)) * w.reshape(shape), axis=0)
    return np.fft.rfftfreq(x.shape[0], dt_s), 2.0 * np.abs(spec) / w.sum()


@dataclass
class Indicators:
    """
    Indicators of one window for c candidates (all arrays (c,) unless stated).

    Attributes
    ----------
    t_start_s, t_end_s : window limits [s]
    mean_x, abs_mean_x, mean_abs_x, std_x : of x_hat_a [m]
    mean_v, abs_mean_v, mean_abs_v, std_v : of v_hat_a [m/s]
    offset_x : c0 of the harmonic fit [m]
    harmonics_x : (c, H) complex C_k of x_hat_a [m], k = 1..H
    speed_rad_s : mean measured shaft speed [rad/s]
    n_samples : na [-]
    revolutions : shaft revolutions spanned, (last - first angle) / 2 pi + one sample's
        share [rev]
    not_ok : ((channel, (fault kind, ...)), ...) of the rig channels NOT OK over the
        window's samples (`core.monitor.health`); empty: every channel OK. A window with one
        is not judged (`core.monitor.judge`)

    """

    t_start_s: float
    t_end_s: float
    mean_x: np.ndarray
    abs_mean_x: np.ndarray
    mean_abs_x: np.ndarray
    std_x: np.ndarray
    mean_v: np.ndarray
    abs_mean_v: np.ndarray
    mean_abs_v: np.ndarray
    std_v: np.ndarray
    offset_x: np.ndarray
    harmonics_x: np.ndarray
    speed_rad_s: float
    n_samples: int
    revolutions: float = float('nan')
    not_ok: tuple = ()

    @property
    def harmonic_amplitudes_x(self) -> np.ndarray:
        """|C_k| (c, H) [m]."""
        return np.abs(self.harmonics_x)

    def as_dict(self) -> dict:
        """Plain lists (JSON): per-candidate values and the harmonic amplitudes."""
        out = {k: np.asarray(getattr(self, k)).tolist() for k in (
            'mean_x', 'abs_mean_x', 'mean_abs_x', 'std_x', 'mean_v', 'abs_mean_v',
            'mean_abs_v', 'std_v')}
        out['harmonic_amplitudes_x'] = self.harmonic_amplitudes_x.tolist()
        out.update(t_start_s=self.t_start_s, t_end_s=self.t_end_s,
                   speed_rad_s=self.speed_rad_s, n_samples=self.n_samples)
        return out


def window_indicators(t_s, x, v, angle_rad, speed_rad_s, n_harmonics: int = 4,
                      weights=None) -> Indicators:
    """
    Compute the indicators of one window.

    :param t_s: (n,) times [s]; x, v: (n, c) x_hat_a [m], v_hat_a [m/s];
        angle_rad, speed_rad_s: (n,) measured shaft angle [rad] and speed [rad/s].
    :param weights: (n,) weights of the harmonic fit; Hann over the samples by default.
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    if x.ndim == 1:
        x, v = x[:, None], v[:, None]
    mx, mv = x.mean(axis=0), v.mean(axis=0)
    offset, coef = harmonic_fit(x, angle_rad, n_harmonics, weights)
    phi = np.asarray(angle_rad, dtype=float)
    revs = float('nan')
    if phi.size >= 2:
        span = phi[-1] - phi[0]
        revs = float(span * phi.size / (phi.size - 1) / (2.0 * np.pi))
    return Indicators(
        t_start_s=float(t_s[0]), t_end_s=float(t_s[-1]),
        mean_x=mx, abs_mean_x=np.abs(mx), mean_abs_x=np.abs(x).mean(axis=0),
        std_x=x.std(axis=0), mean_v=mv, abs_mean_v=np.abs(mv),
        mean_abs_v=np.abs(v).mean(axis=0), std_v=v.std(axis=0),
        offset_x=offset, harmonics_x=coef, speed_rad_s=float(np.mean(speed_rad_s)),
        n_samples=int(x.shape[0]), revolutions=revs)


def probe_to_aux_gain2(design, theta: np.ndarray) -> np.ndarray:
    """
    Sum over probes of |H_p(e^{i theta})|^2, H_p the discrete transfer probe p -> x_hat_a.

    From z[k+1] = Phi z[k] + Gamma0 w[k] + Gamma1 w[k+1]: H(z) = (zI - Phi)^-1 (Gamma0 + z
    Gamma1), the 2P probe columns of w = [u (m_u), y (2P)] after the m_u = `n_known_inputs`
    known inputs (columns 5..10 on the paper rig). theta (m,) [rad/sample]; returns (m,) [-].
    """
    n = design.phi.shape[0]
    ia = design.model.aux_index
    m_u = design.model.n_known_inputs
    out = np.empty(len(theta))
    for i, th in enumerate(np.atleast_1d(theta)):
        zc = np.exp(1j * th)
        g = design.gamma0[:, m_u:] + zc * design.gamma1[:, m_u:]
        h = np.linalg.solve(zc * np.eye(n) - design.phi, g)[ia]
        out[i] = float(np.sum(np.abs(h) ** 2))
    return out


def _coef_variance(design, n_samples, speed_rad_s, orders, noise_m):
    """
    Variance of Re C_k (= Im C_k) [m^2] of the Hann-weighted fit under white probe noise.

    Re C_k = (2 / W) sum w_i x_i cos(k phi_i) with W = sum w_i; for a stationary x of
    two-sided spectrum S(theta) = sigma_n^2 sum_p |H_p|^2: Var = 2 (sum w_i^2) / W^2 S.
    """
    w = hann(n_samples)
    theta = np.asarray(orders, float) * speed_rad_s * design.sample_period_s
    s = noise_m ** 2 * probe_to_aux_gain2(design, theta)
    return 2.0 * np.sum(w ** 2) / np.sum(w) ** 2 * s


class HarmonicDetector:
    """
    Chi-square detector on the 2X..4X harmonics of x_hat_a (module docstring).

    `statistic(ind) -> (c,)`, `threshold` [-], `detect(ind) -> (detected, statistic)`.
    """

    def __init__(self, designs, settings: DetectorSettings = None, window_samples: int = 1000,
                 speed_rad_s: float = None, speed_grid=None):
        """
        Precompute the noise variances of each candidate.

        :param designs: one ObserverDesign per candidate.
        :param window_samples: na of the windows the statistic is applied to; a window of
            another length scales the variance by window_samples / na (exact for the
            periodic Hann weight: 2 sum w^2 / (sum w)^2 = 3 / na).
        :param speed_grid: optional (speeds (G,) [rad/s], designs [G][c]) of a scheduled bank
            (`ScheduledObserverBank.grid_rad_s`, `.grid_designs`): the variance is computed at
            each grid speed with that speed's design and interpolated linearly at the
            window's mean speed (clamped to the grid).
        """
        self.settings = DetectorSettings() if settings is None else settings
        self.designs = list(designs)
        self.window_samples = int(window_samples)
        if speed_rad_s is None:
            speed_rad_s = self.designs[0].model.speed_rad_s
        self.speed_rad_s = float(speed_rad_s)
        self.orders = np.array(self.settings.harmonics, dtype=int)
        self.variance = np.stack([
            _coef_variance(d, self.window_samples, self.speed_rad_s, self.orders,
                           self.settings.probe_noise_m) for d in self.designs])   # (c, h)
        self.grid_rad_s = None
        if speed_grid is not None:
            speeds, grid_designs = speed_grid
            self.grid_rad_s = np.asarray(speeds, dtype=float)
            self.variance_grid = np.stack([np.stack([
                _coef_variance(d, self.window_samples, float(w), self.orders,
                               self.settings.probe_noise_m) for d in row])
                for w, row in zip(self.grid_rad_s, grid_designs)])   # (G, c, h)
        self.reference = np.zeros((len(self.designs), self.orders.size), dtype=complex)
        dof = 2 * self.orders.size
        from scipy import special   # here: thresholds only (0.03 s of import the start-up skips)
        # chi-square survival inverse (scipy.stats.chi2.isf: the same function, without
        # importing scipy.stats, 0.4-0.8 s of CPU)
        self.threshold = float(special.chdtri(
            dof, self.settings.false_alarm_rate / len(self.designs)))

    def coefficients(self, ind: Indicators) -> np.ndarray:
        """Return the C_k (c, h) of the statistic's harmonic orders."""
        h = ind.harmonics_x.shape[1]
        if self.orders.max() > h:
            raise ValueError(f'detector needs harmonic {self.orders.max()}X, the indicators '
                             f'hold {h}')
        return ind.harmonics_x[:, self.orders - 1]

    def calibrate(self, healthy: Indicators):
        """Take the healthy window's C_k as the reference (absorbs healthy harmonics)."""
        self.reference = self.coefficients(healthy).copy()

    def window_variance(self, ind: Indicators) -> np.ndarray:
        """Noise variance (c, h) [m^2] of Re C_k for this window's length and speed."""
        var = self.variance
        if self.grid_rad_s is not None:
            g = self.grid_rad_s
            s = float(np.clip(ind.speed_rad_s, g[0], g[-1]))
            if g.size == 1:
                var = self.variance_grid[0]
            else:
                i = int(np.clip(np.searchsorted(g, s, side='right') - 1, 0, g.size - 2))
                a = (s - g[i]) / (g[i + 1] - g[i])
                var = (1.0 - a) * self.variance_grid[i] + a * self.variance_grid[i + 1]
        if ind.n_samples != self.window_samples:
            var = var * (self.window_samples / ind.n_samples)
        return var

    def statistic(self, ind: Indicators) -> np.ndarray:
        """T_q (c,) [-]; chi-square(2 h) distributed on a healthy rotor."""
        d = self.coefficients(ind) - self.reference
        return np.sum(np.abs(d) ** 2 / self.window_variance(ind), axis=1)

    def detect(self, ind: Indicators):
        """Return (detected bool, T (c,))."""
        t = self.statistic(ind)
        return bool(np.max(t) > self.threshold), t


def empirical_threshold(healthy_statistics, false_alarm_rate: float) -> float:
    """
    Threshold from healthy data: the (1 - alpha) quantile of max_q T_q over healthy windows.

    :param healthy_statistics: (n_windows, c) statistics of healthy windows.
    """
    t = np.max(np.atleast_2d(healthy_statistics), axis=1)
    return float(np.quantile(t, 1.0 - false_alarm_rate))


@dataclass
class WindowResult:
    """One finished window: its indicators and the detector's verdict (None if no detector)."""

    indicators: Indicators
    statistic: np.ndarray = None
    threshold: float = None
    detected: bool = None


class IndicatorAccumulator:
    """
    Streaming windows over bank outputs (`BankOutput` blocks); emits `WindowResult`s.

    Samples of the first settle_s after the first sample are dropped, and those up to the next
    multiple of hop_s on the rig clock; then a window of round(window_s / dt) samples is
    emitted every round(hop_s / dt) samples. With `window_revolutions` > 0 (order domain)
    the samples after settle_s are cut by the measured shaft angle instead: window j holds
    the samples with angle in [A_j, A_j + 2 pi window_revolutions), A_j = (k0 + j) 2 pi
    hop_revolutions from the first multiple at or after the first kept sample's angle.
    """

    def __init__(self, settings: IndicatorSettings = None, sample_period_s: float = 1e-3,
                 detector: HarmonicDetector = None):
        """Start an accumulator for samples every sample_period_s [s]."""
        self.settings = IndicatorSettings() if settings is None else settings
        self.dt = float(sample_period_s)
        self.window = int(round(self.settings.window_s / self.dt))
        self.hop = int(round(self.settings.hop_s / self.dt))
        if self.window < 2 or self.hop < 1:
            raise ValueError('window_s and hop_s must span at least 2 and 1 samples')
        self.detector = detector
        self._order = self.settings.order_domain
        self._win_rad = 2.0 * np.pi * self.settings.window_revolutions
        self._hop_rad = 2.0 * np.pi * self.settings.hop_revolutions
        self.reset()

    def first_window_span_s(self, t_first_s: float) -> tuple:
        """
        Return where the first window lies for samples starting at ``t_first_s`` [s].

        :return: ``(start, last)``: rig time of the first window's first sample (the first
            multiple of hop_s at or after ``t_first_s + settle_s``) and of its last sample,
            start + (window - 1) dt [s]; a record must reach ``last`` for one window. In the
            order domain ``start`` is where the kept samples begin (the first window starts
            at the first multiple of hop_revolutions of the angle from there) and ``last``
            does not apply: the window's end follows the measured angle.
        """
        hop_s = self.hop * self.dt
        k = np.ceil((float(t_first_s) + self.settings.settle_s) / hop_s - 0.5 * self.dt / hop_s)
        start = float(k * hop_s)
        return start, start + (self.window - 1) * self.dt

    def reset(self):
        """Forget buffered samples and the start time."""
        self._t0 = None
        self._buf = None
        self._k = None
        self._pending = []    # blocks not yet joined to _buf (joined once a window is due)
        self._n_pending = 0   # their samples [-]

    def update(self, out) -> list:
        """Add a `BankOutput` block; return the windows completed by it (oldest first)."""
        t = np.asarray(out.t_s, float)
        if t.size == 0:
            return []
        if self._t0 is None:
            # Windows start on a grid of the rig clock (multiples of hop_s), so that an
            # observer started (or restarted) mid-run emits windows with the same end times
            # as the rest of the bank; from t = 0 this is the first sample after settle_s.
            self._t0 = self.first_window_span_s(t[0])[0] - self.settings.settle_s
        keep = t >= self._t0 + self.settings.settle_s - 0.5 * self.dt
        parts = (t[keep], out.aux_displacement[keep], out.aux_velocity[keep],
                 out.shaft_angle_rad[keep], out.shaft_speed_rad_s[keep])   # copies
        if parts[0].size:
            self._pending.append(parts)
            self._n_pending += parts[0].size
        if not self._window_due():
            return []
        # joined only when a window is due: joining every block would copy the whole buffer
        # (window x candidates) per block
        old = [] if self._buf is None else [self._buf]
        self._buf = [np.concatenate([b[i] for b in old] + [p[i] for p in self._pending])
                     for i in range(5)]
        self._pending, self._n_pending = [], 0
        if self._order:
            return self._angle_windows()
        results = []
        while self._buf[0].size >= self.window:
            sl = [b[:self.window] for b in self._buf]
            ind = window_indicators(sl[0], sl[1], sl[2], sl[3], sl[4],
                                    self.settings.n_harmonics)
            res = WindowResult(ind)
            if self.detector is not None:
                res.detected, res.statistic = self.detector.detect(ind)
                res.threshold = self.detector.threshold
            results.append(res)
            self._buf = [b[self.hop:] for b in self._buf]
        return results

    def _window_due(self) -> bool:
        """Whether the buffered and pending samples complete at least one window."""
        if not self._n_pending:
            return False
        n_buf = 0 if self._buf is None else self._buf[0].size
        if not self._order:
            return n_buf + self._n_pending >= self.window
        first = self._buf[3][0] if n_buf else self._pending[0][3][0]
        k = int(np.ceil(first / self._hop_rad)) if self._k is None else self._k
        return self._pending[-1][3][-1] >= k * self._hop_rad + self._win_rad

    def _result(self, sl, weights=None):
        ind = window_indicators(sl[0], sl[1], sl[2], sl[3], sl[4], self.settings.n_harmonics,
                                weights)
        res = WindowResult(ind)
        if self.detector is not None:
            res.detected, res.statistic = self.detector.detect(ind)
            res.threshold = self.detector.threshold
        return res

    def _angle_windows(self) -> list:
        """Emit the complete order-domain windows in the buffer (class docstring)."""
        phi = self._buf[3]
        if phi.size == 0:
            return []
        if self._k is None:
            self._k = int(np.ceil(phi[0] / self._hop_rad))
        results = []
        while True:
            phi = self._buf[3]
            start = self._k * self._hop_rad
            end = start + self._win_rad
            if phi.size == 0 or phi[-1] < end:
                break
            a = int(np.searchsorted(phi, start, side='left'))
            b = int(np.searchsorted(phi, end, side='left'))
            if b - a >= 2:
                sl = [p[a:b] for p in self._buf]
                w = 0.5 - 0.5 * np.cos(2.0 * np.pi * (sl[3] - start) / self._win_rad)
                results.append(self._result(sl, w))
            self._k += 1
            keep = int(np.searchsorted(phi, self._k * self._hop_rad, side='left'))
            self._buf = [p[keep:] for p in self._buf]
        return results
