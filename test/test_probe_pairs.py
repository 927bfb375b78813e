# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Rigs with two and four probe pairs: config, model, simulation, streams, bags, bank, DAQ."""

import dataclasses
import json
import math
import pathlib

import numpy as np
import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.assembly import build_model
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import default_rig_path
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import to_dict
from rotor_crack_monitor.core.model.elements import DOF_PER_NODE
from rotor_crack_monitor.core.model.reduction import reduce_model
from rotor_crack_monitor.core.monitor import bank as bank_mod
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor import change
from rotor_crack_monitor.core.monitor import observer as obs
from rotor_crack_monitor.core.monitor import settings as settings_mod
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.core.rig import simulator as sim_mod
from rotor_crack_monitor.io import bag
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io import daq
from rotor_crack_monitor.io.sync import RigBlockAssembler

#: the fourth pair of the four-pair rig: midspan, API 670 mounting (off the x and y axes)
EXTRA_PAIR = {'name': 'midspan', 'node': 20, 'angles_deg': [45.0, 135.0]}
LABEL_2 = 't[s],y1[m],y2[m],y3[m],y4[m]'
SPEED_HZ = 27.0
SQ = 1.0 / math.sqrt(2.0)


def _rig_yaml(tmp_path, name, edit):
    """Write the packaged paper rig YAML with its probe list edited by `edit`; return path."""
    doc = yaml.safe_load(default_rig_path().read_text())
    doc['rig']['probes'] = edit(doc['rig']['probes'])
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope='module')
def rigs(tmp_path_factory):
    """Load the paper rig and its two-pair (third pair dropped) and four-pair variants."""
    tmp = tmp_path_factory.mktemp('rigs')
    two = _rig_yaml(tmp, 'rig_two', lambda probes: probes[:2])
    four = _rig_yaml(tmp, 'rig_four', lambda probes: probes + [EXTRA_PAIR])
    return {'paper': load_rig(), 'two': load_rig(two), 'four': load_rig(four),
            'two_path': two}


def _quiet():
    """Return simulation settings without probe noise (its draws depend on the count)."""
    return dataclasses.replace(sim_mod.load_simulation().settings, noise_std_m=0.0)


def test_configs_load_with_their_pair_counts(rigs):
    paper, two, four = rigs['paper'], rigs['two'], rigs['four']
    assert (paper.n_probe_pairs, two.n_probe_pairs, four.n_probe_pairs) == (3, 2, 4)
    assert (paper.n_probes, two.n_probes, four.n_probes) == (6, 4, 8)
    assert [p.node for p in two.probes] == [9, 12]
    assert four.probes[3].node == 20 and four.probes[3].angles_deg == (45.0, 135.0)
    with pytest.raises(ConfigError, match='probes: at least one pair'):
        dataclasses.replace(paper, probes=())


@pytest.mark.parametrize('name', ['two', 'four'])
def test_probe_selection_reads_x_cos_a_plus_y_sin_a_at_each_pair_node(rigs, name):
    rig = rigs[name]
    model = build_model(rig)
    c = model.probe_selection
    assert c.shape == (2 * len(rig.probes), model.n_dof)
    # a displacement field with every DOF distinct; node order [z, x, y, theta, alpha, beta]
    rng = np.random.default_rng(0)
    field = rng.standard_normal((model.n_nodes, DOF_PER_NODE))
    y = c @ field.ravel()
    for p, pair in enumerate(rig.probes):
        x_n, y_n = field[pair.node - 1, 1], field[pair.node - 1, 2]
        for j, a_deg in enumerate(pair.angles_deg):
            a = math.radians(a_deg)
            assert y[2 * p + j] == pytest.approx(x_n * math.cos(a) + y_n * math.sin(a),
                                                 rel=1e-14, abs=1e-15)
    # each row reads one node only, two DOFs at most
    assert all(np.count_nonzero(row) <= 2 for row in c)


