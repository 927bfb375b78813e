# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
ROSS's own numbers for the packaged compressor, stored for CI (which has no ROSS).

Run with the ROSS venv, never with the project's (ROSS is not a dependency of the package)::

    /work/scratch/ross-venv/bin/python scripts/ross_oracle.py [--out FILE]

Loads ``config/ross/compressor_example.toml`` with ``ross.Rotor.load`` and writes
``test/data/ross_compressor_oracle.json``: the rotor mass, the lateral modes at two running
speeds (ROSS works in rad/s; Hz here is rad/s / 2 pi), the critical speeds, and the bearing
and seal coefficients as ROSS evaluates them at those speeds (its spline, not a linear
table), with the ROSS version and the calls used. This script does not import
rotor_crack_monitor, so the numbers are independent of our model.
"""

import argparse
import json
import math
import pathlib
import warnings

import numpy as np
import ross

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROTOR_FILE = ROOT / 'config' / 'ross' / 'compressor_example.toml'
OUT_FILE = ROOT / 'test' / 'data' / 'ross_compressor_oracle.json'
# Inside every bearing and seal table (the intersection is 418.9 .. 1151.9 rad/s), so ROSS
# does not extrapolate its spline; 900 rad/s is the operating point.
SPEEDS_RAD_PER_S = [500.0, 900.0]
N_MODES = 8           # lateral modes kept per speed
NUM_MODES_CALL = 48   # run_modal keeps num_modes // 2 modes, axial and torsional ones included
N_CRITICAL = 8        # run_critical_speed(num_modes=2 * N_CRITICAL) follows N_CRITICAL modes


def _hz(w_rad_per_s):
    return [float(w) / (2.0 * math.pi) for w in w_rad_per_s]


def _modal(rotor, speed):
    """Lateral modes of ``rotor`` at ``speed`` [rad/s], lowest wd first."""
    modal = rotor.run_modal(speed=speed, num_modes=NUM_MODES_CALL, sparse=False)
    whirl = modal.whirl_direction()
    kept = [i for i, shape in enumerate(modal.shapes) if shape.mode_type == 'Lateral']
    skipped = [{'wd_hz': float(modal.wd[i]) / (2 * math.pi),
                'mode_type': modal.shapes[i].mode_type}
               for i in range(len(modal.shapes)) if i not in kept
               and modal.wd[i] <= modal.wd[kept[min(N_MODES, len(kept)) - 1]]]
    kept = kept[:N_MODES]
    return {
        'speed_rad_per_s': speed,
        'speed_hz': speed / (2 * math.pi),
        'wd_hz': _hz(modal.wd[kept]),
        'wn_hz': _hz(modal.wn[kept]),
        'log_dec': [float(v) for v in modal.log_dec[kept]],
        'damping_ratio': [float(v) for v in modal.damping_ratio[kept]],
        'whirl_direction': [str(whirl[i]) for i in kept],
        'non_lateral_modes_skipped_below_the_last_kept': skipped,
    }


def _coefficients(rotor, speed):
    """Bearing and seal K, C, M as ROSS evaluates them at ``speed`` [rad/s]."""
    out = []
    for brg in rotor.bearing_elements:
        entry = {'tag': brg.tag, 'ross_node': int(brg.n), 'type': type(brg).__name__}
        for name in ('kxx', 'kxy', 'kyx', 'kyy', 'cxx', 'cxy', 'cyx', 'cyy',
                     'mxx', 'mxy', 'myx', 'myy'):
            spline = float(getattr(brg, f'{name}_interpolated')(speed))
            linear = float(np.interp(speed, brg.frequency, getattr(brg, name)))
            entry[name] = {'ross': spline, 'linear_table': linear}
        out.append(entry)
    return out


def main():
    """Compute the oracle numbers and write them as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--out', default=str(OUT_FILE), help=f'output (default {OUT_FILE})')
    args = parser.parse_args()

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        rotor = ross.Rotor.load(ROTOR_FILE)
        modal = [_modal(rotor, s) for s in SPEEDS_RAD_PER_S]
        critical = rotor.run_critical_speed(num_modes=2 * N_CRITICAL)
    tables = [b.frequency for b in rotor.bearing_elements if b.frequency is not None]
    table_max_rad_per_s = min(float(max(f)) for f in tables)
    load_warnings = sorted({str(w.message) for w in caught})

    result = {
        'generator': 'scripts/ross_oracle.py',
        'ross_version': ross.__version__,
        'numpy_version': np.__version__,
        'rotor_file': str(ROTOR_FILE.relative_to(ROOT)),
        'units': 'SI; frequencies in Hz = ROSS rad/s / (2 pi); masses kg',
        'calls': {
            'load': "ross.Rotor.load('config/ross/compressor_example.toml')",
            'mass': 'rotor.m, rotor.m_shaft, rotor.m_disks',
            'modal': f'rotor.run_modal(speed=w, num_modes={NUM_MODES_CALL}, sparse=False) '
                     f'for w in {SPEEDS_RAD_PER_S} rad/s; modes with shapes[i].mode_type == '
                     f"'Lateral' kept, first {N_MODES}; whirl from modal.whirl_direction()",
            'critical_speeds': f'rotor.run_critical_speed(num_modes={2 * N_CRITICAL}) '
                               '(newton on s - wd_i(s), rtol 0.005; default sparse run_modal)',
            'coefficients': '<coef>_interpolated(w) (ROSS) and numpy.interp over the table',
        },
        'ross_warnings': load_warnings,
        'n_shaft_elements': len(rotor.shaft_elements),
        'n_nodes': len(rotor.nodes),
        'n_disks': len(rotor.disk_elements),
        'bearing_nodes_ross': sorted(int(b.n) for b in rotor.bearing_elements
                                     if not isinstance(b, ross.SealElement)),
        'seal_nodes_ross': sorted(int(b.n) for b in rotor.bearing_elements
                                  if isinstance(b, ross.SealElement)),
        'length_m': float(rotor.L),
        'mass_kg': float(rotor.m),
        'shaft_mass_kg': float(rotor.m_shaft),
        'disk_mass_kg': float(rotor.m_disks),
        'modal': modal,
        'critical_speeds': {
            'note': 'ROSS evaluates the bearings at each critical speed; above the tables '
                    f'(max {table_max_rad_per_s / (2 * math.pi):.2f} Hz) that is its spline '
                    'extrapolated, which our loader refuses',
            'inside_tables': [bool(w <= table_max_rad_per_s) for w in critical.wd()],
            'wn_hz': _hz(critical.wn()),
            'wd_hz': _hz(critical.wd()),
            'log_dec': [float(v) for v in critical.log_dec],
            'whirl_direction': [str(v) for v in critical.whirl_direction],
        },
        'coefficients_at_speeds': {str(s): _coefficients(rotor, s) for s in SPEEDS_RAD_PER_S},
    }
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, allow_nan=False) + '\n')   # strict JSON
    print(f'wrote {out}: mass {rotor.m:.6f} kg')
    for m in modal:
        print(f"  {m['speed_rad_per_s']:g} rad/s: wd [Hz] "
              + ', '.join(f'{f:.2f}' for f in m['wd_hz']))
    print('  critical wd [Hz] ' + ', '.join(f'{f:.2f}' for f in _hz(critical.wd())))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
