# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Every JSON the project writes is strict JSON (issue 21): no NaN, Infinity or -Infinity.

Each writer's output (stdout of ``analyze``, ``calibrate``, ``campbell`` and ``reindex``
``--json``, ``report``'s analysis.json and the JSON embedded in report.html, baseline files,
``/rig/info`` in a bag, the Foxglove layout, a benchmark's JSON table, the JSON files in the
repository) must parse with Python's ``json.loads`` refusing the three constants and with
Node's ``JSON.parse``. A number that is not finite is written as null (`core.jsonsafe`), and
the readers of those files take null where the NaN was (e.g. ``position_m`` of a healthy
record, where nothing is located).
"""

import dataclasses
import decimal
import json
import math
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest

from rotor_crack_monitor import cli
from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.core.monitor.change import LearnedBaseline
from rotor_crack_monitor.core.records import RigRecord
from rotor_crack_monitor.io import bag as bagio

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEALTHY = ROOT / 'bags' / 'healthy_27hz'
CRACKED = ROOT / 'bags' / 'crack_e16_mu040'
NODE = shutil.which('node')
NODE_PARSE = 'JSON.parse(require("fs").readFileSync(0, "utf8"))'
OMEGA = 2 * np.pi * 27.0


def machine(duration_s, seed):
    """Return a record of a synthetic healthy rotor at 1 kHz: 1X..4X runout and noise [m]."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s * 1000))) * 1e-3
    runout = 1e-6 * rng.uniform(0.2, 1.5, (4, 6)) * np.exp(2j * np.pi * rng.uniform(size=(4, 6)))
    probes = np.real(np.exp(1j * np.outer(OMEGA * t, np.arange(1, 5))) @ runout)
    probes = probes + rng.normal(0.0, 3e-7, probes.shape)
    return RigRecord(t_s=t, probes_m=probes, amb_force_n=np.zeros((t.size, 2)),
                     shaft_angle_rad=OMEGA * t, shaft_speed_rad_s=np.full(t.size, OMEGA))


def _refuse(constant):
    raise ValueError(f'non-strict JSON constant {constant}')


