# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the cost of the rig and the bank as the rotor grows, paper rig against compressor.

For each packaged rotor (`paths.PACKAGED_RIGS`: the paper's rig, the baseline of the run;
ROSS's compressor) at its own integration step, sample rate, crack and candidate set (its
simulation and monitor files): the simulated rig and the observer bank in x real time, and
their cost per unit of size, so that the growth is visible:

- rig: ns per lateral DOF per integration step;
- bank: ns per candidate per sample and per observer state per sample.

"Keeps real time live on 2 cores" means rig and bank each need less than one CPU second per
rig second (one core each, as the graph runs them); the margin is printed.
"""

import numpy as np

from rotor_crack_monitor.benchmarks import common

NAME = 'scale'
DESCRIPTION = 'rig and bank cost per DOF and per candidate, paper rig vs compressor'


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--duration', type=float, default=2.0,
                        help='simulated seconds per rotor and run (2)')
    parser.add_argument('--repeat', type=int, default=2, help='repeats (2)')


def _measure_rotor(name: str, args) -> dict:
    """Time the rig and the bank of one packaged rotor; return the rates and unit costs."""
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.monitor.settings import monitor_candidates
    from rotor_crack_monitor.core.rig import simulator as rig_mod
    from rotor_crack_monitor.paths import packaged_rig_files

    rig_file, sim_file, mon_file = packaged_rig_files(name)
    rig = load_rig(rig_file)
    sim_cfg = rig_mod.load_simulation(sim_file)
    monitor = load_monitor(mon_file)
    settings = sim_cfg.settings
    n = int(round(args.duration * settings.sample_rate_hz))

    def fresh_rig():
        sim = rig_mod.RigSimulator(rig, sim_cfg.crack, sim_cfg.waveforms(rig), settings)
        sim.warm_up()
        return sim
    sims = [fresh_rig() for _ in range(args.repeat + 1)]   # + the warm-up call
    rig_t = common.measure(f'{name}: rig dt={settings.integration_step_s:g} s',
                           lambda: sims.pop().advance(n), args.repeat)
    record = rig_t.result
    model = build_model(rig)
    bank = ObserverBank(model, monitor_candidates(monitor, rig), monitor.auxiliary,
                        monitor.observer)
    bank.warm_up()
    block = max(1, int(round(settings.sample_rate_hz / 20.0)))   # 20 messages/s, as live

    def run_bank():
        bank.reset()
        for part in record.blocks(block):
            bank.update(part)
    bank_t = common.measure(f'{name}: bank of {bank.n_candidates}', run_bank, args.repeat)
    n_dof = int(model.lateral_dofs.size)
    steps = n * settings.decimation
    out = {
        'rig_x_real_time': args.duration / rig_t.best_s,
        'bank_x_real_time': args.duration / bank_t.best_s,
        'n_dof': n_dof, 'n_candidates': bank.n_candidates, 'n_states': bank.n_states,
        'sample_rate_hz': settings.sample_rate_hz,
        'rig_ns_per_dof_step': 1e9 * rig_t.best_s / (steps * n_dof),
        'bank_ns_per_candidate_sample': 1e9 * bank_t.best_s / (n * bank.n_candidates),
        'bank_ns_per_state_sample': 1e9 * bank_t.best_s / (n * bank.n_candidates
                                                           * bank.n_states),
    }
    common.print_timing(rig_t, f'{out["rig_x_real_time"]:.1f}x real time, '
                               f'{out["rig_ns_per_dof_step"]:.2f} ns per DOF-step '
                               f'({n_dof} lateral DOFs)')
    common.print_timing(bank_t, f'{out["bank_x_real_time"]:.1f}x real time, '
                                f'{out["bank_ns_per_candidate_sample"]:.0f} ns per '
                                f'candidate-sample, {out["bank_ns_per_state_sample"]:.1f} ns '
                                f'per state-sample ({bank.n_states} states, '
                                f'{settings.sample_rate_hz:g} Hz)')
    return out


def run(args):
    """Measure every packaged rotor; print unit costs relative to the paper rig's."""
    common.print_header(NAME, DESCRIPTION)
    from rotor_crack_monitor.paths import PACKAGED_RIGS

    results = {name: _measure_rotor(name, args) for name in PACKAGED_RIGS}
    base = results['paper']
    ok = True
    for name, r in results.items():
        live = min(r['rig_x_real_time'], r['bank_x_real_time'])
        ok &= live >= 1.0
        print(f'  {name}: {r["n_dof"] / base["n_dof"]:.2f}x the DOFs, rig cost per DOF-step '
              f'{r["rig_ns_per_dof_step"] / base["rig_ns_per_dof_step"]:.2f}x the paper '
              f"rig's; bank cost per candidate-sample "
              f'{r["bank_ns_per_candidate_sample"] / base["bank_ns_per_candidate_sample"]:.2f}x;'
              f' live on 2 cores (one each): {"keeps" if live >= 1.0 else "MISSES"} real time '
              f'with {np.round(live, 1)}x')
    return 0 if ok else 1
