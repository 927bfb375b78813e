# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The layering of the package, read from its import statements (module level and lazy ones).

`core` imports only downward: no import circle among its modules, nothing of `io`, `nodes`,
`commands`, `api`, `reporting` or ROS; `core/model` nothing of `core/rig` or `core/monitor`;
`core/monitor` nothing of `core/rig` (the monitor does not depend on the simulated rig), and
`io` nothing of `core/rig` either (CONTRIBUTING.md). The decisions live once: the ERROR rule
and the speed gate in `core/monitor/judge.py`, gaps and speed steps in
`core/monitor/stream.py`, and the nodes and commands call them.
"""

import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'rotor_crack_monitor'
ROS = ('rclpy', 'std_msgs', 'diagnostic_msgs', 'rcl_interfaces', 'builtin_interfaces',
       'std_srvs')


def _module(path: pathlib.Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path: pathlib.Path) -> set:
    """Every module `path` imports (absolute names), at any depth of the file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f'{node.module}.{a.name}' for a in node.names)
    return out


def _graph() -> dict:
    files = {_module(p): p for p in PACKAGE.rglob('*.py')}
    return {m: {d for d in _imports(p) if d in files and d != m} for m, p in files.items()}


def _within(graph, prefix):
    return {m: {d for d in deps if d.startswith(prefix)}
            for m, deps in graph.items() if m.startswith(prefix)}


def _cycles(graph) -> list:
    state, stack, found = {}, [], []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                found.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2
    for m in sorted(graph):
        if m not in state:
            visit(m)
    return found


def test_core_has_no_import_circle():
    core = _within(_graph(), 'rotor_crack_monitor.core')
    assert len(core) > 30
    assert _cycles(core) == []


def test_the_cycle_check_finds_a_cycle():
    assert _cycles({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == [['a', 'b', 'c', 'a']]


def test_layers_import_downward():
    files = {_module(p): p for p in PACKAGE.rglob('*.py')}
    rules = {
        'rotor_crack_monitor.core.': ('rotor_crack_monitor.io', 'rotor_crack_monitor.nodes',
                                      'rotor_crack_monitor.commands', 'rotor_crack_monitor.api',
                                      'rotor_crack_monitor.reporting', *ROS),
        'rotor_crack_monitor.core.model.': ('rotor_crack_monitor.core.rig',
                                            'rotor_crack_monitor.core.monitor'),
        'rotor_crack_monitor.core.monitor.': ('rotor_crack_monitor.core.rig',),
        'rotor_crack_monitor.io.': ('rotor_crack_monitor.core.rig', 'rotor_crack_monitor.nodes',
                                    'rotor_crack_monitor.commands', 'rclpy'),
    }
    bad = []
    for module, path in files.items():
        for prefix, banned in rules.items():
            if module.startswith(prefix):
                bad += [(module, d) for d in _imports(path)
                        if any(d == b or d.startswith(b + '.') for b in banned)]
    assert bad == []


def test_decisions_live_in_the_core():
    """The nodes and the commands hold no ERROR rule, speed gate or gap handling of their own."""
    judge = (PACKAGE / 'core' / 'monitor' / 'judge.py').read_text()
    assert 'self.streak >= self.danger_windows' in judge
    for path in [*(PACKAGE / 'nodes').glob('*.py'), *(PACKAGE / 'commands').glob('*.py'),
                 *(PACKAGE / 'benchmarks').glob('*.py'), PACKAGE / 'api.py']:
        text = path.read_text()
        for rule in ('>= danger_windows', '>= self.danger_windows', '>= DANGER_WINDOWS',
                     'streak + 1', 'consecutive + 1', 'SPEED_TOLERANCE *',
                     'GAP_FACTOR * self.dt'):
            assert rule not in text, f'{path.name} decides on its own: {rule!r}'
