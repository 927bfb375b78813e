# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor import-daq FILE --map MAP.yaml --out BAG``: DAQ export to bag.

Reads a data-acquisition export (CSV, NPZ, NI TDMS, UFF 58), converts it with the map file
(`io.daq`; units, probe mounting angles, keyphasor or speed to shaft angle and speed, uneven
synchronous time stamps resampled onto an even grid; `docs/import_daq.md`) and writes a rig
bag with the streams the simulator writes (``/rig/probes`` y1..y{2P} [m] of the map's P probe
pairs, ``/rig/amb_force``
fx, fy [N], ``/rig/shaft`` angle [rad], speed [rad/s]) at the export's sample rate, plus
``/rig/info`` naming the source. `analyze`, `report` and `player` read it; `analyze`
resamples a rate other than the observers' (`core.monitor.resample`). Bad input (a missing
channel, NaN, uneven or non-monotonic time, too few or irregular keyphasor pulses, an
unknown map key) is an error naming the problem (exit 2); nothing is written then. What the
map says another way than it is now read (a format-1 map's probe angles) is converted and
warned about on stderr (``import-daq: warning: ...``) and kept in ``/rig/info``.
"""

import shutil
import sys

from rotor_crack_monitor.commands.arguments import add_block_size


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('file', metavar='FILE',
                        help='DAQ export: .csv with a header, .npz, NI .tdms, or UFF 58 '
                             '(.uff, .unv)')
    parser.add_argument('--map', required=True, metavar='MAP.yaml',
                        help='channel map (section daq_map; docs/import_daq.md)')
    parser.add_argument('--out', required=True, metavar='BAG',
                        help='bag directory to create (must not exist)')
    add_block_size(parser)
    parser.add_argument('--rig-config', metavar='RIG.yaml',
                        help='rig the export was taken on: its exciters and probe pairs fix '
                             'the force and probe channels, and the bag carries it on '
                             '/rig/info (needed for a map with several exciters, or with '
                             'other than three probe pairs)')


def run(args):
    """Import the export; return 0 (bad input raises ValueError, exit 2)."""
    import pathlib

    from rotor_crack_monitor.io import bag
    from rotor_crack_monitor.io import daq

    out = pathlib.Path(args.out)
    if out.exists():
        raise ValueError(f'{out}: already exists; refusing to overwrite')
    daq_map = daq.load_daq_map(args.map)
    rig = None
    if getattr(args, 'rig_config', None):
        from rotor_crack_monitor.core.model.config import load_rig
        rig = load_rig(args.rig_config)
    elif daq_map['amb'] is not None and len(daq_map['amb']) > 1:
        raise ValueError(f'{args.map}: daq_map.amb maps {len(daq_map["amb"])} exciters: give '
                         '--rig-config (the rig they belong to, so that the bag says so)')
    elif len(daq_map['probes']) != 3:
        # a bag without a rig on /rig/info is read as the paper rig's three pairs
        raise ValueError(f'{args.map}: daq_map.probes maps {len(daq_map["probes"])} probe '
                         'pairs: give --rig-config (the rig they belong to, so that the bag '
                         'says so)')
    for warning in daq_map['warnings']:
        print(f'import-daq: warning: {warning}', file=sys.stderr)
    table, waveform = daq.read_daq_export(args.file, daq_map['delimiter'])
    record, notes = daq.daq_to_record(table, daq_map, source=str(args.file), rig=rig,
                                      waveform=waveform)
    for note in notes:
        print(f'import-daq: {note}', file=sys.stderr)
    info = {'source': 'rotor-crack-monitor import-daq', 'file': str(args.file),
            'map': str(args.map), 'sample_rate_hz': 1.0 / record.sample_period_s,
            'notes': daq_map['warnings'] + notes}
    if rig is not None:
        from rotor_crack_monitor.core.model import config
        info['rig'] = config.to_dict(rig)
        monitor = config.rig_monitor_config(args.rig_config)   # as simulate carries it
        if monitor is not None:
            info[config.MONITOR_CONFIG_KEY] = monitor
    try:
        bag.write_rig_record(out, record, args.block_size, info=info)
    except BaseException:
        if out.exists():
            shutil.rmtree(out, ignore_errors=True)
            print(f'import-daq: writing {out} failed; the partial bag was deleted',
                  file=sys.stderr)
        raise
    print(f'wrote {out}: {len(record)} samples at {1.0 / record.sample_period_s:g} Hz '
          f'({record.t_s[-1] - record.t_s[0]:g} s)')
    return 0
