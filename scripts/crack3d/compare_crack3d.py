# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Tables and plot of the 3D crack reference against our element, ROSS and the strip method.

Reads ``test/data/crack3d/*.json`` (written by ``crack3d_reference.py`` and
``ross_mayes_oracle.py``), prints the markdown tables of ``docs/crack_model.md`` and writes
``docs/crack3d_compliance.png``. Needs matplotlib (the project venv has it)::

    PYTHONPATH=. python scripts/crack3d/compare_crack3d.py
"""

import json
import pathlib

import matplotlib
import numpy as np

from rotor_crack_monitor.core.rig import crack_compliance as cc

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402,I100

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT / 'test' / 'data' / 'crack3d'
PNG = ROOT / 'docs' / 'crack3d_compliance.png'
NU = 0.3
RADIUS_M = 0.5 * 0.015875  # any R, E: the numbers are per 1 / (E R^3)
YOUNG_PA = 201.1e9
SCALE = YOUNG_PA * RADIUS_M**3
L_OVER_D = [0.3, 1.0, 3.0]


def load():
    """Return the 3D reference and the ROSS oracle as dicts."""
    ref = json.loads((DATA / 'crack3d_reference.json').read_text())
    long_file = DATA / 'crack3d_long.json'
    long_ref = json.loads(long_file.read_text()) if long_file.exists() else None
    ross = json.loads((DATA / 'ross_mayes_oracle.json').read_text())
    return ref, long_ref, ross


def far_field(ref):
    """Return {a/D: (par, perp)} of the longest stored segment [1/(E R^3)]."""
    longest = max(c['l_over_d'] for c in ref['cases'])
    return {c['a_over_d']: (c['added_x_e_r3'], c['added_y_e_r3'])
            for c in ref['cases'] if c['l_over_d'] == longest}


def ours(a_d, l_d):
    """Return our element's added compliance (par, perp) [1/(E R^3)]."""
    par, perp = cc.element_added_compliance(a_d, RADIUS_M, l_d * 2 * RADIUS_M,
                                            YOUNG_PA, NU)
    return par * SCALE, perp * SCALE


def ross_mayes(a_d, l_d):
    """Return ROSS's open Mayes element's added compliance (par, perp) [1/(E R^3)]."""
    par, perp = cc.ross_mayes_added_compliance(a_d, RADIUS_M, l_d * 2 * RADIUS_M,
                                               YOUNG_PA, NU)
    return par * SCALE, perp * SCALE


def strip(a_d):
    """Return the strip-method (c55, full-width c44) compliance [1/(E R^3)]."""
    par, perp = cc.strip_compliances(a_d, RADIUS_M, YOUNG_PA, NU)
    return par * SCALE, perp * SCALE


def fmt(v):
    """Format one table number."""
    if not np.isfinite(v):
        return 'n/a'
    if abs(v) >= 100:
        return f'{v:.0f}'
    return f'{v:.3g}' if abs(v) < 1 else f'{v:.3f}'


def tables(ref, long_ref):
    """Print the markdown tables."""
    far = far_field(ref)
    by = {(c['a_over_d'], c['l_over_d']): c for c in ref['cases']}
    sections = {}
    for c in ref['cases']:
        for key, sec in c['levels'][-1].get('sections_half_z_over_r', {}).items():
            z = float(key)
            rel = {ax: sec['open'][f'rotation_{ax}_e_r3'] - sec['tied'][f'rotation_{ax}_e_r3']
                   for ax in ('x', 'y')}
            sections[(c['a_over_d'], round(z, 6))] = rel
    depths = sorted(far)
    for ax, name in ((0, 'par (about the front-parallel axis: opens the crack)'),
                     (1, 'perp (about the axis perpendicular to the front)')):
        print(f'\n#### Added compliance {name}, x E R^3\n')
        print('| a/D | element l/D | 3D far field | 3D free segment of length l | 3D over '
              '+-l/2 in the long segment | ours | ROSS Mayes | strip method |')
        print('|---|---|---|---|---|---|---|---|')
        for a_d in depths:
            for l_d in L_OVER_D:
                free = by[(a_d, l_d)][f'added_{"xy"[ax]}_e_r3'] if (a_d, l_d) in by else np.nan
                sec = sections.get((a_d, round(l_d, 6)), {}).get('xy'[ax], np.nan)
                if l_d == max(L_OVER_D):
                    sec = free
                row = [far[a_d][ax], free, sec, ours(a_d, l_d)[ax], ross_mayes(a_d, l_d)[ax],
                       strip(a_d)[ax]]
                print(f'| {a_d} | {l_d} | ' + ' | '.join(fmt(v) for v in row) + ' |')
    print('\n#### Ours / 3D far field - 1 (par, perp, par - perp)\n')
    print('| a/D | l/D | par | perp | par - perp |')
    print('|---|---|---|---|---|')
    for a_d in depths:
        p3, q3 = far[a_d]
        for l_d in L_OVER_D:
            p, q = ours(a_d, l_d)
            cells = [p / p3 - 1, q / q3 - 1, (p - q) / (p3 - q3) - 1]
            print(f'| {a_d} | {l_d} | ' + ' | '.join(f'{100 * v:+.1f} %' for v in cells)
                  + ' |')
    print('\n#### Mesh convergence (added compliance x E R^3, par / perp)\n')
    levels = ref['levels']
    head = ' | '.join(f"h_front {lv['h_front_over_r']} R" for lv in levels)
    print(f'| a/D | L/D | {head} | extrapolated (order p) | error estimate |')
    print('|---|---|' + '---|' * (len(levels) + 2))
    for c in ref['cases']:
        cells = [f"{lv['added_x_e_r3']:.4f} / {lv['added_y_e_r3']:.4f} ({lv['dofs']} dofs)"
                 for lv in c['levels']]
        print(f"| {c['a_over_d']} | {c['l_over_d']} | " + ' | '.join(cells)
              + f" | {c['added_x_e_r3']:.4f} ({c['added_x_order']:.2f}) / "
              f"{c['added_y_e_r3']:.4f} ({c['added_y_order']:.2f}) | "
              f"{100 * c['added_x_error_estimate_e_r3'] / c['added_x_e_r3']:.1f} % / "
              f"{100 * c['added_y_error_estimate_e_r3'] / c['added_y_e_r3']:.1f} % |")
    if long_ref:
        print('\n#### Longer segments (free ends) vs L/D = 3\n')
        for c in long_ref['cases']:
            base = far.get(c['a_over_d'])
            print(f"a/D {c['a_over_d']} L/D {c['l_over_d']}: par {c['added_x_e_r3']:.4f} "
                  f"perp {c['added_y_e_r3']:.4f} (L/D 3: {base[0]:.4f} / {base[1]:.4f})")


def plot(ref):
    """Write the comparison plot."""
    far = far_field(ref)
    depths = np.array(sorted(far))
    fine = np.linspace(0.05, 0.5, 46)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
    styles = {0.3: ':', 1.0: '--', 3.0: '-'}
    for ax_i, ax in enumerate(axes):
        ax.plot(depths, [far[a][ax_i] for a in depths], 'ko-', lw=2.5,
                label='3D far field (L/D = 3, extrapolated)')
        for l_d in (0.3, 1.0):
            free = [c[f'added_{"xy"[ax_i]}_e_r3'] for c in ref['cases']
                    if c['l_over_d'] == l_d]
            dep = [c['a_over_d'] for c in ref['cases'] if c['l_over_d'] == l_d]
            ax.plot(dep, free, 'o', color='0.55', ls=styles[l_d], lw=1,
                    label=f'3D free segment L/D = {l_d}')
        for l_d in L_OVER_D:
            rm = [ross_mayes(a, l_d)[ax_i] for a in fine]
            if l_d == 1.0:
                ax.plot(fine, [ours(a, l_d)[ax_i] for a in fine], color='C0', lw=2,
                        ls=(0, (4, 2)), zorder=5, label='ours (any l)')
            rm = np.where(np.array(rm) > 0, rm, np.nan)
            ax.plot(fine, rm, color='C3', ls=styles[l_d], label=f'ROSS Mayes l/D = {l_d}')
        ax.plot(fine, [strip(a)[ax_i] for a in fine], color='C2', lw=2,
                label='strip method (Papadopoulos c55 / full-width c44)')
        ax.set_yscale('log')
        ax.set_xlabel('a/D')
        ax.set_ylabel('added compliance x E R^3')
        ax.set_title(['about the front-parallel axis (opens the crack)',
                      'about the perpendicular axis'][ax_i], fontsize=10)
        ax.grid(True, which='both', alpha=0.3)
        ax.set_ylim(1e-3, 2e2)
    axes[1].legend(fontsize=6.5, loc='lower right', ncol=2)
    fig.tight_layout()
    fig.savefig(PNG, dpi=110)
    print(f'\nwrote {PNG}')


def main():
    """Print the tables and write the plot."""
    ref, long_ref, _ross = load()
    tables(ref, long_ref)
    plot(ref)


if __name__ == '__main__':
    main()
