"""Benchmark: messages per second recorder_node writes with no loss, fed by a publisher process.

For each target rate the recorder (a real subprocess) records 5 robots' contract sensor
topics (11 per robot) while tests/bags/contract_publisher.py publishes at that rate; then the
bag's per-topic counts are compared with what was published. Prints one JSON object.

It also times the offline path the IRL loop uses (write_rollout_bag + load_bags of one
5-robot episode). Figures are noisy on a shared 2-core machine.

    python bench/bench_recorder.py [--rates 2000 5000 8000 12000] [--seconds 4]
                                   [--executor events single] [--io-steps 800] [--no-live]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load

ROOT = Path(__file__).resolve().parents[1]
PUBLISHER = ROOT / "tests" / "bags" / "contract_publisher.py"
TOPICS_PER_ROBOT = 11


def run_once(rate: float, seconds: float, robots: int, executor: str, workdir: Path) -> dict:
    """Record one publisher run at `rate` messages/s; return counts and loss."""
    from irl_trainer.bags import BagReader

    steps_per_s = rate / (robots * TOPICS_PER_ROBOT)
    steps = max(10, int(steps_per_s * seconds))
    bag = workdir / f"bench_{executor}_{int(rate)}"
    err_path = workdir / f"recorder_{executor}_{int(rate)}.err"
    with open(err_path, "w") as err_file:
        rec = subprocess.Popen([sys.executable, "-m", "irl_trainer.recorder_node", "--ros-args",
                                "-p", f"output_path:={bag}", "-p", f"num_robots:={robots}",
                                "-p", "autostart:=true", "-p", f"executor:={executor}"],
                               stdout=subprocess.DEVNULL, stderr=err_file, text=True)
    cpu0 = os.times()
    pub = subprocess.run([sys.executable, str(PUBLISHER), "--robots", str(robots), "--steps",
                          str(steps), "--rate", str(steps_per_s)], capture_output=True, text=True,
                         timeout=seconds * 10 + 60)
    lines = [json.loads(x) for x in pub.stdout.splitlines() if x.startswith("{")]
    done = lines[-1] if lines else {}
    if "elapsed" not in done:
        rec.kill()
        raise RuntimeError(f"publisher failed: {pub.stdout} {pub.stderr}")
    # The recorder drains its queues itself on SIGINT (until no message came for its
    # drain_quiet, at most drain_timeout) before it closes the bag; its CPU time, draining
    # included, comes from wait4's resource usage of the exited process.
    rec.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 60
    while True:
        pid, status, usage = os.wait4(rec.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            rec.kill()
            raise RuntimeError(f"recorder did not exit within 60 s of SIGINT: {err_path}")
        time.sleep(0.05)
    rec.returncode = os.waitstatus_to_exitcode(status)
    rec_cpu = usage.ru_utime + usage.ru_stime
    err = err_path.read_text()
    cpu1 = os.times()
    counts = BagReader(bag).message_counts()
    sensor_counts = [c for t, c in counts.items() if t.rsplit("/", 1)[-1] in
                     ("ls0", "ls1", "ls2", "ls3", "ls4", "ls5", "ls6", "ls7", "odom", "pose",
                      "task_flag")]
    published = steps * robots * TOPICS_PER_ROBOT
    recorded = sum(sensor_counts)
    return {
        "target_rate": rate,
        "achieved_publish_rate": round(published / done["elapsed"], 1),
        "published": published,
        "recorded": recorded,
        "lost": published - recorded,
        "loss_free": recorded == published,
        "recorder_exit": rec.returncode,
        "recorder_cpu_s": round(rec_cpu, 2),
        "recorder_cpu_us_per_msg": round(1e6 * rec_cpu / max(recorded, 1), 1),
        "all_processes_cpu_s": round((cpu1.children_user + cpu1.children_system)
                                     - (cpu0.children_user + cpu0.children_system), 2),
        "stderr_tail": err.strip().splitlines()[-1:] if rec.returncode else [],
    }


def bag_io(robots: int, steps: int, workdir: Path) -> dict:
    """Offline path of the IRL loop: write_rollout_bag then load_bags of one episode."""
    from types import SimpleNamespace

    import numpy as np
    from irl_trainer.data import load_bags, write_rollout_bag

    rng = np.random.default_rng(0)
    t_len = steps + 1
    cfg = SimpleNamespace(task="searching", goal_center=(1.0, 1.0), goal_radius=0.25,
                          control_period=0.064, episode_steps=steps, num_boxes=10)
    ep = SimpleNamespace(arena=0, episode=0, seed=0, boxes=rng.uniform(-1, 1, (10, 2)),
                         poses=rng.uniform(-1, 1, (t_len, robots, 3)),
                         raw_light=rng.integers(0, 4096, (t_len, robots, 8)).astype(float),
                         flags=rng.random((t_len, robots)) < 0.1,
                         twists=rng.uniform(0, 0.2, (t_len, robots, 2)))
    t0 = time.perf_counter()
    path = write_rollout_bag(workdir / "io_bag", [ep], cfg, seed=0)
    t1 = time.perf_counter()
    data = load_bags([path])
    t2 = time.perf_counter()
    robot_steps = t_len * robots
    assert data.num_steps == robot_steps
    return {"robot_steps": robot_steps, "messages": robot_steps * 12 + 2,
            "write_s": round(t1 - t0, 3), "load_s": round(t2 - t1, 3),
            "write_us_per_robot_step": round(1e6 * (t1 - t0) / robot_steps, 1),
            "load_us_per_robot_step": round(1e6 * (t2 - t1) / robot_steps, 1),
            "bag_bytes": sum(f.stat().st_size for f in Path(path).iterdir())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[2000, 5000, 8000, 12000])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--robots", type=int, default=5)
    ap.add_argument("--executor", nargs="+", default=["events"], choices=["events", "single"])
    ap.add_argument("--io-steps", type=int, default=800,
                    help="episode length for the offline write/load measurement (0: skip)")
    ap.add_argument("--no-live", action="store_true", help="skip the recorder-process runs")
    args = ap.parse_args()
    run = BenchRun("recorder")
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = []
    io = {}
    with tempfile.TemporaryDirectory() as tmp:
        if args.io_steps:
            io = bag_io(args.robots, args.io_steps, Path(tmp))
        for executor in ([] if args.no_live else args.executor):
            for rate in args.rates:
                r = run_once(rate, args.seconds, args.robots, executor, Path(tmp))
                r["executor"] = executor
                results.append(r)
    best = {e: max([r["achieved_publish_rate"] for r in results
                    if r["executor"] == e and r["loss_free"]], default=0.0)
            for e in args.executor}
    run.finish({"benchmark": "recorder_node", "robots": args.robots,
                "seconds_per_run": args.seconds, "max_loss_free_msgs_per_s": best,
                "runs": results, "offline_bag_io": io,
                "note": "shared 2-core machine; noisy"}, indent=1)


if __name__ == "__main__":
    main()
