# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: is a crack in each candidate element detected and located, from the probe harmonics.

For every candidate element (the monitor's, `monitor_candidates`; on the compressor with
config/compressor_monitor.yaml the solid elements 8..48 between the bearings) a crack of
`--depth` is put in the rig and its exact periodic steady state computed by harmonic balance
(`core.rig.harmonic`, the state the simulator starts on and converges to). Its probe
coefficients y_k at the matched localiser's harmonics (2X, 3X) are what a coherent
`--record-s` record estimates; white probe noise of std sigma_p (per probe) gives each
coefficient the variance 2 sigma_p^2 / N (one Hann window over the record's N samples,
`MatchedLocaliser.coef_variance`). With the probes whitened by sigma_p:

- detected: the expected matched statistic |y|^2 / s^2 - lambda_e (the energy the true
  element explains) exceeds the chi-square threshold of the bank (false-alarm rate
  detector.false_alarm_rate per decision, Bonferroni over the elements);
- located (within one element): every rival more than one element away is expected to fit
  worse by the localiser's ambiguity gap, 2 ln(1 / ambiguity_likelihood_ratio) in chi-square
  (`core.monitor.identifiability`, whose noncentralities these are).

Expected values, not Monte Carlo draws: a margin near the threshold is a coin toss. The
record length that would make a crack detectable / locatable follows from the statistics
growing like N: the `needed_s` columns. Noise levels: `--noise-m` absolute [m] and
`--noise-1x` a fraction of each probe's 1X amplitude.

What would make a crack detectable, measured with the same analysis: `--probe-nodes` moves
the three probe pairs; `--static-force-n F --force-node N` adds a constant downward force
(an AMB's or a loading device's static load) at a node: a breathing crack's 2X grows with
the static bending moment at the crack, which the load raises (the observers know the force,
it is an input).

