# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
ROSS's Mayes crack element under a pure moment, stored for CI (which has no ROSS).

Run with a throwaway ROSS venv, never with the project's (ROSS is not a dependency)::

    python3.11 -m venv /tmp/rossvenv
    /tmp/rossvenv/bin/pip install ross-rotordynamics==2.3.0 'plotly<6' 'pandas<3'
    /tmp/rossvenv/bin/python scripts/crack3d/ross_mayes_oracle.py

For each element length and crack depth it builds ``ross.Crack(rotor, n, depth_ratio,
crack_model='Mayes')`` (``ross/faults/crack.py``: ``Crack.__init__`` adds the Papadopoulos
c55, c44, c45 to the rotation block of the cantilever flexibility ``Co`` and inverts it;
``Crack.mayes`` steers the tip stiffnesses ``Kc[0, 0]``, ``Kc[1, 1]`` with (1 - cos ap) / 2;
``Crack._compute_crack_stiffness_gasch_mayes`` rebuilds the 12 x 12 element from the steered
tip stiffness and the intact ``Ko`` entries), takes the fully open element ``mayes(pi)``, and
writes the end rotation per unit end moment of that element (node 0 clamped) about both axes,
minus the intact element's, to ``test/data/crack3d/ross_mayes_oracle.json``. This script does
not import rotor_crack_monitor.
"""

import json
import math
import pathlib

import numpy as np
import ross as rs
from ross.faults.crack import Crack

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT_FILE = ROOT / 'test' / 'data' / 'crack3d' / 'ross_mayes_oracle.json'
DIAMETER_M = 0.015875      # the rig's shaft (config/rig.yaml)
YOUNG_PA = 201.1e9
POISSON = 0.3
DENSITY = 7850.0
L_OVER_D = [0.3, 1.0, 3.0, 0.6914 / 31 / 0.015875]   # the last: the rig's element
A_OVER_D = [0.1, 0.2, 0.3, 0.4, 0.5]
# ROSS 12 x 12 DOF order per node: x, y, z, alpha, beta, theta
LATERAL_B = [6, 7, 9, 10]


def _tip_rotation(k12):
    """Rotations (alpha, beta) of node 1 per unit end moment about alpha, and about beta."""
    kb = k12[np.ix_(LATERAL_B, LATERAL_B)]
    flex = np.linalg.inv(kb)
    return flex[2, 2], flex[3, 3], flex[2, 3]


def main():
    """Compute the oracle numbers and write them as JSON."""
    steel = rs.Material(name='rcm_steel', rho=DENSITY, E=YOUNG_PA, Poisson=POISSON)
    cases = []
    for l_d in L_OVER_D:
        length = l_d * DIAMETER_M
        shaft = [rs.ShaftElement(L=length, idl=0.0, odl=DIAMETER_M, material=steel)
                 for _ in range(3)]
        bearings = [rs.BearingElement(n=0, kxx=1e7, cxx=0.0),
                    rs.BearingElement(n=3, kxx=1e7, cxx=0.0)]
        rotor = rs.Rotor(shaft, [], bearings)
        for a_d in A_OVER_D:
            crack = Crack(rotor, n=1, depth_ratio=a_d, crack_model='Mayes')
            elem = crack.shaft_elem
            intact = _tip_rotation(crack.mayes(0.0))
            shaft_k = _tip_rotation(np.asarray(crack.K_elem))
            opened = _tip_rotation(crack.mayes(math.pi))
            i0 = elem.Ie
            cases.append({
                'l_over_d': l_d, 'a_over_d': a_d, 'element_length_m': length,
                'shear_parameter_phi': float(elem.phi), 'ie_m4': float(i0),
                'l_over_ei': length / (YOUNG_PA * i0),
                'intact_rotation_alpha_per_n_m': float(intact[0]),
                'intact_rotation_beta_per_n_m': float(intact[1]),
                'shaft_element_rotation_alpha_per_n_m': float(shaft_k[0]),
                'open_rotation_alpha_per_n_m': float(opened[0]),
                'open_rotation_beta_per_n_m': float(opened[1]),
                'open_cross_alpha_beta_per_n_m': float(opened[2]),
                'added_alpha_rad_per_n_m': float(opened[0] - intact[0]),
                'added_beta_rad_per_n_m': float(opened[1] - intact[1]),
                'c55_table_rad_per_n_m': float(crack._get_coefficient('c55')),
                'c44_table_rad_per_n_m': float(crack._get_coefficient('c44')),
                'c45_table_rad_per_n_m': float(crack._get_coefficient('c45')),
                'kc00_over_ko00': float(crack.Kc[0, 0] / crack.Ko[0, 0]),
                'kc11_over_ko11': float(crack.Kc[1, 1] / crack.Ko[1, 1]),
            })
            last = cases[-1]
            print(f'L/D={l_d:.3f} a/D={a_d}: added alpha '
                  f'{last["added_alpha_rad_per_n_m"]:.4e} beta '
                  f'{last["added_beta_rad_per_n_m"]:.4e} rad/(N m); c55 '
                  f'{last["c55_table_rad_per_n_m"]:.4e}; Kc11/Ko11 '
                  f'{last["kc11_over_ko11"]:.4f}', flush=True)
    out = {'ross_version': rs.__version__, 'diameter_m': DIAMETER_M, 'youngs_modulus_pa':
           YOUNG_PA, 'poisson_ratio': POISSON,
           'calls': "Crack(rotor, n=1, depth_ratio=a/D, crack_model='Mayes'); element "
                    'mayes(pi) (fully open) and mayes(0) (closed), node 0 clamped, unit end '
                    'moment at node 1; alpha = rotation about x, beta about y (ROSS axes)',
           'cases': cases}
    OUT_FILE.parent.mkdir(parents=True, exist_ok=True)
    OUT_FILE.write_text(json.dumps(out, indent=1) + '\n')
    print(f'wrote {OUT_FILE}')


if __name__ == '__main__':
    main()
