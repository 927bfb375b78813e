# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""A rig with two exciters: statics, simulation, the force stream, bags and the observers."""

import dataclasses

import numpy as np
import pytest

from rotor_crack_monitor.core.model import elements
from rotor_crack_monitor.core.model.analysis import frequency_response
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import Exciter
from rotor_crack_monitor.core.model.config import from_dict
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import to_dict
from rotor_crack_monitor.core.monitor import observer as obs
from rotor_crack_monitor.core.monitor import scheduled
from rotor_crack_monitor.core.monitor import settings as settings_mod
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig import loads
from rotor_crack_monitor.core.rig import simulator as sim_mod
from rotor_crack_monitor.io import bag
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.sync import RigBlockAssembler

AMB_NODE, SHAKER_NODE = 12, 20
SHAKER = loads.AmbExcitation('sine', 5.0, 45.0, 0.3, 'y')
LABEL_2 = 't[s],fx[N],fy[N],fx_2[N],fy_2[N]'


@pytest.fixture(scope='module')
def paper():
    return load_rig()


@pytest.fixture(scope='module')
def two(paper):
    return dataclasses.replace(paper, exciters=(Exciter('amb', AMB_NODE),
                                                Exciter('shaker', SHAKER_NODE)))


def _static(model, force_full):
    """Return the static deflection K^-1 f on the lateral DOFs (all a lateral load moves)."""
    lat = model.lateral_dofs
    return np.linalg.solve(model.stiffness[np.ix_(lat, lat)], force_full[lat])


def _constant(fx, fy):
    """Return a constant force [fx, fy] [N]: tones at 0 Hz (cos 0 = 1, cos pi = -1)."""
    tones = tuple(loads.AmbTone(abs(f), 0.0, 0.0 if f >= 0 else np.pi, d)
                  for f, d in ((fx, 'x'), (fy, 'y')))
    return loads.AmbExcitation('multisine', tones=tones)


def test_static_deflection_of_two_constant_exciter_forces(paper, two):
    f1, f2 = (3.0, -7.0), (-4.0, 2.5)
    model = build_model(two)
    assert model.amb_selection.shape == (model.n_dof, 4)
    rig_loads = loads.RigLoads(model, (_constant(*f1), _constant(*f2)))
    t = np.array([0.0, 0.25])
    np.testing.assert_array_equal(rig_loads.amb_force(t), np.tile([*f1, *f2], (2, 1)))
    # the loads at rest (no unbalance at speed 0) less gravity: the two point forces
    applied = rig_loads.total(t, np.zeros(2), 0.0) - model.gravity_force
    # independently: the forces put on x, y of each exciter node by hand
    by_hand = np.zeros(model.n_dof)
    for node, (fx, fy) in ((AMB_NODE, f1), (SHAKER_NODE, f2)):
        by_hand[model.dof(node, elements.X)] += fx
        by_hand[model.dof(node, elements.Y)] += fy
    np.testing.assert_array_equal(applied, np.tile(by_hand, (2, 1)))
    x = _static(model, applied[0])
    np.testing.assert_allclose(x, _static(model, by_hand), rtol=0, atol=0)
    # superposition of the two one-exciter rigs
    single = []
    for exciter, f in ((Exciter('amb', AMB_NODE), f1), (Exciter('shaker', SHAKER_NODE), f2)):
        m1 = build_model(dataclasses.replace(paper, exciters=(exciter,)))
        single.append(_static(m1, m1.amb_selection @ np.array(f)))
    np.testing.assert_allclose(x, single[0] + single[1], rtol=1e-9,
                               atol=1e-12 * np.abs(x).max())   # rounding of the solves
    assert np.abs(x).max() > 1e-8   # a real deflection, not a zero


