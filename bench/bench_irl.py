"""Benchmark: wall time of the offline IRL-RL loop per task, split by phase; prints JSON.

    python bench/bench_irl.py                      # paper budget: 3 rounds x 250k robot-steps
    python bench/bench_irl.py --budget quick       # the reproduce quick budget
    python bench/bench_irl.py --recipe paper       # the paper's literal loop
    python bench/bench_irl.py --tasks navigation --rounds 1 --robot-steps-per-round 20000
    python bench/bench_irl.py --other-modes        # searching/continuous + navigation/segmented

Expert demonstrations: recordings/demos/<task>_expert when present, else a bag of the
scripted demonstrator written to a temporary folder (the JSON says which).
Phases: ppo, collection (pi_k and random-policy episodes), bag_io (write + read back),
reward_training, evaluation, metrics (correlations, EPIC, discriminator accuracy).
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from irl_trainer.algorithm.config import BUDGETS, RECIPES, IRLConfig
from epuck_sim.tasks import task_names
from irl_trainer.cli import DEFAULT_DEMOS, expert_dir, paper_settings
from irl_trainer.algorithm.rounds import run_irl
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load


def expert_bags(task: str, demos: Path, tmp: Path) -> tuple[Path, str]:
    """Shipped demonstrations, or scripted-controller ones written now."""
    shipped = expert_dir(demos, task)
    if shipped.exists():
        return shipped, str(shipped)
    from irl_trainer.cli import main as cli_main
    out = tmp / f"{task}_expert"
    cli_main(["demos", "--task", task, "--episodes", "8", "--out", str(out)])
    return out, "scripted controller (shipped bags missing)"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--budget", choices=tuple(BUDGETS), default="paper")
    p.add_argument("--recipe", choices=tuple(RECIPES), default="default")
    p.add_argument("--tasks", nargs="+", choices=task_names(), default=[t for t, _ in paper_settings()])
    p.add_argument("--rounds", type=int, default=None)
    p.add_argument("--robot-steps-per-round", type=int, default=None)
    p.add_argument("--other-modes", action="store_true",
                   help="run each task in the mode the paper does not use for it")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--demos", type=Path, default=DEFAULT_DEMOS)
    p.add_argument("--out", type=Path, default=None, help="keep outputs here (default: temp)")
    args = p.parse_args()
    run = BenchRun("irl")
    modes = dict(paper_settings(args.tasks))
    if args.other_modes:
        modes = {t: ("continuous" if m == "segmented" else "segmented") for t, m in modes.items()}
    overrides: dict = {"seed": args.seed}
    if args.rounds is not None:
        overrides["rounds"] = args.rounds
    if args.robot_steps_per_round is not None:
        overrides["robot_steps_per_round"] = args.robot_steps_per_round
    report = {"benchmark": "bench_irl", "budget": args.budget, "recipe": args.recipe,
              "overrides": overrides,
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "load_avg_1m_at_start": os.getloadavg()[0]},
              "tasks": {}}
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        root = args.out or tmp / "runs"
        for task in args.tasks:
            bags, source = expert_bags(task, args.demos, tmp)
            cfg = IRLConfig.make(budget=args.budget, recipe=args.recipe, task=task,
                                 mode=modes.get(task, "continuous"), **overrides)
            t0, load0 = time.perf_counter(), os.getloadavg()[0]
            result = run_irl(cfg, [bags], root / f"{task}_{cfg.mode}", progress=False)
            wall = time.perf_counter() - t0
            metric = result["final"].get("task_metric")
            report["tasks"][task] = {"mode": cfg.mode, "expert_source": source,
                                     "wall_s": round(wall, 2), "phases_s": result["timing_s"],
                                     "load_avg_1m": [load0, os.getloadavg()[0]],
                                     "robot_steps_ppo": cfg.rounds * cfg.robot_steps_per_round,
                                     "per_round": [r["policy_scores"][metric]
                                                   for r in result["rounds"]],
                                     "round_selection": {
                                         k: result["round_selection"].get(k)
                                         for k in ("method", "selected", "distances")},
                                     "final": result["final"],
                                     "last_round": result["last_round"]}
    report["machine"]["load_avg_1m_at_end"] = os.getloadavg()[0]
    run.finish(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
