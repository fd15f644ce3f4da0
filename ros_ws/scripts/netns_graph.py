#!/usr/bin/env python3
"""Run the swarm graph split over network namespaces of this machine, as over several hosts.

A swarm is many computers: the robots (driver), a base station (policies), a workstation
(recorder, trainer), joined by WiFi. This script makes that layout on one Linux machine with
network namespaces, each standing in for one host, joined by veth pairs to one bridge (the
access point):

    robot host        ns <tag>-robot   10.231.0.2   sim_node (the simulator or a driver)
    policy host       ns <tag>-policy  10.231.0.3   every policy_node (but those of --own-host)
    robot k's host    ns <tag>-k<k>    10.231.0.<10+k>  policy_node of robot k (--own-host k)
    workstation       ns <tag>-ws      10.231.0.1   the launcher, recorder_node, trainer_node,
                                                    and the discovery server

Every node runs with ros_ws/config/fastdds_netns.xml (UDPv4 only, so that no sample goes
through the shared memory these namespaces share, and 100 ms heartbeats as fastdds_graph.xml),
so all traffic between hosts crosses the veth links; the byte counters of each link are
printed at the end. Discovery (--discovery):

* ``multicast``: Fast DDS's default simple discovery (multicast on the bridge).
* ``server``: a Fast DDS discovery server (``fast-discovery-server``, from the ROS wheels) on
  the workstation, as on WiFi, where multicast is often unreliable. The bridge then forwards
  no multicast at all, so discovery can only work through the server. The simulator is a
  plain client (ROS_DISCOVERY_SERVER); the policy nodes, the recorder, the trainer and the
  launcher's probe are super clients (ROS_SUPER_CLIENT=TRUE): they look up the publishers of a
  topic before subscribing to it (to follow the offered QoS) or count the whole graph, which
  a plain client, told only about endpoints that match its own, cannot.

Everything after this script's own options goes to ros_ws/scripts/launch_graph.py (which runs
inside the workstation namespace and starts each node through ``ip netns exec``), e.g.:

    sudo python ros_ws/scripts/netns_graph.py --discovery server -- \\
        --task searching --num-robots 3 --episodes 1 --episode-steps 200 --record /tmp/bag

Exit codes are the launcher's (0 done, 1 a node failed, 3 incomplete recording, 130/143 by
signal), and 2 when the namespaces cannot be made (not root, no ``ip``, no kernel support)
or the discovery server does not start. Every exit path (normal end, error, Ctrl-C, SIGTERM)
stops the processes and deletes the namespaces and the bridge; names carry this process's pid,
so parallel runs do not clash, and a run that was SIGKILLed is swept by the next run (its
namespaces and bridge carry a pid that no longer exists).
"""
from __future__ import annotations

import argparse
import atexit
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
NETNS_PROFILE = REPO / "ros_ws" / "config" / "fastdds_netns.xml"
SPEC_ENV = "SWARM_NETNS_SPEC"
SUBNET = "10.231.0"
DS_PORT = 11811
NS_RE = re.compile(r"^swirl(\d+)-")
BRIDGE_RE = re.compile(r"^sw(\d+)br$")
DISCOVERY = ("multicast", "server")


class NetnsError(RuntimeError):
    """The namespaces, links or the discovery server could not be set up (exit code 2)."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run `ip ARGS`; raise NetnsError naming the command and ip's message if it fails."""
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if check and proc.returncode != 0:
        raise NetnsError(f"`ip {' '.join(args)}` failed: {proc.stderr.strip() or f'exit code {proc.returncode}'}")
    return proc


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass
class Host:
    """One namespace standing in for a host: its name, address and the root-side link end."""

    role: str          # robot | policy | ws | k<index>
    netns: str
    address: str
    link: str          # root-side veth end (on the bridge); `ip link set <link> down` cuts the host off