def test_simulation_config_gives_each_exciter_its_waveform(two, paper):
    data = {'amb': {'waveform': 'sine', 'amplitude_n': 10.0, 'frequency_hz': 70.0,
                    'direction': 'rotating'},
            'exciters': {'shaker': dataclasses.asdict(SHAKER)}}
    cfg = from_dict(sim_mod.SimulationConfig, data)
    assert cfg.waveforms(two) == (cfg.amb, SHAKER)
    with pytest.raises(ConfigError, match="exciters.shaker: the rig has no exciter 'shaker'"):
        cfg.waveforms(paper)
    first = from_dict(sim_mod.SimulationConfig, {'exciters': {'amb': data['amb']}})
    with pytest.raises(ConfigError, match="exciters.amb: 'amb' is the first exciter"):
        first.waveforms(two)
    # the packaged simulation config: the first exciter has `amb`, the shaker is off
    packaged = sim_mod.load_simulation()
    assert packaged.waveforms(two) == (packaged.amb, loads.AmbExcitation())
    with pytest.raises(ConfigError, match='3 given for a rig with 2'):
        loads.exciter_waveforms(2, (SHAKER,) * 3)


@pytest.fixture(scope='module')
def healthy_run(two):
    """1 s of the healthy two-exciter rig, both exciters on, and its simulator."""
    sim_cfg = sim_mod.load_simulation()
    settings = dataclasses.replace(sim_cfg.settings, noise_std_m=0.0)
    sim = sim_mod.RigSimulator(two, sim_mod.CrackSpec(16, 0.0), (sim_cfg.amb, SHAKER), settings)
    return sim, sim.advance(1000)


def test_the_second_exciter_drives_the_rotor_at_its_node(two, healthy_run):
    sim, rec = healthy_run
    assert rec.amb_force_n.shape == (1000, 4)
    np.testing.assert_array_equal(rec.amb_force_n[:, :2], sim.amb.force(rec.t_s))
    np.testing.assert_allclose(rec.amb_force_n[:, 2], 0.0, atol=0)
    np.testing.assert_allclose(rec.amb_force_n[:, 3], 5.0 * np.cos(2 * np.pi * 45.0 * rec.t_s
                                                                   + 0.3), atol=1e-12)
    # the same run without the shaker: the difference is the linear steady response to the
    # shaker's tone alone, H(45 Hz) of a force at node 20 (independent frequency response)
    off = sim_mod.RigSimulator(two, sim_mod.CrackSpec(16, 0.0), (sim.amb,),
                               sim.settings).advance(1000)
    model = build_model(two)
    h = frequency_response(model, [45.0], model.amb_selection[:, 2:4], model.probe_selection,
                           2 * np.pi * two.speed_hz)[0]
    expected = np.real((h @ SHAKER.active_tones()[0].phasor())[None, :]
                       * np.exp(2j * np.pi * 45.0 * rec.t_s)[:, None])
    diff = rec.probes_m - off.probes_m
    assert np.abs(expected).max() > 1e-7
    np.testing.assert_allclose(diff, expected, atol=2e-3 * np.abs(expected).max())


def test_two_exciter_record_round_trips_through_a_bag(tmp_path, two, paper, healthy_run):
    sim, rec = healthy_run
    path = tmp_path / 'two'
    bag.write_rig_record(path, rec, 50, info=sim_mod.run_info(sim))
    spec = contract.amb_force_spec(two)
    assert spec.label == LABEL_2 and spec.n_channels == 5
    assert contract.amb_force_spec(paper) is contract.AMB_FORCE
    n_blocks = 0
    for topic, _t, block, channels in bag.read_blocks(path, [spec.topic]):
        contract.check_stream_block(block, channels, spec, 1e-3)
        with pytest.raises(ValueError, match=r'2 force pairs, the rig config has 1'):
            contract.check_stream_block(block, channels, contract.AMB_FORCE, 1e-3)
        n_blocks += 1
    assert n_blocks == 20
    back = bag.read_rig_record(path)   # the pairs from the bag's /rig/info
    for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name))
    assert bag.read_rig_info(path)['exciter_waveforms']['shaker'] == to_dict(SHAKER)
    with pytest.raises(bag.BagError, match=r'/rig/amb_force has channels .* per exciter'):
        bag.read_rig_record(path, paper)
    # the live assembler takes the rig's five force columns, refuses three
    asm = RigBlockAssembler(rig=two)
    blocks = contract.rig_record_blocks(rec.samples(0, 50))
    out = [r for topic, b in blocks.items() for r in asm.add(topic, b)]
    np.testing.assert_array_equal(out[0].amb_force_n, rec.amb_force_n[:50])
    with pytest.raises(ValueError, match=r'block shape \(50, 3\), expected \(n, 5\)'):
        asm.add(spec.topic, np.column_stack([rec.t_s[50:100], rec.amb_force_n[50:100, :2]]))


