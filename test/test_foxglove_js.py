# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Our bags, bridge and layout checked by Foxglove's own TypeScript libraries (issue 14, item 7).

Node scripts in ``test/foxglove/`` (an npm project, installed by ``scripts/setup.sh`` with
``npm ci``) use what the Foxglove app uses: ``@mcap/core`` (+ ``@mcap/support``) to open the
.mcap files, ``@foxglove/rosmsg`` + ``@foxglove/rosmsg2-serialization`` to decode every ROS 2
message from the ros2msg schema in the file, ``@foxglove/ws-protocol``'s client for the live
bridge, and ``typescript`` to type-check the layout's user scripts (and to transpile the
orders script, run on order-tracking rows). The decoded values come back as JSON and are
compared with our Python reader (rosbags), number for number.
"""

import dataclasses
import json
import math
import os
import pathlib
import shutil
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from graph_helpers import Listener
from graph_helpers import NodeProcess
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension
from test_bridge import _free_port
from test_bridge import _indicator_row
from test_bridge import _location_row
from test_bridge import _Publisher

from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract

ROOT = pathlib.Path(__file__).resolve().parents[1]
JS = ROOT / 'test' / 'foxglove'
SAMPLE_BAGS = sorted(p for p in (ROOT / 'bags').iterdir() if (p / 'metadata.yaml').exists())


def _node(script, *args, timeout=120.0):
    """Run `node test/foxglove/<script> args...`; return its stdout parsed as JSON."""
    node = shutil.which('node')
    assert node, 'node is not on the PATH (the Foxglove checks need Node.js)'
    assert (JS / 'node_modules' / '@mcap' / 'core').is_dir(), (
        'test/foxglove/node_modules is missing: run bash scripts/setup.sh (npm ci)')
    proc = subprocess.run([node, str(JS / script), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=JS)
    assert proc.returncode == 0, f'{script} exited {proc.returncode}:\n{proc.stderr[-3000:]}'
    return json.loads(proc.stdout)


def _plain(value):
    """
    Return a rosbags message as JSON-like data, its fields as named in the definition.

    rosbags' dataclasses also carry `__msgtype__` and the constants (upper case in ROS 2,
    where field names must be lower case); Foxglove's decoder returns neither.
    """
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith('__') and not f.name.isupper()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None   # JSON has no NaN: the script's JSON.stringify writes it as null
    return value


def _ours(bag):
    """Return [(topic, schema name, log time [ns], plain message)] read by our Python reader."""
    store = bagio.typestore()
    return [(topic, msgtype, log_time, _plain(store.deserialize_cdr(raw, msgtype)))
            for topic, msgtype, log_time, raw in bagio.read_raw(bag)]


def _mcap_file(bag):
    files = sorted(pathlib.Path(bag).glob('*.mcap'))
    assert len(files) == 1, files
    return files[0]


def _check_bag_with_foxglove(bag):
    """Every message of `bag` decodes with Foxglove's libraries to exactly our values."""
    theirs = _node('read_bag.mjs', _mcap_file(bag))
    ours = _ours(bag)
    assert theirs['profile'] == 'ros2'
    assert int(theirs['messageCount']) == len(theirs['messages']) == len(ours)
    assert {c['topic']: c['schemaName'] for c in theirs['channels']} == bagio.bag_topics(bag)
    # nothing left undecoded but the CDR end padding (rclpy pads a message to 4 bytes)
    assert not [m for m in theirs['messages'] if not 0 <= m['trailingBytes'] < 4]
    # Same order (log time; ties by file order in both readers), same values.
    key = (lambda m: (int(m[2]), m[0]))
    ours.sort(key=key)
    theirs_rows = sorted(((m['topic'], m['schemaName'], int(m['logTime']), m['message'])
                          for m in theirs['messages']), key=key)
    for mine, fox in zip(ours, theirs_rows):
        assert mine[:3] == fox[:3]
        assert mine[3] == fox[3], (mine[0], mine[2])
    # and the block contract holds for what Foxglove decoded
    blocks = [m for m in theirs_rows if m[1] == contract.FLOAT64_MULTIARRAY]
    assert blocks
    for _topic, _type, _t, msg in blocks:
        dims = msg['layout']['dim']
        assert dims[0]['label'] == 'sample'
        assert len(msg['data']) == dims[0]['size'] * dims[1]['size']
        assert dims[1]['label'].split(',')[0] == 't[s]'
    return theirs, ours


@pytest.mark.parametrize('bag', SAMPLE_BAGS, ids=[p.name for p in SAMPLE_BAGS])
def test_sample_bag_decodes_with_foxglove_libraries(bag):
    """@mcap/core opens the sample bag; @foxglove/rosmsg2-serialization decodes ours exactly."""
    theirs, ours = _check_bag_with_foxglove(bag)
    record = bagio.read_rig_record(bag)
    probes = [m['message'] for m in theirs['messages'] if m['topic'] == '/rig/probes']
    rows = np.vstack([np.asarray(m['data']).reshape(m['layout']['dim'][0]['size'], -1)
                      for m in probes])
    np.testing.assert_array_equal(rows[:, 1:], record.probes_m)   # bit for bit


