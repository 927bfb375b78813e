# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The crack monitor's settings (`config/monitor.yaml`, section `monitor`), in one module.

Each trade keeps the settings of its own parameters beside its code (the observer's, the
indicators', the localiser's, the schedule's); the two that belong to no single module (the
change against a baseline, the transients) and the whole `MonitorConfig` live here, so every
monitor module can import the configuration without importing another's code (no circle).
"""

from dataclasses import dataclass
from dataclasses import field

from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model import crackable
from rotor_crack_monitor.core.monitor.health import HealthSettings
from rotor_crack_monitor.core.monitor.indicators import DetectorSettings
from rotor_crack_monitor.core.monitor.indicators import IndicatorSettings
from rotor_crack_monitor.core.monitor.localise import LocaliserSettings
from rotor_crack_monitor.core.monitor.observer import AuxiliaryParams
from rotor_crack_monitor.core.monitor.observer import ObserverSettings
from rotor_crack_monitor.core.monitor.speed_grid import ScheduleSettings

NUISANCES = ('probe_gain', 'coupling')   # nuisance parameters of the change statistics
PROBE_MAP_SPEEDS = ('design', 'window')   # change.SpeedProbeMaps


@dataclass(frozen=True)
class ChangeSettings:
    """Learning the baseline and testing against it (`config/monitor.yaml`, `change:`)."""

    alarm_statistic: str = field(default='glr', metadata={
        'doc': "statistic the alarm is raised on: 'glr' (matched likelihood ratio, 2X/3X) or "
               "'hotelling' (2X..4X probe-coefficient change)"})
    min_windows_per_dimension: float = field(default=10.0, metadata=config_mod._spec(
        2.0, None, doc="independent calibration windows per dimension of one harmonic's "
                       'covariance (4P for P probe pairs: 12 on the paper rig) required [-]'))
    monte_carlo_draws: int = field(default=20000, metadata=config_mod._spec(
        1000, 10_000_000, doc='Monte Carlo draws of the null distribution for thresholds [-]'))
    seed: int = field(default=0, metadata=config_mod._spec(
        0, None, doc='seed of the threshold Monte Carlo [-]'))
    evidence_windows: int = field(default=10, metadata=config_mod._spec(
        1, 10000, doc='windows whose changes are averaged for the location [-] (1: each '
                      'window alone; 10 = 10 s at the default 1 s hop)'))
    gain_tracking_s: float = field(default=600.0, metadata=config_mod._spec(
        0.0, 1e7, doc='time constant of the probe gains tracked over the monitored windows, '
                      "whose named ones are said ('probe y3 gain +3.1 %') [s] (0: each "
                      "window's own estimate; a probe system's gain drifts over hours)"))
    nuisances: tuple[str, ...] = field(default=(), metadata={
        'doc': 'nuisance parameters the change statistics are made invariant to: '
               "'probe_gain' (one unknown gain per probe, the same at every harmonic: "
               "temperature drift of the probe systems), 'coupling' (an unknown 2X force "
               'Fx, Fy at coupling_node: misalignment that changes with load); empty: none '
               '(docs/baseline.md)'})
    coupling_node: int = field(default=1, metadata=config_mod._spec(
        1, None, doc="node (1-based) of the coupling whose 2X force the 'coupling' nuisance "
                     'leaves free [-] (node 1: the drive end of the paper rig)'))
    reference_speed_order: int = field(default=0, metadata=config_mod._spec(
        0, 2, doc="polynomial order in the window's speed of the learned reference [-]: 0 one "
                  'operating speed; 1 or 2 an envelope of steady speeds (calibrate on '
                  'healthy records over the speed range, docs/baseline.md)'))
    envelope_margin: float = field(default=0.001, metadata=config_mod._spec(
        0.0, 0.05, doc='windows up to this fraction of the baseline speed outside the speeds '
                       'it was learned at are judged; beyond, not judged (outside the '
                       "baseline's envelope) [-]"))
    probe_map_speed: str = field(default='design', metadata={
        'doc': "speed the bank's harmonics are mapped back to the probes at: 'design' (the "
               "observers' design speed) or 'window' (each window's mean speed: exact for "
               'runout at any speed, but measured worse than design on the plant preset, '
               'docs/baseline.md)'})

    def __post_init__(self):
        """Check the ranges, the statistic name and the nuisance names."""
        config_mod.check_fields(self)
        if self.alarm_statistic not in ('glr', 'hotelling'):
            raise config_mod.ConfigError(
                f'alarm_statistic: unknown {self.alarm_statistic!r} (known: glr, hotelling)')
        if self.probe_map_speed not in PROBE_MAP_SPEEDS:
            raise config_mod.ConfigError(
                f'probe_map_speed: unknown {self.probe_map_speed!r} (known: '
                f'{", ".join(PROBE_MAP_SPEEDS)})')
        object.__setattr__(self, 'nuisances', tuple(self.nuisances))
        for i, name in enumerate(self.nuisances):
            if name not in NUISANCES:
                raise config_mod.ConfigError(
                    f'nuisances[{i}]: unknown {name!r} (known: {", ".join(NUISANCES)})')
            if name in self.nuisances[:i]:
                raise config_mod.ConfigError(f'nuisances[{i}]: {name!r} is listed twice')


@dataclass(frozen=True)
class TransientSettings:
    """Learning and judging speed transients (`config/monitor.yaml`, `transient:`)."""

    min_passes: int = field(default=2, metadata=config_mod._spec(
        2, 1000, doc='healthy transients of the same profile a baseline needs [-]'))
    speed_resolution_hz: float = field(default=0.01, metadata=config_mod.positive(
        'window speeds this close share their probe map and predictions [Hz]'))
    threshold_speeds: int = field(default=12, metadata=config_mod._spec(
        1, 1000, doc='speeds over the learned range the thresholds are computed at [-]'))
    min_speed_span: float = field(default=0.05, metadata=config_mod._spec(
        0.0, 10.0, doc='relative speed span of a record above which calibrate learns a '
                       'transient baseline [-]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)


@dataclass(frozen=True)
class StreamSettings:
    """
    How the bank takes its input stream (`config/monitor.yaml`, `stream:`).

    One set for the live observers and every offline run (`core.monitor.stream.BankStream`).
    """

    speed_step_hz: float = field(default=1.0, metadata=config_mod._spec(
        1e-6, 1e6, doc='a change of the measured shaft speed between two consecutive samples '
                       'above this is a speed step: the observers restart at it [Hz]'))
    gap_factor: float = field(default=1.5, metadata=config_mod._spec(
        1.0, 1e6, exclusive_minimum=True, doc='a step between samples above this many sample '
                                              'periods is a gap: the observers restart [-]'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)


@dataclass(frozen=True)
class JudgeSettings:
    """
    How judged windows become the verdict (`config/monitor.yaml`, `judge:`).

    One set for the live localiser, `analyze`, `report`, `calibrate` and the benchmarks
    (`core.monitor.judge`): the same record gives the same verdict everywhere.
    """

    danger_windows: int = field(default=5, metadata=config_mod._spec(
        1, 1000, doc='consecutive detected windows that raise ERROR and publish the location '
                     '[-] (one window exceeds its threshold at the false-alarm rate)'))
    speed_tolerance: float = field(default=0.05, metadata=config_mod._spec(
        0.0, 10.0, doc='without a speed schedule: relative departure of the mean speed of a '
                       'window from the design speed beyond which it is not judged [-] (the '
                       'observers and the noise model are designed at one speed); with one, '
                       'windows outside schedule.speed_range_hz are not judged'))

    def __post_init__(self):
        """Check the fields' ranges."""
        config_mod.check_fields(self)


