# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The simulated rig: a streaming source of `RigRecord` blocks from the cracked rotor.

`RigSimulator` holds the state of the lateral subsystem (the only DOFs any load or the crack
acts on; `integrate.py`) and integrates it with Newmark at `integration_step_s`, recording the
outputs every `decimation` = 1 / (integration_step_s * sample_rate_hz) steps (an integer, or
a ConfigError). Sample k is the state at t_k = k / sample_rate_hz, k = 0, 1, ...; each call
of `advance(n)` returns the next n samples, so block-by-block equals one-shot (same
arithmetic, same noise draws).

Start (`SimulationSettings.start`): 'steady' (default) puts the rotor on its periodic steady
state at t = 0 (harmonic balance, `harmonic.py`, with the crack, gravity, unbalance and every
AMB tone), so no start-up transient pollutes the record (the remaining transient is the
O(dt^2) gap between the exact and the discrete steady state); 'static' starts from the
static deflection of K(phi0) under gravity at rest, 'rest' from zero.

Speed: constant (the shaft angle is phi(t) = Omega t, unwrapped; `initial_angle_rad` is 0),
unless a speed profile varies (`speed_profile.SpeedProfile`: a ramp or a CSV law) or the
speed-jitter nuisance is on. A varying profile is sampled at the output samples and linear
between them (its knots off the 1 ms grid are rounded to it, within a sample); the shaft angle
is the exact integral of that speed, the unbalance force is m e (Omega^2 and dOmega/dt
terms), the crack breathes on the angle, and the gyroscopic term Omega(t) G (the only speed
dependence of the damping, `RotorModel.damping_at`) follows the profiled speed. The banded
LU is refactorised when the speed has moved `SPEED_TOLERANCE_HZ` from the factorised
reference; the remainder is the integrator's second-order correction (`integrate.py`;
docs/speed_profile.md gives the measurements behind the tolerance). The steady start is the
periodic state at Omega(0) (the ramp's acceleration leaves a small start transient). A
constant profile is today's rig bit for bit. Nuisances (`nuisances.py`, default none = the ideal
rig bit for bit): probe runout, sensitivity, gain drift and noise act on the measured samples;
asymmetry (integrator blocks), misalignment (point forces, scaled by the load), unbalance
drift, thermal bow (a force added to the unbalance's), speed jitter and the load (the true angle
and speed, published on /rig/shaft) act on the rotor. The load's speed multiplies the profile's
set speed and takes the speed-profile path (G follows it, refactorised as for a profile).
Crack growth (`CrackGrowth`): the crack stiffness follows the depth, piecewise constant over
`interval_s`.
"""

import dataclasses
from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import positive
from rotor_crack_monitor.core.records import check_harmonics_sampled
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig import crack as crack_mod
from rotor_crack_monitor.core.rig import harmonic
from rotor_crack_monitor.core.rig import integrate
from rotor_crack_monitor.core.rig import loads as loads_mod
from rotor_crack_monitor.core.rig import nuisances as nuisances_mod
from rotor_crack_monitor.core.rig import speed_profile as profile_mod
from rotor_crack_monitor.core.rig.loads import AmbExcitation
from rotor_crack_monitor.core.rig.nuisances import NuisanceSettings

STARTS = ('steady', 'static', 'rest')
_CHUNK_STEPS = 1 << 16  # bounds the per-step load arrays (~4 MB)
# A varying speed refactorises the integrator when the set speed has moved this far from the
# factorised reference [Hz] (docs/speed_profile.md: the error is second order at any value;
# 0.5 Hz costs ~2 refactorisations per second of a 1 Hz/s run-up and adds < 1e-3 of the 1X
# amplitude to the discretisation error of dt = 1e-4 s)
SPEED_TOLERANCE_HZ = 5.0


@dataclass(frozen=True)
class CrackSpec:
    """A breathing crack; depth 0 is the healthy rotor."""

    element: int = field(default=16, metadata=config_mod._spec(
        1, None, doc='cracked element number (1-based; on the shaft: 1..n_elements)'))
    depth: float = field(default=0.4, metadata=config_mod._spec(
        0.0, crack_mod.MAX_DEPTH, doc='crack depth mu = a/(2R) [-]; 0 = healthy rotor (0.4 is '
                                      'the paper\'s "40 % crack")'))
    phase_rad: float = field(default=0.0, metadata={
        'doc': 'crack phase [rad]: f = (1 - cos(phi - phase))/2, open at phi = phase + pi'})
    route: str = field(default=crack_mod.DEFAULT_ROUTE, metadata={
        'doc': 'crack model: compliance (compliance-equivalent on both axes, checked '
               'against 3D elasticity; docs/crack_model.md)'})

    def __post_init__(self):
        """Check the ranges, the route name and the element number's lower bound."""
        config_mod.check_fields(self)
        try:
            crack_mod.check_route(self.route)
        except ValueError as exc:
            raise ConfigError(f'route: {exc}') from None
        if self.element < 1:
            raise ConfigError(f'element: {self.element} is not an element number (>= 1)')


