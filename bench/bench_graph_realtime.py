#!/usr/bin/env python3
"""Benchmark the realtime ROS graph: control-period jitter and missed periods of sim_node with
20 robots (and by default 20 policy-node processes and the recorder) over 2 minutes. Prints JSON.

Timing is taken by the simulator itself on the steady clock: jitter is each tick's distance
from the ideal 64 ms grid (p50/p99/max), a missed period is a grid slot without a tick, and
stale robot-ticks count robots stepped with a zero command because their last one was older
than cmd_timeout (policy nodes too slow to answer). The machine's load average is reported:
other jobs on a shared 2-core machine delay every process of the graph.

    python bench/bench_graph_realtime.py                       # 20 robots, 20 policies, 120 s
    python bench/bench_graph_realtime.py --policies 0 --no-record --duration 30
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

# A private ROS domain unless one is set (another graph with the same robot names on the same
# domain would drive this one's robots); 215..230 avoid Linux's ephemeral ports and the tests'.
os.environ.setdefault("ROS_DOMAIN_ID", str(215 + os.getpid() % 16))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "ros_ws" / "scripts"))
sys.path.insert(0, str(REPO / "bench"))
from bench_graph import random_actor  # noqa: E402
from graph_tools import GraphProbe  # noqa: E402
from launch_graph import Graph, GraphConfig, default_actor  # noqa: E402
from _results import BenchRun  # noqa: E402  (bench/_results.py: the results file)
from epuck_sim.tasks import task_names


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", choices=task_names(), default="searching")
    p.add_argument("--robots", type=int, default=20)
    p.add_argument("--policies", type=int, default=None, help="policy-node processes (default: one per robot)")
    p.add_argument("--duration", type=float, default=120.0, help="seconds of realtime running")
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--no-record", dest="record", action="store_false")
    p.add_argument("--actor", default=None)
    args = p.parse_args()
    run = BenchRun("graph_realtime")
    policies = args.robots if args.policies is None else args.policies
    with tempfile.TemporaryDirectory(prefix="bench_rt_") as tmp:
        work = Path(tmp)
        actor = args.actor or default_actor(args.task) or random_actor(args.task, work / "actor.safetensors")
        cfg = GraphConfig(task=args.task, num_robots=args.robots, mode="realtime", actor=actor,
                          policy_robots=list(range(policies)), record=str(work / "bag") if args.record else None,
                          executor=args.executor, log_dir=str(work / "logs"), episode_steps=100000,
                          discovery_timeout=180.0, sim_params={"stats_path": str(work / "stats.json")},
                          recorder_params={"executor": args.executor})
        load0 = os.getloadavg()
        with GraphProbe("bench_rt") as probe, Graph(cfg) as graph:
            t0 = time.monotonic()
            graph.start()
            graph.wait_ready(probe)
            startup = time.monotonic() - t0
            graph.set_paused(probe, False)
            end = time.monotonic() + args.duration
            while time.monotonic() < end:
                problem = graph.dead_child()
                if problem:
                    raise SystemExit(f"bench_graph_realtime: {problem}")
                time.sleep(0.2)
        stats = json.loads((work / "stats.json").read_text())
    run.finish({
        "bench": "graph_realtime", "task": args.task, "robots": args.robots, "policy_processes": policies,
        "recorder": args.record, "executor": args.executor, "duration_s": args.duration,
        "control_period_ms": 64.0, "ticks": stats["ticks"], "missed_periods": stats["missed_periods"],
        "jitter_p50_ms": round(stats["jitter_p50_ms"], 3), "jitter_p99_ms": round(stats["jitter_p99_ms"], 3),
        "jitter_max_ms": round(stats["jitter_max_ms"], 3), "tick_work_p50_ms": round(stats["work_p50_ms"], 3),
        "tick_work_p99_ms": round(stats["work_p99_ms"], 3),
        "stale_command_robot_ticks": stats["stale_command_robot_ticks"],
        "startup_s": round(startup, 1), "cpus": os.cpu_count(),
        "load_avg_1min_start": round(load0[0], 2), "load_avg_1min_end": round(os.getloadavg()[0], 2)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
