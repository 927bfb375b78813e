# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`bench detectability`: location errors in metres and the crack-model comparison (issue 24).

The paper rig between its bearings, 0.4 cracks, 60 s, expected values (harmonic balance).
"""

import json
import pathlib

import numpy as np
import pytest

from rotor_crack_monitor import cli

ROOT = pathlib.Path(__file__).resolve().parents[1]
ELEMENT_M = 0.6914 / 31      # the paper rig's shaft (config/rig.yaml) in 31 elements


@pytest.fixture(scope='module')
def paper_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp('detectability') / 'paper.json'
    assert cli.main(['bench', 'detectability', '--rig-config', str(ROOT / 'config/rig.yaml'),
                     '--config', str(ROOT / 'config/monitor.yaml'), '--candidate-span',
                     'between_bearings', '--compare-crack-model', 'ross_mayes',
                     '--json', str(out)]) == 0
    return json.loads(out.read_text())['rows']


def test_candidates_are_the_span_between_the_bearings(paper_rows):
    # bearings at nodes 8 and 32: elements 8..31
    assert [r['element'] for r in paper_rows] == list(range(8, 32))


def test_location_error_is_in_metres_from_the_element_midpoints(paper_rows, capsys):
    # noise-free, the matched fit puts our crack in its own element: error 0 m; the element
    # midpoints are (e - 1/2) l from the left end, l = 0.6914 m / 31 (config/rig.yaml)
    for r in paper_rows:
        level = r['0.1 um']
        assert level['located_element'] == r['element']
        assert level['error_m'] == 0.0
        assert level['located_position_m'] == pytest.approx((r['element'] - 0.5) * ELEMENT_M,
                                                            abs=1e-9)


def test_ross_mayes_vertical_2x_is_larger_than_ours_on_the_paper_rig(paper_rows):
    # measured with ROSS 2.3's own time response (issue 24): on the paper rig ROSS's vertical
    # 2X is 1.4-5x ours (element 16, 0.4 crack); the reconstruction gives the same order
    row = next(r for r in paper_rows if r['element'] == 16)
    vertical = (np.array(row['ross_mayes_amp_2x_m']) / np.array(row['amp_2x_m']))[1::2]
    assert np.all((vertical > 1.4) & (vertical < 5.0))


def test_location_shift_between_crack_models_is_reported(paper_rows):
    # the shift is the distance between where the same fit puts the two models' cracks
    for r in paper_rows:
        ours, ross = r['0.1 um'], r['0.1 um']['ross_mayes']
        shift = abs(ross['located_position_m'] - ours['located_position_m'])
        assert shift == pytest.approx(
            ELEMENT_M * abs(ross['located_element'] - ours['located_element']), abs=1e-9)
    moved = [r['element'] for r in paper_rows
             if r['0.1 um']['ross_mayes']['located_element'] != r['element']]
    assert len(moved) <= 2    # on the paper rig the location does not depend on the model
