# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""flake8 with the ament plugin set and configuration (setup.cfg [flake8]) over the repo."""

import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGETS = ['rotor_crack_monitor', 'test', 'bench', 'launch', 'setup.py']
HEADER = ('# Copyright 2026 rotor_crack_monitor developers\n'
          '# SPDX-License-Identifier: Apache-2.0\n')


def _area(path):
    """Group a reported path by owner area (a subpackage, or a top-level target)."""
    parts = pathlib.PurePath(path).parts
    if len(parts) > 2 and parts[0] == 'rotor_crack_monitor':
        return '/'.join(parts[:2])
    return parts[0]


@pytest.fixture(scope='module')
def flake8_report():
    targets = [t for t in TARGETS if (ROOT / t).exists()]
    out = subprocess.run([sys.executable, '-m', 'flake8', '--show-source', *targets],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode in (0, 1), f'flake8 could not run:\n{out.stderr}'
    errors = {}
    current = None
    for line in out.stdout.splitlines():
        head = line.split(':', 1)[0]
        if head.endswith('.py') and (ROOT / head).exists():
            current = _area(head)
        if current is not None:
            errors.setdefault(current, []).append(line)
    return out.returncode, errors


def _areas():
    areas = ['rotor_crack_monitor']
    package = ROOT / 'rotor_crack_monitor'
    areas += [f'rotor_crack_monitor/{p.name}' for p in sorted(package.iterdir())
              if p.is_dir() and not p.name.startswith(('_', '.'))]
    return areas + TARGETS[1:]


@pytest.mark.linter
@pytest.mark.parametrize('area', _areas())
def test_flake8(flake8_report, area):
    _rc, errors = flake8_report
    found = errors.get(area, [])
    assert not found, f'flake8 errors in {area}:\n' + '\n'.join(found)


@pytest.mark.linter
def test_flake8_clean_overall(flake8_report):
    rc, errors = flake8_report
    assert rc == 0, 'flake8 failed:\n' + '\n'.join(sum(errors.values(), []))


@pytest.mark.linter
def test_license_headers():
    missing = []
    for target in TARGETS:
        path = ROOT / target
        files = [path] if path.is_file() else sorted(path.rglob('*.py'))
        for f in files:
            text = f.read_text()
            if text.strip() and not text.startswith(HEADER):
                missing.append(str(f.relative_to(ROOT)))
    assert not missing, 'missing the Apache-2.0 header:\n' + '\n'.join(missing)
