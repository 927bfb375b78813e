# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
ROSS 3's own rotor files and numbers, stored for CI (which has no ROSS).

Run with a ROSS 3.1 venv (Python >= 3.13), never with the project's (ROSS is not a
dependency of the package)::

    python3.13 -m venv /work/scratch/ross3-venv
    /work/scratch/ross3-venv/bin/pip install ross-rotordynamics==3.1.0
    /work/scratch/ross3-venv/bin/python scripts/ross3_oracle.py [--out FILE]

Saves four rotors with ``Rotor.save`` into ``test/data/ross3/`` (TOML, as ROSS 3 writes
it), ROSS's compressor example, a stepped hollow rotor with cross-coupled bearing tables
(pchip) and a seal table (linear interpolation) built here with ROSS's API, ROSS's
``rotor_example_with_damping`` (rotor-level Rayleigh damping) and ROSS's ``rotor_example``
with rotor-level modal damping (``modal_damping_ratio``, ``default_damping_ratio``). Each
file is loaded back with ``Rotor.load`` and its lateral modes at stated speeds (ROSS works
in rad/s; Hz here is rad/s / 2 pi; with their damping ratios and log decrements) and its
first forward critical speed are written to ``test/data/ross3_oracle.json`` with the ROSS
version and the calls used. A rerun reproduces the stored numbers to about 1e-11 (LAPACK
round-off), not bit for bit: the entries stored before the ``modal`` rotor was added are
kept as they were. Two more files
are saved for the importer's refusals and forms only: ``damped.json`` (JSON, with ROSS's
nulls) and ``magnetic.toml`` (a magnetic bearing, which ROSS saves as a
``BearingElement_<tag>``). This script does not
import rotor_crack_monitor, so the numbers are independent of our model.
"""

import argparse
import json
import math
import pathlib
import warnings

import numpy as np
import ross
import scipy.optimize

ROOT = pathlib.Path(__file__).resolve().parent.parent
DATA_DIR = ROOT / 'test' / 'data' / 'ross3'
OUT_FILE = ROOT / 'test' / 'data' / 'ross3_oracle.json'
N_MODES = 8           # lateral modes kept per speed
NUM_MODES_CALL = 48   # run_modal keeps num_modes // 2 modes, axial and torsional ones included
CRITICAL_XTOL = 1e-9  # [rad/s], Brent's method on the forward branch
MODAL_DAMPING_RATIO = [0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045]   # [-]
DEFAULT_DAMPING_RATIO = 0.005   # [-], the modes after those


def stepped_hollow_rotor():
    """
    Return a stepped hollow shaft on two cross-coupled journal bearings (speed tables) and a seal.

    14 elements of 0.1 m: bores 30/40/30 mm in outer diameters 80/100/80 mm; a geometric
    and an inertial disk; bearings at ROSS nodes 1 and 13 with tables over 100 .. 2000 rad/s
    (kxy = -kyx, cross damping; ROSS's default pchip) and a seal at node 7 with a linear
    table; rated speed 900 rad/s.
    """
    steel = ross.Material(name='Steel', rho=7810.0, E=211e9, G_s=81.2e9)
    geometry = [(0.03, 0.08)] * 4 + [(0.04, 0.10)] * 6 + [(0.03, 0.08)] * 4
    shaft = [ross.ShaftElement(L=0.1, idl=i_d, odl=o_d, material=steel, n=n)
             for n, (i_d, o_d) in enumerate(geometry)]
    disks = [ross.DiskElement.from_geometry(n=5, material=steel, width=0.06, i_d=0.1,
                                            o_d=0.35, tag='Disk 0'),
             ross.DiskElement(n=9, m=18.0, Id=0.12, Ip=0.22, tag='Disk 1')]
    speed = np.array([100.0, 300.0, 600.0, 900.0, 1300.0, 2000.0])
    grow = speed / speed[-1]
    bearings = []
    for n, tag, scale in ((1, 'Journal 0', 1.0), (13, 'Journal 1', 1.3)):
        bearings.append(ross.BearingElement(
            n=n, tag=tag, speed=speed,
            kxx=scale * (4e7 + 6e7 * np.sqrt(grow)), kyy=scale * (5e7 + 5e7 * grow),
            kxy=scale * 2.5e7 * grow ** 1.2, kyx=-scale * 2.5e7 * grow ** 1.2,
            cxx=scale * (9e4 - 4e4 * grow), cyy=scale * (1e5 - 5e4 * grow),
            cxy=scale * 4e3 * grow, cyx=-scale * 3e3 * grow))
    bearings.append(ross.SealElement(
        n=7, tag='Seal 0', speed=speed, interpolation='linear',
        kxx=2e6 + 3e6 * grow ** 2, kxy=1.5e6 * grow, kyx=-1.5e6 * grow,
        cxx=3e3 + 1e3 * grow, cxy=200.0 * grow, cyx=-200.0 * grow))
    return ross.Rotor(shaft, disks, bearings, rated_w=900.0, tag='stepped hollow rotor')


def modal_damping_rotor():
    """
    Return ROSS's ``rotor_example`` with rotor-level modal damping (``modal_damping_ratio``).

    Its bearings are anisotropic (kxx 1e6, kyy 8e5 N/m, no damping), so no two modes share a
    frequency and each ratio has one mode; eight ratios reach past the first torsional mode
    (the 7th flexible mode at standstill), which ROSS counts with the lateral ones, and the
    other modes get ``default_damping_ratio``.
    """
    base = ross.rotor_example()
    return ross.Rotor(base.shaft_elements, base.disk_elements, base.bearing_elements,
                      modal_damping_ratio=MODAL_DAMPING_RATIO,
                      default_damping_ratio=DEFAULT_DAMPING_RATIO, tag='modal damping rotor')


def magnetic_bearing_rotor():
    """Return four elements on a magnetic bearing (PD controller) and a plain bearing: refused."""
    steel = ross.Material(name='Steel', rho=7810.0, E=211e9, G_s=81.2e9)
    shaft = [ross.ShaftElement(L=0.25, idl=0.0, odl=0.05, material=steel, n=n)
             for n in range(4)]
    amb = ross.MagneticBearingElement(n=0, g0=1e-3, i0=1.0, ag=1e-4, nw=200, kp_pid=1.0,
                                      kd_pid=1e-3, tag='Magnetic 0')
    return ross.Rotor(shaft, [], [amb, ross.BearingElement(n=4, kxx=1e6, cxx=0.0)])


# name -> (builder, stated speeds [rad/s] inside every table, the call for the record)
ROTORS = {
    'compressor': (ross.compressor_example, [500.0, 900.0], 'ross.compressor_example()'),
    'stepped_hollow': (stepped_hollow_rotor, [300.0, 900.0, 1500.0],
                       'scripts/ross3_oracle.py stepped_hollow_rotor()'),
    # at speed, its overdamped high modes (beta = 1e-5 s) couple into slow near-real pairs
    # that ROSS lists as modes and our modal analysis drops: standstill only
    'damped': (ross.rotor_example_with_damping, [0.0], 'ross.rotor_example_with_damping()'),
    'modal': (modal_damping_rotor, [0.0, 300.0, 800.0],
              'scripts/ross3_oracle.py modal_damping_rotor()'),
}


# Saved only (no numbers): the file forms the importer must read or refuse.
FILES_ONLY = {
    'damped.json': ross.rotor_example_with_damping,   # JSON, with ROSS's nulls
    'magnetic.toml': magnetic_bearing_rotor,
}


def _hz(w_rad_per_s):
    return [float(w) / (2.0 * math.pi) for w in w_rad_per_s]


def _modal(rotor, speed):
    """Lateral modes of ``rotor`` at ``speed`` [rad/s], lowest wd first."""
    modal = rotor.run_modal(speed=speed, num_modes=NUM_MODES_CALL, sparse=False)
    whirl = modal.whirl_direction()
    kept = [i for i, shape in enumerate(modal.shapes) if shape.mode_type == 'Lateral']
    kept = kept[:N_MODES]
    return {
        'speed_rad_per_s': speed,
        'speed_hz': speed / (2 * math.pi),
        'wd_hz': _hz(modal.wd[kept]),
        'wn_hz': _hz(modal.wn[kept]),
        'log_dec': [float(v) for v in modal.log_dec[kept]],
        'damping_ratio': [float(v) for v in modal.damping_ratio[kept]],
        'whirl_direction': [str(whirl[i]) for i in kept],
    }


def _table_range(rotor):
    """Return the speeds [rad/s] every bearing and seal speed table covers ((0, inf) if none)."""
    tables = [b.speed for b in rotor.bearing_elements if b.speed is not None
              and len(b.speed) > 1]
    if not tables:
        return 0.0, math.inf
    return max(float(t[0]) for t in tables), min(float(t[-1]) for t in tables)


def _forward_wd(rotor, speed, j=0):
    """Damped frequency [rad/s] of the j-th forward lateral mode at ``speed`` [rad/s]."""
    modal = rotor.run_modal(speed=speed, num_modes=NUM_MODES_CALL, sparse=False)
    whirl = modal.whirl_direction()
    forward = [i for i, shape in enumerate(modal.shapes)
               if shape.mode_type == 'Lateral' and whirl[i] == 'Forward']
    return float(modal.wd[forward[j]])


def _critical(rotor):
    """
    First forward critical speed: ROSS's forward wd(s) = s, solved by Brent's method.

    ROSS's run_critical_speed (newton, rtol 0.005 by default) does not converge at the
    tolerance the comparison needs; this solves the same equation on ROSS's own modes,
    inside the bearing and seal tables (outside them ROSS extrapolates, our loader refuses).
    """
    low, high = _table_range(rotor)
    if math.isinf(high):   # constant supports: from just above standstill (whirl defined)
        low = 1.0
        high = 8.0 * _forward_wd(rotor, low)

    def g(speed):
        return _forward_wd(rotor, speed) - speed

    g_low, g_high = g(low), g(high)
    found = g_low > 0 >= g_high
    wd = float(scipy.optimize.brentq(g, low, high, xtol=CRITICAL_XTOL, rtol=1e-14)) \
        if found else None
    return {
        'note': 'first forward lateral branch wd(s) = s inside '
                f'{low / (2 * math.pi):.6g} .. {high / (2 * math.pi):.6g} Hz; null if it '
                'does not cross there',
        'forward_wd_hz': None if wd is None else wd / (2 * math.pi),
    }


def _one(name, builder, speeds, call):
    """Save one rotor, load it back, and compute its numbers."""
    DATA_DIR.mkdir(parents=True, exist_ok=True)
    path = DATA_DIR / f'{name}.toml'
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        builder().save(path)
        rotor = ross.Rotor.load(path)
        modal = [_modal(rotor, s) for s in speeds]
        critical = _critical(rotor) if name != 'damped' else None
    return {
        'rotor_file': str(path.relative_to(ROOT)),
        'built_by': call,
        'ross_warnings': sorted({str(w.message) for w in caught}),
        'n_shaft_elements': len(rotor.shaft_elements),
        'n_nodes': len(rotor.nodes),
        'mass_kg': float(rotor.m),
        'parameters': rotor.parameters,
        'modal': modal,
        'critical_speeds': critical,
    }


def main():
    """Save the rotors, compute the oracle numbers and write them as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--out', default=str(OUT_FILE), help=f'output (default {OUT_FILE})')
    args = parser.parse_args()
    result = {
        'generator': 'scripts/ross3_oracle.py',
        'ross_version': ross.__version__,
        'numpy_version': np.__version__,
        'units': 'SI; frequencies in Hz = ROSS rad/s / (2 pi); masses kg',
        'calls': {
            'save_load': "<builder>().save('test/data/ross3/<name>.toml'); "
                         'ross.Rotor.load(that file)',
            'modal': f'rotor.run_modal(speed=w, num_modes={NUM_MODES_CALL}, sparse=False); '
                     "modes with shapes[i].mode_type == 'Lateral' kept, first "
                     f'{N_MODES}; whirl from modal.whirl_direction()',
            'critical_speeds': 'scipy.optimize.brentq(lambda s: wd_f(s) - s, low, high, '
                               f'xtol={CRITICAL_XTOL:g}, rtol=1e-14), wd_f the first forward '
                               'lateral wd of run_modal(s) as above, low .. high the speeds '
                               'every table covers (else 1 .. 8 wd_f(1) rad/s)',
        },
        'rotors': {name: _one(name, *spec) for name, spec in ROTORS.items()},
        'files_only': {},
    }
    for file_name, builder in FILES_ONLY.items():
        builder().save(DATA_DIR / file_name)
        result['files_only'][file_name] = f'{builder.__name__}().save(...)'
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1, allow_nan=False) + '\n')   # strict JSON
    print(f'wrote {out}')
    for name, entry in result['rotors'].items():
        print(f"{name}: mass {entry['mass_kg']:.6f} kg")
        for m in entry['modal']:
            print(f"  {m['speed_rad_per_s']:g} rad/s: wd [Hz] "
                  + ', '.join(f'{f:.3f}' for f in m['wd_hz']))
        if entry['critical_speeds'] is not None:
            print(f"  first forward critical [Hz] {entry['critical_speeds']['forward_wd_hz']}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
