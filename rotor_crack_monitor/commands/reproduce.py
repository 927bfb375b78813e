# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
``rotor-crack-monitor reproduce --out DIR``: analogs of the paper's Figures 6-17.

Writes fig06..fig17 PNG files, one CSV per figure with the numbers behind it, and
``summary.md`` comparing them with what the paper reports. Two rig simulations (healthy and
a 40 % crack in element 16, config/simulation.yaml otherwise) serve every observer figure;
a few more cracks along the span feed the localisation table.
"""

import dataclasses
import pathlib

import numpy as np

from rotor_crack_monitor.commands.arguments import number
from rotor_crack_monitor.commands.arguments import output_dir

#: Memory per simulated second [B/s]: every record and the bank's outputs over it are held,
#: measured 311 MB at 3 s and 374 MB at 12 s of --duration.
BYTES_PER_S = 7e6
#: Longest --duration [s]: about 1 GB of memory; the figures need a few seconds.
MAX_DURATION_S = 120.0
# (ma [kg], ka [N/m], kfy = kfx [N/m], q) of the paper's Figs 8-13
PARAMETER_SETS = ((1.0, 1.0, 1e-3, 16), (1.0, 1.0, 1.0, 16), (1.0, 5.12e4, 1e-3, 16),
                  (1.0, 5.12e4, 1.0, 16), (1.0, 5.12e4, 1.0, 12), (1.0, 5.12e4, 1.0, 5))
LOCALISATION_CRACKS = (5, 8, 12, 16, 20, 25)


def add_arguments(parser):
    """Add this subcommand's options to ``parser``."""
    parser.add_argument('--out', required=True, metavar='DIR', help='output directory')
    parser.add_argument('--duration', type=number('s', above=0.0), default=3.0, metavar='S',
                        help='simulated seconds per run, settle time included (3.0; at least '
                             'settle_s + window_s of the monitor config, at most '
                             f'{MAX_DURATION_S:g})')
    parser.add_argument('--monitor-config', metavar='YAML', default=None,
                        help='monitor configuration (default config/monitor.yaml)')


def _write_csv(path, header, rows):
    with open(path, 'w') as fh:
        fh.write(','.join(header) + '\n')
        for row in rows:
            fh.write(','.join(f'{v:.6g}' if isinstance(v, float) else str(v) for v in row)
                     + '\n')


def _ratio(a, b):
    return float(a / b) if b != 0 else float('inf')


def aux_run(model, reduced, record, aux, settings, node):
    """x_hat_a, v_hat_a (n,) of one observer at `node` over `record`."""
    from rotor_crack_monitor.core.monitor.observer import design_observer
    from rotor_crack_monitor.core.monitor.observer import StreamingObserver
    d = design_observer(model, reduced, node, aux, settings)
    out = StreamingObserver(model, d).update(record)
    return out.aux_displacement, out.aux_velocity


