# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Soak: the whole graph (rig, 31-observer bank, localiser, recorder) for a long run.

`rotor-crack-monitor bench soak [--duration 600 | --hours H] [--rate R] [--sample-period 5]`
runs the rig for `--duration` seconds (or `--hours` hours) of rig time at `--rate` times real
time (default 1; 10 with `--hours`: `--hours 10` is ten simulated hours in one hour of wall
time) with a 40 % crack in element 16, the bank, the localiser and the recorder as processes
(`_process_graph`, shared with `bench graph`). The recorder runs as packaged for months
(`config/recorder_trend.yaml`, `--record trend`, the default): the trend (location rows,
indicators, /diagnostics) recorded continuously, the raw rig streams only around events (the
localiser's WARN/ERROR); `--record full` records the raw streams continuously too. Either way
it splits (`max_bag_duration`, `--max-bag-duration`, default 1/30 of the expected wall time)
and keeps `--max-files` files (retention), so a long soak deletes files. Reported:

- dropped blocks: rig blocks some observer did not process or rejected (the observers'
  /diagnostics counters), rig blocks not published (the rig's counter), and the messages the
  recorder received but are on no file: the files kept (each opened and every message read,
  `check_bag`) plus the files retention deleted (their counts read from their summaries while
  they were listed, `BagTally`), against the recorder's own count of messages received (its
  closing log line) and against independent counts: the location rows this process received
  and, with `--record full`, the rig's published blocks (`drop_accounting`);
- files: kept (every one readable, `metadata.yaml` listing exactly the files on disk, its
  counts equal to the messages read), deleted by retention (seen listed, gone at the end,
  against the recorder's `files deleted (retention)`), event bags (each checked the same way);
- CPU per node [s of CPU per s of wall time], early (first quarter after warm-up) and late
  (last quarter): the late/early ratio is the drift against the run's own early baseline;
  CPU near 1 s/s for one process is one core saturated;
- memory: RSS per node from /proc every `--sample-period`; growth from the end of warm-up
  to the end [MB] and the slope of a straight-line fit [MB/h]; flat when the growth is at most
  `FLAT_MB` or `FLAT_FRACTION` of the warm-up RSS (allocator noise; a leak of one block per
  window would be 1 MB per 10 minutes per observer, and grows steadily), plus, for the
  recorder, the high-water mark of its bounded buffers (`memory_report`);
- the rig's largest lag behind its schedule [s of rig time] (its /diagnostics);
- indicator drift: the detector statistic (max over candidates) and the localiser's scores
  per window, last tenth against the first tenth of the run (relative change), and whether the
  located element ever changed. On a constant-speed rig the steady state is periodic, so any
  drift is numerical or a bug.

Progress is printed every `PROGRESS_S` of wall time. Exit 0 when every observer reported, no
block was dropped, nothing recorded is missing, every kept file is readable and listed, and
memory is flat. Warm-up: the first `WARMUP_S` of wall time (imports, numba, first windows)
are excluded from the memory and CPU baselines.
"""

import os
import pathlib
import re
import tempfile
import time

import numpy as np

from rotor_crack_monitor import launcher
from rotor_crack_monitor import paths
from rotor_crack_monitor.benchmarks import _process_graph as pg
from rotor_crack_monitor.benchmarks import common

NAME = 'soak'
DESCRIPTION = ('whole graph for a long run, recorder splitting and retaining: drops, files, '
               'CPU per node, memory, drift')
WARMUP_S = 20.0        # wall time excluded from the baselines [s]
FLAT_MB = 3.0          # RSS growth after warm-up counted as flat [MB]
FLAT_FRACTION = 0.02   # ... or as a fraction of the warm-up RSS [-]
HOURS_RATE = 10.0      # default rate with --hours [-]
PROGRESS_S = 60.0      # wall time between progress lines [s]
RETENTION_SETTLE_S = 10.0   # wall time to wait for the recorder's deletions count [s]
RATE_KEPT = 0.95       # achieved / requested rate below which the report says so [-]
SPLITS = 30            # default: files per run (max_bag_duration = wall time / SPLITS) [-]
MIN_SPLIT_S = 2.0      # shortest default max_bag_duration [s]
SAMPLE_RATE_HZ = 1000.0    # the packaged rig's sampling rate [Hz]
BLOCK = 50                 # samples per rig block (the rig's default block_size) [-]
RAW_TOPICS = ('/rig/probes', '/rig/amb_force', '/rig/shaft')
LATCHED_TOPICS = ('/rig/info',)
RECORDER_PEAKS = ('event ring buffer (B)', 'bytes waiting for the disk (B)')
FULL_TOPICS = ['/rig/*', 'crack_monitor/location', 'crack_monitor/q*/indicators',
               'crack_monitor/orders', '/diagnostics']


def add_arguments(parser):
    """Add the benchmark's options."""
    parser.add_argument('--duration', type=float, default=600.0, metavar='S',
                        help='rig time [s] (default 600 = 10 minutes)')
    parser.add_argument('--hours', type=float, default=None, metavar='H',
                        help='rig time [h], replacing --duration; the rate is then '
                        f'{HOURS_RATE:g} unless --rate says otherwise')
    parser.add_argument('--rate', type=float, default=None, metavar='R',
                        help=f'rig time per wall time [-] (default 1; {HOURS_RATE:g} with '
                        '--hours)')
    parser.add_argument('--record', choices=('trend', 'full'), default='trend',
                        help='trend: the recorder as config/recorder_trend.yaml (trend '
                        'continuously, raw streams around events; default); full: the raw '
                        'streams continuously too')
    parser.add_argument('--max-bag-duration', type=float, default=None, metavar='S',
                        help="the recorder's max_bag_duration [s] (default: the expected "
                        f'wall time / {SPLITS}, at least {MIN_SPLIT_S:g} s)')
    parser.add_argument('--max-files', type=int, default=10, metavar='N',
                        help="the recorder's max_files (retention) [-] (default 10)")
    parser.add_argument('--sample-period', type=float, default=5.0, metavar='S',
                        help='period of the CPU and memory samples [s] (default 5)')


def run_plan(duration_s, hours=None, rate=None, max_bag_duration_s=None):
    """
    Return (rig time [s], rate [-], expected wall time [s], max_bag_duration [s]) of options.

    `hours` [h] replaces `duration_s` [s] and makes the default rate `HOURS_RATE`; the
    split period defaults to the wall time / `SPLITS`, at least `MIN_SPLIT_S` [s].
    """
    rig_s = float(hours) * 3600.0 if hours is not None else float(duration_s)
    if rate is None:
        rate = HOURS_RATE if hours is not None else 1.0
    if not 0.01 <= rate <= 100.0:
        raise ValueError(f'--rate {rate!r}: must be in [0.01, 100] (the rig range)')
    wall_s = rig_s / rate
    if max_bag_duration_s is None:
        max_bag_duration_s = max(MIN_SPLIT_S, round(wall_s / SPLITS, 1))
    if not max_bag_duration_s > 0:
        raise ValueError(f'--max-bag-duration {max_bag_duration_s!r}: must be > 0 s')
    return rig_s, float(rate), wall_s, float(max_bag_duration_s)


def recorder_params(record, output_dir, bag_name, max_bag_duration_s, max_files):
    """
    Return (params file or None, {parameter: value}) of the soak's recorder.

    `record` 'trend': the packaged config/recorder_trend.yaml; 'full': `FULL_TOPICS`
    continuously and no event capture. Split every `max_bag_duration_s` [s] of receive time,
    keep `max_files` [-] files.
    """
    params = {'output_dir': str(output_dir), 'bag_name': bag_name,
              'max_bag_duration': float(max_bag_duration_s), 'max_files': int(max_files)}
    if record == 'trend':
        return paths.config_path('recorder_trend.yaml'), params
    if record == 'full':
        return None, {**params, 'topics': FULL_TOPICS}
    raise ValueError(f'record {record!r}: trend or full')


def _metadata(path):
    """Return the rosbag2_bagfile_information of ``path/metadata.yaml`` (None if absent)."""
    from ruamel.yaml import YAML

    meta = pathlib.Path(path) / 'metadata.yaml'
    if not meta.is_file():
        return None
    return YAML(typ='safe').load(meta.read_text('utf8'))['rosbag2_bagfile_information']


def check_bag(path):
    """
    Open every .mcap of bag directory `path`, read every message; compare with metadata.yaml.

    :return: ({file name: {topic: messages}} of the files on disk, [problem, ...]): a file that
        cannot be read to its end or fails a chunk CRC, files on disk not listed or listed
        and missing, a file's or a topic's message count differing from the metadata's, and
        the bag not opening as a whole (rosbags' reader over the listed files).
    """
    from mcap.reader import make_reader

    from rotor_crack_monitor.io import bag as bagio

    path = pathlib.Path(path)
    problems, counts = [], {}
    for mcap_path in sorted(path.glob('*.mcap')):
        per_topic = {}
        try:
            with open(mcap_path, 'rb') as fh:
                for _schema, channel, _message in make_reader(
                        fh, validate_crcs=True).iter_messages(log_time_order=False):
                    per_topic[channel.topic] = per_topic.get(channel.topic, 0) + 1
        except Exception as exc:   # the mcap library raises its own, struct and EOF errors
            problems.append(f'{mcap_path.name}: unreadable: {type(exc).__name__}: {exc}')
        counts[mcap_path.name] = per_topic
    meta = _metadata(path)
    if meta is None:
        return counts, problems + [f'{path}: no metadata.yaml']
    listed = {f['path']: int(f['message_count']) for f in meta.get('files') or []}
    for name in sorted(set(counts) - set(listed)):
        problems.append(f'{name}: on disk, not listed in metadata.yaml')
    for name in sorted(set(listed) - set(counts)):
        problems.append(f'{name}: listed in metadata.yaml, not on disk')
    for name in sorted(set(listed) & set(counts)):
        got = sum(counts[name].values())
        if got != listed[name]:
            problems.append(f'{name}: {got} messages read, metadata.yaml says {listed[name]}')
    totals = {}
    for name in listed:
        for topic, n in counts.get(name, {}).items():
            totals[topic] = totals.get(topic, 0) + n
    for entry in meta.get('topics_with_message_count') or []:
        topic, n = entry['topic_metadata']['name'], int(entry['message_count'])
        if totals.get(topic, 0) != n:
            problems.append(f'{topic}: {totals.get(topic, 0)} messages read in the listed '
                            f'files, metadata.yaml says {n}')
    if listed:
        try:
            n_read = sum(1 for _m in bagio.read_raw(path))
        except bagio.BagError as exc:
            problems.append(f'{path.name}: does not open as a bag: {exc}')
        else:
            if n_read != sum(listed.values()):
                problems.append(f'{path.name}: {n_read} messages read as a bag, metadata.yaml '
                                f'says {sum(listed.values())}')
    return counts, problems


def location_ends(mcap_path) -> set:
    """
    Return the window ends [s] (rounded to 1 ms) of the location rows in one .mcap file.

    The end of the window is column 0 of a location row (`contract.location_channels`); a
    row missing from the files is then named by its window (which part of the run lost it).
    """
    from mcap.reader import make_reader

    from rotor_crack_monitor.io import bag as bagio
    from rotor_crack_monitor.io import contract

    store = bagio.contract_typestore()
    ends = set()
    try:
        with open(mcap_path, 'rb') as fh:
            for _schema, _channel, message in make_reader(fh).iter_messages(
                    topics=[contract.LOCATION_TOPIC], log_time_order=False):
                msg = store.deserialize_cdr(message.data, bagio.FLOAT64_MULTIARRAY)
                rows, _channels = contract.decode_multiarray(msg)
                ends.update(round(float(t), 3) for t in rows[:, 0])
    except (OSError, ValueError):   # deleted meanwhile, or being written: counted elsewhere
        pass
    return ends


class BagTally:
    """
    Remember the per-topic message counts of every file a split bag lists, while it runs.

    `poll` (every few seconds) reads ``metadata.yaml`` and the summary of each newly listed
    (finished) file, so the messages of a file retention deletes later are still known:
    `deleted` returns them. `seen` {file name: {topic: messages}}.
    """

    def __init__(self, path):
        """Watch bag directory `path` (it may not exist yet)."""
        self.path = pathlib.Path(path)
        self.seen = {}
        self.location_ends = {}   # {file name: {window end [s] (1 ms) of its location rows}}

    def poll(self):
        """Read the counts of the files listed since the last poll; return how many were new."""
        from rotor_crack_monitor.io import bagsplit

        try:
            meta = _metadata(self.path)
        except (OSError, KeyError, TypeError):
            return 0
        if meta is None:
            return 0
        topics = {e['topic_metadata']['name'] for e in meta['topics_with_message_count']}
        new = 0
        for entry in meta.get('files') or []:
            name = entry['path']
            if name in self.seen:
                continue
            try:
                info = bagsplit._file_info(self.path / name, topics)
            except (OSError, ValueError):   # deleted since the metadata was read
                continue
            self.seen[name] = dict(info.counts)
            self.location_ends[name] = location_ends(self.path / name)
            new += 1
        return new

    def location_ends_of(self, on_disk) -> set:
        """Return the window ends [s] of every location row seen or on the files `on_disk`."""
        for name in on_disk:
            if name not in self.location_ends:
                self.location_ends[name] = location_ends(self.path / name)
        return set().union(*self.location_ends.values())

    def deleted(self, on_disk):
        """Return {file name: {topic: messages}} of the files seen that are not in `on_disk`."""
        return {name: c for name, c in self.seen.items() if name not in set(on_disk)}

    def unseen_deleted(self, on_disk):
        """
        Return the names of files made (by their split index) but neither seen nor on disk.

        Their messages are unknown: retention deleted them between two polls.
        """
        from rotor_crack_monitor.io import bagsplit

        names = set(self.seen) | set(on_disk)
        last = max((bagsplit._file_index(n) for n in names), default=-1)
        known = {bagsplit._file_index(n) for n in names}
        return [bagsplit.file_name(self.path, i) for i in range(last + 1) if i not in known]


def files_gone(tally) -> int:
    """Return how many of the bag's files are gone: seen and deleted, or never seen [-]."""
    on_disk = [p.name for p in tally.path.glob('*.mcap')]
    return len(tally.deleted(on_disk)) + len(tally.unseen_deleted(on_disk))


def settle_retention_report(watch, tally, timeout_s: float) -> bool:
    """
    Spin until the recorder's last status counts as many deletions as files are gone.

    The recorder goes on splitting (and deleting) after the rig ends, and its status comes
    once a second: one received just before a split is a file behind the disk (a soak's
    "reports 11 files deleted, 12 are gone"). Returns False after `timeout_s` [s].
    """
    deadline = time.monotonic() + timeout_s
    while True:
        tally.poll()
        reported = int(watch.statuses.get('recorder', (0, {}))[1].get(
            'files deleted (retention)', -1))
        if reported == files_gone(tally) or time.monotonic() > deadline:
            return reported == files_gone(tally)
        watch.spin(0.2)


def topic_totals(*per_file_counts):
    """Return {topic: messages} summed over dicts {file name: {topic: messages}}."""
    out = {}
    for per_file in per_file_counts:
        for counts in per_file.values():
            for topic, n in counts.items():
                out[topic] = out.get(topic, 0) + n
    return out


def drop_accounting(recorded, expected, received=None, latched=LATCHED_TOPICS):
    """
    Return ({topic: expected - recorded} for every expected topic, unaccounted messages [-]).

    :param recorded: {topic: messages} on the files (kept plus deleted by retention).
    :param expected: {topic: messages} from an independent count (blocks the rig published,
        location rows another subscriber received); a topic absent from `recorded` is missing
        entirely.
    :param received: the recorder's own count of messages it received on its continuous
        topics, or None; the unaccounted messages are that minus what the files hold, where a
        latched topic (repeated at the start of every file) counts once.
    """
    missing = {topic: int(n) - int(recorded.get(topic, 0)) for topic, n in expected.items()}
    if received is None:
        return missing, 0
    on_files = sum(n if topic not in latched else min(n, 1) for topic, n in recorded.items())
    return missing, int(received) - on_files


def lag_report(lags, warn_s):
    """
    Return {'median', 'max' [s], 'warn_fraction' [-]} of the rig's lag after warm-up.

    :param lags: [(wall time since the start [s], lag behind schedule [s of rig time])];
        warn_s: the lag above which the rig reports WARN [s].
    """
    values = np.array([lag for t, lag in lags if t >= WARMUP_S], float)
    if not values.size:
        return {'median': 0.0, 'max': 0.0, 'warn_fraction': 0.0}
    return {'median': float(np.median(values)), 'max': float(values.max()),
            'warn_fraction': float(np.mean(values > warn_s))}


def achieved_rate(arrivals):
    """Return rig time per wall time [-] of [(rig time [s], wall time [s]), ...] first to last."""
    if len(arrivals) < 2 or arrivals[-1][1] <= arrivals[0][1]:
        return 0.0
    return (arrivals[-1][0] - arrivals[0][0]) / (arrivals[-1][1] - arrivals[0][1])


def recorder_received(log_text):
    """Return the messages the recorder received ('closed <bag>: N messages' of its log)."""
    found = re.findall(r'closed \S+: (\d+) messages', log_text)
    if not found:
        raise ValueError('the recorder did not log its closing line (not stopped cleanly?)')
    return int(found[-1])


def _fit_slope(t_s, y):
    """Return the least-squares slope dy/dt of samples (t_s, y) (0 for fewer than 2)."""
    if len(t_s) < 2:
        return 0.0
    return float(np.polyfit(np.asarray(t_s) - t_s[0], np.asarray(y, float), 1)[0])


def memory_report(t_s, rss, buffers_b: float = 0.0):
    """
    Return (growth [MB], slope [MB/h], flat) of RSS samples after warm-up.

    :param t_s: (m,) wall times since the start [s]; rss: (m,) RSS [B].
    :param buffers_b: the high-water mark of the process's bounded buffers during the run
        [B] (the recorder's event ring buffer and the bytes waiting for the disk, from its
        /diagnostics): a buffer that held more after a burst (the rig catching up a stall
        delivers more seconds of data per second of receive time) leaves its peak in the
        RSS, as the allocator keeps freed memory, a step bounded by the buffer; a leak grows
        past any bound. The growth allowed is the flat margin plus this peak.
    """
    t_s, rss = np.asarray(t_s, float), np.asarray(rss, float) / 1e6
    keep = t_s >= WARMUP_S
    if keep.sum() < 2:
        return 0.0, 0.0, True
    t_k, r_k = t_s[keep], rss[keep]
    growth = float(r_k[-1] - r_k[0])
    slope = _fit_slope(t_k, r_k) * 3600.0
    return growth, slope, growth <= max(FLAT_MB, FLAT_FRACTION * r_k[0]) + buffers_b / 1e6


def drift_report(rows, names):
    """
    Return {quantity: relative change, last tenth vs first tenth} and the located elements.

    :param rows: (w, k) location rows in window order; names: their column names.
    """
    rows = np.asarray(rows, float)
    tenth = max(1, rows.shape[0] // 10)
    first, last = rows[:tenth], rows[-tenth:]
    out = {}
    i = names.index('statistic_max')
    ref = np.median(first[:, i])
    out['statistic_max'] = float((np.median(last[:, i]) - ref) / ref)
    s0 = names.index('score_01') if 'score_01' in names else None
    if s0 is not None:
        out['scores (max abs change)'] = float(np.max(np.abs(
            np.median(last[:, s0:], axis=0) - np.median(first[:, s0:], axis=0))))
    elements = sorted({int(e) for e in rows[:, names.index('element')]})
    return out, elements


def _progress(watch, procs, t_wall, rig_s, tally):
    """Print one progress line: rig time, lag, windows, files, RSS of the bank [MB]."""
    _level, rig = watch.statuses.get('rig', (0, {}))
    _level, rec = watch.statuses.get('recorder', (0, {}))
    rss = {name: pg.rss_bytes(p.pid) / 1e6 for name, p in procs.items() if p.poll() is None}
    print(f'  [{time.strftime("%H:%M:%S")}] wall {t_wall:7.0f} s, rig '
          f'{float(rig.get("rig time (s)", 0.0)):9.1f} of {rig_s:g} s (lag '
          f'{rig.get("lag behind schedule (s)", "?")} s), windows {len(watch.locations)}, '
          f'files kept/deleted {len(tally.seen) - int(rec.get("files deleted (retention)", 0))}'
          f'/{rec.get("files deleted (retention)", 0)}, events '
          f'{rec.get("events captured", "-")}, RSS '
          + ' '.join(f'{n} {v:.0f}M' for n, v in rss.items())
          + f', load {os.getloadavg()[0]:.1f}', flush=True)


def run(args):
    """Run the soak; print the report; return 0 when every check holds (module docstring)."""
    from std_msgs.msg import Float64MultiArray

    from rotor_crack_monitor.nodes.common import stream_subscriber_qos
    from rotor_crack_monitor.nodes.rig import LAG_WARN_S

    rig_s, rate, wall_s, split_s = run_plan(args.duration, args.hours, args.rate,
                                            args.max_bag_duration)
    if rig_s / rate < WARMUP_S + 10.0:
        raise ValueError(f'the wall time, rig time / rate = {rig_s / rate:g} s, must be >= '
                         f'{WARMUP_S + 10.0:g} s (warm-up + 10 s)')
    if args.sample_period <= 0:
        raise ValueError('--sample-period must be > 0')
    if args.max_files < 2 and args.max_files != 0:
        raise ValueError('--max-files must be 0 (keep all) or >= 2')
    launcher.ros_environment()
    common.print_header(NAME, DESCRIPTION)
    log_dir = tempfile.mkdtemp(prefix='rcm_bench_soak_')
    bag = pathlib.Path(log_dir) / 'soak'
    params_file, rec_params = recorder_params(args.record, log_dir, 'soak', split_s,
                                              args.max_files)
    print(f'  rig: {rig_s:g} s ({rig_s / 3600.0:.3g} h) of rig time at {rate:g} x real time '
          f'(about {wall_s:.0f} s of wall time after start-up); recorder: {args.record}, a new '
          f'file every {split_s:g} s, keeping {args.max_files or "all"} files; {log_dir}',
          flush=True)
    watch = pg.GraphWatch('bench_soak')
    procs = {'localiser': launcher.start_node('localiser', {}, log_dir),
             'observer_bank': launcher.start_node('observer_bank', {}, log_dir),
             'recorder': launcher.start_node('recorder', rec_params, log_dir, params_file)}
    # the rig starts once the bank, the recorder (continuous or ring buffer) and this process
    # take every stream (`watch` takes the probes; raw subscriptions here take the other two)
    for topic in RAW_TOPICS[1:]:
        watch.node.create_subscription(Float64MultiArray, topic, lambda _raw: None,
                                       stream_subscriber_qos(), raw=True)
    rig_params = {'duration_s': rig_s, 'rate': rate, 'wait_for_subscribers': 3}
    procs['rig'] = launcher.start_node('rig', rig_params, log_dir)
    tally = BagTally(bag)
    samples = {name: [] for name in procs}   # (wall since start [s], cpu [s], rss [B])
    lags = []                                # (wall since start [s], rig lag [s])
    arrivals = []                            # (rig time [s], wall time [s]): first, last
    peaks = dict.fromkeys(RECORDER_PEAKS, 0)   # the largest buffers of the recorder [B]
    t_start = None
    try:
        next_sample = next_progress = 0.0
        while procs['rig'].poll() is None:
            watch.spin(0.1)
            if t_start is None:
                if not watch.probe_arrival:
                    continue
                t_start = time.monotonic()
            now = time.monotonic() - t_start
            if watch.probe_arrival:       # keep the first and the last arrival: no growth
                last = max(watch.probe_arrival.items())
                arrivals = [arrivals[0] if arrivals else min(watch.probe_arrival.items()), last]
                watch.probe_arrival.clear()
            lags.append((now, float(watch.statuses.get('rig', (0, {}))[1].get(
                'lag behind schedule (s)', 0.0))))
            rec = watch.statuses.get('recorder', (0, {}))[1]
            for key in peaks:
                peaks[key] = max(peaks[key], int(rec.get(key, 0) or 0))
            if now >= next_sample:
                next_sample += args.sample_period
                tally.poll()
                for name, p in procs.items():
                    if p.poll() is None:
                        samples[name].append((now, pg.cpu_s(p.pid), pg.rss_bytes(p.pid)))
            if now >= next_progress:
                next_progress += PROGRESS_S
                _progress(watch, procs, now, rig_s, tally)
        watch.spin(3.0)   # last windows and diagnostics
        settle_retention_report(watch, tally, RETENTION_SETTLE_S)
    finally:
        launcher.stop_all(procs)
        watch.close()
    n_samples = int(round(rig_s * SAMPLE_RATE_HZ))
    n_blocks = -(-n_samples // BLOCK)
    dropped = watch.dropped_blocks(n_samples, BLOCK)
    published = int(watch.statuses.get('rig', (0, {}))[1].get('blocks published', -1))
    lag = lag_report(lags, LAG_WARN_S * rate)
    achieved = achieved_rate(arrivals)
    print(f'  rig: {rig_s:g} s at {rate:g} x real time, {published} of {n_blocks} blocks '
          f'published per stream; achieved {achieved:.3f} x real time (first to last probe '
          f'block received here); lag behind schedule [s of rig time] after warm-up: median '
          f'{lag["median"]:.3f}, max {lag["max"]:.3f}, above the WARN of the rig '
          f'({LAG_WARN_S * rate:g} s) in {lag["warn_fraction"] * 100:.1f} % of the samples')
    cpu_total = sum(_fit_slope([r[0] for r in rows], [r[1] for r in rows])
                    for rows in samples.values() if len(rows) >= 2)
    if achieved < RATE_KEPT * rate:
        print(f'  RATE NOT KEPT: {achieved:.2f} of {rate:g} x real time; the graph used '
              f'{cpu_total:.2f} s of CPU per s of {os.cpu_count()} cores, the load average '
              f'was {os.getloadavg()[0]:.1f} (other processes too); all the rig time is '
              'there, in more wall time')
    print(f'  observers reporting: {len(watch.processed)} of {pg.N_CANDIDATES}; dropped or '
          f'rejected blocks: {dropped}')
    # the files: kept (every message read), deleted (counted while listed), event bags
    kept, problems = check_bag(bag)
    tally.poll()
    deleted = tally.deleted(kept)
    unseen = tally.unseen_deleted(kept)
    final = watch.statuses.get('recorder', (0, {}))[1]
    reported_deleted = int(final.get('files deleted (retention)', -1))
    if unseen:
        problems.append(f'{len(unseen)} files deleted before they were seen listed: '
                        + ', '.join(unseen[:5]))
    if reported_deleted != len(deleted) + len(unseen):
        problems.append(f'the recorder reports {reported_deleted} files deleted, '
                        f'{len(deleted) + len(unseen)} are gone')
    recorded = topic_totals(kept, deleted)
    expected = {'/crack_monitor/location': len(watch.locations)}
    if args.record == 'full':
        expected.update({t: n_blocks for t in RAW_TOPICS})
    for topic in sorted(recorded):
        if topic.endswith('/indicators'):   # one row per window, as the location
            expected[topic] = len(watch.locations)
    try:
        received = recorder_received(
            (pathlib.Path(log_dir) / 'recorder.log').read_text('utf8', 'replace'))
    except (OSError, ValueError) as exc:
        problems.append(f'recorder: {exc}')
        received = None
    missing, unaccounted = drop_accounting(recorded, expected, received)
    kept_bytes = sum((bag / n).stat().st_size for n in kept)
    print(f'  recorder: {len(kept)} files kept ({kept_bytes / 1e6:.1f} MB, every message '
          f'read: {sum(topic_totals(kept).values())}), {len(deleted)} deleted by retention '
          f'({sum(topic_totals(deleted).values())} messages), recorder reports '
          f'{reported_deleted} deleted; received {received}, on the files '
          f'{received - unaccounted if received is not None else "?"}, unaccounted '
          f'{unaccounted}')
    lost = {t: n for t, n in missing.items() if n}
    print('  recorder buffers at most: ' + ', '.join(f'{k} {v / 1e6:.2f} MB'
                                                     for k, v in peaks.items()))
    raw = {t: recorded.get(t, 0) for t in RAW_TOPICS if t in expected}
    n_location = recorded.get('/crack_monitor/location', 0)
    print(f'  recorded against independent counts: location rows {n_location} of '
          f'{len(watch.locations)} received here, indicator '
          f'topics {sum(t.endswith("/indicators") for t in recorded)} of {pg.N_CANDIDATES}'
          + (f', rig blocks {raw} of {n_blocks}' if raw else '')
          + f'; missing {lost or 0}')
    # which location rows the files miss: their windows, and when they reached this process
    start_wall = min((wall for wall, _row in watch.locations), default=0.0)
    on_files = tally.location_ends_of(kept)
    absent = [(round(float(row[0]), 3), wall - start_wall) for wall, row in watch.locations
              if round(float(row[0]), 3) not in on_files]
    if absent:
        print(f'  location rows not on the files: {len(absent)}, window ends [s] (received '
              'here at [s] after the first row): '
              + ', '.join(f'{t:.3f} ({w:.1f})' for t, w in absent[:12])
              + (' ...' if len(absent) > 12 else ''))
    events_root = bag.parent / f'{bag.name}_events'
    event_dirs = sorted(p for p in events_root.iterdir()) if events_root.is_dir() else []
    event_blocks = 0
    for event in event_dirs:
        counts, found = check_bag(event)
        problems += [f'event {event.name}: {p}' for p in found]
        event_blocks += topic_totals(counts).get('/rig/probes', 0)
    if args.record == 'trend':
        print(f'  event bags: {len(event_dirs)} ({", ".join(p.name for p in event_dirs[:3])}'
              f'{", ..." if len(event_dirs) > 3 else ""}), {event_blocks} raw probe blocks')
    for problem in problems[:20]:
        print(f'  FILE PROBLEM: {problem}')
    flat_all = True
    print(f'  {"node":<14} {"CPU early":>10} {"CPU late":>10} {"late/early":>10} '
          f'{"RSS warm":>9} {"RSS end":>8} {"growth":>8} {"slope":>9}  memory')
    for name, rows in samples.items():
        rows = np.array(rows)
        if rows.shape[0] < 4:
            print(f'  {name:<14} too few samples ({rows.shape[0]})')
            continue
        t, cpu, rss = rows[:, 0], rows[:, 1], rows[:, 2]
        after = t >= WARMUP_S
        t_a, cpu_a = t[after], cpu[after]
        q = max(2, t_a.size // 4)
        early = _fit_slope(t_a[:q], cpu_a[:q])
        late = _fit_slope(t_a[-q:], cpu_a[-q:])
        growth, slope, flat = memory_report(
            t, rss, sum(peaks.values()) if name == 'recorder' else 0.0)
        flat_all &= flat
        warm = rss[after][0] / 1e6 if after.any() else rss[0] / 1e6
        ratio = late / early if early > 0 else float('nan')
        print(f'  {name:<14} {early:10.3f} {late:10.3f} {ratio:10.2f} {warm:8.1f}M '
              f'{rss[-1] / 1e6:7.1f}M {growth:+7.2f}M {slope:+7.1f}M/h  '
              f'{"flat" if flat else "GROWING"}')
    if len(watch.locations) >= 2:
        rows = np.array([row for _wall, row in watch.locations])
        drift, elements = drift_report(rows, watch.location_channels)
        print(f'  windows located: {rows.shape[0]}; located elements: {elements}')
        for key, value in drift.items():
            print(f'  indicator drift, last vs first tenth: {key} {value:+.3e}')
    else:
        print('  fewer than two windows located: no drift measured')
    print(f'  logs and bag: {log_dir}')
    checks = {'every observer reported': len(watch.processed) == pg.N_CANDIDATES,
              'no observer dropped a block': dropped == 0,
              'every block published': published == n_blocks,
              'nothing recorded is missing': not lost and unaccounted == 0,
              'every file readable and listed': not problems,
              'memory flat': flat_all}
    failed = [k for k, ok in checks.items() if not ok]
    print('  verdict: ' + ('zero dropped blocks, every file readable, flat memory' if not failed
                           else 'FAILED: not ' + '; not '.join(failed)))
    return 0 if not failed else 1
