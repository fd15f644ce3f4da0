#!/usr/bin/env python3
"""Benchmark the lockstep ROS graph: steps per second with N robots, N policy-node processes
and the recorder, and the CPU each process spends per step. Prints JSON.

The graph is started with ros_ws/scripts/launch_graph.py's Graph (the same code as the
launcher), run for one episode of --steps steps, and timed by the simulator itself (first to
last observation published). CPU per step comes from /proc for the policy nodes and the
recorder and from the simulator's own process time. The machine's load average is reported:
on a shared 2-core machine other jobs slow every process of the graph.

    python bench/bench_graph.py                      # 5 robots, events executor, recorder on
    python bench/bench_graph.py --executor both      # compare EventsExecutor and the default
    python bench/bench_graph.py --profile /tmp/gprof # cProfile the sim, policy 0 and the recorder
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# A private ROS domain (unless one is set): another graph on the same domain and robot names
# would answer this one's observations. 215..230 are free of Linux's ephemeral ports and of
# the test suite's domains (1..200).
os.environ.setdefault("ROS_DOMAIN_ID", str(215 + os.getpid() % 16))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "ros_ws" / "scripts"))
from graph_tools import GraphProbe  # noqa: E402
from launch_graph import Graph, GraphConfig, default_actor  # noqa: E402
from _results import BenchRun  # noqa: E402  (bench/_results.py: the results file)
from epuck_sim.tasks import get_task, task_names  # noqa: E402

CONTROL_PERIOD = 0.064


def proc_cpu_seconds(pid: int) -> float | None:
    """utime + stime of a running process (s), or None if it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def random_actor(task: str, path: Path) -> str:
    """A seeded random actor, when no trained expert is shipped (throughput does not care)."""
    import torch
    from policy_node.actor import ActorPolicy
    from policy_node.ppo.networks import Actor
    torch.manual_seed(0)
    ActorPolicy(Actor(get_task(task).obs_dim), action_std=0.3, task=task).save(path)
    return str(path)


_PROFILE_MAIN = """
import cProfile, runpy, sys, time
out, sys.argv = sys.argv[1], sys.argv[2:]
prof = cProfile.Profile(time.thread_time)
try:
    prof.runcall(runpy.run_path, sys.argv[0], run_name="__main__")
except SystemExit:
    pass
finally:
    prof.dump_stats(out)
"""


class ProfiledGraph(Graph):
    """The same graph with the simulator, robot 0's policy node and the recorder run under
    cProfile (output: <dir>/<node>.prof; `python -m pstats` reads it). Profiling slows the
    profiled processes, so the figures of such a run are not the benchmark's."""

    def __init__(self, cfg: GraphConfig, out_dir: Path) -> None:
        super().__init__(cfg)
        self.out_dir = out_dir
        out_dir.mkdir(parents=True, exist_ok=True)

    def _wrap(self, cmd: list[str], name: str) -> list[str]:
        # Timer: the main thread's CPU time, i.e. the Python side without the DDS threads and
        # without the time the process spends descheduled on a shared machine.
        return [sys.executable, "-P", "-c", _PROFILE_MAIN, str(self.out_dir / f"{name}.prof")] + cmd

    def sim_command(self) -> list[str]:
        return self._wrap(super().sim_command(), "sim_node")

    def policy_command(self, index: int) -> list[str]:
        cmd = super().policy_command(index)
        return self._wrap(cmd, "policy_node_0") if index == 0 else cmd

    def recorder_command(self) -> list[str]:
        return self._wrap(super().recorder_command(), "recorder_node")


