# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Plot the `plant` preset's slow processes over 8 hours: docs/nuisances_plant.png.

Run from the repository (the project's venv)::

    PYTHONPATH=. .venv/bin/python scripts/plot_plant_nuisances.py [--seed N] [--out FILE]

The processes alone, from the classes the rig uses (`core/rig/nuisances.py`), evaluated at
1 Hz (the load's knots every `update_period_s`, the same C1 spline as in the rig at 1 kHz):
the speed from the load (slip law), the misalignment force factor, each probe's gain drift
and the thermal bow's growth. No rotor is integrated.
"""

import argparse
import dataclasses

import numpy as np

from rotor_crack_monitor.core.rig import nuisances as nz


def main(argv=None):
    """Draw the processes of one plant run and write the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seed', type=int, default=1, help='nuisance seed of the run')
    parser.add_argument('--machine-seed', type=int, default=11, help='machine seed')
    parser.add_argument('--hours', type=float, default=8.0, help='time span [h]')
    parser.add_argument('--out', default='docs/nuisances_plant.png', help='figure file')
    args = parser.parse_args(argv)
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    plant = dataclasses.replace(nz.preset('plant'), seed=args.seed,
                                machine_seed=args.machine_seed)
    fs = 1.0   # [Hz]
    n = int(args.hours * 3600.0 * fs)
    t = np.arange(n) / fs
    load = plant.load
    knots = nz.UniformKnots(load.half_range, nz.streams(plant.seed)[nz.STREAM_LOAD])
    d_load = nz.KnottedProcess(knots, int(round(load.update_period_s * fs))).values(0, n)[:, 0]
    gains = nz.ProbeNuisances(plant, 1000.0)
    rel_gain = gains.gains(t) / gains.sensitivity - 1.0
    hours = t / 3600.0
    fig, axes = plt.subplots(4, 1, figsize=(8.0, 8.0), sharex=True)
    axes[0].plot(hours, 100.0 * (load.speed_factor(d_load) - 1.0), lw=0.6)
    axes[0].set_ylabel('speed change [%]')
    axes[0].set_title(f'plant preset, run seed {plant.seed}, machine seed '
                      f'{plant.machine_seed}: the slow processes', fontsize=10)
    axes[1].plot(hours, load.misalignment_factor(d_load), lw=0.6, color='tab:green')
    axes[1].set_ylabel('misalignment\nforce factor [-]')
    axes[2].plot(hours, 100.0 * rel_gain, lw=0.8)
    axes[2].set_ylabel('probe gain\nchange [%]')
    axes[3].plot(hours, 100.0 * plant.thermal_bow.relative_force
                 * plant.thermal_bow.growth(t), color='tab:red')
    axes[3].set_ylabel('bow force / unbalance\nforce [%]')
    axes[3].set_xlabel('time since start-up [h]')
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
