#!/usr/bin/env python3
"""The README graph command N times beside a CPU burner: messages lost per run.

Runs ``bash scripts/run_graph.sh --task searching --num-robots 5 --episodes 2 --record DIR``
(plus ``--log-dir``, which changes nothing else) ``--runs`` times, one after another, while
``--burners`` busy-loop processes keep the 2 cores loaded (4 burners: load about 4 plus the
graph). Per run it prints one JSON line on stderr (the progress): exit code, wall time,
lockstep steps/s (recorded steps over the span of the bag's log times), messages lost per
topic (the recorder's completeness summary and the exact count the launcher checks: episodes
x (steps + 1) per sensor topic), and the 1-minute load average at start and end. At the end
the JSON result, the runs and a summary (lost per run, runs with no loss, the longest streak of
loss-free runs), goes to stdout and to bench/results/graph_load-<UTC date>.json with the run
block of bench/_results.py (command, commit, dates, CPU count, load at start and end).
``--episode-steps`` other than the launcher's 800 is passed on (the smoke test's short runs).

``--snapshot`` (default on) copies the launcher scripts into a temporary tree first, so that
editing the working tree during a long benchmark does not change the runs (the packages are
still imported from the working tree).

    python bench/bench_graph_load.py --runs 20 --out /tmp/load_bench
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "irl_trainer"))

from _results import BenchRun  # noqa: E402  (bench/_results.py: the results file)

LIGHTS = tuple(f"ls{i}" for i in range(8))
LAUNCHER_EPISODE_STEPS = 800


def start_burners(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def snapshot_root() -> Path:
    """A tree with copies of the launcher scripts and links to everything else."""
    root = Path(tempfile.mkdtemp(prefix="graph_bench_root_"))
    shutil.copytree(REPO / "scripts", root / "scripts")
    (root / "ros_ws").mkdir()
    shutil.copytree(REPO / "ros_ws" / "scripts", root / "ros_ws" / "scripts")
    shutil.copytree(REPO / "ros_ws" / "config", root / "ros_ws" / "config")
    shutil.copy(REPO / "requirements.txt", root / "requirements.txt")
    for name in (".venv", "epuck_sim", "policy_node", "irl_trainer", "recordings"):
        os.symlink(REPO / name, root / name)
    return root


def analyse(bag: Path, robots: int, episodes: int, steps: int) -> dict:
    """Lost messages per topic, steps/s and counts of one recorded bag."""
    from irl_trainer.bags import completeness as cm
    from irl_trainer.bags import metadata as md
    out: dict = {"lost_by_topic": {}, "summary_found": False}
    try:
        info = md.parse((bag / md.METADATA_FILE).read_text())
    except (OSError, md.MetadataError) as exc:
        out["error"] = str(exc)
        return out
    out["messages"] = info.message_count
    counts = {t.name: t.message_count for t in info.topics}
    lost: dict[str, int] = {}
    text = info.custom_data.get(cm.CUSTOM_DATA_KEY)
    if text is not None:
        summary = cm.loads(text)
        out["summary_found"] = True
        out["complete_flag"] = summary["complete"]
        out["restarts"] = len(summary["restarts"])
        lost.update(cm.lost_by_topic(summary))
    want = episodes * (steps + 1)
    for i in range(robots):
        for kind in LIGHTS + ("odom", "pose", "task_flag"):
            topic = f"/epuck_{i}/{kind}"
            lost[topic] = max(lost.get(topic, 0), want - counts.get(topic, 0))
    out["lost_by_topic"] = {t: n for t, n in sorted(lost.items()) if n > 0}
    out["lost"] = sum(out["lost_by_topic"].values())
    span = info.duration_ns / 1e9
    out["steps_per_s"] = round(episodes * steps / span, 1) if span > 0 else None
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--burners", type=int, default=4, help="busy-loop processes beside the graph")
    ap.add_argument("--out", default=None, help="directory for the bags and logs (default: a temp dir)")
    ap.add_argument("--task", default="searching")
    ap.add_argument("--num-robots", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--episode-steps", type=int, default=LAUNCHER_EPISODE_STEPS,
                    help="steps per episode (the launcher's default is not passed, so the command is the README's)")
    ap.add_argument("--no-snapshot", action="store_true", help="run the working tree's scripts")
    ap.add_argument("--keep-bags", action="store_true", help="keep every bag (default: only incomplete ones)")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per run before it is killed")
    a = ap.parse_args()
    bench_run = BenchRun("graph_load")
    # Started in the background, SIGINT may be ignored: make SIGINT and SIGTERM end the runs
    # through the finally below (burners and the running graph are stopped).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    out = Path(a.out or tempfile.mkdtemp(prefix="graph_load_"))
    out.mkdir(parents=True, exist_ok=True)
    root = REPO if a.no_snapshot else snapshot_root()
    burners = start_burners(a.burners)
    results = []
    try:
        time.sleep(2.0)
        for k in range(a.runs):
            run_dir = out / f"run_{k:02d}"
            bag = run_dir / "bag"
            run_dir.mkdir(parents=True, exist_ok=True)
            cmd = ["bash", str(root / "scripts" / "run_graph.sh"), "--task", a.task,
                   "--num-robots", str(a.num_robots), "--episodes", str(a.episodes),
                   "--record", str(bag), "--log-dir", str(run_dir / "logs")]
            if a.episode_steps != LAUNCHER_EPISODE_STEPS:
                cmd += ["--episode-steps", str(a.episode_steps)]
            load_start = os.getloadavg()[0]
            t0 = time.monotonic()
            with open(run_dir / "launcher.log", "wb") as log:
                proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
                try:
                    code = proc.wait(timeout=a.timeout)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGINT)
                    code = proc.wait(timeout=60)
                except KeyboardInterrupt:
                    os.killpg(proc.pid, signal.SIGINT)     # the launcher stops its nodes
                    proc.wait(timeout=60)
                    raise
            wall = time.monotonic() - t0
            row = {"run": k, "exit_code": code, "wall_s": round(wall, 1),
                   "load_start": round(load_start, 2), "load_end": round(os.getloadavg()[0], 2)}
            row.update(analyse(bag, a.num_robots, a.episodes, a.episode_steps))
            results.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
            if row.get("lost", 1) == 0 and code == 0 and not a.keep_bags:
                shutil.rmtree(bag, ignore_errors=True)
    finally:
        for b in burners:
            b.kill()
            b.wait()
        if root is not REPO:
            shutil.rmtree(root, ignore_errors=True)
    lost = [r.get("lost") for r in results]
    streak = best = 0
    for r in results:
        ok = r.get("lost") == 0 and r["exit_code"] == 0
        streak = streak + 1 if ok else 0
        best = max(best, streak)
    rates = [r["steps_per_s"] for r in results if r.get("steps_per_s")]
    summary = {"runs": len(results), "burners": a.burners,
               "lost_per_run": lost, "runs_without_loss": sum(1 for x in lost if x == 0),
               "exit_codes": [r["exit_code"] for r in results],
               "longest_loss_free_streak": best,
               "steps_per_s_min_mean_max": [min(rates), round(sum(rates) / len(rates), 1), max(rates)] if rates else None,
               "load_min_max": [min(r["load_start"] for r in results), max(r["load_end"] for r in results)] if results else None,
               "out": str(out)}
    bench_run.finish({"bench": "graph_load", "runs": results, "summary": summary})
    return 0


if __name__ == "__main__":
    sys.exit(main())
