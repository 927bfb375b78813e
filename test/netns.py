# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Test hosts made of Linux network namespaces, for running the ROS graph across "machines".

Layout made by :class:`TestHosts` (run as root; CI runs as root)::

    namespace rcmt<pid>x<k>-sw      bridge br0, ports p1 .. pN (the "switch")
    namespace rcmt<pid>x<k>-h1      lo, veth0 10.213.1.1/24  <-- veth -->  p1
    ...
    namespace rcmt<pid>x<k>-hN      lo, veth0 10.213.1.N/24  <-- veth -->  pN

Nothing is created in, or attached to, the root namespace: the veth pairs are created directly
inside the host and switch namespaces, so the machine's own interfaces (eth0) never see a
packet, and multicast discovery stays on the private bridge. The hosts share the file system,
including /dev/shm.

Environment of every process started on a host (:meth:`TestHosts.env`):

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (the ROS default) instead of the test suite's
  ``LOCALHOST``, so discovery multicasts on the hosts' subnet as between real machines;
* the run's ``ROS_DOMAIN_ID``;
* ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: the hosts share /dev/shm, and Fast DDS sends data
  through shared memory to participants it takes to be on the same machine. Fast DDS 2.14
  (Jazzy) derives that host id from the host name and the IPv4 addresses, which differ
  between the namespaces, so as measured (docs/multihost.md) the payload crosses the veth
  links without the variable too; with it, that no longer depends on how a Fast DDS version
  decides "same machine". The tests check the veth byte counters either way.

For discovery without multicast, :meth:`TestHosts.start_discovery_server` runs a Fast DDS
discovery server on a host, :meth:`TestHosts.discovery_client_env` is the environment of its
clients and :meth:`TestHosts.remove_multicast_route` takes multicast away from a host.

Usable as a context manager (e.g. from a benchmark) or through :func:`hosts_fixture` in tests.
The namespaces are always removed: on ``close()`` (context exit, fixture finaliser, also after
failures), and namespaces left by a crashed earlier run (whose PID no longer exists) are
removed when the next :class:`TestHosts` is created.
"""

import dataclasses
import itertools
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile

from graph_helpers import ProcessHandle
import yaml

from rotor_crack_monitor.launcher import discovery_server_command

PREFIX = 'rcmt'
SUBNET_PREFIX = '10.213.1'  # the project's own test hosts: 10.213.1.<host>/24
HOST_IFACE = 'veth0'
BRIDGE = 'br0'
_NAME_RE = re.compile(rf'^{PREFIX}(?P<pid>\d+)x\d+-(sw|h\d+)$')
_instances = itertools.count(1)
DISCOVERY_PORT = 11811  # Fast DDS's default discovery server port

# Variables that would keep discovery on loopback or pin it to peers; removed on the hosts.
_LOCAL_ONLY_VARS = ('ROS_LOCALHOST_ONLY', 'ROS_STATIC_PEERS', 'FASTRTPS_DEFAULT_PROFILES_FILE',
                    'FASTDDS_DEFAULT_PROFILES_FILE', 'ROS_DISCOVERY_SERVER')


def _ip(*args, check=True):
    """Run `ip <args>` and return its stdout; raise with stderr on failure."""
    proc = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)
    if check and proc.returncode != 0:
        raise RuntimeError(f'ip {" ".join(args)} failed ({proc.returncode}): '
                           f'{proc.stderr.strip()}')
    return proc.stdout


def list_namespaces():
    """Return the names of all named network namespaces (`ip netns list`)."""
    return [line.split()[0] for line in _ip('netns', 'list').splitlines() if line.strip()]


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _kill_namespace_processes(ns):
    """SIGKILL the processes still inside namespace `ns` (all started by this harness)."""
    for pid in _ip('netns', 'pids', ns, check=False).split():
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass


def _delete_namespace(ns):
    _kill_namespace_processes(ns)
    _ip('netns', 'delete', ns, check=False)


def remove_stale_namespaces():
    """
    Delete namespaces of this harness whose creating process no longer exists.

    :return: list of the deleted namespace names.
    """
    stale = []
    for ns in list_namespaces():
        match = _NAME_RE.match(ns)
        if match and not _pid_alive(int(match['pid'])):
            _delete_namespace(ns)
            stale.append(ns)
    return stale


@dataclasses.dataclass(frozen=True)
class Host:
    """One test host: a network namespace with `veth0` on the switch."""

    index: int  # 1-based
    ns: str  # network namespace name
    address: str  # IPv4 address of veth0, without the prefix length
    port: str  # the switch-side end of its veth pair (in the switch namespace)


@dataclasses.dataclass(frozen=True)
class LinkCounters:
    """Interface counters of a host's veth0 (kernel statistics)."""

    rx_bytes: int
    tx_bytes: int
    rx_packets: int
    tx_packets: int

    def __sub__(self, other):
        """Return the growth from `other` (earlier) to self."""
        return LinkCounters(*(getattr(self, f.name) - getattr(other, f.name)
                              for f in dataclasses.fields(self)))


