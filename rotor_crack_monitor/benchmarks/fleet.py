# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Fleet: N machines on one host, each replaying a bag in a loop into its own monitor.

`rotor-crack-monitor bench fleet [--machines 4,8,16] [--duration 60] [--discovery
simple,server] [--machines-per-process 8]`. A machine is a namespace ``/m01``, ``/m02``, ...
with the rig streams of `--bag` (default ``bags/crack_e16_mu040``, a 40 % crack in element 16)
replayed in a loop at real time (`player`, ``loop``: the rig clock runs on from pass to pass,
`io.replay`), an observer bank of every candidate and a localiser. The players of all machines
are one process (`player` with ``namespaces``): a plant has no player, so their cost is
reported apart from the monitors'. The monitors run as `monitor_host` processes of
`--machines-per-process` K machines each (K = 0: an `observer_bank` and a `localiser` process
per machine, as on a single-machine install). For every N, discovery mode and K, after
`--warmup` s of wall time from the first probe block, over `--duration` s of wall time:

- machines located correctly: every location published (ERROR) after the warm-up is at the
  bag's crack element (16 for the default bag), and there is at least one;
- dropped blocks: rig blocks some observer did not process or rejected, from the observers'
  /diagnostics counters (as `bench graph`, `soak`) against the samples each player node says
  it published (its closing log line), over the whole run, warm-up included;
- latency from a probe block completing a window reaching this process to that window's
  location update (`graph.window_latencies`), p50 and p99 over every window after the
  warm-up, on a sample of `--latency-machines` machines spread over the fleet (a subscription
  to every machine's probes would cost this process a message per block per machine, on the
  same cores);
- CPU per machine: the monitor processes' CPU [s per s of wall time, from /proc] over N, and
  machines per core (its inverse); the players' and this watcher's CPU apart;
