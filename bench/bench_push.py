"""Benchmark: large parameter pushes against a driving robot (realtime graph, 1 robot).

For each size (default 1, 10, 50, 100 MB) a separate client process pushes that many bytes as
``actor_weights`` over SetParameters (tests/ros/push_client.py); meanwhile this process records
the robot's cmd_vel with their DDS source timestamps (when the policy node published them).
Printed as JSON per push: the largest gap between consecutive commands from the request's
sending to its answer (+0.3 s) and, for comparison, over the 3 s before it without a push
(the machine's own jitter at this load), the client's call time, the result, the policy node's RSS
(its own process and, separately, the set-parameters child) before and after, and the load average.
The JSON also goes to bench/results/push-<UTC date>.json with the run block of bench/_results.py
(command, commit, dates, CPU count, load at start and end).

    python bench/bench_push.py [--sizes 1,10,50,100] [--max-weights-bytes N]

``--max-weights-bytes`` raises the policy node's cap so that big pushes are received and
parsed instead of being refused by size.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "ros_ws" / "scripts"))
sys.path.insert(0, str(REPO / "tests" / "ros"))
os.environ.setdefault("ROS_DOMAIN_ID", str(200 + os.getpid() % 30))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import numpy as np  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402

from graph_tools import GraphProbe  # noqa: E402
from launch_graph import Graph, GraphConfig  # noqa: E402
from ros_graph_helpers import constant_actor, save, wait_until  # noqa: E402

from epuck_sim import ros_contract as rc  # noqa: E402
from _results import BenchRun  # noqa: E402  (bench/_results.py: the results file)


def rss_mb(pid: int) -> dict[str, float]:
    """Resident set size (MB) of the policy node `pid` and of its child (the set-parameters process)."""
    def one(p: int) -> float:
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    return round(int(line.split()[1]) / 1024, 1)
        except OSError:
            pass
        return 0.0
    try:
        children = [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        children = []
    return {"node": one(pid), "set_parameters_process": sum(one(c) for c in children)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1,10,50,100", help="push sizes in MB")
    ap.add_argument("--max-weights-bytes", type=int, default=0, help="policy node cap (0: its default)")
    args = ap.parse_args()
    bench_run = BenchRun("push")
    work = Path(tempfile.mkdtemp(prefix="bench_push_"))
    actor = save(constant_actor("navigation", 1.5, 0.5), work / "circle.safetensors")
    policy_params = {"max_weights_bytes": args.max_weights_bytes} if args.max_weights_bytes else {}
    cfg = GraphConfig(task="navigation", num_robots=1, mode="realtime", actor=actor, log_dir=str(work / "logs"),
                      policy_params=policy_params)
    cmds: list[int] = []
    runs = []
    with GraphProbe("bench_push") as probe, Graph(cfg) as g:
        probe.node.create_subscription(Twist, "/epuck_0/cmd_vel",
                                       lambda _m, info: cmds.append(info["source_timestamp"]),
                                       rc.topic_qos("/epuck_0/cmd_vel"))
        with contextlib.redirect_stdout(sys.stderr):     # stdout is the JSON result
            g.run(probe)
        wait_until(lambda: len(cmds) >= 30, 60, probe.spin_for, "commands")
        pid = g.policies[0].pid
        for mb in [float(x) for x in args.sizes.split(",")]:
            quiet_from = time.time()
            probe.spin_for(3.0)                     # a window without a push: the baseline gap at this load
            quiet = [c for c in cmds if c >= int(quiet_from * 1e9)]
            baseline = float(np.diff(quiet).max() / 1e9) if len(quiet) > 1 else None
            before = rss_mb(pid)
            load0 = os.getloadavg()[0]
            proc = subprocess.Popen([sys.executable, "-O", str(REPO / "tests" / "ros" / "push_client.py"),
                                     "--mb", str(mb)], stdout=subprocess.PIPE, text=True)
            while proc.poll() is None:
                probe.spin_for(0.05)
            out = json.loads(proc.stdout.read().strip().splitlines()[-1])
            probe.spin_for(1.0)
            lo, hi = int((out["sent_wall"] - 0.2) * 1e9), int((out["answered_wall"] + 0.3) * 1e9)
            window = [c for c in cmds if lo <= c <= hi]
            gap = float(np.diff(window).max() / 1e9) if len(window) > 1 else None
            runs.append({"mb": mb, "successful": out["successful"][0], "reason": out["reasons"][0][:120],
                         "build_s": round(out["build_s"], 2), "call_s": round(out["call_s"], 3),
                         "max_cmd_gap_s": None if gap is None else round(gap, 3), "commands": len(window),
                         "baseline_max_gap_s_3s_before": None if baseline is None else round(baseline, 3),
                         "rss_before_mb": before, "rss_after_mb": rss_mb(pid),
                         "load_avg_1min": [round(load0, 2), round(os.getloadavg()[0], 2)]})
            print(json.dumps(runs[-1]), file=sys.stderr, flush=True)
    bench_run.finish({"bench": "push", "cpus": os.cpu_count(), "max_weights_bytes": args.max_weights_bytes or
                      "default (4 MiB)", "runs": runs})


if __name__ == "__main__":
    main()
