# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The HTML report of a recorded run (``rotor-crack-monitor report BAG --out DIR``, `api.report`).

``DIR/report.html`` (one file: figures embedded as base64 PNG, no external resource, no
script to run) and ``DIR/analysis.json``. Contents, for a condition-monitoring engineer:

- the Campbell diagram of the rig model with the 1X and 2X lines and the running speed;
- orbits of the three probe pairs (unfiltered and 1X-filtered, equal axis scales, a dot at
  every pass of the shaft reference angle);
- 1X and 2X amplitude and phase trends per probe over the run;
- spectra of the probes and of x_hat_a of the located candidate, and its x_hat_a trace;
- the bank's indicators over the candidates (chi-square statistic against the threshold,
  |2X..4X| and mean/std of x_hat_a), the localiser's scores and the located crack with its
  confidence;
- the alarm history: every window's statistic and level (OK / WARN / ERROR as the localiser
  node grades them), and the ``/diagnostics`` transitions when the bag recorded them;
- for a transient (run-up, coast-down: the speed spans more than `TRANSIENT_SPAN` of its
  mean), the transient views of `core.monitor.order_tracking`: Bode and polar plots of 1X and
  2X per probe against speed (blocks of whole revolutions) with the first critical speed and
  the 2X resonance at half of it marked, and the cascade of a probe with the order lines.

Numbers: the verdict, location, confidence, statistics, indicators and the per-window
history are those of `api.analyze` on the same bag, baseline and configuration, i.e. of
``analyze --json`` (one pass of the bank, `core.monitor.offline.analyze_record`); they are
embedded verbatim as ``<script type="application/json" id="analysis">``, the window table as
``id="history"``.

