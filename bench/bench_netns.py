#!/usr/bin/env python3
"""Benchmark the graph across hosts (network namespaces, ros_ws/scripts/netns_graph.py):
lockstep and realtime over the links with both discovery modes, and a WiFi drop of one robot
host's link for a few seconds. Prints JSON and writes bench/results/netns-<date>.json.

Runs (one line of progress each, on stderr):

* ``lockstep`` / ``realtime`` per discovery mode (multicast, server): steps/s, the simulator's
  command timeouts (lockstep) or missed periods, jitter and stale robot-ticks (realtime), the
  command latency p50/p99, the recorder's completeness summary, bytes over each link.
* ``drop_realtime`` / ``drop_lockstep`` (discovery server): robot 0's policy node runs on a
  host of its own (``--own-host 0``; the simulator is one process for all robots, so "robot
  0's host" is where robot 0's controller runs, and cutting its link cuts robot 0's commands
  and observations, not the other robots'). Its link is set down at ``--drop-at`` s for
  ``--drop`` s (``ip link set <link> down``, then ``up``). Measured: robot 0's command gap on
  the robot host, whether robot 0 stopped (its speed from the poses, on the robot host), when
  its first command arrived after the link came back and when the commands were fresh again
  (answers to current observations, not the re-sent backlog), the other robots' command rate
  meanwhile, the lockstep stall, whether the policy node was restarted (it must not be), and
  what the bag holds (completeness per topic).

* ``capped_realtime`` (discovery server): the realtime run with the robot host's uplink limited
  by a token bucket (``tc qdisc add dev eth0 root tbf rate <R>mbit burst 32kbit latency 100ms``
  in its namespace), one run per ``--cap-mbit`` rate: WiFi bandwidth, the one link property
  this kernel's tc can shape. Also reported: the bucket's sent and dropped packets.

Command latency: a listener process on the robot host (the simulator's namespace) takes every
robot's ``ls7`` (the last message of each observation) and ``cmd_vel`` with their DDS source
timestamps; a command's latency is its arrival there minus the source timestamp of the latest
observation published before it: simulator -> link -> policy host -> link -> robot host. All
namespaces share the machine's clock, so the stamps compare directly (on real hosts they would
need synchronised clocks; docs/deployment.md).

Delay and random loss are not measured: this kernel has no ``sch_netem`` (``tc qdisc add ... netem``
says "Specified qdisc kind is unknown") nor tc classifiers/actions for random drops; the bench
checks and records that.

    python bench/bench_netns.py                     # every run (about 9 minutes)
    python bench/bench_netns.py --runs drop_realtime --drop 5
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("ROS_DOMAIN_ID", str(215 + os.getpid() % 16))

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "ros_ws" / "scripts"))
sys.path.insert(0, str(REPO / "bench"))
from _results import BenchRun  # noqa: E402
from netns_graph import NetnsError, NetnsRun  # noqa: E402

RUNS = ("lockstep_multicast", "realtime_multicast", "lockstep_server", "realtime_server",
        "drop_realtime", "drop_lockstep", "capped_realtime")
CMD_TIMEOUT = 0.5            # sim_node's default cmd_timeout (realtime)


# -- the listener on the robot host ----------------------------------------------------------------
def listen(out: str, robots: int) -> int:
    """Record (source ns, received ns) of every ls7 and cmd_vel, and poses, until SIGINT."""
    import rclpy
    from geometry_msgs.msg import PoseStamped, Twist
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Illuminance
    from epuck_sim import ros_contract as rc

    rclpy.init()
    node = rclpy.create_node("netns_bench_listener")
    data: dict[str, list] = {}
    stop = {"flag": False}

    def keep(key: str, with_pose: bool = False):
        data[key] = []

        def cb(msg: Any, info: Any) -> None:
            row = [info["source_timestamp"], info["received_timestamp"]]
            if with_pose:
                row += [msg.pose.position.x, msg.pose.position.y]
            data[key].append(row)
        return cb

    subs = []
    for i in range(robots):
        ns = f"/epuck_{i}"
        subs.append(node.create_subscription(Illuminance, f"{ns}/ls7", keep(f"{ns}/ls7"), rc.topic_qos(f"{ns}/ls7")))
        subs.append(node.create_subscription(Twist, f"{ns}/cmd_vel", keep(f"{ns}/cmd_vel"), rc.topic_qos(f"{ns}/cmd_vel")))
        subs.append(node.create_subscription(PoseStamped, f"{ns}/pose", keep(f"{ns}/pose", True),
                                             rc.topic_qos(f"{ns}/pose")))
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    Path(out + ".ready").write_text("1")
    while not stop["flag"]:
        ex.spin_once(timeout_sec=0.1)
    Path(out).write_text(json.dumps(data))
    node.destroy_node()
    rclpy.shutdown()
    return 0


# -- analysis ----------------------------------------------------------------------------------------
def command_latencies(obs_src: np.ndarray, cmds: np.ndarray) -> np.ndarray:
    """Latency (s) of each command: its arrival minus the source stamp of the latest
    observation published before the command was."""
    if len(obs_src) == 0 or len(cmds) == 0:
        return np.zeros(0)
    obs = np.sort(obs_src)
    idx = np.searchsorted(obs, cmds[:, 0], side="right") - 1
    ok = idx >= 0
    return (cmds[ok, 1] - obs[idx[ok]]) * 1e-9


def pct(x: np.ndarray, q: float) -> float | None:
    return round(float(np.percentile(x, q)), 2) if len(x) else None


def bag_summary(bag: Path) -> dict[str, Any]:
    import yaml
    meta_path = bag / "metadata.yaml"
    if not meta_path.is_file():
        return {"bag": "missing"}
    meta = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
    text = (meta.get("custom_data") or {}).get("completeness")
    out: dict[str, Any] = {"messages": meta["message_count"]}
    if text is None:
        out["complete"] = None
        return out
    s = json.loads(text)
    out["complete"] = s["complete"]
    out["lost"] = {t: v["expected"] - v["received"] for t, v in s["topics"].items() if v["expected"] != v["received"]}
    out["counts"] = {t: v["received"] for t, v in s["topics"].items()
                     if t.endswith(("/cmd_vel", "/reward", "/ls7", "/pose"))}
    # Steps without a command (lost, or not answered): the summary's commands section.
    out["unanswered_observations"] = {
        t[1:-8]: v["steps"] - v["received"] for t, v in (s.get("commands") or {}).items()}
    return out


def netem_available() -> dict[str, Any]:
    """Whether tc can add a netem qdisc (delay, loss) on a veth in a scratch namespace."""
    ns = f"swirl{os.getpid()}-netemcheck"
    try:
        subprocess.run(["ip", "netns", "add", ns], check=True, capture_output=True)
        subprocess.run(["ip", "-n", ns, "link", "add", "name", "nt0", "type", "veth", "peer", "name", "nt1"],
                       check=True, capture_output=True)
        p = subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", "nt0", "root", "netem", "delay",
                            "10ms"], capture_output=True, text=True)
        return {"netem": p.returncode == 0, "tc_says": p.stderr.strip()}
    except (OSError, subprocess.CalledProcessError) as exc:
        return {"netem": False, "tc_says": f"could not check: {exc}"}
    finally:
        subprocess.run(["ip", "netns", "del", ns], capture_output=True)


# -- one run -------------------------------------------------------------------------------------------
def run_one(name: str, args: argparse.Namespace, work: Path, cap_mbit: float | None = None) -> dict[str, Any]:
    mode = "lockstep" if "lockstep" in name else "realtime"
    discovery = "multicast" if name.endswith("multicast") else "server"
    drop = name.startswith("drop")
    d = work / (name + (f"_{cap_mbit:g}" if cap_mbit else ""))
    d.mkdir()
    bag, logs, stats = d / "bag", d / "logs", d / "stats.json"
    steps = args.drop_lockstep_steps if (drop and mode == "lockstep") else args.steps
    launch = ["--task", "searching", "--num-robots", str(args.robots), "--mode", mode, "--record", str(bag),
              "--log-dir", str(logs), "--discovery-timeout", "180", "--sim-param", f"stats_path:={stats}"]
    if mode == "lockstep":
        launch += ["--episodes", "1", "--episode-steps", str(steps)]
    load0 = os.getloadavg()[0]
    out: dict[str, Any] = {"run": name, "mode": mode, "discovery": discovery, "robots": args.robots}
    with NetnsRun(discovery, own_hosts=[0] if drop else [], log_dir=str(logs)) as run:
        run.setup()
        if cap_mbit:
            # WiFi-like uplink of the robot host: a token bucket on what it sends (tbf exists
            # here; netem does not), queueing up to 100 ms before dropping.
            robot_ns = run.topology.hosts["robot"].netns
            subprocess.run(["ip", "netns", "exec", robot_ns, "tc", "qdisc", "add", "dev", "eth0", "root", "tbf",
                            "rate", f"{cap_mbit}mbit", "burst", "32kbit", "latency", "100ms"], check=True)
            out["uplink_cap_mbit"] = cap_mbit
        listen_out = d / "listener.json"
        env = {**os.environ, **run.env()}
        listener = subprocess.Popen(["ip", "netns", "exec", run.topology.hosts["robot"].netns, sys.executable,
                                     __file__, "--listen", str(listen_out), "--robots", str(args.robots)],
                                    env=env, stdout=open(d / "listener.log", "w"), stderr=subprocess.STDOUT,
                                    start_new_session=True)
        end = time.monotonic() + 60
        while not Path(str(listen_out) + ".ready").exists():
            if listener.poll() is not None or time.monotonic() > end:
                raise SystemExit(f"bench_netns: the listener did not start: {(d / 'listener.log').read_text()}")
            time.sleep(0.1)
        launcher_log = d / "launcher.log"
        t_start = time.monotonic()
        launcher = run.start_launcher(launch, stdout=open(launcher_log, "w"), stderr=subprocess.STDOUT)
        while "discovery complete" not in launcher_log.read_text():
            if launcher.poll() is not None:
                raise SystemExit(f"bench_netns: {name}: the launcher exited:\n{launcher_log.read_text()[-3000:]}")
            if time.monotonic() - t_start > 240:
                raise SystemExit(f"bench_netns: {name}: no discovery in 240 s:\n{launcher_log.read_text()[-3000:]}")
            time.sleep(0.1)
        out["startup_s"] = round(time.monotonic() - t_start, 1)
        t0 = time.monotonic()
        t_down = t_up = None
        while True:
            now = time.monotonic() - t0
            if drop and t_down is None and now >= args.drop_at:
                run.topology.set_link("k0", up=False)
                t_down = time.time()
                print(f"[bench_netns] {name}: robot 0's link down at {now:.1f} s", file=sys.stderr, flush=True)
            if drop and t_down is not None and t_up is None and time.time() - t_down >= args.drop:
                run.topology.set_link("k0", up=True)
                t_up = time.time()
                print(f"[bench_netns] {name}: robot 0's link up again at {time.monotonic() - t0:.1f} s",
                      file=sys.stderr, flush=True)
            if launcher.poll() is not None:
                break
            if mode == "realtime" and now >= (args.drop_duration if drop else args.duration):
                launcher.send_signal(signal.SIGINT)
                launcher.wait(timeout=120)
                break
            time.sleep(0.05)
        out["launcher_exit"] = launcher.returncode
        listener.send_signal(signal.SIGINT)
        listener.wait(timeout=60)
        counters = run.topology.counters()
        if cap_mbit:
            tc = subprocess.run(["ip", "netns", "exec", run.topology.hosts["robot"].netns, "tc", "-s", "qdisc",
                                 "show", "dev", "eth0"], capture_output=True, text=True).stdout
            m = re.search(r"Sent (\d+) bytes (\d+) pkt \(dropped (\d+), overlimits (\d+)", tc)
            if m:
                out["uplink_tbf"] = {"sent_bytes": int(m.group(1)), "sent_packets": int(m.group(2)),
                                     "dropped_packets": int(m.group(3)), "overlimits": int(m.group(4))}
    text = launcher_log.read_text()
    out["policy_restarts"] = len(re.findall(r"restarted it as pid", text))
    out["link_bytes"] = {r: {"sent": c["sent_bytes"], "received": c["received_bytes"]} for r, c in counters.items()}
    if stats.is_file():
        s = json.loads(stats.read_text())
        out["sim"] = {k: (round(v, 3) if isinstance(v, float) else v) for k, v in s.items()}
        out["steps_per_s"] = round(s["observations_per_s"], 1)
    out["bag"] = bag_summary(bag)
    data = json.loads(listen_out.read_text()) if listen_out.is_file() else {}
    lat_all, per_robot = [], {}
    for i in range(args.robots):
        obs = np.asarray(data.get(f"/epuck_{i}/ls7", []), dtype=np.int64).reshape(-1, 2)
        cmd = np.asarray(data.get(f"/epuck_{i}/cmd_vel", []), dtype=np.int64).reshape(-1, 2)
        lat = command_latencies(obs[:, 0], cmd)
        per_robot[i] = (obs, cmd, lat)
        if not (drop and i == 0):
            lat_all.append(lat)
    lat = np.concatenate(lat_all) if lat_all else np.zeros(0)
    out["command_latency_ms"] = {"p50": pct(lat * 1e3, 50), "p99": pct(lat * 1e3, 99), "max": pct(lat * 1e3, 100),
                                 "commands": int(len(lat)),
                                 "of": "every robot" if not drop else "robots 1.. (not the dropped one)"}
    if drop and t_down is not None and t_up is not None:
        out["drop"] = drop_report(data, per_robot, t_down, t_up, args, mode, logs)
    out["load_avg_1min_start"], out["load_avg_1min_end"] = round(load0, 2), round(os.getloadavg()[0], 2)
    return out


def drop_report(data: dict[str, list], per_robot: dict[int, tuple], t_down: float, t_up: float,
                args: argparse.Namespace, mode: str, logs: Path) -> dict[str, Any]:
    """What robot 0's link drop did: command gap, stop, rejoin, the others meanwhile."""
    down_ns, up_ns = int(t_down * 1e9), int(t_up * 1e9)
    obs0, cmd0, lat0 = per_robot[0]
    recv = cmd0[:, 1] if len(cmd0) else np.zeros(0, dtype=np.int64)
    before = recv[recv < down_ns]
    after_idx = np.nonzero(recv >= up_ns)[0]
    r: dict[str, Any] = {"seconds": round(t_up - t_down, 2), "robot": "epuck_0"}
    r["commands_during_drop"] = int(((recv >= down_ns) & (recv < up_ns)).sum())
    if len(before):
        r["last_command_before_s"] = round((down_ns - before[-1]) * 1e-9, 3)
    if len(after_idx):
        first = after_idx[0]
        r["first_command_after_up_s"] = round((recv[first] - up_ns) * 1e-9, 3)
        # A backlog re-sent after the link came back shows as a burst: more commands in a short
        # window than the observations published in it (15.6/s in realtime).
        after = recv[after_idx]
        r["commands_in_1s_after_up"] = int((after < up_ns + int(1e9)).sum())
        obs_after = obs0[:, 0][(obs0[:, 0] >= up_ns) & (obs0[:, 0] < up_ns + int(1e9))]
        r["observations_in_1s_after_up"] = int(len(obs_after))
        windows = [int(((after >= t) & (after < t + int(2e8))).sum()) for t in after[:200]]
        r["most_commands_in_200ms_after_up"] = max(windows) if windows else 0
    # Robot 0's motion, from its poses as the robot host received them.
    pose = np.asarray(data.get("/epuck_0/pose", []), dtype=np.float64).reshape(-1, 4)
    if len(pose) > 2:
        t = pose[:, 1] * 1e-9
        step = np.hypot(np.diff(pose[:, 2]), np.diff(pose[:, 3]))
        mid = t[1:]
        timeout = CMD_TIMEOUT if mode == "realtime" else 0.0
        still = (mid > t_down + timeout + 0.3) & (mid < t_up)
        if mode == "lockstep":
            # In lockstep the robot is stepped (with zero) only once the simulator gave up on it.
            still &= mid > t_down + 4.5
        r["robot_max_step_m_while_cut_off"] = round(float(step[still].max()), 5) if still.any() else None
        r["robot_moved_while_cut_off_m"] = round(float(step[still].sum()), 4)
        # A stopped robot can still be pushed: steps with motion, and whether another robot
        # touched it then (centre distance < 2 radii + 5 mm).
        moving = still & (step > 1e-3)
        if moving.any():
            near = []
            for j in range(1, args.robots):
                pj = np.asarray(data.get(f"/epuck_{j}/pose", []), dtype=np.float64).reshape(-1, 4)
                if len(pj):
                    k = np.clip(np.searchsorted(pj[:, 0], pose[1:, 0][moving]), 0, len(pj) - 1)
                    near.append(np.hypot(pose[1:, 2][moving] - pj[k, 2], pose[1:, 3][moving] - pj[k, 3]))
            closest = np.min(np.vstack(near), axis=0) if near else np.full(int(moving.sum()), np.inf)
            r["robot_moving_steps_while_cut_off"] = int(moving.sum())
            r["of_them_touched_by_another_robot"] = int((closest < 2 * 0.037 + 0.005).sum())
        r["robot_moved_before_m"] = round(float(step[(mid > t_down - 3) & (mid < t_down)].sum()), 3)
        r["robot_moved_5s_after_up_m"] = round(float(step[(mid > t_up) & (mid < t_up + 5)].sum()), 3)
    # The other robots meanwhile: their commands on the robot host during the drop.
    others = []
    for i, (_obs, cmd, _lat) in per_robot.items():
        if i == 0 or not len(cmd):
            continue
        c = cmd[:, 1]
        during = int(((c >= down_ns) & (c < up_ns)).sum())
        before_rate = ((c >= down_ns - int(5e9)) & (c < down_ns)).sum() / 5.0
        others.append({"robot": f"epuck_{i}", "commands_per_s_during": round(during / (t_up - t_down), 1),
                       "commands_per_s_before": round(float(before_rate), 1)})
    r["other_robots"] = others
    # Lockstep: the longest gap between observations (every robot waits for the missing one).
    obs1 = per_robot[1][0] if 1 in per_robot else np.zeros((0, 2))
    if len(obs1) > 1:
        src = np.sort(obs1[:, 0])
        gaps = np.diff(src) * 1e-9
        r["longest_observation_gap_s"] = round(float(gaps.max()), 3)
    sim_log = logs / "sim_node.log"
    if sim_log.is_file():
        lines = sim_log.read_text(errors="replace").splitlines()
        r["sim_log"] = [x.split("]: ", 1)[-1][:200] for x in lines
                        if "epuck_0" in x and ("no command" in x or "answers again" in x)][:6]
    return r


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--listen", default=None, help=argparse.SUPPRESS)
    p.add_argument("--robots", type=int, default=3)
    p.add_argument("--steps", type=int, default=800, help="steps of the lockstep episode")
    p.add_argument("--duration", type=float, default=60.0, help="seconds of each realtime run")
    p.add_argument("--drop", type=float, default=5.0, help="seconds robot 0's link stays down")
    p.add_argument("--drop-at", type=float, default=10.0, help="seconds after the start the link goes down")
    p.add_argument("--drop-duration", type=float, default=30.0, help="seconds of the realtime drop run")
    p.add_argument("--drop-lockstep-steps", type=int, default=2000, help="steps of the lockstep drop run")
    p.add_argument("--runs", nargs="+", choices=RUNS, default=list(RUNS))
    p.add_argument("--cap-mbit", type=float, nargs="+", default=[4.0, 2.0],
                   help="capped_realtime: the robot host's uplink rate(s), Mbit/s (tc tbf)")
    p.add_argument("--keep", default=None, metavar="DIR", help="keep bags and logs in DIR (default: a temporary folder)")
    args = p.parse_args()
    if args.listen:
        return listen(args.listen, args.robots)
    if args.robots < 2:
        p.error("--robots must be >= 2 (the drop compares robot 0 with the others)")
    run = BenchRun("netns")
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_netns_") as scratch:
        tmp = args.keep or scratch
        Path(tmp).mkdir(parents=True, exist_ok=True)
        todo = [(n, c) for n in args.runs for c in (args.cap_mbit if n == "capped_realtime" else [None])]
        for name, cap in todo:
            print(f"[bench_netns] {name}{f' at {cap:g} Mbit/s' if cap else ''} ... (load {os.getloadavg()[0]:.1f})",
                  file=sys.stderr, flush=True)
            try:
                r = run_one(name, args, Path(tmp), cap)
            except NetnsError as exc:
                print(f"bench_netns: cannot make the hosts: {exc}", file=sys.stderr)
                return 2
            results.append(r)
            brief = {k: r.get(k) for k in ("steps_per_s", "launcher_exit", "command_latency_ms")}
            print(f"[bench_netns] {name}: {json.dumps(brief)} complete={r['bag'].get('complete')}",
                  file=sys.stderr, flush=True)
        netem = netem_available()
    run.finish({"bench": "netns", "robots": args.robots, "task": "searching", "lockstep_steps": args.steps,
                "realtime_duration_s": args.duration, "drop_s": args.drop, "cpus": os.cpu_count(),
                "ros_domain_id": int(os.environ["ROS_DOMAIN_ID"]), "netem": netem,
                "layout": {"robot host": "sim_node", "policy host": "policy nodes (drop runs: not robot 0's)",
                           "robot 0's host (drop runs)": "policy node 0", "workstation":
                           "launcher, recorder_node, discovery server"},
                "runs": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
