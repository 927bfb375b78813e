# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The observers' shared pipeline (`nodes.observer.BankPipeline`) against the core, exactly.

Real rclpy nodes in this process (their own context), fed decoded rig blocks as the
subscriptions would hand them over; what each observer node publishes as indicator windows is
compared with the core run offline on the same samples:

- a candidate whose estimates turn non-finite restarts alone: the others' windows are the
  uninterrupted bank's, its own are those of a fresh observer from the next sample;
- a speed step restarts every observer at the step's sample: the windows before it are the
  bank's on the samples up to the step, those after it a fresh bank's from the step; every
  sample is processed.
"""

import dataclasses

from graph_helpers import Listener
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.monitor import scheduled
from rotor_crack_monitor.core.monitor.indicators import IndicatorAccumulator
from rotor_crack_monitor.core.rig import simulator as rig_mod
from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.observer import BankPipeline
from rotor_crack_monitor.nodes.observer import Observer
from rotor_crack_monitor.nodes.observer import SharedModels

pytestmark = pytest.mark.ros

CANDIDATES = [8, 16, 24]
BLOCK = 50
SCHEDULED = """monitor:
  candidates: [8, 16, 24]
  schedule:
    speed_range_hz: [20.0, 30.0]
    speed_grid_step_hz: 5.0
"""


@pytest.fixture
def context():
    listener = Listener('pipeline_test')   # only for its own rclpy context
    yield listener.context
    listener.close()


def _pipeline(context, monitor_config=''):
    """Build a pipeline and its observer nodes, recording each node's published window rows."""
    shared = SharedModels('', monitor_config)
    pipeline = BankPipeline(Node('pipeline_holder', context=context), shared, CANDIDATES)
    rows = {q: [] for q in CANDIDATES}
    for q in CANDIDATES:
        obs = Observer(pipeline, node_name=f'observer_q{q:02d}', context=context,
                       parameter_overrides=[Parameter('candidate', value=q)])
        publish = obs.publish_window

        def record(row, q=q, publish=publish):
            rows[q].append(np.array(row[0]))
            publish(row)
        obs.publish_window = record
    return shared, pipeline, rows


def _feed(pipeline, record, before_block=None):
    """Hand `record` over as 50-sample messages of the three streams."""
    for b, block in enumerate(record.blocks(BLOCK)):
        if before_block is not None:
            before_block(b)
        for topic, arr in contract.rig_record_blocks(block).items():
            spec = contract.RIG_STREAMS[topic]
            pipeline.on_decoded(spec, (arr, list(spec.channels)))


def _offline_rows(shared, record, candidates, pieces):
    """Return the indicator rows of a fresh bank and windows on each piece (start, stop)."""
    monitor = shared.monitor
    out = []
    for start, stop in pieces:
        bank = scheduled.build_bank(shared.model, dataclasses.replace(
            monitor, candidates=tuple(candidates)), reduced=shared.reduced)
        acc = IndicatorAccumulator(monitor.indicators, bank.sample_period_s)
        for block in record.samples(start, stop).blocks(BLOCK):
            out += [contract.indicators_to_rows(w.indicators) for w in
                    acc.update(bank.update(block))]
    return out


def _assert_rows(got, want):
    assert len(got) == len(want) > 0
    got, want = np.array(got), np.array(want)
    np.testing.assert_array_equal(got[:, 0], want[:, 0])   # the same window ends
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())


def test_non_finite_candidate_restarts_alone(context):
    shared, pipeline, rows = _pipeline(context)
    record = rig_mod.simulate(load_rig(), rig_mod.CrackSpec(16, 0.4), 9.0)
    bad_block = 81   # samples 4050..4099: candidate 16's estimates are not finite there

    def poison(b):
        if b == bad_block:
            bank = pipeline.bank   # candidate 16 as an overflowing state would leave it
            bank._set_state(np.full((1, bank.n_states), np.nan), bank._w_last, [1])
    _feed(pipeline, record, poison)
    obs = pipeline.observers
    n = len(record)
    assert [o.restarts for o in obs] == [0, 1, 0]
    assert [o.samples_processed for o in obs] == [n, n - BLOCK, n]
    assert 'estimates not finite' in obs[1].diagnostic_status().message
    full = _offline_rows(shared, record, CANDIDATES, [(0, n)])
    for j in (0, 2):   # not interrupted
        _assert_rows(rows[CANDIDATES[j]], [r[j] for r in full])
    restart = (bad_block + 1) * BLOCK
    before = [r[1] for r in full if r[1][0] < bad_block * BLOCK * 1e-3]
    after = [r[0] for r in _offline_rows(shared, record, [16], [(restart, n)])]
    assert len(before) == 2 and len(after) == 2   # ends 2.999, 3.999 | 7.999, 8.999 s
    _assert_rows(rows[16], before + after)


