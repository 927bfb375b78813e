# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Bad inputs of every kind through the command line: what each gets (issue 26, acceptance).

`ROWS` is the table: an input and what the monitor must say about it. An ``error`` row must
end with exit 2 and exactly one ``error:`` line on stderr containing the row's text; a
``warning`` or ``accepted`` row with exit 0 and the text on stderr; a ``not judged`` row
(data the monitor reads but cannot judge) with exit 0, ``analyze --json`` naming the text
as the reason windows were not judged, and no located element. Never a traceback (an
exception escaping `cli.main` fails the row), never a hang (an alarm), never a location.
docs/bad_inputs.md is this table (`markdown`), checked below; after changing a row:
``python test/test_bad_inputs.py > docs/bad_inputs.md``. The numeric options of the cheap
commands are also drawn by hypothesis: exit 0 or 2, never a traceback.
"""

import atexit
import dataclasses
from dataclasses import dataclass
import functools
import json
import math
import pathlib
import shutil
import sys
import tempfile
import tomllib
from types import SimpleNamespace

from hang import no_hang
from hypothesis import event
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pytest

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import MAX_CONFIG_BYTES
from rotor_crack_monitor.core.monitor.baseline import MAX_BASELINE_BYTES
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract

ROOT = pathlib.Path(__file__).resolve().parent.parent
BAGS = ROOT / 'bags'
CONFIG = ROOT / 'config'
DOC = ROOT / 'docs' / 'bad_inputs.md'
HANG_S = 60   # a row taking longer than this is a hang [s] (analyze of a 12 s bag: ~3 s)


class Files:
    """
    Where a row's inputs are made: in `root`, or (root None) only named, for the docs.

    A row's ``argv`` calls these; rendering the docs calls them without a root, so the
    command line shows the names (``analyze dup.yaml``) and nothing is made.
    """

    def __init__(self, root=None):
        self.root = None if root is None else pathlib.Path(root)

    def sample(self, name):
        """Return a sample bag of bags/ (healthy_27hz, crack_e16_mu040)."""
        return f'bags/{name}' if self.root is None else str(BAGS / name)

    def config(self, name):
        """Return a packaged config file."""
        return f'config/{name}' if self.root is None else str(CONFIG / name)

    def file(self, name, content=b'', also=None):
        """
        Make file `name`: `content` is bytes, text, or ``content(path)`` writing or returning it.

        `also` ({name: content}) makes files it refers to beside it (an ``extends:`` base).
        """
        if self.root is None:
            return name
        for other, text in (also or {}).items():
            self.file(other, text)
        path = self.root / name
        data = content(path) if callable(content) else content
        if isinstance(data, (str, bytes)):
            path.write_bytes(data.encode() if isinstance(data, str) else data)
        return str(path)

    def folder(self, name, make=None):
        """Make directory `name` with ``make(path)`` (a bag writer), or empty."""
        if self.root is None:
            return name
        path = self.root / name
        if make is None:
            path.mkdir()
        else:
            make(path)
        return str(path)

    def out(self, name):
        """Return the path of an output `name` that does not exist yet."""
        return name if self.root is None else str(self.root / name)

    def trained(self, name):
        """Return a record or the baseline of `_trained` (h1, h2, crack, monitor.yaml...)."""
        return name if self.root is None else str(_trained()[name])

    def baseline(self, name, edit):
        """Make baseline file `name`: the healthy baseline of `_trained` with `edit(dict)`."""
        if self.root is None:
            return name
        data = json.loads(_trained()['healthy.json'].read_text())
        edit(data)
        return self.file(name, json.dumps(data))


@dataclass(frozen=True)
class Row:
    """One input and what the monitor says about it."""

    group: str     # the kind of input
    case: str      # the input, as docs/bad_inputs.md shows it
    argv: object   # Files -> the command line (without the program name)
    says: str      # text of the error line, the warning, or why windows are not judged
    outcome: str = 'error'   # error (exit 2) | not judged | warning | accepted (exit 0)


# -- makers of bad files -----------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _sample(name):
    """Return (record, info) of a sample bag (read once per process)."""
    return bagio.read_rig_record(BAGS / name), bagio.read_rig_info(BAGS / name)


def _edited_bag(name, **arrays):
    """Return a bag maker: the sample bag `name` with arrays replaced by functions of it."""
    def make(path):
        record, info = _sample(name)
        changed = {k: f(record) for k, f in arrays.items()}
        bagio.write_rig_record(path, dataclasses.replace(record, **changed), 50, info=info)
    return make


def _burst(record):
    probes = record.probes_m.copy()
    probes[(record.t_s >= 5.0) & (record.t_s < 7.0)] = 1e30
    return probes


def _times_1e6(record):
    return record.probes_m * 1e6


def _dead_pair(record):
    probes = record.probes_m.copy()
    probes[:, 2:4] = 0.0
    return probes


def _copy_sample(edit):
    """Return a bag maker: a copy of bags/healthy_27hz with its .mcap bytes edited."""
    def make(path):
        shutil.copytree(BAGS / 'healthy_27hz', path)
        mcap = next(path.glob('*.mcap'))
        mcap.write_bytes(edit(mcap.read_bytes()))
    return make


def _metadata(text):
    """Return a bag maker: a copy of bags/healthy_27hz with metadata.yaml replaced."""
    def make(path):
        shutil.copytree(BAGS / 'healthy_27hz', path)
        meta = path / 'metadata.yaml'
        meta.write_text(text(meta) if callable(text) else text)
    return make


def _negative_bearing_info():
    """Return run metadata whose rig (config/rig.yaml) has bearing 1 at -3.4e6 N/m."""
    import yaml

    rig = yaml.safe_load((CONFIG / 'rig.yaml').read_text())['rig']
    rig['bearings'][0]['stiffness_n_per_m'] = -3.4e6
    return {'rig': rig}


def _raw_blocks(skip_block=None, nan_block=None, info=None, seconds=4.0):
    """Return a bag maker writing 50-sample blocks unchecked (to make invalid bags)."""
    def make(path):
        record, _info = _sample('healthy_27hz')
        rec = record.samples(0, int(seconds * 1000))
        blocks = contract.rig_record_blocks(rec)
        with bagio.BagWriter(path) as bag:
            for spec in contract.RIG_STREAMS.values():
                bag.add_stream(spec)
            if info is not None:
                bag.write_info(info())
            for i, start in enumerate(range(0, len(rec), 50)):
                for spec in contract.RIG_STREAMS.values():
                    arr = blocks[spec.topic][start:start + 50].copy()
                    if i == skip_block:
                        continue
                    if i == nan_block and spec is contract.PROBES:
                        arr[3, 1] = np.nan
                    bag.write_raw(spec.topic, bag.serialize_block(spec, arr),
                                  bagio.seconds_to_ns(arr[-1, 0]))
    return make


def _no_messages(path):
    with bagio.BagWriter(path) as bag:
        for spec in contract.RIG_STREAMS.values():
            bag.add_stream(spec)


def _info_only(path):
    with bagio.BagWriter(path) as bag:
        bag.write_info({'case': 'no streams'})


def _monitor_yaml(edit):
    """Return config/monitor.yaml with `edit(text)` applied."""
    return lambda path: edit((CONFIG / 'monitor.yaml').read_text())


def _oversize(path):
    return '# padding\n' * (MAX_CONFIG_BYTES // 10 + 1)   # 10 B a line


def _rig_yaml(edit):
    return lambda path: edit((CONFIG / 'rig.yaml').read_text())


def _daq_csv(edit=None, rate=1000.0, n=600):
    """Return a maker of test_import_daq's synthetic export (27 Hz, three probe pairs)."""
    from test_import_daq import _synthetic_csv
    return lambda path: _synthetic_csv(path, n=n, rate=rate, edit=edit)


