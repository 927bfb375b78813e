# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Crack detection and localisation as a change against the machine's own learned baseline.

A real machine's probes carry runout (1X..4X locked to the shaft angle), shaft asymmetry and
misalignment give a constant 2X, and the noise level is unknown (`docs/baseline.md`). A crack
is a *change* on top of that. The observers and their indicators stay the core; what changes
is what they are compared with:

1. **Probe coefficients behind the bank** (`BankProbeMap`). Observer q is a linear filter of
   the 2P probes (P probe pairs; six on the paper rig), so its k-th harmonic is
   C_k,q = G_k,q . y_k (+ its response to the known inputs, which carry no 2X..4X), G_k
   (c, 2P) the discrete transfer probe -> x_hat_a at theta = k Omega dt
   (`localise_matched.observer_probe_transfer`). With c >= 2P candidates W_k = pinv(G_k) maps
   the bank's coefficients back to the probe coefficients y_k = W_k C_k (2P,) complex [m],
   the space in which noise, runout and the crack's load are described. For k = 1 the known
   unbalance input adds a constant, which the baseline absorbs. G_k is evaluated at each
   window's own measured mean speed (`SpeedProbeMaps`), in learning and in monitoring:
   runout passes the observers' lightly damped auxiliary oscillator with a transfer that
   moves fast with the speed, and a map of the design speed alone turned a 1.5 um runout
   into a change of 1.4 % of it at +0.1 % speed (27.027 Hz for 27 Hz), 15 % at 27.3 Hz
   (measured, `test_change.py`). The crack predictions of the matched localiser
   (``glr``, location) stay at the design speed: a crack's load changes little within the
   speed gate, and a prediction error costs sensitivity, not false alarms.
2. **Learned baseline** (`learn_baseline`): from healthy windows, per harmonic k = 1..H, the
   mean y_ref,k and the 4P x 4P covariance S_k (12 x 12 on the paper rig) of [Re y_k; Im y_k]
   window to window (noise, 1/f, drift and jitter as measured; no assumption of circular or
   white noise). Harmonics
   are taken as uncorrelated with each other (block-diagonal covariance: white and 1/f noise
   at k Omega are independent between orders; this keeps the estimated dimension at 4P).
3. **Change statistics** (`ChangeMonitor.statistics`), of d_k = y_k - y_ref,k:
   - ``hotelling`` = sum over the detector's harmonics (2X..4X) of d_k' S_k^-1 d_k
     (chi-square with 4P per harmonic if S were exact);
   - ``glr``: the matched likelihood ratio of a crack load (`localise_matched`), with the
     learned covariance: max over elements e of sum over the localiser's harmonics (2X, 3X)
     of the projection of the whitened d_k on the whitened predicted response of element e;
   - ``t1x`` = d_1' S_1^-1 d_1, the 1X vector change: reported, never alarmed on by default
     (thermal unbalance drift moves the 1X on every real machine).
   The alarm statistic is ``change.alarm_statistic`` (default ``glr``: measured to detect
   more than the bank chi-square at the same false-alarm rate, `docs/localisation.md`).
4. **Thresholds** at the configured false-alarm rate alpha per window. With hundreds of
   calibration windows an empirical 1e-3 quantile cannot be estimated, so the threshold is
   the exact (1 - alpha) quantile of each statistic under the Gaussian null *including the
   error of the estimated mean and covariance* (the statistics are invariant to the true
   covariance, so the null distribution depends only on the number of independent
   calibration windows n and on the geometry): Monte Carlo with S ~ Wishart(n - 1, I)/(n - 1),
   y_ref ~ N(0, I/n), a new window ~ N(0, I) (`monte_carlo_draws` draws, seeded). The
   statistics of the calibration windows themselves are stored as the healthy distribution
   (quantiles) next to the thresholds, so a user sees whether the Gaussian model fits.
   Decision: n is the number of *non-overlapping* windows of the calibration record
   (record / window_s); sliding windows are correlated, so counting them all would
   understate the estimation error.
5. **Localisation** (`ChangeMonitor.locate`): the matched localiser's generalised
   least-squares fit of each element's crack load to d_k, weighted with S_k plus the
   model-error term gamma^2 |d_k|^2 / 6 per real coordinate (as `localise_matched`, where
   S_k = s^2 I); scores, confidence and ambiguity as there. d_k is the mean change of the
   last ``evidence_windows`` windows (default 10), with S_k divided by their effective number
   (`effective_windows`: 5.3 for 10 half-overlapping windows, not 10). Decision, measured on
   the typical-nuisance growth run at element 30 (`bench realistic`): one window alone put
   12 windows at element 13 after depth 0.3 (located from 0.37, 9 confident wrong); 5 windows
   located from 0.25, 10 and 20 from 0.23, none confident wrong. A crack grows over days, so
   10 s of lag costs nothing; a restart or gap forgets the windows (`reset_evidence`).
   Detection stays per window, so the alarm-rate derivation is unchanged.
6. **Nuisance parameters** (``change.nuisances``; default none). ``probe_gain``: a probe
   system's sensitivity drifts with temperature (API 670 allows +-5 %), and it scales
   everything the probe reads, the reference's runout included: with um of runout in the
   reference, all gains +0.5 % "located" a crack at element 13, +3 % gave a statistic of
   1089 against 38 (measured before this item). Model: y_k = diag(1 + g) y_ref,k + crack
   + noise, g (2P,) [-] unknown, the same at every harmonic. With the columns
   N (`gain_columns`: probe j's reference coefficient at each harmonic a statistic uses,
   stacked over them in the whitened coordinates) every statistic is that of the change's
   component orthogonal to N (GLR with nuisance parameters, the matched subspace detector
   with an interference subspace, Scharf & Friedlander, IEEE Trans. SP 42(8) 1994):
   ``hotelling`` = |P z|^2 and ``glr`` = max_e z' P A_e (A_e' P A_e)^-1 A_e' P z, P the
   projector orthogonal to N, A_e element e's block-diagonal prediction over 2X and 3X
   (`_glr_from`). The harmonics are coupled by the one g, so the glr is no longer a sum
   over them. ``t1x`` is unchanged. Decision: the 1X does not estimate g (nor is it
   projected): the 1X moves with unbalance drift and thermal bow, a free 1X change would
   then pose as a gain, and its runout-to-noise ratio carries no more gain information
   than 2X..4X, whose content is runout and the constant 2X. A crack load that lies in
   the span of N is not seen: the price is 2P of the 4P x 3 dimensions of ``hotelling``
   and whatever of the crack's 2X/3X pattern looks like a gain (docs/baseline.md,
   measured). The statistics are invariant to g, so their null with the nuisance is the
   projected statistics' null at g = 0: the thresholds are the same Monte Carlo with the
   projection (N whitened with the learned covariance like the predictions; the error of
   the estimated reference in N, noise / sqrt(n) against um of runout, is neglected).
   ``coupling``: a misaligned coupling loads the shaft with a 1X and a 2X force that
   change with the transmitted torque (the `plant` preset's load moved them 0.5-1.5x and
   raised 6 ERROR alarms, 159 located windows at elements 1-4 in 15 healthy minutes). Model:
   the 2X change holds H(2 Omega) F, H the rotor's receptance from [Fx, Fy] at
   ``coupling_node`` to the probes (`coupling_response`, at the crack predictions' speed),
   F (2,) complex [N] unknown: four real columns at 2X, zero at 3X and 4X, in the same
   projection. Decision: the force only (no coupling moment), at 2X only: the rig's
   misalignment model, and vibration practice's signature of misalignment; a moment or
   3X/4X would cost the cracks near the coupling more of their signal.
   `ChangeMonitor.statistics` always reports the gains and the coupling force, estimated
   jointly over the detector's harmonics (`ChangeEstimate`; ``probe_gain``,
   ``probe_gain_se``, ``coupling_force_n``, ``coupling_wald``), whether or not they are
   nuisances; `nuisance_changes` words the ones beyond 4 standard errors (a Wald tail of
   6.3e-5 for the force). Constant-speed baselines only (a transient baseline ignores
   them).