Conventions (stated in the report too): displacement amplitudes are peak-to-peak [um pp]
= 2 x the 0-peak amplitude |C_k| of the harmonic fit; the phase is the lag phi_k = -arg C_k
[deg] in [0, 360), relative to the measured shaft angle: the kX component of a probe peaks
when k x (shaft angle) = phi_k, the shaft reference mark being angle 0 (a Keyphasor at the
probe's angular position would read the same numbers); the kX phase is in degrees of the kX
cycle. Field units (um, Hz, deg) appear only here, at the edge; the JSON stays SI. x_hat_a
is the auxiliary oscillator's state, not a shaft displacement: it stays in m.
"""

import base64
import html
import io

import numpy as np

from rotor_crack_monitor.core import jsonsafe

#: Figures of the report, in order: (id, title).
FIGURES = (
    ('campbell', 'Campbell diagram'),
    ('orbits', 'Orbits of the probe pairs'),
    ('vector_trends', '1X and 2X amplitude and phase trends'),
    ('spectra', 'Spectra and x_hat_a'),
    ('indicators', "The bank's indicators over the candidates"),
    ('location', 'Located crack'),
    ('alarms', 'Alarm history'),
)
#: Figures added for a transient record, after FIGURES: (id, title).
TRANSIENT_FIGURES = (
    ('bode', 'Bode plot: 1X and 2X against speed'),
    ('polar', 'Polar plot: 1X and 2X vectors'),
    ('cascade', 'Cascade: spectra against speed'),
)
TRANSIENT_SPAN = 0.05        # (max - min) / mean speed above which a record is a transient [-]
TRACK_REVOLUTIONS = 8.0      # revolutions per Bode / polar point [-]
CASCADE_BLOCK_S = 1.0        # cascade block length [s]
UM = 1e6                     # m -> um (display only)
LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE', 4: 'NOT_JUDGED'}
LEVEL_COLOURS = {0: '#2e7d32', 1: '#ef6c00', 2: '#c62828', 3: '#757575', 4: '#9e9e9e'}
LEVEL_OF = {name: level for level, name in LEVEL_NAMES.items()}


def probe_labels(n_pairs: int) -> tuple:
    """Return the labels of the 2P probes of P pairs: 'y1 (pair 1 x)', 'y2 (pair 1 y)', ..."""
    return tuple(f'y{2 * p + j + 1} (pair {p + 1} {axis})' for p in range(int(n_pairs))
                 for j, axis in enumerate('xy'))


def pair_labels(rig) -> tuple:
    """Return a title per probe pair of `rig` (RigConfig): its number, name and node."""
    return tuple(f'pair {p + 1}, {pair.name} (node {pair.node})'
                 for p, pair in enumerate(rig.probes))


def vector_trends(record, window_s, orders=(1, 2)):
    """
    Return the kX vectors of every probe over tumbling windows of `window_s` [s].

    Returns
    -------
    dict
        ``t_s`` (w,) window centres [s], ``speed_hz`` (w,), and per order k ``amp_pp_m_<k>``
        (w, 2P) peak-to-peak amplitude [m] (2 |C_k|) and ``lag_deg_<k>`` (w, 2P) phase lag
        -arg C_k [deg] in [0, 360).

    """
    from rotor_crack_monitor.core.monitor.indicators import harmonic_fit

    n = max(2, int(round(window_s / record.sample_period_s)))
    if len(record) < n:
        raise ValueError(f'record of {len(record)} samples is shorter than the trend window '
                         f'({n} samples)')
    out = {'t_s': [], 'speed_hz': []}
    out.update({f'{q}_{k}': [] for k in orders for q in ('amp_pp_m', 'lag_deg')})
    kmax = max(orders)
    for start in range(0, len(record) - n + 1, n):
        sl = slice(start, start + n)
        _off, coef = harmonic_fit(record.probes_m[sl], record.shaft_angle_rad[sl], kmax)
        out['t_s'].append(float(np.mean(record.t_s[sl])))
        out['speed_hz'].append(float(np.mean(record.shaft_speed_rad_s[sl]) / (2 * np.pi)))
        for k in orders:
            c = coef[:, k - 1]
            out[f'amp_pp_m_{k}'].append(2.0 * np.abs(c))
            out[f'lag_deg_{k}'].append(np.mod(-np.degrees(np.angle(c)), 360.0))
    return {key: np.asarray(v) for key, v in out.items()}


def read_diagnostics(path):
    """
    Return the ``/diagnostics`` statuses of a record as dicts, or [] when it has none.

    :param path: a bag, a folder of bags or a list (`io.bag.bag_parts`): every bag's, in
        log-time order.
    :return: each: ``t_s`` (log time, s), ``name``, ``level``, ``level_name``, ``message``.
    """
    from rotor_crack_monitor.io import bag as bagio

    ts = bagio.typestore()
    rows = []
    for part in bagio.bag_parts(path):
        if '/diagnostics' not in bagio.bag_topics(part):
            continue
        for _topic, msgtype, log_time, raw in bagio.read_raw(part, ['/diagnostics']):
            msg = ts.deserialize_cdr(raw, msgtype)
            for s in msg.status:
                level = int(s.level)
                rows.append({'t_s': log_time * 1e-9, 'name': s.name, 'level': level,
                             'level_name': LEVEL_NAMES.get(level, str(level)),
                             'message': s.message})
    return sorted(rows, key=lambda r: r['t_s'])


def _png(fig) -> str:
    """Return the figure as a base64 PNG string and close it."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=80)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode('ascii')


def _fig_campbell(plt, model, running_hz):
    from rotor_crack_monitor.core.model.analysis import campbell

    top = max(80.0, 3.0 * running_hz)
    # speed-dependent bearings and seals are known only over their tables
    low, high = model.config.speed_range_hz
    low, top = max(0.0, low), min(top, high)
    camp = campbell(model, np.linspace(low, top, 41), n_modes=6)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for whirl, style in (('forward', '-'), ('backward', '--')):
        br = camp.branches(whirl)
        for j in range(min(3, br.shape[1])):
            ax.plot(camp.speeds_hz, br[:, j], style, color='C0' if whirl == 'forward' else 'C1',
                    label=f'{whirl} whirl' if j == 0 else None)
    s = camp.speeds_hz
    ax.plot(s, s, ':', color='k', label='1X')
    ax.plot(s, 2 * s, '-.', color='0.4', label='2X')
    ax.axvline(running_hz, color='C3', lw=2, label=f'running speed {running_hz:.2f} Hz')
    ax.set_xlim(low, top)
    second = np.nanmax(camp.branches('forward')[:, :2])   # show the second critical speed
    ax.set_ylim(0, max(2.2 * top, 1.1 * second))
    ax.set_xlabel('shaft speed [Hz]')
    ax.set_ylabel('natural frequency [Hz]')
    ax.set_title('Campbell diagram (rig model): where 1X and 2X cross the modes')
    ax.legend(fontsize=7, loc='upper left')
    return fig


def _fig_orbits(plt, record, titles, n_rev=5):
    from rotor_crack_monitor.core.monitor.indicators import harmonic_fit

    speed = float(np.mean(record.shaft_speed_rad_s))
    n = max(8, int(round(n_rev * 2 * np.pi / max(speed, 1e-9) / record.sample_period_s)))
    n = min(n, len(record))
    sl = slice(len(record) - n, len(record))
    phi = record.shaft_angle_rad[sl]
    off, coef = harmonic_fit(record.probes_m[sl], phi, 1)
    filt = off[None, :] + np.real(coef[:, 0][None, :] * np.exp(1j * phi)[:, None])
    marks = np.flatnonzero(np.diff(np.floor(phi / (2 * np.pi))) > 0) + 1  # reference passes
    labels = probe_labels(record.n_probe_pairs)
    fig, axes = plt.subplots(1, record.n_probe_pairs, figsize=(max(4.0, 3.7 * len(titles)), 3.9),
                             squeeze=False)
    axes = axes[0]
    for p, ax in enumerate(axes):
        x, y = record.probes_m[sl, 2 * p] * UM, record.probes_m[sl, 2 * p + 1] * UM
        fx, fy = filt[:, 2 * p] * UM, filt[:, 2 * p + 1] * UM
        ax.plot(x, y, lw=0.8, color='C0', label='unfiltered')
        ax.plot(fx, fy, lw=1.2, color='C3', label='1X filtered')
        ax.plot(x[marks], y[marks], 'o', ms=4, color='k', label='reference mark')
        ax.set_aspect('equal', adjustable='datalim')
        ax.set_xlabel(f'{labels[2 * p].split()[0]} [um]')
        ax.set_ylabel(f'{labels[2 * p + 1].split()[0]} [um]')
        ax.set_title(titles[p], fontsize=9)
    axes[0].legend(fontsize=7)
    fig.suptitle(f'Orbits, last {n_rev} revolutions (equal scales)')
    fig.tight_layout()
    return fig


def _fig_trends(plt, trends):
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    t = trends['t_s']
    labels = probe_labels(trends['amp_pp_m_1'].shape[1] // 2)
    for col, k in enumerate((1, 2)):
        for p, label in enumerate(labels):
            axes[0, col].plot(t, trends[f'amp_pp_m_{k}'][:, p] * UM, '.-', lw=0.8, label=label)
            axes[1, col].plot(t, trends[f'lag_deg_{k}'][:, p], '.', label=label)
        axes[0, col].set_ylabel(f'{k}X amplitude [um pp]')
        axes[0, col].set_yscale('log')
        axes[1, col].set_ylabel(f'{k}X phase lag [deg]')
        axes[1, col].set_ylim(0, 360)
        axes[1, col].set_yticks(range(0, 361, 90))
        axes[1, col].set_xlabel('t [s]')
        axes[0, col].set_title(f'{k}X vector per probe')
    axes[0, 0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return fig


def _fig_spectra(plt, record, hist, q_index, window_s):
    from rotor_crack_monitor.core.monitor.indicators import amplitude_spectrum

    dt = record.sample_period_s
    n = min(len(record), int(round(window_s / dt)))
    f, amp = amplitude_spectrum(record.probes_m[-n:], dt)
    fx, ax_amp = amplitude_spectrum(hist['xa'][-n:, q_index], dt)
    running = float(np.mean(record.shaft_speed_rad_s)) / (2 * np.pi)
    q = int(hist['candidates'][q_index])
    fig, axes = plt.subplots(3, 1, figsize=(10, 8))
    floor = 1e-7 * np.max(amp)          # 140 dB of range: below is numerical noise
    for p, label in enumerate(probe_labels(record.n_probe_pairs)):
        axes[0].semilogy(f, np.maximum(2 * amp[:, p], floor) * UM, lw=0.8, label=label)
    axes[0].set_ylabel('probe [um pp]')
    axes[0].legend(fontsize=6, ncol=3)
    # x_hat_a is the auxiliary oscillator's state, not a shaft displacement: kept in SI [m]
    axes[1].semilogy(fx, np.maximum(2 * ax_amp, 1e-7 * np.max(ax_amp)), lw=0.8, color='C3')
    axes[1].set_ylabel(f'x_hat_a q{q:02d} [m pp]')
    for ax in axes[:2]:
        for k in range(1, 5):
            ax.axvline(k * running, color='0.6', lw=0.6, ls=':')
            ax.text(k * running, 1.0, f'{k}X', transform=ax.get_xaxis_transform(), fontsize=7,
                    ha='center', va='bottom')
        ax.set_xlim(0, min(f[-1], 5.5 * running))
        ax.set_xlabel('frequency [Hz]')
    tt = hist['t_s'][-n:]
    axes[2].plot(tt, hist['xa'][-n:, q_index], lw=0.7, color='C3')
    axes[2].set_xlabel('t [s]')
    axes[2].set_ylabel(f'x_hat_a q{q:02d} [m]')
    axes[0].set_title(f'Hann-windowed spectra of the last {n * dt:.3g} s; x_hat_a of the '
                      f'candidate with the largest statistic (q{q:02d})', fontsize=9)
    fig.tight_layout()
    return fig


def _fig_indicators(plt, res, candidates):
    ind = res['indicators']
    c = np.asarray(candidates)
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    stat = np.asarray(res['statistic'] or [np.nan], float)
    # the statistic is per bank candidate (configured noise) or per localiser element
    # (against a baseline); one number (hotelling) is drawn over every candidate
    x = c if stat.size == c.size else (np.asarray(res['candidates']) if stat.size > 1 else c)
    stat = stat if stat.size == x.size else np.full(x.size, stat[0])
    threshold = np.nan if res['threshold'] is None else res['threshold']
    colours = ['C3' if s > threshold else 'C0' for s in stat]
    axes[0].bar(x, stat, color=colours)
    axes[0].axhline(threshold, color='k', ls='--', label=f'threshold {threshold:.3g}')
    if np.any(stat > 0):
        axes[0].set_yscale('log')
    axes[0].set_ylabel('statistic [-]')
    axes[0].legend(fontsize=7)
    harm = np.asarray(ind['harmonic_amplitudes_x'])       # (c, H) |C_k| [m]
    width = 0.8 / max(1, harm.shape[1] - 1)
    for j, k in enumerate(range(2, harm.shape[1] + 1)):
        axes[1].bar(c + (j - (harm.shape[1] - 2) / 2) * width, 2 * harm[:, k - 1], width,
                    label=f'{k}X')
    axes[1].set_yscale('log')
    axes[1].set_ylabel('x_hat_a harmonics [m pp]')
    axes[1].legend(fontsize=7, ncol=3)
    axes[2].bar(c - 0.2, np.asarray(ind['abs_mean_x']), 0.4, label='|mean x_hat_a|')
    axes[2].bar(c + 0.2, np.asarray(ind['std_x']), 0.4, label='std x_hat_a')
    axes[2].set_yscale('log')
    axes[2].set_ylabel('x_hat_a [m]')
    axes[2].set_xlabel('candidate node q')
    axes[2].legend(fontsize=7)
    axes[0].set_title(f'The reported window (ending at {res["reported_window_t_end_s"]:.2f} s), '
                      'every candidate of the bank')
    fig.tight_layout()
    return fig


def _fig_location(plt, res, true_element):
    cand = np.asarray(res['candidates'] or [])
    scores = np.asarray(res['scores'] or [])
    fig, ax = plt.subplots(figsize=(10, 3.6))
    colours = ['C3' if q == res['located_element'] else 'C0' for q in cand]
    ax.bar(cand, scores, color=colours)
    if true_element is not None:
        ax.axvline(true_element, color='k', ls='--', label=f'simulated crack: element '
                   f'{true_element}')
        ax.legend(fontsize=7)
    unit = 'element' if res.get('localiser') == 'matched' else 'node'
    ax.set_xlabel(f'candidate {unit}')
    ax.set_ylabel('score [-]')
    where = (f'element {res["located_element"]} at z = {res["position_m"]:.3f} m, confidence '
             f'{res["confidence"]:.2f}' if res['detected'] else 'no crack located')
    ax.set_title(f'{res.get("localiser", "")} localiser: {where}', fontsize=10)
    fig.tight_layout()
    return fig


def _fig_alarms(plt, hist, diagnostics):
    w = hist['windows']
    t = np.array([x['t_end_s'] for x in w])
    s = np.array([np.nan if x['statistic'] is None else x['statistic'] for x in w])
    levels = [LEVEL_OF[x['level']] for x in w]
    rows = 2 if diagnostics else 1
    fig, axes = plt.subplots(rows, 1, figsize=(10, 3.2 * rows), squeeze=False)
    ax = axes[0, 0]
    ax.plot(t, s, '-', color='0.5', lw=0.8)
    for lev in sorted(set(levels)):
        m = np.array(levels) == lev
        ax.plot(t[m], s[m], 'o', color=LEVEL_COLOURS[lev], label=LEVEL_NAMES[lev])
    if hist['threshold'] is not None:
        ax.axhline(hist['threshold'], color='k', ls='--', label='threshold (WARN)')
    if np.any(s > 0):   # nothing judged: no statistic to draw on a log scale
        ax.set_yscale('log')
    ax.set_xlabel('window end t [s]')
    ax.set_ylabel('alarm statistic [-]')
    ax.legend(fontsize=7)
    ax.set_title('Every window as the localiser node judges it (the record verdict)')
    if diagnostics:
        ax2 = axes[1, 0]
        names = sorted({d['name'] for d in diagnostics})
        for i, name in enumerate(names):
            pts = [d for d in diagnostics if d['name'] == name]
            ax2.scatter([d['t_s'] for d in pts], [i] * len(pts),
                        c=[LEVEL_COLOURS.get(d['level'], 'k') for d in pts], s=12)
        ax2.set_yticks(range(len(names)), names, fontsize=7)
        ax2.set_xlabel('log time [s]')
        ax2.set_title('/diagnostics (colour = level)', fontsize=9)
    fig.tight_layout()
    return fig


def is_transient(record) -> bool:
    """Whether the measured speed spans more than `TRANSIENT_SPAN` of its mean."""
    speed = np.asarray(record.shaft_speed_rad_s, float)
    mean = float(np.mean(speed))
    return mean > 0.0 and float(np.ptp(speed)) > TRANSIENT_SPAN * mean


def _fig_bode(plt, track, critical_hz):
    from rotor_crack_monitor.core.monitor.order_tracking import subharmonic_resonances

    marks = {1: critical_hz, 2: subharmonic_resonances(critical_hz, (2,))[2]}
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for j, k in enumerate((1, 2)):
        amp, lag = track.amplitude_pp_m(k) * UM, track.lag_deg(k)
        for p, label in enumerate(probe_labels(amp.shape[1] // 2)):
            axes[0, j].plot(track.speed_hz, amp[:, p], lw=0.9, label=label)
            axes[1, j].plot(track.speed_hz, lag[:, p], '.', ms=2)
        for ax in axes[:, j]:
            ax.axvline(marks[k], color='k', ls='--', lw=0.8)
        axes[0, j].set_title(f'{k}X; dashed: {"first critical" if k == 1 else "half of it"} '
                             f'{marks[k]:.2f} Hz', fontsize=9)
        axes[0, j].set_ylabel(f'{k}X [um pp]')
        axes[1, j].set_ylabel(f'{k}X lag [deg]')
        axes[1, j].set_ylim(0, 360)
        axes[1, j].set_xlabel('shaft speed [Hz]')
    axes[0, 0].legend(fontsize=6)
    fig.suptitle(f'Bode plot, {track.revolutions:g} revolutions per point')
    fig.tight_layout()
    return fig


def _fig_polar(plt, track):
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8), subplot_kw={'projection': 'polar'})
    for j, k in enumerate((1, 2)):
        ax = axes[j]
        amp, lag = track.amplitude_pp_m(k) * UM, np.radians(track.lag_deg(k))
        for p, label in enumerate(probe_labels(amp.shape[1] // 2)):
            ax.plot(lag[:, p], amp[:, p], lw=0.8, label=label)
            ax.plot(lag[0, p], amp[0, p], 'o', ms=3, color=ax.lines[-1].get_color())
        ax.set_title(f'{k}X [um pp] at lag [deg]; dot: {track.speed_hz[0]:.1f} Hz '
                     f'(start), line to {track.speed_hz[-1]:.1f} Hz', fontsize=8)
    axes[0].legend(fontsize=6, loc='lower left', bbox_to_anchor=(-0.25, -0.15))
    fig.tight_layout()
    return fig


def _fig_cascade(plt, speeds_hz, freqs_hz, amp_m, critical_hz, probe_name):
    fig, ax = plt.subplots(figsize=(10, 4.6))
    top = min(freqs_hz[-1], 4.5 * float(np.max(speeds_hz)))
    sel = freqs_hz <= top
    level = 20.0 * np.log10(np.maximum(amp_m[:, sel] * UM, 1e-6))           # dB re 1 um
    order = np.argsort(speeds_hz)
    mesh = ax.pcolormesh(freqs_hz[sel], speeds_hz[order], level[order], shading='nearest',
                         cmap='viridis', vmin=level.max() - 80.0)
    for k in (1, 2, 3, 4):
        ax.plot(k * speeds_hz[order], speeds_hz[order], 'w--', lw=0.7)
        ax.text(k * speeds_hz[order][-1], speeds_hz[order][-1], f' {k}X', color='w',
                fontsize=7, va='bottom')
    ax.axvline(critical_hz, color='r', lw=0.8, label=f'first critical {critical_hz:.2f} Hz')
    ax.set_xlim(0, top)
    ax.set_xlabel('frequency [Hz]')
    ax.set_ylabel('shaft speed [Hz]')
    ax.legend(fontsize=7, loc='lower right')
    fig.colorbar(mesh, ax=ax, label='amplitude [dB re 1 um]')
    ax.set_title(f'Cascade of {probe_name}, {CASCADE_BLOCK_S:g} s blocks')
    fig.tight_layout()
    return fig


def transient_figures(plt, record, model) -> dict:
    """Return the Bode, polar and cascade figures {id: figure} of a transient record."""
    from rotor_crack_monitor.core.model.analysis import critical_speeds
    from rotor_crack_monitor.core.monitor.order_tracking import cascade
    from rotor_crack_monitor.core.monitor.order_tracking import track_orders

    critical = float(critical_speeds(model, n_forward=1, n_backward=0).forward_hz[0])
    track = track_orders(record.t_s, record.probes_m, record.shaft_angle_rad,
                         record.shaft_speed_rad_s, orders=(1, 2),
                         revolutions=TRACK_REVOLUTIONS)
    probe = 2 if record.n_probe_pairs > 1 else 0   # y3, pair 2 x (the paper's AMB); else y1
    spectra = cascade(record.t_s, record.probes_m[:, probe], record.shaft_speed_rad_s,
                      CASCADE_BLOCK_S)
    return {'bode': _fig_bode(plt, track, critical), 'polar': _fig_polar(plt, track),
            'cascade': _fig_cascade(plt, *spectra, critical,
                                    probe_labels(record.n_probe_pairs)[probe])}


def _table(header, rows) -> str:
    head = ''.join(f'<th>{html.escape(str(h))}</th>' for h in header)
    body = ''.join('<tr>' + ''.join(f'<td>{html.escape(str(v))}</td>' for v in r) + '</tr>'
                   for r in rows)
    return f'<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def _json_script(element_id, obj) -> str:
    text = jsonsafe.dumps(obj).replace('</', '<\\/')   # never closes the script element early
    return f'<script type="application/json" id="{element_id}">{text}</script>'


CSS = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1150px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.15em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.85em; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: right; }
img { max-width: 100%; display: block; margin: 0.5em 0; }
.verdict { font-size: 1.2em; padding: 0.5em; border-left: 6px solid; }
.note { color: #555; font-size: 0.85em; }
"""


def headline(res) -> tuple:
    """Return (level name, text) of the record verdict (``analyze --json`` keys)."""
    if res['detected']:
        return 'ERROR', (f'Crack detected: element {res["located_element"]} at z = '
                         f'{res["position_m"]:.4f} m, confidence {res["confidence"]:.2f} '
                         f'({res.get("localiser", "")} localiser), first alarm at '
                         f't = {res["first_alarm_t_s"]:.2f} s'
                         + (f', ambiguous with {res["ambiguous"]}' if res['ambiguous'] else ''))
    if not res['judged_windows']:
        reasons = '; '.join(res['not_judged']) or 'no window'
        return 'NOT_JUDGED', f'Not judged: no window could be judged ({reasons})'
    return 'OK', (f'No crack detected: {res["judged_windows"]} of {res["n_windows"]} windows '
                  f'judged, {res["detected_windows"]} over the threshold, none in ERROR')


def channels_section(channels) -> str:
    """Return the channel health table (``analyze --json`` ``channels``; '' without)."""
    if not channels:
        return ''
    rows = [(c['name'], c['state'], f'{c["not_ok_s"]:.3g}', c['not_ok_windows'],
             '; '.join(c['reasons']) or '-') for c in channels]
    bad = [c['name'] for c in channels if c['state'] != 'OK']
    note = (f'Channels NOT OK: {", ".join(bad)}. A window over NOT OK samples is not judged '
            'and never located (docs/channel_health.md).' if bad
            else 'Every channel OK over the whole record.')
    return ('<section id="section-channels"><h2>Channel health (OK / NOT OK, as API 670 '
            'monitors give each transducer channel)</h2>'
            + _table(('channel', 'state', 'NOT OK [s]', 'windows not judged', 'reasons'), rows)
            + f'<p class="note">{html.escape(note)}</p></section>')


def render(bag_path, record, info, res, hist, trends, diagnostics, figures) -> str:
    """Return the HTML page of the report (figures: {id: base64 PNG})."""
    crack = (info.get('crack') if isinstance(info, dict) else None) or {}
    level_name, verdict = headline(res)
    level = LEVEL_OF[level_name]
    speed_hz = float(np.mean(record.shaft_speed_rad_s)) / (2 * np.pi)
    run_rows = [('bag', str(bag_path)), ('samples', len(record)),
                ('duration [s]', f'{len(record) * record.sample_period_s:.3f}'),
                ('running speed [Hz]', f'{speed_hz:.3f}'),
                ('running speed [rpm]', f'{60 * speed_hz:.0f}'),
                ('source', info.get('source', 'unknown'))]
    if crack:
        run_rows.append(('simulated crack', f'element {crack.get("element")}, depth '
                         f'{crack.get("depth")}' if crack.get('depth') else 'none (healthy)'))
    loc_rows = [('detected', res['detected']), ('located element', res['located_element']),
                ('position [m]', res['position_m']), ('confidence [-]', res['confidence']),
                ('ambiguous with', res['ambiguous'] or '-'),
                ('top element', res['top_element']), ('localiser', res.get('localiser')),
                ('statistic of the reported window [-]',
                 max(res['statistic']) if res['statistic'] else None),
                ('threshold [-]', res['threshold']),
                ('windows judged', f'{res["judged_windows"]} of {res["n_windows"]}'),
                ('windows detected', res['detected_windows']),
                ('windows in ERROR', res['error_windows']),
                ('first alarm [s]', res['first_alarm_t_s']),
                ('changes explained by nuisances (reported window)',
                 '; '.join((res.get('baseline') or {}).get('changes') or []) or '-')]
    vec_rows = []
    for p, label in enumerate(probe_labels(record.n_probe_pairs)):
        vec_rows.append((label,
                         *(f'{trends[f"amp_pp_m_{k}"][-1, p] * UM:.4g}' for k in (1, 2)),
                         *(f'{trends[f"lag_deg_{k}"][-1, p]:.1f}' for k in (1, 2))))
    alarm_rows = [(f'{w["t_start_s"]:.3f}', f'{w["t_end_s"]:.3f}',
                   '-' if w['statistic'] is None else f'{w["statistic"]:.4g}',
                   '-' if w['top_element'] is None else w['top_element'], w['detected'],
                   w['level'] + (f' ({w["reason"]})' if w['reason'] else ''))
                  for w in hist['windows']]
    parts = ['<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
             f'<title>rotor_crack_monitor report: {html.escape(str(bag_path))}</title>',
             f'<style>{CSS}</style></head><body>',
             '<h1>rotor_crack_monitor: report of a recorded run</h1>',
             f'<p class="verdict" style="border-color:{LEVEL_COLOURS[level]}" id="verdict">'
             f'{html.escape(verdict)}. Record verdict: <b>{level_name}</b>.</p>',
             _table(('run', ''), run_rows),
             channels_section(res.get('channels') or []),
             '<p class="note">Conventions: displacement amplitudes in um peak-to-peak (2 x the '
             '0-peak amplitude of the harmonic fit); phase = lag in degrees [0, 360) relative '
             'to the measured shaft angle (the reference mark at angle 0): the kX component '
             'peaks when k x shaft angle = lag, kX phase in degrees of the kX cycle. The '
             'numbers of the verdict, location and indicators are those of '
             '<code>rotor-crack-monitor analyze --json</code> on this bag (embedded below '
             'as JSON).</p>']
    captions = {
        'vector_trends': _table(('probe', '1X [um pp]', '2X [um pp]', '1X lag [deg]',
                                 '2X lag [deg]'), vec_rows)
        + '<p class="note">Last trend window.</p>',
        'location': _table(('location', ''), loc_rows),
        'alarms': _table(('window start [s]', 'end [s]', 'statistic [-]', 'top element',
                          'detected', 'level'), alarm_rows)
        + ('' if diagnostics else '<p class="note">The bag holds no /diagnostics.</p>')
        + (_table(('log time [s]', 'status', 'level', 'message'),
                  [(f'{d["t_s"]:.3f}', d['name'], d['level_name'], d['message'])
                   for d in _transitions(diagnostics)]) if diagnostics else ''),
    }
    for fid, title in FIGURES + TRANSIENT_FIGURES:
        if fid not in figures:      # the transient views of a run at constant speed
            continue
        parts.append(f'<section id="section-{fid}"><h2>{html.escape(title)}</h2>')
        parts.append(f'<img id="fig-{fid}" data-figure="{fid}" alt="{html.escape(title)}" '
                     f'src="data:image/png;base64,{figures[fid]}">')
        parts.append(captions.get(fid, ''))
        parts.append('</section>')
    parts.append(_json_script('analysis', res))
    parts.append(_json_script('history', hist['windows']))
    parts.append('</body></html>')
    return '\n'.join(parts)


def _transitions(diagnostics):
    """Keep the statuses whose level or message differs from the previous one of that name."""
    last, out = {}, []
    for d in diagnostics:
        key = (d['level'], d['message'])
        if last.get(d['name']) != key:
            out.append(d)
            last[d['name']] = key
    return out


def render_report(bag_path, analysis, trend_window_s: float = 0.25) -> str:
    """
    Return the HTML page of a bag's `Analysis` (`api.analyze` with ``keep_outputs``).

    The record is shown as the bank saw it: at the observers' rate.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    record, res = analysis.record, analysis.to_dict()
    hist = {'candidates': np.asarray(res['bank_candidates']),
            't_s': analysis.outputs.t_s, 'xa': analysis.outputs.aux_displacement,
            'threshold': res['threshold'], 'windows': res['windows']}
    trends = vector_trends(record, trend_window_s)
    from rotor_crack_monitor.io.bag import record_label

    diagnostics = read_diagnostics(bag_path)
    bag_path = record_label(bag_path)   # a list or folder: its bags, joined by ' + '
    info = analysis.info
    crack = info.get('crack') or {}
    true_el = crack.get('element') if crack.get('depth') else None
    running_hz = float(np.mean(record.shaft_speed_rad_s)) / (2 * np.pi)
    shown = res['located_element'] or res['top_element']
    bank = res['bank_candidates']
    q_index = bank.index(shown) if shown in bank else int(np.argmax(
        np.asarray(res['statistic'] or [0.0]))) % len(bank)
    figures = {
        'campbell': _png(_fig_campbell(plt, analysis.model, running_hz)),
        'orbits': _png(_fig_orbits(plt, record, pair_labels(analysis.rig))),
        'vector_trends': _png(_fig_trends(plt, trends)),
        'spectra': _png(_fig_spectra(plt, record, hist, q_index,
                                     analysis.monitor.indicators.window_s)),
        'indicators': _png(_fig_indicators(plt, res, hist['candidates'])),
        'location': _png(_fig_location(plt, res, true_el)),
        'alarms': _png(_fig_alarms(plt, hist, diagnostics)),
    }
    if is_transient(record):
        figures.update({fid: _png(fig) for fid, fig in
                        transient_figures(plt, record, analysis.model).items()})
    return render(bag_path, record, info, res, hist, trends, diagnostics, figures)
