# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The live observer bank and localiser use the known rig's monitor settings (issue 23).

A 5 s compressor bag (`simulate` on config/compressor.yaml with its simulation file: 2.5 kHz)
replayed by the player into an observer bank and a localiser, as processes on a real graph,
each with ``rig_config`` and no ``monitor_config``:

- with config/compressor.yaml, which names compressor_monitor.yaml (2.5 kHz observers), the
  bank accepts the 2.5 kHz blocks and publishes indicator windows, and both nodes say where
  their settings come from; no warning;
- a bag recorded before ``/rig/info`` carried ``monitor_config`` and a compressor rig file
  written before the key (the same rotor): today's behaviour, config/monitor.yaml (1 kHz
  observers: every block rejected, the rate named), and the warning naming
  compressor_monitor.yaml once per process although both the rig file and the bag's
  ``/rig/info`` tell the rig.
"""

from graph_helpers import Listener
from graph_helpers import NodeProcess
import pytest
from std_msgs.msg import Float64MultiArray
import yaml

from rotor_crack_monitor import cli
from rotor_crack_monitor.core.model.config import packaged_config_path
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes.common import status_qos

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CANDIDATE = 28   # between the compressor's bearings (nodes 8, 49); a node of the paper rig too
CHECKED = 'monitor settings checked against the run metadata'
WARNED = 'whose monitor settings are compressor_monitor.yaml'


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    """Return the compressor bag, it without monitor_config, the rig file without it."""
    root = tmp_path_factory.mktemp('live_known_rig')
    new = root / 'compressor'
    assert cli.main(['simulate', '--duration', '5', '--noise-std', '1e-7', '--rig-config',
                     str(packaged_config_path('compressor.yaml')), '--config',
                     str(packaged_config_path('compressor_simulation.yaml')),
                     '--out', str(new)]) == 0
    info = bagio.read_rig_info(new)
    assert info.pop('monitor_config') == 'compressor_monitor.yaml'
    old = root / 'compressor_old'
    bagio.write_rig_record(old, bagio.read_rig_record(new), 125, info)
    data = yaml.safe_load(packaged_config_path('compressor.yaml').read_text())
    assert data.pop('monitor_config') == 'compressor_monitor.yaml'
    old_rig = root / 'compressor_old.yaml'
    old_rig.write_text(yaml.safe_dump(data))
    return {'new': new, 'old': old, 'rig': packaged_config_path('compressor.yaml'),
            'old_rig': old_rig}


def _replay(tmp_path, bag, rig_config, until, tag):
    """Run player -> bank + localiser; spin until `until(listener, bank, localiser)`."""
    listener = Listener(f'listener_{tag}')
    topic = f'{contract.candidate_namespace(CANDIDATE)}/indicators'
    listener.subscribe(Float64MultiArray, topic, status_qos())
    params = {'rig_config': str(rig_config), 'candidates': [CANDIDATE]}
    bank = NodeProcess('observer_bank', params, tmp_path, node_name=f'bank_{tag}')
    localiser = NodeProcess('localiser', params, tmp_path, node_name=f'localiser_{tag}')
    player = NodeProcess('player', {'bag': str(bag), 'publish_clock': False,
                                    'wait_for_subscribers': 1}, tmp_path,
                         node_name=f'player_{tag}')
    try:
        listener.spin_until(lambda: until(listener.messages[topic], bank, localiser), 120.0,
                            f'the replay of {bag.name}', [bank, localiser, player])
    finally:
        for p in (player, bank, localiser):
            assert p.stop() == 0, p.log()
        listener.close()
    return listener.messages[topic], bank.log(), localiser.log()


def test_the_compressor_rig_file_gives_the_compressor_settings(files, tmp_path):
    monitor = packaged_config_path('compressor_monitor.yaml')
    rows, bank, localiser = _replay(
        tmp_path, files['new'], files['rig'],
        lambda rows, b, loc: rows and CHECKED in b.log() and CHECKED in loc.log(), 'new')
    assert rows   # 2.5 kHz blocks accepted: observers designed at 2.5 kHz
    for log in (bank, localiser):
        assert f'monitor settings {monitor} (named by rig_config {files["rig"]})' in log
        assert 'WARN' not in log and 'rig streams at' not in log, log


def test_an_old_rig_file_keeps_monitor_yaml_and_names_the_file(files, tmp_path):
    """Today's behaviour (monitor.yaml cannot observe 4X at 1 kHz: exit 2), warned first."""
    params = {'rig_config': str(files['old_rig']), 'candidates': [CANDIDATE]}
    monitor = packaged_config_path('compressor_monitor.yaml')
    for module in ('observer_bank', 'localiser'):
        node = NodeProcess(module, params, tmp_path, node_name=f'{module}_old_rig')
        assert node.wait(60.0) == 2
        log = node.log()
        node.stop()
        assert 'monitor settings: the packaged monitor.yaml' in log
        warned = [line for line in log.splitlines() if WARNED in line]
        assert len(warned) == 1, log
        assert warned[0].endswith('judging with monitor.yaml; give -p '
                                  f'monitor_config:={monitor}')
        assert log.index(WARNED) < log.index('at or above the Nyquist frequency')


@pytest.mark.parametrize('bag', ['old', 'new'])
def test_rig_info_of_another_rig_is_warned_about_once(files, tmp_path, bag):
    """The default rig_config, a compressor bag: /rig/info tells, once per process."""
    def until(rows, bank, localiser):
        return 'rig streams at 2500 Hz' in bank.log() and CHECKED in bank.log() \
            and CHECKED in localiser.log()
    rows, bank, localiser = _replay(tmp_path, files[bag], '', until, bag)
    assert not rows   # config/monitor.yaml: observers at 1 kHz, every block rejected
    monitor = packaged_config_path('compressor_monitor.yaml')
    text = (f'judging with monitor.yaml; give -p monitor_config:={monitor}' if bag == 'old'
            else f'/rig/info names the monitor settings {monitor}, this process judges with '
                 f'the packaged monitor.yaml: start it with -p monitor_config:={monitor}')
    for log in (bank, localiser):
        assert 'monitor settings: the packaged monitor.yaml' in log
        warned = [line for line in log.splitlines() if 'monitor_config:=' in line]
        assert len(warned) == 1 and text in warned[0], log