@dataclass
class Topology:
    """The namespaces, veth links and bridge of one run (all names carry `owner`'s pid)."""

    own_hosts: Sequence[int] = ()
    multicast: bool = True        # False: the bridge forwards no multicast (discovery server runs)
    owner: int = field(default_factory=os.getpid)
    hosts: dict[str, Host] = field(default_factory=dict)
    bridge: str = ""
    created: bool = False

    def __post_init__(self) -> None:
        self.bridge = f"sw{self.owner}br"
        roles = [("ws", 1), ("robot", 2), ("policy", 3)] + [(f"k{k}", 10 + k) for k in sorted(set(self.own_hosts))]
        for role, last in roles:
            if last > 254:
                raise ValueError(f"--own-host {role[1:]} is too large (at most 244)")
            tag = role[0] if role in ("ws", "robot", "policy") else role
            self.hosts[role] = Host(role, f"swirl{self.owner}-{role}", f"{SUBNET}.{last}", f"sw{self.owner}{tag}")

    # -- make and remove -------------------------------------------------------------------
    @staticmethod
    def preflight() -> None:
        """Raise NetnsError saying why namespaces cannot be made here (root, ip, kernel)."""
        if not sys.platform.startswith("linux"):
            raise NetnsError(f"network namespaces need Linux (this is {sys.platform})")
        if shutil.which("ip") is None:
            raise NetnsError("the `ip` command (iproute2) is not installed")
        if os.geteuid() != 0:
            raise NetnsError(f"network namespaces need root (running as uid {os.geteuid()}); "
                             "run as root or with sudo")

    @staticmethod
    def sweep_stale() -> list[str]:
        """Delete namespaces and bridges left by runs whose process is gone (SIGKILLed)."""
        removed = []
        listing = _ip("netns", "list", check=False).stdout.split("\n")
        for line in listing:
            name = line.split(" ")[0].strip()
            m = NS_RE.match(name)
            if m and not _pid_alive(int(m.group(1))):
                _kill_netns_pids(name)
                if _ip("netns", "del", name, check=False).returncode == 0:
                    removed.append(name)
        for line in _ip("-o", "link", "show", "type", "bridge", check=False).stdout.splitlines():
            parts = line.split(":")
            name = parts[1].strip() if len(parts) > 1 else ""
            m = BRIDGE_RE.match(name)
            if m and not _pid_alive(int(m.group(1))):
                if _ip("link", "del", name, check=False).returncode == 0:
                    removed.append(name)
        return removed

    def create(self) -> None:
        """Make the bridge and one namespace per host, each linked to the bridge by a veth pair:
        `lo` up, `eth0` with the host's address, a route for multicast."""
        self.preflight()
        stale = self.sweep_stale()
        if stale:
            print(f"[netns_graph] removed what SIGKILLed runs left: {', '.join(stale)}", file=sys.stderr, flush=True)
        self.created = True           # from here on, destroy() has something to undo
        _ip("link", "add", "name", self.bridge, "type", "bridge")
        # No IGMP snooping: without a querier it can stop forwarding multicast after a while.
        _ip("link", "set", "dev", self.bridge, "type", "bridge", "mcast_snooping", "0")
        _ip("link", "set", self.bridge, "up")
        for h in self.hosts.values():
            _ip("netns", "add", h.netns)
            inner = f"sw{self.owner}i"
            _ip("link", "add", h.link, "type", "veth", "peer", "name", inner)
            _ip("link", "set", inner, "netns", h.netns)
            _ip("-n", h.netns, "link", "set", inner, "name", "eth0")
            _ip("-n", h.netns, "addr", "add", f"{h.address}/24", "dev", "eth0")
            _ip("-n", h.netns, "link", "set", "lo", "up")
            _ip("-n", h.netns, "link", "set", "eth0", "up")
            _ip("-n", h.netns, "route", "add", "224.0.0.0/4", "dev", "eth0")
            _ip("link", "set", h.link, "master", self.bridge)
            if not self.multicast:
                _ip("link", "set", "dev", h.link, "type", "bridge_slave", "mcast_flood", "off")
            _ip("link", "set", h.link, "up")

    def destroy(self) -> list[str]:
        """Stop every process left in the namespaces, delete them and the bridge (idempotent);
        returns what could not be removed."""
        if not self.created:
            return []
        failed = []
        for h in self.hosts.values():
            _kill_netns_pids(h.netns)
            if Path(f"/run/netns/{h.netns}").exists() and _ip("netns", "del", h.netns, check=False).returncode != 0:
                failed.append(h.netns)
        if _ip("link", "show", self.bridge, check=False).returncode == 0:
            if _ip("link", "del", self.bridge, check=False).returncode != 0:
                failed.append(self.bridge)
        self.created = False
        return failed

    # -- use -------------------------------------------------------------------------------
    def set_link(self, role: str, up: bool) -> None:
        """Cut (down) or restore (up) one host's link at the bridge, as a WiFi drop would."""
        _ip("link", "set", self.hosts[role].link, "up" if up else "down")

    def counters(self) -> dict[str, dict[str, int]]:
        """Bytes and packets each host sent into / got from the bridge (root-side counters)."""
        out = {}
        for role, h in self.hosts.items():
            stats = Path(f"/sys/class/net/{h.link}/statistics")
            try:
                # The root-side end receives what the host sends and transmits what it gets.
                out[role] = {"sent_bytes": int((stats / "rx_bytes").read_text()),
                             "received_bytes": int((stats / "tx_bytes").read_text()),
                             "sent_packets": int((stats / "rx_packets").read_text()),
                             "received_packets": int((stats / "tx_packets").read_text())}
            except OSError:
                continue
        return out

    def spec(self) -> dict[str, Any]:
        return {"hosts": {r: asdict(h) for r, h in self.hosts.items()}, "bridge": self.bridge}


