# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: build the rig model and compute a 100-speed Campbell diagram.

Candidate: `build_model` + `analysis.campbell` (lateral DOFs only, shift-invert ARPACK for the
lowest modes, whirl from the orbit). Baseline, measured in the same run: the naive approach,
a dense `numpy.linalg.eig` of the full 384-state matrix at every speed. Target: under 3 s on
one core (run with OPENBLAS_NUM_THREADS=1).
"""

import numpy as np

from rotor_crack_monitor.benchmarks import common

NAME = 'campbell'
DESCRIPTION = 'build the rig model + 100-speed Campbell diagram (target < 3 s, one core)'
TARGET_S = 3.0


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--config', default=None, help='rig YAML (default: config/rig.yaml)')
    parser.add_argument('--speeds', type=int, default=100, help='number of speeds (100)')
    parser.add_argument('--max-speed-hz', type=float, default=300.0,
                        help='highest speed [Hz] (300)')
    parser.add_argument('--modes', type=int, default=8, help='modes per speed (8)')
    parser.add_argument('--repeat', type=int, default=3, help='repeats of the candidate (3)')
    parser.add_argument('--baseline-repeat', type=int, default=1,
                        help='repeats of the baseline (1; it is the slow one)')


def naive_campbell(model, speeds_hz, n_modes):
    """Baseline: dense eig of the full (2 n_dof)-state matrix per speed; (n_speeds, n_modes) Hz."""
    n = model.n_dof
    m_inv_k = np.linalg.solve(model.mass, model.stiffness)
    m_inv = np.linalg.inv(model.mass)
    out = np.empty((len(speeds_hz), n_modes))
    for i, f in enumerate(speeds_hz):
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -m_inv_k
        a[n:, n:] = -m_inv @ model.damping_at(2.0 * np.pi * f)
        s, _vec = np.linalg.eig(a)  # vectors too: the whirl needs them, as in the candidate
        w = np.sort(s.imag[s.imag > 1e-3 * 2.0 * np.pi])  # drop the rigid axial/torsion modes
        out[i] = w[:n_modes] / (2.0 * np.pi)
    return out


def run(args):
    """Run the benchmark; print times, the speed-up and the agreement of the two."""
    from rotor_crack_monitor.core.model.analysis import campbell
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig

    if args.speeds < 2 or args.modes < 1 or args.max_speed_hz <= 0:
        raise ValueError('need --speeds >= 2, --modes >= 1 and --max-speed-hz > 0')
    common.print_header(NAME, DESCRIPTION)
    speeds = np.linspace(0.0, args.max_speed_hz, args.speeds)
    config = load_rig(args.config)

    def candidate():
        model = build_model(config)
        return campbell(model, speeds, n_modes=args.modes)

    def baseline():
        model = build_model(config)
        return naive_campbell(model, speeds, args.modes)

    fast = common.measure(f'model + campbell ({args.speeds} speeds)', candidate, args.repeat)
    slow = common.measure('model + dense eig of 384 states', baseline, args.baseline_repeat,
                          warmup=False)
    common.print_timing(fast)
    common.print_timing(slow)
    common.print_ratio(fast, slow, TARGET_S)
    diff = np.nanmax(np.abs(fast.result.frequencies_hz / slow.result - 1.0))
    print(f'  largest relative difference of the {args.modes} lowest frequencies: {diff:.1e}')
    return 0