- the baseline measured in the same run: the offline monitor (`core.monitor.stream.BankStream.
  process` on the bag's blocks, paced as live: `graph.offline_cpu_s`) per machine, and the
  ratio live/offline.

Discovery ``simple``: the default multicast-free localhost discovery (`launcher.
ros_environment`); ``server``: a Fast DDS discovery server on 127.0.0.1 (the venv's
`fast-discovery-server`, docs/multihost.md) and every process, this one included, its client
(``ROS_DISCOVERY_SERVER``). Real time holds when no block dropped and p99 < `P99_LIMIT_S`.
`--json FILE` writes every row. Exit 0 when every row holds real time.

Phases (`--phases`): the same bag started at the same instant would end every machine's
window at the same instant, and the windows of a process's machines would then be served one
after the other (measured: 8 machines in one process, p99 1.9 s). Independent machines have
independent clocks, so by default machine i's player starts i / N of a window hop later
(`start_delays`); ``aligned`` keeps the worst case. Each fleet runs in a fresh interpreter
(Fast DDS keeps a discovery server in its participant defaults once per process).
"""

import json
import multiprocessing
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

from rotor_crack_monitor import launcher
from rotor_crack_monitor.benchmarks import _process_graph as pg
from rotor_crack_monitor.benchmarks import common
from rotor_crack_monitor.benchmarks import graph

NAME = 'fleet'
DESCRIPTION = ('N machines (player + bank + localiser each, one namespace) on one host: '
               'machines per core at real time, drops, latency, simple vs discovery server')
P99_LIMIT_S = 0.1       # p99 latency [s] that still counts as real time
BLOCK = 50              # samples per rig block of the sample bags [-]
STARTUP_TIMEOUT_S = 600.0   # for every bank to report on /diagnostics [s]
SERVER_PORT = 11811 + 7     # the discovery server's port on 127.0.0.1 [-]


def int_list(text: str) -> list:
    """Return the positive integers of a comma-separated list ('4,8,16') [-]."""
    try:
        values = [int(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise ValueError(f'{text!r}: give integers separated by commas') from None
    if not values or min(values) < 0:
        raise ValueError(f'{text!r}: give one or more integers >= 0')
    return values


def namespaces(n: int) -> list:
    """Return the namespaces of a fleet of `n` machines: /m01, /m02, ..."""
    width = max(2, len(str(n)))
    return [f'/m{i:0{width}d}' for i in range(1, n + 1)]


def groups(names: list, per_process: int) -> list:
    """Split machine namespaces into processes of `per_process` machines (0: one each)."""
    k = per_process or 1
    return [names[i:i + k] for i in range(0, len(names), k)]


def latency_sample(names: list, count: int) -> list:
    """Return `count` machines spread evenly over `names` (all if count >= len(names))."""
    if count >= len(names):
        return list(names)
    picks = np.linspace(0, len(names) - 1, max(count, 1)).round().astype(int)
    return [names[i] for i in dict.fromkeys(picks)]


def start_delays(n: int, hop_s: float, spread: bool, base_s: float = 1.0) -> list:
    """
    Return each machine's player `start_delay_s` [s]: `base_s`, plus i / n of a window hop.

    Spread, machine i's windows end i / n of `hop_s` [s] after machine 0's (same process,
    same match time): independent machines have independent clocks, and windows that end at
    the same instant on every machine of a process queue behind each other. Aligned: all
    `base_s` (the worst case: every machine's window at once).
    """
    return [base_s + (hop_s * i / n if spread else 0.0) for i in range(n)]


def published_samples(log_text: str) -> dict:
    """
    Return {namespace: rig samples published} from a player process's log.

    Reads the closing line of every player node (`nodes.player.Player.close`): ``[player]``
    for the root namespace, ``[m01.player]`` for /m01.
    """
    out = {}
    for m in re.finditer(r'\[([A-Za-z0-9_.]*?)\.?player\]: stopped: \d+ messages, (\d+) rig '
                         r'samples', log_text):
        out['/' + m.group(1).replace('.', '/')] = int(m.group(2))
    return out


def judged(rows, channels, element: int) -> tuple:
    """
    Return (locations published, of which at `element`) of location rows (w, k).

    A location is published at ERROR only (the row's element > 0).
    """
    if not len(rows):
        return 0, 0
    col = {name: i for i, name in enumerate(channels)}
    elements = np.asarray(rows)[:, col['element']]
    published = elements[elements > 0]
    return int(published.size), int(np.sum(published == element))


def add_arguments(parser):
    """Add the benchmark's options."""
    parser.add_argument('--machines', default='4,8,16', metavar='N,N,...',
                        help='fleet sizes to run (default 4,8,16)')
    parser.add_argument('--duration', type=float, default=60.0, metavar='S',
                        help='wall time measured per fleet, after the warm-up [s] (default 60)')
    parser.add_argument('--warmup', type=float, default=15.0, metavar='S',
                        help='wall time from the first probe block not measured [s] '
                             '(default 15: first windows, first ERROR)')
    parser.add_argument('--discovery', default='simple,server', metavar='MODES',
                        help="'simple', 'server' or both, comma-separated (default both)")
    parser.add_argument('--machines-per-process', default='8', metavar='K,K,...',
                        help='machines per monitor_host process; 0: an observer_bank and a '
                             'localiser process per machine (default 8)')
    parser.add_argument('--latency-machines', type=int, default=4, metavar='M',
                        help='machines whose latency is measured (spread over the fleet; '
                             'default 4)')
    parser.add_argument('--phases', default='spread', choices=('spread', 'aligned'),
                        help="machines' window ends spread over a hop (default; independent "
                             'machines) or aligned (all at once: the worst case)')
    parser.add_argument('--bag', default='', metavar='DIR',
                        help='rig bag each machine replays (default bags/crack_e16_mu040)')
    parser.add_argument('--element', type=int, default=16, metavar='E',
                        help="the bag's crack element, the correct location (default 16)")
    parser.add_argument('--json', default='', metavar='FILE', help='write the rows as JSON')


def _default_bag() -> Path:
    return Path(__file__).resolve().parents[2] / 'bags' / 'crack_e16_mu040'


class DiscoveryServer:
    """A Fast DDS discovery server on 127.0.0.1 (the venv's binary), and its clients' env."""

    def __init__(self, log_dir, port: int = SERVER_PORT):
        """Start the server (`fast-discovery-server`, server id 0), its output in log_dir."""
        argv, extra_env = launcher.discovery_server_command('127.0.0.1', port)
        self.address = f'127.0.0.1:{port}'
        self._log = open(Path(log_dir) / 'discovery_server.log', 'w')
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT,
                                     env=dict(os.environ, **extra_env))
        time.sleep(1.0)
        if self.proc.poll() is not None:
            raise RuntimeError(f'discovery server exited ({self.proc.returncode}): see '
                               f'{self._log.name}')

    def stop(self):
        """Stop the server."""
        launcher.stop_all({'server': self.proc}, timeout_s=10.0)
        self._log.close()


def _player_params(names, args, bag, log_dir) -> Path:
    """Write the players' params file: every machine's bag in a loop, its start delay."""
    import yaml

    from rotor_crack_monitor.core.monitor.settings import load_monitor

    hop_s = load_monitor(None).indicators.hop_s
    common_values = {'bag': str(bag), 'loop': True, 'rate': 1.0, 'publish_clock': False,
                     'wait_for_subscribers': 1, 'namespaces': names}
    doc = {'/**': {'ros__parameters': common_values}}
    for ns, delay in zip(names, start_delays(len(names), hop_s, args.phases == 'spread')):
        doc[f'{ns}/player'] = {'ros__parameters': {'start_delay_s': delay}}
    path = Path(log_dir) / 'players.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def _start_monitors(names, per_process, log_dir):
    """Start the monitor processes; return {label: Popen}."""
    procs = {}
    for i, machines in enumerate(groups(names, per_process)):
        if per_process:
            procs[f'host{i + 1:02d}'] = launcher.start_node(
                'monitor_host', {'namespaces': machines}, log_dir, log_name=f'host{i + 1:02d}')
            continue
        ns = machines[0]
        tag = ns.strip('/')
        procs[f'bank_{tag}'] = launcher.start_node('observer_bank', {}, log_dir,
                                                   namespace=ns, log_name=f'bank_{tag}')
        procs[f'localiser_{tag}'] = launcher.start_node('localiser', {}, log_dir,
                                                        namespace=ns,
                                                        log_name=f'localiser_{tag}')
    return procs


def _check_not_stopped():
    """Raise KeyboardInterrupt once rclpy's SIGINT/SIGTERM handler shut the context down."""
    import rclpy

    if not rclpy.ok():
        raise KeyboardInterrupt('stopped')


def run_fleet(n: int, discovery: str, per_process: int, args, bag: Path) -> dict:
    """Run one fleet; return its row (numbers with their units in the keys)."""
    names = namespaces(n)
    log_dir = tempfile.mkdtemp(prefix=f'rcm_bench_fleet_{n}_{discovery}_')
    server = None
    saved = os.environ.get('ROS_DISCOVERY_SERVER')
    if discovery == 'server':
        server = DiscoveryServer(log_dir)
        os.environ['ROS_DISCOVERY_SERVER'] = server.address
    sample = latency_sample(names, args.latency_machines)
    watch = pg.GraphWatch('bench_fleet', names, sample)
    row = {'machines': n, 'discovery': discovery, 'machines_per_process': per_process,
           'phases': args.phases,
           'latency_machines': sample, 'logs': log_dir}
    procs = {}
    try:
        t0 = time.monotonic()
        procs = _start_monitors(names, per_process, log_dir)
        expected = 31 * n
        while len(watch.processed) < expected:
            watch.spin(0.5)
            _check_not_stopped()
            dead = [k for k, p in procs.items() if p.poll() is not None]
            if dead or time.monotonic() - t0 > STARTUP_TIMEOUT_S:
                why = f'exited: {", ".join(dead)}' if dead else 'timeout'
                raise RuntimeError(f'fleet of {n}: {why} with {len(watch.processed)} of '
                                   f'{expected} observers reporting; logs {log_dir}')
        row['startup_s'] = time.monotonic() - t0
        procs['players'] = launcher.start_node('player', {}, log_dir, log_name='players',
                                               params_file=_player_params(names, args, bag,
                                                                          log_dir))
        while not any(watch.arrivals.values()):
            watch.spin(0.1)
            _check_not_stopped()
            if procs['players'].poll() is not None:
                raise RuntimeError(f'players exited; logs {log_dir}')
        watch.spin(args.warmup)
        monitors = [k for k in procs if k != 'players']
        cpu0 = {k: pg.cpu_s(p.pid) for k, p in procs.items()}
        own0 = time.process_time()
        busy0 = pg.host_busy_s()
        t_measure = time.monotonic()
        cut = {ns: len(v) for ns, v in watch.located.items()}
        watch.spin(args.duration)
        wall = time.monotonic() - t_measure
        cpu1 = {k: pg.cpu_s(p.pid) for k, p in procs.items()}
        own1 = time.process_time()
        busy1 = pg.host_busy_s()
        rss = sum(pg.rss_bytes(procs[k].pid) for k in monitors)
        launcher.stop_all({'players': procs['players']})
        watch.spin(3.0)   # the last blocks and a diagnostics period
    finally:
        launcher.stop_all(procs)
        watch.close()
        if server is not None:
            server.stop()
            if saved is None:
                os.environ.pop('ROS_DISCOVERY_SERVER', None)
            else:
                os.environ['ROS_DISCOVERY_SERVER'] = saved
    sent = published_samples((Path(log_dir) / 'players.log').read_text())
    monitor_cpu = sum(cpu1[k] - cpu0[k] for k in monitors) / wall
    per_machine = monitor_cpu / n
    dropped = {ns: watch.dropped_blocks(sent.get(ns, 0), BLOCK, ns) for ns in names}
    reporting = {ns: watch.observers(ns) for ns in names}
    located_ok = 0
    published = 0
    for ns in names:
        rows = [r for _w, r in watch.located[ns][cut[ns]:]]
        got, right = judged(rows, watch.location_channels or [], args.element)
        published += got
        located_ok += got > 0 and got == right
    latencies = []
    by_machine = {}
    for ns in sample:
        after = watch.located[ns][cut[ns]:]
        got = graph.window_latencies(watch.arrivals[ns], after)
        by_machine[ns] = [float(v) for v in got]
        latencies += got
    p50, p99 = (np.percentile(latencies, [50, 99]) if latencies else (np.nan, np.nan))
    row.update({
        'wall_s': wall,
        'samples_sent_min': min(sent.get(ns, 0) for ns in names),
        'players_reporting': len(sent),
        'observers_reporting_min': min(reporting.values()),
        'dropped_blocks': int(sum(dropped.values())),
        'located_correctly': int(located_ok),
        'locations_published': int(published),
        'latency_windows': len(latencies),
        'latency_by_machine_s': by_machine,
        'latency_p50_s': float(p50), 'latency_p99_s': float(p99),
        'monitor_cpu_s_per_s': monitor_cpu,
        'cpu_per_machine_s_per_s': per_machine,
        'machines_per_core': 1.0 / per_machine if per_machine > 0 else float('inf'),
        'rss_per_machine_mb': rss / n / 1e6,
        'players_cpu_s_per_s': (cpu1['players'] - cpu0['players']) / wall,
        'watcher_cpu_s_per_s': (own1 - own0) / wall,
        'processes': {k: (cpu1[k] - cpu0[k]) / wall for k in monitors},
    })
    ours = sum(cpu1[k] - cpu0[k] for k in procs) + own1 - own0
    # what other users of the host ran meanwhile (the host is shared) [cores]
    row['other_load_s_per_s'] = max(busy1 - busy0 - ours, 0.0) / wall
    row['real_time'] = bool(row['dropped_blocks'] == 0 and len(sent) == n
                            and row['observers_reporting_min'] == 31
                            and latencies and p99 < P99_LIMIT_S)
    return row


def _offline(bag: Path) -> float:
    """Return the offline monitor's CPU per machine [s/s], paced as live, on the bag's data."""
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.monitor.settings import load_monitor
    from rotor_crack_monitor.io import bag as bagio

    rig = load_rig()
    record = bagio.read_rig_record(bag, rig)
    _back, paced = graph.offline_cpu_s(record, rig, load_monitor(None), BLOCK)['monitor']
    return paced


def run(args):
    """Run every fleet, print the table and the ratios; 0 when every fleet held real time."""
    sizes = int_list(args.machines)
    per_process = int_list(args.machines_per_process)
    modes = [m.strip() for m in args.discovery.split(',') if m.strip()]
    if not modes or set(modes) - {'simple', 'server'}:
        raise ValueError(f'--discovery {args.discovery!r}: give simple, server or both')
    if min(sizes) < 1:
        raise ValueError('--machines: every fleet needs at least one machine')
    if args.duration < 5.0 or args.warmup < 0.0:
        raise ValueError('--duration must be >= 5 s and --warmup >= 0 s')
    bag = Path(args.bag).resolve() if args.bag else _default_bag()
    launcher.ros_environment()
    common.print_header(NAME, DESCRIPTION)
    print(f'  bag {bag}, blocks of {BLOCK} samples at real time, loop; host: '
          f'{os.cpu_count()} cores; warm-up {args.warmup:g} s, measured {args.duration:g} s')
    offline = _offline(bag)
    print(f'  offline monitor (BankStream.process, paced as live): {offline:.4f} s/s per '
          'machine')
    rows = []
    # each fleet in a fresh interpreter: Fast DDS reads ROS_DISCOVERY_SERVER into its
    # participant defaults once per process, so a watcher after a server run in the same
    # process stays a client of a server that is gone (measured: it saw no observer)
    spawn = multiprocessing.get_context('spawn')
    for n in sizes:
        for k in per_process:
            for mode in modes:
                with spawn.Pool(1) as pool:
                    row = pool.apply(run_fleet, (n, mode, k, args, bag))
                row['offline_cpu_s_per_s'] = offline
                row['live_over_offline'] = row['cpu_per_machine_s_per_s'] / offline
                rows.append(row)
                _print_row(row)
    print()
    print(f'  {"N":>3} {"K":>3} {"discovery":>9} {"located":>8} {"dropped":>8} '
          f'{"p50 ms":>7} {"p99 ms":>7} {"CPU/mach":>9} {"mach/core":>9} {"live/off":>8} '
          f'{"players":>8}  real time')
    for r in rows:
        print(f'  {r["machines"]:3d} {r["machines_per_process"]:3d} {r["discovery"]:>9} '
              f'{r["located_correctly"]:4d}/{r["machines"]:<3d} {r["dropped_blocks"]:8d} '
              f'{1e3 * r["latency_p50_s"]:7.1f} {1e3 * r["latency_p99_s"]:7.1f} '
              f'{r["cpu_per_machine_s_per_s"]:9.4f} {r["machines_per_core"]:9.1f} '
              f'{r["live_over_offline"]:7.1f}x {r["players_cpu_s_per_s"]:8.3f}  '
              f'{"yes" if r["real_time"] else "NO"}')
    held = [r['machines'] for r in rows if r['real_time']]
    print(f'  largest fleet at real time (0 drops, p99 < {1e3 * P99_LIMIT_S:g} ms): '
          f'{max(held) if held else "none"} machines on {os.cpu_count()} cores')
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=float))
        print(f'  rows written to {args.json}')
    return 0 if len(held) == len(rows) else 1


