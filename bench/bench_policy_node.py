#!/usr/bin/env python3
"""Benchmark one policy node as a robot would run it: start-up time and memory. Prints JSON.

A Pi-puck (the e-puck's Raspberry Pi Zero W class extension, 512 MB) must hold its driver and
its policy. This starts ``python -m policy_node.policy_node`` for robot epuck_0 with the
shipped searching expert, and a probe that plays the simulator: it latches an
``/arena/description``, waits until the node subscribes, then publishes observations
(task_flag and ls0..ls7 with one stamp) one at a time and waits for each ``cmd_vel``.

Start-up: from the process spawn to the node's "ready: ..." log line (its constructor done:
weights loaded, endpoints and parameter services created; the child, if any, still starting), to its subscriptions appearing in the graph, and to
its first answered observation (the probe's own discovery is included: it is what a
simulator waiting for the robot sees), and the CPU seconds the node had used by then (on a
loaded machine the wall time mostly measures the wait for a core; the CPU time is what an idle
core needs). Two configurations: ``default`` (set_parameters served by the child process) and
``robot`` (``-p parameter_process:=false``: served by the node's own parameter thread). Memory, after ``--steps`` answered observations, of
the node and of its parameter-set child (``policy_node.param_service``): RSS, PSS (shared
pages split among the processes mapping them) and USS (pages only this process maps), from
/proc/<pid>/smaps_rollup; sums over both processes. For reference the same numbers of a bare
``rclpy`` process with one node (the floor any rclpy node pays).

    python bench/bench_policy_node.py --runs 5
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("ROS_DOMAIN_ID", str(215 + os.getpid() % 16))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "ros_ws" / "scripts"))
from graph_tools import GraphProbe  # noqa: E402
from _results import BenchRun  # noqa: E402  (bench/_results.py: the results file)
from rcl_interfaces.srv import SetParameters  # noqa: E402

from epuck_sim import cdr  # noqa: E402
from epuck_sim import ros_contract as rc  # noqa: E402

ACTOR = REPO / "recordings" / "experts" / "searching" / "actor.safetensors"
PERIOD_NS = 64_000_000
BARE_RCLPY = ("import rclpy, sys, time; from rclpy.parameter import Parameter; rclpy.init(); "
              "kw = {{}} if {td} else {{'parameter_overrides': [Parameter('start_type_description_service', value=False)]}}; "
              "n = rclpy.create_node('bare_probe', **kw); print('up', flush=True); sys.stdin.readline()")


def memory(pid: int) -> dict[str, float]:
    """RSS, PSS and USS (MB) of a process from /proc/<pid>/smaps_rollup."""
    fields: dict[str, int] = {}
    with open(f"/proc/{pid}/smaps_rollup") as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 3 and parts[-1] == "kB":
                fields[parts[0].rstrip(":")] = int(parts[1])
    uss = fields.get("Private_Clean", 0) + fields.get("Private_Dirty", 0)
    return {"rss_mb": round(fields["Rss"] / 1024, 1), "pss_mb": round(fields["Pss"] / 1024, 1),
            "uss_mb": round(uss / 1024, 1)}


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a process has used so far (/proc/<pid>/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def mapped_torch(pid: int) -> bool:
    """Whether the process maps any torch library (it must not, without torch imported)."""
    try:
        return "libtorch" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def run_once(steps: int, timeout: float, params: dict[str, str]) -> dict[str, Any]:
    probe = GraphProbe("bench_policy_probe")
    node = probe.node
    topics = rc.robot_topics("epuck_0")
    desc_pub = node.create_publisher(rc.message_class(rc.GLOBAL_TYPES[rc.DESCRIPTION_TOPIC]),
                                     rc.DESCRIPTION_TOPIC, rc.DESCRIPTION_QOS)
    desc = rc.build_description(task="searching", robots=["epuck_0"], boxes=[[0.5, 0.5]], goal_center=(1.0, 1.0),
                                goal_radius=0.25, seed=0, episode=0, control_period=0.064, episode_steps=10 ** 6,
                                mode="lockstep")
    desc_pub.publish(rc.description_message(desc))
    flag_pub = node.create_publisher(rc.message_class(rc.KIND_TYPES["task_flag"]), topics.task_flag, rc.SENSOR_QOS)
    ls_pubs = [node.create_publisher(rc.message_class(rc.KIND_TYPES["ls0"]), t, rc.SENSOR_QOS) for t in topics.ls]
    answers: list[float] = []
    node.create_subscription(rc.message_class(rc.KIND_TYPES["cmd_vel"]), topics.cmd_vel,
                             lambda _m: answers.append(time.monotonic()), rc.COMMAND_QOS, raw=True)
    cmd = [sys.executable, "-m", "policy_node.policy_node", "--ros-args", "-r", "__ns:=/epuck_0",
           "-p", f"actor_path:={ACTOR}", *[a for k, v in params.items() for a in ("-p", f"{k}:={v}")]]
    t0 = time.monotonic()
    env = dict(os.environ, RCUTILS_LOGGING_BUFFERED_STREAM="0")     # the log line when it is written
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd="/", env=env)
    out: dict[str, Any] = {}
    ready: list[float] = []
    log: list[str] = []

    def read_log() -> None:          # the node logs its configuration once its constructor is done
        for line in proc.stderr:
            log.append(line)
            if not ready and "ready: task=" in line:
                ready.append(time.monotonic())

    threading.Thread(target=read_log, daemon=True).start()
    try:
        end = t0 + timeout
        while node.count_subscribers(topics.ls[7]) < 1 or node.count_publishers(topics.cmd_vel) < 1:
            if time.monotonic() > end or proc.poll() is not None:
                raise RuntimeError(f"policy node not up within {timeout} s: {''.join(log[-20:])}")
            probe.spin_for(0.005)
        out["startup_to_subscribed_s"] = round(time.monotonic() - t0, 3)
        for k in range(steps):
            want = len(answers) + 1
            while True:
                flag_pub.publish(cdr.BOOL_FALSE)
                for i, p in enumerate(ls_pubs):
                    p.publish(cdr.encode_illuminance(k * PERIOD_NS, rc.light_frame("epuck_0", i), 3000.0 - 100 * i))
                wait_end = time.monotonic() + (2.0 if k else 0.2)
                while len(answers) < want and time.monotonic() < wait_end:
                    probe.spin_for(0.002)
                if len(answers) >= want or k:      # the first observation is re-sent until answered
                    break
                if time.monotonic() > end:
                    raise RuntimeError("no answer to the first observation")
            if k == 0:
                out["startup_to_first_answer_s"] = round(answers[0] - t0, 3)
                # CPU the node spent until then: what an idle single core would need
                out["startup_cpu_s"] = round(cpu_seconds(proc.pid), 3)
        out["answered"] = len(answers)
        out["startup_to_ready_log_s"] = round(ready[0] - t0, 3) if ready else None
        # Memory once the parameter services are complete (the set service is served by the
        # child, which may still be starting after the first answer).
        client = node.create_client(SetParameters, "/epuck_0/policy_node/set_parameters")
        if not client.wait_for_service(timeout_sec=max(1.0, end - time.monotonic())):
            raise RuntimeError("the policy node's set_parameters service did not appear")
        out["startup_to_set_parameters_service_s"] = round(time.monotonic() - t0, 3)
        probe.spin_for(1.0)
        kids = children(proc.pid)
        node_mem = memory(proc.pid)
        kid_mem = [memory(c) for c in kids]
        out["node"] = node_mem
        out["param_child"] = kid_mem[0] if kid_mem else None
        out["total"] = {k: round(node_mem[k] + sum(m[k] for m in kid_mem), 1) for k in node_mem}
        out["torch_mapped"] = mapped_torch(proc.pid) or any(mapped_torch(c) for c in kids)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        probe.close()
    return out


def bare_rclpy(type_description: bool) -> dict[str, float]:
    """Memory of a process holding one plain rclpy node (with or without rclpy's
    ~/get_type_description service)."""
    proc = subprocess.Popen([sys.executable, "-c", BARE_RCLPY.format(td=type_description)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, cwd="/")
    try:
        proc.stdout.readline()
        time.sleep(1.0)
        return memory(proc.pid)
    finally:
        proc.stdin.close()
        proc.wait(timeout=20)


CONFIGS = {"default": {}, "robot": {"parameter_process": "false"}}
"""default: set_parameters served by the child process; robot: by the node's own thread."""


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    def med(get: Any) -> float:
        return round(statistics.median(get(r) for r in runs), 3)

    child = [r for r in runs if r["param_child"]]
    return {"startup_to_first_answer_s_median": med(lambda r: r["startup_to_first_answer_s"]),
            "startup_cpu_s_median": med(lambda r: r["startup_cpu_s"]),
            "startup_to_ready_log_s_median": med(lambda r: r["startup_to_ready_log_s"] or float("nan")),
            "startup_to_first_answer_s_min": round(min(r["startup_to_first_answer_s"] for r in runs), 3),
            "startup_to_first_answer_s_max": round(max(r["startup_to_first_answer_s"] for r in runs), 3),
            "startup_to_set_parameters_service_s_median": med(lambda r: r["startup_to_set_parameters_service_s"]),
            "node_rss_mb_median": med(lambda r: r["node"]["rss_mb"]),
            "node_pss_mb_median": med(lambda r: r["node"]["pss_mb"]),
            "node_uss_mb_median": med(lambda r: r["node"]["uss_mb"]),
            "child_rss_mb_median": med(lambda r: r["param_child"]["rss_mb"]) if child else 0.0,
            "child_uss_mb_median": med(lambda r: r["param_child"]["uss_mb"]) if child else 0.0,
            "total_rss_mb_median": med(lambda r: r["total"]["rss_mb"]),
            "total_pss_mb_median": med(lambda r: r["total"]["pss_mb"]),
            "total_uss_mb_median": med(lambda r: r["total"]["uss_mb"]),
            # physical memory of node + child alone on a machine: the node's pages plus the
            # child's private ones (the libraries they share are counted once)
            "footprint_mb_median": med(lambda r: r["node"]["rss_mb"] + (r["param_child"] or {}).get("uss_mb", 0.0)),
            "torch_mapped": any(r["torch_mapped"] for r in runs)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=5, help="runs per configuration")
    p.add_argument("--steps", type=int, default=200, help="observations answered before memory is read")
    p.add_argument("--timeout", type=float, default=60.0)
    p.add_argument("--configs", nargs="+", choices=sorted(CONFIGS), default=sorted(CONFIGS))
    args = p.parse_args()
    run = BenchRun("policy_node")
    results: dict[str, Any] = {}
    for name in args.configs:
        runs = []
        for i in range(args.runs):
            r = run_once(args.steps, args.timeout, CONFIGS[name])
            print(f"{name} run {i + 1}/{args.runs} (load {os.getloadavg()[0]:.1f}): {r}", file=sys.stderr, flush=True)
            runs.append(r)
        results[name] = {"params": CONFIGS[name], "summary": summarise(runs), "runs": runs}
    run.finish({"bench": "policy_node", "actor": str(ACTOR.relative_to(REPO)), "steps": args.steps,
                "targets": {"rss_mb": 80, "startup_s": 1.0}, "configs": results,
                "bare_rclpy_node": bare_rclpy(True), "bare_rclpy_node_without_type_description": bare_rclpy(False)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
