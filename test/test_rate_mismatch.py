# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A live observer fed at a DAQ rate (2560 Hz): ERROR naming both rates, or designed at it.

The live observers do not resample (`nodes/observer.py`): rig streams at another rate than
`observer.sample_rate_hz` are rejected with an ERROR on `/diagnostics` that names the remedy;
with `observer.sample_rate_hz: 2560` in its monitor config the node runs at that rate.
"""

from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from test_robust_inputs import _await
from test_robust_inputs import BLOCK
from test_robust_inputs import Diagnostics
from test_robust_inputs import OK
from test_robust_inputs import Rig
from test_robust_inputs import SPEED

from rotor_crack_monitor.io import contract

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ERROR = 2


class RateRig(Rig):
    """The stand-in rig of test_robust_inputs at a chosen sample rate."""

    rate_hz = 1000.0

    def blocks(self, k=None):
        """Return {topic: (50, c) array} of the block starting at sample k, at rate_hz."""
        k = self.k if k is None else k
        t = (k + np.arange(BLOCK)) / self.rate_hz
        ph = self.speed * t
        orbit = [1e-5 * np.cos(ph + j) for j in range(6)]
        return {contract.PROBES.topic: np.column_stack([t] + orbit),
                contract.AMB_FORCE.topic: np.column_stack([t, 0 * t, 0 * t]),
                contract.SHAFT.topic: np.column_stack([t, ph, np.full(BLOCK, self.speed)])}


def _start(tmp_path, params):
    listener = Listener('rate_mismatch_test')
    rig = RateRig(listener)
    diags = Diagnostics(listener)
    obs = NodeProcess('observer', dict(candidate=16, **params), tmp_path)
    listener.spin_until(lambda: all(p.get_subscription_count() >= 1
                                    for p in rig.pubs.values()), 60.0, 'observer', [obs])
    listener.spin_until(lambda: diags.count('observer') >= 1, 30.0, 'diagnostics', [obs])
    return listener, rig, diags, obs


def test_observer_at_1khz_rejects_2560hz_with_an_error_then_recovers(tmp_path):
    listener, rig, diags, obs = _start(tmp_path, {})
    try:
        rig.rate_hz = 2560.0
        status = _await(listener, rig, diags, 'observer', ERROR,
                        ['rig streams at 2560 Hz', 'observers designed at 1000 Hz',
                         'observer.sample_rate_hz: 2560'], procs=[obs])
        assert int(status[2]['samples processed']) == 0
        assert int(status[2]['rate mismatch blocks']) > 0
        rig.rate_hz, rig.k = 1000.0, 0   # a new run at the right rate
        ok = _await(listener, rig, diags, 'observer', OK, ['running'], procs=[obs])
        assert int(ok[2]['samples processed']) > 0
        assert obs.proc.poll() is None, obs.log()
    finally:
        assert obs.stop() == 0, obs.log()
        listener.close()


def test_observer_designed_at_2560hz_runs_at_that_rate(tmp_path):
    cfg = tmp_path / 'monitor.yaml'
    cfg.write_text('monitor:\n  observer:\n    sample_rate_hz: 2560.0\n')
    listener, rig, diags, obs = _start(tmp_path, {'monitor_config': str(cfg)})
    try:
        rig.rate_hz = 2560.0
        rig.speed = SPEED
        ok = _await(listener, rig, diags, 'observer', OK, ['running'], procs=[obs])
        assert int(ok[2]['samples processed']) > 0
        assert int(ok[2]['rate mismatch blocks']) == 0
    finally:
        assert obs.stop() == 0, obs.log()
        listener.close()
