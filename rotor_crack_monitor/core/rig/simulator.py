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

Speed: constant (the shaft angle is phi(t) = Omega t, unwrapped; `initial_angle_rad` is 0).
"""

import dataclasses
from dataclasses import dataclass
from dataclasses import field

import numpy as np

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import non_negative
from rotor_crack_monitor.core.model.config import positive
from rotor_crack_monitor.core.rig import crack as crack_mod
from rotor_crack_monitor.core.rig import harmonic
from rotor_crack_monitor.core.rig import integrate
from rotor_crack_monitor.core.rig import loads as loads_mod
from rotor_crack_monitor.core.rig import nuisances as nuisances_mod
from rotor_crack_monitor.core.rig.loads import AmbExcitation
from rotor_crack_monitor.core.rig.nuisances import NuisanceSettings
from rotor_crack_monitor.core.rig.records import RigRecord

STARTS = ('steady', 'static', 'rest')
_CHUNK_STEPS = 1 << 16  # bounds the per-step load arrays (~4 MB)


@dataclass(frozen=True)
class CrackSpec:
    """A breathing crack; depth 0 is the healthy rotor."""

    element: int = field(default=16, metadata={'doc': 'cracked element number (1-based)'})
    depth: float = field(default=0.4, metadata=config_mod._spec(
        0.0, crack_mod.MAX_DEPTH, doc='mu = a/(2R) [-] (0.4 is the paper\'s "40 % crack")'))
    phase_rad: float = field(default=0.0, metadata={
        'doc': 'crack phase [rad]: f = (1 - cos(phi - phase))/2, open at phi = phase + pi'})
    route: str = field(default=crack_mod.DEFAULT_ROUTE, metadata={
        'doc': "depth-to-stiffness route: 'mayes_davies', 'segment', 'mayes_davies_face'"})

    def __post_init__(self):
        """Check the route name and the element number's lower bound."""
        if self.route not in crack_mod.ROUTES:
            raise ConfigError(f'route: unknown {self.route!r} (known: '
                              f'{", ".join(crack_mod.ROUTES)})')
        if self.element < 1:
            raise ConfigError(f'element: {self.element} is not an element number (>= 1)')


@dataclass(frozen=True)
class SimulationSettings:
    """Integration, output and noise settings of the simulated rig."""

    integration_step_s: float = field(default=1.0e-4, metadata=positive('Newmark step dt [s]'))
    sample_rate_hz: float = field(default=1000.0, metadata=positive('output sample rate [Hz]'))
    noise_std_m: float = field(default=0.0, metadata=non_negative(
        'std of white noise added to each probe [m]'))
    seed: int = field(default=0, metadata=config_mod._spec(0, None, doc='noise seed (>= 0)'))
    start: str = field(default='steady', metadata={'doc': "'steady', 'static' or 'rest'"})
    harmonics: int = field(default=20, metadata=config_mod._spec(
        1, 200, doc='harmonic-balance orders kept for the steady start'))

    def __post_init__(self):
        """Check the start name and that the sample period is a whole number of steps."""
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


@dataclass(frozen=True)
class SimulationConfig:
    """The contents of config/simulation.yaml (section `simulation`)."""

    crack: CrackSpec = field(default_factory=CrackSpec)
    amb: AmbExcitation = field(default_factory=AmbExcitation)
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    nuisances: NuisanceSettings = field(default_factory=NuisanceSettings)


def default_simulation_path():
    """Return the path of the packaged config/simulation.yaml."""
    return config_mod.packaged_config_path('simulation.yaml')


def load_simulation(path=None) -> SimulationConfig:
    """Load the `simulation` section of a YAML file (config/simulation.yaml by default)."""
    return config_mod.load_section(SimulationConfig, 'simulation.yaml', 'simulation', path)


