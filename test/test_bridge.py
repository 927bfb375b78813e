# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The Foxglove bridge on a real graph, read by a real WebSocket client on loopback.

The bridge runs as its own process; this test publishes indicator, location, order-tracking
and diagnostics messages with rclpy, connects with `websockets` (subprotocol
``foxglove.sdk.v1``), checks the advertised channels (topic, ros2msg schema, cdr), subscribes,
and decodes the binary MessageData frames with rclpy's deserialize_message back into the
published numbers. The layout file is checked against its builder and the topics it reads.
"""

import asyncio
import json
import pathlib
import re
import socket
import struct
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension
import websockets

from rotor_crack_monitor.core.monitor.indicators import Indicators
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.io.bag import typestore
from rotor_crack_monitor.nodes import bridge as bridge_mod

SUBPROTOCOL = 'foxglove.sdk.v1'
OP_MESSAGE_DATA = 0x01          # binary opcode of a MessageData frame (foxglove.sdk.v1)
INDICATORS = '/crack_monitor/q16/indicators'
LOCATION = contract.LOCATION_TOPIC
ORDERS = contract.ORDERS_TOPIC


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _listening_addresses(port):
    """Return the local IPv4 addresses listening on TCP `port`, from /proc/net/tcp."""
    found = []
    with open('/proc/net/tcp') as fh:
        next(fh)
        for line in fh:
            local, _remote, state = line.split()[1:4]
            addr, p = local.split(':')
            if int(p, 16) == port and state == '0A':  # 0A: LISTEN
                found.append(socket.inet_ntoa(struct.pack('<I', int(addr, 16))))
    return found


def _indicator_row():
    """One window's indicator row of candidate 16 with distinct, exactly representable values."""
    channels = contract.indicator_channels(4)
    row = np.arange(len(channels), dtype=float) * 0.25 + 1.0
    row[0] = 12.5                              # window end [s]
    row[contract.indicator_channels(4).index(contract.Channel('n_samples', '1'))] = 2000.0
    row[contract.indicator_channels(4).index(contract.Channel('not_ok', '1'))] = 4.0   # y3
    return row, channels


def _location_row():
    candidates = list(range(1, 32))
    channels = contract.location_channels(candidates)
    scores = np.zeros(31)
    scores[15] = 0.75
    scores[14] = 0.25
    row = np.concatenate([[12.5, 1.0, 16.0, 0.615, 0.66, 0.0, 2.4e4, 30.5], scores])
    return row, channels


def _orders_row():
    """One order-tracking row with distinct, exactly representable values."""
    channels = contract.order_channels((1, 2))
    row = np.arange(len(channels), dtype=float) * 0.5 + 1.0
    row[:3] = (12.5, 12.25, 24.75)                # t end, t mid [s], speed [Hz]
    return row, channels


class _Publisher:
    """Publishes the three messages at 20 Hz from a thread until stopped."""

    def __init__(self, listener, messages):
        self._pubs = [(listener.node.create_publisher(type(m), topic, 10), m)
                      for topic, m in messages.items()]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            for pub, msg in self._pubs:
                pub.publish(msg)
            self._stop.wait(0.05)

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5)


async def _client(port, topics, n_each, timeout_s):
    """
    Connect, wait for `topics` to be advertised, subscribe, collect `n_each` messages each.

    Returns (server_info, {topic: advertised channel}, {topic: [(log_time_ns, payload)]}).
    """
    deadline = time.monotonic() + timeout_s
    async with websockets.connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL],
                                  open_timeout=10, max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        info = None
        channels = {}
        sub_topic = {}
        got = {t: [] for t in topics}
        while any(len(v) < n_each for v in got.values()):
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f'timeout: advertised {sorted(channels)}, received '
                                     f'{ {t: len(v) for t, v in got.items()} }')
            try:
                frame = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                raise AssertionError(f'timeout: advertised {sorted(channels)}, received '
                                     f'{ {t: len(v) for t, v in got.items()} }') from None
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg['op'] == 'serverInfo':
                    info = msg
                elif msg['op'] == 'advertise':
                    new = [c for c in msg['channels'] if c['topic'] in topics
                           and c['topic'] not in channels]
                    for c in new:
                        channels[c['topic']] = c
                    if new and len(channels) == len(topics):
                        # Subscribe once all are advertised, a moment later: foxglove-sdk
                        # 0.30.3 sends the advertisement slightly before a new channel is
                        # subscribable ("attempted to subscribe to unknown channel" when a
                        # client answers within microseconds; the app never does).
                        await asyncio.sleep(0.3)
                        sub_topic = {c['id']: t for t, c in channels.items()}
                        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                            {'id': i, 'channelId': i} for i in sub_topic]}))
                continue
            assert frame[0] == OP_MESSAGE_DATA, f'unexpected binary opcode {frame[0]}'
            sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
            topic = sub_topic[sub_id]
            got[topic].append((log_time, bytes(frame[13:])))
        return info, channels, got