@pytest.mark.ros
def test_freshly_recorded_bag_decodes_with_foxglove_libraries(tmp_path):
    """A bag recorded live (rclpy CDR, rig streams and /diagnostics) decodes in Foxglove."""
    ns = '/machine_a'
    args = ('--ros-args', '-r', f'__ns:={ns}')
    recorder = NodeProcess('recorder', {'output_dir': str(tmp_path), 'bag_name': 'fresh',
                                        'topics': ['rig/*', '/diagnostics'],
                                        'discovery_period_s': 0.1}, tmp_path,
                           extra_args=args)
    rig = NodeProcess('rig', {'duration_s': 2.5, 'rate': 1.0, 'wait_for_subscribers': 1},
                      tmp_path, extra_args=args)
    try:
        assert rig.wait(120.0) == 0, rig.log()
        time.sleep(1.5)
    finally:
        rig.stop()
        assert recorder.stop() == 0, recorder.log()
    bag = tmp_path / 'fresh'
    theirs, ours = _check_bag_with_foxglove(bag)
    topics = {m[0] for m in ours}
    assert {f'{ns}/rig/probes', f'{ns}/rig/amb_force', f'{ns}/rig/shaft', f'{ns}/rig/info',
            '/diagnostics'} <= topics, topics
    diags = [m['message'] for m in theirs['messages'] if m['topic'] == '/diagnostics']
    assert any(s['name'] == 'machine_a/rig' and s['hardware_id'] == 'rotor_crack_monitor/machine_a'
               for d in diags for s in d['status']), diags


@pytest.mark.ros
def test_foxglove_ws_client_decodes_the_live_bridge(tmp_path):
    """@foxglove/ws-protocol's client on the bridge of /machine_a decodes our three messages."""
    ns = '/machine_a'
    ind_row, ind_channels = _indicator_row()
    loc_row, loc_channels = _location_row()
    ind_msg = Float64MultiArray()
    contract.fill_multiarray(ind_msg, ind_row[None, :], ind_channels, MultiArrayDimension)
    loc_msg = Float64MultiArray()
    contract.fill_multiarray(loc_msg, loc_row[None, :], loc_channels, MultiArrayDimension)
    diag = DiagnosticArray()
    diag.header.stamp.sec, diag.header.stamp.nanosec = 12, 500_000_000
    diag.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name='machine_a/localiser',
                                    message='crack detected near element 16',
                                    hardware_id='rotor_crack_monitor/machine_a',
                                    values=[KeyValue(key='element', value='16')])]
    port = _free_port()
    bridge = NodeProcess('bridge', {'port': port, 'discovery_period_s': 0.1}, tmp_path,
                         extra_args=('--ros-args', '-r', f'__ns:={ns}'))
    listener = Listener('foxglove_js_publisher')
    publisher = _Publisher(listener, {f'{ns}/crack_monitor/q16/indicators': ind_msg,
                                      f'{ns}/crack_monitor/location': loc_msg,
                                      '/diagnostics': diag})
    topics = ['/crack_monitor/q16/indicators', '/crack_monitor/location', '/diagnostics']
    try:
        bridge.wait_for_output(f'serving ws://127.0.0.1:{port}', 60.0)
        got = _node('ws_client.mjs', f'ws://127.0.0.1:{port}', 'foxglove.sdk.v1', 3, 60,
                    *topics, timeout=90.0)
    finally:
        publisher.stop()
        listener.close()
        rc = bridge.stop()
    assert rc == 0, bridge.log()
    assert got['serverInfo']['name'] == 'rotor_crack_monitor'
    for topic in topics:   # served without the bridge's namespace, as the layout reads them
        assert got['channels'][topic]['schema'] == bagio.typestore().generate_msgdef(
            got['channels'][topic]['schemaName'])[0]
        assert len(got['messages'][topic]) == 3
        assert all(0 <= m['trailingBytes'] < 4 for m in got['messages'][topic])
    for topic, row, channels in ((topics[0], ind_row, ind_channels),
                                 (topics[1], loc_row, loc_channels)):
        for m in got['messages'][topic]:
            msg = m['message']
            assert msg['layout']['dim'][1]['label'] == contract.format_channel_label(channels)
            assert msg['layout']['dim'][0] == {'label': 'sample', 'size': 1,
                                               'stride': len(channels)}
            assert msg['data'] == row.tolist()          # exact doubles
    for m in got['messages']['/diagnostics']:
        msg = m['message']
        assert msg['header']['stamp'] == {'sec': 12, 'nanosec': 500_000_000}
        assert msg['status'] == [{'level': 1, 'name': 'machine_a/localiser',
                                  'message': 'crack detected near element 16',
                                  'hardware_id': 'rotor_crack_monitor/machine_a',
                                  'values': [{'key': 'element', 'value': '16'}]}]


