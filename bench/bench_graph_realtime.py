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

Soak (results file graph_soak-*.json): ``--soak`` samples the resident memory (VmRSS) of every
node every ``--rss-interval`` seconds and reports, per node, its growth in MB per hour as the
least-squares slope of the samples after ``--warmup`` seconds (the first minutes fill DDS
histories, receive queues and the allocator's pools), plus the whole series:
    python bench/bench_graph_realtime.py --soak --duration 3600 --warmup 600   # 60 minutes

Respawn (results file graph_respawn-*.json): ``--respawns K`` SIGKILLs the recorder K times,
evenly over the run, lets the launcher's supervision respawn it, and reports per respawn the
hole in neither bag (steps and seconds, from the bags' stamps), when the new recorder started
recording and when its first stamped message came:
    python bench/bench_graph_realtime.py --robots 5 --respawns 5 --duration 60
"""
from __future__ import annotations

import argparse
import json
import os
import re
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
from _rss import growth_mb_per_hour, rss_mb  # noqa: E402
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
    p.add_argument("--soak", action="store_true", help="sample every node's RSS and report its growth")
    p.add_argument("--rss-interval", type=float, default=10.0, help="seconds between RSS samples (--soak)")
    p.add_argument("--warmup", type=float, default=600.0,
                   help="seconds of running before the growth fit starts (--soak)")
    p.add_argument("--respawns", type=int, default=0,
                   help="SIGKILL the recorder this many times, evenly over the run (it is respawned)")
    args = p.parse_args()
    if args.respawns and not args.record:
        p.error("--respawns needs the recorder")
    if args.soak and args.warmup >= args.duration:
        p.error(f"--warmup ({args.warmup} s) must be shorter than --duration ({args.duration} s)")
    run = BenchRun("graph_soak" if args.soak else "graph_respawn" if args.respawns else "graph_realtime")
    kills: list[float] = []
    rss: dict[str, list[tuple[float, float]]] = {}
    loads: list[float] = []
    policies = args.robots if args.policies is None else args.policies
    with tempfile.TemporaryDirectory(prefix="bench_rt_") as tmp:
        work = Path(tmp)
        actor = args.actor or default_actor(args.task) or random_actor(args.task, work / "actor.safetensors")
        cfg = GraphConfig(task=args.task, num_robots=args.robots, mode="realtime", actor=actor,
                          policy_robots=list(range(policies)), record=str(work / "bag") if args.record else None,
                          executor=args.executor, log_dir=str(work / "logs"), episode_steps=100000,
                          discovery_timeout=180.0, sim_params={"stats_path": str(work / "stats.json")},
                          recorder_params={"executor": args.executor}, max_restarts=max(3, args.respawns))
        load0 = os.getloadavg()
        with GraphProbe("bench_rt") as probe, Graph(cfg) as graph:
            t0 = time.monotonic()
            graph.start()
            graph.wait_ready(probe)
            startup = time.monotonic() - t0
            graph.set_paused(probe, False)
            t_run = time.monotonic()
            end = t_run + args.duration
            next_sample = t_run
            kill_every = args.duration / (args.respawns + 1) if args.respawns else None
            while time.monotonic() < end:
                if kill_every and len(kills) < args.respawns and \
                        time.monotonic() - t_run >= kill_every * (len(kills) + 1):
                    os.kill(graph.recorder.pid, 9)
                    kills.append(time.time())
                problem = graph.supervise() if args.respawns else graph.dead_child()
                if problem:
                    raise SystemExit(f"bench_graph_realtime: {problem}")
                if args.soak and time.monotonic() >= next_sample:
                    next_sample += args.rss_interval
                    sample_rss(graph, rss, time.monotonic() - t_run)
                    loads.append(os.getloadavg()[0])
                time.sleep(0.2)
            bag_bytes = sum(f.stat().st_size for f in (work / "bag").iterdir()) if args.record else None
            paths = list(graph.record_paths)
        stats = json.loads((work / "stats.json").read_text())
        recording = recording_counts(Path(paths[-1])) if args.record else None
        respawn = respawn_report(paths, kills, work / "logs" / "recorder_node.log") if args.respawns else None
    run.finish({
        "bench": "graph_realtime", "task": args.task, "robots": args.robots, "policy_processes": policies,
        "recorder": args.record, "executor": args.executor, "duration_s": args.duration,
        "control_period_ms": 64.0, "ticks": stats["ticks"], "missed_periods": stats["missed_periods"],
        "jitter_p50_ms": round(stats["jitter_p50_ms"], 3), "jitter_p99_ms": round(stats["jitter_p99_ms"], 3),
        "jitter_max_ms": round(stats["jitter_max_ms"], 3), "tick_work_p50_ms": round(stats["work_p50_ms"], 3),
        "tick_work_p99_ms": round(stats["work_p99_ms"], 3),
        "stale_command_robot_ticks": stats["stale_command_robot_ticks"],
        "startup_s": round(startup, 1), "cpus": os.cpu_count(),
        "load_avg_1min_start": round(load0[0], 2), "load_avg_1min_end": round(os.getloadavg()[0], 2),
        "recording": recording, **({"respawn": respawn} if respawn else {}),
        **(soak_report(args, rss, loads, bag_bytes) if args.soak else {})})
    return 0


def recording_counts(bag: Path) -> dict:
    """Messages in the closed bag and what its completeness summary counts as lost."""
    from irl_trainer.bags import completeness as cm
    from irl_trainer.bags import metadata as md
    info = md.parse((bag / md.METADATA_FILE).read_text(), source=str(bag))
    text = info.custom_data.get(cm.CUSTOM_DATA_KEY)
    summary = cm.loads(text) if text else None
    return {"messages": info.message_count,
            "lost": None if summary is None else sum(cm.lost_by_topic(summary).values()),
            "complete": None if summary is None else summary["complete"]}


def respawn_report(paths: list[str], kills: list[float], log: Path) -> dict:
    """Per respawn: the hole in neither bag (from stamps), and from the recorder's log lines
    (ROS wall-clock times) when the new one started recording and got its first stamped
    message, relative to the SIGKILL."""
    from irl_trainer.bags import stamp_edges as se
    text = log.read_text()
    started = [float(t) for t in re.findall(r"\[(\d+\.\d+)\] \[recorder_node\]: recording \d+ topics", text)]
    first = [(float(t), float(s)) for t, s in re.findall(
        r"\[(\d+\.\d+)\] \[recorder_node\]: first stamped message ([\d.]+) s after", text)]
    out = []
    for i, (previous, path) in enumerate(zip(paths, paths[1:])):
        newest, oldest = se.newest_stamp(previous), se.oldest_stamp(path)
        if newest is None or oldest is None:
            row = {"bag": Path(path).name, "missing_steps": None, "missing_s": None,
                   "why": f"no stamped message in {Path(previous if newest is None else path).name}"}
        else:
            gap = se.recording_gap(newest, oldest, 64_000_000)
            row = {"bag": Path(path).name, "missing_steps": gap["missing_steps"], "missing_s": gap["missing_s"]}
        if i < len(kills) and i + 1 < len(started):
            row["kill_to_recording_s"] = round(started[i + 1] - kills[i], 3)
        if i + 1 < len(first):
            row["recording_to_first_stamped_s"] = first[i + 1][1]
            if i < len(kills):
                row["kill_to_first_stamped_s"] = round(first[i + 1][0] - kills[i], 3)
        out.append(row)
    steps = [r["missing_steps"] for r in out if r["missing_steps"] is not None]
    firsts = [r["recording_to_first_stamped_s"] for r in out if "recording_to_first_stamped_s" in r]
    return {"respawns": out,
            "missing_steps_max": max(steps) if steps else None,
            "missing_steps_mean": round(sum(steps) / len(steps), 1) if steps else None,
            "recording_to_first_stamped_s_max": max(firsts) if firsts else None}


def sample_rss(graph: Graph, rss: dict[str, list[tuple[float, float]]], t: float) -> None:
    """One VmRSS sample (MB) of every node of the graph, at `t` seconds of running."""
    for child in graph.children():
        mb = rss_mb(child.pid)
        if mb is not None:
            rss.setdefault(child.name, []).append((round(t, 1), round(mb, 3)))


def soak_report(args: argparse.Namespace, rss: dict[str, list[tuple[float, float]]],
                loads: list[float], bag_bytes: int | None) -> dict:
    """Per node: RSS at the warm-up's end and at the end, growth (MB/h, slope after the
    warm-up) and the samples; the load average over the run."""
    nodes = {}
    for name, samples in sorted(rss.items()):
        after = [m for t, m in samples if t >= args.warmup]
        growth = growth_mb_per_hour(samples, args.warmup)
        nodes[name] = {"rss_mb_first": samples[0][1], "rss_mb_at_warmup_end": after[0] if after else None,
                       "rss_mb_last": samples[-1][1], "rss_mb_max": max(m for _, m in samples),
                       "growth_mb_per_hour": None if growth is None else round(growth, 3),
                       "samples_s_mb": samples}
    growths = {n: v["growth_mb_per_hour"] for n, v in nodes.items() if v["growth_mb_per_hour"] is not None}
    return {"soak": {
        "warmup_s": args.warmup, "rss_interval_s": args.rss_interval,
        "growth_method": "least-squares slope of VmRSS samples taken after the warm-up, in MB (1e6 B) per hour",
        "recorder_growth_mb_per_hour": growths.get("recorder_node"),
        "max_growth_mb_per_hour": max(growths.values()) if growths else None,
        "max_growth_node": max(growths, key=growths.get) if growths else None,
        "load_avg_1min_during": {"min": round(min(loads), 2), "mean": round(sum(loads) / len(loads), 2),
                                 "max": round(max(loads), 2)} if loads else None,
        "bag_bytes": bag_bytes, "nodes": nodes}}


if __name__ == "__main__":
    sys.exit(main())