@pytest.mark.ros
def test_bridge_serves_decodable_indicators_location_orders_and_diagnostics(tmp_path):
    ind_row, ind_channels = _indicator_row()
    loc_row, loc_channels = _location_row()
    ord_row, ord_channels = _orders_row()
    ord_msg = Float64MultiArray()
    contract.fill_multiarray(ord_msg, ord_row[None, :], ord_channels, MultiArrayDimension)
    ind_msg = Float64MultiArray()
    contract.fill_multiarray(ind_msg, ind_row[None, :], ind_channels, MultiArrayDimension)
    loc_msg = Float64MultiArray()
    contract.fill_multiarray(loc_msg, loc_row[None, :], loc_channels, MultiArrayDimension)
    diag = DiagnosticArray()
    diag.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name='localiser',
                                    message='crack detected near element 16',
                                    hardware_id='rotor_crack_monitor')]
    port = _free_port()
    bridge = NodeProcess('bridge', {'port': port, 'discovery_period_s': 0.1}, tmp_path)
    listener = Listener('bridge_test_publisher')
    publisher = _Publisher(listener, {INDICATORS: ind_msg, LOCATION: loc_msg,
                                      ORDERS: ord_msg, '/diagnostics': diag})
    try:
        started_ns = time.time_ns()
        # the server accepts connections once the node is up
        deadline = time.monotonic() + 30
        while f'serving ws://127.0.0.1:{port}' not in bridge.log():
            assert bridge.proc.poll() is None, bridge.log()
            assert time.monotonic() < deadline, f'bridge did not start:\n{bridge.log()}'
            time.sleep(0.1)
        assert _listening_addresses(port) == ['127.0.0.1'], 'bound to loopback only'
        topics = [INDICATORS, LOCATION, ORDERS, '/diagnostics']
        try:
            info, channels, got = asyncio.run(_client(port, topics, 3, 30.0))
        except AssertionError as exc:
            raise AssertionError(f'{exc}\n--- bridge log:\n{bridge.log()[-3000:]}') from None
    finally:
        publisher.stop()
        listener.close()
        rc = bridge.stop()
    assert rc == 0, bridge.log()
    assert info is not None and info['op'] == 'serverInfo'

    # advertised as ROS 2 channels with the type's full ros2msg definition
    for topic, msgtype in ((INDICATORS, contract.FLOAT64_MULTIARRAY),
                           (LOCATION, contract.FLOAT64_MULTIARRAY),
                           (ORDERS, contract.FLOAT64_MULTIARRAY),
                           ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')):
        c = channels[topic]
        assert (c['encoding'], c['schemaName'], c['schemaEncoding']) == (
            'cdr', msgtype, 'ros2msg')
        assert c['schema'] == typestore().generate_msgdef(msgtype)[0]

    # decoded payloads equal what was published, bit for bit
    for log_time, payload in got[INDICATORS]:
        assert started_ns - 1e9 < log_time < time.time_ns()
        block, channels_rx = contract.decode_multiarray(
            deserialize_message(payload, Float64MultiArray))
        assert tuple(channels_rx) == ind_channels
        np.testing.assert_array_equal(block[0], ind_row)
        ind = contract.indicators_from_rows(block, Indicators, ('y1', 'y2', 'y3'))
        assert ind.t_end_s == 12.5 and ind.n_samples == 2000 and ind.not_ok == (('y3', ()),)
    for _log_time, payload in got[LOCATION]:
        block, channels_rx = contract.decode_multiarray(
            deserialize_message(payload, Float64MultiArray))
        assert tuple(channels_rx) == loc_channels
        np.testing.assert_array_equal(block[0], loc_row)
        names = [ch.name for ch in channels_rx]
        assert block[0, names.index('element')] == 16.0
        assert block[0, names.index('confidence')] == 0.66
        assert block[0, 8 + 15] == 0.75          # the score of candidate 16
    for _log_time, payload in got[ORDERS]:
        block, channels_rx = contract.decode_multiarray(
            deserialize_message(payload, Float64MultiArray))
        np.testing.assert_array_equal(block[0], ord_row)
        assert contract.orders_from_rows(block, channels_rx)['speed_hz'][0] == 24.75
    for _log_time, payload in got['/diagnostics']:
        msg = deserialize_message(payload, DiagnosticArray)
        assert [(s.level, s.name, s.message) for s in msg.status] == [
            (DiagnosticStatus.WARN, 'localiser', 'crack detected near element 16')]


def _walk(node):
    """Yield every dict of a nested JSON value."""
    if isinstance(node, dict):
        yield node
        for v in node.values():
            yield from _walk(v)
    elif isinstance(node, list):
        for v in node:
            yield from _walk(v)


def test_layout_file_is_current_and_reads_existing_topics():
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'foxglove_layout.json'
    layout = json.loads(path.read_text())
    assert layout == bridge_mod.build_layout(), 'regenerate: bridge.write_layout()'
    scripts = {}
    for script in layout['userScripts'].values():
        code = script['sourceCode']
        inputs = json.loads(re.search(r'export const inputs = (\[.*?\]);', code, re.S)[1])
        output = re.search(r'export const output = "(.*?)";', code)[1]
        fields = re.search(r'type Output = \{(.*?)\};', code, re.S)[1]
        scripts[output] = set(re.findall(r'(\w+): number', fields))
        for topic in inputs:      # only topics of docs/topics.md's table
            assert (topic in contract.RIG_STREAMS
                    or topic in (contract.LOCATION_TOPIC, contract.ORDERS_TOPIC)
                    or re.fullmatch(r'/crack_monitor/q\d\d/(indicators|estimates)', topic)), topic
    panels = [d for d in _walk(layout['content']) if d.get('type') == 'panel']
    kinds = {p['panelType'] for p in panels}
    assert {'Plot', 'DiagnosticsSummary', 'DiagnosticsDetail'} <= kinds
    paths = [d['value'] for p in panels for d in _walk(p['config']) if 'value' in d]
    assert len(paths) >= 20
    for value in paths:
        topic, _, field = value.partition('.')
        if topic in scripts:      # a user script's output: the field must be declared
            assert field.split('[')[0] in scripts[topic], value
        else:
            assert topic in contract.RIG_STREAMS, value
    # orbits: one XY plot per probe pair, equal scales
    orbits = [p for p in panels if p.get('title', '').startswith('orbit pair')]
    assert len(orbits) == 3
    assert all(p['config']['axisScalesMode'] == 'lockedScales' for p in orbits)
    topics = {p['config'].get('topicToRender') for p in panels}
    assert '/diagnostics' in topics
    # Bode: 1X and 2X amplitude and lag of the six probes against speed, over every row
    bode = [p for p in panels if ' against speed ' in p.get('title', '')]
    assert sorted(p['title'] for p in bode) == [
        '1X amplitude against speed [um pp]', '1X phase lag against speed [deg]',
        '2X amplitude against speed [um pp]', '2X phase lag against speed [deg]']
    for p in bode:
        config = p['config']
        assert (config['xAxisVal'], config['timeRange']) == ('custom', 'all')
        assert config['xAxisPath']['value'] == '/rcm/orders.speed_hz'
        k = p['title'][0]
        field = 'pp_um' if 'amplitude' in p['title'] else 'lag_deg'
        assert [s['value'] for s in config['paths']] == [
            f'/rcm/orders.y{q}_{k}x_{field}' for q in range(1, 7)]
    # the script reads columns of the orders rows as the contract names them
    names = {c.name for c in contract.order_channels((1, 2))}
    code = layout['userScripts']['orders']['sourceCode']
    assert {'speed', 'y1_1x_pp', 'y6_2x_lag'} <= names
    assert 'get("speed")' in code and '`${p}_${k}x_pp`' in code and '`${p}_${k}x_lag`' in code