@dataclass(frozen=True)
class SimulationSettings:
    """Integration, output and noise settings of the simulated rig."""

    integration_step_s: float = field(default=1.0e-4, metadata=positive('Newmark step dt [s]'))
    sample_rate_hz: float = field(default=1000.0, metadata=positive('output sample rate [Hz]'))
    noise_std_m: float = field(default=0.0, metadata=config_mod._spec(
        0.0, 1e-2, doc='std of white noise added to each probe [m]'))   # 10 mm: beyond any probe
    seed: int = field(default=0, metadata=config_mod._spec(
        0, 2**31 - 1, doc='seed of the white probe noise (noise_std_m) [-]'))
    start: str = field(default='steady', metadata={'doc': "'steady', 'static' or 'rest'"})
    harmonics: int = field(default=20, metadata=config_mod._spec(
        1, 200, doc='harmonic-balance orders kept for the steady start'))

    def __post_init__(self):
        """Check the ranges, the start name and that the sample period is whole steps."""
        config_mod.check_fields(self)
        if self.start not in STARTS:
            raise ConfigError(f'start: unknown {self.start!r} (known: {", ".join(STARTS)})')
        self.decimation  # noqa: B018 - raises ConfigError for a non-integer ratio

    @property
    def decimation(self) -> int:
        """Integration steps per output sample [-] (1 / (dt fs), an integer)."""
        ratio = 1.0 / (self.integration_step_s * self.sample_rate_hz)
        k = int(round(ratio))
        if k < 1 or abs(ratio - k) > 1e-9 * ratio:
            raise ConfigError(
                f'sample_rate_hz: {self.sample_rate_hz!r} Hz is not an integer fraction of '
                f'the integration rate 1/integration_step_s = {1.0 / self.integration_step_s!r}'
                f' Hz (ratio {ratio!r})')
        return k


def check_sample_rate(settings: SimulationSettings, max_speed_hz: float,
                      amb=None) -> None:
    """
    Raise ConfigError naming sample_rate_hz if the published samples alias the signals used.

    The shaft harmonics up to `HIGHEST_HARMONIC` x the highest speed `max_speed_hz` [Hz] of
    the run (`check_harmonics_sampled`) and the exciters' tones, which the observers read,
    must lie below the Nyquist frequency sample_rate_hz / 2. `amb` is an `AmbExcitation`, a
    sequence of them (one per exciter) or None.
    """
    check_harmonics_sampled(settings.sample_rate_hz, max_speed_hz)
    nyquist_hz = 0.5 * settings.sample_rate_hz
    waveforms = (amb,) if isinstance(amb, AmbExcitation) else tuple(amb or ())
    for tone in (t for w in waveforms for t in w.active_tones()):
        if not tone.frequency_hz < nyquist_hz:
            raise ConfigError(
                f'sample_rate_hz: {settings.sample_rate_hz:g} Hz puts the exciter tone at '
                f'{tone.frequency_hz:g} Hz at or above the Nyquist frequency {nyquist_hz:g} Hz')


@dataclass(frozen=True)
class SimulationConfig:
    """
    The contents of config/simulation.yaml (section `simulation`).

    `amb` is the waveform of the rig's first exciter (the paper's AMB); `exciters` gives the
    waveforms of further exciters by name; an exciter it does not name is off
    (`waveforms`, docs/rotor_description.md).
    """

    crack: CrackSpec = field(default_factory=CrackSpec)
    amb: AmbExcitation = field(default_factory=AmbExcitation)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    nuisances: NuisanceSettings = field(default_factory=NuisanceSettings)
    exciters: dict[str, AmbExcitation] = field(default_factory=dict, metadata={
        'doc': 'waveform of each further exciter, by its name in the rig; unnamed ones are off '
               '(the first exciter is `amb`)'})

    def waveforms(self, rig) -> tuple:
        """
        Return the `AmbExcitation` of each exciter of `rig`, one per force pair.

        The first exciter's is `amb`, exciter e > 1 has ``exciters[name]`` or is off; a rig
        without an exciter gets (`amb`,) (its force is zero). A name in `exciters` that is not
        one of the rig's further exciters is a ConfigError naming the key.
        """
        names = [e.name for e in rig.exciters]
        for name in self.exciters:
            if names and name == names[0]:
                raise ConfigError(f'exciters.{name}: {name!r} is the first exciter, whose '
                                  'waveform is `amb`')
            if name not in names:
                raise ConfigError(f'exciters.{name}: the rig has no exciter {name!r} '
                                  f'(exciters: {", ".join(names) or "none"})')
        return (self.amb,) + tuple(self.exciters.get(name, AmbExcitation())
                                   for name in names[1:])