def _daq_map(**changes):
    """Return a maker of the map that fits `_daq_csv`, with `changes` to daq_map."""
    from test_import_daq import write_map
    return lambda path: write_map(path, **changes)


def _edit_time(f):
    def edit(cols):
        cols['Time'] = f(cols['Time'])
    return edit


def _ross(edit):
    """Return a ROSS rotor (JSON) maker: config/ross/compressor_example.toml, edited."""
    def make(path):
        data = tomllib.loads((CONFIG / 'ross' / 'compressor_example.toml').read_text())
        edit(data)
        return json.dumps(data)
    return make


def _negative_kxx(d):
    d['BearingElement_Bearing 0']['kxx'][:2] = [-1.0e6, -2.0e6]


def _point_mass(d):
    d['PointMass_Pm 0'] = {'n': 3, 'm': 2.0}


@functools.lru_cache(maxsize=None)
def _trained():
    """
    Return {name: path} of a small machine that calibrates in seconds (once per process).

    27 s records at 27 Hz, white probe noise 0.1 um, each its own seed: h1, h2 healthy, crack
    with a 0.3 crack at element 16, dead (h2 with y3, y4 zero from 10 s); a monitor of six
    candidates and 1 s windows with a short minimum record (monitor.yaml, as
    test_trusted_calibration's) and its baseline learned on h1 + h2 (healthy.json).
    """
    import yaml

    root = pathlib.Path(tempfile.mkdtemp(prefix='bad_inputs_'))
    atexit.register(shutil.rmtree, root, True)
    cfg = yaml.safe_load((CONFIG / 'monitor.yaml').read_text())
    cfg['monitor']['candidates'] = [4, 10, 14, 18, 24, 28]
    cfg['monitor']['indicators'].update(window_s=1.0, hop_s=1.0)
    cfg['monitor']['change'].update(min_windows_per_dimension=2.0, monte_carlo_draws=2000)
    paths = {'monitor.yaml': root / 'monitor.yaml'}
    paths['monitor.yaml'].write_text(yaml.safe_dump(cfg))
    for name, seed, depth in (('h1', 1, 0.0), ('h2', 2, 0.0), ('crack', 4, 0.3)):
        paths[name] = root / name
        assert cli.main(['simulate', '--duration', '27', '--noise-std', '1e-7', '--seed',
                         str(seed), '--crack-element', '16', '--crack-depth', str(depth),
                         '--out', str(paths[name])]) == 0
    record, info = bagio.read_rig_record(paths['h2']), bagio.read_rig_info(paths['h2'])
    probes = record.probes_m.copy()
    probes[record.t_s >= 10.0, 2:4] = 0.0
    paths['dead'] = root / 'dead'
    bagio.write_rig_record(paths['dead'], dataclasses.replace(record, probes_m=probes), 50,
                           info)
    paths['healthy.json'] = root / 'healthy.json'
    assert cli.main(['calibrate', str(paths['h1']), str(paths['h2']), '--config',
                     str(paths['monitor.yaml']), '--out', str(paths['healthy.json'])]) == 0
    return paths


def _no_records(data):
    """Make `data` a baseline as written before the windows were stored (and digests)."""
    data.pop('records')
    data.pop('content_sha256')


def _thresholds(value):
    return lambda d: d['thresholds'].update(dict.fromkeys(d['thresholds'], value))


def _times_1000(key):
    def edit(d):
        d[key] = (1e3 * np.asarray(d[key])).tolist()
    return edit


