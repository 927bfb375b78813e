# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The player and the recorder across processes on a real ROS graph: replay, record, compare."""

from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io.contract import decode_multiarray

pytestmark = pytest.mark.ros


def synthetic_record(n=400, rate_hz=1000.0):
    """Return a rig record with distinct values in every channel (not physics, just data)."""
    t = np.arange(n) / rate_hz
    rng = np.random.default_rng(7)
    return RigRecord(t_s=t, probes_m=rng.normal(size=(n, 6)) * 1e-5,
                     amb_force_n=rng.normal(size=(n, 2)), shaft_angle_rad=2 * np.pi * 27 * t,
                     shaft_speed_rad_s=np.full(n, 2 * np.pi * 27))


def test_replay_is_recorded_sample_for_sample(tmp_path):
    """Every sample the player publishes reaches the recorder's bag unchanged."""
    source = tmp_path / 'source_bag'
    record = synthetic_record()
    bagio.write_rig_record(source, record, block_size=50, info={'case': 'synthetic'})

    listener = Listener()
    for topic in ('/rig/probes', '/rig/amb_force', '/rig/shaft'):  # player waits for all
        listener.subscribe(Float64MultiArray, topic)
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'recorded',
                                        'topics': ['/rig/*']}, tmp_path)
    player = NodeProcess('player', {'bag': str(source), 'rate': 4.0,
                                    'wait_for_subscribers': 2}, tmp_path)
    try:
        listener.spin_until(lambda: len(listener.messages['/rig/probes']) == 8, 60.0,
                            'all 8 probe blocks', [recorder, player])
        assert player.wait(30.0) == 0
    finally:
        player.stop()
        assert recorder.stop() == 0
        listener.close()

    live = np.concatenate([decode_multiarray(m)[0] for m in listener.messages['/rig/probes']])
    np.testing.assert_array_equal(live[:, 1:], record.probes_m)
    recorded = bagio.read_rig_record(tmp_path / 'recorded')
    np.testing.assert_array_equal(recorded.t_s, record.t_s)
    np.testing.assert_array_equal(recorded.probes_m, record.probes_m)
    np.testing.assert_array_equal(recorded.amb_force_n, record.amb_force_n)
    np.testing.assert_array_equal(recorded.shaft_angle_rad, record.shaft_angle_rad)
    assert bagio.read_rig_info(tmp_path / 'recorded') == {'case': 'synthetic'}


def test_recorder_never_overwrites(tmp_path):
    """A bag name that exists makes the recorder fail with a message, the bag untouched."""
    existing = tmp_path / 'taken'
    bagio.write_rig_record(existing, synthetic_record(20), block_size=10)
    before = sorted((p.name, p.stat().st_size) for p in existing.iterdir())
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'taken'},
                           tmp_path)
    code = recorder.wait(30.0)
    recorder.stop()
    assert code != 0
    assert 'already exists' in recorder.log()
    assert sorted((p.name, p.stat().st_size) for p in existing.iterdir()) == before
