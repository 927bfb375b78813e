# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`colcon build` of a copy of the package installs what `ros2 run` and `ros2 launch` use.

The package files (tracked, plus new files git does not ignore) are copied to a temporary
directory and built there by the venv's colcon (requirements-dev.txt), with the build, install
and log bases in the temporary directory too, so the working tree is never written to. Built
twice: plain (copies) and ``--symlink-install`` (``setup.py develop``; the usual developer
build). In both the console scripts must land in ``lib/rotor_crack_monitor/`` (where ``ros2
run`` looks, via setup.cfg's script_dir / install_scripts), the data files in
``share/rotor_crack_monitor/``, and after ``source install/setup.bash`` the installed package,
not the working tree's, is the one imported and found.
"""

import configparser
import json
import os
import pathlib
import shutil
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.slow

ROOT = pathlib.Path(__file__).resolve().parent.parent
PACKAGE = 'rotor_crack_monitor'
COLCON = pathlib.Path(sys.executable).parent / 'colcon'
_IGNORED_DIRS = {'.git', '.venv', 'build', 'install', 'log', '__pycache__', '.pytest_cache'}

# Prints setup.py's console_scripts as JSON without running setuptools.
_READ_ENTRY_POINTS = """
import json, sys, setuptools
setuptools.setup = lambda **kw: print(json.dumps(kw['entry_points']['console_scripts']))
sys.argv = ['setup.py']
exec(compile(open('setup.py').read(), 'setup.py', 'exec'))
"""

# Run inside `source install/setup.bash`: find and import every entry point as ros2 run would.
_CHECK_INSTALLED = """
import importlib, json, sys
from ament_index_python.packages import get_package_prefix, get_package_share_directory
out = {'prefix': get_package_prefix('rotor_crack_monitor'),
       'share': get_package_share_directory('rotor_crack_monitor'), 'modules': {}}
for spec in json.loads(sys.argv[1]):
    target = spec.split('=', 1)[1].strip()
    module_name, attr = target.split(':')
    module = importlib.import_module(module_name)
    assert callable(getattr(module, attr)), target
    out['modules'][target] = module.__file__
print(json.dumps(out))
"""


def package_files():
    """Return the package's files relative to ROOT: git's tracked and not-ignored ones."""
    try:
        out = subprocess.run(['git', 'ls-files', '-z', '--cached', '--others',
                              '--exclude-standard'], cwd=ROOT, capture_output=True,
                             check=True, timeout=60).stdout
        names = [n for n in out.decode().split('\0') if n]
    except (OSError, subprocess.CalledProcessError):
        # Not a git checkout (e.g. an sdist): everything but build products and the venv.
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob('*')
                 if p.is_file() and not _IGNORED_DIRS & set(p.relative_to(ROOT).parts)
                 and not any(part.endswith('.egg-info') for part in p.parts)]
    return sorted(n for n in names if (ROOT / n).is_file())


def console_scripts(src):
    """Return setup.py's console_scripts entries ('name = module:attr'), from source."""
    out = subprocess.run([sys.executable, '-c', _READ_ENTRY_POINTS], cwd=src,
                         capture_output=True, text=True, check=True, timeout=60)
    return json.loads(out.stdout.strip().splitlines()[-1])


def installed_entry_points(prefix):
    """Return the console_scripts recorded in the install tree's egg-info (name -> target)."""
    found = sorted(prefix.glob('lib/python*/site-packages/*.egg-info/entry_points.txt')) + \
        sorted(prefix.glob('lib/python*/site-packages/*.egg-link'))
    texts = [p for p in found if p.name == 'entry_points.txt']
    if not texts:  # --symlink-install: the egg-info is in the build directory it links to
        for link in found:
            target = pathlib.Path(link.read_text().splitlines()[0])
            texts += sorted(target.glob('*.egg-info/entry_points.txt'))
    assert len(texts) == 1, f'expected one entry_points.txt, found {found}'
    parser = configparser.ConfigParser()
    parser.read(texts[0])
    return dict(parser['console_scripts'])


@pytest.mark.parametrize('symlink', [False, True], ids=['plain', 'symlink-install'])
def test_colcon_build_installs_ros2_run_layout(tmp_path, symlink):
    src = tmp_path / 'src' / PACKAGE
    files = package_files()
    assert 'setup.py' in files and 'package.xml' in files
    for name in files:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    scripts = console_scripts(src)
    assert any(s.startswith('rotor-crack-monitor ') for s in scripts)

    env = {k: v for k, v in os.environ.items() if k not in ('AMENT_PREFIX_PATH', 'PYTHONPATH')}
    env['COLCON_HOME'] = str(tmp_path / 'colcon_home')  # no user defaults.yaml
    cmd = [str(COLCON), '--log-base', str(tmp_path / 'log'), 'build',
           '--base-paths', str(tmp_path / 'src'), '--build-base', str(tmp_path / 'build'),
           '--install-base', str(tmp_path / 'install')]
    if symlink:
        cmd.append('--symlink-install')
    start = time.monotonic()
    build = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=300)
    elapsed = time.monotonic() - start
    print(f'colcon build{" --symlink-install" if symlink else ""}: {elapsed:.1f} s')
    assert build.returncode == 0, build.stdout + build.stderr
    assert 'Summary: 1 package finished' in build.stdout, build.stdout

    prefix = tmp_path / 'install' / PACKAGE
    # Executables where `ros2 run rotor_crack_monitor <exe>` finds them.
    names = [s.split('=', 1)[0].strip() for s in scripts]
    for name in names:
        exe = prefix / 'lib' / PACKAGE / name
        assert exe.is_file(), f'{exe} missing; lib/{PACKAGE}: ' \
            f'{sorted(p.name for p in (prefix / "lib" / PACKAGE).glob("*"))}'
        assert os.access(exe, os.X_OK), f'{exe} is not executable'
        shebang = exe.read_text().splitlines()[0]
        assert shebang.startswith('#!') and os.access(shebang[2:].split()[0], os.X_OK), shebang
    assert sorted(installed_entry_points(prefix).items()) == \
        sorted(tuple(p.strip() for p in s.split('=', 1)) for s in scripts)

    # Data files, identical to the sources, and the ament index marker.
    share = prefix / 'share' / PACKAGE
    data = ['package.xml'] + [n for n in files if n.startswith('config/') and
                              n.endswith('.yaml')]
    data += [n for n in files if n.startswith('launch/')]
    assert any(n.startswith('config/') for n in data)
    for name in data:
        assert (share / name).is_file(), f'{share / name} missing'
        assert (share / name).read_bytes() == (ROOT / name).read_bytes(), name
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()

    # In the sourced environment: the CLI runs from lib/ and reports the installed share dir,
    # and every entry point imports from the build, not from the working tree.
    script = (f'source install/setup.bash && install/{PACKAGE}/lib/{PACKAGE}/rotor-crack-monitor'
              f' info && {sys.executable} -c "$CHECK" "$SCRIPTS"')
    run_env = dict(env, CHECK=_CHECK_INSTALLED, SCRIPTS=json.dumps(scripts))
    run = subprocess.run(['bash', '-c', script], cwd=tmp_path, env=run_env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert f'share dir: {share}' in lines, run.stdout
    configs = sorted(pathlib.PurePath(n).relative_to('config').as_posix() for n in files
                     if n.startswith('config/'))
    assert f'config files: {", ".join(configs)}' in lines, run.stdout
    found = json.loads(lines[-1])
    assert pathlib.Path(found['prefix']) == prefix
    assert pathlib.Path(found['share']) == share
    for target, module_file in found['modules'].items():
        module_path = pathlib.Path(module_file).resolve()
        assert tmp_path in module_path.parents, f'{target} imported from {module_path}'
