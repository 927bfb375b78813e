# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor demo``: the whole monitoring graph on the simulated rig.

Starts, as separate processes with `config/graph.yaml` (as `launch/monitor.launch.py` does on
a ROS install): the recorder (bag under ``--out``), the localiser, the observer bank (every
candidate in one process) and the rig with a crack. It prints every location update and ends
with the located crack and the bag's path. ``--rig`` picks a packaged rotor with its own
simulation and monitor settings (`paths.PACKAGED_RIGS`): the paper's rig (default) or ROSS's
compressor; the nodes get those files and the rotor's speed, sample rate and crack.

Security defaults: a DDS domain of its own (a free-looking ID from the PID unless
ROS_DOMAIN_ID is set) and localhost-only discovery (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST),
so nothing leaves the machine.
"""

import os
import sys
import time

from rotor_crack_monitor.commands.arguments import number

MIN_DURATION_S = 7.0   # settle 1 s + window 2 s + (danger_windows 5 - 1) hops of 1 s [s]


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('--rig', default='paper', metavar='NAME',
                        help='packaged rotor: paper (default) or compressor')
    parser.add_argument('--crack-element', type=int, default=None, metavar='E',
                        help="cracked element of the simulated rig (default: the rotor's "
                             'simulation file: 16 on the paper rig)')
    parser.add_argument('--crack-depth', type=float, default=0.4, metavar='MU',
                        help="crack depth a/D (default 0.4, the paper's 40 %% crack)")
    parser.add_argument('--duration', type=number('s', MIN_DURATION_S), default=8.0,
                        metavar='S', help=f'rig time to simulate [s] (default 8; at least '
                                          f'{MIN_DURATION_S:g}: settling, a window and 4 '
                                          'more, after which the location is published)')
    parser.add_argument('--rate', type=number(above=0.0), default=1.0, metavar='X',
                        help='rig time per wall time (default 1: real time, what the monitor '
                             'must keep up with on a machine like this one)')
    parser.add_argument('--out', default='bags', metavar='DIR',
                        help='directory for the recorded bag (default bags/)')
    parser.add_argument('--namespace', default='/', metavar='NS',
                        help='ROS namespace of every node (default /): one per machine, so '
                             'several monitors share a domain (topics NS/rig/probes, ...)')
    parser.add_argument('--timeout', type=number('s', above=0.0), default=300.0, metavar='S',
                        help='give up after this many wall seconds (default 300)')


def run(args):
    """Run the graph until the rig has published --duration seconds; print the location."""
    from rotor_crack_monitor import launcher
    launcher.ros_environment()  # before rclpy is imported
    import pathlib

    import rclpy
    from std_msgs.msg import Float64MultiArray

    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.rig.simulator import load_simulation
    from rotor_crack_monitor.io import contract
    from rotor_crack_monitor.nodes import rig as rig_node
    from rotor_crack_monitor.nodes.common import status_qos
    from rotor_crack_monitor.paths import config_path
    from rotor_crack_monitor.paths import packaged_rig_files

    declared = {p.name: p for p in rig_node.PARAMS}
    declared['rate'].check(args.rate, '--rate')   # the rig node's ranges, before it starts
    declared['duration_s'].check(args.duration, '--duration')
    rig_file, sim_file, monitor_file = packaged_rig_files(args.rig)
    rig, sim = load_rig(rig_file), load_simulation(sim_file)
    if args.crack_element is None:
        args.crack_element = sim.crack.element
    n_elements = rig.shaft.n_elements
    if not 1 <= args.crack_element <= n_elements:
        raise ValueError(f'--crack-element {args.crack_element}: not in 1..{n_elements}')
    # the packaged files for every node; blocks of 50 ms (20 messages/s per topic, as at 1 kHz)
    files = {'rig_config': str(rig_file), 'monitor_config': str(monitor_file)}
    rig_params = {'rig_config': str(rig_file), 'simulation_config': str(sim_file),
                  'speed_hz': rig.speed_hz, 'crack_element': args.crack_element,
                  'crack_depth': args.crack_depth, 'duration_s': args.duration,
                  'block_size': max(1, int(round(sim.settings.sample_rate_hz / 20.0)))}
    # what the rig node will make of them, checked before any process starts (its override
    # path: `nodes.rig.configs_from_parameters`)
    rig_node.configs_from_parameters({**{p.name: p.default for p in rig_node.PARAMS},
                                      **rig_params},
                                     labels={'crack_element': '--crack-element',
                                             'crack_depth': '--crack-depth'})
    namespace = launcher.check_namespace(args.namespace)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = time.strftime('demo_%Y%m%d_%H%M%S', time.gmtime())
    params = config_path('graph.yaml')
    logs = out / f'{name}_logs'
    logs.mkdir()
    print(f'demo: ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}, localhost-only discovery; '
          f'logs in {logs}')
    if namespace != '/':
        print(f'demo: namespace {namespace}: topics {namespace}/rig/probes, ...')
    print(f'demo: {args.rig} rig ({rig_file.name}), crack {args.crack_depth:g} a/D in element '
          f'{args.crack_element}, '
          f'{args.duration:g} s of rig time at {args.rate:g}x real time')

    procs = {}

    def start(module, **overrides):
        procs[module] = launcher.start_node(module, overrides, logs, params_file=params,
                                            namespace=namespace)

    rclpy.init()
    node = rclpy.create_node('demo_listener', namespace=namespace)
    locations = []
    node.create_subscription(Float64MultiArray, contract.LOCATION_NAME,
                             lambda m: locations.append(contract.decode_multiarray(m)),
                             status_qos())
    try:
        start('recorder', output_dir=str(out), bag_name=name)
        start('localiser', **files)
        start('observer_bank', **files)
        # the bank (one subscription per stream, made once every observer is built) and the
        # recorder must see the first block (volatile QoS)
        start('rig', rate=args.rate, wait_for_subscribers=2, **rig_params)
        deadline = time.monotonic() + args.timeout
        shown = 0
        while procs['rig'].poll() is None:
            rclpy.spin_once(node, timeout_sec=0.1)
            for name_, p in procs.items():
                if p.poll() not in (None, 0):
                    raise RuntimeError(f'{name_} exited with {p.returncode}; see {logs}')
            for block, channels in locations[shown:]:
                _print_location(block[0], channels)
            shown = len(locations)
            if time.monotonic() > deadline:
                raise RuntimeError(f'timeout after {args.timeout} s; see {logs}')
        end = time.monotonic() + 3.0
        while time.monotonic() < end:  # the last windows' locations
            rclpy.spin_once(node, timeout_sec=0.1)
        for block, channels in locations[shown:]:
            _print_location(block[0], channels)
    finally:
        launcher.stop_all(procs, timeout_s=20.0)
        node.destroy_node()
        rclpy.try_shutdown()
    if not locations:
        print('demo: no location was published (see the logs)', file=sys.stderr)
        return 1
    row, channels = locations[-1][0][0], locations[-1][1]
    values = dict(zip((c.name for c in channels), row))
    print(f'demo: recorded {out / name}')
    if values['detected'] and not values['element']:
        print('demo: crack detected, not yet confirmed (the location is published after '
              'danger_windows consecutive windows): run longer (--duration)')
    elif values['detected']:
        print(f'demo: CRACK DETECTED, located at element {int(values["element"])} '
              f'(z = {values["position"]:.3f} m), confidence {values["confidence"]:.2f}'
              f' (true: element {args.crack_element})')
    else:
        print('demo: no crack detected')
    return 0


def _print_location(row, channels):
    """Print one location row (`io.contract.location_channels`)."""
    values = dict(zip((c.name for c in channels), row))
    if not values['detected']:
        verdict = 'no crack'
    elif values['element'] > 0:
        verdict = (f'crack at element {int(values["element"])}, confidence '
                   f'{values["confidence"]:.2f}')
    else:
        verdict = 'crack detected, confirming (location after danger_windows windows)'
    print(f'  t = {values["t"]:6.2f} s  statistic {values["statistic_max"]:10.4g} '
          f'(threshold {values["threshold"]:.3g})  {verdict}')
