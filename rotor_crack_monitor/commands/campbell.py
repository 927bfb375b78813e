# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor campbell``: critical speeds, Campbell diagram and the Fig-6 comparison.

Prints the forward (and backward) critical speeds of the rig, writes ``campbell.png``
(forward and backward whirl branches, the 1X line, the running speed, the critical speeds)
and ``fig6_frf.png`` (receptance from the AMB force to the probes, full model against the
reduced r = 6 model, magnitude and phase, like the paper's Fig 6) into ``--out``.
"""

import math
from pathlib import Path

from rotor_crack_monitor.commands.arguments import output_dir

DEFAULT_OUT = Path('out') / 'campbell'
DEFAULT_SPEEDS_HZ = (0.0, 300.0, 151)
MAX_SPEEDS = 10000  # Campbell grid points: about 10 ms each on the paper rig, so < 2 min
N_MODES = 8  # Campbell branches computed (4 forward/backward pairs)


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('--config', metavar='FILE', default=None,
                        help='rig YAML file (default: the packaged config/rig.yaml)')
    parser.add_argument('--out', metavar='DIR', type=Path, default=DEFAULT_OUT,
                        help=f'output directory for the PNGs (default: {DEFAULT_OUT})')
    parser.add_argument('--json', action='store_true',
                        help='print the results as one JSON object instead of text')
    parser.add_argument('--speeds-hz', nargs=3, metavar=('LO', 'HI', 'N'), default=None,
                        help='Campbell speed grid: LO and HI [Hz], N speeds '
                             f'(default: {DEFAULT_SPEEDS_HZ[0]:g} {DEFAULT_SPEEDS_HZ[1]:g} '
                             f'{DEFAULT_SPEEDS_HZ[2]}, clipped to the bearing tables; '
                             'a rig with speed tables: the whole table)')
    parser.add_argument('--no-plots', action='store_true', help='skip writing the PNGs')


def _speed_grid(values, speed_range_hz=(0.0, math.inf)):
    """
    Validate --speeds-hz LO HI N; return (lo [Hz], hi [Hz], n).

    The default grid is clipped to `speed_range_hz`, the speeds every bearing and seal table
    covers (``RigConfig.speed_range_hz``): outside them the coefficients are not known.
    """
    table_lo, table_hi = speed_range_hz
    if values is None:
        lo, hi, n = DEFAULT_SPEEDS_HZ
        if math.isfinite(table_hi):
            lo, hi = table_lo, table_hi  # the whole table, even if it exceeds the default
        return max(lo, table_lo), hi, n
    lo_s, hi_s, n_s = values
    try:
        lo, hi = float(lo_s), float(hi_s)
        n = int(n_s)
    except ValueError:
        raise ValueError(f'--speeds-hz: expected two numbers and an integer, got {values}') \
            from None
    from rotor_crack_monitor.core.model.config import MAX_ROTOR_SPEED_HZ

    if not 0.0 <= lo < hi <= MAX_ROTOR_SPEED_HZ or not 2 <= n <= MAX_SPEEDS:
        raise ValueError(f'--speeds-hz: need 0 <= LO < HI <= {MAX_ROTOR_SPEED_HZ:g} Hz and '
                         f'2 <= N <= {MAX_SPEEDS} speeds, got {lo} {hi} {n}')
    tol = 1e-9 * max(hi, 1.0)
    if lo < table_lo - tol or hi > table_hi + tol:
        raise ValueError(f'--speeds-hz: {lo:g}..{hi:g} Hz leaves the bearing and seal tables '
                         f'({table_lo:g}..{table_hi:g} Hz)')
    return lo, hi, n


def plot_campbell(path, result, crit, running_speed_hz):
    """Write the Campbell diagram PNG to `path` (forward solid, backward dashed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    s = result.speeds_hz
    fig, ax = plt.subplots(figsize=(8, 6))
    fwd = result.branches('forward')
    bwd = result.branches('backward')
    for j in range(fwd.shape[1]):
        ax.plot(s, fwd[:, j], '-', color='tab:blue', lw=1.6,
                label='forward whirl' if j == 0 else None)
    for j in range(bwd.shape[1]):
        ax.plot(s, bwd[:, j], '--', color='tab:red', lw=1.4,
                label='backward whirl' if j == 0 else None)
    ax.plot(s, s, ':', color='k', lw=1.2, label='1X')
    ax.axvline(running_speed_hz, color='tab:green', lw=1.0,
               label=f'running speed {running_speed_hz:g} Hz')
    for f in crit.forward_hz:
        ax.plot(f, f, 'o', color='tab:blue', ms=7)
        ax.annotate(f'{f:.2f} Hz', (f, f), textcoords='offset points', xytext=(8, -14),
                    color='tab:blue')
    for f in crit.backward_hz:
        ax.plot(f, f, 's', color='tab:red', ms=6, mfc='none')
        ax.annotate(f'{f:.2f} Hz', (f, f), textcoords='offset points', xytext=(-70, 6),
                    color='tab:red')
    top = max(s[-1], 1.1 * max(list(crit.forward_hz) + [1.0]))
    ax.set_xlim(s[0], s[-1])
    ax.set_ylim(0.0, top)
    ax.set_xlabel('spin speed [Hz]')
    ax.set_ylabel('natural frequency [Hz]')
    ax.set_title('Campbell diagram (damped lateral modes)')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper left')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_fig6(path, comparison, n_dof):
    """Write the full vs reduced receptance PNG (paper Fig 6) to `path`."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    f = comparison.freqs_hz
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    n_probes = comparison.full.shape[1]   # 2P
    colours = [f'C{k}' for k in range(n_probes // 2)]   # tab:blue, tab:orange, tab:green, ...
    for col, (inp, name) in enumerate(((0, 'Fx'), (1, 'Fy'))):
        for k, probe in enumerate(range(inp, n_probes, 2)):  # x probes for Fx, y for Fy
            h_full = comparison.full[:, probe, inp]
            h_red = comparison.reduced[:, probe, inp]
            label = f'y{probe + 1}'
            axes[0, col].semilogy(f, np.abs(h_full), '-', color=colours[k],
                                  label=f'{label} full')
            axes[0, col].semilogy(f, np.abs(h_red), '--', color='k', lw=0.9,
                                  label=f'{label} reduced' if k == 0 else None)
            axes[1, col].plot(f, np.degrees(np.angle(h_full)), '-', color=colours[k])
            axes[1, col].plot(f, np.degrees(np.angle(h_red)), '--', color='k', lw=0.9)
        axes[0, col].set_title(f'AMB {name} to probes (r = {comparison.n_modes})')
        axes[0, col].set_ylabel('|H| [m/N]')
        axes[1, col].set_ylabel('phase [deg]')
        axes[1, col].set_xlabel('frequency [Hz]')
        axes[1, col].set_yticks([-180, -90, 0, 90, 180])
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
        axes[0, col].legend(fontsize=8, loc='upper right')
    speed_hz = comparison.speed_rad_s / (2.0 * math.pi)
    fig.suptitle(f'Full ({n_dof} DOF) vs reduced model receptance at {speed_hz:g} Hz spin')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(args):
    """
    Compute the critical speeds and write the plots.

    :param args: parsed ``argparse.Namespace``.
    :return: exit code 0 (bad config or options raise ConfigError/ValueError: exit 2).
    """
    import numpy as np

    from rotor_crack_monitor.core import jsonsafe
    from rotor_crack_monitor.core.model.analysis import campbell
    from rotor_crack_monitor.core.model.analysis import critical_speeds
    from rotor_crack_monitor.core.model.analysis import fig6_comparison
    from rotor_crack_monitor.core.model.analysis import modal_analysis
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig

    config = load_rig(args.config)
    lo, hi, n = _speed_grid(args.speeds_hz, config.speed_range_hz)
    model = build_model(config)
    crit = critical_speeds(model, n_forward=2, n_backward=2)
    running = config.speed_hz
    modes = modal_analysis(model, 2.0 * np.pi * running, 6)
    files = []
    if not args.no_plots:
        output_dir(args.out)
        result = campbell(model, np.linspace(lo, hi, n), n_modes=N_MODES)
        plot_campbell(args.out / 'campbell.png', result, crit, running)
        plot_fig6(args.out / 'fig6_frf.png', fig6_comparison(model), model.n_dof)
        files = [str(args.out / 'campbell.png'), str(args.out / 'fig6_frf.png')]
    if args.json:
        print(jsonsafe.dumps({
            'forward_critical_speeds_hz': [float(f) for f in crit.forward_hz],
            'backward_critical_speeds_hz': [float(f) for f in crit.backward_hz],
            'running_speed_hz': float(running),
            'natural_frequencies_at_running_speed_hz': [
                {'frequency_hz': float(f), 'whirl': w}
                for f, w in zip(modes.natural_frequencies_hz, modes.whirl)],
            'files': files,
        }, indent=2))
        return 0
    print('forward critical speeds:  ' + ', '.join(f'{f:.2f} Hz' for f in crit.forward_hz)
          + ('   (paper: 37.05 Hz, 229.05 Hz)' if args.config is None else ''))
    print('backward critical speeds: ' + ', '.join(f'{f:.2f} Hz' for f in crit.backward_hz))
    print(f'natural frequencies at the running speed {running:g} Hz: '
          + ', '.join(f'{f:.2f} ({w[0].upper()})'
                      for f, w in zip(modes.natural_frequencies_hz, modes.whirl)))
    for path in files:
        print(f'wrote {path}')
    return 0
