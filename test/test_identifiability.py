# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Identifiability of the crack element: principal fractions, noncentralities, margins."""

import numpy as np
import pytest

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor.bank import ObserverBank
from rotor_crack_monitor.core.monitor.identifiability import ambiguity_sets
from rotor_crack_monitor.core.monitor.identifiability import noncentralities
from rotor_crack_monitor.core.monitor.identifiability import principal_fractions
from rotor_crack_monitor.core.monitor.identifiability import required_snr
from rotor_crack_monitor.core.monitor.identifiability import separation_margin
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
from rotor_crack_monitor.core.monitor.settings import load_monitor


def synthetic():
    """Four 'elements' in C^6 with n_u = 1: e1 = e2 (same direction), e3 at 60 deg, e4 orth."""
    a = np.zeros((4, 6, 1), dtype=complex)
    a[0, 0, 0] = a[1, 0, 0] = 1.0
    a[2, 0, 0], a[2, 1, 0] = 0.5, np.sqrt(3) / 2
    a[3, 5, 0] = 1j
    return {2: a}


def test_principal_fractions_are_squared_sines():
    """Equal subspaces: 0; 60 degrees apart: sin^2 = 3/4; orthogonal: 1; diagonal 0."""
    fr = principal_fractions(synthetic())[2]
    assert fr.shape == (4, 4, 2)
    np.testing.assert_allclose(np.diagonal(fr[:, :, 0]), 0.0)
    assert fr[0, 1, 0] == pytest.approx(0.0, abs=1e-12)
    assert fr[0, 2, 0] == pytest.approx(0.75) and fr[2, 0, 1] == pytest.approx(0.75)
    assert fr[0, 3, 0] == pytest.approx(1.0)


def test_noncentralities_and_margin():
    """With y in span(e1): lambda_e1 = lambda_e2 = 0, lambda_e3 = 3/4 |y|^2 / s^2."""
    y = {2: np.array([2.0, 0, 0, 0, 0, 0], dtype=complex)}
    lam = noncentralities(synthetic(), y, variance_m2=0.5)
    np.testing.assert_allclose(lam, [0.0, 0.0, 0.75 * 4 / 0.5, 4 / 0.5], atol=1e-12)
    margin, rival = separation_margin(lam, 1)
    assert rival == 3 and margin == pytest.approx(6.0)
    # e2 is adjacent to e1: excluded from the rivals; with exclude = 0 it is the rival
    assert separation_margin(lam, 1, exclude=0) == (pytest.approx(0.0), 2)


def test_ambiguity_sets_and_required_snr():
    """A rival needs fraction x snr above 2 ln 10 and a fraction above the model error^2."""
    fr = principal_fractions(synthetic())
    # exclude = 0 so that every other element is a rival
    sets = ambiguity_sets(fr, snr=10.0, exclude=0)
    assert sets[0] == (2,)           # e2 explains e1 exactly; e3: 0.75 x 10 > 4.6
    assert ambiguity_sets(fr, snr=5.0, exclude=0)[0] == (2, 3)
    assert ambiguity_sets(fr, snr=1e6, model_error=0.9, exclude=0)[0] == (2, 3)
    snr = required_snr(fr, exclude=0)
    assert np.isinf(snr[0]) and np.isinf(snr[1])
    assert snr[2] == pytest.approx(2 * np.log(10) / 0.75)   # e3's closest rival at 60 deg
    assert snr[3] == pytest.approx(2 * np.log(10))          # e4 orthogonal to every rival


@pytest.fixture(scope='module')
def rig_fractions():
    mon = load_monitor()
    out = {}
    for speed in (27.0, 18.5):
        model = build_model(load_rig().with_speed(speed))
        bank = ObserverBank(model, mon.candidates, mon.auxiliary, mon.observer)
        out[speed] = principal_fractions(
            MatchedLocaliser(model, bank.designs, window_samples=2000).probe_predictions)
    return out


def test_rig_2x_near_half_critical_sees_one_mode(rig_fractions):
    """
    2X at 37 Hz (first critical) makes every element's probe pattern the first mode's.

    Between the bearings the least unexplained 2X fraction of distant pairs is below 1e-3 at
    18.5 Hz (one mode: only the amplitude changes with the crack position), while at 27 Hz
    (2X = 54 Hz, between modes) it is of order 0.1; 3X (55.5 Hz) still separates at 18.5 Hz.
    """
    far = np.abs(np.subtract.outer(np.arange(31), np.arange(31))) > 1
    mid = np.zeros((31, 31), bool)
    mid[8:30, 8:30] = True
    sel = far & mid
    f27, f18 = rig_fractions[27.0], rig_fractions[18.5]
    assert np.median(f18[2][:, :, 0][sel]) < 1e-3
    assert np.median(f27[2][:, :, 0][sel]) > 0.05
    assert np.median(f18[3][:, :, 0][sel]) > 0.05
    for fr in (f27, f18):
        for k in fr:
            assert np.all(fr[k] >= 0.0) and np.all(fr[k] <= 1.0 + 1e-12)
