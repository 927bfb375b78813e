# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Acceptance of issue 4 on the simulated rig: Figs 8-13 and 16-17 analogs, convergence."""

import dataclasses

import numpy as np
import pytest

from rotor_crack_monitor.commands import reproduce
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor.indicators import window_indicators
from rotor_crack_monitor.core.monitor.observer import AuxiliaryParams
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.rig import simulator as rig_mod


@pytest.fixture(scope='module')
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp('reproduce')
    return out, reproduce.compute(out, 3.0, crack_positions=(16,))


def test_reproduce_writes_figures_and_tables(results):
    out, _res = results
    names = ['fig06_frf', 'fig07_campbell'] + [f'fig{k:02d}_indicators' for k in range(8, 14)]
    for name in names:
        assert (out / f'{name}.png').stat().st_size > 1000
        assert (out / f'{name}.csv').stat().st_size > 100
    for name in ('fig14_bank_x.png', 'fig15_bank_v.png', 'fig16_xa_healthy.png',
                 'fig17_xa_cracked.png', 'fig14_15_bank.csv', 'fig16_17_harmonics.csv',
                 'summary.md'):
        assert (out / name).stat().st_size > 100


def test_cracked_indicators_stand_above_healthy_for_every_set(results):
    _out, res = results
    assert len(res['sets']) == 6
    for s in res['sets']:
        # the crack's own signature (2X-4X of x_hat_a) and the spread of x_hat_a
        assert s['harm234_x_ratio'] > 100, s
        assert s['std_x_ratio'] > 1.2, s


def test_spectrum_healthy_1x_only_cracked_2x_to_4x(results):
    _out, res = results
    sp = res['spectrum']
    assert min(sp['healthy_db_below_1x']) >= 40.0
    assert min(sp['cracked_db_above_healthy']) >= 20.0


def _indicators(model, reduced, rec, settings, window_s):
    from rotor_crack_monitor.core.monitor.observer import design_observer
    from rotor_crack_monitor.core.monitor.observer import StreamingObserver
    d = design_observer(model, reduced, 16, AuxiliaryParams(1.0, 5.12e4, 0.0, 1.0, 1.0),
                        settings)
    out = StreamingObserver(model, d).update(rec)
    k = (rec.t_s >= 1.0) & (rec.t_s < 1.0 + window_s - 1e-9)
    return window_indicators(rec.t_s[k], out.aux_displacement[k], out.aux_velocity[k],
                             rec.shaft_angle_rad[k], rec.shaft_speed_rad_s[k])


def test_results_converge_in_step_and_window():
    rig_cfg = load_rig()
    model = build_model(rig_cfg)
    reduced = reduce_model(model, 6)
    monitor = load_monitor()
    sim = rig_mod.load_simulation()
    crack = rig_mod.CrackSpec(element=16, depth=0.4)
    base = rig_mod.simulate(rig_cfg, crack, 3.0, sim.amb, sim.settings)
    fine = rig_mod.simulate(rig_cfg, crack, 3.0, sim.amb,
                            dataclasses.replace(sim.settings, integration_step_s=5e-5))
    a = _indicators(model, reduced, base, monitor.observer, 2.0)
    b = _indicators(model, reduced, fine, monitor.observer, 2.0)
    h = _indicators(model, reduced, base, monitor.observer, 1.0)
    for name in ('abs_mean_x', 'std_x', 'abs_mean_v', 'std_v', 'harmonic_amplitudes_x'):
        ref = np.asarray(getattr(a, name))
        np.testing.assert_allclose(getattr(b, name), ref, rtol=0.01, err_msg=f'step {name}')
    # default window (2 s) halved: the harmonic amplitudes and the spread
    for name in ('std_x', 'std_v', 'harmonic_amplitudes_x'):
        np.testing.assert_allclose(getattr(h, name), getattr(a, name), rtol=0.01,
                                   err_msg=f'window {name}')


def test_analyze_bag_json(tmp_path, capsys):
    import json

    from rotor_crack_monitor import cli
    from rotor_crack_monitor.io.bag import write_rig_record

    sim = rig_mod.load_simulation()
    # 7 s: windows ending at 3..7 s, the fifth detected one in a row raises ERROR
    rec = rig_mod.simulate(load_rig(), rig_mod.CrackSpec(element=16, depth=0.4), 7.0,
                           sim.amb, sim.settings)
    bag = tmp_path / 'cracked'
    write_rig_record(bag, rec, 100)
    assert cli.main(['analyze', str(bag), '--json']) == 0
    res = json.loads(capsys.readouterr().out)
    assert res['detected'] is True and res['first_alarm_t_s'] == pytest.approx(6.999)
    assert isinstance(res['located_element'], int)
    assert len(res['scores']) == 31 and abs(sum(res['scores']) - 1.0) < 1e-9
    assert len(res['indicators']['std_x']) == 31
    assert cli.main(['analyze', str(bag)]) == 0
    assert 'crack detected' in capsys.readouterr().out
