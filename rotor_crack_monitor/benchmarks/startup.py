# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the import CPU of `simulate`, `analyze`, `calibrate` and `info` (target <= 0.7 s).

Each command runs in a fresh interpreter on a real, short input (a 0.2 s simulated bag of
the paper's rig, written by the `simulate` run itself), with ``builtins.__import__`` wrapped to
add up the process CPU time spent in outermost imports: what the command pays for the
modules it loads, wherever they are imported (module level or inside a function). The
modules numba itself imports on the first call of a compiled function (loading it from the
cache, or compiling it) are counted apart ("numba 1st"); the rest of that call is in the total
CPU. `analyze` and `calibrate` refuse a bag that short (exit 2) once their imports are done
(a real `calibrate` then imports scipy.stats for its Monte Carlo's Wishart draws: work, after
the start-up). The runs share the user's cache of pole placements (`core.memo`), so the best
of `--repeat` is a warm start, as every start after a rig's first is; one `analyze` with an
empty cache is printed too (``analyze cold``: it imports scipy.signal to place the poles).

Baselines measured in the same run: the import CPU of ``import numpy`` and the total CPU of
``python -c pass`` (the interpreter's own start-up). Also printed: which heavy modules each
command loaded, and the import CPU of every run (the spread is the machine's).

Bytecode: by default the children inherit the environment; with ``PYTHONDONTWRITEBYTECODE``
set (some CI and sandboxes set it) the package's own modules, which have no ``.pyc`` in a
source tree, are compiled at every start (0.03-0.06 s here), which an installed package
never does. ``--bytecode cached`` runs the children with bytecode written to and read from a
private ``PYTHONPYCACHEPREFIX`` (the benchmark's temporary directory; every module's, after
one untimed start of each command): the start of an installed package.
"""

import json
import os
import subprocess
import sys
import tempfile

from rotor_crack_monitor.benchmarks import common
from rotor_crack_monitor.core import memo

NAME = 'startup'
DESCRIPTION = ('import CPU of simulate, analyze, calibrate, info in a fresh interpreter '
               '(target <= 0.7 s each)')
TARGET_S = 0.7

#: Modules worth knowing about when they are loaded (each costs 0.1 s of CPU or more).
HEAVY = ('numba', 'scipy.signal', 'scipy.stats', 'scipy.interpolate', 'scipy.optimize',
         'scipy.sparse.linalg', 'matplotlib', 'rosbags', 'mcap', 'mcap_ros2', 'control',
         'rclpy')

# Run in the child: count the CPU of outermost imports, run the command (or import a
# module), write {import_cpu_s, total_cpu_s, exit, heavy} to the file argv[1].
_CHILD = r"""
import builtins, json, sys, time
_import, _depth, _spent = builtins.__import__, [0], {'modules': 0.0, 'numba': 0.0}
def _in_numba_call():
    frame = sys._getframe(2)
    while frame is not None:
        if frame.f_globals.get('__name__', '').startswith('numba.core.dispatcher'):
            return True
        frame = frame.f_back
    return False
def _counted(*args, **kwargs):
    if _depth[0]:
        return _import(*args, **kwargs)
    _depth[0] += 1
    kind = 'numba' if _in_numba_call() else 'modules'
    start = time.process_time()
    try:
        return _import(*args, **kwargs)
    finally:
        _spent[kind] += time.process_time() - start
        _depth[0] -= 1
builtins.__import__ = _counted
out, mode, rest = sys.argv[1], sys.argv[2], sys.argv[3:]
code = 0
try:
    if mode == 'import':
        exec('import ' + rest[0])
    elif mode == 'cli':
        from rotor_crack_monitor import cli
        code = cli.main(rest)
except SystemExit as exc:
    code = exc.code
heavy = HEAVY_NAMES
with open(out, 'w') as fh:
    json.dump({'import_cpu_s': _spent['modules'], 'numba_import_cpu_s': _spent['numba'],
               'total_cpu_s': time.process_time(), 'exit': code,
               'heavy': [m for m in heavy if m in sys.modules]}, fh)
"""


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--repeat', type=int, default=3,
                        help='fresh interpreters per command; the best is reported (3)')
    parser.add_argument('--bytecode', choices=('inherit', 'cached'), default='inherit',
                        help="the children's bytecode: the environment's (inherit, default) "
                             'or cached in a private PYTHONPYCACHEPREFIX after one untimed '
                             'start per command (cached: as an installed package starts)')


def child(mode, args, out_file, cwd, env=None) -> dict:
    """Run the counting interpreter once (`env`: its environment); return what it measured."""
    source = _CHILD.replace('HEAVY_NAMES', repr(HEAVY))
    done = subprocess.run([sys.executable, '-c', source, str(out_file), mode, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600, env=env)
    if done.returncode != 0 or not os.path.exists(out_file):
        raise RuntimeError(f'{mode} {" ".join(args)}: exit {done.returncode}: '
                           f'{done.stderr[-2000:]}')
    with open(out_file) as fh:
        return json.load(fh)


def best_of(repeat, mode, args, work, prepare=None, env=None, warm_up=False) -> dict:
    """
    Return the run of `repeat` with the least import CPU (each in a fresh interpreter).

    Its ``runs`` key lists the import CPU of all of them, in order. `warm_up`: start the
    command once first, untimed (to write the bytecode cache).
    """
    runs = []
    for i in range(-1 if warm_up else 0, repeat):
        if prepare is not None:
            prepare()
        run = child(mode, args, os.path.join(work, f'{mode}_{i}.json'), work, env)
        if i >= 0:
            runs.append(run)
    best = dict(min(runs, key=lambda r: r['import_cpu_s']))
    best['runs'] = [r['import_cpu_s'] for r in runs]
    return best


def run(args):
    """Run the benchmark; print the import and total CPU per command against the baselines."""
    import shutil

    if args.repeat < 1:
        raise ValueError(f'--repeat must be >= 1, got {args.repeat}')
    common.print_header(NAME, DESCRIPTION)
    with tempfile.TemporaryDirectory(prefix='rcm_startup_') as work:
        bag = os.path.join(work, 'bag')
        env = dict(os.environ)
        cached = args.bytecode == 'cached'
        if cached:
            env.pop('PYTHONDONTWRITEBYTECODE', None)
            env['PYTHONPYCACHEPREFIX'] = os.path.join(work, 'pycache')

        def fresh_bag():
            shutil.rmtree(bag, ignore_errors=True)

        def best(mode, command, prepare=None):
            return best_of(args.repeat, mode, command, work, prepare, env, warm_up=cached)

        python = best('import', ['sys'])
        numpy = best('import', ['numpy'])
        commands = {
            'info': best('cli', ['info']),
            'simulate': best('cli', ['simulate', '--duration', '0.2', '--out', bag],
                             fresh_bag),
            'analyze': best('cli', ['analyze', bag, '--json']),
            'calibrate': best('cli', ['calibrate', bag, '--out', os.path.join(work, 'b.json')]),
            'analyze cold': child('cli', ['analyze', bag, '--json'],
                                  os.path.join(work, 'cold.json'), work,
                                  dict(env, **{memo.ENV_DIR: os.path.join(work, 'c')})),
        }
    if cached:
        bytecode = 'cached (private PYTHONPYCACHEPREFIX, warmed by one untimed start)'
    elif os.environ.get('PYTHONDONTWRITEBYTECODE'):
        bytecode = ('none: PYTHONDONTWRITEBYTECODE is set, modules without a .pyc (this '
                    "package's in a source tree) are compiled at every start")
    else:
        bytecode = "the environment's (written beside the sources)"
    print(f'  bytecode: {bytecode}')
    print(f'  baselines: python -c pass {python["total_cpu_s"]:.3f} s CPU in all; '
          f'import numpy {numpy["import_cpu_s"]:.3f} s CPU')
    print(f'  {"command":<12s} {"import CPU":>11s} {"/ numpy":>8s} {"numba 1st":>10s} '
          f'{"total CPU":>10s} {"/ python":>9s}  exit  target {TARGET_S:g} s   '
          'heavy modules loaded')
    for name, r in commands.items():
        verdict = 'meets' if r['import_cpu_s'] <= TARGET_S else 'MISSES'
        print(f'  {name:<12s} {r["import_cpu_s"]:9.3f} s '
              f'{r["import_cpu_s"] / numpy["import_cpu_s"]:7.1f}x '
              f'{r["numba_import_cpu_s"]:8.3f} s '
              f'{r["total_cpu_s"]:8.3f} s {r["total_cpu_s"] / python["total_cpu_s"]:8.1f}x'
              f'  {r["exit"]!s:>4s}  {verdict:<13s} {", ".join(r["heavy"]) or "-"}')
    print('  import CPU: the modules the command imports; numba 1st: the numba modules its '
          'first compiled call loads (cache loading)')
    for name, r in commands.items():
        if 'runs' in r:
            print(f'  {name:<12s} import CPU of the {len(r["runs"])} runs: '
                  + ' '.join(f'{t:.3f}' for t in r['runs'])
                  + f' s (max {max(r["runs"]):.3f} s)')
    return 0