def test_simulated_probes_equal_the_paper_rigs_where_the_pairs_coincide(rigs):
    """The probes do not load the rotor: a pair reads the same on any rig that has it."""
    settings = _quiet()
    crack = sim_mod.CrackSpec(16, 0.4)
    amb = sim_mod.load_simulation().amb
    recs = {name: sim_mod.simulate(rigs[name], crack, 0.3, amb, settings)
            for name in ('paper', 'two', 'four')}
    paper = recs['paper'].probes_m
    scale = np.abs(paper).max()
    assert recs['two'].probes_m.shape == (300, 4) and recs['four'].probes_m.shape == (300, 8)
    np.testing.assert_allclose(recs['two'].probes_m, paper[:, :4], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(recs['four'].probes_m[:, :6], paper, rtol=0, atol=1e-12 * scale)
    for name in ('two', 'four'):
        np.testing.assert_array_equal(recs[name].shaft_angle_rad, recs['paper'].shaft_angle_rad)
    # the fourth pair: the 45 / 135 deg projections of the node's x, y motion; the paper rig
    # has no probe there, so the reference is a rig probing node 20 along x and y
    xy = dataclasses.replace(rigs['paper'], probes=rigs['paper'].probes[:1] + (
        dataclasses.replace(rigs['four'].probes[3], angles_deg=(0.0, 90.0)),))
    ref = sim_mod.simulate(xy, crack, 0.3, amb, settings).probes_m[:, 2:]
    want = np.column_stack([(ref[:, 0] + ref[:, 1]) * SQ, (ref[:, 1] - ref[:, 0]) * SQ])
    np.testing.assert_allclose(recs['four'].probes_m[:, 6:], want, rtol=0,
                               atol=1e-12 * np.abs(want).max())


def test_the_bank_builds_and_runs_on_the_two_pair_rig(rigs):
    model = build_model(rigs['two'])
    reduced = reduce_model(model, 6)
    rec = sim_mod.simulate(rigs['two'], sim_mod.CrackSpec(16, 0.4), 1.0,
                           sim_mod.load_simulation().amb, _quiet())
    bank = bank_mod.ObserverBank(model, (4, 16, 28), reduced=reduced)
    assert all(d.gain.shape == (d.model.n_states, 4) and d.gamma0.shape[1] == 5 + 4
               and d.observability_margin > 1e-3 for d in bank.designs)
    out = bank.update(rec)
    ref = bank_mod.ObserverBank(model, (4, 16, 28), reduced=reduced,
                                backend='numpy').update(rec)
    assert np.isfinite(out.aux_displacement).all()
    np.testing.assert_allclose(out.aux_displacement, ref.aux_displacement, rtol=0,
                               atol=1e-10 * np.abs(ref.aux_displacement).max())
    # each observer equals the single-observer loop on the same design
    single = obs.StreamingObserver(model, bank.designs[1]).update(rec)
    np.testing.assert_allclose(out.aux_displacement[:, 1], single.aux_displacement, rtol=0,
                               atol=1e-10 * np.abs(single.aux_displacement).max())
    # the crack at element 16 shows at 2X in x_hat_a of candidate 16 (healthy: ~0)
    healthy = sim_mod.simulate(rigs['two'], None, 1.0, sim_mod.load_simulation().amb,
                               _quiet())
    bank.reset()
    quiet = bank.update(healthy)
    late = rec.t_s >= 0.5
    assert (np.abs(out.aux_displacement[late, 1]).max()
            > 5 * np.abs(quiet.aux_displacement[late, 1]).max())


def test_four_pairs_place_the_poles_on_the_probes_the_model_can_explain(rigs):
    """
    Eight probes see six modal displacements: pole placement on C's row space, LQ as is.

    C (8, 14) has rank 6, and YT placement needs full rank; placed on the least-squares
    combinations of the probes, the closed loop has the requested poles and the two probe
    combinations outside C's range get no gain (L n = 0 for n in C's left null space).
    """
    model = build_model(rigs['four'])
    reduced = reduce_model(model, 6)
    d = obs.design_observer(model, reduced, 16)
    c = d.model.c
    assert c.shape == (8, d.model.n_states) and np.linalg.matrix_rank(c) == 6
    assert d.gain.shape == (d.model.n_states, 8)
    wanted = obs.requested_poles(d.model.a)
    got = np.linalg.eigvals(d.model.a - d.gain @ c)
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(wanted), rtol=1e-6)
    null = np.linalg.svd(c)[0][:, 6:]                        # (8, 2), orthogonal to range(C)
    assert np.abs(d.gain @ null).max() <= 1e-9 * np.abs(d.gain).max()
    paper = build_model(rigs['paper'])   # six probes, full rank: placed as before
    assert obs.output_row_space(obs.design_observer(paper, reduce_model(paper, 6),
                                                    16).model.c) is None
    lq = dataclasses.replace(obs.ObserverSettings(), gain_design='lq')
    d_lq = obs.design_observer(model, reduced, 16, settings=lq)
    assert d_lq.gain.shape == (d_lq.model.n_states, 8)
    assert np.all(d_lq.poles.real < 0) and d_lq.observability_margin > 1e-3


