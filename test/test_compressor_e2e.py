# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The compressor offline: sample-rate checks, candidate set, observer bank (issue 13)."""

import math
from pathlib import Path

import pytest

from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.crackable import crackable_elements
from rotor_crack_monitor.core.rig import simulator as rig
from rotor_crack_monitor.core.rig.loads import AmbExcitation

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.fixture(scope='module')
def compressor():
    return load_rig(CONFIG / 'compressor.yaml')


def test_1khz_sampling_of_the_compressor_is_refused_naming_the_rate(compressor):
    # 4X of 900 rad/s = 4 * 900 / (2 pi) = 572.96 Hz > 500 Hz Nyquist of 1 kHz sampling
    four_x = 4 * 900.0 / (2 * math.pi)
    with pytest.raises(ConfigError, match=r'sample_rate_hz: 1000 Hz .*572\.9\d* Hz.*500 Hz'):
        rig.RigSimulator(compressor, rig.CrackSpec(element=28, depth=0.0),
                         settings=rig.SimulationSettings(integration_step_s=1e-4,
                                                         sample_rate_hz=1000.0))
    # 1250 Hz (> 2 x 572.96 Hz) passes, 1100 Hz does not
    speed_hz = 900.0 / (2 * math.pi)
    rig.check_sample_rate(rig.SimulationSettings(integration_step_s=1e-4 / 1.25,
                                                 sample_rate_hz=1250.0), speed_hz)
    assert 1100.0 < 2 * four_x < 1250.0
    with pytest.raises(ConfigError, match='sample_rate_hz: 1100 Hz'):
        rig.check_sample_rate(rig.SimulationSettings(integration_step_s=1.0 / 11000.0,
                                                     sample_rate_hz=1100.0), speed_hz)


def test_an_exciter_tone_above_nyquist_is_refused():
    settings = rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=1000.0)
    with pytest.raises(ConfigError, match='exciter tone at 600 Hz'):
        rig.check_sample_rate(settings, 27.0, AmbExcitation(waveform='sine',
                                                            frequency_hz=600.0))


def test_candidates_are_the_solid_elements(compressor):
    # bearings at nodes 8 and 49: elements 8..48 between them; elements 1 and 2 (the coupling
    # hub, bore 0.141 m) are hollow, every other section is solid
    assert [b.node for b in compressor.bearings] == [8, 49]
    assert crackable_elements(compressor, 'between_bearings') == tuple(range(8, 49))
    assert crackable_elements(compressor) == tuple(range(3, 56))
    assert crackable_elements(load_rig()) == tuple(range(1, 32))   # the paper's 1..31
    with pytest.raises(ValueError, match='span'):
        crackable_elements(compressor, 'overhang')


def test_the_compressor_bank_builds_with_observable_designs(compressor):
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.observer import augmented_pbh_margin
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.monitor.settings import monitor_candidates

    monitor = load_monitor(CONFIG / 'compressor_monitor.yaml')
    model = build_model(compressor)
    bank = ObserverBank(model, monitor_candidates(monitor, compressor), monitor.auxiliary,
                        monitor.observer)
    assert bank.candidates.tolist() == list(range(8, 49))
    w_ref = 2 * math.pi * float(bank.reduced.natural_frequencies_hz[0])
    for d in bank.designs:
        assert augmented_pbh_margin(d.model, w_ref)[0] >= monitor.observer.min_observability
    with pytest.raises(ConfigError, match='observer.sample_rate_hz: 1000 Hz'):
        ObserverBank(model, (28,), monitor.auxiliary, load_monitor().observer)


def test_campbell_grid_stays_in_the_bearing_tables(compressor):
    from rotor_crack_monitor.commands.campbell import _speed_grid

    lo, hi = compressor.speed_range_hz
    assert _speed_grid(None, (lo, hi))[:2] == (lo, hi)
    assert _speed_grid(None)[:2] == (0.0, 300.0)
    with pytest.raises(ValueError, match='bearing and seal tables'):
        _speed_grid(('0', '150', '10'), (lo, hi))


def test_a_speed_profile_on_speed_dependent_bearings_is_refused(compressor):
    # the fluid-film tables make K and M functions of the speed, which the integrator's
    # refactorisation (Dd + Omega G only) does not follow; the paper rig's constant bearings
    # run the same profile kind (test_speed_profile)
    assert compressor.speed_dependent and not load_rig().speed_dependent
    sim = rig.load_simulation(CONFIG / 'compressor_simulation.yaml')
    with pytest.raises(ConfigError, match='speed-dependent bearings or seals'):
        rig.RigSimulator(compressor, rig.CrackSpec(element=28, depth=0.0), sim.amb,
                         sim.settings, speed_profile='ramp:140:145:1')