class RigSimulator:
    """
    Streaming simulation of the cracked rig at constant speed.

    Parameters
    ----------
    rig : core.model.config.RigConfig (node layout, speed_hz)
    crack : CrackSpec, or None / depth 0 for the healthy rotor
    amb : AmbExcitation (default off)
    settings : SimulationSettings
    speed_hz : running speed [Hz]; default rig.speed_hz
    nuisances : core.rig.nuisances.NuisanceSettings (default: none, the ideal rig)

    Attributes
    ----------
    model : core.model.assembly.RotorModel
    loads : core.rig.loads.RigLoads, the known loads (what the observers are given)
    crack_stiffness : core.rig.crack.CrackStiffness or None
    speed_rad_s : Omega [rad/s]
    decimation : integration steps per sample
    probe_nuisances : core.rig.nuisances.ProbeNuisances (drawn runout, gains, noise) or None
    sample_index : index k of the next sample advance() returns

    """

    def __init__(self, rig, crack: CrackSpec | None = None, amb: AmbExcitation | None = None,
                 settings: SimulationSettings | None = None, speed_hz: float | None = None,
                 nuisances: NuisanceSettings | None = None):
        """Build the model, the crack, the integrator and the initial state."""
        self.rig = rig if speed_hz is None else rig.with_speed(float(speed_hz))
        if not self.rig.speed_hz >= 0.0:
            raise ConfigError(f'speed_hz: {self.rig.speed_hz!r} must be >= 0')
        self.crack = crack if crack is not None else CrackSpec(depth=0.0)
        self.amb = amb if amb is not None else AmbExcitation()
        self.settings = settings if settings is not None else SimulationSettings()
        self.nuisances = nuisances if nuisances is not None else NuisanceSettings()
        n_el = self.rig.shaft.n_elements
        if not 1 <= self.crack.element <= n_el:
            raise ConfigError(f'crack.element: {self.crack.element} is not on the shaft '
                              f'(elements 1..{n_el})')
        self.model = build_model(self.rig)
        self.loads = loads_mod.RigLoads(self.model, self.amb)
        self.speed_rad_s = 2.0 * np.pi * self.rig.speed_hz
        self.decimation = self.settings.decimation
        self.step_s = self.settings.integration_step_s
        self.sample_period_s = self.decimation * self.step_s
        self.crack_stiffness = None
        if self.crack.depth > 0.0:
            self.crack_stiffness = crack_mod.crack_stiffness(
                self.model, self.crack.element, self.crack.depth, self.crack.phase_rad,
                self.crack.route)
        lat = self.model.lateral_dofs
        self._lat = lat
        pos = {int(d): i for i, d in enumerate(lat)}
        self._mass = self.model.mass[np.ix_(lat, lat)]
        self._damping = self.model.damping_at(self.speed_rad_s)[np.ix_(lat, lat)]
        self._stiffness = self.model.stiffness[np.ix_(lat, lat)]
        self.integrator = integrate.NewmarkIntegrator(self._mass, self._damping,
                                                      self._stiffness, self.step_s,
                                                      self.crack_stiffness)
        self._gravity = np.ascontiguousarray(self.loads.gravity[lat])
        self._point_index = np.array([pos[int(d)] for d in
                                      list(self.loads.disk_dofs) + list(self.loads.amb_dofs)])
        probes = self.model.probe_selection
        self._probe_index = np.array([pos[int(np.flatnonzero(row)[0])] for row in probes])
        self._rng = np.random.default_rng(self.settings.seed)
        self.probe_nuisances = None
        if not self.nuisances.probe_side_is_zero:
            self.probe_nuisances = nuisances_mod.ProbeNuisances(
                self.nuisances, self.settings.sample_rate_hz, self._probe_index.size)
        self._step = 0
        self.sample_index = 0
        self.q, self.v = self._initial_state()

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
        """Periodic steady state (harmonic balance) on the lateral DOFs, t = 0 at phi = 0."""
        return harmonic.rig_steady_state(self.model, self.loads, self.crack_stiffness,
                                         self.speed_rad_s, 0.0, self.settings.harmonics)

    @property
    def time_s(self) -> float:
        """Time of the next sample [s]."""
        return self._step * self.step_s

    def full_state(self) -> tuple:
        """Return the current (q, v) in the full DOF space, each (n_dof,); axial/torsion 0."""
        q = np.zeros(self.model.n_dof)
        v = np.zeros(self.model.n_dof)
        q[self._lat] = self.q
        v[self._lat] = self.v
        return q, v

    def shaft_angle(self, t_s) -> np.ndarray:
        """Shaft angle phi(t) = Omega t [rad] (unwrapped)."""
        return self.speed_rad_s * np.asarray(t_s, dtype=float)

    def known_forces(self, t_s) -> np.ndarray:
        """External loads F(t) (n, n_dof) [N] the rig applies (gravity, unbalance, AMB)."""
        return self.loads.total(t_s, self.shaft_angle(t_s), self.speed_rad_s)

    # -- streaming ----------------------------------------------------------------------------
    def _integrate(self, q, v, first_step: int, n_samples: int) -> np.ndarray:
        """Integrate (q, v) in place over n_samples samples from step first_step; probes (n, 6)."""
        steps = n_samples * self.decimation
        t = (first_step + np.arange(steps + 1)) * self.step_s
        phi = self.shaft_angle(t)
        point = np.hstack([self.loads.unbalance(phi, self.speed_rad_s), self.loads.amb_force(t)])
        return self.integrator.run(q, v, phi, self._point_index, point, self._gravity,
                                   self.decimation, self._probe_index)

    def warm_up(self) -> None:
        """
        Compile the integration kernel now (numba, cached on disk), leaving the state as it is.

        A live rig calls this before publishing: on a fresh install the first compile takes
        about a second, which would otherwise stall the first block.
        """
        self._integrate(self.q.copy(), self.v.copy(), self._step, 1)

    def advance(self, n_samples: int) -> RigRecord:
        """Return the next n_samples samples (a `RigRecord`) and advance the state."""
        n_samples = int(n_samples)
        if n_samples < 0:
            raise ValueError(f'n_samples must be >= 0, got {n_samples}')
        probes = np.zeros((n_samples, 6))
        per_chunk = max(1, _CHUNK_STEPS // self.decimation)
        done = 0
        while done < n_samples:
            m = min(per_chunk, n_samples - done)
            probes[done:done + m] = self._integrate(self.q, self.v, self._step, m)
            self._step += m * self.decimation
            done += m
        k = self.sample_index + np.arange(n_samples)
        t_s = (k * self.decimation) * self.step_s  # the integrator's own time grid
        angle = self.shaft_angle(t_s)
        pn = self.probe_nuisances
        if pn is not None:
            probes = pn.measure(probes, angle)
        if self.settings.noise_std_m > 0.0:
            probes += self._rng.normal(0.0, self.settings.noise_std_m, size=probes.shape)
        if pn is not None and not self.nuisances.noise.is_zero:
            probes += pn.noise.draw(n_samples)
        self.sample_index += n_samples
        return RigRecord(t_s=t_s, probes_m=probes, amb_force_n=self.loads.amb_force(t_s),
                         shaft_angle_rad=angle,
                         shaft_speed_rad_s=np.full(n_samples, self.speed_rad_s))


def simulate(rig, crack: CrackSpec | None, duration_s: float, amb: AmbExcitation | None = None,
             settings: SimulationSettings | None = None, speed_hz: float | None = None,
             nuisances: NuisanceSettings | None = None) -> RigRecord:
    """Simulate `duration_s` seconds (round(duration * fs) samples) in one record."""
    sim = RigSimulator(rig, crack, amb, settings, speed_hz, nuisances)
    n = int(round(duration_s * sim.settings.sample_rate_hz))
    if n < 1:
        raise ValueError(f'duration {duration_s!r} s gives no sample at '
                         f'{sim.settings.sample_rate_hz} Hz')
    return sim.advance(n)


def run_info(sim: RigSimulator) -> dict:
    """Describe a simulator's run as a JSON-ready dict (published on `/rig/info`)."""
    return {
        'source': 'rotor_crack_monitor simulated rig',
        'rig': config_mod.to_dict(sim.rig),
        'crack': dataclasses.asdict(sim.crack),
        'amb': config_mod.to_dict(sim.amb),
        'settings': dataclasses.asdict(sim.settings),
        'speed_hz': sim.rig.speed_hz,
        'nuisances': nuisances_mod.describe(sim.nuisances),
        'nuisance_truth': ({} if sim.probe_nuisances is None
                           else sim.probe_nuisances.describe()),
    }
