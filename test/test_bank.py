# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The observer bank: equals the single observers, streams exactly, loads its config."""

import linear_rig
import numpy as np
import pytest

from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor import bank as bk
from rotor_crack_monitor.core.monitor import observer as ob
from rotor_crack_monitor.core.monitor.settings import load_monitor

CANDIDATES = (3, 9, 16, 24)


@pytest.fixture(scope='module')
def setup():
    model = build_model(load_rig())
    reduced = reduce_model(model, 6)
    rec = linear_rig.linear_record(model, 0.6, noise_m=1e-6)
    return model, reduced, rec


@pytest.mark.parametrize('backend', ['numpy', 'numba', 'modal'])
def test_bank_equals_individual_observers(setup, backend):
    model, reduced, rec = setup
    bank = bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend=backend)
    out = bank.update(rec)
    assert out.aux_displacement.shape == (len(rec), len(CANDIDATES))
    for j, q in enumerate(CANDIDATES):
        d = ob.design_observer(model, reduced, q)
        single = ob.StreamingObserver(model, d).update(rec)
        scale = np.abs(single.aux_displacement).max()
        np.testing.assert_allclose(out.aux_displacement[:, j], single.aux_displacement,
                                   rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(out.aux_velocity[:, j], single.aux_velocity, rtol=0,
                                   atol=1e-10 * np.abs(single.aux_velocity).max())


def test_bank_streaming_equals_one_shot(setup):
    model, reduced, rec = setup
    bank = bk.ObserverBank(model, CANDIDATES, reduced=reduced)
    one = bank.update(rec)
    bank.reset()
    cuts = [0, 1, 2, 50, 333, len(rec)]
    parts = bk.BankOutput.concatenate(bank.update(rec.samples(a, b))
                                      for a, b in zip(cuts[:-1], cuts[1:]))
    np.testing.assert_allclose(parts.aux_displacement, one.aux_displacement, rtol=0,
                               atol=1e-12 * np.abs(one.aux_displacement).max())
    np.testing.assert_array_equal(parts.t_s, rec.t_s)


def test_default_bank_has_all_31_candidates(setup):
    model, reduced, _rec = setup
    bank = bk.ObserverBank(model, reduced=reduced)
    assert bank.candidates.tolist() == list(range(1, 32))
    assert bank.n_states == 14


def test_modal_backend_is_the_default_and_keeps_the_dense_state(setup, monkeypatch):
    """'auto' runs the modal form on the paper rig; its state is the dense bank's state."""
    model, reduced, rec = setup
    auto = bk.ObserverBank(model, CANDIDATES, reduced=reduced)
    dense = bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend='numba')
    assert auto.backend == 'modal' and auto.modal.condition.max() <= bk.MODAL_MAX_CONDITION
    # every candidate's eigenvalues are conjugate pairs: half of the states are modal states
    assert auto.modal.n_modal_states == auto.n_states // 2
    a, d = auto.update(rec), dense.update(rec)
    np.testing.assert_allclose(a.aux_velocity, d.aux_velocity, rtol=0,
                               atol=1e-12 * np.abs(d.aux_velocity).max())
    np.testing.assert_allclose(auto.state, dense.state, rtol=0,
                               atol=1e-11 * np.abs(dense.state).max())
    # an observer whose eigenvectors are worse conditioned than the bound runs dense
    monkeypatch.setattr(bk, 'MODAL_MAX_CONDITION', 1.0)
    assert bk.ObserverBank(model, CANDIDATES, reduced=reduced).backend == 'numba'
    with pytest.raises(ValueError, match='cond'):
        bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend='modal')


def test_monitor_config_loads_and_is_strict(tmp_path):
    cfg = load_monitor()
    assert cfg.observer.n_modes == 6
    assert cfg.auxiliary.stiffness_n_per_m == pytest.approx(5.12e4)
    assert cfg.detector.harmonics == (2, 3, 4)
    bad = tmp_path / 'm.yaml'
    bad.write_text('monitor:\n  observer:\n    n_mode: 6\n')
    with pytest.raises(ConfigError, match='n_mode'):
        load_monitor(bad)


@pytest.mark.parametrize('backend', ['numpy', 'numba', 'modal'])
def test_reset_mask_restarts_only_those_candidates(setup, backend):
    """reset(mask): the masked candidates start afresh at the next sample, the rest carry on."""
    model, reduced, rec = setup
    cut = 277
    whole = bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend=backend).update(rec)
    bank = bk.ObserverBank(model, CANDIDATES, reduced=reduced, backend=backend)
    first = bank.update(rec.samples(0, cut))
    bank.reset(np.array([False, True, False, True]))
    rest = bank.update(rec.samples(cut, len(rec)))
    fresh = bk.ObserverBank(model, CANDIDATES, reduced=reduced,
                            backend=backend).update(rec.samples(cut, len(rec)))
    scale = np.abs(whole.aux_displacement).max()
    np.testing.assert_array_equal(first.aux_displacement, whole.aux_displacement[:cut])
    for j, restarted in enumerate((False, True, False, True)):
        want = (fresh if restarted else whole).aux_displacement[-rest.t_s.size:, j]
        np.testing.assert_allclose(rest.aux_displacement[:, j], want, rtol=0,
                                   atol=1e-12 * scale)
    bank.reset([0])   # indices; a full reset() afterwards restarts every candidate
    bank.reset()
    np.testing.assert_array_equal(bank.update(rec).aux_displacement, whole.aux_displacement)
