# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The packaged compressor against ROSS 2.3.0's own numbers.

config/compressor.yaml is ROSS's compressor example converted by import-ross; the numbers are
test/data/ross_compressor_oracle.json (scripts/ross_oracle.py).

The issue's acceptance is 0.5 %; the model assembles the same elements, so the measured
agreement is ~1e-6, and a wrong section, sleeve, disk or bearing term moves a frequency by
far more than 0.5 %.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from rotor_crack_monitor.core.model import analysis
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import load_rig

ROOT = Path(__file__).resolve().parents[1]
ORACLE = json.loads((ROOT / 'test' / 'data' / 'ross_compressor_oracle.json').read_text())
TOLERANCE = 0.005  # issue 13


@pytest.fixture(scope='module')
def model():
    return build_model(load_rig(ROOT / 'config' / 'compressor.yaml'))


@pytest.mark.parametrize('case', ORACLE['modal'], ids=lambda c: f"{c['speed_rad_per_s']:g}")
def test_natural_frequencies_equal_ross(model, case):
    n = len(case['wd_hz'])
    modes = analysis.modal_analysis(model, case['speed_rad_per_s'], n_modes=n + 2)
    wd = modes.natural_frequencies_hz[:n]
    wn = np.abs(modes.eigenvalues[:n]) / (2 * np.pi)
    np.testing.assert_allclose(wd, case['wd_hz'], rtol=TOLERANCE)
    np.testing.assert_allclose(wn, case['wn_hz'], rtol=TOLERANCE)
    log_dec = 2 * np.pi * modes.damping_ratios[:n] / np.sqrt(1 - modes.damping_ratios[:n] ** 2)
    np.testing.assert_allclose(log_dec, case['log_dec'], rtol=0.01)


def test_critical_speeds_inside_the_bearing_tables_equal_ross(model):
    crit = ORACLE['critical_speeds']
    theirs = {w[0].lower(): f for f, w, inside in zip(crit['wd_hz'], crit['whirl_direction'],
                                                      crit['inside_tables']) if inside}
    ours = analysis.critical_speeds(model, n_forward=1, n_backward=1)
    assert ours.forward_hz[0] == pytest.approx(theirs['f'], rel=TOLERANCE)
    assert ours.backward_hz[0] == pytest.approx(theirs['b'], rel=TOLERANCE)


def test_total_mass_equals_ross(model):
    # a rigid translation along x: its kinetic-energy mass is the rotor's (no fluid mass here)
    unit = np.zeros(model.n_dof)
    unit[1::6] = 1.0
    assert unit @ model.mass @ unit == pytest.approx(ORACLE['mass_kg'], rel=1e-9)


def test_a_speed_outside_the_bearing_tables_is_refused(model):
    low, high = model.config.speed_range_hz
    with pytest.raises(ConfigError, match=r'speed_hz: .* outside the speed_hz table'):
        build_model(model.config.with_speed(0.5 * low))
    assert model.at_speed(2 * np.pi * high) is not model   # rebuilt at the table's end
