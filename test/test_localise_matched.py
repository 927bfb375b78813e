# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Matched-field localiser: load basis, observer transfer, and located vs simulated crack."""

import dataclasses

import numpy as np
import pytest
import scipy.stats

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor.bank import ObserverBank
from rotor_crack_monitor.core.monitor.indicators import HarmonicDetector
from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
from rotor_crack_monitor.core.monitor.indicators import probe_to_aux_gain2
from rotor_crack_monitor.core.monitor.localise import PaperLocaliser
from rotor_crack_monitor.core.monitor.localise_matched import element_load_basis
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
from rotor_crack_monitor.core.monitor.localise_matched import observer_probe_transfer
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.rig import crack as crack_mod
from rotor_crack_monitor.core.rig.simulator import CrackSpec
from rotor_crack_monitor.core.rig.simulator import simulate
from rotor_crack_monitor.core.rig.simulator import SimulationSettings

NOISE_M = 1.5e-6   # ~1 % of the 1X probe amplitude (~1.5e-4 m) of the rig


@pytest.fixture(scope='module')
def setup():
    rig = load_rig()
    mon = load_monitor()
    model = build_model(rig)
    bank = ObserverBank(model, mon.candidates, mon.auxiliary, mon.observer)
    window = int(round(mon.indicators.window_s / bank.sample_period_s))
    return rig, mon, model, bank, window


def last_window(setup, element, depth, noise_m, detector_noise_m, seed=0):
    """Simulate 4 s, run the bank and the detector as analyze_record does; last window."""
    rig, mon, _model, bank, window = setup
    rec = simulate(rig, CrackSpec(element=element, depth=depth), duration_s=4.0,
                   settings=SimulationSettings(noise_std_m=noise_m, seed=seed))
    bank.reset()
    det_settings = dataclasses.replace(mon.detector, probe_noise_m=detector_noise_m)
    det = HarmonicDetector(bank.designs, det_settings, window,
                           float(np.mean(rec.shaft_speed_rad_s)))
    acc = IndicatorAccumulator(mon.indicators, bank.sample_period_s, det)
    windows = []
    for block in rec.blocks(1000):
        windows += acc.update(bank.update(block))
    return windows[-1]


def test_equilibrated_basis_spans_the_crack_stiffness_loss(setup):
    """Any crack loss dK q lies in the element's self-equilibrated load space (rank 4)."""
    model = setup[2]
    e = 14
    basis = element_load_basis(model, e, 'equilibrated')
    assert basis.shape == (model.n_dof, 4)
    np.testing.assert_allclose(basis.T @ basis, np.eye(4), atol=1e-12)
    cs = crack_mod.crack_stiffness(model, e, 0.4)
    rng = np.random.default_rng(1)
    proj = basis @ basis.T
    for angle in (0.3, 2.0, 3.1):
        f = cs.loss_full(angle, model.n_dof) @ rng.standard_normal(model.n_dof)
        assert np.linalg.norm(f) > 0
        assert np.linalg.norm(f - proj @ f) < 1e-9 * np.linalg.norm(f)
    # the moment pair is itself self-equilibrated (in that space)
    mp = element_load_basis(model, e, 'moment_pair')
    np.testing.assert_allclose(proj @ mp, mp, atol=1e-12)


def test_observer_transfer_matches_detector_gain(setup):
    """The per-probe transfer squared and summed is the detector's noise gain."""
    bank = setup[3]
    d = bank.designs[10]
    theta = 2 * d.model.speed_rad_s * d.sample_period_s
    h = observer_probe_transfer(d, theta)
    assert h.shape == (6,)
    np.testing.assert_allclose(np.sum(np.abs(h) ** 2), probe_to_aux_gain2(d, [theta])[0],
                               rtol=1e-12)


@pytest.mark.parametrize('element', [10, 16, 22, 28])
def test_locates_noise_free_crack_exactly(setup, element):
    """A 40 % crack between the bearings, no noise: the located element is the true one."""
    _rig, mon, model, bank, window = setup
    w = last_window(setup, element, 0.4, 0.0, 1e-7)
    assert w.detected
    loc = MatchedLocaliser(model, bank.designs, window_samples=window).locate(
        w.indicators, w.detected)
    paper = PaperLocaliser(bank.candidates, model.node_positions_m, mon.localiser).locate(
        w.indicators, w.detected)
    assert loc.element == element, f'matched {loc.element}, paper {paper.element}'
    assert loc.scores.sum() == pytest.approx(1.0)
    assert loc.confidence > 0.9 and loc.ambiguous == ()
    assert loc.position_m == pytest.approx(model.element_midpoint_m(element))


@pytest.mark.parametrize('element', [12, 16, 20, 25])
def test_locates_noisy_crack_within_one_element(setup, element):
    """With probe noise ~1 % of 1X: within one element, and the true fit is noise-level."""
    _rig, _mon, model, bank, window = setup
    w = last_window(setup, element, 0.4, NOISE_M, NOISE_M, seed=element)
    assert w.detected
    ml = MatchedLocaliser(model, bank.designs, settings=MatchedLocaliserSettings(
        probe_noise_m=NOISE_M), window_samples=window)
    loc = ml.locate(w.indicators, w.detected)
    assert abs(loc.element - element) <= 1
    # the true element's residual is pure noise: 2 harmonics x (6 - 2) complex = 16 real dof
    assert ml.chi2(w.indicators)[element - 1] < scipy.stats.chi2.isf(1e-3, 16)


def test_healthy_noisy_run_is_not_located(setup):
    """A healthy rotor with noise: no detection, so no element; the fits are noise-level."""
    _rig, _mon, model, bank, window = setup
    w = last_window(setup, 16, 0.0, NOISE_M, NOISE_M, seed=3)
    assert not w.detected
    ml = MatchedLocaliser(model, bank.designs, settings=MatchedLocaliserSettings(
        probe_noise_m=NOISE_M), window_samples=window)
    loc = ml.locate(w.indicators, w.detected)
    assert loc.element is None and np.isnan(loc.position_m)
    # a zero load fits within the noise too: every chi2 below the 16-dof bound (Bonferroni)
    assert np.all(ml.chi2(w.indicators) < scipy.stats.chi2.isf(1e-3 / 31, 16))


def test_rejects_unknown_force_model():
    """A misspelt force model is refused."""
    with pytest.raises(ValueError):
        MatchedLocaliserSettings(force_model='anything')