@dataclass(frozen=True)
class CrackGrowth:
    """
    Linear growth of the crack depth from the CrackSpec depth at t = 0 to `final_depth`.

    The simulated stiffness is piecewise constant: on [i dt_g, (i + 1) dt_g) (dt_g =
    `interval_s`, a whole number of samples) the depth is the law at the interval's midpoint
    (clipped to `duration_s`), mu_0 + (final - mu_0) min(1, (i + 1/2) dt_g / duration); from
    `duration_s` on it is `final_depth`. `RigSimulator.depth_at` gives it for any time.
    """

    final_depth: float = field(metadata=config_mod._spec(
        0.0, crack_mod.MAX_DEPTH, doc='depth mu at t = duration_s [-]'))
    duration_s: float = field(metadata=positive('growth time [s] (the run length)'))
    interval_s: float = field(default=0.1, metadata=positive(
        'the stiffness is recomputed every interval_s [s]'))

    def __post_init__(self):
        """Check the final depth, the duration and the interval."""
        if not 0.0 <= self.final_depth <= crack_mod.MAX_DEPTH:
            raise ConfigError(f'crack_depth_final: {self.final_depth!r} is outside '
                              f'[0, {crack_mod.MAX_DEPTH}]')
        if not self.duration_s > 0.0:
            raise ConfigError(f'duration_s: crack growth needs a duration > 0 s, got '
                              f'{self.duration_s!r}')
        if not self.interval_s > 0.0:
            raise ConfigError(f'interval_s: {self.interval_s!r} must be > 0 s')
        config_mod.check_fields(self)   # after: the messages above name the rig parameter


def default_simulation_path():
    """Return the path of the packaged config/simulation.yaml."""
    return config_mod.packaged_config_path('simulation.yaml')


def load_simulation(path=None) -> SimulationConfig:
    """Load the `simulation` section of a YAML file (config/simulation.yaml by default)."""
    return config_mod.load_section(SimulationConfig, 'simulation.yaml', 'simulation', path)