def compute(out_dir, duration_s=3.0, monitor=None, make_plots=True, crack_positions=None):
    """
    Run every analysis, write the figures and tables into out_dir; return the results dict.

    Keys: 'sets' (list of dicts per parameter set: healthy/cracked indicators and ratios),
    'bank' (per-candidate indicators, located element), 'spectrum' (1X..4X amplitudes of
    x_hat_a healthy/cracked at q = 16), 'localisation' (crack element -> top element).
    """
    from rotor_crack_monitor.core.model import analysis
    from rotor_crack_monitor.core.model.assembly import build_model
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.model.reduction import reduce_model
    from rotor_crack_monitor.core.monitor.bank import ObserverBank
    from rotor_crack_monitor.core.monitor.indicators import amplitude_spectrum
    from rotor_crack_monitor.core.monitor.indicators import window_indicators
    from rotor_crack_monitor.core.monitor.localise import PaperLocaliser
    from rotor_crack_monitor.core.monitor.observer import AuxiliaryParams
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.core.rig import simulator as rig_mod
    from rotor_crack_monitor.progress import progress

    monitor = load_monitor() if monitor is None else monitor
    shortest = monitor.indicators.settle_s + monitor.indicators.window_s
    if not duration_s >= shortest:
        raise ValueError(f'--duration {duration_s:g} s: shorter than one settled window '
                         f'(settle_s + window_s = {shortest:g} s of the monitor config)')
    if not duration_s <= MAX_DURATION_S:
        raise ValueError(f'--duration {duration_s:g} s: would hold about '
                         f'{BYTES_PER_S * duration_s / 1e9:.3g} GB in memory '
                         f'({BYTES_PER_S / 1e6:g} MB per simulated second); at most '
                         f'{MAX_DURATION_S:g} s')
    out_dir = output_dir(out_dir)
    rig_cfg = load_rig()
    model = build_model(rig_cfg)
    reduced = reduce_model(model, monitor.observer.n_modes)
    sim = rig_mod.load_simulation()
    settle = monitor.indicators.settle_s
    records = {
        'healthy': rig_mod.simulate(rig_cfg, dataclasses.replace(sim.crack, depth=0.0),
                                    duration_s, sim.waveforms(rig_cfg), sim.settings),
        'cracked': rig_mod.simulate(rig_cfg, dataclasses.replace(sim.crack, element=16,
                                                                 depth=0.4),
                                    duration_s, sim.waveforms(rig_cfg), sim.settings),
    }
    t = records['healthy'].t_s
    keep = t >= t[0] + settle - 1e-9
    dt = records['healthy'].sample_period_s
    results = {}
    plt = None
    if make_plots:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

    # Fig 6: reduced vs full receptance AMB -> probes
    fig6 = analysis.fig6_comparison(model, reduced)
    rows = [(float(f), float(abs(fig6.full[i, 2, 0])), float(abs(fig6.reduced[i, 2, 0])),
             float(abs(fig6.full[i, 0, 0])), float(abs(fig6.reduced[i, 0, 0])))
            for i, f in enumerate(fig6.freqs_hz)]
    _write_csv(out_dir / 'fig06_frf.csv', ['freq_hz', 'full_y3_fx_m_per_n',
                                           'reduced_y3_fx_m_per_n', 'full_y1_fx_m_per_n',
                                           'reduced_y1_fx_m_per_n'], rows)
    if plt:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.semilogy(fig6.freqs_hz, np.abs(fig6.full[:, 2, 0]), label='full, y3 / Fx')
        ax.semilogy(fig6.freqs_hz, np.abs(fig6.reduced[:, 2, 0]), '--',
                    label=f'reduced r={fig6.n_modes}, y3 / Fx')
        ax.semilogy(fig6.freqs_hz, np.abs(fig6.full[:, 0, 0]), label='full, y1 / Fx')
        ax.semilogy(fig6.freqs_hz, np.abs(fig6.reduced[:, 0, 0]), '--', label='reduced, y1 / Fx')
        ax.set_xlabel('frequency [Hz]')
        ax.set_ylabel('receptance [m/N]')
        ax.legend()
        ax.set_title('Fig 6 analog: full vs reduced model')
        fig.savefig(out_dir / 'fig06_frf.png', dpi=100)
        plt.close(fig)

    # Fig 7: Campbell diagram
    speeds = np.linspace(0.0, 100.0, 21)
    camp = analysis.campbell(model, speeds, n_modes=8)
    crit = analysis.critical_speeds(model)
    _write_csv(out_dir / 'fig07_campbell.csv',
               ['speed_hz'] + [f'mode{j + 1}_hz' for j in range(camp.frequencies_hz.shape[1])],
               [(float(s),) + tuple(float(v) for v in row)
                for s, row in zip(speeds, camp.frequencies_hz)])
    results['critical_speeds'] = crit
    if plt:
        fig, ax = plt.subplots(figsize=(6, 4))
        for whirl, style in (('forward', '-'), ('backward', '--')):
            br = camp.branches(whirl)
            for j in range(min(3, br.shape[1])):
                ax.plot(speeds, br[:, j], style, color=f'C{j}',
                        label=f'{whirl} {j + 1}' if j < 3 else None)
        ax.plot(speeds, speeds, 'k:', label='1X')
        ax.set_ylim(0, 450)
        ax.set_xlabel('spin speed [Hz]')
        ax.set_ylabel('natural frequency [Hz]')
        ax.set_title('Fig 7 analog: Campbell diagram')
        ax.legend(fontsize=7)
        fig.savefig(out_dir / 'fig07_campbell.png', dpi=100)
        plt.close(fig)

    # Figs 8-13: one observer per parameter set, healthy vs cracked
    sets = []
    for i, (ma, ka, kf, q) in enumerate(progress(PARAMETER_SETS, 'reproduce: Figs 8-13')):
        aux = AuxiliaryParams(ma, ka, 0.0, kf, kf)
        runs = {k: aux_run(model, reduced, rec, aux, monitor.observer, q)
                for k, rec in records.items()}
        ind = {k: window_indicators(t[keep], x[keep], v[keep],
                                    records[k].shaft_angle_rad[keep],
                                    records[k].shaft_speed_rad_s[keep])
               for k, (x, v) in runs.items()}
        entry = {'fig': 8 + i, 'ma_kg': ma, 'ka_n_per_m': ka, 'kf_n_per_m': kf, 'q': q}
        for name in ('abs_mean_x', 'std_x', 'abs_mean_v', 'std_v'):
            h = float(getattr(ind['healthy'], name)[0])
            c = float(getattr(ind['cracked'], name)[0])
            entry[f'{name}_healthy'] = h
            entry[f'{name}_cracked'] = c
            entry[f'{name}_ratio'] = _ratio(c, h)
        crack_h = {k: float(np.sqrt(np.sum(np.abs(ind[k].harmonics_x[0, 1:4]) ** 2)))
                   for k in ind}
        entry['harm234_x_healthy'] = crack_h['healthy']
        entry['harm234_x_cracked'] = crack_h['cracked']
        entry['harm234_x_ratio'] = _ratio(crack_h['cracked'], crack_h['healthy'])
        sets.append(entry)
        _write_csv(out_dir / f'fig{8 + i:02d}_indicators.csv',
                   ['t_s', 'xa_healthy', 'xa_cracked', 'va_healthy', 'va_cracked'],
                   [(float(t[k]), float(runs['healthy'][0][k]), float(runs['cracked'][0][k]),
                     float(runs['healthy'][1][k]), float(runs['cracked'][1][k]))
                    for k in range(0, t.size, 5)])
        if plt:
            fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            for ax, j, lab in ((axes[0], 0, 'x_hat_a [m]'), (axes[1], 1, 'v_hat_a [m/s]')):
                ax.plot(t, runs['healthy'][j], '-', lw=0.8, label='no crack')
                ax.plot(t, runs['cracked'][j], '--', lw=0.8, label='40 % crack')
                ax.set_ylabel(lab)
                ax.legend(fontsize=7)
            axes[1].set_xlabel('t [s]')
            axes[0].set_title(f'Fig {8 + i} analog: ma={ma:g}, ka={ka:g}, kf={kf:g}, q={q}')
            fig.savefig(out_dir / f'fig{8 + i:02d}_indicators.png', dpi=100)
            plt.close(fig)
    results['sets'] = sets
    keys = list(sets[0])
    _write_csv(out_dir / 'fig08_13_table.csv', keys, [[s[k] for k in keys] for s in sets])

    # Figs 14-15: the bank over all candidates, ma = 1, ka = 5.12e4, kf = 1
    aux_loc = AuxiliaryParams(1.0, 5.12e4, 0.0, 1.0, 1.0)
    bank = ObserverBank(model, monitor.candidates, aux_loc, monitor.observer, reduced)
    loc = PaperLocaliser(bank.candidates, model.node_positions_m, monitor.localiser)
    bank_ind = {}
    for k, rec in records.items():
        bank.reset()
        out = bank.update(rec)
        bank_ind[k] = window_indicators(t[keep], out.aux_displacement[keep],
                                        out.aux_velocity[keep], out.shaft_angle_rad[keep],
                                        out.shaft_speed_rad_s[keep])
    located = loc.locate(bank_ind['cracked'], True)
    results['bank'] = {'candidates': bank.candidates.tolist(),
                       'healthy': bank_ind['healthy'].as_dict(),
                       'cracked': bank_ind['cracked'].as_dict(),
                       'location': located.as_dict()}
    _write_csv(out_dir / 'fig14_15_bank.csv',
               ['q', 'abs_mean_x_healthy', 'abs_mean_x_cracked', 'std_x_healthy', 'std_x_cracked',
                'abs_mean_v_healthy', 'abs_mean_v_cracked', 'std_v_healthy', 'std_v_cracked',
                'score'],
               [(int(q), float(bank_ind['healthy'].abs_mean_x[j]),
                 float(bank_ind['cracked'].abs_mean_x[j]), float(bank_ind['healthy'].std_x[j]),
                 float(bank_ind['cracked'].std_x[j]), float(bank_ind['healthy'].abs_mean_v[j]),
                 float(bank_ind['cracked'].abs_mean_v[j]), float(bank_ind['healthy'].std_v[j]),
                 float(bank_ind['cracked'].std_v[j]), float(located.scores[j]))
                for j, q in enumerate(bank.candidates)])
    if plt:
        for fig_no, var in ((14, 'x'), (15, 'v')):
            fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            for ax, stat in ((axes[0], 'abs_mean'), (axes[1], 'std')):
                w = 0.4
                ax.bar(bank.candidates - w / 2, getattr(bank_ind['healthy'], f'{stat}_{var}'),
                       w, label='no crack')
                ax.bar(bank.candidates + w / 2, getattr(bank_ind['cracked'], f'{stat}_{var}'),
                       w, label='40 % crack, element 16')
                ax.set_ylabel(f'{stat} {var}_hat_a')
                ax.legend(fontsize=7)
            axes[1].set_xlabel('candidate q')
            axes[0].set_title(f'Fig {fig_no} analog (paper localiser top: '
                              f'{located.top_element})')
            fig.savefig(out_dir / f'fig{fig_no}_bank_{var}.png', dpi=100)
            plt.close(fig)

    # Figs 16-17: x_hat_a at q = 16 (set of Fig 11), time response and spectrum
    aux11 = AuxiliaryParams(1.0, 5.12e4, 0.0, 1.0, 1.0)
    spec = {}
    for k, rec in records.items():
        x, _v = aux_run(model, reduced, rec, aux11, monitor.observer, 16)
        xi = window_indicators(t[keep], x[keep], x[keep], rec.shaft_angle_rad[keep],
                               rec.shaft_speed_rad_s[keep])
        freqs, amp = amplitude_spectrum(x[keep], dt)
        spec[k] = {'x': x, 'amp': amp, 'harm': np.abs(xi.harmonics_x[0])}
    h1 = spec['healthy']['harm'][0]
    results['spectrum'] = {
        'healthy_m': spec['healthy']['harm'].tolist(),
        'cracked_m': spec['cracked']['harm'].tolist(),
        'healthy_db_below_1x': [float(20 * np.log10(h1 / a)) for a in spec['healthy']['harm'][1:]],
        'cracked_db_above_healthy': [float(20 * np.log10(c / h)) for c, h in zip(
            spec['cracked']['harm'][1:], spec['healthy']['harm'][1:])]}
    _write_csv(out_dir / 'fig16_17_harmonics.csv', ['order', 'healthy_m', 'cracked_m'],
               [(k + 1, float(spec['healthy']['harm'][k]), float(spec['cracked']['harm'][k]))
                for k in range(4)])
    if plt:
        for fig_no, k in ((16, 'healthy'), (17, 'cracked')):
            fig, axes = plt.subplots(2, 1, figsize=(7, 5))
            seg = keep & (t < t[0] + settle + 0.3)
            axes[0].plot(t[seg], spec[k]['x'][seg])
            axes[0].set_xlabel('t [s]')
            axes[0].set_ylabel('x_hat_a [m]')
            axes[1].semilogy(freqs, np.maximum(spec[k]['amp'], 1e-16))
            axes[1].set_xlim(0, 150)
            axes[1].set_xlabel('frequency [Hz]')
            axes[1].set_ylabel('amplitude [m]')
            axes[0].set_title(f'Fig {fig_no} analog: x_hat_a, q = 16, {k}')
            fig.tight_layout()
            fig.savefig(out_dir / f'fig{fig_no}_xa_{k}.png', dpi=100)
            plt.close(fig)

    # localisation along the span (the known risk)
    loc_rows = []
    cracks = LOCALISATION_CRACKS if crack_positions is None else crack_positions
    for el in progress(cracks, 'reproduce: localisation', unit='cracks'):
        if el == 16:
            rec = records['cracked']
        else:
            rec = rig_mod.simulate(rig_cfg, dataclasses.replace(sim.crack, element=el,
                                                                depth=0.4),
                                   duration_s, sim.waveforms(rig_cfg), sim.settings)
        bank.reset()
        out = bank.update(rec)
        bi = window_indicators(t[keep], out.aux_displacement[keep], out.aux_velocity[keep],
                               out.shaft_angle_rad[keep], out.shaft_speed_rad_s[keep])
        lc = loc.locate(bi, True)
        loc_rows.append((el, lc.top_element, float(lc.confidence)))
    results['localisation'] = loc_rows
    _write_csv(out_dir / 'localisation.csv', ['crack_element', 'paper_localiser_top',
                                              'confidence'], loc_rows)
    _write_summary(out_dir / 'summary.md', results, monitor)
    return results