def _indefinite(d):
    d['covariance'][1][0][0] = -d['covariance'][1][0][0]


def _one_number(d):
    d['covariance'][2][3][3] *= 1.0001


def _judge_with(name, edit, *extra):
    """Return the command line analysing the cracked record against an edited baseline."""
    return lambda f: ['analyze', f.trained('crack'), '--baseline', f.baseline(name, edit),
                      *extra]


def _calibrate(*records, change=None):
    """Calibrate on trained records; `change`: {key: value} set in the monitor's change."""
    def argv(f):
        config = f.trained('monitor.yaml')
        if change:
            def edited(_path):
                import yaml
                cfg = yaml.safe_load(pathlib.Path(config).read_text())
                cfg['monitor']['change'].update(change)
                return yaml.safe_dump(cfg)
            config = f.file('change.yaml', edited)
        return ['calibrate', *map(f.trained, records), '--config', config,
                '--out', f.out('b.json')]
    return argv


HEALTHY, CRACKED = 'healthy_27hz', 'crack_e16_mu040'
ROSS_TOML = 'ross/compressor_example.toml'


def _sim(*extra):
    return lambda f: ['simulate', *extra, '--out', f.out('sim')]


def _report(*extra):
    return lambda f: ['report', f.sample(HEALTHY), '--out', f.out('rep'), *extra]


def _import_ross(*extra, src=None):
    return lambda f: ['import-ross', src(f) if src else f.config(ROSS_TOML), '--out',
                      f.out('rig.yaml'), *extra]


def _import_daq(csv=None, daq_map=None, *extra):
    return lambda f: ['import-daq', f.file('x.csv', csv or _daq_csv()), '--map',
                      f.file('map.yaml', daq_map or _daq_map()), '--out', f.out('daq'),
                      *extra]