class RigSimulator:
    """
    Streaming simulation of the cracked rig at a constant speed or along a speed profile.

    Parameters
    ----------
    rig : core.model.config.RigConfig (node layout, speed_hz)
    crack : CrackSpec, or None / depth 0 for the healthy rotor
    amb : AmbExcitation (the first exciter's; default off), or a sequence of them, one per
        exciter in config order (`SimulationConfig.waveforms`; `loads.exciter_waveforms`)
    settings : SimulationSettings
    speed_hz : running speed [Hz]; default rig.speed_hz
    nuisances : core.rig.nuisances.NuisanceSettings (default: none, the ideal rig)
    growth : CrackGrowth or None (constant depth)
    speed_profile : core.rig.speed_profile.SpeedProfile, a SPEC string or None: the set
        speed over time (not with `speed_hz`); None is the constant speed_hz

    Attributes
    ----------
    model : core.model.assembly.RotorModel
    loads : core.rig.loads.RigLoads, the known loads (what the observers are given)
    crack_stiffness : core.rig.crack.CrackStiffness or None
    speed_rad_s : Omega [rad/s] (of t = 0 with a speed profile)
    profile : core.rig.speed_profile.SpeedProfile (constant when none was given)
    refactorisations : integrator refactorisations so far for a varying speed [-]
    decimation : integration steps per sample
    probe_nuisances : core.rig.nuisances.ProbeNuisances (drawn runout, gains, noise) or None
    sample_index : index k of the next sample advance() returns

    """

    def __init__(self, rig, crack: CrackSpec | None = None, amb=None,
                 settings: SimulationSettings | None = None, speed_hz: float | None = None,
                 nuisances: NuisanceSettings | None = None, growth: CrackGrowth | None = None,
                 speed_profile=None):
        """Build the model, the crack, the nuisances, the integrator and the initial state."""
        if speed_profile is not None:
            if speed_hz is not None:
                raise ConfigError('speed_hz and speed_profile: give one of them (a constant '
                                  'speed is the profile of one number)')
            if not isinstance(speed_profile, profile_mod.SpeedProfile):
                speed_profile = profile_mod.SpeedProfile.parse(speed_profile)
            speed_hz = speed_profile.initial_speed_hz
        self.rig = rig if speed_hz is None else rig.with_speed(float(speed_hz))
        if not self.rig.speed_hz >= 0.0:
            raise ConfigError(f'speed_hz: {self.rig.speed_hz!r} must be >= 0')
        self.crack = crack if crack is not None else CrackSpec(depth=0.0)
        self.settings = settings if settings is not None else SimulationSettings()
        self.nuisances = nuisances if nuisances is not None else NuisanceSettings()
        n_el = self.rig.shaft.n_elements
        if not 1 <= self.crack.element <= n_el:
            raise ConfigError(f'crack.element: {self.crack.element} is not on the shaft '
                              f'(elements 1..{n_el})')
        self.model = build_model(self.rig)
        self.loads = loads_mod.RigLoads(self.model, amb)
        self.waveforms = self.loads.waveforms   # one per force pair, config order
        self.amb = self.loads.amb               # the first exciter's
        self.speed_rad_s = 2.0 * np.pi * self.rig.speed_hz
        self.profile = (speed_profile if speed_profile is not None
                        else profile_mod.SpeedProfile.constant(self.rig.speed_hz))
        load = self.nuisances.load
        # the set speed varies with a profile, or with the load (slip): the same path
        self._varying = not self.profile.is_constant or load.drives_speed
        if self._varying and self.rig.speed_dependent:
            # the integrator refactorises Dd + Omega G only; K and M of speed-dependent
            # supports would need the same (not built yet)
            raise ConfigError('a speed profile (or a load that moves the speed) on a rotor with '
                              'speed-dependent bearings or seals is not supported; run it at '
                              'constant speed')
        top = self.profile.range_rad_s[1] * (float(load.speed_factor(-load.half_range))
                                             if load.drives_speed else 1.0)
        check_sample_rate(self.settings, top / (2.0 * np.pi), self.waveforms)
        self.speed_tolerance_rad_s = 2.0 * np.pi * SPEED_TOLERANCE_HZ
        self._omega_ref = self.speed_rad_s  # the integrator's factorised speed [rad/s]
        self.refactorisations = 0
        self.decimation = self.settings.decimation
        self.step_s = self.settings.integration_step_s
        self.sample_period_s = self.decimation * self.step_s
        self.growth = growth
        self._growth_samples = 0
        if growth is not None:
            self._growth_samples = int(round(growth.interval_s * self.settings.sample_rate_hz))
            if self._growth_samples < 1 or abs(self._growth_samples - growth.interval_s
                                               * self.settings.sample_rate_hz) > 1e-6:
                raise ConfigError(f'growth.interval_s: {growth.interval_s!r} s is not a whole '
                                  f'number of sample periods')
        self.crack_stiffness = None
        self._depth_now = self.depth_at(0.0)
        if self._depth_now > 0.0 or growth is not None:
            self.crack_stiffness = crack_mod.crack_stiffness(
                self.model, self.crack.element, self._depth_now, self.crack.phase_rad,
                self.crack.route)
        nz = self.nuisances
        self.asymmetry = []
        if not nz.asymmetry.is_zero:
            self.asymmetry = [nuisances_mod.AsymmetryStiffness(
                self.model, e, nz.asymmetry.relative_difference, nz.asymmetry.phase_rad)
                for e in nz.asymmetry.elements]
        lat = self.model.lateral_dofs
        self._lat = lat
        pos = {int(d): i for i, d in enumerate(lat)}
        self._mass = self.model.mass[np.ix_(lat, lat)]
        self._damping = self.model.damping_at(self.speed_rad_s)[np.ix_(lat, lat)]
        self._stiffness = self.model.stiffness[np.ix_(lat, lat)]
        self.integrator = integrate.NewmarkIntegrator(
            self._mass, self._damping, self._stiffness, self.step_s, self.crack_stiffness,
            blocks=self.asymmetry, crack_varies=growth is not None,
            gyroscopic=self.model.gyroscopic[np.ix_(lat, lat)] if self._varying else None)
        self._gravity = np.ascontiguousarray(self.loads.gravity[lat])
        point_dofs = list(self.loads.point_dofs)
        if not nz.misalignment.is_zero:
            node = nz.misalignment.node
            if not 1 <= node <= self.model.n_nodes:
                raise ConfigError(f'nuisances.misalignment.node: {node} is not on the shaft '
                                  f'(nodes 1..{self.model.n_nodes})')
            point_dofs += list(np.flatnonzero(self.model.force_selection(node).any(axis=1)))
        self._point_index = np.array([pos[int(d)] for d in point_dofs])
        rngs = nuisances_mod.streams(nz.seed)
        ou = nuisances_mod.OrnsteinUhlenbeck
        self._drift = None
        if not nz.unbalance_drift.is_zero:
            drift = nz.unbalance_drift
            self._drift = self._knotted('unbalance_drift', drift.update_period_s, lambda: ou(
                [drift.magnitude_std, drift.phase_std_rad], drift.time_constant_s,
                drift.update_period_s, rngs[nuisances_mod.STREAM_DRIFT]))
        self._jitter = None
        if not nz.speed_jitter.is_zero:
            jit = nz.speed_jitter
            self._jitter = self._knotted('speed_jitter', jit.update_period_s, lambda: ou(
                [jit.relative_std], jit.time_constant_s, jit.update_period_s,
                rngs[nuisances_mod.STREAM_SPEED]))
        self._load = None
        if not nz.load.is_zero:
            self._load = self._knotted('load', nz.load.update_period_s, lambda: (
                nuisances_mod.UniformKnots(nz.load.half_range, rngs[nuisances_mod.STREAM_LOAD])))
        self._slow = (self._drift is not None or self._jitter is not None or self._varying
                      or self._load is not None)
        # state at the next sample: load change, true angle, speed, slope of the last interval
        self._load_k = self._load.values(0, 1)[0, 0] if self._load else 0.0
        self._angle_k = 0.0
        self._speed_k = float(self._set_speed_factor(self._load_k)) * self.speed_rad_s * (
            1.0 + (self._jitter.values(0, 1)[0, 0] if self._jitter else 0.0))
        self._slope_prev = 0.0
        self._drift_k = self._drift.values(0, 1)[0] if self._drift else np.zeros(2)
        # record the DOFs the probes read; a probe off the x or y axis reads a combination
        probes = self.model.probe_selection[:, lat]
        if np.array_equal(np.sort(probes, axis=1)[:, -1], np.ones(len(probes))) \
                and np.count_nonzero(probes) == len(probes):
            self._probe_index, self._probe_matrix = np.argmax(probes, axis=1), None
        else:
            self._probe_index = np.flatnonzero(np.any(probes != 0.0, axis=0))
            self._probe_matrix = probes[:, self._probe_index]
        self._rng = np.random.default_rng(self.settings.seed)
        self.probe_nuisances = None
        if not self.nuisances.probe_side_is_zero:
            self.probe_nuisances = nuisances_mod.ProbeNuisances(
                self.nuisances, self.settings.sample_rate_hz, len(probes))
        self._step = 0
        self.sample_index = 0
        self.q, self.v = self._initial_state()

    def _knotted(self, name, update_period_s, make_process):
        """Return the KnottedProcess of make_process() drawn every update_period_s [s]."""
        per = update_period_s / self.sample_period_s
        length = int(round(per))
        if length < 1 or abs(per - length) > 1e-6 * per:
            raise ConfigError(f'nuisances.{name}.update_period_s: {update_period_s!r} s is not '
                              f'a whole number of sample periods ({self.sample_period_s!r} s)')
        return nuisances_mod.KnottedProcess(make_process(), length)

    def _set_speed_factor(self, dload):
        """Set speed / the profile's at load changes dL [-] (1 unless the load drives it)."""
        load = self.nuisances.load
        return load.speed_factor(dload) if load.drives_speed else np.ones(np.shape(dload))

    # -- state --------------------------------------------------------------------------------
    def _initial_state(self):
        start = self.settings.start
        n = self._lat.size
        if start == 'rest':
            return np.zeros(n), np.zeros(n)
        if start == 'static':
            k0 = self.integrator.stiffness_at(0.0)
            return np.ascontiguousarray(np.linalg.solve(k0, self._gravity)), np.zeros(n)
        ss = self.steady_state()
        return (np.ascontiguousarray(ss.displacement([0.0])[0]),
                np.ascontiguousarray(ss.velocity([0.0])[0]))

    def steady_state(self) -> harmonic.SteadyState:
        """
        Periodic steady state (harmonic balance) on the lateral DOFs, t = 0 at phi = 0.

        With nuisances: the asymmetry and the misalignment forces (at the load of t = 0) are in
        it, the unbalance has its drifted magnitude and phase of t = 0 and the speed is the true
        speed of t = 0 (the gyroscopic matrix at the set speed, with the load's factor, as in
        the integration). The thermal bow starts at 0.
        """
        nz = self.nuisances
        if nz.is_zero:
            return harmonic.rig_steady_state(self.model, self.loads, self.crack_stiffness,
                                             self.speed_rad_s, 0.0, self.settings.harmonics)
        forcing = {}
        if not nz.misalignment.is_zero:
            f = nz.misalignment.phasors() * (nz.load.misalignment_factor(self._load_k)
                                             if self._load is not None else 1.0)
            x, y = np.flatnonzero(self.model.force_selection(nz.misalignment.node).any(axis=1))
            for k in (1, 2):
                vec = np.zeros(self.model.n_dof, dtype=complex)
                vec[[x, y]] = f[k - 1]
                forcing[k] = vec
        dm, dp = self._drift_k if self._drift is not None else (0.0, 0.0)
        return harmonic.rig_steady_state(
            self.model, self.loads, self.crack_stiffness, self._speed_k, 0.0,
            self.settings.harmonics, blocks=self.asymmetry,
            unbalance_factor=(1.0 + dm) * np.exp(1j * dp), extra_forcing=forcing,
            damping_speed_rad_s=self.speed_rad_s * float(self._set_speed_factor(self._load_k)))

    def depth_at(self, t_s) -> np.ndarray | float:
        """Crack depth mu [-] simulated at time(s) t [s] (`CrackGrowth`; constant without)."""
        t = np.asarray(t_s, dtype=float)
        g = self.growth
        if g is None:
            out = np.full(t.shape, float(self.crack.depth))
        else:
            period = self._growth_samples / self.settings.sample_rate_hz
            i = np.floor(t / period + 1e-9)
            frac = np.minimum(1.0, (i + 0.5) * period / g.duration_s)
            out = self.crack.depth + (g.final_depth - self.crack.depth) * frac
            out = np.where(t >= g.duration_s - 1e-9, g.final_depth, out)
        return float(out) if out.ndim == 0 else out

    @property
    def time_s(self) -> float:
        """Time of the next sample [s]."""
        return self._step * self.step_s

    def shaft_angle(self, t_s) -> np.ndarray:
        """
        Shaft angle phi(t) [rad] (unwrapped) of the profile's set speed (no jitter, no load).

        Omega t at a constant speed; the exact integral of a varying profile (which equals the
        simulated angle when the profile's knots are on the sample grid).
        """
        if not self.profile.is_constant:
            return self.profile.angle(t_s)
        return self.speed_rad_s * np.asarray(t_s, dtype=float)

    def known_forces(self, t_s) -> np.ndarray:
        """Known loads F(t) (n, n_dof) [N] (gravity, unbalance, AMB) at the profile's speed."""
        if not self.profile.is_constant:
            return self.loads.total(t_s, self.shaft_angle(t_s), self.profile.speed(t_s),
                                    self.profile.acceleration(t_s))
        return self.loads.total(t_s, self.shaft_angle(t_s), self.speed_rad_s)

    # -- streaming ----------------------------------------------------------------------------
    def _slow_samples(self, n_samples: int) -> dict:
        """
        Draw the slow processes of the next n_samples sample intervals and advance their state.

        Returns arrays on the sample nodes k..k+n (n + 1 rows): 'angle', 'speed' (true),
        'set' (the set speed: the profile's times the load's factor, which the gyroscopic term
        follows) [rad/s], 'drift' (n + 1, 2), 'load' the load change dL [-] and 'slope' (n,)
        the speed slope of each interval [rad/s^2].
        """
        n = n_samples
        first = self.sample_index_of_step(self._step) + 1
        speed = np.full(n + 1, self._speed_k)
        load = np.full(n + 1, self._load_k)
        if self._load is not None:
            load[1:] = self._load.values(first, n)[:, 0]
        base = self.speed_rad_s
        set_speed = None
        if self._varying:
            t_nodes = ((first - 1 + np.arange(n + 1)) * self.decimation) * self.step_s
            set_speed = self.profile.speed(t_nodes) * self._set_speed_factor(load)
            base = set_speed[1:]
            speed[1:] = base
        if self._jitter is not None:
            speed[1:] = base * (1.0 + self._jitter.values(first, n)[:, 0])
        ts = self.sample_period_s
        incr = 0.5 * ts * (speed[:-1] + speed[1:])
        angle = np.add.accumulate(np.concatenate([[self._angle_k], incr]))
        drift = np.tile(self._drift_k, (n + 1, 1))
        if self._drift is not None:
            drift[1:] = self._drift.values(first, n)
        slope = (speed[1:] - speed[:-1]) / ts
        self._angle_k, self._speed_k, self._drift_k = angle[-1], speed[-1], drift[-1].copy()
        self._load_k = load[-1]
        return {'angle': angle, 'speed': speed, 'set': set_speed, 'drift': drift,
                'load': load, 'slope': slope}

    def sample_index_of_step(self, step: int) -> int:
        """Return the sample index k of integration step `step` (a multiple of decimation)."""
        return int(step) // self.decimation

    def _step_loads(self, slow: dict, n_samples: int):
        """
        Return the true angle, speed, speed slope, drift (dm, dp) on every step node.

        And the set speed (linear between samples) on them, or None at a constant set speed,
        and the load change dL (linear between samples).
        """
        decim = self.decimation
        j = np.arange(n_samples * decim + 1)
        i = np.minimum(j // decim, n_samples - 1)
        tau = (j - i * decim) * self.step_s
        at_sample = (j % decim) == 0
        speed0 = slow['speed'][i]
        slope = slow['slope'][i]
        angle = slow['angle'][i] + speed0 * tau + 0.5 * slope * tau**2
        speed = speed0 + slope * tau
        angle[at_sample] = slow['angle'][j[at_sample] // decim]
        speed[at_sample] = slow['speed'][j[at_sample] // decim]
        accel = slope.copy()  # at a sample time: the slope of the interval ending there
        accel[0] = self._slope_prev
        accel[at_sample & (j > 0)] = slow['slope'][j[at_sample & (j > 0)] // decim - 1]
        frac = (tau / self.sample_period_s)[:, None]
        nodes = np.column_stack([slow['drift'], slow['load']])
        drift = nodes[i] + (nodes[i + 1] - nodes[i]) * frac
        drift[at_sample] = nodes[j[at_sample] // decim]
        drift, load = drift[:, :2], drift[:, 2]
        self._slope_prev = slow['slope'][-1]
        set_speed = None
        if slow['set'] is not None:
            ref = slow['set']
            set_speed = ref[i] + (ref[i + 1] - ref[i]) * frac[:, 0]
            set_speed[at_sample] = ref[j[at_sample] // decim]
        return angle, speed, accel, drift, set_speed, load

    def _integrate(self, q, v, first_step: int, n_samples: int) -> tuple:
        """
        Integrate (q, v) in place over n_samples samples from step first_step.

        Returns (probes (n, 2P) [m], true angle (n,) [rad], true speed (n,) [rad/s]) at the
        samples.
        """
        steps = n_samples * self.decimation
        t = (first_step + np.arange(steps + 1)) * self.step_s
        nz = self.nuisances
        load = None
        if not self._slow:
            phi = self.shaft_angle(t)
            unb = self.loads.unbalance(phi, self.speed_rad_s)
            speed_s = np.full(n_samples, self.speed_rad_s)
        else:
            slow = self._slow_samples(n_samples)
            phi, speed, accel, drift, set_speed, load = self._step_loads(slow, n_samples)
            me = self.model.unbalance_mass_eccentricity_kg_m * (1.0 + drift[:, 0])
            ph = phi + self.model.unbalance_phase_rad + drift[:, 1]
            cos, sin = np.cos(ph), np.sin(ph)
            w2 = speed**2
            unb = np.stack([me * (w2 * cos - accel * sin), me * (w2 * sin + accel * cos)], axis=1)
            speed_s = slow['speed'][:-1]
        if not nz.thermal_bow.is_zero:
            unb = unb + self._bow_force(t, phi)
        parts = [self.loads.point_loads(unb, self.loads.amb_force(t))]
        if not nz.misalignment.is_zero:
            mis = nz.misalignment.force(phi)
            if self._load is not None:
                mis = mis * nz.load.misalignment_factor(load)[:, None]
            parts.append(mis)
        point = np.hstack(parts)
        if self._slow and set_speed is not None:
            probes = self._run_varying(q, v, phi, point, set_speed)
        else:
            probes = self.integrator.run(q, v, phi, self._point_index, point, self._gravity,
                                         self.decimation, self._probe_index)
        return self._read_probes(probes), phi[:-1:self.decimation], speed_s

    def _bow_force(self, t_s, angle_rad) -> np.ndarray:
        """
        Thermal bow force [Fx, Fy] (n, 2) [N] at the disk at times t (n,) [s], angles phi [rad].

        r m e Omega_set^2 (1 - exp(-t / tau)) [cos, sin](phi + unbalance phase + bow phase),
        Omega_set the set speed of t = 0: the bow's elastic force does not change with speed.
        """
        bow = self.nuisances.thermal_bow
        amp = (bow.relative_force * self.model.unbalance_mass_eccentricity_kg_m
               * self.speed_rad_s**2 * bow.growth(t_s))
        ang = np.asarray(angle_rad) + self.model.unbalance_phase_rad + bow.phase_rad
        return amp[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)

    def _run_varying(self, q, v, phi, point, set_speed) -> np.ndarray:
        """
        Integrate at a varying set speed, refactorising between samples when it leaves the band.

        phi (n_steps + 1,) [rad], point (n_steps + 1, k) [N] and set_speed (n_steps + 1,)
        [rad/s] are on the step nodes; returns the (n_steps // decimation, 2P) probes [m]. A
        segment runs while |Omega_set - Omega_ref| <= tolerance (at least one sample); the
        next one starts refactorised at the set speed of its first node.
        """
        decim = self.decimation
        steps = phi.shape[0] - 1
        tol = self.speed_tolerance_rad_s
        parts = []
        s = 0
        while s < steps:
            if abs(set_speed[s] - self._omega_ref) > tol:
                self._set_reference(float(set_speed[s]))
            beyond = np.flatnonzero(np.abs(set_speed[s + 1:] - self._omega_ref) > tol)
            e = steps if beyond.size == 0 else s + max(1, (int(beyond[0]) + 1) // decim) * decim
            parts.append(self.integrator.run(
                q, v, phi[s:e + 1], self._point_index, point[s:e + 1], self._gravity, decim,
                self._probe_index, speed_offsets=set_speed[s:e + 1] - self._omega_ref))
            s = e
        return np.concatenate(parts) if parts else np.zeros((0, self._probe_index.size))

    def _read_probes(self, recorded: np.ndarray) -> np.ndarray:
        """
        Probe signals (n, 2P) [m] of P probe pairs from the recorded DOFs (n, k) (`_probe_index`).

        einsum, not a BLAS product, so each row rounds alike wherever a streamed chunk ends.
        """
        if self._probe_matrix is None:
            return recorded
        return np.einsum('nk,pk->np', recorded, self._probe_matrix)

    def _set_reference(self, speed_rad_s: float) -> None:
        """Refactorise the integrator at the set speed Omega_ref [rad/s] (D = Dd + Omega G)."""
        self._omega_ref = speed_rad_s
        self.integrator.set_damping(self.model.damping_at(speed_rad_s)[np.ix_(self._lat,
                                                                              self._lat)])
        self.refactorisations += 1

    def _update_crack(self) -> None:
        """Set the crack stiffness of the growth interval that starts at the next sample."""
        depth = self.depth_at(self.time_s)
        if depth != self._depth_now:
            self._depth_now = depth
            self.crack_stiffness = crack_mod.crack_stiffness(
                self.model, self.crack.element, depth, self.crack.phase_rad, self.crack.route)
            self.integrator.set_crack(self.crack_stiffness)

    def warm_up(self) -> None:
        """
        Compile the integration kernel now (numba, cached on disk), leaving the state as it is.

        A live rig calls this before publishing: on a fresh install the first compile takes
        about a second, which would otherwise stall the first block.
        """
        integ = self.integrator
        integ.run(self.q.copy(), self.v.copy(), np.zeros(self.decimation + 1),
                  self._point_index, np.zeros((self.decimation + 1, self._point_index.size)),
                  self._gravity, self.decimation, self._probe_index)

    def advance(self, n_samples: int) -> RigRecord:
        """Return the next n_samples samples (a `RigRecord`) and advance the state."""
        n_samples = int(n_samples)
        if n_samples < 0:
            raise ValueError(f'n_samples must be >= 0, got {n_samples}')
        probes = np.zeros((n_samples, self.rig.n_probes))
        angle = np.zeros(n_samples)
        speed = np.zeros(n_samples)
        per_chunk = max(1, _CHUNK_STEPS // self.decimation)
        done = 0
        while done < n_samples:
            m = min(per_chunk, n_samples - done)
            if self.growth is not None:  # the depth is constant within a growth interval
                self._update_crack()
                k_next = self.sample_index + done
                m = min(m, self._growth_samples - k_next % self._growth_samples)
            rows = slice(done, done + m)
            probes[rows], angle[rows], speed[rows] = self._integrate(self.q, self.v,
                                                                     self._step, m)
            self._step += m * self.decimation
            done += m
        k = self.sample_index + np.arange(n_samples)
        t_s = (k * self.decimation) * self.step_s  # the integrator's own time grid
        pn = self.probe_nuisances
        if pn is not None:
            probes = pn.measure(probes, angle, t_s)
        if self.settings.noise_std_m > 0.0:
            probes += self._rng.normal(0.0, self.settings.noise_std_m, size=probes.shape)
        if pn is not None and not self.nuisances.noise.is_zero:
            probes += pn.noise.draw(n_samples)
        self.sample_index += n_samples
        return RigRecord(t_s=t_s, probes_m=probes, amb_force_n=self.loads.amb_force(t_s),
                         shaft_angle_rad=angle, shaft_speed_rad_s=speed)


def simulate(rig, crack: CrackSpec | None, duration_s: float, amb=None,
             settings: SimulationSettings | None = None, speed_hz: float | None = None,
             nuisances: NuisanceSettings | None = None,
             growth: CrackGrowth | None = None, speed_profile=None) -> RigRecord:
    """Simulate `duration_s` seconds (round(duration * fs) samples) in one record."""
    sim = RigSimulator(rig, crack, amb, settings, speed_hz, nuisances, growth, speed_profile)
    n = int(round(duration_s * sim.settings.sample_rate_hz))
    if n < 1:
        raise ValueError(f'duration {duration_s!r} s gives no sample at '
                         f'{sim.settings.sample_rate_hz} Hz')
    return sim.advance(n)


def run_info(sim: RigSimulator, monitor_config=None) -> dict:
    """
    Describe a simulator's run as a JSON-ready dict (published on `/rig/info`).

    :param monitor_config: the monitor settings the rig file names
        (`config.rig_monitor_config`), carried so that `analyze`, `calibrate` and `report`
        of the bag use them (api.py); left out when None.
    """
    return {
        **({config_mod.MONITOR_CONFIG_KEY: monitor_config} if monitor_config else {}),
        'source': 'rotor_crack_monitor simulated rig',
        'rig': config_mod.to_dict(sim.rig),
        'crack': dataclasses.asdict(sim.crack),
        'amb': config_mod.to_dict(sim.amb),
        # several exciters: every one's waveform, by name (the first's is also 'amb')
        **({'exciter_waveforms': {e.name: config_mod.to_dict(w)
                                  for e, w in zip(sim.rig.exciters, sim.waveforms)}}
           if len(sim.rig.exciters) > 1 else {}),
        'settings': dataclasses.asdict(sim.settings),
        'speed_hz': sim.rig.speed_hz,
        'speed_profile': sim.profile.describe(),
        'nuisances': nuisances_mod.describe(sim.nuisances),
        'nuisance_truth': ({} if sim.probe_nuisances is None
                           else sim.probe_nuisances.describe()),
        'crack_growth': None if sim.growth is None else {
            **dataclasses.asdict(sim.growth), 'initial_depth': sim.crack.depth,
            'law': 'depth(t) = initial + (final - initial) min(1, (floor(t / interval) + 1/2) '
                   'interval / duration) for t < duration, final after; piecewise constant '
                   'over each interval'},
    }