def _user_script_spec(scripts):
    """Return the check_scripts.mjs input: the scripts, their input topics and types."""
    import re
    topics = {}
    for code in scripts.values():
        inputs = json.loads(re.search(r'export const inputs = (\[.*?\]);', code, re.S)[1])
        topics.update(dict.fromkeys(inputs, contract.FLOAT64_MULTIARRAY))
    definitions = {contract.FLOAT64_MULTIARRAY:
                   bagio.typestore().generate_msgdef(contract.FLOAT64_MULTIARRAY)[0]}
    return {'scripts': scripts, 'topics': topics, 'definitions': definitions}


def test_layout_user_scripts_type_check(tmp_path):
    """The layout's TypeScript user scripts compile (tsc --strict --noEmit); a broken one not."""
    layout = json.loads((ROOT / 'config' / 'foxglove_layout.json').read_text())
    scripts = {key: s['sourceCode'] for key, s in layout['userScripts'].items()}
    assert len(scripts) == 5
    spec = tmp_path / 'spec.json'
    spec.write_text(json.dumps(_user_script_spec(scripts)))
    result = _node('check_scripts.mjs', spec, tmp_path / 'ts')
    assert result['scripts'] == list(scripts)
    assert result['diagnostics'] == []
    # The check can fail: a misspelt field, a wrong output type, a topic without a type.
    broken = {
        'field': scripts['location'].replace('m.layout.dim[1].size', 'm.layout.dims[1].size'),
        'output': scripts['location'].replace('detected: get("detected")',
                                              'detected: String(get("detected"))'),
        'topic': scripts['location'].replace('Input<"/crack_monitor/location">',
                                             'Input<"/crack_monitor/locaton">'),
    }
    spec.write_text(json.dumps(_user_script_spec(broken)))
    result = _node('check_scripts.mjs', spec, tmp_path / 'ts_broken')
    files = {pathlib.Path(d['file']).stem for d in result['diagnostics'] if d['file']}
    assert files == set(broken), result['diagnostics']


def test_orders_script_gives_the_bode_values_of_each_row(tmp_path):
    """The layout's orders script, transpiled and run, gives each row's speed, um pp and lag."""
    import re

    from rotor_crack_monitor.core.monitor.order_tracking import track_orders
    layout = json.loads((ROOT / 'config' / 'foxglove_layout.json').read_text())
    source = layout['userScripts']['orders']['sourceCode']
    t = np.arange(4000) / 1000.0
    phi = 2 * np.pi * (20.0 * t + 1.25 * t ** 2)                         # 20 -> 30 Hz
    rng = np.random.default_rng(3)
    amp, lag = rng.uniform(1e-7, 5e-6, (2, 6)), rng.uniform(0, 2 * np.pi, (2, 6))
    x = sum(amp[k - 1] * np.cos(k * phi[:, None] - lag[k - 1]) for k in (1, 2))
    track = track_orders(t, x, phi, 2 * np.pi * (20.0 + 2.5 * t), orders=(1, 2))
    rows = contract.orders_to_rows(track)
    channels = contract.order_channels((1, 2))
    label = contract.format_channel_label(channels)
    n = len(channels)
    events = [{'topic': contract.ORDERS_TOPIC, 'message': {
        'layout': {'dim': [{'label': 'sample', 'size': 1, 'stride': n},
                           {'label': label, 'size': n, 'stride': n}], 'data_offset': 0},
        'data': row.tolist()}} for row in rows]
    spec = tmp_path / 'run.json'
    spec.write_text(json.dumps({'source': source, 'events': events}))
    out = _node('run_script.mjs', spec, tmp_path / 'run')
    declared = set(re.findall(r'(\w+): number',
                              re.search(r'type Output = \{(.*?)\};', source, re.S)[1]))
    col = {c.name: i for i, c in enumerate(channels)}
    assert len(out) == len(rows) == 12
    for row, got in zip(rows, out):
        assert set(got) == declared
        assert got['speed_hz'] == row[col['speed']]
        for k in (1, 2):
            for q in range(1, 7):
                pp = row[col[f'y{q}_{k}x_pp']]
                assert got[f'y{q}_{k}x_pp_um'] == pytest.approx(pp * 1e6, rel=1e-15)
                assert got[f'y{q}_{k}x_lag_deg'] == row[col[f'y{q}_{k}x_lag']]
    # and they are the fitted vectors, in the report's units
    np.testing.assert_allclose([g['y3_2x_pp_um'] for g in out], 2e6 * amp[1, 2], rtol=1e-9)


def test_npm_project_is_pinned():
    """package.json pins exact versions of Foxglove's libraries; the lock file is committed."""
    package = json.loads((JS / 'package.json').read_text())
    lock = json.loads((JS / 'package-lock.json').read_text())
    wanted = {'@mcap/core', '@mcap/support', '@foxglove/rosmsg2-serialization',
              '@foxglove/rosmsg', '@foxglove/ws-protocol', 'typescript', 'ws'}
    assert set(package['dependencies']) == wanted
    for name, version in package['dependencies'].items():
        assert version[0].isdigit(), (name, version)     # exact, no ^ or ~
        assert lock['packages'][f'node_modules/{name}']['version'] == version
    assert os.path.exists(JS / 'node_modules' / 'typescript')