def test_the_contract_rejects_a_six_probe_block_for_a_two_pair_rig(rigs):
    two, paper = rigs['two'], rigs['paper']
    spec = contract.probes_spec(two)
    assert spec.label == LABEL_2 and spec.topic == '/rig/probes'
    assert contract.probes_spec(paper) is contract.PROBES
    assert contract.rig_streams(two)['/rig/probes'] == spec
    assert contract.probes_spec(4).names == ('t',) + tuple(f'y{i}' for i in range(1, 9))
    block = np.column_stack([np.arange(5) * 1e-3, np.zeros((5, 6))])
    with pytest.raises(ValueError, match=r'3 probe pairs, 6 probes, the rig config has 2 '
                                         r'pairs, 4 probes'):
        contract.check_stream_block(block, contract.PROBES.channels, spec, 1e-3)
    contract.check_stream_block(block[:, :5], spec.channels, spec, 1e-3)
    with pytest.raises(ValueError, match=r'expected \(n, 5\)'):
        RigBlockAssembler(rig=two).add(spec.topic, block)
    with pytest.raises(ValueError, match='probe pairs: expected a rig config or a count'):
        contract.probes_spec(0)


def test_bag_round_trip_of_a_two_pair_record(rigs, tmp_path):
    two = rigs['two']
    rec = sim_mod.simulate(two, None, 0.2, sim_mod.load_simulation().amb, _quiet())
    assert rec.n_probe_pairs == 2
    path = tmp_path / 'two'
    bag.write_rig_record(path, rec, 50, info={'rig': to_dict(two)})
    for rig in (None, two):   # None: the bag's /rig/info rig
        back = bag.read_rig_record(path, rig)
        for name in ('t_s', 'probes_m', 'amb_force_n', 'shaft_angle_rad', 'shaft_speed_rad_s'):
            np.testing.assert_array_equal(getattr(back, name), getattr(rec, name))
    with pytest.raises(bag.BagError, match=r'2 probe pairs, 4 probes, the rig config has 3'):
        bag.read_rig_record(path, rigs['paper'])
    # a RigRecord is (n, 2P): an odd column count is refused
    with pytest.raises(ValueError, match='two columns per probe pair'):
        RigRecord(rec.t_s, rec.probes_m[:, :3], rec.amb_force_n, rec.shaft_angle_rad,
                  rec.shaft_speed_rad_s)


def _gaussian_windows(n, n_probes, rng):
    """Healthy windows y (n, 4, 2P) complex: white 1e-8 m on every real coordinate."""
    z = 1e-8 * rng.standard_normal((n, 4, 2 * n_probes))
    return z[..., :n_probes] + 1j * z[..., n_probes:]


