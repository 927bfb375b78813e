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
    [0, 2 pi), drawn per probe and harmonic from the seed (the six probes' tracks are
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
"""

from dataclasses import dataclass
from dataclasses import field

import numpy as np
import scipy.signal

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import non_negative
from rotor_crack_monitor.core.model.config import positive

POLES_PER_DECADE = 3   # pink-noise relaxation processes per decade of frequency [-]
PINK_TOP_FACTOR = 10.0  # the highest pink corner is this times pink_corner_hz [-]
N_HARMONICS_MAX = 8    # runout orders 1X..8X at most [-]
# Independent random streams (SeedSequence.spawn order; append new ones at the end only)
STREAM_RUNOUT, STREAM_SENSITIVITY, STREAM_NOISE = range(3)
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
        """Check the amplitudes (finite, >= 0, at most 8 orders)."""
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
        """Check that the 1/f band is not empty."""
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
class NuisanceSettings:
    """Every nuisance of the simulated rig; the default (all zero) is the ideal rig."""

    seed: int = field(default=0, metadata=config_mod._spec(
        0, None, doc='seed of the drawn runout, sensitivities and random processes (>= 0)'))
    runout: ProbeRunout = field(default_factory=ProbeRunout)
    sensitivity: ProbeSensitivity = field(default_factory=ProbeSensitivity)
    noise: ProbeNoise = field(default_factory=ProbeNoise)

    @classmethod
    def from_config(cls, value, path=''):
        """
        Build from a YAML value: a preset name, or a mapping of fields over `preset`.

        ``nuisances: typical`` is the preset; ``{preset: typical, noise: {white_rms_m: 1e-6}}``
        is the preset with those fields replaced (nested mappings merge key by key); a mapping
        without `preset` starts from 'none'. Unknown keys and bad values are ConfigError
        naming the key.
        """
        if isinstance(value, str):
            return preset(value, path)
        if not isinstance(value, dict):
            raise ConfigError(f'{path}: expected a preset name or a mapping, got '
                              f'{type(value).__name__}')
        value = dict(value)
        base = preset(value.pop('preset', 'none'), f'{path}.preset' if path else 'preset')
        return config_mod.from_dict(cls, _merge(config_mod.to_dict(base), value), path)

    @property
    def probe_side_is_zero(self) -> bool:
        """True when runout, sensitivity and noise are all off."""
        return self.runout.is_zero and self.sensitivity.is_zero and self.noise.is_zero

    @property
    def is_zero(self) -> bool:
        """True for the ideal rig (no nuisance at all)."""
        return self.probe_side_is_zero


def _merge(base: dict, over: dict) -> dict:
    """Return `base` with `over` merged in (nested dicts key by key; unknown keys kept)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


PRESETS = {
    'none': NuisanceSettings(),
    'typical': NuisanceSettings(
        runout=ProbeRunout(peak_to_peak_m=(3.0e-6, 1.5e-6, 0.5e-6, 0.3e-6),
                           amplitude_spread=0.3),
        sensitivity=ProbeSensitivity(spread=0.03),
        noise=ProbeNoise(white_rms_m=0.3e-6, pink_corner_hz=1.0, pink_lowest_hz=1.0e-3)),
    'severe': NuisanceSettings(
        runout=ProbeRunout(peak_to_peak_m=(9.0e-6, 4.5e-6, 1.5e-6, 0.9e-6),
                           amplitude_spread=0.3),
        sensitivity=ProbeSensitivity(spread=0.06),
        noise=ProbeNoise(white_rms_m=1.0e-6, pink_corner_hz=1.0, pink_lowest_hz=1.0e-3)),
}


def preset(name: str, path: str = 'nuisances') -> NuisanceSettings:
    """Return the preset `name` ('none', 'typical', 'severe'), or a ConfigError naming it."""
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
    n_channels : number of probes [-]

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

    """

    def __init__(self, settings: NuisanceSettings, sample_rate_hz: float, n_probes: int = 6):
        """Draw the runout vectors and gains; set up the noise stream."""
        self.settings = settings
        rngs = streams(settings.seed)
        run = settings.runout
        pp = np.asarray(run.peak_to_peak_m, dtype=float)
        u = rngs[STREAM_RUNOUT].uniform(-1.0, 1.0, (n_probes, pp.size))
        phase = rngs[STREAM_RUNOUT].uniform(0.0, 2.0 * np.pi, (n_probes, pp.size))
        self.runout_m = 0.5 * pp * (1.0 + run.amplitude_spread * u) * np.exp(1j * phase)
        self.sensitivity = 1.0 + settings.sensitivity.spread * rngs[STREAM_SENSITIVITY].uniform(
            -1.0, 1.0, n_probes)
        self.noise = ProbeNoiseStream(settings.noise, sample_rate_hz, rngs[STREAM_NOISE],
                                      n_probes)

    def runout(self, angle_rad) -> np.ndarray:
        """Runout reading (n, n_probes) [m] at true shaft angles phi (n,) [rad]."""
        phi = np.asarray(angle_rad, dtype=float)
        k = np.arange(1, self.runout_m.shape[1] + 1)
        return np.real(np.exp(1j * np.outer(phi, k)) @ self.runout_m.T)

    def measure(self, gap_m: np.ndarray, angle_rad) -> np.ndarray:
        """Return g_p (gap + runout) (n, n_probes) [m] from the true gaps (n, n_probes) [m]."""
        out = gap_m
        if not self.settings.runout.is_zero:
            out = out + self.runout(angle_rad)
        if not self.settings.sensitivity.is_zero:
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
            'sensitivity_convention': 'measured = sensitivity[p] (gap + runout) + noise',
            'noise_pink_corners_hz': self.noise.corners_hz.tolist(),
        }


def describe(settings: NuisanceSettings) -> dict:
    """Return the settings as a plain dict (for run_info)."""
    return config_mod.to_dict(settings)
