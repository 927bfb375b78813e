# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The HTML report of a sample bag, rendered in real headless Chromium.

Every figure must decode in the browser (a tiny script appended to a copy of the page writes
each <img>'s naturalWidth into the DOM, read back with --dump-dom), the screenshot must not be
blank, and the numbers embedded in the page must equal ``analyze --json`` on the same bag.
Chromium is a Debian package (``scripts/setup.sh`` installs it when run as root): without it
this test fails and says so, it is never skipped.
"""

import html.parser
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from rotor_crack_monitor.reporting import html_report as report

ROOT = pathlib.Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'crack_e16_mu040'
CHROMIUM = pathlib.Path('/usr/bin/chromium')
CHROMIUM_FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
                  '--no-first-run', '--disable-background-networking',
                  '--disable-component-update', '--disable-sync')
CHECK_SCRIPT = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var out = document.createElement('pre');
  out.id = 'figure-check';
  out.textContent = JSON.stringify(imgs.map(function (im) {
    return {figure: im.dataset.figure, complete: im.complete, width: im.naturalWidth,
            height: im.naturalHeight};
  }));
  document.body.appendChild(out);
});
</script>"""


def _chromium(*args, tmp_path):
    """Run headless Chromium; return its stdout."""
    assert CHROMIUM.exists(), (
        f'{CHROMIUM} is missing: the report test needs headless Chromium. Run '
        '`sudo bash scripts/setup.sh` (installs the Debian package chromium) or '
        '`apt-get install -y --no-install-recommends chromium`.')
    profile = tmp_path / 'chromium-profile'
    profile.mkdir(exist_ok=True)
    proc = subprocess.run([str(CHROMIUM), *CHROMIUM_FLAGS, f'--user-data-dir={profile}', *args],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


class _ById(html.parser.HTMLParser):
    """Collect the text of elements with an id (script contents included)."""

    def __init__(self):
        super().__init__()
        self.text = {}
        self._stack = []

    def handle_starttag(self, tag, attrs):
        self._stack.append(dict(attrs).get('id'))

    def handle_endtag(self, tag):
        if self._stack:
            self._stack.pop()

    def handle_data(self, data):
        for element_id in self._stack:
            if element_id:
                self.text[element_id] = self.text.get(element_id, '') + data


@pytest.fixture(scope='module')
def rendered(tmp_path_factory):
    """Write the report with the CLI and run analyze --json on the same bag."""
    out = tmp_path_factory.mktemp('report')
    env = dict(os.environ)
    cli = [sys.executable, '-m', 'rotor_crack_monitor.cli']
    proc = subprocess.run([*cli, 'report', str(BAG), '--out', str(out)], capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    ana = subprocess.run([*cli, 'analyze', str(BAG), '--json'], capture_output=True, text=True,
                         env=env, timeout=300)
    assert ana.returncode == 0, ana.stderr
    return out, json.loads(ana.stdout)


def test_report_renders_every_figure_in_chromium(rendered, tmp_path):
    out, _analysis = rendered
    page = (out / 'report.html').read_text(encoding='utf-8')
    assert 'http://' not in page and 'https://' not in page, 'self-contained: no URL'
    probe = tmp_path / 'probe.html'
    probe.write_text(page.replace('</body>', CHECK_SCRIPT + '</body>'), encoding='utf-8')
    dom = _chromium('--virtual-time-budget=10000', '--dump-dom', probe.as_uri(),
                    tmp_path=tmp_path)
    parser = _ById()
    parser.feed(dom)
    assert 'figure-check' in parser.text, f'the check script did not run:\n{dom[-2000:]}'
    images = json.loads(parser.text['figure-check'])
    assert [im['figure'] for im in images] == [fid for fid, _title in report.FIGURES]
    for im in images:
        assert im['complete'] and im['width'] > 300 and im['height'] > 150, im

    shot = tmp_path / 'report.png'
    _chromium(f'--screenshot={shot}', '--window-size=1200,9000', '--hide-scrollbars',
              (out / 'report.html').as_uri(), tmp_path=tmp_path)
    import matplotlib.pyplot as plt
    pixels = plt.imread(shot)[:, :, :3]                     # (h, w, 3) in [0, 1]
    assert pixels.shape[:2] == (9000, 1200)
    inked = np.any(pixels < 0.9, axis=2)                    # not white
    rows = inked.any(axis=1)
    assert inked.mean() > 0.03, f'screenshot nearly blank ({inked.mean():.4f} inked)'
    # ink reaches far down the page: the figures are laid out, not just the title
    assert np.flatnonzero(rows)[-1] > 4000
    colourful = (pixels.max(axis=2) - pixels.min(axis=2)) > 0.3
    assert colourful.mean() > 0.002, 'no coloured plot lines in the screenshot'


def test_report_numbers_equal_analyze_json(rendered):
    out, analysis = rendered
    parser = _ById()
    parser.feed((out / 'report.html').read_text(encoding='utf-8'))
    embedded = json.loads(parser.text['analysis'])
    assert embedded == analysis
    assert json.loads((out / 'analysis.json').read_text()) == analysis
    # the window history is analyze's, and holds the window analyze reports
    history = json.loads(parser.text['history'])
    assert history == analysis['windows'] and len(history) == analysis['n_windows']
    assert sum(w['detected'] for w in history) == analysis['detected_windows']
    reported = [w for w in history if w['t_end_s'] == analysis['reported_window_t_end_s']]
    assert reported[0]['statistic'] == max(analysis['statistic'])
    assert reported[0]['level'] == 'ERROR'
    # the verdict shown is analyze's
    verdict = parser.text['verdict']
    assert f'element {analysis["located_element"]} ' in verdict
    assert f'confidence {analysis["confidence"]:.2f}' in verdict
    assert analysis['located_element'] == 16      # the bag's simulated crack
    # the channel health table: every channel of the simulated rig OK
    assert [c['state'] for c in analysis['channels']] == ['OK'] * 10
    assert 'Every channel OK over the whole record.' in parser.text['section-channels']


def test_vector_trends_recover_a_known_1x_2x_vector():
    """2X/1X amplitude and lag conventions against a synthetic probe signal."""
    from rotor_crack_monitor.core.records import RigRecord
    t = np.arange(2000) * 1e-3
    omega = 2 * np.pi * 27.0
    phi = omega * t
    probes = np.zeros((t.size, 6))
    # 1X: 100 um pp peaking 30 deg of rotation after the reference; 2X: 8 um pp, lag 200 deg
    probes[:, 0] = 50e-6 * np.cos(phi - np.radians(30)) + 4e-6 * np.cos(2 * phi - np.radians(200))
    rec = RigRecord(t, probes, np.zeros((t.size, 2)), phi, np.full(t.size, omega))
    tr = report.vector_trends(rec, 0.25)
    np.testing.assert_allclose(tr['amp_pp_m_1'][:, 0], 100e-6, rtol=1e-9)
    np.testing.assert_allclose(tr['lag_deg_1'][:, 0], 30.0, atol=1e-6)
    np.testing.assert_allclose(tr['amp_pp_m_2'][:, 0], 8e-6, rtol=1e-9)
    np.testing.assert_allclose(tr['lag_deg_2'][:, 0], 200.0, atol=1e-6)
    np.testing.assert_allclose(tr['speed_hz'], 27.0)