Location error in metres: each noise level's row carries the element the matched fit
prefers noise-free (the smallest noncentrality) and its distance from the crack [m].
`--compare-crack-model ross_mayes` puts ROSS 2.3's breathing Mayes element
(`core.rig.crack_compliance.RossMayesCrack`) in the same rotor too: its probe 2X over ours,
whether it is detected, where the same localiser puts it and how far that is from where it
puts ours (issue 24: the localiser's robustness to the crack model).
"""

import dataclasses
import time

import numpy as np
import scipy.stats

NAME = 'detectability'
DESCRIPTION = ('crack detectability and localisation per element from the harmonic-balance '
               'probe harmonics (default: the compressor, 0.4 cracks, 60 s)')
N_PHASE = 64  # samples per revolution for the steady-state harmonics (exact to order 31)


def add_arguments(parser):
    """Add this benchmark's options to ``parser``."""
    parser.add_argument('--rig-config', default='config/compressor.yaml', help='rig YAML')
    parser.add_argument('--config', default='config/compressor_monitor.yaml',
                        help='monitor YAML')
    parser.add_argument('--candidate-span', default=None, choices=('shaft', 'between_bearings'),
                        help="elements a crack is looked for in (default the monitor's)")
    parser.add_argument('--sample-rate-hz', type=float, default=None,
                        help="probe sample rate [Hz] (default the monitor's)")
    parser.add_argument('--depth', type=float, default=0.4, help='crack depth mu (0.4)')
    parser.add_argument('--record-s', type=float, default=60.0, help='record length [s] (60)')
    parser.add_argument('--noise-m', type=float, default=1e-7,
                        help='probe noise std [m] (1e-7 = 0.1 um)')
    parser.add_argument('--noise-1x', type=float, default=0.01,
                        help="probe noise std as a fraction of the probe's 1X amplitude (0.01)")
    parser.add_argument('--probe-nodes', default=None, metavar='N1,N2,N3',
                        help='put the three probe pairs at these nodes instead')
    parser.add_argument('--static-force-n', type=float, default=0.0,
                        help='constant downward force at --force-node [N] (0)')
    parser.add_argument('--force-node', type=int, default=None,
                        help="node of the static force (default: the rig's exciter)")
    parser.add_argument('--compare-crack-model', default=None, choices=('ross_mayes',),
                        help="also put ROSS's Mayes crack in each element and compare")
    parser.add_argument('--json', default=None, help='also write the table to this JSON file')


def probe_harmonics(model, loads, crack, speed_rad_s, orders, static_force=None, blocks=()):
    """
    Return ({k: (2P,) complex [m]} with y(t) = Re(y_k e^{i k phi}), the (2P,) mean [m]).

    `static_force` (n_dof,) [N]: a constant load added to gravity, or None. `blocks`: other
    angle-dependent losses (`harmonic.rig_steady_state`), e.g. another crack model.
    """
    from rotor_crack_monitor.core.rig.harmonic import rig_steady_state

    extra = None if static_force is None else {0: static_force}
    ss = rig_steady_state(model, loads, crack, speed_rad_s, extra_forcing=extra,
                          blocks=blocks)
    t = np.arange(N_PHASE) / N_PHASE * 2.0 * np.pi / speed_rad_s
    # the gravity/unbalance family only: the exciter's tones are not shaft harmonics
    x = ss.families[0].displacement(t)
    y = x @ model.probe_selection[:, model.lateral_dofs].T            # (N_PHASE, 2P)
    spec = np.fft.fft(y, axis=0) / N_PHASE
    return {k: 2.0 * spec[k] for k in orders}, spec[0].real


def evaluate(matched, y, sigma_p, n_samples, false_alarm_rate, likelihood_ratio):
    """
    Return the expected statistics of one crack's coefficients `y` {k: (2P,)} [-].

    sigma_p (2P,) probe noise std [m]; the probes are whitened by it.
    """
    from rotor_crack_monitor.core.monitor.identifiability import noncentralities

    w = np.hanning(n_samples)
    var = 2.0 * np.sum(w ** 2) / np.sum(w) ** 2   # per unit probe variance
    a = {k: matched.probe_predictions[k] / sigma_p[None, :, None] for k in matched.orders}
    yw = {k: y[k] / sigma_p for k in matched.orders}
    lam = noncentralities(a, yw, var)
    energy = sum(float(np.sum(np.abs(yw[k]) ** 2)) for k in matched.orders) / var
    n_u = next(iter(a.values())).shape[2]
    dof = 2 * n_u * len(matched.orders)
    threshold = float(scipy.stats.chi2.isf(false_alarm_rate / matched.elements.size, dof))
    return lam, energy, threshold, 2.0 * np.log(1.0 / likelihood_ratio)


def _judge(matched, y, element, sigma, n_samples, record_s, false_alarm_rate) -> dict:
    """
    Return one crack's expected detection and location at one noise level.

    statistic / threshold / detected / margin / rival / located (within one element) as the
    module docstring says; located_element, the element the fit prefers noise-free, its
    located_position_m [m] and error_m [m], its distance from the crack; the record lengths
    [s] that would detect / locate it (statistics grow like the record).
    """
    lam, energy, thr, gap = evaluate(matched, y, sigma, n_samples, false_alarm_rate,
                                     matched.settings.ambiguity_likelihood_ratio)
    from rotor_crack_monitor.core.monitor.identifiability import separation_margin

    elements = matched.elements
    i = list(elements).index(element)
    stat = energy - lam[i]
    margin, rival = separation_margin(lam, element, elements=elements)
    best = int(np.argmin(lam))
    return {'statistic': stat, 'threshold': thr, 'detected': bool(stat > thr),
            'margin': margin, 'rival': rival,
            'located': bool(stat > thr and margin > gap),
            'located_element': int(elements[best]),
            'located_position_m': float(matched.positions[best]),
            'error_m': float(abs(matched.positions[best] - matched.positions[i])),
            'detect_needed_s': record_s * thr / stat if stat > 0 else np.inf,
            'locate_needed_s': record_s * gap / margin if margin > 0 else np.inf}


def _print_model_comparison(rows, names):
    """Print ROSS's Mayes crack against ours, per element, and the location shift [mm]."""
    print('  ROSS Mayes crack in the same element (2X ours / ROSS: min..max over the probes;'
          ' at: where the matched fit puts it noise-free; shift: from where it puts ours)')
    print(f'  {"el":>3} {"2X ours/ROSS":>16}'
          + ''.join(f' | {n:>14}: {"T/thr":>8} det {"at":>3} {"shift mm":>8}' for n in names))
    for r in rows:
        ratio = np.array(r['amp_2x_m']) / np.maximum(np.array(r['ross_mayes_amp_2x_m']),
                                                     1e-300)
        line = f'  {r["element"]:>3} {ratio.min():7.3g}..{ratio.max():<8.3g}'
        for n in names:
            o = r[n]['ross_mayes']
            shift = _shift_m(r, n)
            line += (f' | {"":>14}  {o["statistic"] / o["threshold"]:8.3g}  '
                     f'{"y" if o["detected"] else "n"} {o["located_element"]:>3} '
                     f'{1e3 * shift:8.1f}')
        print(line)
    for n in names:
        shift = np.array([_shift_m(r, n) for r in rows])
        moved = [r['element'] for r in rows
                 if r[n]['ross_mayes']['located_element'] != r[n]['located_element']]
        det = sum(r[n]['ross_mayes']['detected'] for r in rows)
        print(f"  {n}: ROSS's crack detected {det}/{len(rows)}; the location moves in "
              f'{len(moved)}/{len(rows)} elements {moved}, by median {1e3 * np.median(shift):.1f}'
              f' mm, max {1e3 * shift.max():.1f} mm')


def _shift_m(row, name) -> float:
    """Distance [m] between where the fit puts ROSS's crack and ours (noise-free)."""
    return abs(row[name]['ross_mayes']['located_position_m']
               - row[name]['located_position_m'])


def run(args):
    """Print one row per candidate element and noise level; return 0."""
    from rotor_crack_monitor.benchmarks import common
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.model.crackable import crackable_elements
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliser
    from rotor_crack_monitor.core.monitor.localise_matched import MatchedLocaliserSettings
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.monitor.settings import monitor_candidates
    from rotor_crack_monitor.core.rig import crack as crack_mod
    from rotor_crack_monitor.core.rig.crack_compliance import RossMayesCrack
    from rotor_crack_monitor.core.rig.loads import AmbExcitation
    from rotor_crack_monitor.core.rig.loads import RigLoads

    common.print_header(NAME, DESCRIPTION)
    started = time.monotonic()
    rig = load_rig(args.rig_config)
    monitor = load_monitor(args.config)
    if args.candidate_span:
        monitor = dataclasses.replace(monitor, candidate_span=args.candidate_span)
    if args.probe_nodes:
        nodes = [int(n) for n in args.probe_nodes.split(',')]
        if len(nodes) != len(rig.probes):
            raise ValueError(f'--probe-nodes: {len(rig.probes)} nodes, got {len(nodes)}')
        rig = dataclasses.replace(rig, probes=tuple(
            dataclasses.replace(pair, node=n) for pair, n in zip(rig.probes, nodes)))
    model = build_model(rig)
    static, node = None, None
    if args.static_force_n:
        node = args.force_node if args.force_node is not None else (
            rig.exciter.node if rig.exciter else None)
        if node is None:
            raise ValueError('--static-force-n needs --force-node (the rig has no exciter)')
        static = -args.static_force_n * model.force_selection(node)[:, 1]
    omega = 2.0 * np.pi * rig.speed_hz
    fs = args.sample_rate_hz or monitor.observer.sample_rate_hz
    n_samples = int(round(args.record_s * fs))
    elements = monitor_candidates(monitor, rig)
    bank = ObserverBank(model, elements, monitor.auxiliary, monitor.observer)
    matched = MatchedLocaliser(model, bank.designs, settings=MatchedLocaliserSettings(),
                               elements=crackable_elements(
                                   rig, monitor.candidate_span))
    loads = RigLoads(model, AmbExcitation())   # the exciter is off: shaft harmonics only
    orders = (1,) + matched.orders
    y1x, sag = probe_harmonics(model, loads, None, omega, (1,), static)
    amp_1x = np.abs(y1x[1])
    print(f'  rig {args.rig_config}: {rig.speed_hz:.2f} Hz, {len(elements)} candidates '
          f'{elements[0]}..{elements[-1]}, record {args.record_s:g} s at {fs:g} Hz, depth '
          f'{args.depth:g}; probes at nodes {[pair.node for pair in rig.probes]}'
          + (f'; static load {args.static_force_n:g} N down at node {node}'
             if static is not None else ''))
    print('  static sag at the probes [um]: ' + ', '.join(f'{1e6 * s:.2f}' for s in sag))
    print('  healthy 1X at the probes [um]: ' + ', '.join(f'{1e6 * a:.3f}' for a in amp_1x))
    levels = {f'{1e6 * args.noise_m:g} um': np.full(rig.n_probes, args.noise_m),
              f'{100 * args.noise_1x:g} % of 1X': args.noise_1x * amp_1x}
    rows = []
    for e in matched.elements:
        crack = crack_mod.crack_stiffness(model, int(e), args.depth)
        y, _ = probe_harmonics(model, loads, crack, omega, orders, static)
        row = {'element': int(e), 'z_m': float(matched.positions[
            list(matched.elements).index(e)]),
               'amp_2x_m': np.abs(y[2]).tolist(), 'amp_3x_m': np.abs(y[3]).tolist()}
        other = None
        if args.compare_crack_model:
            other, _ = probe_harmonics(model, loads, None, omega, orders, static,
                                       blocks=[RossMayesCrack(model, int(e), args.depth)])
            row['ross_mayes_amp_2x_m'] = np.abs(other[2]).tolist()
        for name, sigma in levels.items():
            row[name] = _judge(matched, y, e, sigma, n_samples, args.record_s,
                               monitor.detector.false_alarm_rate)
            if other is not None:
                row[name]['ross_mayes'] = _judge(matched, other, e, sigma, n_samples,
                                                 args.record_s,
                                                 monitor.detector.false_alarm_rate)
        rows.append(row)
    names = list(levels)
    # the 2X amplitude of each pair's first (x) probe [m]
    print(f'  {"el":>3} {"z [m]":>6}'
          + ''.join(f' {"2X " + pair.name:>10.10}' for pair in rig.probes)
          + ''.join(f' | {n:>14}: {"T/thr":>8} {"margin":>8} det loc {"need_s":>8} '
                    f'{"at":>3} {"err mm":>6}' for n in names))
    for r in rows:
        a2 = r['amp_2x_m']
        line = f'  {r["element"]:>3} {r["z_m"]:6.3f}' + ''.join(f' {a:10.2e}' for a in a2[::2])
        for n in names:
            v = r[n]
            need = max(v['detect_needed_s'], v['locate_needed_s'])
            line += (f' | {"":>14}  {v["statistic"] / v["threshold"]:8.3g} '
                     f'{v["margin"]:8.3g}  {"y" if v["detected"] else "n"}   '
                     f'{"y" if v["located"] else "n"} {need:8.3g} '
                     f'{v["located_element"]:>3} {1e3 * v["error_m"]:6.1f}')
        print(line)
    if args.compare_crack_model:
        _print_model_comparison(rows, names)
    # the record at which 95 % of the elements are detected / located: the statistics grow
    # like the record, so it is the 95 % order statistic of the elements' needed lengths
    k95 = int(np.ceil(0.95 * len(rows))) - 1
    for n in names:
        det = [r['element'] for r in rows if r[n]['detected']]
        loc = [r['element'] for r in rows if r[n]['located']]
        need_det = sorted(r[n]['detect_needed_s'] for r in rows)[k95]
        need_loc = sorted(max(r[n]['detect_needed_s'], r[n]['locate_needed_s'])
                          for r in rows)[k95]
        err = np.array([r[n]['error_m'] for r in rows])
        print(f'  {n}: detected {len(det)}/{len(rows)}, located within one element '
              f'{len(loc)}/{len(rows)}; not located: '
              f'{[r["element"] for r in rows if not r[n]["located"]]}; record for 95 % of '
              f'the elements: detected {need_det:.3g} s, located {need_loc:.3g} s; '
              f'noise-free location error median {1e3 * np.median(err):.1f} mm, max '
              f'{1e3 * err.max():.1f} mm')
    print(f'  {time.monotonic() - started:.1f} s wall')
    if args.json:
        # a crack no record length reveals (statistic or margin <= 0): needed_s null
        from rotor_crack_monitor.core import jsonsafe
        jsonsafe.write(args.json, {'rows': rows, 'sag_m': sag, 'amp_1x_m': amp_1x}, indent=1)
    return 0
