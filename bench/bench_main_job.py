"""Benchmark: the main job (`swarm-irl reproduce`, what scripts/main.sh runs) as a whole
process, split into its settings, their phases and the report; prints JSON.

    python bench/bench_main_job.py                 # the main job as README runs it
    python bench/bench_main_job.py --runs 3        # three runs one after the other (median quoted)
    python bench/bench_main_job.py -- --seed 1     # arguments after -- go to swarm-irl reproduce

Each run starts `swarm-irl reproduce --out <temp dir>` (as `python -m irl_trainer.cli`; setup excluded: the environment must
exist) and reads back what it wrote: summary.json (wall time per setting) and each setting's
metrics.json (`timing_s` per phase and per round); settings that ran side by side (`--jobs`)
overlap, so their span is summary.json's `wall_s`. Per round, the overhead is everything but
PPO: (round - ppo) / ppo; per setting, the non-PPO phases over the PPO phase. The report's
time is the process's wall time minus the settings'. Wall and CPU seconds are the child's own
(resource accounting of the finished process).
"""
from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _results import REPO, BenchRun  # bench/_results.py: the results file with command, commit, load


def setting_figures(metrics: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """Phases, per-round overhead ratios and headline metrics of one setting's metrics.json."""
    phases = dict(metrics.get("timing_s") or {})
    ppo = float(phases.get("ppo", 0.0))
    rounds = []
    for rec in metrics.get("rounds", []):
        t = rec.get("timing_s") or {}
        r_ppo, r_all = float(t.get("ppo", 0.0)), float(t.get("round", 0.0))
        rounds.append({"round": rec.get("round"), "round_s": r_all, "ppo_s": r_ppo, "phases_s": t,
                       "overhead_s": round(r_all - r_ppo, 3),
                       "overhead_ratio": round((r_all - r_ppo) / r_ppo, 3) if r_ppo else None})
    non_ppo = sum(v for k, v in phases.items() if k != "ppo")
    final = metrics.get("final") or {}
    return {"wall_s": wall_s, "phases_s": phases,
            "overhead_ratio": round(non_ppo / ppo, 3) if ppo else None,
            "rounds": rounds,
            "max_round_overhead_ratio": max((r["overhead_ratio"] or 0.0) for r in rounds) if rounds else None,
            "final": {k: final.get(k) for k in ("round", "task_metric", "policy", "expert",
                                                "task_metric_ratio", "true_return_ratio",
                                                "pearson", "spearman", "epic")}}


def one_run(extra: list[str], keep: Path | None) -> dict[str, Any]:
    """One main-job process into a temporary folder (or keep/run_<n>)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = keep if keep is not None else Path(tmp) / "irl"
        cmd = [sys.executable, "-m", "irl_trainer.cli", "reproduce", "--out", str(out), "--fresh", *extra]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            raise SystemExit(f"bench_main_job: {' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr[-3000:]}")
        summary = json.loads((out / "summary.json").read_text())
        settings = {}
        for row in summary["settings"]:
            metrics = json.loads((out / row["metrics"]).read_text())   # relative to summary.json's folder
            settings[f"{row['task']}_{row['mode']}"] = setting_figures(metrics, float(row["wall_s"]))
        # the settings' span (they may run side by side: --jobs); the rest is startup + report
        settings_s = float(summary.get("wall_s", sum(s["wall_s"] for s in settings.values())))
        return {"command": " ".join(cmd), "wall_s": round(wall, 2), "jobs": summary.get("jobs", 1),
                "cpu_s": round((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), 2),
                "settings_s": round(settings_s, 2), "report_and_startup_s": round(wall - settings_s, 2),
                "settings": settings}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=1, help="main-job runs, one after the other")
    p.add_argument("--keep", type=Path, default=None, help="write the runs here (default: temp)")
    p.add_argument("--label", default="", help="a word for the results file name (e.g. before)")
    p.add_argument("--baseline", type=Path, default=None,
                   help="an earlier results file of this bench: the report adds the ratios of "
                        "the median wall and CPU times to its (this / baseline)")
    p.add_argument("extra", nargs="*", help="arguments for swarm-irl reproduce (after --)")
    args = p.parse_args()
    if args.runs < 1:
        p.error("--runs must be >= 1")
    run = BenchRun("main_job" + (f"_{args.label}" if args.label else ""))
    runs = []
    for i in range(args.runs):
        keep = args.keep / f"run_{i}" if args.keep else None
        runs.append(one_run(list(args.extra), keep))
        print(f"[bench_main_job] run {i + 1}/{args.runs}: {runs[-1]['wall_s']} s wall", file=sys.stderr)
    report = {"benchmark": "bench_main_job", "runs": runs,
              "median_wall_s": statistics.median(r["wall_s"] for r in runs),
              "median_cpu_s": statistics.median(r["cpu_s"] for r in runs)}
    if args.baseline is not None:
        base = json.loads(args.baseline.read_text())
        report["baseline"] = {"file": str(args.baseline), "commit": base.get("run", {}).get("git_commit"),
                              "median_wall_s": base["median_wall_s"], "median_cpu_s": base["median_cpu_s"],
                              "wall_ratio": round(report["median_wall_s"] / base["median_wall_s"], 3),
                              "cpu_ratio": round(report["median_cpu_s"] / base["median_cpu_s"], 3)}
    run.finish(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
