# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
The public API: what the commands do, as functions returning typed results. No ROS graph.

A notebook gets the same verdict as the command line and the live graph::

    from rotor_crack_monitor import api
    result = api.analyze('bags/crack_e16_mu040')
    result.verdict.detected, result.verdict.located_element, result.verdict.first_alarm_t_s
    print(result.to_json())

- `analyze(bag)` -> `core.monitor.offline.Analysis` (``to_dict()``, ``to_json()``);
- `calibrate(bags, out=...)` -> `core.monitor.learn.Calibration`;
- `report(bag, out_dir)` -> `Report` (the HTML page and its analysis);
- `read_bag(bag)` -> `BagRecord` (the record, the rig model chosen for it, its metadata).

Each ``commands/*`` module only parses its arguments, calls one of these and prints. The
configuration a bag is judged with: the rig is the bag's own (the ``rig`` of ``/rig/info``,
else config/rig.yaml; ``rig_config`` overrides it with a warning naming the differences);
the monitor settings are ``config`` when given, else those the baseline was learned with
when a baseline is given (so a calibrated machine is judged as it was calibrated), else those
made for the bag's rig (`rig_monitor_path`: the ``monitor_config`` that ``rig_config`` names,
else the one ``/rig/info`` carries, e.g. ``compressor_monitor.yaml`` for a bag recorded on
config/compressor.yaml), else config/monitor.yaml (with a warning naming the file when the
bag's rig is a packaged rotor with settings of its own: `config.known_rig_monitor`, the rule
the live nodes follow too).
"""

import contextlib
from dataclasses import dataclass
from dataclasses import field
import math
import pathlib
import warnings as pywarnings

from rotor_crack_monitor.core import jsonsafe


@dataclass
class BagRecord:
    """A bag read for the monitor: ``record``, its ``rig`` (RigConfig), ``info``, ``warnings``."""

    record: object
    rig: object
    info: dict
    warnings: list = field(default_factory=list)


@dataclass
class Report:
    """A written report: ``html_path``, ``json_path``, the page's size [B] and its `Analysis`."""

    html_path: pathlib.Path
    json_path: pathlib.Path
    size_bytes: int
    analysis: object

    def to_dict(self) -> dict:
        """Return the analysis JSON object written beside the page."""
        return self.analysis.to_dict()

    def to_json(self) -> str:
        """Return `to_dict` as strict JSON."""
        return jsonsafe.dumps(self.to_dict())


def bag_rig(bag_path, rig_config=None, info=None):
    """
    Return ``(rig, warnings)``: the rig model to analyse a bag with (module docstring).

    :param info: the bag's run metadata if already read (`io.bag.read_rig_info`).
    :raises ConfigError: the bag's rig configuration is invalid (and not overridden), or
        ``rig_config`` is.
    """
    from rotor_crack_monitor.core.model.config import config_differences
    from rotor_crack_monitor.core.model.config import ConfigError
    from rotor_crack_monitor.core.model.config import load_rig
    from rotor_crack_monitor.core.model.config import rig_from_dict
    from rotor_crack_monitor.io.bag import read_records_info
    from rotor_crack_monitor.io.bag import record_label
    from rotor_crack_monitor.io.contract import RIG_INFO_TOPIC

    info = read_records_info(bag_path) if info is None else info
    source = f'{record_label(bag_path)}: {RIG_INFO_TOPIC} rig'
    if rig_config is None:
        if info.get('rig') is None:
            return load_rig(), []
        return rig_from_dict(info['rig'], source), []
    rig = load_rig(rig_config)
    if info.get('rig') is None:
        return rig, []
    try:
        own = rig_from_dict(info['rig'], source)
    except ConfigError as exc:
        return rig, [f'the rig configuration in the bag is invalid ({exc}); using '
                     f'--rig-config {rig_config}']
    differ = config_differences(own, rig)
    if not differ:
        return rig, []
    return rig, [f'--rig-config {rig_config} differs from the rig configuration the bag was '
                 f'recorded with ({RIG_INFO_TOPIC}) in {", ".join(differ)}; analysing with '
                 '--rig-config']


def rig_monitor_path(bag_path, rig_config=None, info=None, warnings=None):
    """
    Return the monitor YAML made for a bag's rig, or None (then config/monitor.yaml).

    The ``monitor_config`` the rig file ``rig_config`` names, else the one the bag's
    ``/rig/info`` carries (`simulate` and the rig node copy it there from the rig file the
    bag was recorded with); a packaged config file name either way. The rule is
    `config.known_rig_monitor`, the live nodes' too.

    :param info: the bag's run metadata if already read (`io.bag.read_rig_info`).
    :param warnings: a list the warning is appended to when the bag's rig is a packaged rotor
        with monitor settings its ``/rig/info`` does not name (a bag recorded before the key
        existed), or None.
    :raises ConfigError: the name is not a packaged config file (the message names where it
        comes from and says to give ``--config``).
    """
    from rotor_crack_monitor.core.model.config import known_rig_monitor
    from rotor_crack_monitor.io.bag import read_records_info
    from rotor_crack_monitor.io.bag import record_label
    from rotor_crack_monitor.io.contract import RIG_INFO_TOPIC

    info = read_records_info(bag_path) if info is None else info
    path, said = known_rig_monitor(rig_config, info,
                                   f'{record_label(bag_path)}: {RIG_INFO_TOPIC}')
    if warnings is not None:
        warnings += said
    return path


@contextlib.contextmanager
def _pointing(said: list):
    """Add the warnings `said` (`rig_monitor_path`: the file to give) to a ValueError."""
    try:
        yield
    except ValueError as exc:
        if not said:
            raise
        raise ValueError(f'{exc}; {"; ".join(said)}') from None


def read_bag(bag, rig_config=None, rig=None, info=None, gap_factor=None) -> BagRecord:
    """
    Read a rig record with the rig model chosen for it (`bag_rig`), or `rig` (RigConfig).

    :param bag: a bag directory (one file or split by the recorder), a folder of bag
        directories, or a list of either: one record, the bags joined in time order
        (`io.bag.read_rig_records`: overlaps and gaps beyond the gap rule are refused).
    :param info: the record's run metadata if already read (`io.bag.read_records_info`).
    :param gap_factor: the gap rule between bags [sample periods]; None: the default
        ``stream.gap_factor`` of the monitor settings.
    """
    from rotor_crack_monitor.core.monitor.settings import StreamSettings
    from rotor_crack_monitor.io.bag import read_records_info
    from rotor_crack_monitor.io.bag import read_rig_records

    info = read_records_info(bag) if info is None else info
    warnings = []
    if rig is None:
        rig, warnings = bag_rig(bag, rig_config, info)
    gap = StreamSettings().gap_factor if gap_factor is None else gap_factor
    return BagRecord(read_rig_records(bag, rig, gap), rig, info, warnings)


def monitor_and_baseline(config=None, baseline=None, rig=None,
                         accept_modified_baseline: bool = False, rig_monitor=None):
    """
    Return ``(MonitorConfig, baseline or None)`` for judging (module docstring).

    :param config: monitor YAML path, or None; ``baseline``: a baseline file path or None;
    :param rig: the RigConfig the baseline must have been learned on.
    :param rig_monitor: the monitor YAML made for the rig (`rig_monitor_path`) or None: used
        when neither ``config`` nor ``baseline`` decides.
    :param accept_modified_baseline: load a baseline modified since calibration (with a
        warning; its values are checked all the same).
    :raises BaselineError: the baseline is unusable, implausible, modified since calibration
        or learned with other configurations.
    """
    from rotor_crack_monitor.core.monitor import baseline as baselines
    from rotor_crack_monitor.core.monitor.settings import load_monitor

    if baseline is None:
        return load_monitor(config if config is not None else rig_monitor), None
    if config is None:
        with pywarnings.catch_warnings():
            pywarnings.simplefilter('ignore')   # the load below says it all again
            monitor = baselines.stored_monitor(baselines.load_baseline(
                baseline, baselines.fingerprint(rig, None)[0],
                accept_modified=accept_modified_baseline))
    else:
        monitor = load_monitor(config)
    base = baselines.load_baseline(baseline, *baselines.fingerprint(rig, monitor),
                                   monitor.health, accept_modified_baseline)
    return monitor, base


def analyze(bag, baseline=None, config=None, rig_config=None, progress=None,
            keep_outputs: bool = False, accept_modified_baseline: bool = False):
    """
    Judge a rig bag as the live graph would; return the `Analysis`.

    :param bag: rosbag2 directory with the rig streams, split or not, a folder of them or a
        list: one record (`read_bag`).
    :param baseline: learned baseline file (`calibrate`) or None (configured-noise detector).
    :param config: monitor YAML or None (module docstring); ``rig_config``: rig YAML or None.
    :param progress: optional wrapper of the block iterator, ``progress(blocks, n)``.
    :param keep_outputs: keep the bank's x_hat_a, v_hat_a of the whole record (``outputs``).
    :param accept_modified_baseline: judge against a baseline file modified since
        calibration (refused otherwise; a warning names it).
    """
    from rotor_crack_monitor.core.monitor.offline import analyze_record
    from rotor_crack_monitor.io.bag import read_records_info

    info = read_records_info(bag)
    rig, warnings = bag_rig(bag, rig_config, info)
    said = []   # the rig's own monitor settings, not named by the bag: what to give
    # the baseline is checked before the bag is read: a bad file costs nothing
    rig_monitor = (rig_monitor_path(bag, rig_config, info, said)
                   if config is None and baseline is None else None)
    monitor, base = monitor_and_baseline(config, baseline, rig, accept_modified_baseline,
                                         rig_monitor)
    read = read_bag(bag, rig=rig, info=info, gap_factor=monitor.stream.gap_factor)
    with _pointing(said):
        result = analyze_record(read.record, monitor, rig, base, progress, keep_outputs)
    result.warnings = warnings + said + result.warnings
    result.info = info
    return result


def calibrate(bags, out=None, slow_roll=None, config=None, rig_config=None, progress=None,
              leave_out_not_ok: bool = False, extend=None):
    """
    Learn a baseline from healthy bags of one machine; write it to `out` (never overwritten).

    :param leave_out_not_ok: leave the windows over NOT OK channels out (with a warning)
        instead of refusing the bag (`core.monitor.learn`).
    :param extend: a constant-speed baseline file to extend with the bags (`core.monitor.learn`
        item 6): learned from its stored windows and theirs, with its monitor configuration
        unless ``config`` is given (which must then match it); the file is not changed.
    :raises ValueError: `out` exists, the bags are of different rigs, or (BaselineError)
        they cannot give a baseline: a bag given twice, with NOT OK channels, looking
        changed against the others, too short (the message says what to do).
    """
    from rotor_crack_monitor.core.model.config import config_differences
    from rotor_crack_monitor.core.monitor.learn import learn_from_records
    from rotor_crack_monitor.core.monitor.settings import load_monitor

    from rotor_crack_monitor.io.bag import record_label

    records = list(bags)     # each: a bag (split or not), a folder of bags or a list of bags
    bags = [record_label(b) for b in records]
    if out is not None and pathlib.Path(out).exists():
        raise ValueError(f'{out} exists: choose another --out (a baseline is never '
                         'overwritten)')
    monitor = None if config is None else load_monitor(config)   # a bad file costs nothing
    gap = None if monitor is None else monitor.stream.gap_factor
    reads = [read_bag(b, rig_config, gap_factor=gap) for b in records]   # as analyze chooses
    rig = reads[0].rig
    warnings = []
    for bag, read in zip(bags, reads):
        warnings += [f'{bag}: {w}' for w in read.warnings]
        differ = config_differences(rig, read.rig)
        if differ:
            raise ValueError(f'{bag} was recorded on another rig than {bags[0]} (differs '
                             f'in {", ".join(differ[:5])}): calibrate one machine at a time')
    # as analyze chooses the settings (the bags are of one rig, so the first bag's decides)
    said = []   # the rig's own monitor settings, not named by the bags: what to give
    base = None
    if extend is not None:    # its configurations, checked against the bags' rig
        monitor, base = monitor_and_baseline(config, extend, rig)
    elif monitor is None:
        monitor = load_monitor(rig_monitor_path(records[0], rig_config, reads[0].info, said))
    warnings += said
    slow = read_bag(slow_roll, rig=rig).record if slow_roll else None
    with _pointing(said):
        result = learn_from_records([r.record for r in reads], monitor, rig, tuple(bags),
                                    slow, progress, leave_out_not_ok, base)
    if out is not None:
        result.baseline.save(out)
        result.summary['file'] = str(out)
    result.warnings = warnings + result.warnings
    return result


def report(bag, out_dir, baseline=None, config=None, rig_config=None,
           trend_window_s: float = 0.25, progress=None,
           accept_modified_baseline: bool = False) -> Report:
    """
    Write ``out_dir/report.html`` and ``out_dir/analysis.json``; return the `Report`.

    The verdict is `analyze`'s on the same bag, baseline and configuration (one pass).
    """
    from rotor_crack_monitor.reporting.html_report import render_report

    out = pathlib.Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f'--out {out}: exists and is not a directory')
    if not 0.0 < trend_window_s < math.inf:
        raise ValueError(f'--trend-window must be > 0 s and finite, got {trend_window_s!r}')
    result = analyze(bag, baseline, config, rig_config, progress, keep_outputs=True,
                     accept_modified_baseline=accept_modified_baseline)
    page = render_report(bag, result, trend_window_s)   # a list or folder: every bag's
    try:
        out.mkdir(parents=True, exist_ok=True)
        html_path = out / 'report.html'
        html_path.write_text(page, encoding='utf-8')
        json_path = jsonsafe.write(out / 'analysis.json', result.to_dict())
    except OSError as exc:
        raise ValueError(f'--out {out}: cannot write the report ({exc.strerror})') from None
    return Report(html_path, json_path, len(page.encode('utf-8')), result)
