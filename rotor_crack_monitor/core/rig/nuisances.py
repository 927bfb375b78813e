# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Nuisances of a real machine added to the simulated rig (issue 11; docs/nuisances.md).

Everything a real machine adds to the response the observers model, as parameter sets
(frozen dataclasses, strict YAML section ``nuisances:`` of config/simulation.yaml) and
streaming generators that `simulator.RigSimulator` calls block by block. Every stochastic
part draws from its own stream of `numpy.random.SeedSequence(seed).spawn(...)`, sample after
sample in time order, and keeps its state in the generator, so block-by-block equals one-shot
(same arithmetic, same draws) and one nuisance's draws do not depend on whether another is on.
`none` (all magnitudes 0, the default) is today's rig bit for bit: a nuisance whose magnitude is
zero is not evaluated at all.

Sources of the magnitudes: /work/shared/research/real_machines.md (Littrell, Orbit 25(3) 2005;
DeBlock et al., Orbit 27(2) 2007; API 670; Sabnavis et al. 2004), scaled to this rig, whose
40 % crack gives 1.2-3.2 um pp of 2X at the probes.

Probe runout (`ProbeRunout`)
    Mechanical (out-of-round track) and electrical (conductivity, permeability, residual
    magnetism) runout: a gap reading locked to the shaft angle, whatever the speed. Probe p reads
    y_p + sum_k Re(R_pk e^{i k phi}), phi the TRUE shaft angle, k = 1..4. |R_pk| =
    pp_k / 2 (1 + s u), u uniform in [-1, 1] (s = `amplitude_spread`), arg R_pk uniform in
    [0, 2 pi), drawn per probe and harmonic from the seed (the probes' tracks are
    independent: x and y of one pair see different defects). typical pp: 1X 3 um, 2X 1.5 um,
    3X 0.5 um, 4X 0.3 um, +-30 % per probe (API 670 allows 6 um or 25 % of the vibration limit
    combined; a few um is normal); severe: 3x those (9, 4.5, 1.5, 0.9 um).

Probe sensitivity (`ProbeSensitivity`)
    Probe, cable and proximitor calibration error (nominal 7.87 V/mm): the whole measured gap
    signal (motion plus runout) of probe p is scaled by g_p = 1 + s u, u uniform in [-1, 1];
    typical s = 3 %, severe 6 %.

Probe noise (`ProbeNoise`)
    Noise floor of the probe system, white plus 1/f (pink) drift, at a level the monitor is not
    told (its detector assumes detector.probe_noise_m = 0.1 um). One-sided PSD
    S(f) = S_w (1 + f_c / f) for f_lo << f << 10 f_c, S_w = 2 sigma_w^2 / fs the white level of rms
    sigma_w: the 1/f part equals the white part at the corner f_c (1 Hz), flattens below f_lo
    (1e-3 Hz, bounded variance) and falls as 1/f^2 above 10 f_c. Streaming 1/f: the sum of
    first-order (Ornstein-Uhlenbeck) processes with corners f_j spaced 3 per decade from f_lo
    to 10 f_c (at most fs/4), each of variance S_w f_c ln(r) (r = 10^(1/3) the spacing):
    sum_j 4 sigma_j^2 lambda_j / (lambda_j^2 + w^2) -> S_w f_c / f (the standard
    superposition-of-relaxations construction). Each is an exact AR(1) at the sample rate,
    started from its stationary distribution. typical: sigma_w = 0.3 um (3x what the monitor
    assumes), severe 1 um.