ROWS = (
    # -- damaged bags ------------------------------------------------------------------------
    Row('damaged bag', 'no such path', lambda f: ['analyze', f.out('nowhere')], 'no such bag'),
    Row('damaged bag', 'a file, not a bag directory',
        lambda f: ['analyze', f.file('bag.mcap', b'x')], 'not a rosbag2 directory'),
    Row('damaged bag', 'empty directory', lambda f: ['analyze', f.folder('empty')],
        'cannot open bag'),
    Row('damaged bag', 'zero-length .mcap', lambda f: ['analyze', f.folder(
        'zero', _copy_sample(lambda raw: b''))], 'cannot open bag'),
    Row('damaged bag', '.mcap truncated to half', lambda f: ['analyze', f.folder(
        'half', _copy_sample(lambda raw: raw[:len(raw) // 2]))], 'rotor-crack-monitor reindex'),
    Row('damaged bag', 'garbage over the first chunk', lambda f: ['analyze', f.folder(
        'garbage', _copy_sample(lambda raw: raw[:40] + b'\xff' * 4000 + raw[4040:]))],
        'corrupt or truncated bag'),
    Row('damaged bag', 'one byte flipped inside a chunk', lambda f: ['analyze', f.folder(
        'flipped', _copy_sample(lambda raw: raw[:len(raw) // 2] + bytes([raw[len(raw) // 2] ^ 1])
                                + raw[len(raw) // 2 + 1:]))], 'fails its CRC check'),
    Row('damaged bag', 'garbage metadata.yaml', lambda f: ['analyze', f.folder(
        'meta', _metadata('rosbag2_bagfile_information: [1, 2'))],
        'cannot open bag: Could not load YAML'),
    Row('damaged bag', 'metadata.yaml of 1 MiB + 1 B', lambda f: ['analyze', f.folder(
        'bigmeta', _metadata(_oversize))], 'more than a configuration file may have'),
    Row('damaged bag', 'rig topics without messages', lambda f: ['analyze', f.folder(
        'nomsg', _no_messages)], '/rig/probes has no messages'),
    Row('damaged bag', 'only /rig/info', lambda f: ['analyze', f.folder('info', _info_only)],
        'not in bag'),
    Row('damaged bag', 'a NaN sample', lambda f: ['analyze', f.folder(
        'nan', _raw_blocks(nan_block=10))], 'non-finite value (nan) in channel y1[m]'),
    Row('damaged bag', 'a missing block', lambda f: ['analyze', f.folder(
        'gap', _raw_blocks(skip_block=20))], 'record has a gap or uneven step of 0.051'),
    Row('damaged bag', 'record shorter than one window', lambda f: ['analyze', f.folder(
        'short', _raw_blocks(seconds=2.0))], 'no complete indicator window in the record'),
    Row('damaged bag', '/rig/info rig with a negative bearing stiffness', lambda f: [
        'analyze', f.folder('badrig', _raw_blocks(info=_negative_bearing_info))],
        '/rig/info rig: bearings[0].stiffness_n_per_m: -3400000.0 is out of range'),
    # -- implausible bags: read, not judged, never located --------------------------------------
    Row('implausible bag', 'crack_e16_mu040 with every probe x 1e6', lambda f: [
        'analyze', '--json', f.folder('x1e6', _edited_bag(CRACKED, probes_m=_times_1e6))],
        'outside the linear range', 'not judged'),
    Row('implausible bag', 'crack_e16_mu040 with probe pair 2 (y3, y4) dead', lambda f: [
        'analyze', '--json', f.folder('dead', _edited_bag(CRACKED, probes_m=_dead_pair))],
        'channels y3, y4 NOT OK: dead (flat)', 'not judged'),
    Row('implausible bag', 'crack_e16_mu040 with the shaft angle frozen', lambda f: [
        'analyze', '--json', f.folder('frozen', _edited_bag(
            CRACKED, shaft_angle_rad=lambda r: np.zeros(len(r))))],
        'channel angle NOT OK: shaft angle frozen', 'not judged'),
    Row('implausible bag', 'healthy_27hz with 1e30 m on every probe for 2 s', lambda f: [
        'analyze', '--json', f.folder('burst', _edited_bag(HEALTHY, probes_m=_burst))],
        'channels y1, y2, y3, y4, y5, y6 NOT OK: outside the linear range', 'not judged'),
    # -- configuration files ----------------------------------------------------------------
    Row('config', 'monitor YAML with a key given twice', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('dup.yaml', _monitor_yaml(
            lambda t: t.replace('    n_modes: 6 ', '    n_modes: 6\n    n_modes: 7 ', 1)))],
        "duplicate key 'n_modes' (first at line 6)"),
    Row('config', 'monitor YAML of 1 MiB + 1 B', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('big.yaml', _oversize)],
        'more than 1048576 bytes, the most a configuration file may have'),
    Row('config', 'monitor YAML, a number as text', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('type.yaml', _monitor_yaml(
            lambda t: t.replace('n_modes: 6', 'n_modes: six', 1)))],
        "monitor.observer.n_modes: expected an integer, got 'six'"),
    Row('config', 'monitor YAML, a value out of range', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('range.yaml', _monitor_yaml(
            lambda t: t.replace('n_modes: 6', 'n_modes: -6', 1)))],
        'monitor.observer.n_modes: -6 is out of range (must be >= 1)'),
    Row('config', 'monitor YAML, an unknown key', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('unknown.yaml', _monitor_yaml(
            lambda t: t.replace('n_modes: 6', 'n_mode: 6', 1)))],
        'unknown key monitor.observer.n_mode'),
    Row('config', 'monitor YAML, an unknown nuisance parameter', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('nuisance.yaml', _monitor_yaml(
            lambda t: t.replace('nuisances: []', 'nuisances: [probe_gian]', 1)))],
        "monitor.change.nuisances[0]: unknown 'probe_gian' (known: probe_gain, coupling)"),
    Row('config', 'monitor YAML, a reference polynomial of order 3 in the speed', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('order.yaml', _monitor_yaml(
            lambda t: t.replace('reference_speed_order: 0', 'reference_speed_order: 3', 1)))],
        'monitor.change.reference_speed_order: 3 is out of range (must be <= 2)'),
    Row('config', 'monitor YAML that is not UTF-8', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('latin1.yaml', b'monitor: \xe9\n')],
        'is not UTF-8 text'),
    Row('config', 'monitor YAML with a tab indent', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('tab.yaml', 'monitor:\n\tx: 1\n')],
        'not valid YAML (line 2, column 1'),
    Row('config', 'YAML nested 5000 deep', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file('deep.yaml', '[' * 5000)],
        'not valid YAML'),
    Row('config', 'extends: itself through another file', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.file(
            'a.yaml', 'extends: b.yaml\n', also={'b.yaml': 'extends: a.yaml\n'})],
        'makes a cycle'),
    Row('config', 'a directory as --config', lambda f: [
        'analyze', f.sample(HEALTHY), '--config', f.folder('confdir')], '(Is a directory)'),
    Row('config', 'rig YAML with a negative bearing stiffness', lambda f: [
        'campbell', '--no-plots', '--config', f.file('rig.yaml', _rig_yaml(
            lambda t: t.replace('stiffness_n_per_m: 3.4e6', 'stiffness_n_per_m: -3.4e6', 1)))],
        'bearings[0].stiffness_n_per_m: -3400000.0 is out of range'),
    Row('config', 'simulation YAML with an impossible sample rate', lambda f: [
        'simulate', '--duration', '1', '--config', f.file('sim.yaml', 'simulation: {settings: '
                                                          '{sample_rate_hz: 3000}}\n'),
        '--out', f.out('sim')], 'is not an integer fraction of the integration rate'),
    Row('config', 'speed profile CSV that is not UTF-8', lambda f: [
        'simulate', '--duration', '1', '--speed-profile', f.file(
            'profile.csv', b't_s,speed_hz\n0,\xff\n'), '--out', f.out('sim')],
        'the speed profile CSV is not UTF-8 text'),
    # -- baselines ------------------------------------------------------------------------------
    # a baseline learned on h1 + h2 (`_trained`), edited; the cracked record judged against it
    Row('baseline', 'thresholds edited to 1e30 (made every crack invisible)', _judge_with(
        'b.json', _thresholds(1e30)), 'the most the null distribution gives'),
    Row('baseline', 'thresholds edited to -1 (were accepted)', _judge_with(
        'b.json', _thresholds(-1.0)), 'thresholds.glr = -1, must be finite and in (0, inf)'),
    Row('baseline', 'thresholds -1, accepted as modified', _judge_with(
        'b.json', _thresholds(-1.0), '--accept-modified-baseline'),
        'thresholds.glr = -1, must be finite and in (0, inf)'),
    Row('baseline', 'references x 1000 (moved the location)', _judge_with(
        'b.json', _times_1000('reference')),
        'modified since calibration (content digest differs): calibrate again, or accept it '
        'with --accept-modified-baseline'),
    Row('baseline', 'a covariance made indefinite', _judge_with('b.json', _indefinite),
        'covariance of the 2X is not positive definite'),
    Row('baseline', 'one number changed by 1e-4', _judge_with('b.json', _one_number),
        'modified since calibration (content digest differs)'),
    Row('baseline', 'one number changed, accepted as modified', _judge_with(
        'b.json', _one_number, '--accept-modified-baseline'),
        'modified since calibration (content digest differs); accepted as asked', 'warning'),
    Row('baseline', 'not UTF-8', lambda f: [
        'analyze', f.sample(HEALTHY), '--baseline', f.file('b.json', b'{"\xff": 1}')],
        'the baseline file is not UTF-8 text'),
    Row('baseline', 'a baseline file of 64 MiB + 1 B', lambda f: [
        'analyze', f.sample(HEALTHY), '--baseline', f.file(
            'big.json', lambda p: b' ' * (MAX_BASELINE_BYTES + 1))],
        f'more than {MAX_BASELINE_BYTES} bytes, the most a baseline file may have'),
    Row('calibrate', 'a 0.3-cracked record among healthy ones (was learned from)', _calibrate(
        'h1', 'h2', 'crack'), 'looks changed against the other records'),
    Row('calibrate', 'an envelope (reference linear in the speed) of records at one speed',
        _calibrate('h1', 'h2', change={'reference_speed_order': 1}),
        'the calibration windows span 27.0000-27.0000 Hz, too little to learn the reference'),
    Row('calibrate', 'the coupling nuisance at a node the rotor does not have',
        _calibrate('h1', 'h2', change={'nuisances': ['coupling'], 'coupling_node': 99}),
        'change.coupling_node 99: the rotor has nodes 1..'),
    Row('calibrate', 'the same record twice (its windows counted twice)', _calibrate(
        'h1', 'h2', 'h1'), 'again (same samples)'),
    Row('calibrate', 'extending a baseline with one of its own records', lambda f: [
        'calibrate', f.trained('h1'), '--extend', f.trained('healthy.json'),
        '--out', f.out('b.json')], '(in the baseline extended) again (same samples)'),
    Row('calibrate', 'extending a baseline written before it stored its windows', lambda f: [
        'calibrate', f.trained('crack'), '--extend', f.baseline('old.json', _no_records),
        '--out', f.out('b.json')], 'the baseline to extend holds no calibration windows'),
    Row('calibrate', 'a record with a dead probe pair (was learned from)', _calibrate(
        'h1', 'dead'), 'windows over samples of NOT OK channels (channels y3, y4 NOT OK: '
                       'dead (flat)'),
    Row('baseline', 'no such file', lambda f: [
        'analyze', f.sample(HEALTHY), '--baseline', f.out('none.json')],
        'cannot read the baseline'),
    Row('baseline', 'malformed JSON', lambda f: [
        'analyze', f.sample(HEALTHY), '--baseline', f.file('bad.json', '{not json')],
        'not a baseline file (invalid JSON'),
    Row('baseline', 'JSON of another format', lambda f: [
        'analyze', f.sample(HEALTHY), '--baseline', f.file('other.json', '{"format": "x"}')],
        'not a rotor_crack_monitor baseline file'),
    # -- DAQ exports and channel maps -----------------------------------------------------------
    Row('DAQ', 'a channel of the map missing from the export', _import_daq(
        None, _daq_map(amb={'fx': 'FX', 'fy': 'F_Y'})),
        "channel 'F_Y' (AMB force fy) not in the export"),
    Row('DAQ', 'a NaN in a probe channel', _import_daq(_daq_csv(
        lambda cols: cols['P2B'].__setitem__(100, np.nan))), "channel 'P2B' (probe pair 2 "
                                                             'channel 2) has a non-finite'),
    Row('DAQ', 'a time step of 1.4 periods', _import_daq(_daq_csv(_edit_time(
        lambda t: np.where(np.arange(t.size) >= 300, t + 0.0004, t)))), 'uneven time step'),
    Row('DAQ', 'time going backwards', _import_daq(_daq_csv(_edit_time(
        lambda t: t[np.r_[0:200, 201, 200, 202:t.size]]))), 'time not increasing at sample 201'),
    Row('DAQ', 'no keyphasor pulse', _import_daq(_daq_csv(
        lambda cols: cols['KP'].__setitem__(slice(None), 0.0))),
        '0 keyphasor pulses found; need at least 3'),
    Row('DAQ', 'export that is not UTF-8', _import_daq(b'Time,A\n0,\xff\n'),
        'not UTF-8 text'),
    Row('DAQ', 'NPZ that is not an archive', lambda f: [
        'import-daq', f.file('x.npz', b'PK\x03\x04garbage'), '--map', f.file('map.yaml',
                                                                             _daq_map()),
        '--out', f.out('daq')], 'cannot read NPZ'),
    Row('DAQ', 'channel map with a key given twice', _import_daq(
        None, 'daq_map:\n  sample_rate_hz: 1000\n  sample_rate_hz: 2000\n'),
        "duplicate key 'sample_rate_hz'"),
    Row('DAQ', 'channel map of 1 MiB + 1 B', _import_daq(None, _oversize),
        'more than 1048576 bytes'),
    Row('DAQ', 'TDMS file that is not TDMS', lambda f: [
        'import-daq', f.file('x.tdms', b'TDSmgarbage'), '--map', f.file('map.yaml', _daq_map()),
        '--out', f.out('daq')], 'x.tdms: no channels in the TDMS file'),
    Row('DAQ', 'UFF file without a time response (dataset 58)', lambda f: [
        'import-daq', f.file('x.uff', 'not\na\nuniversal file\n'), '--map',
        f.file('map.yaml', _daq_map()), '--out', f.out('daq')],
        'no time responses (dataset 58, function type 1)'),
    Row('DAQ', 'time: waveform on a CSV (no time base in the file)', _import_daq(
        None, _daq_map(time={'waveform': True})), 'carries no time base'),
    Row('DAQ', 'a missing sample in a synchronous record (time.grid: uneven)', _import_daq(
        _daq_csv(_edit_time(lambda t: np.where(np.arange(t.size) >= 300, t + 0.001, t))),
        _daq_map(time={'column': 'Time', 'grid': 'uneven'})),
        'more than 25% apart (a missing or repeated sample?)'),
    Row('DAQ', 'both a keyphasor and a speed in the map', _import_daq(
        None, _daq_map(speed={'constant': 27.0, 'unit': 'Hz'})),
        'give exactly one of keyphasor'),
    Row('DAQ', 'a map without format: 2 (probe angles from +y towards +x)', _import_daq(
        None, _daq_map(format=None, probes=[
            {'channels': [f'P{i}A', f'P{i}B'], 'angles_deg': [45, -45], 'unit': 'um'}
            for i in (1, 2, 3)])), 'read in the former convention of format 1', 'warning'),
    Row('DAQ', 'time stamps rounded to 9 significant digits (2560 Hz, 5 s)', _import_daq(
        _daq_csv(_edit_time(lambda t: np.array([float(f'{v:.9g}') for v in t])), rate=2560.0,
                 n=12800)), 'time stamps replaced by the even grid', 'accepted'),
    # -- ROSS rotor files -----------------------------------------------------------------------
    Row('ROSS', 'a bearing with negative kxx at two speeds', _import_ross(
        src=lambda f: f.file('neg.json', _ross(_negative_kxx))),
        'negative direct stiffness kxx at 66.6667, 83.3333 Hz', 'warning'),
    Row('ROSS', 'an element type the rig cannot carry', _import_ross(
        src=lambda f: f.file('pm.json', _ross(_point_mass))),
        "PointMass_Pm 0: element type 'PointMass' is not supported"),
    Row('ROSS', 'not TOML', _import_ross(src=lambda f: f.file('bad.toml', 'this is [not')),
        'not valid TOML'),
    Row('ROSS', 'rotor file of 1 MiB + 1 B', _import_ross(
        src=lambda f: f.file('big.toml', _oversize)), 'more than 1048576 bytes'),
    Row('ROSS', 'neither .toml nor .json', _import_ross(src=lambda f: f.file('rotor.txt', 'x')),
        'not a ROSS file (expected .toml or .json)'),
    Row('ROSS', 'a directory named .toml', _import_ross(src=lambda f: f.folder('dir.toml')),
        'cannot read the ROSS rotor file (Is a directory)'),
    # -- arguments ------------------------------------------------------------------------------
    Row('argument', 'simulate --duration 0', _sim('--duration', '0'),
        'argument --duration: must be a number > 0 s'),
    Row('argument', 'simulate --duration -1', _sim('--duration', '-1'),
        'argument --duration: must be a number > 0 s'),
    Row('argument', 'simulate --duration inf', _sim('--duration', 'inf'),
        'argument --duration: must be a number > 0 s'),
    Row('argument', 'simulate --duration nan', _sim('--duration', 'nan'),
        'argument --duration: must be a number > 0 s'),
    Row('argument', 'simulate --duration 1e9 (ran until killed)', _sim('--duration', '1e9'),
        'the bag would take 1.04e+05 GB (1e+12 samples at 1000 Hz'),
    Row('argument', 'simulate --duration 1e-5', _sim('--duration', '1e-5'), 'gives no sample'),
    Row('argument', 'simulate --block-size 0', _sim('--duration', '1', '--block-size', '0'),
        'argument --block-size: must be an integer >= 1 and <= 100000 samples'),
    Row('argument', 'simulate --block-size 1e6', _sim('--duration', '1', '--block-size',
                                                      '1000000'),
        'argument --block-size: must be an integer >= 1 and <= 100000 samples'),
    Row('argument', 'simulate --speed nan', _sim('--duration', '1', '--speed', 'nan'),
        '--speed: speed_hz: expected a finite number'),
    Row('argument', 'simulate --speed 1e6', _sim('--duration', '1', '--speed', '1e6'),
        '--speed: speed_hz: 1000000.0 is out of range (must be <= 100000.0)'),
    Row('argument', 'simulate --speed 600', _sim('--duration', '1', '--speed', '600'),
        'speed 600.0 Hz at t = 0.0 s is above 500 Hz'),
    Row('argument', 'simulate --noise-std 1e300', _sim('--duration', '1', '--noise-std',
                                                       '1e300'),
        '--noise-std: settings.noise_std_m: 1e+300 is out of range (must be <= 0.01)'),
    Row('argument', 'simulate --crack-depth 0.7', _sim('--duration', '1', '--crack-depth',
                                                       '0.7'),
        '--crack-depth: crack.depth: 0.7 is out of range (must be <= 0.5)'),
    Row('argument', 'simulate --crack-element 0', _sim('--duration', '1', '--crack-element',
                                                       '0'),
        '--crack-element: crack.element: 0 is out of range (must be >= 1)'),
    Row('argument', 'simulate --seed -1', _sim('--duration', '1', '--seed', '-1'),
        '--seed: settings.seed: -1 is out of range'),
    Row('argument', 'demo --rate 0 (started the graph, then a traceback)', lambda f: [
        'demo', '--rate', '0', '--out', f.out('demo')], 'argument --rate: must be a number > 0'),
    Row('argument', 'demo --rate 1000', lambda f: ['demo', '--rate', '1000', '--out',
                                                   f.out('demo')],
        '--rate 1000.0: out of range (the rate parameter must be >= 0.01 and <= 100'),
    Row('argument', 'demo --duration 5', lambda f: ['demo', '--duration', '5', '--out',
                                                    f.out('demo')],
        'argument --duration: must be a number >= 7 s'),
    Row('argument', 'demo --duration 1e9', lambda f: ['demo', '--duration', '1e9', '--out',
                                                      f.out('demo')],
        'the duration_s parameter must be >= 0 and <= 1e+07'),
    Row('argument', 'demo --timeout nan', lambda f: ['demo', '--timeout', 'nan', '--out',
                                                     f.out('demo')],
        'argument --timeout: must be a number > 0 s'),
    Row('argument', 'report --trend-window 0', _report('--trend-window', '0'),
        'argument --trend-window: must be a number > 0 s'),
    Row('argument', 'report --trend-window nan', _report('--trend-window', 'nan'),
        'argument --trend-window: must be a number > 0 s'),
    Row('argument', 'report --out an existing file', lambda f: [
        'report', f.sample(HEALTHY), '--out', f.file('report.html', 'x')],
        'exists and is not a directory'),
    Row('argument', 'reproduce --duration 0.01 (an IndexError)', lambda f: [
        'reproduce', '--out', f.out('rep'), '--duration', '0.01'],
        'shorter than one settled window (settle_s + window_s = 3 s'),
    Row('argument', 'reproduce --duration 1e9', lambda f: [
        'reproduce', '--out', f.out('rep'), '--duration', '1e9'],
        '7e+06 GB in memory (7 MB per simulated second); at most 120 s'),
    Row('argument', 'reproduce --duration inf', lambda f: [
        'reproduce', '--out', f.out('rep'), '--duration', 'inf'],
        'argument --duration: must be a number > 0 s'),
    Row('argument', 'import-daq --block-size -1', _import_daq(None, None, '--block-size', '-1'),
        'argument --block-size: must be an integer >= 1'),
    Row('argument', 'import-ross --speed-hz 0', _import_ross('--speed-hz', '0'),
        'argument --speed-hz: must be a number > 0 and <= 100000 Hz'),
    Row('argument', 'import-ross --speed-hz nan', _import_ross('--speed-hz', 'nan'),
        'argument --speed-hz: must be a number > 0 and <= 100000 Hz'),
    Row('argument', 'import-ross --speed-hz 1e9', _import_ross('--speed-hz', '1e9'),
        'argument --speed-hz: must be a number > 0 and <= 100000 Hz'),
    Row('argument', 'import-ross --speed-hz 1e4', _import_ross('--speed-hz', '1e4'),
        'outside the range every bearing and seal table covers (66.6667 .. 183.333 Hz)'),
    Row('argument', 'import-ross --probe-angles-deg nan,90', _import_ross(
        '--probe-angles-deg', 'nan,90'), 'argument --probe-angles-deg: must be a finite number'),
    Row('argument', 'import-ross --unbalance 4:-1', _import_ross('--unbalance', '4:-1'),
        'argument --unbalance: must be a number >= 0 m'),
    Row('argument', 'import-ross --probe-nodes 8,57,49', _import_ross('--probe-nodes',
                                                                      '8,57,49'),
        'node 57 is not on the rotor (nodes 1..56)'),
    Row('argument', 'campbell --speeds-hz 0 100 1e8', lambda f: [
        'campbell', '--no-plots', '--speeds-hz', '0', '100', '100000000'],
        '2 <= N <= 10000 speeds, got 0.0 100.0 100000000'),
    Row('argument', 'campbell --speeds-hz 0 inf 10', lambda f: [
        'campbell', '--no-plots', '--speeds-hz', '0', 'inf', '10'],
        '--speeds-hz: need 0 <= LO < HI <= 100000 Hz'),
    Row('argument', 'campbell --speeds-hz 0 1e300 3 (an ARPACK error)', lambda f: [
        'campbell', '--out', f.out('campbell'), '--speeds-hz', '0', '1e300', '3'],
        '--speeds-hz: need 0 <= LO < HI <= 100000 Hz'),
    Row('argument', 'campbell --out an existing file', lambda f: [
        'campbell', '--out', f.file('campbell.png', 'x')], 'exists and is not a directory'),
    Row('argument', 'params --out a directory', lambda f: ['params', '--out', f.folder('pdir')],
        'cannot write (Is a directory)'),
    Row('argument', 'an unknown option', lambda f: ['analyze', f.sample(HEALTHY), '--bogus'],
        'unrecognized arguments: --bogus'),
)

