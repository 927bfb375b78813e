# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The result topics lose no row to a subscriber stalled for seconds (the soak's missing rows).

The ten-hour soak at 10 x (docs/results/README.md#soak) lost 7 of 35995 location rows in the
recorder while its host was overloaded. A starved process does not empty its transport's
receive queue (Fast DDS's shared-memory port, a UDP socket), so samples that arrive
meanwhile are dropped there and must be resent from the *writer's* history, which with
KEEP_LAST holds only the last `depth` samples: at depth 10, 1 s of windows at 10 x. Here the
recorder process is frozen (SIGSTOP) while this process publishes `ROWS_STALLED` location rows
with the result QoS (`common.status_qos`), more than a shared-memory port holds (512
descriptors); after SIGCONT every row must be on the recorder's bag, in order.
"""

import os
import signal
import time

from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
from test_recorder_split import recorder_status
from test_recorder_split import stamped_listener

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes import common

pytestmark = pytest.mark.ros

ROWS_BEFORE = 20       # published before the stall [-]
ROWS_STALLED = 800     # published while the recorder is frozen [-]
ROWS_AFTER = 20        # published after it resumes [-]
STALL_S = 2.0          # time the recorder is frozen [s]
ROW_CHANNELS = [contract.TIME, contract.Channel('detected', '1'),
                contract.Channel('element', '1')]


def test_rows_published_while_the_recorder_is_frozen_are_all_recorded(tmp_path):
    """Freeze the recorder 2 s under 800 location rows: every row on its bag afterwards."""
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'rows',
                                        'topics': [contract.LOCATION_TOPIC],
                                        'flush_period_s': 0.2}, tmp_path)
    listener = stamped_listener()
    publisher = listener.node.create_publisher(Float64MultiArray, contract.LOCATION_TOPIC,
                                               common.status_qos())
    n_rows = ROWS_BEFORE + ROWS_STALLED + ROWS_AFTER
    sent = 0

    def publish(count, period_s):
        nonlocal sent
        for _ in range(count):
            publisher.publish(common.block_message(np.array([[float(sent), 0.0, 0.0]]),
                                                   ROW_CHANNELS))
            sent += 1
            time.sleep(period_s)

    try:
        listener.spin_until(lambda: publisher.get_subscription_count() >= 1, 30.0,
                            'the recorder subscribed', [recorder])
        recorder.wait_for_output('recording /crack_monitor/location', 30.0)
        publish(ROWS_BEFORE, 0.01)
        os.kill(recorder.proc.pid, signal.SIGSTOP)
        try:
            publish(ROWS_STALLED, STALL_S / ROWS_STALLED)
        finally:
            os.kill(recorder.proc.pid, signal.SIGCONT)
        publish(ROWS_AFTER, 0.01)
        # resends follow the writer's heartbeat (Fast DDS: every 3 s), then a flush (0.2 s)
        listener.spin_until(lambda: any(v.get('messages written') == str(n_rows) for
                                        _t, _l, _m, v in recorder_status(listener)),
                            20.0, f'{n_rows} messages written', [recorder])
    finally:
        assert recorder.stop() == 0
        listener.close()
    rows = [float(r[0, 0]) for _topic, _t, r, _c in
            bagio.read_blocks(tmp_path / 'rows', [contract.LOCATION_TOPIC])]
    missing = sorted(set(range(n_rows)) - set(rows))
    assert not missing, f'{len(missing)} of {n_rows} rows not recorded: {missing[:10]}...'
    np.testing.assert_array_equal(rows, np.arange(n_rows))
