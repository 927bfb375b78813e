# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""docs/parameters.md is generated from the node declarations and the config fields: no drift."""

import pathlib

from rotor_crack_monitor import cli
from rotor_crack_monitor.commands import params

ROOT = pathlib.Path(__file__).resolve().parent.parent


def test_the_committed_parameter_tables_are_the_generated_ones():
    committed = (ROOT / params.DOC_PATH).read_text()
    assert committed == params.markdown(), (
        'docs/parameters.md is out of date: rotor-crack-monitor params --out docs/parameters.md')


def test_every_node_and_every_parameter_is_in_the_tables():
    import importlib

    text = params.markdown()
    nodes = ROOT / 'rotor_crack_monitor' / 'nodes'
    declaring = {f.stem for f in nodes.glob('*.py') if '\nPARAMS = ' in f.read_text()}
    assert declaring == {module for module, _heading, _note in params.NODES}
    for module, heading, _note in params.NODES:
        assert f'### {heading}\n' in text
        for p in importlib.import_module(f'rotor_crack_monitor.nodes.{module}').PARAMS:
            assert f'| `{p.name}` |' in text
    # a parameter that sets a config key shows the key, and the key's own row is there
    assert '| `crack_depth` | `-1.0` | -1.0 .. 0.5 | `simulation.crack.depth` |' in text
    assert '| `crack.depth` | `0.4` | 0.0 .. 0.5 |' in text
    assert '| `judge.danger_windows` | `5` | 1 .. 1000 |' in text
    assert '| `observer.q_displacement` | `100000000.0` | > 0.0 |' in text


def test_the_command_checks_and_writes(tmp_path, capsys):
    out = tmp_path / 'parameters.md'
    assert cli.main(['params', '--check', str(out)]) == 1
    assert 'out of date' in capsys.readouterr().err
    assert cli.main(['params', '--out', str(out)]) == 0
    assert cli.main(['params', '--check', str(out)]) == 0
    assert out.read_text() == params.markdown()