def test_speed_step_restarts_at_its_sample(context, tmp_path):
    cfg = tmp_path / 'monitor.yaml'
    cfg.write_text(SCHEDULED)
    profile = tmp_path / 'step.csv'
    profile.write_text('t_s,speed_hz\n0,25\n4.0,25\n4.001,28\n9,28\n')
    shared, pipeline, rows = _pipeline(context, str(cfg))
    assert pipeline.scheduled
    sim_cfg = rig_mod.load_simulation()
    sim = rig_mod.RigSimulator(load_rig(), rig_mod.CrackSpec(16, 0.4), sim_cfg.amb,
                               sim_cfg.settings, None,
                               speed_profile=SpeedProfile.parse(str(profile)))
    record = sim.advance(9000)
    step = 4001   # the first sample at 28 Hz
    assert np.abs(np.diff(record.shaft_speed_rad_s)).argmax() + 1 == step
    _feed(pipeline, record)
    obs = pipeline.observers
    assert pipeline.speed_steps == 1 and pipeline.gaps == 0
    assert [o.restarts for o in obs] == [1, 1, 1]
    assert [o.samples_processed for o in obs] == [len(record)] * 3   # nothing lost
    assert [o.off_speed_blocks for o in obs] == [0, 0, 0]            # 25, 28 Hz in range
    status = obs[1].diagnostic_status()
    assert 'speed step of 3 Hz at t = 4.0010 s (25.000 -> 28.000 Hz' in status.message
    want = _offline_rows(shared, record, CANDIDATES, [(0, step), (step, len(record))])
    assert [r[0][0] for r in want] == pytest.approx([2.999, 3.999, 7.999, 8.999])
    for j, q in enumerate(CANDIDATES):
        _assert_rows(rows[q], [r[j] for r in want])


def test_parameters_reach_the_pipeline(context):
    """A set speed_step_hz or speed_tolerance takes effect; the stream uses the smallest step."""
    _shared, pipeline, _rows = _pipeline(context)
    obs = pipeline.observers
    assert pipeline.stream.speed_step_rad_s == pytest.approx(2 * np.pi * 1.0)
    obs[0].set_parameters([Parameter('speed_step_hz', value=5.0),
                           Parameter('speed_tolerance', value=0.1)])
    assert pipeline.stream.speed_step_rad_s == pytest.approx(2 * np.pi * 1.0)   # the others: 1 Hz
    for o in obs[1:]:
        o.set_parameters([Parameter('speed_step_hz', value=3.0)])
    assert pipeline.stream.speed_step_rad_s == pytest.approx(2 * np.pi * 3.0)
    assert pipeline.speed_tolerance.tolist() == [0.1, 0.05, 0.05]
    assert not obs[0].set_parameters([Parameter('speed_step_hz', value=-1.0)])[0].successful
    assert pipeline.stream.speed_step_rad_s == pytest.approx(2 * np.pi * 3.0)


def test_status_refreshed_in_place_says_what_a_new_one_says(context):
    """`NodeStatus` (reused every period) gives the fields `diagnostic_status` builds anew."""
    from rotor_crack_monitor.nodes import common

    node = Node('status_test', namespace='/machine_a', context=context)
    reused = common.NodeStatus(node)

    def fields(status):
        return (status.level, status.name, status.message, status.hardware_id,
                [(kv.key, kv.value) for kv in status.values])

    for level, message, values in (
            (common.OK, 'running', {'samples processed': 10, 'speed (Hz)': '27.0000'}),
            (common.WARN, 'gap', {'samples processed': 20, 'speed (Hz)': ''}),
            (common.ERROR, 'other keys', {'rate mismatch blocks': 3})):
        got = fields(reused.update(level, message, values))
        assert got == fields(common.diagnostic_status(node, level, message, values))
    assert got[1] == 'machine_a/status_test' and got[3] == 'rotor_crack_monitor/machine_a'
    assert got[0] == bytes([2]) and got[4] == [('rate mismatch blocks', '3')]
    node.destroy_node()