7. **Envelope** (``change.reference_speed_order`` m, default 0). A machine whose speed
   moves with its load (0.5-3 % for an induction motor) changes its healthy 2X with the
   speed: the rotor's dynamic response to asymmetry and misalignment, and the runout's image
   in the observers (`SpeedProbeMaps`). With m >= 1 the reference is a polynomial in
   x = (Omega - Omega_0) / Omega_0, fitted by least squares to the calibration windows at
   their measured mean speeds (`envelope_fit`), the covariance from the residuals (n - 1 -
   m degrees of freedom), so healthy records at several steady speeds make one baseline for
   the machine's range. Decision: the speed is measured, not a free nuisance parameter:
   the window's mean speed is known to 1e-5, and a free speed would take a direction of
   the change away from the crack for nothing. The thresholds take the reference's error
   where it is largest, at the envelope's widened edge: leverage h = v(x)'(X'X)^-1 v(x),
   the reference worth n_indep / (h n) independent windows (1 / h = n for m = 0), in the
   same Monte Carlo. Every constant-speed baseline stores the speeds it was learned at
   (``speed_range_rad_s``): a window more than ``envelope_margin`` (0.1 % of the speed)
   outside them is not judged ("outside the baseline's envelope (27.300 Hz, learned
   26.967-27.060 Hz)"): never a located crack. Decision on the margin: with the window's
   probe map and the `typical` nuisances, +0.1 % from a 27.0 Hz baseline was measured quiet
   (glr 12-28 against 49), -1.9 % detected (glr 70-157).
8. **The 1X change, named** (`ChangeMonitor.statistics` with ``known_1x``: ``onex_change``
   [-], ``onex_wald`` [-]; `onex_changes`). An unbalance change or a thermal bow moves the
   1X vector, which no statistic alarms on (``t1x`` is reported only): what a vibration
   engineer is told instead is "1X change 18 % (unbalance or bow)", named when the Wald
   statistic of the 1X change exceeds the chi-square (4P degrees of freedom) quantile of
   tail `CHANGE_TAIL`, as the coupling force is. The observers take the unbalance force as
   a known input, so the bank's 1X probe coefficient y_1 is the probes' own 1X plus the
   known inputs' image W_1 H_u U (`BankProbeMap.known_1x`; measured: the image is 1.0000 of
   the probes' 1X with the opposite sign, the bank's 1X a residual of 1e-4 of it, and y_1
   less the image equals a harmonic fit of the probes over the window to 2e-4). The change
   d_1 is the same in both (the image is fixed by the speed), but its size and a gain's
   effect are not: the size is |d_1| / |y_own,1| (over all probes; y_own,1 the reference
   less the image, and less the slow-roll runout when the baseline has one). With the
   ``probe_gain`` nuisance the part the fitted gains explain, diag(g) y_own,1, is taken out
   first and the gains' estimation error J Cov(g) J' added to the 1X covariance (J = [diag
   Re y_own,1; diag Im y_own,1]): g comes from 2X..4X, whose noise is independent of the
   1X's, so the statistic stays chi-square(4P) when only the gains moved, and a gain drift
   is not called a 1X change. Without it ``onex_wald`` is ``t1x``. Decision: the size takes
   out only the gains that are named (beyond `GAIN_CHANGE_SE` standard errors, the tracked
   gains', item 9): per 1 s window the gains' errors are 2-4 % on the paper rig, and taking
   every estimated gain out reported a 1 % bow as "7 %" (measured); a drift below the
   naming limit then stays in the size, at most its own few %.
9. **Tracked gains** (``change.gain_tracking_s``, default 600 s; `GainTracker`). One
   window's gains are uncertain by a few % (2X..4X are small), so "probe y3 gain +3.1 %"
   could only be named beyond 4 of those standard errors. A probe system's gain drifts
   with its temperature over hours: the gains named and the 1X change's size come from an
   exponentially weighted mean of the windows' gains, whose standard error falls with
   sqrt((1 - lambda) / (1 + lambda) x window / hop) (lambda = exp(-hop / tau)): 0.04 of a
   window's at 1 s hops, 2 s windows and tau = 600 s. Decision: the statistics do not use
   it. They stay invariant to the gains of each window (item 6): a tracked gain lags a
   drift (a +-3 % drift over an hour is 0.5 % behind at tau = 600 s, several of the
   tracked standard errors) and would make that lag a change, and a crack's 2X/3X that
   looks partly like a gain would be absorbed into it as the crack grows.

A record too short for its covariance is refused (`BaselineError`, saying how much more is
needed): at least ``min_windows_per_dimension`` x 4P independent windows (the dimension of one
harmonic's covariance, P probe pairs: 12 on the paper rig). Slow-roll runout
(`runout_from_slow_roll`): the probes' 1X..HX vectors at a speed where the dynamic response
is negligible are the runout; they are stored in the baseline and subtracted from the
reported absolute vectors. They cancel in the change statistics (the reference contains
them), which is why the change test needs no slow roll.
"""

import dataclasses
from dataclasses import dataclass
import datetime
import math
import typing

import numpy as np

from rotor_crack_monitor.core.model.crackable import crackable_elements
from rotor_crack_monitor.core.monitor.baseline import BaselineError
from rotor_crack_monitor.core.monitor.baseline import fingerprint
from rotor_crack_monitor.core.monitor.baseline import independent_windows
from rotor_crack_monitor.core.monitor.baseline import LearnedBaseline
from rotor_crack_monitor.core.monitor.baseline import real_form
from rotor_crack_monitor.core.monitor.baseline import required_windows
from rotor_crack_monitor.core.monitor.baseline import STATISTICS
from rotor_crack_monitor.core.monitor.health import channel_names
from rotor_crack_monitor.core.monitor.indicators import harmonic_fit
from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
from rotor_crack_monitor.core.monitor.localise_matched import observer_probe_transfer
from rotor_crack_monitor.core.monitor.localise_matched import observer_transfer
from rotor_crack_monitor.core.monitor.location import Location
from rotor_crack_monitor.core.monitor.observer import known_input_phasors
from rotor_crack_monitor.core.monitor.settings import ChangeSettings
from rotor_crack_monitor.core.monitor.settings import NUISANCES
from rotor_crack_monitor.core.monitor.settings import PROBE_MAP_SPEEDS

QUANTILES = (0.5, 0.9, 0.99, 0.999)
TWO_PI = 2.0 * np.pi
GAIN_CHANGE_SE = 4.0   # a probe gain this many standard errors from 1 is reported [-]
GAIN_CONDITION_MAX = 1e12   # condition number of N' S^-1 N beyond which g is not estimable
COUPLING_ORDER = 2          # the harmonic of the coupling nuisance's force [-]
# a nuisance vector is named when its Wald statistic has a tail probability below that of
# GAIN_CHANGE_SE standard errors of one Gaussian coordinate (two-sided: 6.3e-5) [-]
CHANGE_TAIL = 6.334248366623996e-05
NO_GAIN_MESSAGE = ('the baseline holds no 2X..4X at some probe: its gain cannot be estimated '
                   '(change.nuisances: probe_gain); is a probe constant or missing?')


def effective_windows(n: int, window_s: float, hop_s: float) -> float:
    """
    Independent windows worth of n consecutive windows of length window_s every hop_s [-].

    The mean of n sliding-window harmonic estimates of white noise is a weighted mean of the
    samples, weight c(t) / (n window_s) with c(t) the number of windows covering t; its
    variance over one window's is n^2 window_s / integral c^2 dt, which this returns
    (n for windows that do not overlap; n^2 / (2n - 1) for hop = window / 2). Averaging n
    sliding windows therefore divides the noise covariance by this, not by n. Slow (1/f,
    drift) noise averages less; the location's model-error term absorbs that.
    """
    n = int(n)
    if n < 1 or not window_s > 0.0 or not hop_s > 0.0:
        raise ValueError(f'need n >= 1, window_s > 0, hop_s > 0; got {n}, {window_s}, {hop_s}')
    starts = hop_s * np.arange(n)
    edges = np.unique(np.concatenate([starts, starts + window_s]))         # (<= 2n,)
    mid = 0.5 * (edges[:-1] + edges[1:])
    cover = ((mid[:, None] >= starts) & (mid[:, None] < starts + window_s)).sum(axis=1)
    return float(n * n * window_s / np.sum(cover ** 2 * np.diff(edges)))


def _real_operator(p: np.ndarray) -> np.ndarray:
    """Real form (..., 4P, 2u) of a complex map (..., 2P, u): [[Re, -Im], [Im, Re]]."""
    top = np.concatenate([p.real, -p.imag], axis=-1)
    bottom = np.concatenate([p.imag, p.real], axis=-1)
    return np.concatenate([top, bottom], axis=-2)


class BankProbeMap:
    """
    Map a bank window's harmonics C_k (c,) to the probe coefficients y_k (2P,) [m].

    :param designs: the bank's ObserverDesigns (c >= 2P for P probe pairs), in the
        indicators' order.
    :param speed_rad_s: Omega [rad/s] at which the transfers are evaluated.
    :param n_harmonics: H, harmonics 1X..HX mapped [-].
    """

    def __init__(self, designs, speed_rad_s: float, n_harmonics: int = 4):
        """Precompute W_k = pinv(G_k) (2P, c) for k = 1..H."""
        designs = list(designs)
        n_probes = n_design_probes(designs[0]) if designs else 0
        if not designs or len(designs) < n_probes:
            raise ValueError(f'the probe coefficients of {n_probes} probes need >= {n_probes} '
                             f'candidates, the bank has {len(designs)}')
        self.n_probes = n_probes
        dt = designs[0].sample_period_s
        self.speed_rad_s = float(speed_rad_s)
        self.n_harmonics = int(n_harmonics)
        # 1X from every input column in one solve: the probes' and the known inputs' (c, m + 2P)
        m = designs[0].model.n_known_inputs
        first = np.stack([observer_transfer(d, self.speed_rad_s * dt, slice(None))
                          for d in designs])
        self.input_gain_1x = first[:, :m]                                # (c, m)
        self.gain = np.stack([first[:, m:]] + [
            np.stack([observer_probe_transfer(d, k * self.speed_rad_s * dt) for d in designs])
            for k in range(2, self.n_harmonics + 1)])                    # (H, c, 2P)
        self.whitening = np.linalg.pinv(self.gain)                       # (H, 2P, c)

    def known_1x(self, phasors: np.ndarray) -> np.ndarray:
        """
        Return the known inputs' image (2P,) complex [m] in the 1X probe coefficients.

        The bank's 1X holds G_1 y_1 + H_u U (H_u: the observers' transfer from the known
        inputs, U (m,) complex [N]: their 1X phasors, `observer.known_input_phasors`), so
        `probe_coefficients`' 1X is y_1 + W_1 H_u U: the probes' own 1X is the 1X minus this.
        """
        return self.whitening[0] @ (self.input_gain_1x @ np.asarray(phasors))

    def probe_coefficients(self, ind: Indicators) -> np.ndarray:
        """Return y (H, 2P) complex [m] of one window."""
        c = np.asarray(ind.harmonics_x)[:, :self.n_harmonics]             # (c, H)
        if c.shape[1] < self.n_harmonics:
            raise ValueError(f'indicators hold {c.shape[1]} harmonics, {self.n_harmonics} '
                             'needed')
        return np.einsum('kpc,ck->kp', self.whitening, c)


class SpeedProbeMaps:
    """
    The probe map of each window at its own measured mean speed (module docstring, item 1).

    `BankProbeMap` of the bank as it runs at the window's speed (`bank.designs_at`: its own
    designs, or a scheduled bank's blended ones), cached on a grid of relative step
    `resolution` of the design speed: a window's map is evaluated at the grid speed nearest
    its own, at most resolution / 2 away. Decision (measured on the paper rig):
    W_k(Omega (1 + r)) G_k(Omega) departs from the identity by 23 r, so the default 1e-7
    passes the runout to within 1.2e-6 of itself, where the design speed's map alone gave a
    crack at element 25 at +0.1 % (27.027 Hz against 27 Hz). One map costs about 4 ms
    (31 candidates, 4 harmonics); at most `max_cached` are kept.

    Which speed is ``change.probe_map_speed``: 'window' as above, or 'design' (the default),
    every window mapped at the design speed as before this class. Decision, measured with
    `bench realistic --presets plant` (15 healthy minutes, load moving the speed by +-2 %):
    'design' 198 windows over the threshold, 6 ERROR alarms, 87 published locations; 'window'
    488, 11 and 352 (typical preset: 0, 0, 0 with either). The window's map is right for the
    runout, and so removes the runout's speed-dependent part from the learned scatter; the
    rotor's own healthy 2X still moves with the speed (asymmetry, misalignment), and against
    the narrower scatter it stands out more. An envelope baseline (item 7) makes the
    reference follow the speed; 'design' stays the default until the benchmarks are re-run
    with both (docs/baseline.md).

    :param bank: ObserverBank or ScheduledObserverBank (`designs`, `designs_at`).
    :param n_harmonics: H, harmonics 1X..HX mapped [-].
    :param resolution: relative speed step of the cache [-].
    :param speed: 'window' or 'design' (`settings.PROBE_MAP_SPEEDS`).
    """

    max_cached = 4096

    def __init__(self, bank, n_harmonics: int = 4, resolution: float = 1e-7,
                 speed: str = 'design'):
        """Keep the bank; maps are computed on demand."""
        if speed not in PROBE_MAP_SPEEDS:
            raise ValueError(f'speed: {speed!r}, known: {", ".join(PROBE_MAP_SPEEDS)}')
        self.speed = speed
        self.bank = bank
        self.n_harmonics = int(n_harmonics)
        designs = list(bank.designs)
        self.n_probes = n_design_probes(designs[0]) if designs else 0
        self.design_speed_rad_s = float(designs[0].model.speed_rad_s) if designs else 0.0
        self.step_rad_s = float(resolution) * abs(self.design_speed_rad_s)
        if not self.step_rad_s > 0.0:
            raise ValueError(f'need a design speed and a resolution > 0, got '
                             f'{self.design_speed_rad_s} rad/s, {resolution}')
        self._cache = {}
        self.at(self.design_speed_rad_s)   # refuses a bank of too few candidates now

    def at(self, speed_rad_s: float) -> BankProbeMap:
        """Return the `BankProbeMap` at the grid speed nearest `speed_rad_s` [rad/s]."""
        if self.speed == 'design':
            speed_rad_s = self.design_speed_rad_s
        key = int(round(float(speed_rad_s) / self.step_rad_s))
        pmap = self._cache.get(key)
        if pmap is None:
            if len(self._cache) >= self.max_cached:   # a long run at ever new speeds
                self._cache.clear()
            w = key * self.step_rad_s
            pmap = self._cache[key] = BankProbeMap(self.bank.designs_at(w), w,
                                                   self.n_harmonics)
        return pmap

    def probe_coefficients(self, ind: Indicators) -> np.ndarray:
        """Return y (H, 2P) complex [m] of one window, mapped at its mean speed."""
        return self.at(ind.speed_rad_s).probe_coefficients(ind)

    def known_1x(self, model, speed_rad_s: float) -> np.ndarray:
        """
        Return the known inputs' image (2P,) complex [m] in a window's 1X at its speed.

        `BankProbeMap.known_1x` of the map at `speed_rad_s` [rad/s], with the 1X phasors of
        `model`'s (RotorModel) known inputs at that speed (`observer.known_input_phasors`).
        """
        return self.at(speed_rad_s).known_1x(known_input_phasors(model, speed_rad_s))


def runout_from_slow_roll(record, n_harmonics: int = 4, min_revolutions: float = 20.0):
    """
    Return the probes' slow-roll vectors (H, 2P) complex [m]: the runout.

    Hann-weighted least-squares fit of 1X..HX on the measured shaft angle over the whole
    record (`indicators.harmonic_fit`). At slow roll the dynamic response is negligible, so
    what remains locked to the angle is mechanical and electrical runout (and the static
    gravity 2X of an asymmetric shaft, which slow-roll compensation removes too).

    :raises BaselineError: fewer than `min_revolutions` shaft revolutions in the record.
    """
    angle = np.asarray(record.shaft_angle_rad, float)
    revs = float(abs(angle[-1] - angle[0]) / (2 * np.pi)) if angle.size else 0.0
    if revs < min_revolutions:
        speed = float(np.mean(np.abs(record.shaft_speed_rad_s))) if angle.size else 0.0
        more = (min_revolutions - revs) * 2 * np.pi / speed if speed > 0 else float('inf')
        raise BaselineError(
            f'slow-roll record spans {revs:.1f} shaft revolutions; the runout fit needs '
            f'{min_revolutions:g}: record {more:.0f} s more at this speed')
    _off, coef = harmonic_fit(np.asarray(record.probes_m, float), angle, n_harmonics)
    return coef.T.copy()   # (H, 2P)


def n_design_probes(design) -> int:
    """Return the number 2P of probes an observer design reads (rows of Cer) [-]."""
    return int(design.model.c.shape[0])


def matched_probes(matched) -> int:
    """
    Return the number 2P of probes a `MatchedLocaliser`'s predictions are of [-].

    Its predictions at the design speed, or (a localiser without them) at any speed: the
    count does not depend on it.
    """
    pred = getattr(matched, 'probe_predictions', None)
    if pred is None:
        pred = matched.probe_predictions_at(0.0)
    return int(next(iter(pred.values())).shape[1])


def check_bank_probes(n_probes: int, matched) -> int:
    """
    Refuse a baseline of `n_probes` = 2P probes for a bank reading another number; return 2P.

    :raises BaselineError: naming both pair counts.
    """
    bank = matched_probes(matched)
    if bank != n_probes:
        raise BaselineError(
            f'the baseline was learned on {n_probes // 2} probe pairs ({n_probes} probes), '
            f'the bank reads {bank // 2} ({bank} probes); calibrate again on this rig')
    return bank


def _wishart_null(dof: int, reference_windows: float, draws: int, rng, blocks: int,
                  dim: int):
    """
    Draws of (S^-1, d) per block under the null: (draws, blocks, dim, dim), (..., dim).

    S ~ Wishart(dof, I / dof) (the covariance estimated with `dof` degrees of freedom), the
    reference's error ~ N(0, I / reference_windows) (`reference_windows` independent windows'
    worth at the window's speed; n and n - 1 for a constant reference of n windows).
    """
    import scipy.stats   # here: thresholds are learned by calibrate, not used by analyze
    scale = np.eye(dim) / int(dof)
    s = scipy.stats.wishart(df=int(dof), scale=scale).rvs(size=(draws * blocks,),
                                                          random_state=rng)
    s_inv = np.linalg.inv(s.reshape(draws, blocks, dim, dim))
    mean = rng.standard_normal((draws, blocks, dim)) / math.sqrt(reference_windows)
    new = rng.standard_normal((draws, blocks, dim))
    return s_inv, new - mean


def gain_columns(reference: np.ndarray, orders) -> np.ndarray:
    """
    Nuisance columns N (b, 4P, 2P) [m] of the probe gains at the harmonic `orders` (b,).

    Column j of block b is the real form of e_j y_ref,k, k = orders[b]: probe j's reference
    coefficient at that harmonic, zero at the other probes (d y_k / d g_j of
    y_k = diag(1 + g) y_ref,k). `reference` (H, 2P) complex [m].
    """
    ref = np.asarray(reference)[[int(k) - 1 for k in orders]]             # (b, 2P)
    cols = ref[:, :, None] * np.eye(ref.shape[1])                          # (b, 2P, 2P)
    return np.concatenate([cols.real, cols.imag], axis=-2)


def coupling_response(matched, node: int, orders) -> np.ndarray:
    """
    Probe response (b, 2P, 2) complex [m/N] to a force [Fx, Fy] at `node` at each order.

    The rotor's frequency response at k Omega of the matched localiser's speed (its crack
    predictions' speed) for k = 2, zero at the other `orders`: the misalignment load of the
    ``coupling`` nuisance is a 2X force (module docstring, item 6).
    """
    from rotor_crack_monitor.core.model.analysis import frequency_response
    model = matched.model
    if not 1 <= int(node) <= model.n_nodes:
        raise BaselineError(f'change.coupling_node {node}: the rotor has nodes '
                            f'1..{model.n_nodes}')
    out = np.zeros((len(orders), matched_probes(matched), 2), complex)
    for b, k in enumerate(orders):
        if int(k) == COUPLING_ORDER:
            out[b] = frequency_response(model, [k * matched.speed_rad_s / (2.0 * np.pi)],
                                        model.force_selection(int(node)),
                                        model.probe_selection, matched.speed_rad_s)[0]
    return out


def nuisance_columns(settings: ChangeSettings, reference, matched, orders):
    """
    Columns N (b, 4P, q) [m] of the enabled nuisances at `orders` (b,), or None (none).

    ``probe_gain``: `gain_columns` of `reference` (H, 2P) complex [m]; ``coupling``: the real
    form of `coupling_response` (Re and Im of Fx and Fy). In the order of ``nuisances``.
    """
    cols = []
    for name in settings.nuisances:
        if name == 'probe_gain':
            cols.append(gain_columns(reference, orders))
        elif name == 'coupling':
            cols.append(_real_operator(coupling_response(matched, settings.coupling_node,
                                                         orders)))
    return np.concatenate(cols, axis=-1) if cols else None


def _nuisance_fit(s_inv, d, n):
    """
    Return the nuisance subspace's Gram terms in the metric S^-1, summed over the blocks.

    s_inv (..., b, 4P, 4P), d (..., b, 4P), n (b, 4P, q); returns S^-1 N (..., b, 4P, q),
    N' S^-1 N (..., q, q) and N' S^-1 d (..., q). The least-squares nuisance is
    solve(N' S^-1 N, N' S^-1 d), its covariance inv(N' S^-1 N).
    """
    sn = s_inv @ n
    nn = np.einsum('bik,...bij->...kj', n, sn)
    nd = np.einsum('...bik,...bi->...k', sn, d)
    return sn, nn, nd


def _projected_quadratic(s_inv, d, n=None):
    """
    Sum over blocks of d' S^-1 d, less its part in the span of N when N is given.

    s_inv (..., b, 4P, 4P), d (..., b, 4P), n (b, 4P, q) or None; returns (...,) [-]:
    |P z|^2 with z = S^-1/2 d and P the projector orthogonal to the whitened N.
    """
    quad = np.einsum('...bi,...bij,...bj->...', d, s_inv, d)
    if n is None:
        return quad
    _sn, nn, nd = _nuisance_fit(s_inv, d, n)
    return quad - np.sum(nd * np.linalg.solve(nn, nd[..., None])[..., 0], axis=-1)


def _glr_from(s_inv, d, a, n=None):
    """
    GLR per element: sum over blocks of d' S^-1 A (A' S^-1 A)^-1 A' S^-1 d.

    s_inv (..., b, 4P, 4P), d (..., b, 4P), a (b, n_el, 4P, 2u); returns (..., n_el).
    With nuisance columns n (b, 4P, q) the blocks are stacked (A block-diagonal) and
    d and A are first projected orthogonally to N in the metric S^-1:
    z' P A (A' P A)^-1 A' P z in whitened coordinates, by the Schur complement
    A' S^-1 A - A' S^-1 N (N' S^-1 N)^-1 N' S^-1 A.
    """
    sa = s_inv[..., None, :, :] @ a                                  # S^-1 A (..., b, e, 4P, 2u)
    m = np.swapaxes(a, -1, -2) @ sa                                  # A' S^-1 A
    g = (np.swapaxes(sa, -1, -2) @ d[..., None, :, None])[..., 0]   # A' S^-1 d (..., b, e, 2u)
    if n is None:
        f = np.linalg.solve(m, g[..., None])[..., 0]
        return np.sum(g * f, axis=(-3, -1))
    nb, ne, r = a.shape[0], a.shape[1], a.shape[-1]
    sn, nn, nd = _nuisance_fit(s_inv, d, n)
    c = np.swapaxes(a, -1, -2) @ sn[..., None, :, :]                 # A' S^-1 N (..., b, e, 2u, q)
    lead = c.shape[:-4]
    c = np.moveaxis(c, -4, -3).reshape(lead + (ne, nb * r, n.shape[-1]))   # (..., e, b 2u, q)
    g = np.moveaxis(g, -3, -2).reshape(lead + (ne, nb * r))
    full = np.zeros(lead + (ne, nb * r, nb * r))
    for b in range(nb):
        full[..., b * r:(b + 1) * r, b * r:(b + 1) * r] = m[..., b, :, :, :]
    full -= c @ np.linalg.solve(nn[..., None, :, :], np.swapaxes(c, -1, -2))
    g = g - (c @ np.linalg.solve(nn, nd[..., None])[..., None, :, :])[..., 0]
    f = np.linalg.solve(full, g[..., None])[..., 0]
    return np.sum(g * f, axis=-1)


class ChangeEstimate:
    """
    The probe gains and the coupling's 2X force that best explain a change, jointly.

    Least squares in the metric S^-1 on the columns N = [gain columns (2P), coupling (4)]
    (b, 4P, 2P + 4) of the detector's harmonics: estimate inv(N' S^-1 N) N' S^-1 d, its
    covariance inv(N' S^-1 N). Each is estimated with the other free, so a gain change is
    not taken for a coupling force (estimated alone, the coupling named a probe's +5 %).
    Without 2X..4X at some probe the gains are not estimable: nan, the coupling alone.
    """

    def __init__(self, s_inv: np.ndarray, columns: np.ndarray, n_probes: int):
        """Precompute S^-1 N and the covariance; `s_inv` (b, 4P, 4P), `columns` (b, 4P, q)."""
        self.n_probes = int(n_probes)
        sn, nn, _nd = _nuisance_fit(s_inv, np.zeros(columns.shape[:2]), columns)
        self.gains_estimable = bool(np.linalg.cond(nn[:n_probes, :n_probes])
                                    <= GAIN_CONDITION_MAX)
        keep = slice(None) if self.gains_estimable else slice(n_probes, None)
        self._sn, self._cov = sn[..., keep], np.linalg.inv(nn[keep, keep])

    @property
    def gain_covariance(self) -> np.ndarray:
        """Covariance (2P, 2P) [-] of the estimated probe gains (when `gains_estimable`)."""
        return self._cov[:self.n_probes, :self.n_probes]

    def of(self, d: np.ndarray) -> dict:
        """
        Return the estimates of one change d (b, 4P) [m] (real form).

        'probe_gain' (2P,) [-] and 'probe_gain_se' (2P,) [-]; 'coupling_force_n' (2,)
        complex [N] ([Fx, Fy] at 2X) and 'coupling_wald' [-]: F' cov(F)^-1 F, chi-square with
        4 degrees of freedom when the coupling has not changed.
        """
        est = self._cov @ np.einsum('bik,bi->k', self._sn, d)
        force, cov_f = est[-4:], self._cov[-4:, -4:]
        p = self.n_probes
        if self.gains_estimable:
            gain, se = est[:p], np.sqrt(np.diag(self._cov)[:p])
        else:
            gain = se = np.full(p, np.nan)
        return {'probe_gain': gain, 'probe_gain_se': se,
                'coupling_force_n': force[:2] + 1j * force[2:],
                'coupling_wald': float(force @ np.linalg.solve(cov_f, force))}


class GainTracker:
    """
    The probe gains tracked over a monitored stream's windows (module docstring, item 9).

    An exponentially weighted mean of each window's least-squares gains (`ChangeEstimate`),
    weight exp(-age / tau) by the windows' end times; its standard errors are the window's
    times sqrt(sum w^2 / (sum w)^2 x window_s / hop_s), at most the window's own: the
    gains' least-squares covariance is the same in every window (it depends on the baseline
    only), and overlapping windows are correlated over window_s / hop_s of them (the factor
    `effective_windows` gives for many windows at hop = window / 2). Times that go back (a
    replay, a new run) start it afresh; a gap only ages the windows before it (a probe's gain
    does not change because the monitor did not look).

    :param time_constant_s: tau [s] (> 0).
    :param window_s, hop_s: the indicator windows' length and hop [s].
    """

    def __init__(self, time_constant_s: float, window_s: float, hop_s: float):
        """Start with no window."""
        if not time_constant_s > 0.0 or not window_s > 0.0 or not hop_s > 0.0:
            raise ValueError(f'need tau, window_s, hop_s > 0; got {time_constant_s}, '
                             f'{window_s}, {hop_s}')
        self.time_constant_s = float(time_constant_s)
        self.correlated = max(1.0, float(window_s) / float(hop_s))
        self.reset()

    def reset(self):
        """Forget every window."""
        self._t = None                  # end time of the last window [s]
        self._w = self._w2 = 0.0        # sum of weights and of their squares [-]
        self._wg = None                 # weighted sum of the gains (2P,) [-]

    def update(self, gain: np.ndarray, se: np.ndarray, t_s: float) -> tuple:
        """Take a window's gains (2P,) [-] with their standard errors at its end t_s [s]."""
        gain = np.asarray(gain, float)
        if not np.isfinite(gain).all():          # not estimable: nothing to track
            return gain, np.asarray(se, float)
        if self._t is not None and not t_s > self._t:
            self.reset()
        decay = 1.0 if self._t is None else math.exp(-(t_s - self._t) / self.time_constant_s)
        self._w = self._w * decay + 1.0
        self._w2 = self._w2 * decay * decay + 1.0
        self._wg = gain.copy() if self._wg is None else self._wg * decay + gain
        self._t = float(t_s)
        factor = min(1.0, self._w2 / self._w ** 2 * self.correlated)
        return self._wg / self._w, np.asarray(se, float) * math.sqrt(factor)

    def state(self) -> dict:
        """Return the tracker as plain JSON (a localiser's restart)."""
        return {'t_s': self._t, 'w': self._w, 'w2': self._w2,
                'wg': None if self._wg is None else self._wg.tolist()}

    @staticmethod
    def checked_state(state: dict, n_probes: int) -> tuple:
        """
        Return (t_s, w, w2, wg) of a `state` of `n_probes` gains (all None for an empty one).

        :raises ValueError: (KeyError, TypeError) a state that is not one.
        """
        wg = state['wg']
        t, w, w2 = state['t_s'], float(state['w']), float(state['w2'])
        if wg is None:
            if t is not None or w or w2:
                raise ValueError('gain tracker: weights without gains')
            return None, None, None, None
        wg = np.asarray(wg, float)
        if wg.shape != (n_probes,) or not np.isfinite(wg).all() or not w >= 1.0 \
                or not 0.0 < w2 <= w * w or not math.isfinite(float(t)):
            raise ValueError(f'gain tracker: malformed state {state!r}')
        return float(t), w, w2, wg

    def restore(self, state: dict, n_probes: int) -> None:
        """Take a `state` back (`checked_state`)."""
        t, w, w2, wg = self.checked_state(state, n_probes)
        self.reset()
        if wg is not None:
            self._t, self._w, self._w2, self._wg = t, w, w2, wg


class ChangeMonitor:
    """
    Change statistics, thresholds and location against a `LearnedBaseline`.

    :param baseline: the learned baseline.
    :param matched: a `MatchedLocaliser` of the same bank (its probe-space predictions,
        harmonics and model-error settings are used).
    :param detector_harmonics: harmonic orders of the ``hotelling`` statistic.
    :param settings: `ChangeSettings`.
    """

    def __init__(self, baseline: LearnedBaseline, matched, detector_harmonics=(2, 3, 4),
                 settings: ChangeSettings = None):
        """Whiten the predictions with the learned covariance."""
        self.baseline = baseline
        self.matched = matched
        self.settings = ChangeSettings() if settings is None else settings
        self.detector_orders = tuple(int(k) for k in detector_harmonics)
        self.glr_orders = tuple(int(k) for k in matched.orders)
        h = baseline.n_harmonics
        bad = [k for k in self.detector_orders + self.glr_orders + (1,) if not 1 <= k <= h]
        if bad:
            raise BaselineError(f'the baseline holds harmonics 1..{h}; {sorted(set(bad))} '
                                'needed')
        self.n_probes = check_bank_probes(baseline.n_probes, matched)
        self.elements = matched.elements
        self.nuisances = tuple(self.settings.nuisances)
        self._cov_inv = np.linalg.inv(baseline.covariance)                 # (H, 4P, 4P)
        det = [k - 1 for k in self.detector_orders]
        self._nuisance_det = nuisance_columns(self.settings, baseline.reference, matched,
                                              self.detector_orders)
        self._nuisance_glr = nuisance_columns(self.settings, baseline.reference, matched,
                                              self.glr_orders)
        if 'probe_gain' in self.nuisances:
            cols = self._nuisance_det[..., :self.n_probes]
            _sn, nn, _nd = _nuisance_fit(self._cov_inv[det], np.zeros(cols.shape[:2]), cols)
            if np.linalg.cond(nn) > GAIN_CONDITION_MAX:   # a probe without 2X..4X
                raise BaselineError(NO_GAIN_MESSAGE)
        # what the nuisances would explain, estimated jointly over the detector's harmonics
        # whether or not they are nuisances of the statistics: the columns of every nuisance
        # (NUISANCES order: the probe gains (2P), then the coupling's 2X force, Re Fx, Re Fy,
        # Im Fx, Im Fy); S^-1 N and inv(N' S^-1 N)
        self._explained = ChangeEstimate(self._cov_inv[det], nuisance_columns(
            dataclasses.replace(self.settings, nuisances=NUISANCES), baseline.reference,
            matched, self.detector_orders), self.n_probes)
        # real forms of the predicted probe responses, (b, n_el, 4P, 2u)
        self._a = np.stack([_real_operator(matched.probe_predictions[k])
                            for k in self.glr_orders])
        self.threshold = float(baseline.thresholds[self.settings.alarm_statistic])
        windows = baseline.monitor.get('indicators', {})
        self._window_s = float(windows.get('window_s', 1.0))
        self._hop_s = float(windows.get('hop_s', self._window_s))
        self._history = []
        tau = float(self.settings.gain_tracking_s)
        self.gains = GainTracker(tau, self._window_s, self._hop_s) if tau > 0 else None

    def change(self, y: np.ndarray, speed_rad_s: float = None) -> np.ndarray:
        """
        Return d = y - y_ref(Omega) (H, 2P) complex [m] of a window's probe coefficients y.

        y_ref at the window's mean speed `speed_rad_s` [rad/s] (`LearnedBaseline.reference_at`;
        None: the baseline's centre, the same for a one-speed baseline).
        """
        return np.asarray(y) - self.baseline.reference_at(speed_rad_s)

    def statistics(self, y: np.ndarray, speed_rad_s: float = None,
                   known_1x: np.ndarray = None, t_end_s: float = None) -> dict:
        """
        Return the statistics of one window at its speed [rad/s] (module docstring, 3, 6-9).

        {'glr', 'hotelling', 't1x'} [-], 'glr_elements' (n_el,) [-], the least-squares
        probe gains 'probe_gain' (2P,) [-] (g of y_k = diag(1 + g) y_ref,k over the
        detector's harmonics, whether or not the statistics are made invariant to it) with
        their standard errors 'probe_gain_se' (2P,) [-], and the coupling's least-squares
        2X force 'coupling_force_n' (2,) complex [N] (Fx, Fy at ``change.coupling_node``)
        with its Wald statistic 'coupling_wald' [-] (chi-square with 4 degrees of freedom
        when it has not changed), likewise whether or not it is a nuisance. With `known_1x`
        (2P,) complex [m], the known inputs' image in y's 1X (`BankProbeMap.known_1x`), also
        the 1X change 'onex_change' [-] (|d_1| / |probes' own 1X|) and its Wald statistic
        'onex_wald' [-] (item 8). With `t_end_s` [s] the window is the next one monitored:
        the `GainTracker` (``change.gain_tracking_s`` > 0) takes its gains, and
        'probe_gain_tracked' (2P,) [-] with 'probe_gain_tracked_se' (2P,) [-] are the
        tracked ones (item 9), which name the gains and size the 1X change.
        """
        d = real_form(self.change(y, speed_rad_s))                              # (H, 4P)
        det = [k - 1 for k in self.detector_orders]
        idx = [k - 1 for k in self.glr_orders]
        glr = _glr_from(self._cov_inv[idx], d[idx], self._a, self._nuisance_glr)
        hotelling = _projected_quadratic(self._cov_inv[det], d[det], self._nuisance_det)
        explained = self._explained.of(d[det])
        out = {'glr': float(glr.max()), 'glr_elements': glr,
               'hotelling': float(hotelling), 't1x': float(d[0] @ self._cov_inv[0] @ d[0]),
               **explained}
        named_gain = explained['probe_gain'], explained['probe_gain_se']
        if t_end_s is not None and self.gains is not None:
            named_gain = self.gains.update(*named_gain, t_end_s)
            out['probe_gain_tracked'], out['probe_gain_tracked_se'] = named_gain
        if known_1x is not None:
            own_1x = self.baseline.reference_at(speed_rad_s)[0] - np.asarray(known_1x)
            out.update(self._one_x(d[0], own_1x, explained['probe_gain'], *named_gain))
        return out

    def _one_x(self, d1: np.ndarray, own_1x: np.ndarray, gain: np.ndarray,
               named_gain: np.ndarray, named_se: np.ndarray) -> dict:
        """
        Return 'onex_change' [-] and 'onex_wald' [-] of a 1X change d1 (4P,) real form [m].

        `own_1x` (2P,) complex [m]: the probes' own healthy 1X (the reference less the known
        inputs' image), which a probe gain scales; the change is relative to it less the
        slow-roll runout when the baseline has one. Module docstring, item 8: with the
        ``probe_gain`` nuisance the window's gains' part (`gain` (2P,) [-]) taken out of the
        Wald statistic, their estimation error added to its covariance; the size takes out
        the gains named (`named_gain` (2P,) [-] beyond `GAIN_CHANGE_SE` x `named_se`: the
        tracked ones when tracking) only, the others are noise there.
        """
        rotor_1x = own_1x - (0.0 if self.baseline.runout is None else self.baseline.runout[0])
        size = d1
        if 'probe_gain' in self.nuisances and self._explained.gains_estimable:
            jac = np.concatenate([np.diag(own_1x.real), np.diag(own_1x.imag)])  # (4P, 2P)
            named = np.abs(named_gain) > GAIN_CHANGE_SE * np.asarray(named_se)
            size = d1 - jac @ np.where(named, named_gain, 0.0)
            d1 = d1 - jac @ gain
            wald = d1 @ np.linalg.solve(self.baseline.covariance[0] + jac
                                        @ self._explained.gain_covariance @ jac.T, d1)
        else:
            wald = d1 @ self._cov_inv[0] @ d1
        return {'onex_change': float(np.linalg.norm(size) / np.linalg.norm(rotor_1x)),
                'onex_wald': float(wald)}

    def detect(self, y: np.ndarray, speed_rad_s: float = None, known_1x: np.ndarray = None,
               t_end_s: float = None):
        """Return (detected, statistics dict) of one window at its speed [rad/s] (`statistics`)."""
        stats = self.statistics(y, speed_rad_s, known_1x, t_end_s)
        return bool(stats[self.settings.alarm_statistic] > self.threshold), stats

    def locate(self, y: np.ndarray, detected: bool, speed_rad_s: float = None) -> Location:
        """
        Locate the change of one window (averaged over `evidence_windows` windows).

        Generalised least squares per element with the learned covariance plus the matched
        localiser's model-error term (module docstring).
        """
        self._history.append(self.change(y, speed_rad_s))
        self._history = self._history[-self.settings.evidence_windows:]
        d_all = np.mean(self._history, axis=0)
        n_eff = effective_windows(len(self._history), self._window_s, self._hop_s)
        gamma = self.matched.settings.model_error
        chi2 = np.zeros(self.elements.size)
        for b, k in enumerate(self.glr_orders):
            d = real_form(d_all[k - 1])
            # averaging divides the noise covariance by n_eff (the model error stays)
            cov = self.baseline.covariance[k - 1] / n_eff \
                + gamma ** 2 * float(d @ d) / self.n_probes * np.eye(2 * self.n_probes)
            lw = np.linalg.cholesky(np.linalg.inv(cov))                     # W' W = cov^-1
            z = d @ lw                                                      # whitened (4P,)
            a = np.einsum('ij,eik->ejk', lw, self._a[b])                   # (n_el, 4P, 2u)
            m = np.einsum('eij,eik->ejk', a, a)
            g = np.einsum('eij,i->ej', a, z)
            coef = np.linalg.solve(m, g[..., None])[..., 0]
            chi2 += float(z @ z) - np.einsum('ej,ej->e', g, coef)
        return self.matched.location_from_chi2(chi2, detected)

    def reset_evidence(self):
        """Forget the windows averaged for the location (after a restart or a gap)."""
        self._history = []

    @property
    def evidence(self) -> list:
        """The changes d (H, 2P) complex [m] of the windows averaged for the location."""
        return list(self._history)

    def restore_evidence(self, changes) -> None:
        """Take the changes d (H, 2P) complex [m] of `evidence` back (a resumed state)."""
        self._history = [np.asarray(d, complex) for d in changes][
            -self.settings.evidence_windows:]


def gain_changes(gain, se, limit: float = GAIN_CHANGE_SE) -> list:
    """
    Return the probe gains beyond `limit` standard errors as text: 'probe y3 gain +3.1 %'.

    :param gain, se: ``probe_gain`` (2P,) [-] and ``probe_gain_se`` (2P,) [-] of
        `ChangeMonitor.statistics`; the probes are named as the rig's probe channels
        (y1..y2P, `health.channel_names`).
    """
    gain, se = np.asarray(gain, float), np.asarray(se, float)
    names = channel_names(gain.size, 0)[:gain.size]
    return [f'probe {name} gain {100.0 * g:+.1f} %' for name, g, s in zip(names, gain, se)
            if abs(g) > limit * s]


def coupling_changes(force_n, wald: float) -> list:
    """
    Return the coupling's 2X force as text when its Wald statistic names it, else [].

    `force_n` (2,) complex [N] and `wald` [-] of `ChangeMonitor.statistics`; named beyond
    the chi-square (4 degrees of freedom) quantile of tail `CHANGE_TAIL` (24.9).
    """
    from scipy import special   # lazily: the start-up of analyze (`bench startup`)
    if not wald > special.chdtri(4, CHANGE_TAIL):
        return []
    return [f'2X at the coupling {float(np.linalg.norm(force_n)):.3g} N (misalignment?)']


def nuisance_changes(stats: dict) -> list:
    """Return what the nuisances explain in a window's `statistics`, as text (gains first)."""
    out = []
    if stats.get('probe_gain_tracked') is not None:
        out += gain_changes(stats['probe_gain_tracked'], stats['probe_gain_tracked_se'])
    elif stats.get('probe_gain') is not None:
        out += gain_changes(stats['probe_gain'], stats['probe_gain_se'])
    if stats.get('coupling_force_n') is not None:
        out += coupling_changes(stats['coupling_force_n'], stats['coupling_wald'])
    if stats.get('onex_wald') is not None:
        out += onex_changes(stats['onex_change'], stats['onex_wald'],
                            2 * np.size(stats['probe_gain']))
    return out


def onex_changes(relative: float, wald: float, dof: int) -> list:
    """
    Return the 1X change as text when its Wald statistic names it, else [] (item 8).

    `relative` [-] and `wald` [-] of `ChangeMonitor.statistics`, `dof` = 4P [-]; named beyond
    the chi-square quantile of tail `CHANGE_TAIL` (40.3 for 4P = 12).
    """
    from scipy import special   # lazily: the start-up of analyze (`bench startup`)
    if not wald > special.chdtri(dof, CHANGE_TAIL):
        return []
    return [f'1X change {100.0 * relative:.0f} % (unbalance or bow)']


def null_thresholds(n_independent: int, false_alarm_rate: float, matched,
                    detector_harmonics, covariance: np.ndarray, settings: ChangeSettings,
                    statistics=STATISTICS, reference: np.ndarray = None,
                    covariance_dof: int = None, reference_windows: float = None):
    """
    Thresholds {statistic: value} [-] at `false_alarm_rate` under the Gaussian null.

    Monte Carlo with the estimation error of a baseline learned from `n_independent`
    windows (module docstring, item 4): the covariance with `covariance_dof` degrees of
    freedom (default n - 1), the reference worth `reference_windows` windows at the speed
    judged (default n; an envelope's reference at its edge is worth fewer, item 7). The glr
    geometry is the predictions whitened with `covariance` (H, 4P, 4P), the learned one
    (the statistic is invariant to the true one). With ``settings.nuisances`` the statistics
    are the projected ones (item 6), the nuisance columns (`nuisance_columns` of `reference`
    (H, 2P) complex [m] and the model) whitened alike; they are invariant to the nuisance, so
    their null at any nuisance is this one at none. Only the names in `statistics` are
    computed.
    """
    rng = np.random.default_rng(settings.seed)
    draws = int(settings.monte_carlo_draws)
    n = int(n_independent)
    dof = n - 1 if covariance_dof is None else int(covariance_dof)
    ref_windows = float(n if reference_windows is None else reference_windows)
    det = tuple(int(k) for k in detector_harmonics)
    glr_orders = tuple(int(k) for k in matched.orders)
    if 'probe_gain' in settings.nuisances and reference is None:
        raise ValueError('the probe_gain nuisance needs the reference (H, 2P) of the baseline')

    def whitened(orders, columns):
        # (b, ..., 4P, r) in the coordinates where the learned covariance is the identity
        if columns is None:
            return None
        return np.stack([np.linalg.solve(np.linalg.cholesky(covariance[k - 1]), c)
                         for k, c in zip(orders, columns)])

    out = {}
    dim = int(covariance.shape[-1])   # 4P: [Re y; Im y] of one harmonic
    # hotelling and t1x: whitened by their own estimated covariance
    s_inv, d = _wishart_null(dof, ref_windows, draws, rng, len(det) + 1, dim)
    quad = np.einsum('rbi,rbij,rbj->rb', d, s_inv, d)
    n_det = whitened(det, nuisance_columns(settings, reference, matched, det))
    if n_det is not None and \
            np.linalg.cond(np.einsum('bik,bij->kj', n_det, n_det)) > GAIN_CONDITION_MAX:
        raise BaselineError(NO_GAIN_MESSAGE if 'probe_gain' in settings.nuisances else
                            f'the coupling nuisance: node {settings.coupling_node} moves no '
                            'probe at 2X (change.coupling_node)')
    hotelling = _projected_quadratic(s_inv[:, :len(det)], d[:, :len(det)], n_det)
    out['hotelling'] = float(np.quantile(hotelling, 1.0 - false_alarm_rate))
    out['t1x'] = float(np.quantile(quad[:, -1], 1.0 - false_alarm_rate))
    if 'glr' not in statistics:
        return out
    # glr: predictions (and nuisance columns) whitened with the learned covariance
    a = whitened(glr_orders, [_real_operator(matched.probe_predictions[k])
                              for k in glr_orders])                        # (b, n_el, 4P, 2u)
    n_glr = whitened(glr_orders, nuisance_columns(settings, reference, matched, glr_orders))
    glr = np.empty(draws)
    chunk = 2000
    for i in range(0, draws, chunk):
        s_inv, d = _wishart_null(dof, ref_windows, min(chunk, draws - i), rng,
                                 len(glr_orders), dim)
        glr[i:i + chunk] = _glr_from(s_inv, d, a, n_glr).max(axis=-1)
    out['glr'] = float(np.quantile(glr, 1.0 - false_alarm_rate))
    return out


def learn_baseline(y: np.ndarray, *, window_s: float, hop_s: float, speed_rad_s: float,
                   matched, detector_harmonics, false_alarm_rate: float, rig: dict,
                   monitor: dict, settings: ChangeSettings = None, runout=None,
                   sources=(), record_s: float = None,
                   speeds_rad_s: np.ndarray = None, records=()) -> LearnedBaseline:
    """
    Learn a baseline from healthy windows' probe coefficients y (n, H, 2P) complex [m].

    2P is the probes of the matched localiser's bank (P probe pairs; 6 on the paper rig).

    :param window_s, hop_s: the windows' length and spacing [s].
    :param speed_rad_s: the baseline's centre speed [rad/s] (the design speed).
    :param speeds_rad_s: (n,) the windows' mean speeds [rad/s] (None: all at speed_rad_s):
        the envelope, and the regressor of a reference of ``reference_speed_order`` >= 1
        (module docstring, item 7).
    :param record_s: calibration record length [s]; default n hop_s + window_s - hop_s.
    :param runout: (H, 2P) complex slow-roll vectors [m] or None.
    :param records: the `CalibrationRecord`s the windows are, stored (``calibrate --extend``).
    :raises BaselineError: fewer independent windows than the covariance needs (the message
        says how many seconds more to record), or an envelope over too narrow speeds.
    """
    settings = ChangeSettings() if settings is None else settings
    y = np.asarray(y, complex)
    n_probes = matched_probes(matched)
    if y.ndim != 3 or y.shape[2] != n_probes:
        raise ValueError(f'y must be (n, H, {n_probes}) (the bank reads {n_probes} probes), '
                         f'got {y.shape}')
    n = y.shape[0]
    speeds = np.full(n, abs(float(speed_rad_s))) if speeds_rad_s is None else \
        np.abs(np.asarray(speeds_rad_s, float))
    if speeds.shape != (n,):
        raise ValueError(f'speeds_rad_s must be ({n},), got {speeds.shape}')
    record = (n - 1) * hop_s + window_s if record_s is None else float(record_s)
    n_indep = independent_windows(n, window_s, hop_s)
    dim = 2 * n_probes   # [Re y; Im y] of one harmonic
    need = required_windows(settings.min_windows_per_dimension, n_probes)
    if n_indep < need:
        more = (need - n_indep) * max(window_s, hop_s)
        raise BaselineError(
            f'calibration record of {record:.0f} s gives {n_indep} independent {window_s:g} s '
            f'windows; the {dim}-dimensional covariance of each harmonic needs {need} '
            f'(change.min_windows_per_dimension = {settings.min_windows_per_dimension:g} x '
            f'{dim}): record at least {more:.0f} s more of the healthy machine')
    fit = envelope_fit(y, speeds, float(speed_rad_s), settings)
    r = real_form(fit.residuals)                                               # (n, H, 4P)
    cov = np.einsum('nki,nkj->kij', r, r) / (n - 1 - fit.order)
    cond = np.linalg.cond(cov)
    if not np.all(np.isfinite(cond)) or np.max(cond) > 1e12:
        raise BaselineError('calibration windows do not span every probe coefficient '
                            f'(covariance condition number {np.max(cond):.3g}): a probe is '
                            'constant or missing, or the record is noise-free')
    # the reference's error at the envelope's edge, in independent windows (overlapping
    # windows average less noise than their number says: n / n_indep)
    ref_windows = n_indep / (fit.max_leverage * n)
    thresholds = null_thresholds(n_indep, false_alarm_rate, matched, detector_harmonics,
                                 cov, settings, reference=fit.reference,
                                 covariance_dof=n_indep - 1 - fit.order,
                                 reference_windows=ref_windows)
    base = LearnedBaseline(
        reference=fit.reference, covariance=cov, n_windows=int(n), n_independent=n_indep,
        record_s=float(record), speed_rad_s=float(speed_rad_s),
        false_alarm_rate=float(false_alarm_rate), thresholds=thresholds,
        healthy_quantiles={}, calibration_exceedance={}, rig=rig, monitor=monitor,
        runout=None if runout is None else np.asarray(runout, complex),
        sources=tuple(str(s) for s in sources),
        created_utc=datetime.datetime.now(datetime.timezone.utc).isoformat(
            timespec='seconds'),
        speed_range_rad_s=(float(speeds.min()), float(speeds.max())),
        speed_terms=fit.speed_terms, records=tuple(records))
    mon = ChangeMonitor(base, matched, detector_harmonics, settings)
    stats = [mon.statistics(w, v) for w, v in zip(y, speeds)]
    for name in STATISTICS:
        values = np.array([s[name] for s in stats])
        base.healthy_quantiles[name] = {str(q): float(np.quantile(values, q))
                                        for q in QUANTILES}
        base.calibration_exceedance[name] = float(np.mean(values > thresholds[name]))
    return base


@dataclass(frozen=True)
class EnvelopeFit:
    """
    The reference fitted to the calibration windows as a polynomial in the speed (item 7).

    ``reference`` (H, 2P) complex [m] at the centre speed, ``speed_terms`` (m, H, 2P)
    complex [m] or None (m = ``order`` = 0), ``residuals`` (n, H, 2P) complex [m],
    ``max_leverage`` [-]: the largest variance of the fitted reference over the envelope
    (its range widened by ``envelope_margin``) per unit window variance (1 / n for m = 0).
    """

    reference: np.ndarray
    speed_terms: typing.Optional[np.ndarray]
    residuals: np.ndarray
    max_leverage: float
    order: int


def envelope_fit(y: np.ndarray, speeds_rad_s: np.ndarray, centre_rad_s: float,
                 settings: ChangeSettings) -> EnvelopeFit:
    """
    Least-squares reference y(x) = sum_j c_j x^j, x = (Omega - centre) / centre, j <= m.

    :param y: (n, H, 2P) complex [m]; ``speeds_rad_s`` (n,) [rad/s]; m =
        ``settings.reference_speed_order``.
    :raises BaselineError: m >= 1 and the windows' speeds do not determine the polynomial
        (a record at one speed: the message gives the speeds and what to record).
    """
    m = int(settings.reference_speed_order)
    n = y.shape[0]
    x = (speeds_rad_s - abs(centre_rad_s)) / abs(centre_rad_s)                 # (n,)
    design = np.vander(x, m + 1, increasing=True)                              # (n, m + 1)
    gram = design.T @ design
    span_hz = (speeds_rad_s.min() / TWO_PI, speeds_rad_s.max() / TWO_PI)
    if m and (np.linalg.cond(gram) > 1e12 or n < 4 * (m + 1)
              or np.unique(np.round(x, 12)).size <= m):
        raise BaselineError(
            f'change.reference_speed_order {m}: the calibration windows span '
            f'{span_hz[0]:.4f}-{span_hz[1]:.4f} Hz, too little to learn the reference as a '
            f'function of the speed; calibrate on healthy records over the speed range, or '
            'use reference_speed_order 0 (one speed)')
    coef = np.linalg.solve(gram, design.T @ y.reshape(n, -1))                  # (m + 1, .)
    coef = coef.reshape((m + 1,) + y.shape[1:])
    pad = settings.envelope_margin
    edge = np.linspace(x.min() - pad, x.max() + pad, 101)
    v = np.vander(edge, m + 1, increasing=True)
    leverage = np.einsum('gi,ij,gj->g', v, np.linalg.inv(gram), v)
    return EnvelopeFit(reference=coef[0], speed_terms=coef[1:] if m else None,
                       residuals=y - np.einsum('ni,i...->n...', design, coef),
                       max_leverage=float(leverage.max()) if m else 1.0 / n, order=m)


def matched_localiser(model, designs, monitor, window_samples: int,
                      speed_rad_s: float) -> MatchedLocaliser:
    """Return the `MatchedLocaliser` a `ChangeMonitor` of `monitor` fits with."""
    return MatchedLocaliser(model, designs, settings=MatchedLocaliserSettings(
        probe_noise_m=monitor.detector.probe_noise_m), window_samples=window_samples,
        speed_rad_s=speed_rad_s,
        elements=crackable_elements(model.config, monitor.candidate_span))


def learn_for_monitor(y: np.ndarray, monitor, rig, matched, speed_rad_s: float,
                      record_s: float, sources=(), runout=None,
                      speeds_rad_s: np.ndarray = None, records=()) -> LearnedBaseline:
    """
    `learn_baseline` with everything the monitor configuration fixes taken from it.

    :param monitor: MonitorConfig (windows, detector harmonics and rate, change settings).
    :param rig: RigConfig the baseline is tied to (with `monitor`, `fingerprint`).
    :param speeds_rad_s: (n,) the windows' mean speeds [rad/s] (None: all at speed_rad_s).
    """
    rig_fp, mon_fp = fingerprint(rig, monitor)
    return learn_baseline(
        y, window_s=monitor.indicators.window_s, hop_s=monitor.indicators.hop_s,
        speed_rad_s=speed_rad_s, matched=matched,
        detector_harmonics=monitor.detector.harmonics,
        false_alarm_rate=monitor.detector.false_alarm_rate, rig=rig_fp, monitor=mon_fp,
        settings=monitor.change, runout=runout, sources=sources, record_s=record_s,
        speeds_rad_s=speeds_rad_s, records=records)
