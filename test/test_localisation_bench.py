# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The localisation benchmark on a tiny configuration: outputs exist and are consistent."""

import csv
import json

import numpy as np
import pytest

from rotor_crack_monitor.benchmarks import localisation as bench_mod


@pytest.fixture(scope='module')
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp('loc')
    info = bench_mod.run_benchmark(bench_mod.QUICK, out, make_plots=True, log=None)
    return out, info


def test_outputs_written(result):
    """Table (CSV + Markdown), confusion CSVs, calibration and every plot are written."""
    out, _info = result
    for name in ('cases.csv', 'summary.csv', 'summary.md', 'summary.json', 'calibration.csv',
                 'identifiability.csv', 'detection.png', 'accuracy.png', 'calibration.png',
                 'identifiability.png', 'confusion_27hz_1s.png'):
        assert (out / name).stat().st_size > 0, name
    head = json.loads((out / 'summary.json').read_text())
    assert set(head['thresholds']) >= {'27hz_1s_bank', '27hz_1s_glrt', '27hz_2s_baseline'}


def test_case_counts_and_confusion_row_sums(result):
    """Every (element, depth, seed) is one case per localiser; confusion rows sum to it."""
    out, info = result
    q = bench_mod.QUICK
    rows = info['rows']
    short = [r for r in rows if r['depth'] > 0 and r['seed'] >= 0
             and r['window_s'] == q.short_window_s]
    assert len(short) == len(q.elements) * len(q.depths) * q.seeds
    for name in bench_mod.LOCALISERS:
        m = bench_mod.confusion(rows, 27.0, q.short_window_s, name)
        assert m.shape == (31, 32)
        for e in range(1, 32):
            expected = len(q.depths) * q.seeds if e in q.elements else 0
            assert m[e - 1].sum() == expected
        on_disk = np.loadtxt(out / f'confusion_{name}_27hz_1s.csv', delimiter=',')
        np.testing.assert_array_equal(on_disk, m)
    with open(out / 'cases.csv') as f:
        assert sum(1 for _ in csv.DictReader(f)) == len(rows)


def test_thresholds_give_the_false_alarm_rate_on_healthy_runs(result):
    """At most alpha (+ one run) of the healthy runs exceed each calibrated threshold."""
    _out, info = result
    rows = info['rows']
    healthy = [r for r in rows if r['depth'] == 0 and r['window_s'] == 1.0]
    assert len(healthy) == bench_mod.QUICK.healthy_short
    for st in bench_mod.STATISTICS:
        frac = np.mean([r[f'detected_{st}'] for r in healthy])
        assert frac <= bench_mod.QUICK.false_alarm + 1.0 / len(healthy)


def test_healthy_baseline_statistic_follows_its_noise_model(result):
    """The benchmark's noise is the one the baseline assumes: mean of chi-square(24) ~ 24."""
    _out, info = result
    tot = [r['stat_baseline'] for r in info['rows'] if r['depth'] == 0 and r['seed'] >= 0]
    assert np.mean(tot) == pytest.approx(24.0, abs=4 * np.sqrt(48 / len(tot)))


def test_summary_rates_are_fractions_of_the_cases(result):
    """Rates lie in [0, 1]; within one element >= top 1; located implies detected."""
    _out, info = result
    for s in info['summary']:
        for k, v in s.items():
            if k.startswith(('det_', 'paper_', 'matched', 'baseline_')) and v == v:
                assert 0.0 <= v <= 1.0, k
        for name in bench_mod.LOCALISERS:
            assert s[f'{name}_within1'] >= s[f'{name}_top1']
            assert s[f'{name}_within1'] <= s[f'det_{bench_mod.LOCALISER_DETECTOR[name]}']


def test_annotate_and_threshold_logic_on_synthetic_rows():
    """Quantile thresholds, detection gating, within-one and confident-wrong flags."""
    def row(depth, element, stat, located, conf=0.9, amb=''):
        # 22.3 mm elements: element e's midpoint at (e - 0.5) x 22.3 mm
        r = {'speed_hz': 27.0, 'window_s': 2.0, 'depth': depth, 'element': element,
             'seed': 1, 'region': bench_mod.region(element, bench_mod.BenchSettings()),
             'position_m': (element - 0.5) * 0.0223}
        for st in bench_mod.STATISTICS:
            r[f'stat_{st}'] = stat
        for n in bench_mod.LOCALISERS:
            r.update({f'{n}_element': located, f'{n}_confidence': conf, f'{n}_ambiguous': amb,
                      f'{n}_position_m': (located - 0.5) * 0.0223})
        return r
    rows = [row(0.0, 0, float(i), 1) for i in range(100)]
    rows += [row(0.4, 16, 1e3, 17), row(0.4, 16, 1e3, 20), row(0.4, 16, 1e3, 20, amb='20'),
             row(0.4, 16, 1.0, 16)]
    thr = bench_mod.thresholds(rows, 0.01)
    assert thr[(27.0, 2.0, 'bank')] == pytest.approx(np.quantile(np.arange(100.0), 0.99))
    bench_mod.annotate(rows, thr)
    near, far, far_amb, weak = rows[-4:]
    assert near['matched_within1'] and not near['matched_top1']
    assert far['matched_confident_wrong'] and not far_amb['matched_confident_wrong']
    assert not weak['detected_glrt'] and not weak['matched_within1']
    summ = [s for s in bench_mod.summary_table(rows) if s['region'] == 'all'][0]
    assert summ['cases'] == 4 and summ['matched_within1'] == pytest.approx(0.25)
    # errors in metres over the 3 detected cases: 1, 4 and 4 elements off
    assert near['matched_error_m'] == pytest.approx(0.0223)
    assert weak['matched_error_m'] != weak['matched_error_m']  # not detected: NaN
    assert summ['matched_error_m_median'] == pytest.approx(4 * 0.0223)
    assert summ['matched_error_m_p90'] == pytest.approx(4 * 0.0223)