EXIT = {'error': 2, 'not judged': 0, 'warning': 0, 'accepted': 0}


def _cell(text):
    return text.replace('|', '\\|')


SAYS = {'error': 'error: ', 'not judged': 'not judged: ', 'warning': 'warning: ',
        'accepted': 'accepted; '}


def markdown() -> str:
    """Return docs/bad_inputs.md: `ROWS` as a table, the command lines as made for a row."""
    files = Files()
    out = ['# Bad inputs: what each gets', '',
           'Generated from `test/test_bad_inputs.py` (`ROWS`), which runs every row through the '
           'command line and checks it: an **error** is exit 2 and exactly one `error:` line on '
           'stderr containing the text shown, never a traceback; **not judged** is exit 0 with '
           '`analyze --json` naming the text as why windows were not judged and no located '
           'element; a **warning** or an **accepted** input is exit 0 with the text on stderr. '
           'No row may hang (60 s alarm) or print a location. The numeric options of '
           '`simulate`, `report`, `reproduce`, `import-daq`, `import-ross` and `campbell` are '
           'also drawn at random (hypothesis: any float or integer, nan and inf included): '
           'exit 0 or 2, never a traceback. Regenerate after changing a row: '
           '`python test/test_bad_inputs.py > docs/bad_inputs.md`. More on the failure modes: '
           '[robustness.md](robustness.md).', '',
           '| input | case | command | the monitor says | exit |', '|---|---|---|---|---|']
    for row in ROWS:
        argv = ' '.join(row.argv(files))
        out.append(f'| {row.group} | {_cell(row.case)} | `{_cell(argv)}` | '
                   f'{SAYS[row.outcome]}`{_cell(row.says)}` | {EXIT[row.outcome]} |')
    return '\n'.join(out) + '\n'


