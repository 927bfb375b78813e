# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
One configuration model (issue 21, item 5; item 6 for the rig form).

Ranges are checked wherever a parameter set is built (`dataclasses.replace` included); the CLI,
`demo` and the rig node change loaded sets by one path (`config.override`); node parameters
that set a key take their default, range and description from it; variant files state only
what differs (`extends:`) and load exactly as their full versions did; the first rig form is
upgraded with a warning naming the form and the file.
"""

import dataclasses
import pathlib
import typing

import pytest
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.config import ConfigError
from rotor_crack_monitor.core.model.config import FormatUpgradeWarning
from rotor_crack_monitor.core.model.config import load_rig
from rotor_crack_monitor.core.model.config import RigConfig
from rotor_crack_monitor.core.monitor import baseline as baselines
from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
from rotor_crack_monitor.core.monitor.probe_baseline import BaselineSettings
from rotor_crack_monitor.core.monitor.settings import load_monitor
from rotor_crack_monitor.core.monitor.settings import MonitorConfig
from rotor_crack_monitor.core.rig import loads
from rotor_crack_monitor.core.rig import simulator as sim_mod
from rotor_crack_monitor.core.rig.simulator import load_simulation
from rotor_crack_monitor.core.rig.simulator import SimulationConfig

ROOT = pathlib.Path(__file__).resolve().parent.parent


# -- ranges wherever a set is built ---------------------------------------------------------

def test_replace_cannot_skip_the_ranges():
    with pytest.raises(ConfigError, match=r'^false_alarm_rate: 2\.0 is out of range'):
        dataclasses.replace(MonitorConfig().detector, false_alarm_rate=2.0)
    with pytest.raises(ConfigError, match=r'^speed_hz: -1\.0 is out of range'):
        dataclasses.replace(load_rig(), speed_hz=-1.0)
    with pytest.raises(ConfigError, match=r'^stiffness_n_per_m: -1\.0 is out of range'):
        dataclasses.replace(load_rig().bearings[0], stiffness_n_per_m=-1.0)
    with pytest.raises(ConfigError, match=r'^noise_std_m: -1e-06 is out of range'):
        dataclasses.replace(load_simulation().settings, noise_std_m=-1e-6)
    with pytest.raises(ConfigError, match=r'^depth: 0\.7 is out of range'):
        dataclasses.replace(load_simulation().crack, depth=0.7)
    with pytest.raises(ConfigError, match='judge|danger_windows'):
        dataclasses.replace(MonitorConfig().judge, danger_windows=0)
    with pytest.raises(ConfigError, match='expected a finite number'):
        dataclasses.replace(MonitorConfig().indicators, window_s=float('nan'))


def _examples():
    """One valid instance of every parameter set with fields, reached from the three roots."""
    rig, sim = load_rig(), load_simulation()
    known = {RigConfig: rig, config_mod.Material: rig.materials['steel'],
             config_mod.Shaft: rig.shaft, config_mod.ShaftSegment: rig.shaft.sections[0],
             config_mod.Sleeve: config_mod.Sleeve(element=1, outer_diameter_m=0.03,
                                                  material='steel'),
             config_mod.Disk: rig.disks[0], config_mod.Bearing: rig.bearings[0],
             config_mod.ProbePair: rig.probes[0], loads.AmbTone: loads.AmbTone(1.0, 10.0),
             SimulationConfig: sim, sim_mod.CrackGrowth: sim_mod.CrackGrowth(0.3, 1.0)}
    out, todo = {}, [RigConfig, SimulationConfig, MonitorConfig, sim_mod.CrackGrowth,
                     BaselineSettings, MatchedLocaliserSettings]
    while todo:
        cls = todo.pop()
        if cls in out:
            continue
        out[cls] = known[cls] if cls in known else cls()
        for hint in typing.get_type_hints(cls).values():
            for typ in (hint, *typing.get_args(hint)):
                if dataclasses.is_dataclass(typ):
                    todo.append(typ)
    return out


def _bad_value(meta, typ):
    lo, hi = meta.get('min'), meta.get('max')
    bad = (lo if meta.get('excl_min') else lo - 1) if lo is not None else hi + 1
    return int(bad) if typ is int else float(bad)


def test_every_ranged_field_is_checked_when_the_set_is_built():
    """A generic guard: a new parameter set with ranges must call check_fields."""
    checked = 0
    for cls, example in _examples().items():
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if f.metadata.get('min') is None and f.metadata.get('max') is None:
                continue
            bad = _bad_value(f.metadata, config_mod._strip_optional(hints[f.name]))
            with pytest.raises(ConfigError) as info:
                dataclasses.replace(example, **{f.name: bad})
            # CrackGrowth's own checks name the rig parameter (crack_depth_final)
            assert f.name in str(info.value) or 'crack_depth_final' in str(info.value), \
                (cls.__name__, f.name, str(info.value))
            checked += 1
    assert checked > 60


def test_a_bad_value_in_a_file_names_the_whole_dotted_key(tmp_path):
    path = tmp_path / 'monitor.yaml'
    path.write_text('extends: monitor.yaml\nmonitor:\n  detector:\n    false_alarm_rate: 2.0\n')
    with pytest.raises(ConfigError, match=r'monitor\.yaml: monitor\.detector\.false_alarm_rate: '
                                          r'2\.0 is out of range \(must be <= 0\.5\)'):
        load_monitor(path)
    path.write_text('simulation:\n  settings:\n    noise_std_m: -1.0\n')
    with pytest.raises(ConfigError, match=r'simulation\.settings\.noise_std_m: -1\.0'):
        load_simulation(path)
    data = yaml.safe_load(config_mod.default_rig_path().read_text())
    data['rig']['disks'][0]['node'] = 40
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r'rig\.disks\[0\]\.node: node 40 is not on the shaft'):
        load_rig(path)


# -- one override path ----------------------------------------------------------------------

def test_override_applies_dotted_keys_through_from_dict():
    sim, rig = load_simulation(), load_rig()
    out = config_mod.override(sim, {'crack.depth': 0.2, 'settings.seed': 4})
    assert out == dataclasses.replace(sim, crack=dataclasses.replace(sim.crack, depth=0.2),
                                      settings=dataclasses.replace(sim.settings, seed=4))
    assert sim.crack.depth == 0.4                                    # the original is kept
    assert config_mod.override(rig, {'speed_hz': 30}) == rig.with_speed(30.0)   # int -> float
    assert config_mod.override(rig, {'bearings[1].stiffness_n_per_m': 1e6}).bearings[1] \
        .stiffness_n_per_m == 1e6
    assert config_mod.override(sim, {}) is sim
    labels = {'crack.depth': '--crack-depth'}
    with pytest.raises(ConfigError, match=r'^--crack-depth: crack\.depth: 0\.7 is out of range'):
        config_mod.override(sim, {'crack.depth': 0.7}, labels)
    with pytest.raises(ConfigError, match=r'^crack\.element: expected an integer'):
        config_mod.override(sim, {'crack.element': 2.5})
    with pytest.raises(ConfigError, match=r'unknown key crack\.dpth'):
        config_mod.override(sim, {'crack.dpth': 0.2})
    with pytest.raises(ConfigError, match=r'bearings has 2 items'):
        config_mod.override(rig, {'bearings[2].node': 3})
    with pytest.raises(ConfigError, match=r'^speed_hz: -1\.0 is out of range'):
        config_mod.override(rig, {'speed_hz': -1.0})
    with pytest.raises(ConfigError, match='not a dotted key'):
        config_mod.override(sim, {'crack..depth': 0.2})


def test_the_simulate_options_go_through_override(tmp_path, capsys):
    out = tmp_path / 'bag'
    for argv, message in ((['--crack-depth', '0.7'], '--crack-depth: crack.depth: 0.7 is out '
                                                     'of range (must be <= 0.5)'),
                          (['--noise-std', '-1'], '--noise-std: settings.noise_std_m: -1.0'),
                          (['--seed', '-3'], '--seed: settings.seed: -3 is out of range'),
                          (['--speed', '-2'], '--speed: speed_hz: -2.0 is out of range')):
        assert cli.main(['simulate', '--duration', '0.1', '--out', str(out)] + argv) == 2
        assert message in capsys.readouterr().err
    assert not out.exists()


def test_the_rig_node_parameters_come_from_the_config_fields_and_go_through_override(tmp_path):
    from rotor_crack_monitor.nodes import common
    from rotor_crack_monitor.nodes import rig as rig_node

    params = {p.name: p for p in rig_node.PARAMS}
    depth = config_mod.field_at(SimulationConfig, 'crack.depth')
    # the crack's parameters default to the simulation config's (a sentinel, as nuisance_seed)
    assert params['crack_depth'].default == -1.0 and params['crack_depth'].unset == (-1.0,)
    assert (params['crack_depth'].minimum, params['crack_depth'].maximum) == \
        (-1.0, depth.metadata['max'])
    assert params['crack_depth'].description.startswith(depth.metadata['doc'])
    assert params['speed_hz'].key == 'speed_hz' and params['speed_hz'].config is RigConfig
    assert params['nuisance_seed'].unset == (-1,)
    p = {q.name: q.default for q in rig_node.PARAMS}
    rig_cfg, sim_cfg = rig_node.configs_from_parameters(p)
    assert rig_cfg == load_rig() and sim_cfg == load_simulation()   # defaults change nothing
    rig_cfg, sim_cfg = rig_node.configs_from_parameters(
        {**p, 'crack_element': 12, 'noise_std_m': 1e-7, 'nuisance_seed': 5, 'speed_hz': 25.0})
    assert (sim_cfg.crack.element, sim_cfg.settings.noise_std_m, sim_cfg.nuisances.seed,
            rig_cfg.speed_hz) == (12, 1e-7, 5, 25.0)
    # a simulation file's crack is the rig's unless a parameter is given (was: always 16, 0.4)
    healthy = tmp_path / 'healthy.yaml'
    healthy.write_text('extends: simulation.yaml\n'
                       'simulation:\n  crack: {element: 9, depth: 0.0}\n')
    _rig, sim_cfg = rig_node.configs_from_parameters({**p, 'simulation_config': str(healthy)})
    assert (sim_cfg.crack.element, sim_cfg.crack.depth) == (9, 0.0)
    _rig, sim_cfg = rig_node.configs_from_parameters(
        {**p, 'simulation_config': str(healthy), 'crack_depth': 0.3})
    assert (sim_cfg.crack.element, sim_cfg.crack.depth) == (9, 0.3)
    # so are its speed, noise, seed and crack phase (were: the field defaults, always)
    quiet = tmp_path / 'quiet.yaml'
    quiet.write_text('extends: simulation.yaml\nsimulation:\n  crack: {phase_rad: 1.5}\n'
                     '  settings: {noise_std_m: 2.0e-8, seed: 77}\n')
    fast = tmp_path / 'fast_rig.yaml'
    fast.write_text('extends: rig.yaml\nrig:\n  speed_hz: 31.0\n')
    rig_cfg, sim_cfg = rig_node.configs_from_parameters(
        {**p, 'simulation_config': str(quiet), 'rig_config': str(fast)})
    assert (rig_cfg.speed_hz, sim_cfg.settings.noise_std_m, sim_cfg.settings.seed,
            sim_cfg.crack.phase_rad) == (31.0, 2e-8, 77, 1.5)
    rig_cfg, sim_cfg = rig_node.configs_from_parameters(
        {**p, 'simulation_config': str(quiet), 'rig_config': str(fast), 'speed_hz': 25.0,
         'noise_std_m': 0.0, 'seed': 3, 'crack_phase_rad': 0.0})
    assert (rig_cfg.speed_hz, sim_cfg.settings.noise_std_m, sim_cfg.settings.seed,
            sim_cfg.crack.phase_rad) == (25.0, 0.0, 3, 0.0)
    with pytest.raises(ConfigError, match=r'parameter crack_depth: crack\.depth: 0\.7'):
        rig_node.simulator_from_parameters({**p, 'crack_depth': 0.7})
    with pytest.raises(ConfigError, match=r'^--crack-depth: crack\.depth: 0\.7'):
        rig_node.configs_from_parameters({**p, 'crack_depth': 0.7},
                                         labels={'crack_depth': '--crack-depth'})
    # the mechanism the localiser and the observers use for their monitor keys
    danger = common.Param.from_field(MonitorConfig, 'judge.danger_windows',
                                     name='danger_windows')
    assert (danger.default, danger.minimum, danger.maximum) == (5, 1, 1000)
    monitor = common.apply_parameters(MonitorConfig(), [danger], {'danger_windows': 3})
    assert monitor.judge.danger_windows == 3
    with pytest.raises(ConfigError, match=r'^parameter danger_windows: judge\.danger_windows'):
        common.apply_parameters(MonitorConfig(), [danger], {'danger_windows': 0})


# -- variant files: extends -----------------------------------------------------------------

VARIANTS = {
    # variant: (loader, base, {key: value} the variant changes)
    'config/compressor_monitor.yaml': (load_monitor, 'config/monitor.yaml', {
        'observer.sample_rate_hz': 2500.0, 'candidate_span': 'between_bearings'}),
    'config/compressor_simulation.yaml': (load_simulation, 'config/simulation.yaml', {
        'crack.element': 28, 'amb.frequency_hz': 215.0, 'settings.integration_step_s': 5e-5,
        'settings.sample_rate_hz': 2500.0}),
    'docs/transients/monitor_coastdown.yaml': (load_monitor, 'config/monitor.yaml', {
        'indicators.window_revolutions': 32.0, 'indicators.hop_revolutions': 16.0,
        'schedule.speed_range_hz': [11.0, 36.0]}),
    'docs/transients/simulation_coastdown.yaml': (load_simulation, 'config/simulation.yaml', {
        'nuisances': {'preset': 'typical', 'seed': 500, 'machine_seed': 11}}),
}


@pytest.mark.parametrize('variant', sorted(VARIANTS))
def test_a_variant_loads_as_its_full_version_did(variant):
    """The rewritten files state only what differs; what loads is the same set as before."""
    load, base, changes = VARIANTS[variant]
    text = (ROOT / variant).read_text()
    assert text.count('extends:') == 1 and len(text.splitlines()) < 40
    full = config_mod.override(load(ROOT / base), changes)
    assert config_mod.to_dict(load(ROOT / variant)) == config_mod.to_dict(full)


def test_the_coastdown_monitor_is_the_benchmarks_and_its_baseline_still_loads():
    from rotor_crack_monitor.benchmarks import coastdown

    monitor = load_monitor(ROOT / 'docs/transients/monitor_coastdown.yaml')
    assert monitor == coastdown.monitor_config(load_monitor())
    rig, mon = baselines.fingerprint(load_rig(), monitor)
    # written before content digests existed: said, not refused
    with pytest.warns(FormatUpgradeWarning, match=r'baseline\.json: no content digest'), \
            pytest.warns(FormatUpgradeWarning, match=r'baseline\.json \(rig\): first rig form'):
        out = baselines.load_baseline(ROOT / 'docs/transients/baseline.json', rig, mon)
    assert isinstance(out, baselines.TransientBaseline)


def test_extends_merges_key_by_key_and_lists_replace(tmp_path):
    (tmp_path / 'base.yaml').write_text(
        'monitor:\n  detector: {harmonics: [2, 3, 4], false_alarm_rate: 0.01}\n'
        '  schedule: {speed_range_hz: [10.0, 30.0]}\n')
    (tmp_path / 'sub').mkdir()
    (tmp_path / 'sub' / 'v.yaml').write_text(
        'extends: ../base.yaml\nmonitor:\n  detector: {harmonics: [2]}\n')
    (tmp_path / 'sub' / 'w.yaml').write_text('extends: v.yaml\nmonitor:\n  candidates: [3]\n')
    m = load_monitor(tmp_path / 'sub' / 'w.yaml')   # a chain of two
    assert m.detector.harmonics == (2,) and m.detector.false_alarm_rate == 0.01
    assert m.schedule.speed_range_hz == (10.0, 30.0) and m.candidates == (3,)
    assert 'extends' not in config_mod.read_config(tmp_path / 'sub' / 'w.yaml')


def test_extends_cycles_and_missing_bases_name_the_file(tmp_path):
    (tmp_path / 'a.yaml').write_text('extends: b.yaml\nmonitor: {}\n')
    (tmp_path / 'b.yaml').write_text('extends: a.yaml\nmonitor: {}\n')
    with pytest.raises(ConfigError, match=r'b\.yaml: extends: .*cycle .*a\.yaml -> .*b\.yaml'):
        load_monitor(tmp_path / 'a.yaml')
    (tmp_path / 'self.yaml').write_text('extends: ./self.yaml\n')
    with pytest.raises(ConfigError, match=r"self\.yaml: extends: './self\.yaml' is the file "):
        load_monitor(tmp_path / 'self.yaml')   # not itself, and not a packaged name
    (tmp_path / 'c.yaml').write_text('extends: nowhere.yaml\nmonitor: {}\n')
    with pytest.raises(ConfigError, match=r"c\.yaml: extends: 'nowhere\.yaml' not found"):
        load_monitor(tmp_path / 'c.yaml')
    (tmp_path / 'd.yaml').write_text('extends: [monitor.yaml]\n')
    with pytest.raises(ConfigError, match=r'd\.yaml: extends: expected a file name'):
        load_monitor(tmp_path / 'd.yaml')
    (tmp_path / 'e.yaml').write_text('extends: bad.yaml\n')
    (tmp_path / 'bad.yaml').write_text('monitor: [unclosed\n')
    with pytest.raises(ConfigError, match=r'bad\.yaml: not valid YAML'):
        load_monitor(tmp_path / 'e.yaml')


def test_simulate_finds_the_rig_section_of_a_base(tmp_path, capsys):
    """`simulate --config` looks for a rig section in the merged file (its base's too)."""
    data = yaml.safe_load(config_mod.default_rig_path().read_text())
    data['rig']['speed_hz'] = 20.0
    data['simulation'] = {'settings': {'noise_std_m': 0.0}}
    (tmp_path / 'both.yaml').write_text(yaml.safe_dump(data))
    (tmp_path / 'v.yaml').write_text('extends: both.yaml\nsimulation:\n  crack: {depth: 0.0}\n')
    from rotor_crack_monitor.commands import simulate

    rig, sim = simulate._load_configs(tmp_path / 'v.yaml')
    assert rig.speed_hz == 20.0 and sim.crack.depth == 0.0


# -- the first rig form: upgraded with a warning --------------------------------------------

FIRST_FORM = {
    'material': {'youngs_modulus_pa': 201.1e9, 'poisson_ratio': 0.3, 'density_kg_per_m3': 7850.0},
    'shaft': {'length_m': 0.6914, 'diameter_m': 0.015875, 'n_elements': 31},
    'disk': {'node': 20, 'outer_diameter_m': 0.127, 'thickness_m': 0.031,
             'unbalance_eccentricity_m': 1e-3},
    'bearings': [{'node': 8, 'stiffness_n_per_m': 3.4e6, 'damping_n_s_per_m': 10.0},
                 {'node': 32, 'stiffness_n_per_m': 3.4e6, 'damping_n_s_per_m': 10.0}],
    'amb': {'node': 12},
    'probes': [{'name': 'bearing_1', 'node': 9}, {'name': 'amb', 'node': 12},
               {'name': 'bearing_2', 'node': 31}]}


def test_the_first_rig_form_is_upgraded_with_a_warning_naming_form_and_file(tmp_path):
    path = tmp_path / 'old_rig.yaml'
    path.write_text(yaml.safe_dump({'rig': FIRST_FORM}))
    with pytest.warns(FormatUpgradeWarning, match=r'old_rig\.yaml: first rig form \(uniform '
                                                  r'shaft, one disk, one AMB; keys material, '
                                                  r'disk, amb\) upgraded'):
        assert load_rig(path) == load_rig()
    with pytest.warns(FormatUpgradeWarning, match=r'^bag x /rig/info: first rig form'):
        config_mod.rig_from_dict(FIRST_FORM, 'bag x /rig/info')
    with pytest.warns(FormatUpgradeWarning, match=r'^first rig form'):
        config_mod.from_dict(RigConfig, FIRST_FORM)


def test_the_current_rig_form_loads_without_a_warning(recwarn):
    load_rig()
    config_mod.rig_from_dict(config_mod.to_dict(load_rig()), 'x')
    assert not [w for w in recwarn if issubclass(w.category, FormatUpgradeWarning)]


def test_the_cli_prints_the_upgrade_as_a_warning_line(tmp_path, capsys):
    path = tmp_path / 'old_rig.yaml'
    path.write_text(yaml.safe_dump({'rig': FIRST_FORM}))
    assert cli.main(['simulate', '--duration', '0.01', '--rig-config', str(path),
                     '--out', str(tmp_path / 'bag')]) == 0
    err = capsys.readouterr().err
    assert f'warning: {path}: first rig form' in err
