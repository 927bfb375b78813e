# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The order_tracker node on a real graph: the rig on a speed ramp, the tracker, a listener.

The rig runs `ramp:20:30:4` (20 -> 30 Hz in 4 s) for 3 s of rig time; the listener records
the rig streams and `/crack_monitor/orders`. The rows' speeds follow the ramp (closed form),
the block ends the closed-form angle, and every row equals `track_orders` on the probes the
listener received, bit for bit.
"""

from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from rotor_crack_monitor.core.monitor.order_tracking import track_orders
from rotor_crack_monitor.io import contract

pytestmark = pytest.mark.ros

DURATION_S = 3.0
REVOLUTIONS = 8.0


def _blocks(messages):
    return np.vstack([contract.decode_multiarray(m)[0] for m in messages])


def test_orders_of_a_ramp_follow_the_speed_and_equal_track_orders(tmp_path):
    listener = Listener('orders_listener')
    for spec in contract.RIG_STREAMS.values():
        listener.subscribe(Float64MultiArray, spec.topic)
    listener.subscribe(Float64MultiArray, contract.ORDERS_TOPIC)
    tracker = NodeProcess('order_tracker', {'revolutions': REVOLUTIONS}, tmp_path)
    rig = NodeProcess('rig', {'speed_profile': 'ramp:20:30:4', 'duration_s': DURATION_S,
                              'rate': 1.0, 'wait_for_subscribers': 2}, tmp_path)
    n_samples = int(round(DURATION_S * 1000))
    # 20 -> 27.5 Hz over 3 s: 71.25 revolutions, 8 complete blocks of 8
    n_rows = 8

    def complete():
        return (all(sum(m.layout.dim[0].size for m in listener.messages[topic]) >= n_samples
                    for topic in contract.RIG_STREAMS)
                and len(listener.messages[contract.ORDERS_TOPIC]) >= n_rows)

    try:
        listener.spin_until(complete, 120.0, 'the rig run and its order rows', (rig, tracker))
        assert rig.wait(30.0) == 0, rig.log()
    finally:
        rig.stop()
        rc = tracker.stop()
        listener.close()
    assert rc == 0, tracker.log()
    probes = _blocks(listener.messages[contract.PROBES.topic])
    shaft = _blocks(listener.messages[contract.SHAFT.topic])
    assert probes.shape == (n_samples, 7)
    np.testing.assert_array_equal(probes[:, 0], shaft[:, 0])
    t, angle, speed = shaft[:, 0], shaft[:, 1], shaft[:, 2]

    msgs = listener.messages[contract.ORDERS_TOPIC]
    assert len(msgs) == n_rows
    decoded = [contract.decode_multiarray(m) for m in msgs]
    assert all(tuple(ch) == contract.order_channels((1, 2)) for _b, ch in decoded)
    rows = np.vstack([b for b, _ch in decoded])
    got = contract.orders_from_rows(rows, decoded[0][1])

    # speeds follow the ramp: the mean of a linear speed over a block is its speed at the mean
    # time (t on the rig clock, the ramp starting at t = 0)
    np.testing.assert_allclose(got['speed_hz'], 20.0 + 10.0 * got['t_s'] / 4.0, atol=1e-9)
    assert np.all(np.diff(got['speed_hz']) > 0.5)
    # block b ends with the last sample before the shaft completes 8 (b + 1) revolutions of
    # the closed-form angle 2 pi (20 t + 1.25 t^2) (from the first sample's angle)
    t0 = t[0]
    revs0 = 20.0 * t0 + 1.25 * t0 ** 2
    t_cross = (-20.0 + np.sqrt(400.0 + 5.0 * (revs0 + REVOLUTIONS * np.arange(1, n_rows + 1))))
    t_cross /= 2.5
    assert np.all(got['t_end_s'] <= t_cross + 1e-9)
    assert np.all(t_cross - got['t_end_s'] < 1e-3 + 1e-9)

    # the rows are track_orders on the samples the rig published, bit for bit
    track = track_orders(t, probes[:, 1:], angle, speed, orders=(1, 2),
                         revolutions=REVOLUTIONS)
    assert track.speed_hz.size == n_rows
    np.testing.assert_array_equal(rows, contract.orders_to_rows(track))
    np.testing.assert_allclose(got['vectors_m'], track.vectors_m, rtol=0,
                               atol=1e-12 * np.abs(track.vectors_m).max())
    # a cracked rotor's 1X is what the plot is for: microns, not zeros
    assert np.all(np.abs(track.vectors_m[:, 0]) > 1e-7)