def test_the_docs_table_is_this_table():
    assert DOC.read_text() == markdown(), (
        'docs/bad_inputs.md is out of date: python test/test_bad_inputs.py > docs/bad_inputs.md')


@pytest.fixture
def files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # a default output (campbell's out/) lands in tmp_path
    return Files(tmp_path)


def _run(argv):
    """Run the CLI on `argv` within the hang alarm; return the exit code."""
    with no_hang(HANG_S):
        return cli.main(argv)


@pytest.mark.parametrize('row', ROWS, ids=[f'{r.group}: {r.case}' for r in ROWS])
def test_each_bad_input_gets_what_the_table_says(row, files, capsys):
    argv = row.argv(files)
    code = _run(argv)
    out = capsys.readouterr()
    assert 'Traceback' not in out.out + out.err
    assert code == EXIT[row.outcome], (code, out.err)
    errors = [line for line in out.err.splitlines() if 'error:' in line]
    if row.outcome == 'error':
        assert len(errors) == 1 and errors[0].startswith('error: '), out.err
        assert row.says in errors[0], errors[0]
        assert 'located' not in out.out
        return
    assert not errors, out.err
    if row.outcome == 'not judged':
        res = json.loads(out.out)
        assert res['located_element'] is None and not res['detected']
        assert any(row.says in reason for reason in res['not_judged']), res['not_judged']
        assert all(w['element'] is None for w in res['windows'])
    else:
        lines = [line for line in out.err.splitlines() if row.says in line]
        assert lines, out.err
        assert row.outcome != 'warning' or all('warning: ' in line for line in lines)


