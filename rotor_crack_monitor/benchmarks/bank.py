# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the 31-observer bank on simulated rig data at 1 kHz, x real time.

Candidate: `ObserverBank.update` over the record in 100-sample blocks with the default backend
(the modal recursion, `bank.ModalForm`), then the dense compiled recursion and the numpy
reference loop. Baseline, measured in the same run: one `StreamingObserver` per candidate, a
plain per-sample Python loop, timed on a shorter stretch and scaled to the record length.
Target: >= 200x real time (issue 13 aims at 1000x).
"""

import numpy as np

from rotor_crack_monitor.benchmarks import common

NAME = 'bank'
DESCRIPTION = '31-observer bank (14 states each) at 1 kHz, x real time (target >= 200x)'
TARGET_REALTIME = 200.0
AIM_REALTIME = 1000.0   # issue 13's aim on the paper rig (not a pass/fail target)


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--duration', type=float, default=10.0,
                        help='simulated seconds processed per run (10)')
    parser.add_argument('--baseline-duration', type=float, default=0.5,
                        help='seconds processed by the per-observer baseline (0.5)')
    parser.add_argument('--block', type=int, default=100, help='samples per block (100)')
    parser.add_argument('--repeat', type=int, default=9, help='repeats, best counts (9)')


def run(args):
    """Time the bank against the per-observer loop; print x real time; return 0 or 1."""
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.observer import StreamingObserver
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.rig import simulator as rig_mod

    common.print_header(NAME, DESCRIPTION)
    rig_cfg = load_rig()
    model = build_model(rig_cfg)
    monitor = load_monitor()
    sim = rig_mod.load_simulation()
    rec = rig_mod.simulate(rig_cfg, sim.crack, args.duration, sim.waveforms(rig_cfg),
                           sim.settings)
    bank = ObserverBank(model, monitor.candidates, monitor.auxiliary, monitor.observer)
    duration = len(rec) * bank.sample_period_s

    def run_bank(b):
        def f():
            b.reset()
            for block in rec.blocks(args.block):
                b.update(block)
            return b.state
        return f

    cand = common.measure(f'bank ({bank.backend}), {bank.n_candidates} observers',
                          run_bank(bank), args.repeat)
    others = [common.measure(f'bank ({backend})', run_bank(ObserverBank(
        model, monitor.candidates, monitor.auxiliary, monitor.observer, bank.reduced,
        backend=backend)), args.repeat) for backend in ('numba', 'numpy')
        if backend != bank.backend]
    short = rec.samples(0, int(round(args.baseline_duration / bank.sample_period_s)))
    scale = len(rec) / len(short)

    def baseline():
        return [StreamingObserver(model, d).update(short) for d in bank.designs]
    base_raw = common.measure('per-observer Python loop (scaled)', baseline, 1)
    base = common.Timing(base_raw.label, tuple(t * scale for t in base_raw.times_s))
    # same numbers: bank vs per-observer loop on the short stretch
    bank.reset()
    fast = bank.update(short).aux_displacement
    slow = np.column_stack([o.aux_displacement for o in base_raw.result])
    same = bool(np.allclose(fast, slow, rtol=0, atol=1e-9 * np.abs(slow).max()))
    for t in (cand, *others, base):
        common.print_timing(t, f'{duration / t.best_s:8.1f} x real time')
    common.print_ratio(cand, base, target_s=duration / TARGET_REALTIME)
    print(f'  bank equals the per-observer loop: {same}')
    rate = duration / cand.best_s
    print(f"  aim >= {AIM_REALTIME:g}x real time: {'meets' if rate >= AIM_REALTIME else 'misses'} "
          f'({rate:.0f}x)')
    return 0 if duration / cand.best_s >= TARGET_REALTIME and same else 1
