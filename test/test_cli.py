# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""The rotor-crack-monitor command: lazy subcommands and error handling."""

import importlib
import re
import subprocess
import sys
import textwrap

import pytest

from rotor_crack_monitor import cli

FAKE = textwrap.dedent("""
    import sys

    def add_arguments(parser):
        parser.add_argument('--fail', choices=['value', 'missing', 'type', 'code'])

    def run(args):
        if args.fail == 'value':
            raise ValueError('bad stiffness_n_per_m: -1')
        if args.fail == 'missing':
            raise FileNotFoundError('no such bag: x')
        if args.fail == 'type':
            raise TypeError('a bug')
        if args.fail == 'code':
            return 3
        print('ran fake')
        return 0
""")


@pytest.fixture
def fake_commands(tmp_path, monkeypatch):
    (tmp_path / 'rcm_fake_cmd.py').write_text(FAKE)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    return {'fake': ('rcm_fake_cmd', 'a fake command')}


def test_every_registered_module_exists_and_has_the_interface():
    assert cli.COMMANDS
    for name, (module_path, help_text) in cli.COMMANDS.items():
        module = cli._load(module_path)
        assert help_text, name
        assert callable(module.add_arguments) and callable(module.run)


def test_subcommand_runs(fake_commands, capsys):
    assert cli.main(['fake'], commands=fake_commands) == 0
    assert 'ran fake' in capsys.readouterr().out


def test_bad_input_is_exit_2_without_traceback(fake_commands, capsys):
    assert cli.main(['fake', '--fail', 'value'], commands=fake_commands) == 2
    err = capsys.readouterr().err
    assert err == 'error: bad stiffness_n_per_m: -1\n'
    assert cli.main(['fake', '--fail', 'missing'], commands=fake_commands) == 2
    assert capsys.readouterr().err == 'error: no such bag: x\n'


def test_bugs_are_not_hidden(fake_commands):
    with pytest.raises(TypeError):
        cli.main(['fake', '--fail', 'type'], commands=fake_commands)


def test_exit_codes(fake_commands, capsys):
    assert cli.main(['fake', '--fail', 'code'], commands=fake_commands) == 3
    assert cli.main([], commands=fake_commands) == 2
    assert cli.main(['nope'], commands=fake_commands) == 2
    assert cli.main(['fake', '--bogus'], commands=fake_commands) == 2
    assert cli.main(['--help'], commands=fake_commands) == 0
    assert 'a fake command' in capsys.readouterr().out


def test_help_is_lazy_and_imports_no_ros():
    code = ('import sys; from rotor_crack_monitor import cli; rc = cli.main(["--help"]); '
            'heavy = [m for m in ("rclpy", "numpy", "rosbags", "scipy") if m in sys.modules]; '
            'print("HEAVY", heavy); sys.exit(rc)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'HEAVY []' in out.stdout
    for name in cli.COMMANDS:
        assert name in out.stdout


def test_info_command(capsys):
    assert cli.main(['info', '--config', 'rig.yaml']) == 0
    out = capsys.readouterr().out
    assert 'rig.yaml:' in out and 'ROS_DOMAIN_ID=' in out
    assert cli.main(['info', '--config', 'nope.yaml']) == 2
    assert capsys.readouterr().err.startswith("error: config file 'nope.yaml' not found")


@pytest.mark.parametrize('kwargs, accepted, refused, message', [
    ({'unit': 's', 'above': 0.0}, ['1e-300', '5', '1e300'], ['0', '-0.0', '-1', 'inf', 'nan', 'x'],
     'must be a number > 0 s'),
    ({'unit': 's', 'minimum': 7.0, 'maximum': 10.0}, ['7', '10'], ['6.999', '10.001', '-inf'],
     'must be a number >= 7 and <= 10 s'),
    ({'unit': 'samples', 'minimum': 1, 'maximum': 100, 'integer': True}, ['1', '100'],
     ['0', '101', '1.0', '1e2', '9' * 5000], 'must be an integer >= 1 and <= 100 samples'),
    ({'unit': 'deg'}, ['-720', '1e308'], ['nan', '-inf'], 'must be a finite number [deg]'),
])
def test_the_number_type_of_the_options(kwargs, accepted, refused, message):
    import argparse

    from rotor_crack_monitor.commands.arguments import number

    parse = number(**kwargs)
    for text in accepted:
        assert parse(text) == (int(text) if kwargs.get('integer') else float(text))
    for text in refused:
        with pytest.raises(argparse.ArgumentTypeError, match=f'^{re.escape(message)}, got '):
            parse(text)


def test_an_argparse_error_is_one_error_line(fake_commands, capsys):
    assert cli.main(['fake', '--fail', 'nope'], commands=fake_commands) == 2
    err = capsys.readouterr().err
    assert err == ("error: argument --fail: invalid choice: 'nope' (choose from 'value', "
                   "'missing', 'type', 'code') (see rotor-crack-monitor fake --help)\n")