# -- the numeric options drawn at random -------------------------------------------------------
def _text(value):
    return repr(value) if isinstance(value, float) else str(value)


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(),
                    st.integers(-3, 3), st.sampled_from([0.0, -0.0, 1e-300, 1e300]))


@pytest.fixture(scope='module')
def cheap(tmp_path_factory):
    """Return the inputs of the drawn commands: an existing file as --out, a DAQ export."""
    from test_import_daq import _synthetic_csv
    from test_import_daq import write_map

    root = tmp_path_factory.mktemp('drawn')
    (root / 'exists').write_text('x')
    return {'root': root, 'exists': str(root / 'exists'),
            'csv': str(_synthetic_csv(root / 'x.csv')), 'map': str(write_map(root / 'm.yaml'))}


def _drawn_argv(cheap, command, option, value, n):
    """Return the command line of one drawn example (`n` numbers its outputs)."""
    v = _text(value)
    if command == 'simulate':
        args = {'--duration': '1', option: v}
        return ['simulate', *[a for kv in args.items() for a in kv], '--out',
                str(cheap['root'] / f'sim{n}')]
    if command == 'report':   # a valid value meets the existing --out: refused, not analysed
        return ['report', str(BAGS / HEALTHY), '--out', cheap['exists'], option, v]
    if command == 'reproduce':   # the same: a valid duration meets the existing --out
        return ['reproduce', '--out', cheap['exists'], option, v]
    if command == 'import-daq':
        return ['import-daq', cheap['csv'], '--map', cheap['map'], '--out',
                str(cheap['root'] / f'daq{n}'), option, v]
    if command == 'import-ross':
        if option == '--unbalance':
            v = f'4:{v}'
        elif option == '--probe-angles-deg':
            v = f'{v},90'
        return ['import-ross', str(CONFIG / ROSS_TOML), '--out', str(cheap['root'] / 'r.yaml'),
                '--force', option, v]
    assert command == 'campbell'
    grid = {'LO': ['0', '100', '5'], 'HI': ['0', v, '5'], 'N': ['0', '100', v]}[option]
    if option == 'LO':
        grid[0] = v
    return ['campbell', '--no-plots', '--speeds-hz', *grid]


