# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor simulate``: run the simulated rig offline and write a rosbag2 bag.

The bag holds the rig's published streams (``/rig/probes``, ``/rig/amb_force``,
``/rig/shaft``; `io.contract`) in blocks of ``--block-size`` samples and the run metadata
(rig, crack, AMB, settings) as JSON on ``/rig/info``. The record is simulated and written one
part (about a simulated second) at a time, so memory stays flat however long ``--duration``
is; a bag larger than the free space of the disk it goes to is refused before anything is
simulated, with the estimate (samples x columns x 8 B). A bag that fails while being written
is deleted and the error says so.
"""

import dataclasses
import shutil
import sys
import time

from rotor_crack_monitor.commands.arguments import add_block_size
from rotor_crack_monitor.commands.arguments import number

# The options that set a key of the simulation config: option -> dotted key (`overrides`)
SIMULATION_KEYS = {'crack_element': 'crack.element', 'crack_depth': 'crack.depth',
                   'noise_std': 'settings.noise_std_m', 'seed': 'settings.seed',
                   'nuisance_seed': 'nuisances.seed'}


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('--crack-element', type=int, metavar='E',
                        help='cracked element (1-based); default from the simulation config')
    parser.add_argument('--crack-depth', type=float, metavar='MU',
                        help='crack depth mu = a/(2R) in [0, 0.5]; 0 = healthy rotor')
    parser.add_argument('--crack-depth-final', type=float, metavar='MU',
                        help='grow the depth linearly from --crack-depth at t = 0 to this at '
                             'the end of --duration (stiffness recomputed every 0.1 s; '
                             'run_info gives the law); default constant depth')
    parser.add_argument('--duration', type=number('s', above=0.0), required=True,
                        metavar='S', help='simulated time [s]; the bag must fit the free '
                                          'disk space (refused with the estimate otherwise)')
    parser.add_argument('--speed', type=float, metavar='HZ',
                        help='running speed [Hz]; default the rig config (27 Hz)')
    parser.add_argument('--speed-profile', metavar='SPEC',
                        help='speed over time instead of --speed: a constant in Hz (27), a '
                             'linear ramp ramp:F0_HZ:F1_HZ:SECONDS (then F1), or a CSV file '
                             'of rows t_s,speed_hz (docs/speed_profile.md)')
    parser.add_argument('--noise-std', type=float, metavar='M',
                        help='white probe noise std [m]')
    parser.add_argument('--seed', type=int, metavar='N', help='noise seed')
    # the names of nuisances.PRESETS (not imported here: it needs numpy; a test compares)
    parser.add_argument('--nuisances', choices=('none', 'typical', 'severe', 'plant'),
                        metavar='PRESET',
                        help='real-machine nuisances (probe runout, sensitivity, white + 1/f '
                             'noise, shaft asymmetry, coupling misalignment, unbalance drift, '
                             'speed jitter; plant adds load-driven speed and misalignment, probe '
                             'gain drift, thermal bow; docs/nuisances.md): none | typical | '
                             "severe | plant; replaces the config's nuisances section; default "
                             'that section (none)')
    parser.add_argument('--nuisance-seed', type=int, metavar='N',
                        help='seed of the drawn runout vectors, sensitivities and nuisance '
                             "processes; default the config's (0)")
    parser.add_argument('--config', metavar='FILE',
                        help='YAML with a `simulation:` section (and optionally `rig:`); '
                             'default config/simulation.yaml and config/rig.yaml')
    parser.add_argument('--rig-config', metavar='YAML',
                        help='rig YAML (a `rig:` section, e.g. config/compressor.yaml); '
                             "replaces --config's rig; default --config's rig, else "
                             'config/rig.yaml')
    add_block_size(parser)
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='bag directory to create (must not exist)')


def bag_bytes(duration_s, sample_rate_hz, rig) -> tuple[float, float, int]:
    """
    Return (bytes [B], samples, columns): the size of the rig streams of a simulated bag.

    Every sample is a float64 in each column of the three streams: the time column of each,
    the 2P probes, the force pairs of the exciters, angle and speed. The bag adds about
    100 B per message of 50 samples (under 2 %). In floats, so an absurd duration gives inf.
    """
    columns = 3 + rig.n_probes + 2 * rig.n_force_pairs + 2
    samples = float(duration_s) * float(sample_rate_hz)
    return samples * columns * 8.0, samples, columns


def check_disk_space(out, duration_s, sample_rate_hz, rig) -> None:
    """Refuse a bag larger than the free space where `out` is created (ValueError)."""
    import pathlib

    where = pathlib.Path(out).absolute().parent
    while not where.exists():
        where = where.parent
    free = shutil.disk_usage(where).free
    need, samples, columns = bag_bytes(duration_s, sample_rate_hz, rig)
    if need > free:
        raise ValueError(f'--duration {duration_s:g} s: the bag would take {need / 1e9:.3g} GB '
                         f'({samples:.3g} samples at {sample_rate_hz:g} Hz x {columns} columns '
                         f'x 8 B), more than the {free / 1e9:.3g} GB free on {where}')


def _rig_file(path, rig_path=None):
    """Return the file the rig is read from: --rig-config, else --config if it has `rig:`."""
    from rotor_crack_monitor.core.model import config

    if rig_path is not None or path is None:
        return rig_path
    return path if 'rig' in (config.read_config(path) or {}) else None  # `extends:` too


def _load_configs(path, rig_path=None):
    """Return (RigConfig, SimulationConfig) from --config and --rig-config (or the defaults)."""
    from rotor_crack_monitor.core.model import config
    from rotor_crack_monitor.core.rig import simulator as rig

    return config.load_rig(_rig_file(path, rig_path)), rig.load_simulation(path)


def overrides(args, sim_cfg) -> tuple[dict, dict, dict]:
    """
    Return the overrides the options give: (simulation {key: value}, rig, labels).

    For `core.model.config.override`, the one override path (the rig node's parameters and
    `demo` use it too): each value is checked as the key in the file is, and an error names
    the option and the key. ``--nuisances`` replaces the section by the preset, keeping the
    config's seed.
    """
    from rotor_crack_monitor.core.rig import nuisances as nuisance_mod

    sim, labels = {}, {}
    if args.nuisances is not None:
        sim['nuisances'] = dataclasses.replace(nuisance_mod.preset(args.nuisances, '--nuisances'),
                                               seed=sim_cfg.nuisances.seed)
    for option, key in SIMULATION_KEYS.items():
        if getattr(args, option) is not None:
            sim[key] = getattr(args, option)
            labels[key] = '--' + option.replace('_', '-')
    rig = {}
    if args.speed is not None:
        rig['speed_hz'] = args.speed
        labels['speed_hz'] = '--speed'
    return sim, rig, labels


def run(args):
    """
    Simulate and write the bag.

    :param args: parsed ``argparse.Namespace``.
    :return: exit code 0; bad input raises ValueError (exit code 2 in cli.main).
    """
    import pathlib

    from rotor_crack_monitor.core.model import config
    from rotor_crack_monitor.core.rig import simulator as rig
    from rotor_crack_monitor.core.rig.speed_profile import SpeedProfile
    from rotor_crack_monitor.io import bag
    from rotor_crack_monitor.progress import Progress

    out = pathlib.Path(args.out)
    if out.exists():
        raise ValueError(f'{out}: already exists; refusing to overwrite')
    rig_cfg, sim_cfg = _load_configs(args.config, args.rig_config)
    if args.speed is not None and args.speed_profile is not None:
        raise config.ConfigError('--speed and --speed-profile: give one of them')
    sim_keys, rig_keys, labels = overrides(args, sim_cfg)
    sim_cfg = config.override(sim_cfg, sim_keys, labels)
    rig_cfg = config.override(rig_cfg, rig_keys, labels)
    crack, settings, nuisances = sim_cfg.crack, sim_cfg.settings, sim_cfg.nuisances
    profile = None
    if args.speed_profile is not None:
        try:
            profile = SpeedProfile.parse(args.speed_profile)
        except config.ConfigError as exc:
            raise config.ConfigError(f'--speed-profile: {exc}') from None

    growth = None
    if args.crack_depth_final is not None:
        if not 0.0 <= args.crack_depth_final <= 0.5:
            raise config.ConfigError(f'--crack-depth-final: {args.crack_depth_final!r} is '
                                     f'outside [0, 0.5]')
        growth = rig.CrackGrowth(final_depth=args.crack_depth_final, duration_s=args.duration)
    rate = settings.sample_rate_hz
    check_disk_space(out, args.duration, rate, rig_cfg)   # before anything is simulated
    n_total = int(round(args.duration * rate))
    if n_total < 1:
        raise ValueError(f'--duration {args.duration!r} s gives no sample')

    sim = rig.RigSimulator(rig_cfg, crack, sim_cfg.waveforms(rig_cfg), settings, None,
                           nuisances, growth, speed_profile=profile)
    # the same metadata the live rig node publishes on /rig/info
    info = rig.run_info(sim, config.rig_monitor_config(_rig_file(args.config, args.rig_config)))
    info['source'] = 'rotor-crack-monitor simulate'
    info['duration_s'] = n_total / rate
    # about a simulated second per part, whole blocks, so the bag's blocks are as if the
    # record had been written at once
    chunk = args.block_size * max(1, int(round(rate / args.block_size)))
    started = time.monotonic()
    bar = Progress('simulate', n_total / rate, 's')  # terminal only

    def parts():
        done = 0
        while done < n_total:
            m = min(chunk, n_total - done)
            yield sim.advance(m)
            done += m
            bar.update(done / rate)

    try:
        n_written, t_last = bag.write_rig_records(out, parts(), args.block_size, info=info)
    except BaseException:
        if out.exists():
            shutil.rmtree(out, ignore_errors=True)
            print(f'simulate: writing {out} failed; the partial bag was deleted',
                  file=sys.stderr)
        raise
    finally:
        bar.close()
    wall = time.monotonic() - started
    print(f'wrote {out}: {n_written} samples at {rate:g} Hz '
          f'({t_last + 1.0 / rate:g} s), crack element '
          f'{crack.element} depth {crack.depth:g}'
          + (f' -> {growth.final_depth:g}' if growth is not None else '')
          + (f', speed profile {profile.spec}' if profile is not None else '')
          + f', {wall:.1f} s wall')
    return 0
