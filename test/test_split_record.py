# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Split bags as one record, judged exactly as the same record in one bag.

`analyze`, `report`, `calibrate` and `api.read_bag` take a split bag, a list of bags or a
folder of them, joined in time order: the verdict, windows and statistics equal to 1e-12.
Overlaps and gaps beyond the gap rule are refused with a message naming both bags.
"""

import json
import math
import pathlib

import numpy as np
import pytest
from test_calibrate_cli import machine

from rotor_crack_monitor import api
from rotor_crack_monitor import cli
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import bagsplit
from rotor_crack_monitor.io import contract

BAGS = pathlib.Path(__file__).resolve().parents[1] / 'bags'
CRACKED = BAGS / 'crack_e16_mu040'


def write_split(source, path):
    """Copy bag `source` into a split bag at `path` (the recorder's writer); return its files."""
    with bagsplit.SplitBagWriter(path, bagsplit.SplitPolicy(
            max_bag_size=bagsplit.MIN_BAG_SIZE)) as writer:
        for topic, msgtype in bagio.bag_topics(source).items():
            latched = topic == contract.RIG_INFO_TOPIC
            writer.add_raw_connection(topic, msgtype, contract.QOS_LATCHED if latched
                                      else contract.QOS_BLOCK_STREAM, latched=latched)
        for topic, _type, t_ns, raw in bagio.read_raw(source):
            writer.write_raw(topic, raw, t_ns)
    return writer.files


def write_pieces(source, folder, cuts):
    """Write bag `source` as separate bags cut at samples `cuts` (block boundaries)."""
    record, info = bagio.read_rig_record(source), bagio.read_rig_info(source)
    bounds = [0, *cuts, len(record)]
    paths = []
    for k, (a, b) in enumerate(zip(bounds, bounds[1:])):
        paths.append(folder / f'part_{k}')
        bagio.write_rig_record(paths[-1], record.samples(a, b), block_size=50, info=info)
    return paths


def assert_same(a, b, path='analysis'):
    """Assert two analysis dicts equal: numbers to 1e-12 (relative), everything else exactly."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for key in a:
            assert_same(a[key], b[key], f'{path}.{key}')
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f'{path}[{i}]')
    elif isinstance(a, float) and isinstance(b, float):
        assert (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-12,
                                                                 abs_tol=1e-300), path
    else:
        assert a == b, path


@pytest.fixture(scope='module')
def reference():
    """Return analyze's dict of the cracked sample bag, one file."""
    return api.analyze(CRACKED).to_dict()


def test_split_bag_is_judged_as_the_one_bag(tmp_path, reference):
    """The recorder's split form of the record: the same verdict and statistics."""
    files = write_split(CRACKED, tmp_path / 'split')
    assert len(files) >= 10
    got = api.analyze(tmp_path / 'split').to_dict()
    assert got['status'] == 'crack' and got['located_element'] == reference['located_element']
    assert_same(got, reference)


def test_list_and_folder_of_bags_are_one_record(tmp_path, reference):
    """Three bags given in any order, or their folder: joined in time order, same result."""
    parts = write_pieces(CRACKED, tmp_path / 'folder', [3000, 7050])
    for given in ([parts[2], parts[0], parts[1]], tmp_path / 'folder'):
        assert_same(api.analyze(given).to_dict(), reference)
    whole = bagio.read_rig_record(CRACKED)
    joined = api.read_bag([str(p) for p in parts[::-1]]).record
    np.testing.assert_array_equal(joined.t_s, whole.t_s)
    np.testing.assert_array_equal(joined.probes_m, whole.probes_m)


def test_cli_analyze_and_report_take_several_bags(tmp_path, capsys, reference):
    """`analyze BAG BAG ...` and `report BAG BAG ...` print the one-bag verdict."""
    parts = write_pieces(CRACKED, tmp_path / 'folder', [6000])
    assert cli.main(['analyze', *map(str, parts), '--json']) == 0
    assert_same(json.loads(capsys.readouterr().out), json.loads(json.dumps(reference)))
    assert cli.main(['report', str(parts[1]), str(parts[0]), '--out',
                     str(tmp_path / 'rep')]) == 0
    written = json.loads((tmp_path / 'rep' / 'analysis.json').read_text())
    assert_same(written, json.loads(json.dumps(reference)))
    page = (tmp_path / 'rep' / 'report.html').read_text()
    assert f'{parts[1]} + {parts[0]}' in page   # named as given


def test_overlap_and_gap_are_refused(tmp_path, capsys):
    """Bags that overlap or leave a gap beyond stream.gap_factor: one error naming both."""
    whole = bagio.read_rig_record(CRACKED)
    first, second, late = tmp_path / 'first', tmp_path / 'second', tmp_path / 'late'
    bagio.write_rig_record(first, whole.samples(0, 3000), block_size=50)
    bagio.write_rig_record(second, whole.samples(2950, 6000), block_size=50)
    bagio.write_rig_record(late, whole.samples(3050, 6000), block_size=50)   # 50 missing
    assert cli.main(['analyze', str(first), str(second)]) == 2
    err = capsys.readouterr().err
    assert f'error: {second} (t 2.95..5.999 s) overlaps {first} (t 0..2.999 s)' in err
    assert cli.main(['analyze', str(first), str(late)]) == 2
    err = capsys.readouterr().err
    assert f'{late} starts 0.051 s after {first} ends' in err
    assert 'more than the gap rule allows (1.5 sample periods of 0.001 s)' in err
    assert cli.main(['analyze', str(first), str(first)]) == 2
    assert 'given twice in one record' in capsys.readouterr().err


def test_calibrate_takes_a_folder_as_one_record(tmp_path):
    """A baseline learned from a folder of pieces equals the one learned from the bag."""
    whole = tmp_path / 'whole'
    bagio.write_rig_record(whole, machine(250.0, 1), 500)   # long enough for a baseline
    write_pieces(whole, tmp_path / 'folder', [100000, 175000])
    api.calibrate([whole], out=tmp_path / 'one.json')
    api.calibrate([tmp_path / 'folder'], out=tmp_path / 'joined.json')
    one, joined = (json.loads((tmp_path / f).read_text()) for f in ('one.json', 'joined.json'))
    # what differs: the time of writing, the sources named (also in the stored records,
    # whose samples, windows and coefficients are the same), hence the content digest
    assert sorted(k for k in one if one[k] != joined[k]) == ['content_sha256', 'created_utc',
                                                             'records', 'sources']
    assert one['sources'] == [str(whole)]
    assert joined['sources'] == [' + '.join(str(tmp_path / 'folder' / f'part_{k}')
                                            for k in range(3))]
    for key in ('content_sha256', 'created_utc', 'sources'):
        one.pop(key), joined.pop(key)
    for r in one['records'] + joined['records']:
        r.pop('name')
    assert_same(one, joined)   # every learned number: equal to 1e-12