def _write_summary(path, res, monitor):
    crit = res['critical_speeds']
    lines = ['# Reproduction of Kulesza & Sawicki (2011), Figures 6-17', '',
             f'Observer gain design: `{monitor.observer.gain_design}`, '
             f'r = {monitor.observer.n_modes}, hold `{monitor.observer.hold}`, window after '
             f'{monitor.indicators.settle_s:g} s settling. Simulated rig: config/rig.yaml '
             'and config/simulation.yaml (crack 40 %, element 16, for "cracked").', '',
             '## Figs 6-7', '',
             f'Critical speeds (forward): {", ".join(f"{v:.2f}" for v in np.ravel(crit[0]))} '
             'Hz; paper 37.05 and 229.05 Hz. Fig 6 table: fig06_frf.csv.', '',
             '## Figs 8-13: cracked / healthy ratio of each indicator', '',
             '| fig | ma | ka | kf | q | abs mean x | std x | abs mean v | std v | 2X-4X of x |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for s in res['sets']:
        lines.append(f"| {s['fig']} | {s['ma_kg']:g} | {s['ka_n_per_m']:g} | "
                     f"{s['kf_n_per_m']:g} | {s['q']} | {s['abs_mean_x_ratio']:.3g} | "
                     f"{s['std_x_ratio']:.3g} | {s['abs_mean_v_ratio']:.3g} | "
                     f"{s['std_v_ratio']:.3g} | {s['harm234_x_ratio']:.3g} |")
    lines += ['', 'Paper: "in almost every case crack indicators ... generate a very clear '
              'evidence of crack existence"; values for the cracked rotor "significantly higher" '
              'than the "very low values" without crack (no numbers given).', '',
              '## Figs 14-15: the bank (ma = 1, ka = 5.12e4, kf = 1)', '',
              f"Paper's localiser (largest |mean| / std of x_hat_a) for the crack in element "
              f"16: top candidate {res['bank']['location']['top_element']} (paper: 17), "
              f"confidence {res['bank']['location']['confidence']:.2f}. Table: "
              'fig14_15_bank.csv.', '',
              '| crack element | paper localiser top | confidence |', '|---|---|---|']
    lines += [f'| {a} | {b} | {c:.2f} |' for a, b, c in res['localisation']]
    sp = res['spectrum']
    lines += ['', '## Figs 16-17: harmonics of x_hat_a at q = 16', '',
              '| order | healthy [m] | cracked [m] | healthy dB below 1X | cracked dB above '
              'healthy |', '|---|---|---|---|---|']
    for k in range(4):
        below = '' if k == 0 else f"{sp['healthy_db_below_1x'][k - 1]:.1f}"
        above = '' if k == 0 else f"{sp['cracked_db_above_healthy'][k - 1]:.1f}"
        lines.append(f"| {k + 1}X | {sp['healthy_m'][k]:.3g} | {sp['cracked_m'][k]:.3g} | "
                     f'{below} | {above} |')
    lines += ['', 'Paper: healthy spectrum holds only 27 Hz; cracked shows 27, 54, 81, 108 Hz.',
              '']
    pathlib.Path(path).write_text('\n'.join(lines))


def run(args):
    """Regenerate the figures; returns 0."""
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    monitor = load_monitor(args.monitor_config)
    res = compute(args.out, args.duration, monitor)
    print(pathlib.Path(args.out, 'summary.md').read_text())
    return 0 if res else 1