def _kill_netns_pids(netns: str) -> None:
    """SIGTERM, then SIGKILL, every process still running in one of this script's namespaces."""
    for sig, wait in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 2.0)):
        proc = _ip("netns", "pids", netns, check=False)
        pids = [int(p) for p in proc.stdout.split() if p.isdigit()] if proc.returncode == 0 else []
        if not pids:
            return
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + wait
        while time.monotonic() < end and any(_pid_alive(p) for p in pids):
            time.sleep(0.05)


# -- the discovery server ------------------------------------------------------------------
def discovery_server_command() -> tuple[list[str], dict[str, str]]:
    """fast-discovery-server from the ROS wheels of this venv and the library path it needs."""
    bindir = Path(sys.executable).parent
    exe = None
    for cand in sorted(bindir.glob("fast-discovery-server-*")) + [bindir / "fast-discovery-server"]:
        if cand.is_file() and os.access(cand, os.X_OK):
            exe = cand
            break
    if exe is None:
        found = shutil.which("fast-discovery-server")
        if found is None:
            raise NetnsError(f"fast-discovery-server not found next to {sys.executable} nor on PATH "
                             "(it comes with the ROS Fast DDS wheels)")
        return [found], {}
    # The wheels put libfastrtps in <venv>/lib and its own dependencies in the *.libs folders.
    venv = bindir.parent
    libs = [venv / "lib"] + sorted(venv.glob("lib/python3*/site-packages/ros_fastrtps.libs"))
    path = ":".join(str(p) for p in libs) + (":" + os.environ["LD_LIBRARY_PATH"] if os.environ.get("LD_LIBRARY_PATH") else "")
    return [str(exe)], {"LD_LIBRARY_PATH": path}