class HostProcess(ProcessHandle):
    """
    A process running inside a test host; same interface as graph_helpers.NodeProcess.

    `ip netns exec` execs the command (no fork), so ``proc.pid`` is the node's own PID and
    SIGINT reaches the interpreter.
    """

    def __init__(self, host, argv, env, log_path, name):
        """Start `argv` inside `host`, its output going to `log_path`."""
        self.host = host
        super().__init__(['ip', 'netns', 'exec', host.ns, *argv], env, log_path,
                         f'{name}@h{host.index}')


class TestHosts:
    """
    N test hosts joined by one switch; a context manager.

    :param n_hosts: number of hosts (1..250).
    :param workdir: directory for params files and process logs; a temporary directory
        (removed on close) when None.
    :param domain_id: ROS_DOMAIN_ID of the processes; default: the environment's, else 0.
    :param transports: value of FASTDDS_BUILTIN_TRANSPORTS on the hosts; None leaves Fast DDS
        at its default (UDP + shared memory), for comparisons (docs/multihost.md).
    :param python: interpreter for node processes (default: this one).
    """

    __test__ = False  # not a pytest test class

    def __init__(self, n_hosts, workdir=None, domain_id=None, transports='UDPv4',
                 python=sys.executable):
        """Record the settings; the namespaces are made on __enter__ (or create())."""
        if not 1 <= n_hosts <= 250:
            raise ValueError(f'n_hosts must be 1..250, got {n_hosts}')
        self.n_hosts = n_hosts
        self._tmp = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix='rcm_hosts_')
            workdir = self._tmp.name
        self.workdir = pathlib.Path(workdir)
        self.domain_id = int(domain_id if domain_id is not None
                             else os.environ.get('ROS_DOMAIN_ID', '0'))
        self.transports = transports
        self.python = python
        self.base = f'{PREFIX}{os.getpid()}x{next(_instances)}'
        self.switch_ns = f'{self.base}-sw'
        self.hosts = [Host(i, f'{self.base}-h{i}', f'{SUBNET_PREFIX}.{i}', f'p{i}')
                      for i in range(1, n_hosts + 1)]
        self._created = []
        self._processes = []
        self.stale_removed = []  # namespaces of crashed runs removed by create()

    # --- set-up and tear-down ---

    def create(self):
        """Remove stale namespaces, then create the switch and the hosts."""
        if os.geteuid() != 0:
            raise RuntimeError('TestHosts needs root (ip netns add); CI runs as root')
        self.stale_removed = remove_stale_namespaces()
        try:
            self._add_ns(self.switch_ns)
            _ip('-n', self.switch_ns, 'link', 'add', BRIDGE, 'type', 'bridge',
                'stp_state', '0', 'forward_delay', '0', 'mcast_snooping', '0')
            _ip('-n', self.switch_ns, 'link', 'set', 'lo', 'up')
            _ip('-n', self.switch_ns, 'link', 'set', BRIDGE, 'up')
            for host in self.hosts:
                self._add_host(host)
        except BaseException:
            self.close()
            raise
        return self

    def _add_ns(self, ns):
        _ip('netns', 'add', ns)
        self._created.append(ns)
        # IPv6 off: its neighbour discovery and MLD chatter would blur the veth counters.
        for key in ('all', 'default'):
            _ns_sysctl(ns, f'net.ipv6.conf.{key}.disable_ipv6=1')

    def _add_host(self, host):
        self._add_ns(host.ns)
        # Created inside the switch namespace with its peer moved straight into the host:
        # no interface ever appears in the root namespace.
        _ip('-n', self.switch_ns, 'link', 'add', host.port, 'type', 'veth',
            'peer', 'name', HOST_IFACE, 'netns', host.ns)
        _ip('-n', self.switch_ns, 'link', 'set', host.port, 'master', BRIDGE)
        _ip('-n', self.switch_ns, 'link', 'set', host.port, 'up')
        _ip('-n', host.ns, 'link', 'set', 'lo', 'up')
        _ip('-n', host.ns, 'addr', 'add', f'{host.address}/24', 'dev', HOST_IFACE)
        _ip('-n', host.ns, 'link', 'set', HOST_IFACE, 'up')
        # DDS discovery multicasts to 239.255.0.1; route it to the switch (no default route).
        _ip('-n', host.ns, 'route', 'add', '224.0.0.0/4', 'dev', HOST_IFACE)

    def close(self):
        """Stop every process started on the hosts, then delete all namespaces."""
        errors = []
        for proc in self._processes:
            try:
                proc.stop(timeout=10.0)
            except AssertionError as exc:
                errors.append(str(exc))
            except Exception as exc:  # a log file that is already closed, etc.
                errors.append(f'{proc.module}: {exc}')
        self._processes = []
        for ns in reversed(self._created):
            _delete_namespace(ns)
        self._created = []
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
        return errors

    def __enter__(self):
        """Create the hosts."""
        return self.create()

    def __exit__(self, exc_type, exc, tb):
        """Remove the hosts (always)."""
        self.close()
        return False

    # --- processes ---

    def host(self, host):
        """Return the Host for a 1-based index (or the Host itself)."""
        if isinstance(host, Host):
            return host
        if not 1 <= host <= self.n_hosts:
            raise IndexError(f'host {host} not in 1..{self.n_hosts}')
        return self.hosts[host - 1]

    def env(self, extra=None):
        """
        Return the environment for a process on a host: default (subnet) discovery.

        The calling environment is kept (PATH, AMENT_PREFIX_PATH, OPENBLAS_NUM_THREADS...),
        minus the localhost-only settings; ROS_DOMAIN_ID and FASTDDS_BUILTIN_TRANSPORTS are
        set; `extra` (dict) is applied last.
        """
        env = dict(os.environ)
        for var in _LOCAL_ONLY_VARS:
            env.pop(var, None)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)
        if self.transports is not None:
            env['FASTDDS_BUILTIN_TRANSPORTS'] = self.transports
        env.update(extra or {})
        return env

    def start_command(self, host, argv, name, env=None):
        """
        Start any command inside `host` (e.g. a small listener script).

        :param host: 1-based host index or Host.
        :param argv: command and arguments (list of str).
        :param name: label for the log file (`<name>_h<i>.log` in workdir).
        :param env: extra environment variables (dict) on top of :meth:`env`.
        :return: :class:`HostProcess`, stopped by :meth:`close` if still running.
        """
        host = self.host(host)
        log_path = self.workdir / f'{name}_h{host.index}.log'
        proc = HostProcess(host, [str(a) for a in argv], self.env(env), log_path, name)
        self._processes.append(proc)
        return proc

    def start_on(self, host, module, params, node_name=None, extra_args=(), env=None):
        """
        Start node `rotor_crack_monitor.nodes.<module>` inside `host`, like NodeProcess.

        :param host: 1-based host index or Host.
        :param module: node module name, e.g. ``'recorder'`` or ``'observer_bank'``.
        :param params: dict of ros__parameters, written to a params file
            (``--ros-args --params-file``).
        :param node_name: label for the params and log files (default: module); use distinct
            names for two processes of one module.
        :param extra_args: arguments before ``--ros-args``.
        :param env: extra environment variables (dict).
        :return: :class:`HostProcess`.
        """
        host = self.host(host)
        name = node_name or module
        params_file = self.workdir / f'{name}_h{host.index}_params.yaml'
        params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}))
        argv = [self.python, '-m', f'rotor_crack_monitor.nodes.{module}', *extra_args,
                '--ros-args', '--params-file', str(params_file)]
        return self.start_command(host, argv, name, env)

    def start_discovery_server(self, host, port=DISCOVERY_PORT, name='discovery_server'):
        """
        Start a Fast DDS discovery server (server id 0) on `host`, listening on its veth0.

        The command and its library path: `launcher.discovery_server_command` (the binary
        itself, not the `fastdds discovery` wrapper, so a SIGKILL reaches the server).
        """
        host = self.host(host)
        argv, extra_env = discovery_server_command(host.address, port)
        return self.start_command(host, argv, name, extra_env)

    def discovery_client_env(self, server_host, port=DISCOVERY_PORT):
        """Return the extra environment that makes a node a client of that server."""
        return {'ROS_DISCOVERY_SERVER': f'{self.host(server_host).address}:{port}'}

    # --- links ---

    def remove_multicast_route(self, host):
        """
        Delete the host's 224.0.0.0/4 route: no multicast can leave it any more.

        The hosts have no default route, so a multicast send fails (ENETUNREACH), as on
        networks that drop multicast.
        """
        _ip('-n', self.host(host).ns, 'route', 'del', '224.0.0.0/4', 'dev', HOST_IFACE)

    def multicast_routable(self, host, group='239.255.0.1'):
        """Return True if the host has a route to the multicast `group`."""
        proc = subprocess.run(['ip', '-n', self.host(host).ns, 'route', 'get', group],
                              capture_output=True, text=True, timeout=30)
        return proc.returncode == 0

    def counters(self, host, iface=HOST_IFACE):
        """
        Return the kernel counters of an interface of a host (default: its veth0).

        Everything a host exchanges with another host crosses its veth0; loopback and shared
        memory traffic does not. ``iface='lo'`` gives the host's loopback counters.
        """
        host = self.host(host)
        info = json.loads(_ip('-n', host.ns, '-j', '-s', 'link', 'show', 'dev', iface))
        stats = info[0]['stats64']
        return LinkCounters(stats['rx']['bytes'], stats['tx']['bytes'],
                            stats['rx']['packets'], stats['tx']['packets'])

    def all_counters(self):
        """Return {host index: LinkCounters} for every host."""
        return {h.index: self.counters(h) for h in self.hosts}

    def set_link(self, host, up):
        """
        Plug (up=True) or unplug (False) the host's cable: its switch port up or down.

        The host's veth0 loses its carrier. A Fast DDS participant started while its
        interface has no carrier uses loopback only and does not join later (measured with
        Fast DDS 2.14), so unplug this way only after the nodes are running; see
        :meth:`set_switch_port` for isolating a host from the start.
        """
        host = self.host(host)
        _ip('-n', self.switch_ns, 'link', 'set', host.port, 'up' if up else 'down')

    def set_switch_port(self, host, connected):
        """
        Connect (True) or isolate (False) the host's switch port: in or out of the bridge.

        The host keeps its carrier (its interface looks fine) but no frame reaches the other
        hosts while isolated, like a switch port in a VLAN of its own.
        """
        host = self.host(host)
        if connected:
            _ip('-n', self.switch_ns, 'link', 'set', host.port, 'master', BRIDGE)
        else:
            _ip('-n', self.switch_ns, 'link', 'set', host.port, 'nomaster')


def _ns_sysctl(ns, setting):
    subprocess.run(['ip', 'netns', 'exec', ns, 'sysctl', '-q', '-w', setting],
                   capture_output=True, check=True, timeout=30)


def hosts_fixture(n_hosts, **kwargs):
    """
    Return a pytest fixture yielding an open :class:`TestHosts` with `n_hosts` hosts.

    Use at module level: ``hosts = netns.hosts_fixture(3)``; the test then takes ``hosts``.
    The workdir is the test's tmp_path; the hosts are removed after the test, also on failure.
    """
    import pytest

    @pytest.fixture
    def _fixture(tmp_path):
        with TestHosts(n_hosts, workdir=tmp_path, **kwargs) as hosts:
            yield hosts

    return _fixture
