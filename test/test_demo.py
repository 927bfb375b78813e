# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The README's main job: `rotor-crack-monitor demo` runs the graph and locates the crack."""

import os
import re
import subprocess
import sys

import pytest

from rotor_crack_monitor.io import bag as bagio

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_demo_locates_the_crack_and_records_the_run(tmp_path):
    """A 40 % crack in element 20: detected, located within one element, run recorded."""
    env = dict(os.environ)
    run = subprocess.run(
        [sys.executable, '-m', 'rotor_crack_monitor.cli', 'demo', '--crack-element', '20',
         '--duration', '8', '--rate', '1', '--out', str(tmp_path)],
        capture_output=True, text=True, timeout=240, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    found = re.search(r'CRACK DETECTED, located at element (\d+)', run.stdout)
    assert found, run.stdout
    assert abs(int(found.group(1)) - 20) <= 1, run.stdout
    bag = re.search(r'demo: recorded (\S+)', run.stdout).group(1)
    record = bagio.read_rig_record(bag)
    assert len(record) == 8000  # every sample of the 8 s run at 1 kHz was recorded
    assert bagio.read_rig_info(bag)['crack']['element'] == 20
