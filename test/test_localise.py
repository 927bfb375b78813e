# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The paper's localiser: scores, numbering, ambiguity, and its result on the rig."""

import numpy as np
import pytest

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor import bank as bk
from rotor_crack_monitor.core.monitor.indicators import window_indicators
from rotor_crack_monitor.core.monitor.localise import LocaliserSettings
from rotor_crack_monitor.core.monitor.localise import PaperLocaliser
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.rig import simulator as rig_mod


def fake_indicators(mean, std):
    """Return indicators of c candidates with given |mean| and std (a 2-sample window)."""
    mean, std = np.asarray(mean, float), np.asarray(std, float)
    x = np.vstack([mean - std, mean + std])
    t = np.array([0.0, 1e-3])
    return window_indicators(t, x, x, t, np.ones(2), n_harmonics=1)


def test_scores_sum_to_one_and_peak_at_largest():
    cand = np.arange(1, 8)
    pos = np.linspace(0, 0.6, 8)
    loc = PaperLocaliser(cand, pos)
    mean = np.array([1, 1, 2, 9, 2, 1, 1.0])
    std = np.array([1, 1, 1, 5, 1, 1, 1.0])
    res = loc.locate(fake_indicators(mean, std), detected=True)
    assert res.scores.sum() == pytest.approx(1.0)
    assert res.element == 4 and res.position_m == pytest.approx(pos[3])
    assert res.ambiguous == ()
    assert 0 < res.confidence <= 1
    # the expected score, by hand: mean of the two normalised indicators
    expected = 0.5 * (mean / mean.sum() + std / std.sum())
    np.testing.assert_allclose(res.scores, expected / expected.sum())
    none = loc.locate(fake_indicators(mean, std), detected=False)
    assert none.element is None and none.top_element == 4 and not none.detected


def test_two_separated_peaks_are_ambiguous():
    cand = np.arange(1, 11)
    loc = PaperLocaliser(cand, np.linspace(0, 1, 11), LocaliserSettings(score='x_mean'))
    mean = np.ones(10)
    mean[2], mean[7] = 10.0, 9.5
    res = loc.locate(fake_indicators(mean, np.ones(10)), True)
    assert res.element == 3 and res.ambiguous == (8,) and res.confidence == 0.0
    # a neighbour of the top is not a rival
    mean[7], mean[3] = 1.0, 9.5
    res = loc.locate(fake_indicators(mean, np.ones(10)), True)
    assert res.ambiguous == () and res.confidence > 0.5


@pytest.mark.xfail(strict=True, reason="measured: the paper's localiser peaks at candidate 9 "
                   'for a crack in element 16 on this rig (docs/observer_design.md)')
def test_paper_localiser_finds_element_16():
    rig_cfg = load_rig()
    model = build_model(rig_cfg)
    monitor = load_monitor()
    sim = rig_mod.load_simulation()
    rec = rig_mod.simulate(rig_cfg, rig_mod.CrackSpec(element=16, depth=0.4), 2.0, sim.amb,
                           sim.settings)
    bank = bk.ObserverBank(model, (), monitor.auxiliary, monitor.observer)
    out = bank.update(rec)
    k = slice(1000, None)
    ind = window_indicators(out.t_s[k], out.aux_displacement[k], out.aux_velocity[k],
                            out.shaft_angle_rad[k], out.shaft_speed_rad_s[k])
    res = PaperLocaliser(bank.candidates, model.node_positions_m).locate(ind, True)
    assert abs(res.top_element - 16) <= 1
