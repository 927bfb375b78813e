# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: simulated seconds per wall second of the paper's rig with a 40 % crack.

Candidate: `RigSimulator.advance` (banded LU + Woodbury crack update in one compiled loop) at
the chosen step (config/simulation.yaml, 1e-4 s) and at 2e-4 s. Baseline, measured in the
same run: the straightforward Newmark step with a dense re-solve of the effective matrix
A - E dK8 E' every step (`integrate.DenseNewmark`, numpy), on a shorter stretch and scaled.
The two are also compared sample for sample. Target: >= 10x real time at 1e-4 s (aim 50x).

Run-up: the same rig with the speed profile ramp:20:50:DURATION (through the 37.1 Hz
critical; the gyroscopic term follows the speed, `core/rig/speed_profile.py`), each repeat a
fresh simulator from t = 0, reported as real-time factor and as its ratio to the
constant-speed case of the same run (the machine's load cancels in the ratio). Target: >= 10x
real time through the run-up too.
"""

import numpy as np

from rotor_crack_monitor.benchmarks import common

NAME = 'simulate'
DESCRIPTION = 'simulated s per wall s, paper rig, 40 % crack in element 16 (target >= 10x)'
TARGET_REALTIME = 10.0


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--duration', type=float, default=5.0,
                        help='simulated seconds per candidate run (5)')
    parser.add_argument('--baseline-steps', type=int, default=2000,
                        help='dense-baseline steps timed (2000)')
    parser.add_argument('--repeat', type=int, default=5, help='repeats, best counts (5)')


def _baseline(sim, n_steps):
    """Dense Newmark on the simulator's lateral system from its current state; (n, 2P) probes."""
    from rotor_crack_monitor.core.rig import integrate

    dn = integrate.DenseNewmark(sim._mass, sim._damping, sim._stiffness, sim.step_s,
                                sim.integrator.stiffness_at)
    q, v = sim.q.copy(), sim.v.copy()
    t0 = sim.time_s
    sel = np.zeros((q.size, sim._point_index.size))
    sel[sim._point_index, np.arange(sim._point_index.size)] = 1.0

    def force(t):
        phi = sim.shaft_angle([t])
        point = sim.loads.point_loads(sim.loads.unbalance(phi, sim.speed_rad_s),
                                      sim.loads.amb_force([t]))
        return sim._gravity + sel @ point[0]

    a = integrate.consistent_acceleration(sim._mass, sim._damping,
                                          sim.integrator.stiffness_at(sim.shaft_angle(t0)),
                                          q, v, force(t0))
    out = np.zeros((n_steps, sim.rig.n_probes))
    for n in range(n_steps):
        out[n] = sim._read_probes(q[sim._probe_index][None, :])[0]
        t = t0 + (n + 1) * sim.step_s
        q, v, a = dn.step(q, v, a, float(sim.shaft_angle(t)), force(t))
    return out


def run(args):
    """Run the benchmark; print the real-time factors and the ratio to the baseline."""
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.rig import simulator as rig

    common.print_header(NAME, DESCRIPTION)
    rig_cfg = load_rig()
    sim_cfg = rig.load_simulation()
    crack = rig.CrackSpec(element=16, depth=0.4)
    results = {}
    for dt in sorted({sim_cfg.settings.integration_step_s, 1e-4, 2e-4}):
        settings = rig.SimulationSettings(integration_step_s=dt, sample_rate_hz=1000.0)
        sim = rig.RigSimulator(rig_cfg, crack, sim_cfg.waveforms(rig_cfg), settings)
        sim.advance(10)  # compile (cached) and warm up
        n = int(round(args.duration * 1000.0))
        t = common.measure(f'RigSimulator dt={dt:g} s, {args.duration:g} s',
                           lambda sim=sim, n=n: sim.advance(n), repeat=args.repeat,
                           warmup=False)
        results[dt] = args.duration / t.best_s
        common.print_timing(t, f'{results[dt]:.1f}x real time')

    settings = rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=1e4)
    sim = rig.RigSimulator(rig_cfg, crack, sim_cfg.waveforms(rig_cfg), settings)
    fast_sim = rig.RigSimulator(rig_cfg, crack, sim_cfg.waveforms(rig_cfg), settings)
    steps = args.baseline_steps
    base = common.measure(f'dense Newmark dt=1e-4 s, {steps} steps',
                          lambda: _baseline(sim, steps), repeat=1, warmup=False)
    base_rt = steps * 1e-4 / base.best_s
    common.print_timing(base, f'{base_rt:.2f}x real time')
    fast = fast_sim.advance(steps).probes_m
    diff = np.max(np.abs(fast - base.result)) / np.max(np.ptp(base.result, axis=0))
    print(f'  candidate vs dense baseline, max |diff| / p-p: {diff:.1e}')
    ratio = results[1e-4] / base_rt
    print(f'  speed-up vs baseline at dt=1e-4 s: {ratio:.0f}x')
    verdict = 'meets' if results[1e-4] >= TARGET_REALTIME else 'MISSES'
    print(f'  target >= {TARGET_REALTIME:g}x real time at 1e-4 s: {verdict} '
          f'({results[1e-4]:.1f}x; aim 50x)')
    run_up = _run_up(rig_cfg, crack, sim_cfg.waveforms(rig_cfg), args)
    ratio = run_up / results[1e-4]
    verdict = 'meets' if run_up >= TARGET_REALTIME else 'MISSES'
    print(f'  run-up 20 -> 50 Hz at dt=1e-4 s: {run_up:.1f}x real time, {ratio:.2f} of the '
          f'constant-speed case; target >= {TARGET_REALTIME:g}x: {verdict}')
    return 0


def _run_up(rig_cfg, crack, amb, args) -> float:
    """Time the run-up ramp:20:50:duration from t = 0 (a fresh simulator per repeat)."""
    from rotor_crack_monitor.core.rig import simulator as rig

    settings = rig.SimulationSettings(integration_step_s=1e-4, sample_rate_hz=1000.0)
    spec = f'ramp:20:50:{args.duration:g}'
    sims = []
    for _ in range(args.repeat):
        sim = rig.RigSimulator(rig_cfg, crack, amb, settings, speed_profile=spec)
        sim.warm_up()
        sims.append(sim)
    n = int(round(args.duration * 1000.0))
    t = common.measure(f'run-up {spec}, {args.duration:g} s', lambda: sims.pop().advance(n),
                       repeat=args.repeat, warmup=False)
    speed = args.duration / t.best_s
    common.print_timing(t, f'{speed:.1f}x real time')
    return speed
