# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""Package metadata agrees across files; the environment script does what it says."""

import os
import pathlib
import subprocess
import xml.etree.ElementTree as ET

import rotor_crack_monitor

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_versions_agree():
    tree = ET.parse(ROOT / 'package.xml').getroot()
    assert tree.get('format') == '3'
    assert tree.findtext('name') == 'rotor_crack_monitor'
    assert tree.findtext('version') == rotor_crack_monitor.__version__
    assert f"version='{rotor_crack_monitor.__version__}'" in (ROOT / 'setup.py').read_text()
    assert tree.find('export/build_type').text == 'ament_python'
    assert (ROOT / 'resource' / 'rotor_crack_monitor').is_file()


def _env_after_sourcing(extra_env):
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    env.update(extra_env)
    out = subprocess.run(
        ['bash', '-c', 'source scripts/env.sh && source scripts/env.sh && env'],
        cwd=ROOT, env=env, capture_output=True, text=True, check=True, timeout=30)
    return dict(line.split('=', 1) for line in out.stdout.splitlines() if '=' in line)


def test_env_script():
    env = _env_after_sourcing({'AMENT_PREFIX_PATH': '/opt/other'})
    assert env['OPENBLAS_NUM_THREADS'] == '1'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 1 <= int(env['ROS_DOMAIN_ID']) <= 100
    assert env['AMENT_PREFIX_PATH'] == f'{ROOT / ".venv"}:/opt/other'  # once, though sourced twice
    assert _env_after_sourcing({'ROS_DOMAIN_ID': '77'})['ROS_DOMAIN_ID'] == '77'


def test_ci_entry_point_runs_the_test_script():
    text = (ROOT / '.ci' / 'run').read_text()
    assert text.startswith('#!/usr/bin/env bash\nset -euo pipefail\n')
    assert 'exec bash scripts/test.sh' in text