def run_once(args: argparse.Namespace, executor: str, work: Path) -> dict[str, Any]:
    actor = args.actor or default_actor(args.task) or random_actor(args.task, work / "actor.safetensors")
    stats_path = work / f"stats_{executor}.json"
    bag = work / f"bag_{executor}" if args.record else None
    cfg = GraphConfig(task=args.task, num_robots=args.robots, mode="lockstep", seed=args.seed, episodes=1,
                      episode_steps=args.steps, actor=actor, record=str(bag) if bag else None,
                      executor=executor, log_dir=str(work / f"logs_{executor}"),
                      sim_params={"stats_path": str(stats_path), "proximity": args.proximity,
                                  **({"history_depth": args.history_depth} if args.history_depth else {})},
                      policy_params={"history_depth": args.history_depth} if args.history_depth else {},
                      recorder_params={"executor": executor, "proximity": args.record_proximity})
    load_start = os.getloadavg()
    graph = ProfiledGraph(cfg, Path(args.profile)) if args.profile else Graph(cfg)
    with GraphProbe("bench_graph") as probe, graph:
        t0 = time.monotonic()
        graph.start()
        discovery = graph.wait_ready(probe)
        startup = time.monotonic() - t0
        others = {c.name: c for c in graph.children() if c is not graph.sim}
        cpu0 = {n: proc_cpu_seconds(c.pid) for n, c in others.items()}
        graph.set_paused(probe, False)
        while graph.sim.poll() is None:
            time.sleep(0.05)
        cpu1 = {n: proc_cpu_seconds(c.pid) for n, c in others.items()}
    stats = json.loads(stats_path.read_text())
    steps = max(1, stats["observations"] - 1)
    policy_cpu = sum((cpu1[n] or 0) - (cpu0[n] or 0) for n in others if n.startswith("policy_node"))
    rec_cpu = ((cpu1.get("recorder_node") or 0) - (cpu0.get("recorder_node") or 0)) if args.record else 0.0
    out: dict[str, Any] = {
        "executor": executor,
        "proximity": args.proximity,
        "recorded_proximity": args.record_proximity,
        "history_depth": args.history_depth or 1000,
        "steps": steps,
        "wall_s": round(stats["wall_s"], 3),
        "steps_per_s": round(stats["observations_per_s"], 1),
        "real_time_factor": round(stats["observations_per_s"] * CONTROL_PERIOD, 2),
        "command_timeouts": stats["command_timeouts"],
        "startup_s": round(startup, 2), "discovery_wait_s": round(discovery, 2),
        "cpu_ms_per_step": {"sim": round(stats["cpu_s"] / steps * 1e3, 3),
                            "policies_total": round(policy_cpu / steps * 1e3, 3),
                            "recorder": round(rec_cpu / steps * 1e3, 3)},
        "sim_advance_p50_ms": round(stats["advance_p50_ms"], 3),
        "load_avg_1min_start": round(load_start[0], 2), "load_avg_1min_end": round(os.getloadavg()[0], 2),
    }
    if bag is not None:
        import yaml
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        out["bag_messages"] = meta["message_count"]
        out["bag_bytes"] = sum(f.stat().st_size for f in bag.iterdir())
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", choices=task_names(), default="searching")
    p.add_argument("--robots", type=int, default=5)
    p.add_argument("--steps", type=int, default=1600, help="steps of the timed episode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--executor", choices=("events", "single", "both"), default="events")
    p.add_argument("--no-record", dest="record", action="store_false", help="run without the recorder")
    p.add_argument("--no-proximity", dest="proximity", action="store_false",
                   help="run the simulator with -p proximity:=false (no ps0..ps7 ray casts and messages)")
    p.add_argument("--record-proximity", action="store_true",
                   help="the recorder also records every robot's ps0..ps7 (recorder -p proximity:=true)")
    p.add_argument("--actor", default=None, help="actor weights (default: shipped expert, else random)")
    p.add_argument("--history-depth", type=int, default=0,
                   help="writer history depth of the sim's and policies' per-robot topics (default: the nodes' 1000)")
    p.add_argument("--profile", default=None, metavar="DIR",
                   help="run the simulator, policy node 0 and the recorder under cProfile, output in DIR")
    args = p.parse_args()
    run = BenchRun("graph")
    executors = ["events", "single"] if args.executor == "both" else [args.executor]
    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        runs = [run_once(args, ex, Path(tmp)) for ex in executors]
    run.finish({"bench": "graph_lockstep", "task": args.task, "robots": args.robots,
                "policy_processes": args.robots, "recorder": args.record, "cpus": os.cpu_count(),
                "ros_domain_id": int(os.environ["ROS_DOMAIN_ID"]),
                "target_steps_per_s": 150, "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