@dataclass(frozen=True)
class MonitorConfig:
    """The crack monitor's parameter sets (`config/monitor.yaml`, section `monitor`)."""

    observer: ObserverSettings = field(default_factory=ObserverSettings)
    auxiliary: AuxiliaryParams = field(default_factory=AuxiliaryParams)
    candidates: tuple[int, ...] = field(default=(), metadata={
        'doc': 'candidate node numbers (1-based); empty = the solid-section elements of '
               '`candidate_span` (core.model.crackable.crackable_elements)'})
    candidate_span: str = field(default='shaft', metadata={
        'doc': "with no candidates: 'shaft' (every solid element; the paper's 1..31) or "
               "'between_bearings'"})
    indicators: IndicatorSettings = field(default_factory=IndicatorSettings)
    detector: DetectorSettings = field(default_factory=DetectorSettings)
    localiser: LocaliserSettings = field(default_factory=LocaliserSettings)
    change: ChangeSettings = field(default_factory=ChangeSettings)
    schedule: ScheduleSettings = field(default_factory=ScheduleSettings)
    transient: TransientSettings = field(default_factory=TransientSettings)
    stream: StreamSettings = field(default_factory=StreamSettings)
    judge: JudgeSettings = field(default_factory=JudgeSettings)
    health: HealthSettings = field(default_factory=HealthSettings)

    def __post_init__(self):
        """Check the candidate span's name."""
        if self.candidate_span not in crackable.SPANS:
            raise config_mod.ConfigError(
                f'candidate_span: unknown {self.candidate_span!r} (known: '
                f'{", ".join(crackable.SPANS)})')


def monitor_candidates(monitor: MonitorConfig, rig) -> tuple[int, ...]:
    """Return the candidate nodes of `monitor` on `rig`: the listed ones, else the span's."""
    if monitor.candidates:
        return tuple(int(q) for q in monitor.candidates)
    return crackable.crackable_elements(rig, monitor.candidate_span)


def load_monitor(path=None) -> MonitorConfig:
    """Load the monitor configuration (strict; `ConfigError` names the key)."""
    return config_mod.load_section(MonitorConfig, 'monitor.yaml', 'monitor', path)