def test_a_baseline_learned_on_three_pairs_is_refused_for_a_two_pair_rig(rigs, tmp_path):
    mon = settings_mod.load_monitor()
    paper, two = rigs['paper'], rigs['two']
    candidates = tuple(range(4, 29, 4))   # 7 >= 6 probes
    matched = {}
    for name, rig in (('paper', paper), ('two', two)):
        model = build_model(rig)
        designs = bank_mod.ObserverBank(model, candidates).designs
        matched[name] = MatchedLocaliser(model, designs, window_samples=2000)
    assert change.matched_probes(matched['paper']) == 6
    assert change.matched_probes(matched['two']) == 4
    settings = dataclasses.replace(mon.change, monte_carlo_draws=2000)
    rig_fp, mon_fp = baselines.fingerprint(paper, mon)
    base = change.learn_baseline(
        _gaussian_windows(130, 6, np.random.default_rng(1)), window_s=2.0, hop_s=2.0,
        speed_rad_s=2 * np.pi * SPEED_HZ, matched=matched['paper'], detector_harmonics=(2, 3, 4),
        false_alarm_rate=1e-3, rig=rig_fp, monitor=mon_fp, settings=settings)
    assert base.n_probes == 6 and base.covariance.shape == (4, 12, 12)
    path = base.save(tmp_path / 'b.json')
    assert json.loads(path.read_text())['n_probe_pairs'] == 3
    baselines.LearnedBaseline.load(path, rig_fp, mon_fp)
    with pytest.raises(baselines.BaselineError, match=r'learned on 3 probe pairs \(6 probes\), '
                                                      r'the rig has 2 \(4 probes\)'):
        baselines.LearnedBaseline.load(path, baselines.fingerprint(two, mon)[0], mon_fp)
    with pytest.raises(baselines.BaselineError, match=r'learned on 3 probe pairs \(6 probes\), '
                                                      r'the bank reads 2 \(4 probes\)'):
        change.ChangeMonitor(base, matched['two'], settings=settings)
    # learned on the two-pair bank: 8 x 8 covariances, and the windows need 4 probes
    two_fp = baselines.fingerprint(two, mon)[0]
    small = change.learn_baseline(
        _gaussian_windows(130, 4, np.random.default_rng(2)), window_s=2.0, hop_s=2.0,
        speed_rad_s=2 * np.pi * SPEED_HZ, matched=matched['two'], detector_harmonics=(2, 3, 4),
        false_alarm_rate=1e-3, rig=two_fp, monitor=mon_fp, settings=settings)
    assert small.covariance.shape == (4, 8, 8) and small.probe_noise_m().shape == (4, 4)
    back = baselines.LearnedBaseline.load(small.save(tmp_path / 's.json'), two_fp, mon_fp)
    np.testing.assert_array_equal(back.covariance, small.covariance)
    stats = change.ChangeMonitor(back, matched['two'], settings=settings).statistics(
        _gaussian_windows(1, 4, np.random.default_rng(3))[0])
    assert np.isfinite(stats['glr']) and np.isfinite(stats['hotelling'])
    with pytest.raises(ValueError, match=r'y must be \(n, H, 4\)'):
        change.learn_baseline(
            _gaussian_windows(130, 6, np.random.default_rng(1)), window_s=2.0, hop_s=2.0,
            speed_rad_s=2 * np.pi * SPEED_HZ, matched=matched['two'],
            detector_harmonics=(2, 3, 4), false_alarm_rate=1e-3, rig=two_fp, monitor=mon_fp,
            settings=settings)


def _pulse(angle, notch_rad, volts=5.0, ramp=0.6, width=1.0):
    """Keyphasor voltage: rises through volts/2 at angle = notch (mod 2 pi), linear ramps."""
    psi = np.mod(angle - notch_rad + np.pi, 2 * np.pi) - np.pi
    rise = np.clip(0.5 + psi / ramp, 0.0, 1.0)
    fall = np.clip(0.5 + (width - psi) / ramp, 0.0, 1.0)
    return volts * rise * fall


def test_daq_import_of_two_pairs(rigs, tmp_path):
    """Two +45 / -45 deg pairs in um: import-daq with the two-pair rig gives y1..y4 [m]."""
    n, rate = 600, 1000.0
    t = np.arange(n) / rate
    angle = 2 * np.pi * SPEED_HZ * t
    xy = [(10.0 * np.cos(angle), 20.0 * np.sin(angle)),     # um
          (-5.0 * np.sin(angle), 7.0 * np.cos(2 * angle))]
    cols = {'Time': t}
    for i, (x, y) in enumerate(xy, start=1):
        cols[f'P{i}A'] = (x + y) * SQ          # at +45 deg from +y: x sin45 + y cos45
        cols[f'P{i}B'] = (y - x) * SQ          # at -45 deg
    cols.update(FX=np.ones(n), FY=-np.ones(n), KP=_pulse(angle, 0.0))
    csv = tmp_path / 'two.csv'
    np.savetxt(csv, np.column_stack(list(cols.values())), delimiter=',', header=','.join(cols),
               comments='', fmt='%.15g')
    mapping = {'time': {'column': 'Time', 'unit': 's'},
               'probes': [{'channels': [f'P{i}A', f'P{i}B'], 'angles_deg': [45, -45],
                           'unit': 'um'} for i in (1, 2)],
               'amb': {'fx': 'FX', 'fy': 'FY', 'unit': 'N'},
               'keyphasor': {'channel': 'KP', 'threshold_v': 2.5, 'edge': 'rising',
                             'notch_angle_deg': 0.0}}
    map_path = tmp_path / 'map.yaml'
    map_path.write_text(yaml.safe_dump({'daq_map': mapping}))
    # the map's pair count against the rig's, named
    table = daq.read_daq_table(csv)
    with pytest.raises(daq.DaqError, match=r'2 probe pair\(s\) .* the rig config has 3'):
        daq.daq_to_record(table, daq.load_daq_map(map_path), rig=rigs['paper'])
    out = tmp_path / 'bag'
    assert cli.main(['import-daq', str(csv), '--map', str(map_path), '--out', str(out),
                     '--rig-config', str(rigs['two_path'])]) == 0
    rec = bag.read_rig_record(out)   # the bag's /rig/info rig: two pairs
    assert rec.probes_m.shape == (n, 4)
    want = np.column_stack([c * 1e-6 for pair in xy for c in pair])
    np.testing.assert_allclose(rec.probes_m, want, rtol=0, atol=1e-12 * np.abs(want).max())
    # without the rig the bag could not say it has two pairs: refused, naming the count
    assert cli.main(['import-daq', str(csv), '--map', str(map_path),
                     '--out', str(tmp_path / 'bag2')]) == 2
    assert not (tmp_path / 'bag2').exists()