def _print_row(r):
    print(f'  N={r["machines"]} K={r["machines_per_process"]} {r["discovery"]}: started in '
          f'{r["startup_s"]:.1f} s; located {r["located_correctly"]}/{r["machines"]} '
          f'({r["locations_published"]} locations after warm-up); dropped '
          f'{r["dropped_blocks"]} blocks; latency p50 {1e3 * r["latency_p50_s"]:.1f} ms, '
          f'p99 {1e3 * r["latency_p99_s"]:.1f} ms ({r["latency_windows"]} windows of '
          f'{len(r["latency_machines"])} machines); monitors {r["monitor_cpu_s_per_s"]:.3f} '
          f's/s = {r["cpu_per_machine_s_per_s"]:.4f} per machine '
          f'({r["machines_per_core"]:.1f} machines per core, {r["live_over_offline"]:.1f}x '
          f'offline), RSS {r["rss_per_machine_mb"]:.0f} MB per machine; players '
          f'{r["players_cpu_s_per_s"]:.3f} s/s, watcher '
          f'{r["watcher_cpu_s_per_s"]:.3f} s/s; other load on the host '
          f'{r["other_load_s_per_s"]:.2f} cores; phases {r["phases"]}; logs {r["logs"]}')
    per_process = ', '.join(f'{k} {v:.3f}' for k, v in r['processes'].items())
    print(f'    CPU per process [s/s]: {per_process}')
    sys.stdout.flush()