def test_regions_follow_each_rotors_bearings():
    # the paper rig's bearings at nodes 8 and 32; ROSS's compressor's at its nodes 7 and 48,
    # ours 8 and 49
    paper, compressor = bench_mod.BenchSettings(), bench_mod.BenchSettings(rig='compressor')
    assert [bench_mod.region(e, paper) for e in (7, 8, 31, 32)] == \
        ['overhang', 'between', 'between', 'overhang']
    assert [bench_mod.region(e, compressor) for e in (7, 8, 48, 49)] == \
        ['overhang', 'between', 'between', 'overhang']


def test_growth_and_coastdown_errors_in_metres_on_synthetic_rows():
    # bench realistic: the median distance of the ERROR windows from depth 0.35 on; bench
    # coastdown: of every ERROR window; both against the cracked element's midpoint
    from rotor_crack_monitor.benchmarks import coastdown
    from rotor_crack_monitor.benchmarks import realistic
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    z16 = 15.5 * 0.6914 / 31          # element 16's midpoint on the paper rig [m]
    rows = [{'depth': d, 'detected': 1, 'error': e, 'top_element': el, 'confidence': 0.9,
             'position_m': (el - 0.5) * 0.6914 / 31}
            for d, e, el in ((0.2, 0, 14), (0.3, 1, 18), (0.35, 1, 17), (0.4, 1, 16),
                             (0.45, 1, 16))]
    g = realistic.growth_metrics(rows, 16, z16)
    assert g['error_m_from_0.35'] == pytest.approx(0.0)      # median of 1, 0, 0 elements
    assert g['depth_located_from'] == 0.35
    model = build_model(load_rig())
    cd = [{'run': 'c16', 'element': 16, 'depth': 0.2, 'judged': 1, 'detected': 1, 'error': 1,
           'speed_hz': 30.0, 'statistic': 100.0, 'threshold': 30.0, 'top_element': el,
           'position_m': model.element_midpoint_m(el)} for el in (16, 18, 19)]
    summary = coastdown.summarise(cd, [16], 0.2, model)
    assert summary['runs'][0]['error_m_median'] == pytest.approx(2 * 0.6914 / 31)


def test_realistic_healthy_job_tallies_the_changes_named(tmp_path):
    """A short calibration, then a healthy run: its windows' named changes counted by kind."""
    import yaml

    from rotor_crack_monitor.benchmarks import realistic
    from rotor_crack_monitor.core.model.config import packaged_config_path
    config = yaml.safe_load(packaged_config_path('monitor.yaml').read_text())
    config['monitor']['indicators'].update(window_s=1.0, hop_s=1.0)
    config['monitor']['change'].update(min_windows_per_dimension=2.0, monte_carlo_draws=2000)
    path = tmp_path / 'monitor.yaml'
    path.write_text(yaml.safe_dump(config))
    cal = realistic.run_job(realistic.Job('calibrate', 'typical', 5, 1, 40.0), config=str(path))
    healthy = realistic.run_job(realistic.Job('healthy', 'typical', 5, 2, 20.0),
                                cal['baseline'], config=str(path))
    judged = healthy['judged_windows']
    assert judged >= 15 and sum(healthy['not_judged_reasons'].values()) == \
        healthy['n_windows'] - judged
    # each kind counted once per window; the preset's unbalance drift moved the 1X between
    # the two runs (10 % std), the same in every window
    assert all(0 < n <= judged for n in healthy['changes_named'].values())
    assert healthy['changes_named'].get('1X change') == judged, healthy['changes_named']
    assert realistic._kind('probe y3 gain +3.1 %') == 'probe y3 gain'
    assert realistic._kind('1X change 18 % (unbalance or bow)') == '1X change'
    assert realistic._kind('2X at the coupling 1.2 N (misalignment?)') == '2X at the coupling'
    total = realistic.summarise('typical', [healthy, healthy], [], 1e-3, 1.0)
    assert total['healthy_changes_named'] == {k: 2 * n
                                              for k, n in healthy['changes_named'].items()}