class DiscoveryServer:
    """A Fast DDS discovery server (id 0) in one namespace, at <address>:<port>."""

    def __init__(self, netns: str, address: str, port: int = DS_PORT, log_path: Path | None = None) -> None:
        self.address, self.port = address, port
        cmd, env = discovery_server_command()
        self._temp_log = log_path is None
        if log_path is None:
            fd, name = tempfile.mkstemp(prefix="swarm_ds_", suffix=".log")
            os.close(fd)
            log_path = Path(name)
        self.log_path = log_path
        self.log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(
            _die_with_parent(["ip", "netns", "exec", netns, *cmd, "-i", "0", "-l", address, "-p", str(port)]),
            stdout=self.log, stderr=subprocess.STDOUT, env={**os.environ, **env}, start_new_session=True)

    @property
    def locator(self) -> str:
        """The ROS_DISCOVERY_SERVER value of its clients."""
        return f"{self.address}:{self.port}"

    def wait_ready(self, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if "Server is running" in self.log_path.read_text(errors="replace"):
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        text = self.log_path.read_text(errors="replace").strip()
        state = f"exited with code {self.proc.poll()}" if self.proc.poll() is not None else f"not ready after {timeout:.0f} s"
        raise NetnsError(f"the discovery server {state}; its output: {text[-800:] or '(none)'}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        self.log.close()
        if self._temp_log:
            self.log_path.unlink(missing_ok=True)


SETPRIV = shutil.which("setpriv")


def _die_with_parent(cmd: list[str]) -> list[str]:
    """cmd prefixed so that it gets SIGTERM when this process dies, even by SIGKILL."""
    return [SETPRIV, "--pdeathsig", "TERM", "--", *cmd] if SETPRIV else cmd


# -- the environment of the nodes ------------------------------------------------------------
def graph_env(discovery: str, server: DiscoveryServer | None) -> dict[str, str]:
    """Environment of the launcher and its nodes: DDS over the links only, and the discovery."""
    env = {"FASTRTPS_DEFAULT_PROFILES_FILE": str(NETNS_PROFILE),
           # A caller's LOCALHOST (the test suite's) would keep DDS off the links.
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "",
           "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}
    if discovery == "server":
        assert server is not None
        env.update({"ROS_DISCOVERY_SERVER": server.locator, "ROS_SUPER_CLIENT": "TRUE"})
    return env


def build_spec(topology: Topology, discovery: str) -> dict[str, Any]:
    return {**topology.spec(), "discovery": discovery}


# -- inside the workstation: the launcher with each node in its namespace ----------------------
def make_netns_graph(spec: dict[str, Any]) -> Any:
    """A launch_graph.Graph factory whose nodes run in the namespaces of `spec`."""
    sys.path.insert(0, str(HERE))
    from launch_graph import Graph

    hosts = spec["hosts"]
    plain_client = spec["discovery"] == "server"

    class NetnsGraph(Graph):
        """The graph with sim_node on the robot host, policy nodes on the policy host (or
        their own), recorder and trainer here on the workstation."""

        def _on(self, role: str, cmd: list[str], client: bool = False) -> list[str]:
            env = ["env", "-u", "ROS_SUPER_CLIENT"] if client else []
            return ["ip", "netns", "exec", hosts[role]["netns"], *env, *cmd]

        def start(self) -> None:
            unused = sorted(int(r[1:]) for r in hosts if r.startswith("k") and int(r[1:]) not in self.cfg.with_policy())
            if unused:
                print(f"[netns_graph] --own-host {unused}: no such robot with a policy node "
                      f"({self.cfg.num_robots} robots); those hosts stay empty", file=sys.stderr, flush=True)
            super().start()

        def sim_command(self) -> list[str]:
            return self._on("robot", super().sim_command(), client=plain_client)

        def policy_command(self, index: int) -> list[str]:
            role = f"k{index}" if f"k{index}" in hosts else "policy"
            return self._on(role, super().policy_command(index))

    return NetnsGraph


def inner_main(argv: Sequence[str]) -> int:
    """The launcher, run by the outer process inside the workstation namespace."""
    spec = json.loads(os.environ[SPEC_ENV])
    sys.path.insert(0, str(HERE))
    import launch_graph
    graph_class = make_netns_graph(spec)
    return launch_graph.main(list(argv), make_graph=graph_class)


# -- outside: make the hosts, run the launcher in the workstation, clean up -------------------------
class NetnsRun:
    """Topology + discovery server + the launcher in the workstation namespace, cleaned up on
    every exit path (use as a context manager; `close` is also registered with atexit)."""

    def __init__(self, discovery: str = "multicast", own_hosts: Sequence[int] = (),
                 log_dir: str | None = None, bridge_multicast: bool | None = None) -> None:
        """`bridge_multicast`: whether the bridge forwards multicast (default: only with
        multicast discovery; False with it is the control case: nothing can be discovered)."""
        if discovery not in DISCOVERY:
            raise ValueError(f"discovery must be one of {DISCOVERY} (got {discovery!r})")
        self.discovery = discovery
        mcast = discovery == "multicast" if bridge_multicast is None else bridge_multicast
        self.topology = Topology(own_hosts=own_hosts, multicast=mcast)
        self.log_dir = Path(log_dir) if log_dir else None
        self.server: DiscoveryServer | None = None
        self.launcher: subprocess.Popen | None = None
        self.final_counters: dict[str, dict[str, int]] = {}
        self._closed = False
        atexit.register(self.close)

    def setup(self) -> None:
        """Make the namespaces (and start the discovery server); NetnsError says why not."""
        self.topology.create()
        ws = self.topology.hosts["ws"]
        if self.discovery == "server":
            log = self.log_dir / "discovery_server.log" if self.log_dir else None
            if log:
                log.parent.mkdir(parents=True, exist_ok=True)
            self.server = DiscoveryServer(ws.netns, ws.address, log_path=log)
            self.server.wait_ready()
        hosts = ", ".join(f"{h.role} {h.netns} {h.address}" for h in self.topology.hosts.values())
        print(f"[netns_graph] hosts: {hosts}; bridge {self.topology.bridge}; discovery {self.discovery}"
              + (f" at {self.server.locator}" if self.server else "")
              + ("" if self.topology.multicast else " (the bridge forwards no multicast)"),
              file=sys.stderr, flush=True)

    def env(self) -> dict[str, str]:
        return {**graph_env(self.discovery, self.server),
                SPEC_ENV: json.dumps(build_spec(self.topology, self.discovery))}

    def start_launcher(self, launch_args: Sequence[str], **popen: Any) -> subprocess.Popen:
        """launch_graph.py (through this script's inner mode) in the workstation namespace."""
        cmd = ["ip", "netns", "exec", self.topology.hosts["ws"].netns, sys.executable, str(Path(__file__).resolve()),
               "--inner", "--", *launch_args]
        self.launcher = subprocess.Popen(_die_with_parent(cmd), env={**os.environ, **self.env()},
                                         start_new_session=True, **popen)
        return self.launcher

    def stop_launcher(self, sig: int = signal.SIGTERM, grace: float = 60.0) -> int | None:
        """Signal the launcher (it stops its nodes, the recorder last) and wait for it."""
        p = self.launcher
        if p is None:
            return None
        if p.poll() is None:
            p.send_signal(sig)
            try:
                p.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                print(f"[netns_graph] the launcher did not stop within {grace:.0f} s; killing it",
                      file=sys.stderr, flush=True)
                p.kill()
                p.wait(timeout=10)
        return p.returncode

    def close(self) -> None:
        """Stop the launcher and the server, remove the namespaces and the bridge (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.stop_launcher()
        finally:
            if self.topology.created:
                self.final_counters = self.topology.counters()
            if self.server is not None:
                self.server.stop()
            failed = self.topology.destroy()
            if failed:
                print(f"[netns_graph] could not remove {', '.join(failed)}; remove by hand "
                      "(ip netns del NAME / ip link del NAME)", file=sys.stderr, flush=True)
            atexit.unregister(self.close)

    def __enter__(self) -> "NetnsRun":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def report_counters(counters: dict[str, dict[str, int]]) -> None:
    """One line per link, then all of them as JSON (what the tests and the benchmark read)."""
    for role, c in counters.items():
        print(f"[netns_graph] link of {role}: sent {c['sent_bytes'] / 1e6:.2f} MB ({c['sent_packets']} packets), "
              f"received {c['received_bytes'] / 1e6:.2f} MB ({c['received_packets']} packets)", flush=True)
    if counters:
        print(f"[netns_graph] link counters {json.dumps(counters, sort_keys=True)}", flush=True)


def parse_args(argv: Sequence[str]) -> tuple[argparse.Namespace, list[str]]:
    argv = list(argv)
    launch_args: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, launch_args = argv[:cut], argv[cut + 1:]
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--discovery", choices=DISCOVERY, default="multicast",
                   help="simple multicast discovery, or a Fast DDS discovery server on the workstation")
    p.add_argument("--own-host", type=int, action="append", default=[], metavar="K",
                   help="run robot K's policy node in a namespace (host) of its own (repeatable)")
    a, rest = p.parse_known_args(argv)
    if any(k < 0 for k in a.own_host):
        p.error(f"--own-host must be >= 0 (got {a.own_host})")
    return a, rest + launch_args


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--inner"]:
        return inner_main(argv[2:] if argv[1:2] == ["--"] else argv[1:])
    a, launch_args = parse_args(argv)
    log_dir = None
    if "--log-dir" in launch_args[:-1]:
        log_dir = launch_args[launch_args.index("--log-dir") + 1]
    stop: dict[str, int | None] = {"signal": None}
    try:
        run = NetnsRun(a.discovery, a.own_host, log_dir)
    except ValueError as exc:
        print(f"netns_graph: {exc}", file=sys.stderr, flush=True)
        return 2

    def on_signal(signum: int, _frame: Any) -> None:
        stop["signal"] = signum
        if run.launcher is not None and run.launcher.poll() is None:
            run.launcher.send_signal(signum)       # the launcher stops its nodes in order

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        try:
            run.setup()
        except (NetnsError, ValueError) as exc:
            print(f"netns_graph: cannot make the hosts: {exc}", file=sys.stderr, flush=True)
            return 2
        if stop["signal"] is not None:
            return 128 + stop["signal"]
        try:
            launcher = run.start_launcher(launch_args)
        except OSError as exc:
            print(f"netns_graph: cannot start the launcher: {exc}", file=sys.stderr, flush=True)
            return 1
        code = launcher.wait()
    finally:
        run.close()
        report_counters(run.final_counters)
    if stop["signal"] is not None and code == 0:
        code = 128 + stop["signal"]
    return code


if __name__ == "__main__":
    sys.exit(main())
