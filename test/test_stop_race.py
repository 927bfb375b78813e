# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A stop at any moment of a node's start exits 0: the SIGINT handling of `common.run`.

The EventsExecutor registers middleware callbacks for a node's entities in one pass after
`add_node`; a context shut down during that pass (rclpy's handler, or KeyboardInterrupt) left
callbacks it no longer tracked, and the process aborted on exit (-6, "Destroying callback
manager with callbacks remaining": a CI failure of a localiser stopped right after its start).
The pass is widened here by a node with 300 subscriptions, and the SIGINT lands in its first
few milliseconds; with the old handling 4 starts in 40 aborted. And a SIGINT to a node that
finished (a rig at its duration) while its interpreter finalises is ignored: finalisation
puts the default SIGINT handling back, which would kill it (-2: a CI run of
test_namespaces).
"""

import os
import random
import signal
import subprocess
import sys
import time

import pytest

CHILD = """
import os, signal, sys, threading, time
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from rotor_crack_monitor.nodes import common

delay_s = float(sys.argv[1])


def make_nodes():
    node = Node('stop_race')
    for i in range(300):
        node.create_subscription(Float64MultiArray, f'stop_race_{i}', lambda m: None, 10)
    threading.Thread(target=lambda: (time.sleep(delay_s), os.kill(os.getpid(), signal.SIGINT)),
                     daemon=True).start()
    return [node]


raise SystemExit(common.run(make_nodes))
"""


@pytest.mark.ros
def test_sigint_during_the_executors_first_entity_update_exits_cleanly():
    """40 starts, SIGINT 0-6 ms after the node is built: every one exits 0, no abort."""
    rng = random.Random(7)
    failures = []
    for _ in range(40):
        delay_s = rng.uniform(0.0, 0.006)
        proc = subprocess.run([sys.executable, '-c', CHILD, f'{delay_s:.6f}'], env=os.environ,
                              capture_output=True, text=True, timeout=60)
        if proc.returncode != 0 or 'Traceback' in proc.stderr:
            failures.append((delay_s, proc.returncode, proc.stderr[-400:]))
    assert not failures, failures


FINISHING_CHILD = """
import sys, time
from rclpy.node import Node
from rotor_crack_monitor.nodes import common


class Finished(Node):
    finished = True   # as a rig that has published its duration

    def close(self):
        print('closing', flush=True)


class SlowToFinalise:
    def __del__(self):   # a process whose interpreter takes a while to finish (numba, DDS)
        time.sleep(2.0)


keep = SlowToFinalise()
raise SystemExit(common.run(lambda: [Finished('finishing')]))
"""


@pytest.mark.ros
def test_sigint_to_a_finished_node_while_its_process_exits_is_ignored():
    """A launcher's SIGINT to a node that finished and is exiting: exit 0, not -2."""
    proc = subprocess.Popen([sys.executable, '-c', FINISHING_CHILD], env=os.environ,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'closing', proc.stderr.read()
        time.sleep(0.5)   # in the interpreter's finalisation (SlowToFinalise.__del__)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
    finally:
        proc.kill()
