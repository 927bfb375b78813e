# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`rig`: the simulated rig, publishing the rig's topic contract in real time (or faster).

Publishes stamped blocks of `block_size` samples on `/rig/probes`, `/rig/amb_force` and
`/rig/shaft` (`io.contract`), the run description as JSON on the latched `/rig/info`, and its
health on `/diagnostics`. The samples come from `core.rig.simulator.RigSimulator`, the same
simulator that `rotor-crack-monitor simulate` writes to bags, so a live run and a bag of the same
parameters carry identical samples.

Pacing: blocks are due when the rig time of their last sample, divided by `rate`, has passed on
the wall clock since the start; a late timer publishes the blocks that are due (at most
`MAX_CATCH_UP` per tick), so the average rate holds.
"""

import dataclasses
import math
import time

from rclpy.node import Node
from std_msgs.msg import String

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.core.model import config as config_mod
from rotor_crack_monitor.core.model.config import RigConfig
from rotor_crack_monitor.core.rig import nuisances as nuisance_mod
from rotor_crack_monitor.core.rig import simulator as rig_mod
from rotor_crack_monitor.core.rig.simulator import SimulationConfig
from rotor_crack_monitor.core.rig.speed_profile import MAX_SPEED_HZ
from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes import common

MAX_CATCH_UP = 20  # blocks published per timer tick at most [-]
LAG_WARN_S = 1.0   # rig time behind the wall clock that raises WARN [s]

PARAMS = (
    common.Param('rig_config', '', 'rig YAML (section rig:); empty: the packaged rig.yaml',
                 read_only=True),
    common.Param('simulation_config', '',
                 'simulation YAML (section simulation:); empty: the packaged simulation.yaml',
                 read_only=True),
    # the parameters from_field set a key of the simulation or rig config (apply_parameters)
    # those of a key a config file sets default to the file's (a sentinel, `unset`): a file
    # with a healthy rotor (depth 0) must not run the field default's 0.4 crack, nor a rig
    # file at 50 Hz the field default's 27 Hz
    common.Param.from_field(SimulationConfig, 'crack.element', name='crack_element',
                            note="-1: the simulation config's", default=-1, unset=(-1,),
                            minimum=-1, maximum=10000, read_only=True),
    common.Param.from_field(SimulationConfig, 'crack.depth', name='crack_depth',
                            note="-1: the simulation config's", default=-1.0, unset=(-1.0,),
                            minimum=-1.0, read_only=True),
    common.Param('crack_depth_final', -1.0,
                 'grow the depth linearly from crack_depth at t = 0 to this at duration_s '
                 '(which must be > 0) [-]; -1: constant depth', -1.0, 0.5, read_only=True),
    common.Param.from_field(SimulationConfig, 'crack.phase_rad', name='crack_phase_rad',
                            note="-99: the simulation config's", default=-99.0,
                            unset=(-99.0,), minimum=-99.0, maximum=10.0, read_only=True),
    common.Param.from_field(RigConfig, 'speed_hz', note="0: the rig config's", default=0.0,
                            unset=(0.0,), minimum=0.0, maximum=MAX_SPEED_HZ, read_only=True),
    common.Param('speed_profile', '',
                 "speed over time, replacing speed_hz: a constant in Hz ('27'), a linear ramp "
                 "'ramp:F0_HZ:F1_HZ:SECONDS' (then F1) or a CSV file of rows t_s,speed_hz "
                 '(docs/speed_profile.md); empty: constant speed_hz; a bad spec is refused '
                 'with the reason', read_only=True),
    common.Param.from_field(SimulationConfig, 'settings.noise_std_m',
                            note="-1: the simulation config's", default=-1.0, unset=(-1.0,),
                            minimum=-1.0, read_only=True),
    common.Param.from_field(SimulationConfig, 'settings.seed',
                            note="-1: the simulation config's", default=-1, unset=(-1,),
                            minimum=-1, read_only=True),
    common.Param('nuisances', '',
                 "real-machine nuisances preset: 'none', 'typical', 'severe' or 'plant' "
                 "(docs/nuisances.md); empty: the simulation config's nuisances section",
                 read_only=True),
    common.Param.from_field(SimulationConfig, 'nuisances.seed', name='nuisance_seed',
                            note="-1: the simulation config's", default=-1, unset=(-1,),
                            minimum=-1, maximum=2**31 - 1, read_only=True),
    common.Param('block_size', 50, 'samples per published block [-]', 1,
                 contract.MAX_BLOCK_SAMPLES, read_only=True),
    common.Param('rate', 1.0, 'rig time per wall time [-] (1 = real time)', 0.01, 100.0),
    common.Param('duration_s', 0.0, 'rig time to simulate [s]; 0 runs until stopped',
                 0.0, 1e7, read_only=True),
    common.Param('start_delay_s', 1.0,
                 'wait this long after the subscribers matched before publishing [s]: a '
                 'publisher sees a match before the subscriber is ready to receive', 0.0, 60.0,
                 read_only=True),
    common.Param('wait_for_subscribers', 0,
                 'start only when this many subscribers are matched on every rig stream [-]',
                 0, 10000, read_only=True),
)


def speed_profile_from_parameters(p: dict) -> SpeedProfile | None:
    """Return the parsed `speed_profile` parameter, None when empty (ConfigError if bad)."""
    spec = (p.get('speed_profile') or '').strip()
    if not spec:
        return None
    try:
        return SpeedProfile.parse(spec)
    except config_mod.ConfigError as exc:
        raise config_mod.ConfigError(f'speed_profile: {exc}') from None


def validate_parameters(p: dict) -> str | None:
    """Return why the parameters `p` are unusable (a bad speed_profile), or None."""
    try:
        speed_profile_from_parameters(p)
    except config_mod.ConfigError as exc:
        return str(exc)
    return None


def configs_from_parameters(p: dict, labels: dict = None) -> tuple[RigConfig, SimulationConfig]:
    """
    Return the rig and simulation configurations of the node parameters `p`.

    The files (`rig_config`, `simulation_config`) with the parameters that set their keys
    applied (`common.apply_parameters`, the one override path of `core.model.config.override`:
    checked as the keys in the files are; `speed_hz` not with a `speed_profile`). `nuisances`
    replaces the section by the preset, keeping the file's seed. `demo` checks its options
    with this before it starts the graph (`labels`: {parameter name: its option}).
    """
    rig_cfg = config_mod.load_rig(p['rig_config'] or None)
    sim_cfg = rig_mod.load_simulation(p['simulation_config'] or None)
    if p.get('nuisances'):
        preset = nuisance_mod.preset(p['nuisances'], 'nuisances')
        sim_cfg = config_mod.override(sim_cfg, {'nuisances': dataclasses.replace(
            preset, seed=sim_cfg.nuisances.seed)})
    skip = ('speed_hz',) if speed_profile_from_parameters(p) is not None else ()
    return (common.apply_parameters(rig_cfg, PARAMS, p, skip, labels),
            common.apply_parameters(sim_cfg, PARAMS, p, labels=labels))


def simulator_from_parameters(p: dict) -> rig_mod.RigSimulator:
    """Build the RigSimulator of the node parameters `p` (config files plus overrides)."""
    rig_cfg, sim_cfg = configs_from_parameters(p)
    growth = None
    final = p.get('crack_depth_final', -1.0)
    if final is not None and final >= 0.0:
        if not p['duration_s'] > 0.0:
            raise config_mod.ConfigError(
                f'crack_depth_final: {final!r} grows the crack over duration_s, which must '
                f'then be > 0 s (got {p["duration_s"]!r})')
        growth = rig_mod.CrackGrowth(final_depth=float(final), duration_s=p['duration_s'])
    profile = speed_profile_from_parameters(p)
    return rig_mod.RigSimulator(rig_cfg, sim_cfg.crack, sim_cfg.waveforms(rig_cfg),
                                sim_cfg.settings, None, sim_cfg.nuisances, growth,
                                speed_profile=profile)


class Rig(Node):
    """Publish the simulated rig's blocks at `rate` times real time."""

    def __init__(self, **kwargs):
        """Declare parameters, build the simulator, create publishers and the pacing timer."""
        super().__init__('rig', **kwargs)
        p = common.declare_parameters(self, PARAMS, validate=validate_parameters)
        self._params = p
        try:
            self.sim = simulator_from_parameters(p)
        except (ValueError, OSError) as exc:
            raise ValueError(f'rig: {exc}') from exc
        self.sim.warm_up()  # compile before the first block is due
        self._block = p['block_size']
        self._block_s = self._block * self.sim.sample_period_s
        n_total = int(round(p['duration_s'] * self.sim.settings.sample_rate_hz))
        self._n_blocks = -(-n_total // self._block) if n_total else None  # None: forever
        self._streams = contract.rig_streams(self.sim.rig)   # a force pair per exciter
        self._pubs = {spec.topic: self.create_publisher(
            common.Float64MultiArray, spec.name, common.stream_qos())
            for spec in self._streams.values()}
        self._info_pub = self.create_publisher(String, contract.RIG_INFO_NAME,
                                               common.latched_qos())
        info = rig_mod.run_info(self.sim, config_mod.rig_monitor_config(p['rig_config'] or None))
        self._info_pub.publish(String(data=jsonsafe.dumps(info, sort_keys=True)))
        self._diagnostics = common.DiagnosticsPublisher(self)
        self.blocks_published = 0
        self._gate = common.StartGate(self._pubs.values(), p['wait_for_subscribers'],
                                      p['start_delay_s'], node=self)
        self.create_timer(min(0.01, self._block_s / p['rate'] / 2.0), self._tick)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f'crack element {self.sim.crack.element} depth {self.sim.crack.depth}, '
            f'{self.sim.rig.speed_hz} Hz'
            + (f' (speed profile {self.sim.profile.spec})' if p['speed_profile'] else '')
            + f', {self.sim.settings.sample_rate_hz} Hz sampling, '
            f'blocks of {self._block}, rate {p["rate"]}')

    @property
    def finished(self) -> bool:
        """Return True when `duration_s` is published and delivered (the process may exit)."""
        return self._gate.finished

    def _tick(self):
        if self._gate.is_done or not self._gate.ready():
            return
        rate = self.get_parameter('rate').value
        due = int((time.monotonic() - self._gate.started_at) * rate / self._block_s)
        if self._n_blocks is not None:
            due = min(due, self._n_blocks)
        for _ in range(min(due - self.blocks_published, MAX_CATCH_UP)):
            self._publish_block()
        if self._n_blocks is not None and self.blocks_published >= self._n_blocks:
            self.get_logger().info(f'done: {self.blocks_published} blocks, '
                                   f'{self.sim.time_s:.3f} s of rig time')
            self._gate.done()

    def _publish_block(self):
        n = self._block
        if self._n_blocks is not None and self.blocks_published == self._n_blocks - 1:
            total = int(round(self._params['duration_s'] * self.sim.settings.sample_rate_hz))
            n = total - self.blocks_published * self._block
        record = self.sim.advance(n)
        for spec, block in contract.rig_record_blocks(record).items():
            self._pubs[spec].publish(common.block_message(block, self._streams[spec].channels))
        self.blocks_published += 1

    def _publish_diagnostics(self):
        if self._gate.started_at is None:
            level, message = common.OK, 'waiting for subscribers'
            lag = 0.0
        else:
            rate = self.get_parameter('rate').value
            lag = (time.monotonic() - self._gate.started_at) * rate - self.sim.time_s
            level, message = common.OK, 'running'
            if self._gate.is_done:
                message, lag = 'finished', 0.0
            elif lag > LAG_WARN_S * rate:
                level, message = common.WARN, f'falling behind real time by {lag:.2f} s'
        self._diagnostics.publish([common.diagnostic_status(self, level, message, {
            'rig time (s)': f'{self.sim.time_s:.3f}',
            'blocks published': self.blocks_published,
            'lag behind schedule (s)': f'{max(lag, 0.0):.3f}',
            'crack element': self.sim.crack.element,
            'crack depth (-)': self.sim.crack.depth,
            'set speed (Hz)': float(self.sim.profile.speed(self.sim.time_s)) / math.tau,
            'speed profile': self.sim.profile.spec,
        })])


def main(args=None):
    """Run the simulated rig until `duration_s` is published or SIGINT/SIGTERM."""
    return common.run(lambda: [Rig()], args)


if __name__ == '__main__':
    raise SystemExit(main())