def test_a_bag_without_rig_info_needs_the_rig_config(tmp_path, two, healthy_run):
    _sim, rec = healthy_run
    path = tmp_path / 'bare'
    bag.write_rig_record(path, rec, 100)
    with pytest.raises(bag.BagError, match='expected, got .*fx_2'):
        bag.read_rig_record(path)
    np.testing.assert_array_equal(bag.read_rig_record(path, two).amb_force_n, rec.amb_force_n)


def _bank(model, backend='numba'):
    monitor = dataclasses.replace(settings_mod.load_monitor(), candidates=(8, 16, 24))
    return scheduled.build_bank(model, monitor, backend=backend)


def test_observer_bank_on_two_exciters_needs_both_forces(two, healthy_run):
    _sim, rec = healthy_run
    model = build_model(two)
    assert obs.n_known_inputs(model) == 7
    u = obs.known_inputs(model, rec)
    np.testing.assert_array_equal(u[:, 3:], rec.amb_force_n)
    bank = _bank(model)
    assert all(d.model.b.shape[1] == 7 and d.gamma0.shape[1] == 13 for d in bank.designs)
    out = bank.update(rec)
    ref = _bank(model, 'numpy').update(rec)
    assert np.isfinite(out.aux_displacement).all()
    np.testing.assert_allclose(out.aux_displacement, ref.aux_displacement, rtol=1e-9,
                               atol=1e-12 * np.abs(ref.aux_displacement).max())
    # healthy and every force known: xa decays to near zero after the start (0.011 at
    # 0.5..1 s, as on the paper rig); the shaker's force withheld from the observers (zeroed)
    # is an unexplained force, which xa collects (0.15)
    settle = rec.t_s >= 0.5
    known = np.abs(out.aux_displacement[settle]).max()
    hidden_force = rec.amb_force_n.copy()
    hidden_force[:, 2:] = 0.0
    hidden = RigRecord(rec.t_s, rec.probes_m, hidden_force, rec.shaft_angle_rad,
                       rec.shaft_speed_rad_s)
    unexplained = np.abs(_bank(model).update(hidden).aux_displacement[settle]).max()
    assert known < 0.2 * unexplained, (known, unexplained)
    with pytest.raises(ValueError, match=r'1 exciter force pair\(s\) .* the rotor 2'):
        obs.known_inputs(model, RigRecord(rec.t_s, rec.probes_m, rec.amb_force_n[:, :2],
                                          rec.shaft_angle_rad, rec.shaft_speed_rad_s))


def test_the_paper_rig_takes_the_one_exciter_path_unchanged(paper):
    """One exciter: the same matrices, force and inputs as the single-pair formulas."""
    model = build_model(paper)
    np.testing.assert_array_equal(model.amb_selection, model.force_selection(AMB_NODE))
    assert paper.n_force_pairs == 1 and obs.n_known_inputs(model) == 5
    sim_cfg = sim_mod.load_simulation()
    assert sim_cfg.waveforms(paper) == (sim_cfg.amb,)
    settings = dataclasses.replace(sim_cfg.settings, noise_std_m=0.0)
    records = [sim_mod.RigSimulator(paper, sim_cfg.crack, amb, settings).advance(300)
               for amb in (sim_cfg.amb, (sim_cfg.amb,), sim_cfg.waveforms(paper))]
    for other in records[1:]:
        for name in ('probes_m', 'amb_force_n', 'shaft_angle_rad'):
            np.testing.assert_array_equal(getattr(other, name), getattr(records[0], name))
    rec = records[0]
    np.testing.assert_array_equal(rec.amb_force_n, sim_cfg.amb.force(rec.t_s))
    u = obs.known_inputs(model, rec)
    np.testing.assert_array_equal(u, np.column_stack([
        np.ones(len(rec)), model.unbalance_force(rec.shaft_angle_rad, rec.shaft_speed_rad_s),
        rec.amb_force_n]))
    blocks = contract.rig_record_blocks(rec)
    assert blocks[contract.AMB_FORCE.topic].shape == (300, 3)
    assert contract.amb_force_spec(paper).label == 't[s],fx[N],fy[N]'