SIMULATE_OPTIONS = ('--duration', '--block-size', '--speed', '--noise-std', '--crack-depth',
                    '--crack-depth-final', '--crack-element', '--seed', '--nuisance-seed')
DRAWN = [('simulate', option) for option in SIMULATE_OPTIONS] + \
    [('report', '--trend-window'), ('reproduce', '--duration'), ('import-daq', '--block-size'),
     ('import-ross', '--speed-hz'), ('import-ross', '--unbalance'),
     ('import-ross', '--probe-angles-deg'), ('import-ross', '--exciter-node'),
     ('campbell', 'LO'), ('campbell', 'HI'), ('campbell', 'N')]


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(DRAWN), value=numbers, n=st.integers(0, 10**9))
def test_drawn_numeric_options_exit_0_or_2_never_a_traceback(cheap, capsys, monkeypatch,
                                                             which, value, n):
    """Any float or integer (nan, inf, huge): refused in one line or accepted, quickly."""
    command, option = which
    with monkeypatch.context() as m:   # a simulated bag of more than 1 kB: refused, no run
        m.setattr(shutil, 'disk_usage', lambda path: SimpleNamespace(free=1000))
        code = _run(_drawn_argv(cheap, command, option, value, n))
    out = capsys.readouterr()
    event(f'exit {code}')   # --hypothesis-show-statistics: how many were accepted
    assert code in (0, 2), (which, value, code, out.err)
    errors = [line for line in out.err.splitlines() if 'error:' in line]
    assert len(errors) == (1 if code == 2 else 0), out.err
    if isinstance(value, float) and not math.isfinite(value):
        assert code == 2, (which, value)


if __name__ == '__main__':
    sys.stdout.write(markdown())