def _two_pair_rig_file(tmp_path):
    return _rig_yaml(tmp_path, 'rig_two', lambda probes: probes[:2])


@pytest.mark.ros
def test_rig_and_bank_nodes_on_a_two_pair_rig(tmp_path):
    """The rig node publishes t + 4 probe channels; a bank on that rig processes them all."""
    from diagnostic_msgs.msg import DiagnosticArray
    from graph_helpers import Listener
    from graph_helpers import NodeProcess
    from std_msgs.msg import Float64MultiArray

    rig_file = str(_two_pair_rig_file(tmp_path))
    estimates = f'{contract.candidate_namespace(16)}/estimates'
    listener = Listener('two_pair_listener')
    for topic in (*contract.RIG_STREAMS, estimates):   # all three: the rig waits for it too
        listener.subscribe(Float64MultiArray, topic)
    listener.subscribe(DiagnosticArray, contract.DIAGNOSTICS_TOPIC)
    bank = NodeProcess('observer_bank', {'rig_config': rig_file, 'candidates': [8, 16, 24]},
                       tmp_path, node_name='bank_two_pairs')
    procs = [bank]

    def bank_status():   # the observers' statuses (the only node with candidates)
        return [s for m in listener.messages[contract.DIAGNOSTICS_TOPIC] for s in m.status
                if any(kv.key == 'candidate node' for kv in s.values)]

    def processed(status):
        values = {kv.key: kv.value for kv in status.values}
        return int(values.get('samples processed', 0))

    n = 1500
    try:
        # the rig starts once the bank and this listener take its streams; the bank's
        # estimates go out only to matched subscribers, so this listener must see them first
        listener.spin_until(lambda: listener.node.count_publishers(estimates) >= 1, 60.0,
                            'the bank publishing estimates', procs)
        rig = NodeProcess('rig', {'rig_config': rig_file, 'duration_s': 2.0,
                                  'crack_depth': 0.0, 'wait_for_subscribers': 2}, tmp_path,
                          node_name='rig_two_pairs')
        procs.append(rig)
        listener.spin_until(
            lambda: sum(m.layout.dim[0].size for m in listener.messages[estimates]) >= n
            and any(processed(s) >= n for s in bank_status()),
            120.0, 'estimates of 1.5 s and the bank diagnostics', procs)
    finally:
        for p in procs:
            assert p.stop() == 0, p.log()
        listener.close()
    probes = [contract.decode_multiarray(m) for m in listener.messages[contract.PROBES.topic]]
    assert {contract.format_channel_label(c) for _b, c in probes} == {LABEL_2}
    assert all(b.shape[1] == 5 for b, _c in probes)
    est = np.vstack([contract.decode_multiarray(m)[0] for m in listener.messages[estimates]])
    assert est.shape[0] >= n and np.isfinite(est).all()
    done = [s for s in bank_status() if processed(s) >= n]
    assert {int(kv.value) for s in done for kv in s.values if kv.key == 'candidate node'} \
        == {8, 16, 24}
    for status in bank_status():
        values = {kv.key: kv.value for kv in status.values}
        assert int(values['rejected blocks']) == 0, values


@pytest.mark.parametrize('nodes', ['8,49', '8,20,28,49', '28'])
def test_import_ross_writes_one_pair_per_probe_node(tmp_path, nodes):
    toml = pathlib.Path(__file__).resolve().parents[1] / 'config/ross/compressor_example.toml'
    out = tmp_path / 'rig.yaml'
    assert cli.main(['import-ross', str(toml), '--out', str(out), '--probe-nodes', nodes]) == 0
    rig = load_rig(out)
    assert [p.node for p in rig.probes] == [int(n) for n in nodes.split(',')]
    assert build_model(rig).probe_selection.shape[0] == 2 * rig.n_probe_pairs
