# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`bridge`: serve the monitoring topics to the Foxglove app over a local WebSocket.

A `foxglove-sdk` WebSocket server (subprotocol ``foxglove.sdk.v1``), bound to ``127.0.0.1`` by
default: only this machine can connect (set ``host`` to ``0.0.0.0`` to serve a network, on
purpose). Topics matching the ``topics`` patterns are discovered periodically, like the
recorder does, subscribed raw (serialised CDR, never decoded) and re-logged unchanged on one
Foxglove channel per topic with the ``ros2msg`` schema text of the type (from rosbags' Jazzy
type store) and message encoding ``cdr``: the app decodes them exactly as it decodes a
recorded bag, so `config/foxglove_layout.json` works both live and on bags.
The bridge computes nothing: the 1X/2X vectors against speed that the layout's Bode tab plots
are the `order_tracker` node's `crack_monitor/orders` rows, served like any other topic.

QoS per topic, as foxglove_bridge does: reliable when every publisher is reliable, best effort
when any is best effort (a reliable subscription would match none of those); transient local
only when every publisher is transient local (``/rig/info``), so a dashboard started late
still gets the rig description. The log time of a message is the node's clock at reception
[ns] (the bag time when ``use_sim_time`` follows a player's ``/clock``).

Namespaces: relative patterns (the defaults ``rig/*``, ``crack_monitor/*``) are resolved in
the bridge's namespace, as ROS resolves relative names; ``/diagnostics`` is absolute. A topic
under the bridge's namespace is served on the Foxglove side *without* it (``/compressor_a/
rig/probes`` is channel ``/rig/probes``), so the one layout works for every machine: run one
bridge per machine namespace, each on its own port. Topics outside it keep their full name.
"""

import json
import pathlib

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from rotor_crack_monitor.core import jsonsafe
from rotor_crack_monitor.io import bag as bagio
from rotor_crack_monitor.io import contract
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.recorder import message_class
from rotor_crack_monitor.nodes.recorder import topic_matches

#: The rig streams and description, every candidate's estimates and indicators, the location,
#: the order-tracking rows (`order_tracker`: 1X/2X against speed) and the alarms.
DEFAULT_TOPICS = ['rig/*', 'crack_monitor/*', '/diagnostics']

PARAMS = (
    common.Param('host', '127.0.0.1',
                 'address the WebSocket server binds to; 127.0.0.1 serves this machine only',
                 read_only=True),
    common.Param('port', 8765, 'WebSocket port [-]; 0 picks a free one (logged)', 0, 65535,
                 read_only=True),
    common.Param('topics', DEFAULT_TOPICS,
                 'topics to serve, shell-style patterns (crack_monitor/* serves every '
                 'candidate); relative ones are resolved in the namespace of the bridge',
                 read_only=True),
    common.Param('discovery_period_s', 0.5, 'period of looking for new topics [s]',
                 0.05, 60.0),
)


def ros2msg_schema(msgtype: str) -> bytes:
    """Return the ros2msg schema text of `msgtype` (with its dependencies), as Foxglove wants."""
    text, _md5 = bagio.typestore().generate_msgdef(msgtype)
    return text.encode()


def subscription_qos(publishers) -> QoSProfile:
    """
    Return the QoS that matches every publisher in `publishers` (rclpy TopicEndpointInfo).

    Reliable unless a publisher is best effort; transient local only if all publishers are.
    """
    profiles = [p.qos_profile for p in publishers]
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(depth=100 if not latched else 1,
                      reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                   else ReliabilityPolicy.RELIABLE),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def channel_topic(topic: str, namespace: str) -> str:
    """Return the Foxglove channel of ROS `topic`: without the bridge's `namespace` prefix."""
    stripped = contract.strip_namespace(topic, namespace)
    return stripped if stripped.startswith('/') else '/' + stripped


class Bridge(Node):
    """Foxglove WebSocket server re-logging ROS topics; see the module docstring."""

    def __init__(self, **kwargs):
        """Declare parameters, start the WebSocket server, start topic discovery."""
        super().__init__('bridge', **kwargs)
        import foxglove  # the 54 MB extension, loaded by this node only

        self._foxglove = foxglove
        p = common.declare_parameters(self, PARAMS)
        self._patterns = list(p['topics'])
        self._server = foxglove.start_server(name='rotor_crack_monitor', host=p['host'],
                                             port=p['port'])
        self.port = int(self._server.port)
        self._channels = {}     # topic -> foxglove.Channel (None: type not servable)
        self._topic_subs = {}
        self.n_messages = 0
        self.get_logger().info(f'serving ws://{p["host"]}:{self.port} (foxglove.sdk.v1)')
        self._discover()
        self.create_timer(p['discovery_period_s'], self._discover)

    def _discover(self):
        namespace = self.get_namespace()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._channels or not topic_matches(topic, self._patterns, namespace):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: the QoS to match is unknown
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
                schema = ros2msg_schema(msgtype)
            except (ImportError, AttributeError, ValueError, KeyError) as exc:
                self.get_logger().warning(f'cannot serve {topic}: type {msgtype}: {exc}')
                self._channels[topic] = None
                continue
            channel = self._foxglove.Channel(
                channel_topic(topic, namespace), message_encoding='cdr',
                schema=self._foxglove.Schema(name=msgtype, encoding='ros2msg', data=schema))
            self._channels[topic] = channel
            self._topic_subs[topic] = self.create_subscription(
                cls, topic, lambda raw, c=channel: self._forward(c, raw),
                subscription_qos(publishers), raw=True)
            self.get_logger().info(f'serving {topic} ({msgtype})')

    def _forward(self, channel, raw: bytes):
        channel.log(raw, log_time=self.get_clock().now().nanoseconds)
        self.n_messages += 1

    def close(self):
        """Stop the WebSocket server and close the channels; called on shutdown."""
        if self._server is not None:
            self._server.stop()
            self._server = None
            for channel in self._channels.values():
                if channel is not None:
                    channel.close()
            self.get_logger().info(f'bridge stopped: {self.n_messages} messages forwarded')


# -- the Foxglove layout (config/foxglove_layout.json) ----------------------------------------
# The rig and bank topics are Float64MultiArray blocks (rows = samples, columns named in
# layout.dim[1].label). Foxglove's Plot panel cannot de-interleave columns, so the layout carries
# small user scripts (TypeScript, run inside the app, live and on bags alike) that look the
# columns up by name in the label and publish plot-ready arrays on /rcm/* (app-local topics).
# Displacements are shown in um (field units at the edge); x_hat_a stays in m.

_SPECTRUM_TS = """
// Hann-windowed amplitude spectrum (peak-to-peak, amplitude-corrected) of x sampled every dt.
function spectrum(x: number[], dt: number): { f: number[]; pp: number[] } {
  const n = x.length;
  let mean = 0;
  for (const v of x) { mean += v / n; }
  const w = x.map((_v, i) => 0.5 - 0.5 * Math.cos((2 * Math.PI * i) / n));
  const ws = w.reduce((a, b) => a + b, 0);
  const f: number[] = [];
  const pp: number[] = [];
  for (let k = 0; k <= n / 2; k++) {
    let re = 0;
    let im = 0;
    for (let i = 0; i < n; i++) {
      const a = (-2 * Math.PI * k * i) / n;
      re += (x[i] - mean) * w[i] * Math.cos(a);
      im += (x[i] - mean) * w[i] * Math.sin(a);
    }
    f.push(k / (n * dt));
    pp.push((4 * Math.hypot(re, im)) / ws);
  }
  return { f, pp };
}
"""

_COLUMNS_TS = """
// Column index of every channel name of a block (layout.dim[1].label = "t[s],y1[m],...").
function columns(msg: { layout: { dim: { label: string }[] } }): Record<string, number> {
  const out: Record<string, number> = {};
  msg.layout.dim[1].label.split(",").forEach((item, i) => { out[item.split("[")[0]] = i; });
  return out;
}
"""

ORBITS_TS = """import { Input } from "./types";
""" + _COLUMNS_TS + _SPECTRUM_TS + """
// Orbits of the three probe pairs over the last KEEP samples [um], and the spectrum of each
// probe over the last SPEC samples [um pp], from /rig/probes blocks.
type Output = {
  t: number[]; x1: number[]; y1: number[]; x2: number[]; y2: number[]; x3: number[];
  y3: number[]; f_hz: number[]; y1_pp: number[]; y3_pp: number[]; y5_pp: number[];
};
export const inputs = ["/rig/probes"];
export const output = "/rcm/orbits";
const KEEP = 200;   // 0.2 s at 1 kHz: 5.4 revolutions at 27 Hz
const SPEC = 512;   // spectrum length [samples]: 0.5 s, ~2 Hz resolution
const names = ["t", "y1", "y2", "y3", "y4", "y5", "y6"];
const buf: Record<string, number[]> = {};
names.forEach((n) => { buf[n] = []; });
let count = 0;
let last = { f: [] as number[], y1: [] as number[], y3: [] as number[], y5: [] as number[] };
export default function script(event: Input<"/rig/probes">): Output {
  const m = event.message;
  const col = columns(m);
  const c = m.layout.dim[1].size;
  for (let i = 0; i < m.layout.dim[0].size; i++) {
    for (const n of names) {
      const v = m.data[i * c + col[n]];
      buf[n].push(n === "t" ? v : v * 1e6);
    }
  }
  for (const n of names) { buf[n].splice(0, Math.max(0, buf[n].length - SPEC)); }
  count += 1;
  if (count % 10 === 1 && buf.t.length >= 2) {   // the DFT every 10th block (0.5 s)
    const dt = (buf.t[buf.t.length - 1] - buf.t[0]) / (buf.t.length - 1);
    const s1 = spectrum(buf.y1, dt);
    last = { f: s1.f, y1: s1.pp, y3: spectrum(buf.y3, dt).pp, y5: spectrum(buf.y5, dt).pp };
  }
  const tail = (n: string) => buf[n].slice(-KEEP);
  return {
    t: tail("t"), x1: tail("y1"), y1: tail("y2"), x2: tail("y3"), y2: tail("y4"),
    x3: tail("y5"), y3: tail("y6"), f_hz: last.f, y1_pp: last.y1, y3_pp: last.y3,
    y5_pp: last.y5,
  };
}
"""


def _indicator_topics(n_candidates=31):
    return [f'/crack_monitor/q{q:02d}/indicators' for q in range(1, n_candidates + 1)]


INDICATORS_TS = """import { Input } from "./types";
""" + _COLUMNS_TS + """
// The latest window's indicators of every candidate, as arrays over the candidates.
type Output = {
  candidate: number[]; amp_2x: number[]; amp_3x: number[]; amp_4x: number[];
  abs_mean_x: number[]; std_x: number[];
};
export const inputs = %s;
export const output = "/rcm/indicator_bars";
const latest: Record<number, Record<string, number>> = {};
const FIELDS = ["amp_2x", "amp_3x", "amp_4x", "abs_mean_x", "std_x"];
export default function script(event: Input<"/crack_monitor/q01/indicators">): Output {
  const m = event.message;
  const col = columns(m);
  const c = m.layout.dim[1].size;
  const row = m.layout.dim[0].size - 1;   // the last window of the message
  const q = parseInt(event.topic.split("/")[2].slice(1), 10);
  const values: Record<string, number> = {};
  for (const f of FIELDS) { values[f] = m.data[row * c + col[f]]; }
  latest[q] = values;
  const qs = Object.keys(latest).map(Number).sort((a, b) => a - b);
  const out: Record<string, number[]> = { candidate: qs };
  for (const f of FIELDS) { out[f] = qs.map((k) => latest[k][f]); }
  return out as Output;
}
""" % jsonsafe.dumps(_indicator_topics())

LOCATION_TS = """import { Input } from "./types";
""" + _COLUMNS_TS + """
// The located crack and the localiser's scores over its candidates, from the location row.
type Output = {
  detected: number; element: number; position_m: number; confidence: number;
  statistic_max: number; threshold: number; candidate: number[]; score: number[];
};
export const inputs = ["/crack_monitor/location"];
export const output = "/rcm/location";
export default function script(event: Input<"/crack_monitor/location">): Output {
  const m = event.message;
  const col = columns(m);
  const c = m.layout.dim[1].size;
  const base = (m.layout.dim[0].size - 1) * c;
  const get = (n: string) => m.data[base + col[n]];
  const scores = Object.keys(col).filter((n) => n.startsWith("score_"));
  return {
    detected: get("detected"), element: get("element"), position_m: get("position"),
    confidence: get("confidence"), statistic_max: get("statistic_max"),
    threshold: get("threshold"),
    candidate: scores.map((n) => parseInt(n.replace(/^score_q?/, ""), 10)),
    score: scores.map(get),
  };
}
"""

XA_TS = """import { Input } from "./types";
""" + _COLUMNS_TS + _SPECTRUM_TS + """
// x_hat_a of three candidates over the last KEEP samples [m] and the spectrum of q16's.
type Output = {
  t: number[]; q08: number[]; q16: number[]; q24: number[]; f_hz: number[]; q16_pp: number[];
};
export const inputs = ["/crack_monitor/q08/estimates", "/crack_monitor/q16/estimates",
                       "/crack_monitor/q24/estimates"];
export const output = "/rcm/xa";
const KEEP = 1024;   // 1 s at 1 kHz
const buf: Record<string, number[]> = { t: [], q08: [], q16: [], q24: [] };
let count = 0;
let last = { f: [] as number[], pp: [] as number[] };
export default function script(event: Input<"/crack_monitor/q16/estimates">): Output {
  const m = event.message;
  const col = columns(m);
  const c = m.layout.dim[1].size;
  const key = event.topic.split("/")[2];
  for (let i = 0; i < m.layout.dim[0].size; i++) {
    if (key === "q16") { buf.t.push(m.data[i * c + col.t]); }
    buf[key].push(m.data[i * c + col.xa]);
  }
  for (const k of Object.keys(buf)) { buf[k].splice(0, Math.max(0, buf[k].length - KEEP)); }
  if (key === "q16") { count += 1; }
  if (key === "q16" && count % 10 === 1 && buf.t.length >= 2) {   // DFT every 0.5 s
    const dt = (buf.t[buf.t.length - 1] - buf.t[0]) / (buf.t.length - 1);
    const s = spectrum(buf.q16, dt);
    last = { f: s.f, pp: s.pp };
  }
  const n = Math.min(buf.t.length, buf.q08.length, buf.q16.length, buf.q24.length);
  const tail = (k: string) => buf[k].slice(buf[k].length - n);
  return { t: tail("t"), q08: tail("q08"), q16: tail("q16"), q24: tail("q24"),
           f_hz: last.f, q16_pp: last.pp };
}
"""


#: The orders (1X, 2X) and probes the layout plots from /crack_monitor/orders: the paper rig's
#: y1..y6 (a rig with fewer probe pairs leaves the missing series empty).
LAYOUT_ORDERS = (1, 2)
LAYOUT_PROBES = tuple(f'y{p}' for p in range(1, 7))


def _orders_fields():
    return [f'{p}_{k}x_{q}' for k in LAYOUT_ORDERS for p in LAYOUT_PROBES
            for q in ('pp_um', 'lag_deg')]


def _ts_type(fields, indent='  ', width=95):
    """Return the body lines of a TypeScript object type of number fields, wrapped."""
    lines, line = [], indent
    for f in fields:
        item = f'{f}: number;'
        if len(line) + len(item) + 1 > width:
            lines.append(line.rstrip())
            line = indent
        line += item + ' '
    return '\n'.join(lines + [line.rstrip()])


ORDERS_TS = """import { Input } from "./types";
""" + _COLUMNS_TS + """
// One order-tracking row (a block of shaft revolutions, `order_tracker`): its mean speed [Hz]
// and per probe the kX amplitude [um pp] and phase lag [deg]; the plots take every row
// (time range "all"), which draws the Bode plot of a run-up or coast-down against speed.
type Output = {
%s
};
export const inputs = ["/crack_monitor/orders"];
export const output = "/rcm/orders";
const ORDERS = %s;
const PROBES = %s;
export default function script(event: Input<"/crack_monitor/orders">): Output {
  const m = event.message;
  const col = columns(m);
  const base = (m.layout.dim[0].size - 1) * m.layout.dim[1].size;   // the last row
  const get = (n: string) => m.data[base + col[n]];
  const out: Record<string, number> = { speed_hz: get("speed") };
  for (const k of ORDERS) {
    for (const p of PROBES) {
      out[`${p}_${k}x_pp_um`] = get(`${p}_${k}x_pp`) * 1e6;
      out[`${p}_${k}x_lag_deg`] = get(`${p}_${k}x_lag`);
    }
  }
  return out as Output;
}
""" % (_ts_type(['speed_hz'] + _orders_fields()), jsonsafe.dumps(list(LAYOUT_ORDERS)),
       jsonsafe.dumps(list(LAYOUT_PROBES)))


def build_layout() -> dict:
    """
    Return the Foxglove layout of the monitor (what config/foxglove_layout.json holds).

    Five tabs: probe orbits and spectra; the bank's indicators over the candidates and the
    located crack; x_hat_a traces and spectrum; 1X and 2X amplitude and phase lag against
    speed (Bode, from `order_tracker`); diagnostics. Built with the SDK's typed
    `foxglove.layouts`, so the keys are the ones the app reads.
    """
    import foxglove.layouts as fl

    def xy(title, x, ys, x_label, y_label, locked=False, time_range='latest', lines=True):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            x_axis_val='custom', time_range=time_range,
            x_axis_path=fl.PlotXAxisPath(value=x, enabled=True),
            paths=[fl.PlotSeries(value=v, label=label, enabled=True,
                                 show_line=None if lines else False) for v, label in ys],
            x_axis_label=x_label, y_axis_label=y_label, show_legend=True,
            axis_scales_mode='lockedScales' if locked else 'independent'))

    def trend(title, ys, y_label):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            x_axis_val='timestamp', time_window_mode='automatic', y_axis_label=y_label,
            paths=[fl.PlotSeries(value=v, label=label, enabled=True,
                                 timestamp_method='receiveTime') for v, label in ys],
            show_legend=True))

    def row(*panels):
        return fl.SplitContainer(direction='row',
                                 items=[fl.SplitItem(content=p) for p in panels])

    def column(*panels):
        return fl.SplitContainer(direction='column',
                                 items=[fl.SplitItem(content=p) for p in panels])

    orbits = row(*(xy(f'orbit {name} [um]', f'/rcm/orbits.x{k}[:]',
                      [(f'/rcm/orbits.y{k}[:]', f'pair {k}')], 'x [um]', 'y [um]', True)
                   for k, name in ((1, 'pair 1, bearing 1'), (2, 'pair 2, AMB'),
                                   (3, 'pair 3, bearing 2'))))
    probe_tab = column(
        orbits,
        row(xy('probe spectra [um pp] (0.5 s, Hann)', '/rcm/orbits.f_hz[:]',
               [('/rcm/orbits.y1_pp[:]', 'y1'), ('/rcm/orbits.y3_pp[:]', 'y3'),
                ('/rcm/orbits.y5_pp[:]', 'y5')], 'frequency [Hz]', 'um pp'),
            trend('shaft speed [rad/s]', [('/rig/shaft.data[2]', 'speed')], 'rad/s')))
    bank_tab = column(
        row(xy('x_hat_a 2X..4X over the candidates [m]', '/rcm/indicator_bars.candidate[:]',
               [('/rcm/indicator_bars.amp_2x[:]', '2X'), ('/rcm/indicator_bars.amp_3x[:]', '3X'),
                ('/rcm/indicator_bars.amp_4x[:]', '4X')], 'candidate node q', 'm'),
            xy('|mean| and std of x_hat_a over the candidates [m]',
               '/rcm/indicator_bars.candidate[:]',
               [('/rcm/indicator_bars.abs_mean_x[:]', '|mean x_a|'),
                ('/rcm/indicator_bars.std_x[:]', 'std x_a')], 'candidate node q', 'm')),
        row(xy('localiser scores over its candidates', '/rcm/location.candidate[:]',
               [('/rcm/location.score[:]', 'score')], 'candidate', 'score [-]'),
            trend('located element and confidence',
                  [('/rcm/location.element', 'element'),
                   ('/rcm/location.confidence', 'confidence'),
                   ('/rcm/location.detected', 'detected')], '-'),
            trend('detection statistic (max over q) and threshold',
                  [('/rcm/location.statistic_max', 'max T_q'),
                   ('/rcm/location.threshold', 'threshold')], '-')))
    xa_tab = column(
        xy('x_hat_a traces, last 1 s [m]', '/rcm/xa.t[:]',
           [('/rcm/xa.q08[:]', 'q08'), ('/rcm/xa.q16[:]', 'q16'), ('/rcm/xa.q24[:]', 'q24')],
           't [s]', 'm'),
        xy('x_hat_a spectrum q16 [m pp] (1 s, Hann)', '/rcm/xa.f_hz[:]',
           [('/rcm/xa.q16_pp[:]', 'q16')], 'frequency [Hz]', 'm pp'))

    def bode(k, quantity, unit, lines):
        return xy(f'{k}X {quantity} against speed [{unit}]', '/rcm/orders.speed_hz',
                  [(f'/rcm/orders.{p}_{k}x_{"pp_um" if unit == "um pp" else "lag_deg"}', p)
                   for p in LAYOUT_PROBES], 'speed [Hz]', unit, time_range='all', lines=lines)

    # every row (time range all): amplitude as lines, the lag as points (it wraps at 360)
    orders_tab = column(
        row(*(bode(k, 'amplitude', 'um pp', True) for k in LAYOUT_ORDERS)),
        row(*(bode(k, 'phase lag', 'deg', False) for k in LAYOUT_ORDERS)))
    diag_tab = row(
        fl.DiagnosticsSummaryPanel(config=fl.DiagnosticsSummaryConfig(
            topic_to_render='/diagnostics', sort_by_level=True, seconds_until_stale=5)),
        fl.DiagnosticsDetailPanel(config=fl.DiagnosticsDetailConfig(
            topic_to_render='/diagnostics', selected_hardware_id='rotor_crack_monitor',
            selected_name='localiser', seconds_until_stale=5)))
    layout = fl.Layout(
        content=fl.TabContainer(tabs=[
            fl.TabItem(title='Probes: orbits, spectra', content=probe_tab),
            fl.TabItem(title='Bank: indicators, location', content=bank_tab),
            fl.TabItem(title='x_hat_a', content=xa_tab),
            fl.TabItem(title='Orders: 1X, 2X against speed', content=orders_tab),
            fl.TabItem(title='Alarms (/diagnostics)', content=diag_tab)]),
        user_scripts={
            'orbits': fl.UserScript(name='orbits and probe spectra', source_code=ORBITS_TS),
            'indicators': fl.UserScript(name='indicators over the candidates',
                                        source_code=INDICATORS_TS),
            'location': fl.UserScript(name='located crack', source_code=LOCATION_TS),
            'xa': fl.UserScript(name='x_hat_a traces and spectrum', source_code=XA_TS),
            'orders': fl.UserScript(name='1X and 2X against speed', source_code=ORDERS_TS)})
    return json.loads(layout.to_json())


def write_layout(path=None) -> pathlib.Path:
    """Write `build_layout()` to `path` (default config/foxglove_layout.json of the source)."""
    path = pathlib.Path(path) if path else (
        pathlib.Path(__file__).resolve().parents[2] / 'config' / 'foxglove_layout.json')
    return jsonsafe.write(path, build_layout(), indent=1)


def main(args=None):
    """Run the bridge until SIGINT/SIGTERM."""
    return common.run(lambda: [Bridge()], args)


if __name__ == '__main__':
    raise SystemExit(main())
