# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
`observer_bank`: many `observer` nodes (one per candidate) in one process.

The nodes are separate ROS nodes (`observer_q01`, ...), each with its own topics, parameters
and diagnostics, exactly as if started one by one; sharing the process saves 31 interpreters,
builds the rig model and its reduction once, and does the work per rig message once
(`observer.BankPipeline`): the bank's own node holds one subscription per stream, checks and
assembles the blocks, runs one observer bank over all its candidates (speed-scheduled when the
monitor config has a schedule) and one set of indicator windows; each observer node publishes
its candidate's column. A publisher's `wait_for_subscribers` counts one per bank.
Several banks can split the candidates across processes or hosts (`candidates` parameter,
docs/multihost.md). `make_bank_nodes` builds the bank in a given namespace too: `monitor_host`
runs several machines' banks (and localisers) in one process with it.
"""

from rclpy.node import Node
from rclpy.parameter import Parameter

from rotor_crack_monitor.core.monitor import settings as settings_mod
from rotor_crack_monitor.nodes import common
from rotor_crack_monitor.nodes.observer import BankPipeline
from rotor_crack_monitor.nodes.observer import CONFIG_PARAMS
from rotor_crack_monitor.nodes.observer import Observer
from rotor_crack_monitor.nodes.observer import PARAMS as OBSERVER_PARAMS
from rotor_crack_monitor.nodes.observer import shared_models

PARAMS = CONFIG_PARAMS + (
    common.Param('candidates', [0], 'candidate nodes (1-based) hosted here; [0]: every '
                 'candidate of the monitor config (all nodes 1..n_elements when it lists none)',
                 read_only=True),
)


def make_bank_nodes(namespace: str = None, models: dict = None, known_elsewhere=(),
                    subscribe: bool = True) -> list:
    """
    Build the bank's parameter node and one Observer node per candidate.

    :param namespace: the nodes' namespace (one machine's); None: the process's.
    :param models: {files: SharedModels} shared by the machines of a process
        (`observer.shared_models`); None: the bank's own.
    :param known_elsewhere: parameter names declared by other nodes of the process.
    :param subscribe: subscribe to the rig streams now; False: the caller calls
        ``nodes[0].pipeline.subscribe()`` once the process's other nodes are built too.
    """
    where = {} if namespace is None else {'namespace': namespace}
    known = list(known_elsewhere)
    holder = Node('observer_bank', **where)
    p = common.declare_parameters(holder, PARAMS,
                                  known_elsewhere=[par.name for par in OBSERVER_PARAMS] + known)
    shared = shared_models(models, p['rig_config'], p['monitor_config'])
    shared.watch_rig_info(holder)
    candidates = list(dict.fromkeys(q for q in p['candidates'] if q))
    if not candidates:
        candidates = list(settings_mod.monitor_candidates(shared.monitor, shared.rig))
    n_nodes = shared.rig.shaft.n_nodes
    bad = [q for q in candidates if not 1 <= q <= n_nodes]
    if bad:
        raise ValueError(f'observer_bank: candidates {bad} are not nodes of the shaft '
                         f'(1..{n_nodes})')
    try:
        pipeline = BankPipeline(holder, shared, candidates)
    except ValueError as exc:
        raise ValueError(f'observer_bank: {exc}') from exc
    nodes = [holder]
    for q in pipeline.candidates:
        overrides = [Parameter('candidate', value=int(q)),
                     Parameter('rig_config', value=p['rig_config']),
                     Parameter('monitor_config', value=p['monitor_config'])]
        nodes.append(Observer(pipeline, node_name=f'observer_q{q:02d}',
                              known_elsewhere=[par.name for par in PARAMS] + known,
                              parameter_overrides=overrides, **where))
    holder.pipeline = pipeline
    if subscribe:   # last: a waiting rig starts only when every observer is built
        pipeline.subscribe()
    holder.get_logger().info(f'{len(candidates)} observers: candidates {candidates}')
    return nodes


def main(args=None):
    """Run the bank until SIGINT/SIGTERM."""
    return common.run(make_bank_nodes, args)


if __name__ == '__main__':
    raise SystemExit(main())
