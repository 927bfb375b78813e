# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`monitor_host`: several machines' observer banks and localisers in one process.

One machine is one namespace (``/m01``: its ``rig/*`` streams in, its
``crack_monitor/qNN/*`` and ``crack_monitor/location`` out, its nodes' statuses on
``/diagnostics`` with the machine's ``hardware_id``). For every namespace of `namespaces`
this process builds exactly what an `observer_bank` and a `localiser` started with ``-r
__ns:=<namespace>`` would (`observer_bank.make_bank_nodes`, `localiser.Localiser`: the same
code, given the namespace), and spins all of them in one executor. Machines naming the same
``rig_config`` and ``monitor_config`` share the rig model and its reduction
(`observer.shared_models`); each has its own bank, its own pipeline and its own judge.

Why: a machine's monitor costs little arithmetic (the offline monitor: about 10 ms of CPU per
second of data), but each process adds an interpreter, an executor and a DDS participant
with its discovery traffic to every other; on a small host the fleet's cost is then the
processes', not the maths' (`bench fleet`, docs/results/README.md). The localiser still
subscribes to its bank's indicator topics (no shortcut inside the process: the graph is
the one separate processes make).

Parameters: `namespaces` here; the banks' and localisers' own parameters (`rig_config`,
`monitor_config`, `candidates`, ... docs/parameters.md) reach every node from ``-p`` or a
params file's ``/**`` section, or one machine's from a ``/m01/localiser:`` section. Do not
combine with ``-r __ns:=`` (it would move every node of the process into one namespace).
"""

import gc

from rclpy.node import Node

from rotor_crack_monitor import launcher
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes import localiser
from rotor_crack_monitor.nodes import observer
from rotor_crack_monitor.nodes import observer_bank

PARAMS = (
    common.Param('namespaces', [''], 'machines hosted here, one namespace each (absolute: '
                 "['/m01', '/m02']); each gets an observer bank and a localiser",
                 read_only=True),
)


def _names(params) -> list:
    return [p.name for p in params]


def make_host_nodes() -> list:
    """Build the host's parameter node and every machine's bank and localiser nodes."""
    holder = Node('monitor_host')
    others = (_names(observer_bank.PARAMS) + _names(observer.PARAMS)
              + _names(localiser.PARAMS))
    p = common.declare_parameters(holder, PARAMS, known_elsewhere=others)
    namespaces = [launcher.check_namespace(n) for n in p['namespaces'] if n.strip('/')]
    if not namespaces:
        raise ValueError("monitor_host: give the machines' namespaces (parameter namespaces)")
    if len(set(namespaces)) != len(namespaces):
        raise ValueError(f'monitor_host: a namespace given twice in {namespaces}')
    known = _names(PARAMS) + others
    models = {}   # one SharedModels per (rig_config, monitor_config) in this process
    nodes = [holder]
    banks = []
    for ns in namespaces:
        banks.append(observer_bank.make_bank_nodes(ns, models, known, subscribe=False))
        nodes += banks[-1]
        nodes.append(localiser.Localiser(models, known, namespace=ns))
    for bank in banks:   # last: a waiting player starts only when every machine is built
        bank[0].pipeline.subscribe()
    # The models, banks and nodes live as long as the process: kept out of the collector's
    # full passes, which walked them all (68 ms for 4 machines, measured) in the middle of
    # some block's callback
    gc.collect()
    gc.freeze()
    holder.get_logger().info(f'{len(namespaces)} machines: {", ".join(namespaces)}')
    return nodes


def main(args=None):
    """Run the machines' banks and localisers until SIGINT/SIGTERM."""
    return common.run(make_host_nodes, args)


if __name__ == '__main__':
    raise SystemExit(main())