def strict(text, what='JSON'):
    """Return `text` parsed, after checking that Python and Node both parse it strictly."""
    try:
        data = json.loads(text, parse_constant=_refuse)
    except ValueError as exc:
        pytest.fail(f'{what}: not strict JSON for Python ({exc})')
    assert NODE, 'node is missing: this test parses every JSON with Node too'
    proc = subprocess.run([NODE, '-e', NODE_PARSE], input=text, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, f'{what}: JSON.parse refuses it: {proc.stderr[-800:]}'
    # a number beyond the float range (1e999) parses as inf in both: not written either
    assert all(not isinstance(v, float) or math.isfinite(v) for v in _walk(data)), what
    return data


def _walk(obj):
    """Yield every scalar of a parsed JSON document."""
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _walk(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk(v)
    else:
        yield obj


def _json_scripts(page):
    """Return {id: text} of the <script type="application/json"> elements of a page."""
    return dict(re.findall(r'<script type="application/json" id="([^"]+)">(.*?)</script>',
                           page, flags=re.S))


# -- core.jsonsafe --------------------------------------------------------------------------

def test_plain_non_finite_is_null_and_numpy_is_python():
    data = jsonsafe.plain({'nan': float('nan'), 'inf': math.inf, 'ninf': -math.inf,
                           'f32': np.float32(0.5), 'f32_nan': np.float32('nan'),
                           'i64': np.int64(7), 'flag': np.bool_(True), 3: (1, 2),
                           'path': pathlib.Path('a/b'),
                           'nested': [np.array([[1.0, np.nan], [np.inf, -2.0]]),
                                      {'deep': [np.float64(-np.inf)]}]})
    assert data == {'nan': None, 'inf': None, 'ninf': None, 'f32': 0.5, 'f32_nan': None,
                    'i64': 7, 'flag': True, '3': [1, 2], 'path': 'a/b',
                    'nested': [[[1.0, None], [None, -2.0]], {'deep': [None]}]}
    assert type(data['i64']) is int and type(data['flag']) is bool
    assert type(data['f32']) is float


def test_dumps_is_strict_and_keeps_the_options():
    obj = {'b': np.array([np.nan, 1.5]), 'a': np.int32(2), 'c': -np.inf}
    text = jsonsafe.dumps(obj, sort_keys=True, indent=1)
    assert strict(text) == {'a': 2, 'b': [None, 1.5], 'c': None}
    assert text.index('"a"') < text.index('"b"') < text.index('"c"')   # sort_keys kept
    assert '\n "a": 2' in text                                           # indent kept
    with pytest.raises(TypeError):      # strictness cannot be switched off
        jsonsafe.dumps(obj, allow_nan=True)


def test_dumps_raises_on_a_non_finite_number_plain_does_not_see():
    # a `default` hook runs after plain(): what it returns is still checked
    with pytest.raises(ValueError, match='JSON compliant'):
        jsonsafe.dumps({'x': decimal.Decimal('NaN')}, default=float)
    assert jsonsafe.dumps({'x': decimal.Decimal('0.25')}, default=float) == '{"x": 0.25}'


def test_write_is_strict_and_atomic(tmp_path):
    path = tmp_path / 'out.json'
    assert jsonsafe.write(path, {'v': [np.nan, np.float32(2.0)]}, indent=1) == path
    assert strict(path.read_text(), path.name) == {'v': [None, 2.0]}
    before = path.read_text()
    with pytest.raises(TypeError):
        jsonsafe.write(path, {'v': object()})
    assert path.read_text() == before                           # the old file is kept whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out.json']   # no temporary left


# -- the commands ---------------------------------------------------------------------------

def test_analyze_json_of_a_healthy_record_has_null_position(capsys):
    """Nothing located: position_m was NaN (JSON.parse refused the whole object), now null."""
    assert cli.main(['analyze', str(HEALTHY), '--json']) == 0
    res = strict(capsys.readouterr().out, 'analyze --json (healthy)')
    assert not res['detected'] and res['located_element'] is None
    assert res['position_m'] is None


def test_analyze_json_of_a_cracked_record(capsys):
    assert cli.main(['analyze', str(CRACKED), '--json']) == 0
    res = strict(capsys.readouterr().out, 'analyze --json (cracked)')
    assert res['detected'] and res['located_element'] == 16
    assert 0.0 < res['position_m'] < 1.0


def test_report_analysis_json_and_embedded_json(tmp_path, capsys):
    out = tmp_path / 'report'
    assert cli.main(['report', str(HEALTHY), '--out', str(out)]) == 0
    analysis = strict((out / 'analysis.json').read_text(encoding='utf-8'), 'analysis.json')
    assert analysis['position_m'] is None and analysis['located_element'] is None
    page = (out / 'report.html').read_text(encoding='utf-8')
    scripts = _json_scripts(page)
    assert set(scripts) == {'analysis', 'history'}
    assert strict(scripts['analysis'], 'report.html #analysis') == analysis
    history = strict(scripts['history'], 'report.html #history')
    assert len(history) == analysis['n_windows']
    assert 'No crack detected' in page            # the verdict with position_m absent


@pytest.fixture(scope='module')
def small_monitor(tmp_path_factory):
    """Return the packaged monitor config, with fewer calibration windows and draws (fast)."""
    text = packaged_config_path('monitor.yaml').read_text()
    for old, new in (('min_windows_per_dimension: 10.0', 'min_windows_per_dimension: 2.0'),
                     ('monte_carlo_draws: 20000', 'monte_carlo_draws: 2000')):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path_factory.mktemp('monitor') / 'monitor.yaml'
    path.write_text(text)
    return path


def test_calibrate_json_and_the_baseline_file(tmp_path, small_monitor, capsys):
    bag = tmp_path / 'healthy'
    bagio.write_rig_record(bag, machine(52.0, 1), 500)
    out = tmp_path / 'baseline.json'
    assert cli.main(['calibrate', str(bag), '--out', str(out), '--json',
                     '--config', str(small_monitor)]) == 0
    info = strict(capsys.readouterr().out, 'calibrate --json')
    assert info['file'] == str(out)
    data = strict(out.read_text(), 'baseline file')
    baseline = LearnedBaseline.from_dict(data, str(out))
    # a baseline holding non-finite numbers (a quantile never reached, an exceedance not
    # measured) is written with null there, and reads back
    odd = dataclasses.replace(baseline, healthy_quantiles={'glr': {'0.5': math.nan}},
                              calibration_exceedance={'glr': math.inf})
    other = odd.save(tmp_path / 'odd.json')
    back = strict(other.read_text(), 'baseline file with non-finite numbers')
    assert back['healthy_quantiles'] == {'glr': {'0.5': None}}
    assert back['calibration_exceedance'] == {'glr': None}
    assert LearnedBaseline.from_dict(back).calibration_exceedance == {'glr': None}
    assert sorted(p.name for p in tmp_path.iterdir()) == ['baseline.json', 'healthy',
                                                          'odd.json']


def test_campbell_json(capsys):
    assert cli.main(['campbell', '--json', '--no-plots']) == 0
    res = strict(capsys.readouterr().out, 'campbell --json')
    assert len(res['forward_critical_speeds_hz']) == 2


def test_reindex_json(tmp_path, capsys):
    bag = tmp_path / 'bag'
    bagio.write_rig_record(bag, machine(1.0, 2), 100)
    assert cli.main(['reindex', str(bag), '--json']) == 0
    res = strict(capsys.readouterr().out, 'reindex --json')
    assert res['status'] == 'readable'


def test_rig_info_in_a_bag(tmp_path):
    """/rig/info: the simulated rig's metadata and non-finite or numpy numbers in it."""
    info = bagio.read_rig_info(HEALTHY)
    info['extra'] = {'nan': np.nan, 'inf': np.float32(np.inf), 'seed': np.int64(3),
                     'depths': np.array([0.1, -np.inf])}
    bag = tmp_path / 'bag'
    bagio.write_rig_record(bag, machine(1.0, 3), 100, info=info)
    texts = [bagio.typestore().deserialize_cdr(raw, msgtype).data
             for _t, msgtype, _ns, raw in bagio.read_raw(bag, [bagio.RIG_INFO_TOPIC])]
    assert len(texts) == 1
    data = strict(texts[0], '/rig/info')
    assert data['extra'] == {'nan': None, 'inf': None, 'seed': 3, 'depths': [0.1, None]}
    assert data['rig'] == info['rig'] and bagio.read_rig_info(bag) == data
    from rotor_crack_monitor.api import bag_rig
    rig, warnings = bag_rig(bag)        # analyze reads the bag's own rig from it
    assert warnings == [] and rig.speed_hz == info['rig']['speed_hz']


def test_foxglove_layout(tmp_path):
    from rotor_crack_monitor.nodes import bridge
    path = bridge.write_layout(tmp_path / 'layout.json')
    layout = strict(path.read_text(), 'Foxglove layout')
    assert layout == bridge.build_layout()


def test_benchmark_json_with_infinite_needed_record(tmp_path, capsys):
    """Bench detectability --json: a crack no record reveals needs inf s, written null."""
    out = tmp_path / 'detectability.json'
    assert cli.main(['bench', 'detectability', '--rig-config', str(ROOT / 'config/rig.yaml'),
                     '--config', str(ROOT / 'config/monitor.yaml'), '--depth', '0',
                     '--json', str(out)]) == 0
    capsys.readouterr()
    data = strict(out.read_text(), 'detectability --json')
    levels = [level for row in data['rows'] for level in row.values() if isinstance(level, dict)]
    assert levels and all((level['locate_needed_s'] is None) == (level['margin'] <= 0)
                          for level in levels)
    assert any(level['locate_needed_s'] is None for level in levels)


def test_json_files_in_the_repository():
    files = [p for d in ('config', 'docs', 'test/data')
             for p in sorted((ROOT / d).rglob('*.json'))]
    assert any(p.name == 'foxglove_layout.json' for p in files)
    for path in files:
        strict(path.read_text(encoding='utf-8'), str(path.relative_to(ROOT)))
