# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
A built wheel installs with its declared dependencies into a clean venv, and its commands run.

The package files (as `test_colcon.package_files` selects them) are copied to a temporary
directory, ``pip wheel --no-deps`` builds the wheel there (the working tree is never written
to), a new venv without pip gets it from this venv's pip (``pip --python``) with every
dependency from what ``pip install`` reaches here (index, find-links, cache), bytecode
compilation skipped for speed. Then, outside the source tree, without PYTHONPATH and without
AMENT_PREFIX_PATH (a Python user sets neither): every module of the package imports (all
runtime dependencies are declared), ``rotor-crack-monitor info`` finds the data files inside the
installed package, and ``campbell --json``, ``simulate`` and ``analyze`` of its bag succeed.
With AMENT_PREFIX_PATH naming the venv, the ament index's share directory is used instead.
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest
from test_colcon import package_files

pytestmark = pytest.mark.slow

ROOT = pathlib.Path(__file__).resolve().parent.parent

_IMPORT_ALL = """
import importlib, pkgutil
import rotor_crack_monitor as pkg
names = [m.name for m in pkgutil.walk_packages(pkg.__path__, 'rotor_crack_monitor.')]
failed = []
for name in names:
    try:
        importlib.import_module(name)
    except Exception as exc:
        failed.append(f'{name}: {type(exc).__name__}: {exc}')
print(pkg.__file__)
print('\\n'.join(failed))
"""


def _run(cmd, timeout, **kwargs):
    out = subprocess.run([str(c) for c in cmd], capture_output=True, text=True,
                         timeout=timeout, **kwargs)
    assert out.returncode == 0, (cmd, out.stdout[-3000:], out.stderr[-3000:])
    return out.stdout


def test_wheel_installs_and_runs_in_a_clean_venv(tmp_path):
    src = tmp_path / 'src'
    for name in package_files():
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    wheels = tmp_path / 'wheels'
    _run([sys.executable, '-m', 'pip', 'wheel', '--no-deps', '-q', '-w', wheels, src], 600)
    (wheel,) = wheels.glob('rotor_crack_monitor-*.whl')
    venv = tmp_path / 'venv'
    _run([sys.executable, '-m', 'venv', '--without-pip', venv], 120)
    python = venv / 'bin' / 'python'
    _run([sys.executable, '-m', 'pip', '--python', python, 'install', '-q', '--no-compile',
          wheel], 1200)
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH')}
    run_dir = tmp_path / 'elsewhere'
    run_dir.mkdir()
    lines = _run([python, '-c', _IMPORT_ALL], 300, env=env, cwd=run_dir).splitlines()
    assert lines[0].startswith(str(venv)), lines[0]       # the installed copy, not the source
    assert lines[1:] == [] or lines[1:] == [''], lines[1:]
    package = pathlib.Path(lines[0]).parent
    exe = venv / 'bin' / 'rotor-crack-monitor'
    info = _run([exe, 'info'], 300, env=env, cwd=run_dir).splitlines()
    assert f'share dir: {package / "data"}' in info, info
    configs = sorted(pathlib.PurePath(n).relative_to('config').as_posix()
                     for n in package_files() if n.startswith('config/'))
    assert f'config files: {", ".join(configs)}' in info, info
    for name in configs:
        assert (package / 'data' / 'config' / name).read_bytes() == \
            (ROOT / 'config' / name).read_bytes(), name
    camp = json.loads(_run([exe, 'campbell', '--json'], 300, env=env, cwd=run_dir))
    assert camp['running_speed_hz'] == 27.0 and len(camp['forward_critical_speeds_hz']) >= 2
    _run([exe, 'simulate', '--duration', '3.5', '--out', 'bag'], 300, env=env, cwd=run_dir)
    analysis = json.loads(_run([exe, 'analyze', 'bag', '--json'], 600, env=env, cwd=run_dir))
    assert analysis['bank_candidates'] == list(range(1, 32)), analysis['bank_candidates']

    # With the venv's ament index (where the ROS wheels register), its share dir wins.
    ament_env = dict(env, AMENT_PREFIX_PATH=str(venv))
    info = _run([exe, 'info'], 300, env=ament_env, cwd=run_dir)
    assert f'share dir: {venv / "share" / "rotor_crack_monitor"}' in info