Shaft asymmetry (`ShaftAsymmetry`)
    Keyway, flat or asymmetric hub fit: a non-breathing difference of the two principal bending
    stiffnesses in the listed elements. In the shaft-fixed frame the second moment about one
    axis is J0 (1 - d) (weak direction at psi = phi - phase_rad); in the fixed frame the loss
    T(psi) Ka T(psi)' = KA + cos 2psi KB + sin 2psi KC has 0X and 2X angle dependence (Ka is
    the crack's element construction with dJ_par = d J0, dJ_perp = 0), so under gravity it gives
    a constant 2X, resonant at half a critical speed, and no 3X/4X. Treated exactly: each
    element is a rank-4 block (kc8 = V L V' has rank 2; T(psi) V = [V, J V] [cos I; sin I]) of
    the integrator's Woodbury update (`integrate.py`) and a block of the harmonic-balance
    start. Default element 20, beside the disk (node 20): the hub of a keyed disk, where the
    gravity moment is large. typical d = 4 %, severe 16 % (a keyway of about a quarter of the
    diameter): about 0.5 and 2 um pp of 2X at the probes at 27 Hz (measured in
    test_nuisances); the rotating-frame stiffness change also moves the 1X (about 5 um pp at the
    AMB probes for typical).

Coupling misalignment (`CouplingMisalignment`)
    A misaligned coupling at the shaft end (node 1) loads the shaft with 1X and 2X forces:
    [Fx, Fy] = Re(F1 e^{i phi}) + Re(F2 e^{2 i phi}), F_k = A_k e^{i p_k} per direction (x and y
    in quadrature, forward). typical |F1| = 0.4 N, |F2| = 0.6 N: 1-4 um pp of 1X and 0.8-1.7
    um pp of 2X at the probes at 27 Hz, the order of the runout (3 and 1.5 um pp); severe 3x.

Unbalance drift (`UnbalanceDrift`)
    Thermal and load-dependent change of the unbalance: its magnitude and phase are m e (1 +
    dm(t)) and u + dp(t), dm and dp independent Ornstein-Uhlenbeck processes (bounded random
    walks: stationary, std sigma, correlation exp(-|tau| / T)), an exact AR(1) drawn every
    `update_period_s` (1 s) and a C1 quadratic B-spline in between (`KnottedProcess`):
    thermal drift is smooth, while an OU path is rough at short times: drawn per sample, or
    interpolated linearly between knots, it excites the first mode (docs/results/README.md,
    Nuisance processes).
    typical sigma_m = 10 %, sigma_p = 5 deg, T = 300 s; severe 20 %, 10 deg.
    The time derivative of the drifting unbalance (relative rate sigma / T = 3e-4 /s) is
    neglected against Omega.

Speed jitter (`SpeedJitter`)
    A constant-speed machine wanders by a few tenths of a percent: Omega(t) = Omega_set (1 +
    e(t)), e an OU process (std 0.1 %, so about +-0.2 %, T = 20 s; severe 0.3 %), an exact
    AR(1) drawn every `update_period_s` (0.1 s: the rotor's inertia smooths the speed), a C1
    quadratic B-spline at the samples and linear between samples, so the true angle phi = int
    Omega dt is exact: at the samples it is the cumulative trapezoid of the published speed,
    between them the integral of the linear speed. The unbalance force uses the instantaneous
    speed: m e (Omega^2 [cos, sin] + Omega' [-sin, cos]), Omega' the slope of the sample
    interval (the interval ending at a sample time for the sample itself; 0 at t = 0). The
    crack and the asymmetry breathe and turn on the true angle; runout is locked to it. The
    published /rig/shaft carries the true angle and speed (a keyphasor measures them). The
    gyroscopic matrix stays at the set speed (D = Dd + Omega_set G): the error is the change of
    Omega G by 0.2 %, which moves the probe receptances at 1X, 2X and 3X by less than 1e-6 of
    their amplitude at 27 Hz (frequency_response with G at 1.002 Omega; docs/nuisances.md).

The `plant` preset (issue 22 item 6) is `typical` plus the operating point moving as on a
plant (docs/nuisances.md#the-plant-preset):

Load (`LoadProfile`)
    The driven machine's load (torque, as a fraction of rated) L(t) = L0 + dL(t): a new set
    point uniform in L0 +- half_range every `update_period_s` (a minute), a C1 quadratic
    B-spline between them (`KnottedProcess` of `UniformKnots`), so |dL| <= half_range exactly
    and the load is smooth. It moves (a) the speed: an induction motor's slip is proportional
    to its torque in the normal operating region, s = s_rated L (so speed = sync (1 - s_rated
    L)); the rig's set speed is the speed at L0, so Omega(t) = Omega_set (1 - s_rated L(t)) /
    (1 - s_rated L0), through the speed-profile path (the gyroscopic term follows it); and (b)
    the misalignment forces: the part `misalignment_torque_share` of them that is proportional to
    the transmitted torque (the torque x misalignment-angle moments of a flexible coupling)
    follows the load, F(t) = F (1 + share dL / L0).

Probe gain drift (`ProbeGainDrift`)
    A temperature cycle of period P moves each probe system's sensitivity: probe p's gain is
    g_p (1 + A_p sin(2 pi t / P + theta - lambda_p)), A_p = A (1 - s u_p), u_p uniform in [0, 1],
    lambda_p uniform in [0, lag_spread_rad] (the probe's place lags the machine's temperature):
    A_p and lambda_p belong to the machine (machine seed), theta (where in the cycle the record
    starts) to the run. A function of t only: exact at any block split.

Thermal bow (`ThermalBow`)
    After start-up the shaft heats and bows: a rotating force at the disk (the bow's elastic force
    K b, independent of speed) that grows as b (1 - exp(-t / tau)) from the record's start,
    |b| = r m e Omega_set^2 (so that at the set speed it changes the unbalance's 1X by up to r),
    at `phase_rad` from the unbalance. It adds to the disk's unbalance force, on top of the
    unbalance drift (which moves the same 1X randomly).
"""

import dataclasses
from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import non_negative
from rotor_crack_monitor.core.model.config import positive

POLES_PER_DECADE = 3   # pink-noise relaxation processes per decade of frequency [-]
PINK_TOP_FACTOR = 10.0  # the highest pink corner is this times pink_corner_hz [-]
N_HARMONICS_MAX = 8    # runout orders 1X..8X at most [-]
# Independent random streams (SeedSequence.spawn order; append new ones at the end only)
(STREAM_RUNOUT, STREAM_SENSITIVITY, STREAM_NOISE, STREAM_DRIFT, STREAM_SPEED, STREAM_LOAD,
 STREAM_GAIN_DRIFT) = range(7)
N_STREAMS = 8


def _check_tuple(values, path, length=None, minimum=None):
    """Raise ConfigError unless `values` is finite (and of `length`, each >= minimum)."""
    if length is not None and len(values) != length:
        raise ConfigError(f'{path}: expected {length} values, got {len(values)}')
    for i, v in enumerate(values):
        if not np.isfinite(v):
            raise ConfigError(f'{path}[{i}]: {v!r} is not a finite number')
        if minimum is not None and v < minimum:
            raise ConfigError(f'{path}[{i}]: {v!r} is out of range (must be >= {minimum})')


@dataclass(frozen=True)
class ProbeRunout:
    """Runout locked to the shaft angle, drawn per probe around nominal pp amplitudes."""

    peak_to_peak_m: tuple[float, ...] = field(default=(0.0, 0.0, 0.0, 0.0), metadata={
        'doc': 'nominal peak-to-peak runout of the orders 1X, 2X, ... (at most 8) [m]'})
    amplitude_spread: float = field(default=0.3, metadata=config_mod._spec(
        0.0, 1.0, doc='per probe and order, |R| = pp/2 (1 + s u), u uniform in [-1, 1] [-]'))

    def __post_init__(self):
        """Check the ranges and the amplitudes (finite, >= 0, at most 8 orders)."""
        config_mod.check_fields(self)
        if len(self.peak_to_peak_m) > N_HARMONICS_MAX:
            raise ConfigError(f'peak_to_peak_m: at most {N_HARMONICS_MAX} orders, got '
                              f'{len(self.peak_to_peak_m)}')
        _check_tuple(self.peak_to_peak_m, 'peak_to_peak_m', minimum=0.0)

    @property
    def is_zero(self) -> bool:
        """True when no runout is added."""
        return not any(self.peak_to_peak_m)


@dataclass(frozen=True)
class ProbeSensitivity:
    """Calibration error of each probe: a gain on its whole gap signal."""

    spread: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 0.5, doc='half-width s of the uniform gain error, g = 1 + s u [-] (0.03: +-3 %)'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)

    @property
    def is_zero(self) -> bool:
        """True when every gain is 1."""
        return self.spread == 0.0


@dataclass(frozen=True)
class ProbeNoise:
    """White plus 1/f noise of each probe (module docstring)."""

    white_rms_m: float = field(default=0.0, metadata=non_negative(
        'rms of the white part sigma_w [m] (at the sample rate)'))
    pink_corner_hz: float = field(default=1.0, metadata=non_negative(
        'corner f_c where the 1/f PSD equals the white PSD [Hz]; 0: white only'))
    pink_lowest_hz: float = field(default=1.0e-3, metadata=positive(
        'lowest relaxation corner f_lo: the 1/f PSD flattens below it [Hz]'))

    def __post_init__(self):
        """Check the ranges and that the 1/f band is not empty."""
        config_mod.check_fields(self)
        if self.pink_corner_hz > 0.0 and not self.pink_lowest_hz < self.pink_corner_hz:
            raise ConfigError(f'pink_lowest_hz: {self.pink_lowest_hz!r} must be below '
                              f'pink_corner_hz = {self.pink_corner_hz!r}')

    @property
    def is_zero(self) -> bool:
        """True when no noise is added."""
        return self.white_rms_m == 0.0

    def pink_corners_hz(self, sample_rate_hz: float) -> np.ndarray:
        """Corners f_j [Hz] of the relaxation processes that make up the 1/f part."""
        if self.pink_corner_hz == 0.0 or self.white_rms_m == 0.0:
            return np.zeros(0)
        top = min(PINK_TOP_FACTOR * self.pink_corner_hz, 0.25 * sample_rate_hz)
        n = int(np.floor(POLES_PER_DECADE * np.log10(top / self.pink_lowest_hz) + 1e-9)) + 1
        return self.pink_lowest_hz * 10.0 ** (np.arange(max(n, 0)) / POLES_PER_DECADE)

    def psd_m2_per_hz(self, freqs_hz, sample_rate_hz: float) -> np.ndarray:
        """Model one-sided PSD [m^2/Hz] of the generated noise: white + sum of Lorentzians."""
        f = np.asarray(freqs_hz, dtype=float)
        s_w = 2.0 * self.white_rms_m**2 / sample_rate_hz
        var = s_w * self.pink_corner_hz * np.log(10.0 ** (1.0 / POLES_PER_DECADE))
        lam = 2.0 * np.pi * self.pink_corners_hz(sample_rate_hz)
        w = 2.0 * np.pi * f[..., None]
        return s_w + np.sum(4.0 * var * lam / (lam**2 + w**2), axis=-1)


@dataclass(frozen=True)
class ShaftAsymmetry:
    """Non-breathing difference of the principal bending stiffnesses in some elements."""

    elements: tuple[int, ...] = field(default=(20,), metadata={
        'doc': 'asymmetric elements (1-based); element 20 carries the disk hub'})
    relative_difference: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 0.5, doc='d: the weak axis has second moment J0 (1 - d) [-]'))
    phase_rad: float = field(default=0.0, metadata={
        'doc': 'angle of the weak direction from the shaft reference mark [rad]'})

    def __post_init__(self):
        """Check the ranges and the element numbers (>= 1, distinct)."""
        config_mod.check_fields(self)
        if len(set(self.elements)) != len(self.elements):
            raise ConfigError(f'elements: {list(self.elements)} repeats an element')
        for i, e in enumerate(self.elements):
            if e < 1:
                raise ConfigError(f'elements[{i}]: {e} is not an element number (>= 1)')

    @property
    def is_zero(self) -> bool:
        """True when the shaft is axisymmetric."""
        return self.relative_difference == 0.0 or not self.elements


@dataclass(frozen=True)
class CouplingMisalignment:
    """1X and 2X forces of a misaligned coupling at one node."""

    node: int = field(default=1, metadata=config_mod._spec(
        1, None, doc='node of the coupling (1-based); 1 is the shaft end'))
    force_1x_n: tuple[float, ...] = field(default=(0.0, 0.0), metadata={
        'doc': 'amplitudes [A_x, A_y] of the 1X force [N]'})
    phase_1x_rad: tuple[float, ...] = field(default=(0.0, 0.0), metadata={
        'doc': 'phases [p_x, p_y] of the 1X force, F = A cos(phi + p) [rad]'})
    force_2x_n: tuple[float, ...] = field(default=(0.0, 0.0), metadata={
        'doc': 'amplitudes [A_x, A_y] of the 2X force [N]'})
    phase_2x_rad: tuple[float, ...] = field(default=(0.0, 0.0), metadata={
        'doc': 'phases [p_x, p_y] of the 2X force, F = A cos(2 phi + p) [rad]'})

    def __post_init__(self):
        """Check the node and that every vector has two finite entries (amplitudes >= 0)."""
        config_mod.check_fields(self)
        for name in ('force_1x_n', 'force_2x_n'):
            _check_tuple(getattr(self, name), name, 2, 0.0)
        for name in ('phase_1x_rad', 'phase_2x_rad'):
            _check_tuple(getattr(self, name), name, 2)

    @property
    def is_zero(self) -> bool:
        """True when no force is applied."""
        return not any(self.force_1x_n) and not any(self.force_2x_n)

    def phasors(self) -> np.ndarray:
        """(2, 2) complex F_k [N]: row k-1 = [F_x, F_y] of order k, force Re(F_k e^{i k phi})."""
        return np.array([np.asarray(self.force_1x_n) * np.exp(1j * np.asarray(self.phase_1x_rad)),
                         np.asarray(self.force_2x_n) * np.exp(1j * np.asarray(self.phase_2x_rad))])

    def force(self, angle_rad) -> np.ndarray:
        """Force [Fx, Fy] (n, 2) [N] at shaft angles phi (n,) [rad]."""
        phi = np.atleast_1d(np.asarray(angle_rad, dtype=float))
        f = self.phasors()
        return (np.real(np.exp(1j * phi)[:, None] * f[0])
                + np.real(np.exp(2j * phi)[:, None] * f[1]))


@dataclass(frozen=True)
class UnbalanceDrift:
    """Slow random walk of the disk unbalance's magnitude and phase (OU processes)."""

    magnitude_std: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 0.5, doc='stationary std of the relative magnitude change dm [-]'))
    phase_std_rad: float = field(default=0.0, metadata=config_mod._spec(
        0.0, np.pi, doc='stationary std of the phase change dp [rad]'))
    time_constant_s: float = field(default=300.0, metadata=positive(
        'correlation time T: correlation exp(-|tau| / T) [s]'))
    update_period_s: float = field(default=1.0, metadata=positive(
        'the OU process is drawn every update_period_s (a whole number of samples), a C1 '
        'quadratic B-spline in between [s]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)

    @property
    def is_zero(self) -> bool:
        """True when the unbalance is constant."""
        return self.magnitude_std == 0.0 and self.phase_std_rad == 0.0


@dataclass(frozen=True)
class SpeedJitter:
    """Random walk (OU) of the speed around the set speed."""

    relative_std: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 0.05, doc='stationary std of (Omega - Omega_set) / Omega_set [-]'))
    time_constant_s: float = field(default=20.0, metadata=positive(
        'correlation time T [s]'))
    update_period_s: float = field(default=0.1, metadata=positive(
        'the OU process is drawn every update_period_s (a whole number of samples), a C1 '
        'quadratic B-spline in between [s]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)

    @property
    def is_zero(self) -> bool:
        """True at constant speed."""
        return self.relative_std == 0.0


@dataclass(frozen=True)
class LoadProfile:
    """Slow random load of the driven machine: it moves the speed (slip) and the misalignment."""

    half_range: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 1.0, doc='the load is L0 + dL, |dL| <= half_range [fraction of rated torque, -]; '
                      '0: constant load'))
    mean: float = field(default=0.5, metadata=config_mod._spec(
        0.0, 1.0, exclusive_minimum=True, doc='mean load L0 [fraction of rated torque, -]; the '
                                              "rig's speed_hz is the speed at L0"))
    update_period_s: float = field(default=60.0, metadata=positive(
        'a new load set point, uniform in L0 +- half_range, every update_period_s (a whole '
        'number of samples), a C1 quadratic B-spline in between [s]'))
    rated_slip: float = field(default=0.04, metadata=config_mod._spec(
        0.0, 0.2, doc='induction-motor slip at rated torque s_rated: speed = sync (1 - s_rated '
                      'L) [-]; 0: the speed does not follow the load'))
    misalignment_torque_share: float = field(default=0.5, metadata=config_mod._spec(
        0.0, 1.0, doc='share of the misalignment forces (at L0) proportional to the torque: '
                      'F(t) = F (1 + share dL / L0) [-]'))

    def __post_init__(self):
        """Check the ranges and that the load stays >= 0."""
        config_mod.check_fields(self)
        if self.half_range > self.mean:
            raise ConfigError(f'half_range: {self.half_range!r} is above mean = '
                              f'{self.mean!r} (the load L0 - half_range must be >= 0)')

    @property
    def is_zero(self) -> bool:
        """True at constant load."""
        return self.half_range == 0.0

    @property
    def drives_speed(self) -> bool:
        """True when the load moves the speed."""
        return not self.is_zero and self.rated_slip > 0.0

    def speed_factor(self, dload) -> np.ndarray:
        """Omega / Omega_set [-] at load changes dL [-]: (1 - s (L0 + dL)) / (1 - s L0)."""
        s = self.rated_slip
        return (1.0 - s * (self.mean + np.asarray(dload, dtype=float))) / (1.0 - s * self.mean)

    def misalignment_factor(self, dload) -> np.ndarray:
        """Misalignment force / its value at L0 [-] at load changes dL [-]."""
        return 1.0 + self.misalignment_torque_share * np.asarray(dload, dtype=float) / self.mean


@dataclass(frozen=True)
class ProbeGainDrift:
    """Sensitivity of each probe following a temperature cycle (module docstring)."""

    amplitude: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 0.5, doc='largest relative gain change A over the cycle [-] (0.03: +-3 %)'))
    amplitude_spread: float = field(default=0.5, metadata=config_mod._spec(
        0.0, 1.0, doc='per probe A_p = A (1 - s u), u uniform in [0, 1] [-]'))
    period_s: float = field(default=14400.0, metadata=positive(
        'period P of the temperature cycle [s]'))
    lag_spread_rad: float = field(default=0.5 * np.pi, metadata=config_mod._spec(
        0.0, 2.0 * np.pi, doc='per probe phase lag behind the cycle, uniform in [0, '
                              'lag_spread_rad] [rad]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)

    @property
    def is_zero(self) -> bool:
        """True when the gains do not drift."""
        return self.amplitude == 0.0


@dataclass(frozen=True)
class ThermalBow:
    """A 1X force at the disk growing with a thermal time constant after start-up."""

    relative_force: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 1.0, doc='final bow force as a fraction r of the unbalance force m e Omega_set^2 '
                      '[-] (0.2: the 1X changes by up to 20 % at the set speed)'))
    phase_rad: float = field(default=0.0, metadata={
        'doc': "angle of the bow's force from the unbalance [rad]"})
    time_constant_s: float = field(default=600.0, metadata=positive(
        'thermal time constant tau: the bow is b (1 - exp(-t / tau)) [s]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)

    @property
    def is_zero(self) -> bool:
        """True without a bow."""
        return self.relative_force == 0.0

    def growth(self, t_s) -> np.ndarray:
        """Bow as a fraction of its final value, 1 - exp(-t / tau), at times t [s] [-]."""
        return -np.expm1(-np.asarray(t_s, dtype=float) / self.time_constant_s)


@dataclass(frozen=True)
class NuisanceSettings:
    """Every nuisance of the simulated rig; the default (all zero) is the ideal rig."""

    seed: int = field(default=0, metadata=config_mod._spec(
        0, None, doc='seed of the drawn runout, sensitivities and random processes [-]'))
    machine_seed: int = field(default=-1, metadata=config_mod._spec(
        -1, None, doc='seed of what belongs to the machine, not the run (runout vectors, '
                      'probe gains); -1: seed. Runs of one machine share it, so a baseline '
                      'learned on one run holds for the others'))
    runout: ProbeRunout = field(default_factory=ProbeRunout)
    sensitivity: ProbeSensitivity = field(default_factory=ProbeSensitivity)
    noise: ProbeNoise = field(default_factory=ProbeNoise)
    asymmetry: ShaftAsymmetry = field(default_factory=ShaftAsymmetry)
    misalignment: CouplingMisalignment = field(default_factory=CouplingMisalignment)
    unbalance_drift: UnbalanceDrift = field(default_factory=UnbalanceDrift)
    speed_jitter: SpeedJitter = field(default_factory=SpeedJitter)
    load: LoadProfile = field(default_factory=LoadProfile)
    gain_drift: ProbeGainDrift = field(default_factory=ProbeGainDrift)
    thermal_bow: ThermalBow = field(default_factory=ThermalBow)

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)

    @classmethod
    def from_config(cls, value, path=''):
        """
        Build from a YAML value: a preset name, or a mapping of fields over `preset`.

        ``nuisances: typical`` is the preset ('none', 'typical', 'severe' or 'plant'); ``{preset:
        typical, noise: {white_rms_m: 1e-6}}`` is the preset with those fields replaced (nested
        mappings merge key by key); a mapping without `preset` starts from 'none'. Unknown keys
        and bad values are ConfigError naming the key.
        """
        if isinstance(value, str):
            return preset(value, path)
        if not isinstance(value, dict):
            raise ConfigError(f'{path}: expected a preset name or a mapping, got '
                              f'{type(value).__name__}')
        value = dict(value)
        base = preset(value.pop('preset', 'none'), f'{path}.preset' if path else 'preset')
        return config_mod.from_dict(cls, config_mod.deep_merge(config_mod.to_dict(base), value),
                                    path)

    @property
    def probe_side_is_zero(self) -> bool:
        """True when runout, sensitivity, gain drift and noise are all off."""
        return (self.runout.is_zero and self.sensitivity.is_zero and self.noise.is_zero
                and self.gain_drift.is_zero)

    @property
    def is_zero(self) -> bool:
        """True for the ideal rig (no nuisance at all)."""
        return (self.probe_side_is_zero and self.asymmetry.is_zero and self.misalignment.is_zero
                and self.unbalance_drift.is_zero and self.speed_jitter.is_zero
                and self.load.is_zero and self.thermal_bow.is_zero)


TYPICAL_ASYMMETRY = 0.04  # relative stiffness difference d [-]: ~0.5 um pp 2X at the probes
SEVERE_ASYMMETRY = 0.16    # ~2 um pp

PRESETS = {
    'none': NuisanceSettings(),
    'typical': NuisanceSettings(
        runout=ProbeRunout(peak_to_peak_m=(3.0e-6, 1.5e-6, 0.5e-6, 0.3e-6),
                           amplitude_spread=0.3),
        sensitivity=ProbeSensitivity(spread=0.03),
        noise=ProbeNoise(white_rms_m=0.3e-6, pink_corner_hz=1.0, pink_lowest_hz=1.0e-3),
        asymmetry=ShaftAsymmetry(elements=(20,), relative_difference=TYPICAL_ASYMMETRY,
                                 phase_rad=0.7),
        misalignment=CouplingMisalignment(node=1, force_1x_n=(0.4, 0.4),
                                          phase_1x_rad=(0.3, 0.3 - 0.5 * np.pi),
                                          force_2x_n=(0.6, 0.6),
                                          phase_2x_rad=(1.1, 1.1 - 0.5 * np.pi)),
        unbalance_drift=UnbalanceDrift(magnitude_std=0.1, phase_std_rad=np.deg2rad(5.0),
                                       time_constant_s=300.0, update_period_s=1.0),
        speed_jitter=SpeedJitter(relative_std=1.0e-3, time_constant_s=20.0,
                                 update_period_s=0.1)),
    'severe': NuisanceSettings(
        runout=ProbeRunout(peak_to_peak_m=(9.0e-6, 4.5e-6, 1.5e-6, 0.9e-6),
                           amplitude_spread=0.3),
        sensitivity=ProbeSensitivity(spread=0.06),
        noise=ProbeNoise(white_rms_m=1.0e-6, pink_corner_hz=1.0, pink_lowest_hz=1.0e-3),
        asymmetry=ShaftAsymmetry(elements=(20,), relative_difference=SEVERE_ASYMMETRY,
                                 phase_rad=0.7),
        misalignment=CouplingMisalignment(node=1, force_1x_n=(1.2, 1.2),
                                          phase_1x_rad=(0.3, 0.3 - 0.5 * np.pi),
                                          force_2x_n=(1.8, 1.8),
                                          phase_2x_rad=(1.1, 1.1 - 0.5 * np.pi)),
        unbalance_drift=UnbalanceDrift(magnitude_std=0.2, phase_std_rad=np.deg2rad(10.0),
                                       time_constant_s=300.0, update_period_s=1.0),
        speed_jitter=SpeedJitter(relative_std=3.0e-3, time_constant_s=20.0,
                                 update_period_s=0.1)),
}


# `plant` (issue 22 item 6): typical, and the operating point moves (docs/nuisances.md)
PRESETS['plant'] = dataclasses.replace(
    PRESETS['typical'],
    load=LoadProfile(half_range=0.5, mean=0.5, update_period_s=60.0, rated_slip=0.04,
                     misalignment_torque_share=0.5),
    gain_drift=ProbeGainDrift(amplitude=0.03, amplitude_spread=0.5, period_s=4 * 3600.0,
                              lag_spread_rad=0.5 * np.pi),
    thermal_bow=ThermalBow(relative_force=0.2, phase_rad=2.0, time_constant_s=600.0))


def preset(name: str, path: str = 'nuisances') -> NuisanceSettings:
    """Return the preset `name` (a key of `PRESETS`), or a ConfigError naming it."""
    if name not in PRESETS:
        raise ConfigError(f'{path or "nuisances"}: unknown preset {name!r} (known: '
                          f'{", ".join(PRESETS)})')
    return PRESETS[name]


def streams(seed: int) -> list:
    """Return the N_STREAMS independent generators of `seed` (module docstring)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(N_STREAMS)]


class ProbeNoiseStream:
    """
    Streaming white plus 1/f noise of `n_channels` probes (module docstring).

    Parameters
    ----------
    noise : ProbeNoise
    sample_rate_hz : fs [Hz]
    rng : numpy.random.Generator, used for this stream only
    n_channels : number of probes 2P [-] (6: the paper rig's three pairs)

    """

    def __init__(self, noise: ProbeNoise, sample_rate_hz: float, rng, n_channels: int = 6):
        """Set the relaxation processes and draw their stationary initial states."""
        self.noise = noise
        self.sample_rate_hz = float(sample_rate_hz)
        self._rng = rng
        self.n_channels = int(n_channels)
        self.corners_hz = noise.pink_corners_hz(sample_rate_hz)
        s_w = 2.0 * noise.white_rms_m**2 / self.sample_rate_hz
        self.pole_std_m = np.sqrt(s_w * noise.pink_corner_hz
                                  * np.log(10.0 ** (1.0 / POLES_PER_DECADE)))
        self._a = np.exp(-2.0 * np.pi * self.corners_hz / self.sample_rate_hz)
        self._b = self.pole_std_m * np.sqrt(1.0 - self._a**2)
        x_prev = self.pole_std_m * rng.standard_normal((self.corners_hz.size, self.n_channels))
        self._zi = self._a[:, None] * x_prev  # lfilter state: a x_{k-1}

    def draw(self, n_samples: int) -> np.ndarray:
        """Return the next (n_samples, n_channels) noise samples [m]."""
        n_poles = self.corners_hz.size
        if n_samples <= 0:  # lfilter of an empty block would not return the state
            return np.zeros((0, self.n_channels))
        import scipy.signal   # here: 1.9 s of CPU to import, and only a 1/f noise needs it

        w = self._rng.standard_normal((int(n_samples), self.n_channels, n_poles + 1))
        out = self.noise.white_rms_m * w[:, :, n_poles]
        for j in range(n_poles):
            x, zf = scipy.signal.lfilter([self._b[j]], [1.0, -self._a[j]], w[:, :, j], axis=0,
                                         zi=self._zi[j][None, :])
            self._zi[j] = zf[0]
            out += x
        return out


class ProbeNuisances:
    """
    Runout, sensitivity and noise of the probes: the drawn truth and the streaming noise.

    Attributes
    ----------
    runout_m : (n_probes, K) complex R_pk [m]: probe p reads + sum_k Re(R_pk e^{i k phi})
    sensitivity : (n_probes,) gains g_p [-]
    gain_drift_amplitude : (n_probes,) A_p of the temperature cycle's gain drift [-]
    gain_drift_lag_rad : (n_probes,) lambda_p [rad]
    gain_drift_phase_rad : theta, the cycle's phase at t = 0 [rad]

    """

    def __init__(self, settings: NuisanceSettings, sample_rate_hz: float, n_probes: int = 6):
        """
        Draw the runout vectors and gains of `n_probes` = 2P probes; set up the noise stream.

        The default 6 is the paper rig's three pairs; the simulator passes its rig's 2P.
        """
        self.settings = settings
        rngs = streams(settings.seed)
        machine = rngs if settings.machine_seed < 0 else streams(settings.machine_seed)
        run = settings.runout
        pp = np.asarray(run.peak_to_peak_m, dtype=float)
        u = machine[STREAM_RUNOUT].uniform(-1.0, 1.0, (n_probes, pp.size))
        phase = machine[STREAM_RUNOUT].uniform(0.0, 2.0 * np.pi, (n_probes, pp.size))
        self.runout_m = 0.5 * pp * (1.0 + run.amplitude_spread * u) * np.exp(1j * phase)
        self.sensitivity = 1.0 + settings.sensitivity.spread * machine[
            STREAM_SENSITIVITY].uniform(-1.0, 1.0, n_probes)
        self.noise = ProbeNoiseStream(settings.noise, sample_rate_hz, rngs[STREAM_NOISE],
                                      n_probes)
        drift = settings.gain_drift
        u = machine[STREAM_GAIN_DRIFT].uniform(0.0, 1.0, (2, n_probes))
        self.gain_drift_amplitude = drift.amplitude * (1.0 - drift.amplitude_spread * u[0])
        self.gain_drift_lag_rad = drift.lag_spread_rad * u[1]
        self.gain_drift_phase_rad = float(rngs[STREAM_GAIN_DRIFT].uniform(0.0, 2.0 * np.pi))

    def gains(self, t_s) -> np.ndarray:
        """
        Gains (n, n_probes) [-] at times t (n,) [s] (module docstring).

        g_p (1 + A_p sin(2 pi t / P + theta - lambda_p)); without gain drift the constant g_p,
        shape (1, n_probes).
        """
        drift = self.settings.gain_drift
        if drift.is_zero:
            return self.sensitivity[None, :]
        arg = (2.0 * np.pi / drift.period_s * np.asarray(t_s, dtype=float)[:, None]
               + self.gain_drift_phase_rad - self.gain_drift_lag_rad)
        return self.sensitivity * (1.0 + self.gain_drift_amplitude * np.sin(arg))

    def runout(self, angle_rad) -> np.ndarray:
        """
        Runout reading (n, n_probes) [m] at true shaft angles phi (n,) [rad].

        einsum, not a BLAS product: BLAS rounds the rows of a product's remainder block
        differently, so a sample's runout would depend on where a streamed chunk ends.
        """
        phi = np.asarray(angle_rad, dtype=float)
        k = np.arange(1, self.runout_m.shape[1] + 1)
        return np.real(np.einsum('nk,pk->np', np.exp(1j * np.outer(phi, k)), self.runout_m))

    def measure(self, gap_m: np.ndarray, angle_rad, t_s=None) -> np.ndarray:
        """
        Return g_p(t) (gap + runout) (n, n_probes) [m] from the true gaps (n, n_probes) [m].

        t_s (n,) [s], the sample times, is needed with gain drift (`gains`).
        """
        out = gap_m
        if not self.settings.runout.is_zero:
            out = out + self.runout(angle_rad)
        if not self.settings.gain_drift.is_zero:
            out = out * self.gains(t_s)
        elif not self.settings.sensitivity.is_zero:
            out = out * self.sensitivity
        return out

    def describe(self) -> dict:
        """Return the drawn truth as a JSON-ready dict (runout vectors and gains per probe)."""
        k = np.arange(1, self.runout_m.shape[1] + 1)
        return {
            'runout': [{'order': int(kk), 'amplitude_m': abs(r).tolist(),
                        'phase_rad': np.angle(r).tolist(), 'real_m': r.real.tolist(),
                        'imag_m': r.imag.tolist()}
                       for kk, r in zip(k, self.runout_m.T)],
            'runout_convention': 'probe p reads + sum_k Re((real + i imag)[p] exp(i k phi)), '
                                 'phi the true shaft angle; amplitude = pp / 2',
            'sensitivity': self.sensitivity.tolist(),
            'sensitivity_convention': 'measured = gain[p](t) (gap + runout) + noise, gain = '
                                      'sensitivity[p] (1 + gain_drift_amplitude[p] sin(2 pi t '
                                      '/ period_s + gain_drift_phase_rad - '
                                      'gain_drift_lag_rad[p]))',
            'gain_drift_amplitude': self.gain_drift_amplitude.tolist(),
            'gain_drift_lag_rad': self.gain_drift_lag_rad.tolist(),
            'gain_drift_phase_rad': self.gain_drift_phase_rad,
            'gain_drift_period_s': self.settings.gain_drift.period_s,
            'noise_pink_corners_hz': self.noise.corners_hz.tolist(),
        }


def describe(settings: NuisanceSettings) -> dict:
    """Return the settings as a plain dict (for run_info)."""
    return config_mod.to_dict(settings)


class OrnsteinUhlenbeck:
    """
    Streaming Ornstein-Uhlenbeck processes sampled every `sample_period_s` (exact AR(1)).

    x_{k+1} = a x_k + std sqrt(1 - a^2) w_k, a = exp(-Ts / T), x_0 drawn from the stationary
    N(0, std^2); `draw(n)` returns x_{k+1}..x_{k+n} and keeps x_{k+n}. Draws (n, n_proc) normals
    per call, sample after sample.

    Parameters
    ----------
    std : (n_proc,) stationary standard deviations [unit of x]
    time_constant_s : correlation time T [s]
    sample_period_s : Ts [s]
    rng : numpy.random.Generator of this process only

    """

    def __init__(self, std, time_constant_s: float, sample_period_s: float, rng):
        """Draw the stationary initial value."""
        self.std = np.atleast_1d(np.asarray(std, dtype=float))
        self.a = float(np.exp(-sample_period_s / time_constant_s))
        self._b = self.std * np.sqrt(1.0 - self.a**2)
        self._rng = rng
        self.value = self.std * rng.standard_normal(self.std.size)

    def draw(self, n_samples: int) -> np.ndarray:
        """Return the next (n_samples, n_proc) values; the last becomes `value`."""
        n = int(n_samples)
        if n <= 0:
            return np.zeros((0, self.std.size))
        import scipy.signal   # here: costly to import, and only drifting nuisances need it

        w = self._rng.standard_normal((n, self.std.size)) * self._b
        x, _zf = scipy.signal.lfilter([1.0], [1.0, -self.a], w, axis=0,
                                      zi=(self.a * self.value)[None, :])
        self.value = x[-1].copy()
        return x


class UniformKnots:
    """
    Independent uniform draws in [-half_range, half_range]: the knots of a bounded process.

    The interface of `OrnsteinUhlenbeck` that `KnottedProcess` uses (`value`, `draw`): the
    quadratic B-spline of the knots stays inside their range (its weights are >= 0 and sum to
    1), so the smooth process is bounded by half_range exactly.
    """

    def __init__(self, half_range: float, rng):
        """Draw the first value."""
        self.half_range = float(half_range)
        self._rng = rng
        self.value = self.draw(1)[0]

    def draw(self, n_samples: int) -> np.ndarray:
        """Return the next (n_samples, 1) knots; the last becomes `value`."""
        x = self._rng.uniform(-self.half_range, self.half_range, (int(n_samples), 1))
        if len(x):
            self.value = x[-1].copy()
        return x


class AsymmetryStiffness:
    """
    Non-breathing stiffness loss of one asymmetric element (an 8-DOF integrator block).

    The element's loss in shaft-fixed axes is the crack construction with dJ_par = d J0 and
    dJ_perp = 0 (`crack.crack_stiffness` machinery); in fixed axes
    T(psi) kc8 T(psi)' = KA + cos 2psi KB + sin 2psi KC, psi = phi - phase, no breathing.
    """

    def __init__(self, model, element: int, relative_difference: float, phase_rad: float):
        """Build the element loss of `model` (core.model.assembly.RotorModel)."""
        from rotor_crack_monitor.core.model import elements as elements_mod
        from rotor_crack_monitor.core.rig import crack as crack_mod

        n_el = model.config.shaft.n_elements
        if not 1 <= element <= n_el:
            raise ConfigError(f'nuisances.asymmetry.elements: {element} is not on the shaft '
                              f'(elements 1..{n_el})')
        section, length = model.element_section(element), model.element_length(element)
        j0 = section.second_moment_m4
        kc12 = (elements_mod.shaft_element_stiffness(section, length)
                - elements_mod.shaft_element_stiffness(
                    section, length, second_moment_yz_m4=j0 * (1.0 - relative_difference)))
        lat8 = crack_mod.LATERAL_LOCAL
        kc8 = kc12[np.ix_(lat8, lat8)]
        self.kc8 = 0.5 * (kc8 + kc8.T)
        self.element = int(element)
        self.relative_difference = float(relative_difference)
        self.phase_rad = float(phase_rad)
        dofs = model.element_dofs(element)[lat8]
        self.lateral_index = np.searchsorted(model.lateral_dofs, dofs)
        self._crack = crack_mod.CrackStiffness(
            element=self.element, depth=0.0, phase_rad=self.phase_rad, route='asymmetry',
            loss_parallel_m4=j0 * relative_difference, loss_perpendicular_m4=0.0, kc12=kc12,
            kc8=self.kc8, dofs=dofs, lateral_index=self.lateral_index)
        # kc8 = V L V' has rank 2 (bending in one plane); T(psi) V = [V, J V] [cos I; sin I],
        # so the fixed-frame loss lives on the 4 columns [V, J V]: a rank-4 Woodbury block
        lam, vec = np.linalg.eigh(self.kc8)
        keep = np.abs(lam) > 1e-9 * np.abs(lam).max() if np.any(lam) else lam != 0.0
        v, lam = vec[:, keep], lam[keep]
        self.basis = np.hstack([v, crack_mod._J8 @ v])
        r = lam.size
        big, zero = np.diag(lam), np.zeros((r, r))
        self._terms = (0.5 * np.block([[big, zero], [zero, big]]),
                       0.5 * np.block([[big, zero], [zero, -big]]),
                       0.5 * np.block([[zero, big], [big, zero]]))

    @property
    def is_zero(self) -> bool:
        """True for a symmetric element."""
        return not np.any(self.kc8)

    def rotation_terms(self) -> tuple:
        """
        Return (KA, KB, KC), each (2r, 2r) [SI], on the columns of `basis` (8, 2r).

        basis (KA + cos 2psi KB + sin 2psi KC) basis' = T(psi) kc8 T(psi)' (tested).
        """
        return self._terms

    def weights(self, angle_rad) -> np.ndarray:
        """Return (1, cos 2psi, sin 2psi), shape (n, 3), at shaft angles phi [rad]."""
        psi = np.atleast_1d(np.asarray(angle_rad, dtype=float)) - self.phase_rad
        return np.stack([np.ones_like(psi), np.cos(2.0 * psi), np.sin(2.0 * psi)], axis=1)

    def loss(self, angle_rad: float) -> np.ndarray:
        """Return the stiffness loss [SI], (8, 8), in fixed axes at shaft angle phi [rad]."""
        return self._crack.rotated(angle_rad)


class KnottedProcess:
    """
    An `OrnsteinUhlenbeck` drawn every L = `samples_per_knot` samples, smooth in between.

    Sample j lies in knot interval K = j // L at u = (j - K L) / L; its value is the quadratic
    B-spline of the knots, (1 - u)^2 / 2 x_{K-1} + (1/2 + u - u^2) x_K + u^2 / 2 x_{K+1}: C1
    (continuous slope: no kinks to excite the lightly damped modes), bounded like the knots,
    and a function of j and the knots only. Knots x_{-1}, x_0, ... are drawn in order as the
    samples need them, so any split into blocks gives the same values.
    """

    def __init__(self, process: OrnsteinUhlenbeck, samples_per_knot: int):
        """Knot -1 is the process's stationary initial value; knots 0 and 1 are drawn."""
        self.process = process
        self.samples_per_knot = int(samples_per_knot)
        self._k = 0
        self._knots = [process.value.copy(), process.draw(1)[0], process.draw(1)[0]]

    def values(self, first: int, n_samples: int) -> np.ndarray:
        """Return the (n_samples, n_proc) values of samples first..first+n-1 (in order)."""
        length = self.samples_per_knot
        out = np.empty((int(n_samples), self._knots[0].size))
        j = first + np.arange(int(n_samples))
        knot = j // length
        for kk in np.unique(knot):
            if kk < self._k:
                raise ValueError('KnottedProcess.values: samples must be asked for in order')
            while self._k < kk:
                self._k += 1
                self._knots = [self._knots[1], self._knots[2], self.process.draw(1)[0]]
            rows = knot == kk
            u = ((j[rows] - kk * length) / length)[:, None]
            left, mid, right = self._knots
            out[rows] = (0.5 * (1.0 - u)**2 * left + (0.5 + u - u**2) * mid
                         + 0.5 * u**2 * right)
        return out
