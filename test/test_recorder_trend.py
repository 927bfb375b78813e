# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder in trend/event mode (config/recorder_trend.yaml) on a real graph.

Rig (rate 2), 31-observer bank and localiser as processes, and two recorders: one with the
packaged trend/event parameters, one recording everything continuously (``/full``, absolute
topics). The trend bag must hold only the trend topics, with every window's location row from
the first (against this process's own subscription), an event bag the raw rig streams around
a `recorder/capture` request (against the full bag's blocks received in that window), and
the trend bag must be smaller than the full bag by the factor the topic rates give: 1 + the
raw streams' bytes per second (the rig's block rate times the CDR size of a block of each
stream, serialised here from the contract) over the trend's, over the same receive times.
(The CDR factor is the assertion; the file factor is a little lower: MCAP's bytes per message.)
"""

import time

from graph_helpers import NodeProcess
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from ruamel.yaml import YAML
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from test_recorder_events import call_capture
from test_recorder_events import received_blocks
from test_recorder_split import recorder_status
from test_recorder_split import RIG_TOPICS
from test_recorder_split import stamped_listener

from rotor_crack_monitor import paths
from rotor_crack_monitor.benchmarks import soak
from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes import common

pytestmark = pytest.mark.ros

RATE = 2.0                   # rig time per wall time [-]
DURATION_S = 16.0            # rig time [s]
BLOCK = 50                   # samples per block [-]
PRE_S = POST_S = 1.0         # event windows of receive time [s]
JITTER_S = 0.1               # receive-time difference between the two recorders [s]
FULL_TOPICS = ['/rig/*', '/crack_monitor/location', '/crack_monitor/q*/indicators',
               '/crack_monitor/orders', '/diagnostics']


def trend_parameters():
    """Return the recorder's ros__parameters of the packaged config/recorder_trend.yaml."""
    data = YAML(typ='safe').load(paths.config_path('recorder_trend.yaml').read_text())
    return data['/**/recorder']['ros__parameters']


def payload(path, t0_ns=0, t1_ns=2**63):
    """Return {topic: CDR bytes} of a bag's messages with log time in [t0_ns, t1_ns] [B]."""
    out = {}
    for topic, _msgtype, t_ns, raw in bagio.read_raw(path):
        if t0_ns <= t_ns <= t1_ns:
            out[topic] = out.get(topic, 0) + len(raw)
    return out


def raw_block_bytes():
    """Return {topic: CDR bytes of one block of BLOCK samples} of the rig streams [B]."""
    streams = contract.rig_streams(config_mod.load_rig(None))
    return {topic: len(serialize_message(common.block_message(
        np.zeros((BLOCK, len(spec.channels))), spec.channels)))
        for topic, spec in streams.items()}


def is_trend_topic(topic, patterns):
    """Return True if `topic` is one of the trend patterns (resolved in /)."""
    from rotor_crack_monitor.nodes import recorder as recorder_mod
    return recorder_mod.topic_matches(topic, patterns)


def test_trend_bag_holds_the_trend_and_events_the_raw_streams(tmp_path):
    """Only trend topics, every location row; a request's raw streams; smaller by the rates."""
    began = time.monotonic()
    trend = trend_parameters()
    n_blocks = int(DURATION_S * 1000) // BLOCK
    listener = stamped_listener()
    listener.subscribe(Float64MultiArray, contract.LOCATION_TOPIC)
    client = listener.node.create_client(Trigger, '/recorder/capture')
    recorder = NodeProcess('recorder', {
        **trend, 'output_dir': str(tmp_path), 'bag_name': 'trend', 'event_statuses': [''],
        'pre_trigger_s': PRE_S, 'post_trigger_s': POST_S, 'flush_period_s': 0.2}, tmp_path)
    full = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'full',
                                    'topics': FULL_TOPICS, 'flush_period_s': 0.2},
                       tmp_path, node_name='recorder_full',
                       extra_args=('--ros-args', '-r', '__ns:=/full'))
    bank = NodeProcess('observer_bank', {}, tmp_path)
    localiser = NodeProcess('localiser', {}, tmp_path)
    rig = NodeProcess('rig', {'duration_s': DURATION_S, 'rate': RATE, 'crack_depth': 0.0,
                              'wait_for_subscribers': 4}, tmp_path)
    procs = [recorder, full, bank, localiser, rig]
    probes = listener.messages['/rig/probes']
    locations = listener.messages[contract.LOCATION_TOPIC]
    try:
        assert client.wait_for_service(timeout_sec=30.0)
        listener.spin_until(lambda: len(probes) >= n_blocks // 2, 60.0, 'half the run', procs)
        ok, answer = call_capture(listener, client, procs)
        listener.spin_until(lambda: all(len(listener.messages[t]) == n_blocks
                                        for t in RIG_TOPICS), 60.0, 'every block', procs)
        assert rig.wait(30.0) == 0
        listener.spin_until(lambda: any(v.get('events captured') == '1'
                                        for _t, _l, _m, v in recorder_status(listener)),
                            30.0, 'the event closed', procs)
        listener.spin_until(lambda: any(v.get('messages written') for _t, _l, _m, v in
                                        recorder_status(listener)), 5.0, 'a status', procs)
        time.sleep(1.0)    # the last location rows written (flush_period_s 0.2 s)
        listener.executor.spin_once(timeout_sec=0.5)
    finally:
        for p in (rig, bank, localiser):
            p.stop()
        assert recorder.stop() == 0 and full.stop() == 0
        listener.close()
    assert ok and answer.startswith('opened '), answer
    t_request = int(answer.split(' at ')[1].split(' ns')[0])
    trend_bag, full_bag = tmp_path / 'trend', tmp_path / 'full'
    for path in (trend_bag, full_bag):
        assert soak.check_bag(path)[1] == [], path
    counts = soak.topic_totals(soak.check_bag(trend_bag)[0])
    # only the trend: every topic one of the packaged patterns, none of the raw streams
    assert all(is_trend_topic(t, trend['topics']) for t in counts), sorted(counts)
    assert not set(RIG_TOPICS) & set(counts)
    assert sum(t.endswith('/indicators') for t in counts) == 31
    # every window's location row, from the first, as this process received them
    rows = [r for _topic, _t, r, _c in bagio.read_blocks(trend_bag, [contract.LOCATION_TOPIC])]
    got_t = [float(r[0, 0]) for r in rows]
    want_t = [float(contract.decode_multiarray(m)[0][0, 0]) for m in locations]
    assert len(want_t) >= DURATION_S - 4 and got_t == want_t
    windows = YAML(typ='safe').load(paths.config_path('monitor.yaml').read_text())
    windows = windows['monitor']['indicators']
    hop, dt = windows['hop_s'], 1e-3
    t0 = min(b[1] for b in received_blocks(tmp_path / 'full')['/rig/probes'])
    # the first window: the first multiple of hop_s at or after t0 + settle_s, its last sample
    first_end = np.ceil((t0 + windows['settle_s']) / hop - 1e-9) * hop + windows['window_s'] - dt
    assert got_t[0] == pytest.approx(first_end, abs=dt / 2), (got_t[0], first_end)
    assert np.allclose(np.diff(got_t), hop)
    # the event: the raw streams the full bag received within the window, and only those
    (event,) = sorted((tmp_path / 'trend_events').iterdir())
    assert event.name.endswith('_request') and soak.check_bag(event)[1] == []
    got, ref = received_blocks(event), received_blocks(full_bag)
    lo, hi = t_request - PRE_S * 1e9, t_request + POST_S * 1e9
    for topic in RIG_TOPICS:
        firsts = {b[1] for b in got[topic]}
        inner = {b[1] for b in ref[topic] if lo + JITTER_S * 1e9 <= b[0] <= hi - JITTER_S * 1e9}
        outer = {b[1] for b in ref[topic] if lo - JITTER_S * 1e9 <= b[0] <= hi + JITTER_S * 1e9}
        assert inner <= firsts <= outer, topic
    record = bagio.read_rig_record(event)
    assert np.allclose(np.diff(record.t_s), 1e-3)          # contiguous samples
    # byte rates over the receive times both recorded: full / trend against the rates
    probe_t = [b[0] for b in ref['/rig/probes']]
    t0, t1 = probe_t[0], probe_t[-1]
    span_s = (t1 - t0) / 1e9
    trend_bytes = sum(payload(trend_bag, t0, t1).values())
    full_bytes = sum(payload(full_bag, t0, t1).values())
    raw_rate = sum(raw_block_bytes().values()) * RATE * 1000.0 / BLOCK       # [B/s]
    predicted = 1.0 + raw_rate * span_s / trend_bytes
    measured = full_bytes / trend_bytes
    files = {p.name: sum(f.stat().st_size for f in p.glob('*.mcap'))
             for p in (trend_bag, full_bag)}
    print(f'trend bag {trend_bytes / span_s / 1e3:.1f} kB/s of CDR ({files["trend"]} B of '
          f'files), full bag {full_bytes / span_s / 1e3:.1f} kB/s ({files["full"]} B), rig at '
          f'{RATE:g} x: factor {measured:.2f} measured, {predicted:.2f} from the rates; '
          f'file bytes factor {files["full"] / files["trend"]:.2f}; event {event.name} '
          f'{record.t_s[0]:.3f}..{record.t_s[-1]:.3f} s of rig time; '
          f'test {time.monotonic() - began:.1f} s')
    assert measured == pytest.approx(predicted, rel=0.05)
    # the files: MCAP adds the same bytes per message (a 31 B record header, a 16 B index
    # entry) to both, a larger share of the smaller trend messages: a factor a little lower
    assert 0.7 * predicted < files['full'] / files['trend'] <= 1.02 * predicted