def test_a_rotor_without_exciter_keeps_one_zero_pair(paper):
    bare = dataclasses.replace(paper, exciters=())
    model = build_model(bare)
    assert bare.n_force_pairs == 1 and model.amb_selection.shape == (model.n_dof, 2)
    assert not model.amb_selection.any()
    rec = sim_mod.simulate(bare, None, 0.05, sim_mod.load_simulation().amb)
    assert rec.amb_force_n.shape == (50, 2) and not rec.amb_force_n.any()
    assert contract.amb_force_spec(bare) is contract.AMB_FORCE


def _two_exciter_files(tmp_path):
    """Write the paper rig with a shaker at node 20, and a simulation exciting it."""
    import yaml
    from rotor_crack_monitor.core.model.config import default_rig_path
    rig = yaml.safe_load(default_rig_path().read_text())
    rig['rig']['exciters'] = [{'name': 'amb', 'node': AMB_NODE},
                              {'name': 'shaker', 'node': SHAKER_NODE}]
    sim = yaml.safe_load(sim_mod.default_simulation_path().read_text())
    sim['simulation']['exciters'] = {'shaker': to_dict(SHAKER)}
    rig_file, sim_file = tmp_path / 'rig_two.yaml', tmp_path / 'sim_two.yaml'
    rig_file.write_text(yaml.safe_dump(rig))
    sim_file.write_text(yaml.safe_dump(sim))
    return str(rig_file), str(sim_file)


@pytest.mark.ros
def test_rig_bank_and_order_tracker_nodes_on_a_two_exciter_rig(tmp_path):
    """Five force channels live: a bank on that rig takes them, one on the paper rig not."""
    from diagnostic_msgs.msg import DiagnosticArray
    from graph_helpers import Listener
    from graph_helpers import NodeProcess
    from std_msgs.msg import Float64MultiArray

    rig_file, sim_file = _two_exciter_files(tmp_path)
    estimates = f'{contract.candidate_namespace(16)}/estimates'
    listener = Listener('two_exciter_listener')
    for topic in (contract.AMB_FORCE.topic, estimates, contract.ORDERS_TOPIC):
        listener.subscribe(Float64MultiArray, topic)
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC)
    bank = NodeProcess('observer_bank', {'rig_config': rig_file, 'candidates': [8, 16, 24]},
                       tmp_path, node_name='bank_two')
    paper_bank = NodeProcess('observer_bank', {'candidates': [16]}, tmp_path,
                             node_name='bank_paper')
    tracker = NodeProcess('order_tracker', {'rig_config': rig_file}, tmp_path,
                          node_name='tracker_two')
    rig = None
    procs = [bank, paper_bank, tracker]

    def statuses():
        return [s for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status]

    try:
        # the bank's estimates go out only to matched subscribers: this listener first
        listener.spin_until(lambda: listener.node.count_publishers(estimates) >= 1, 60.0,
                            'the bank publishing estimates', procs)
        # every rig stream has the two banks and the tracker as subscribers
        rig = NodeProcess('rig', {'rig_config': rig_file, 'simulation_config': sim_file,
                                  'duration_s': 1.5, 'crack_depth': 0.0,
                                  'wait_for_subscribers': 3}, tmp_path, node_name='rig_two')
        procs.append(rig)
        n = 1500
        listener.spin_until(
            lambda: sum(m.layout.dim[0].size for m in listener.messages[estimates]) >= n
            and len(listener.messages[contract.ORDERS_TOPIC]) >= 2
            and any('force pairs' in s.message for s in statuses()),
            120.0, 'estimates of 1.5 s, order rows and the paper bank rejecting', procs)
    finally:
        for p in procs:
            assert p.stop() == 0, p.log()
        listener.close()
    force = [contract.decode_multiarray(m) for m in listener.messages[contract.AMB_FORCE.topic]]
    assert {contract.format_channel_label(c) for _b, c in force} == {LABEL_2}
    f = np.vstack([b for b, _c in force])
    np.testing.assert_allclose(f[:, 4], 5.0 * np.cos(2 * np.pi * 45.0 * f[:, 0] + 0.3),
                               atol=1e-12)
    est = np.vstack([contract.decode_multiarray(m)[0] for m in listener.messages[estimates]])
    assert np.isfinite(est).all()
    rejected = [s.message for s in statuses() if 'force pairs' in s.message]
    assert all('2 force pairs, the rig config has 1' in m for m in rejected), rejected
