"""Benchmark: the learned reward in settings its run never saw (swarm-irl transfer); prints JSON.

    python bench/bench_transfer.py                 # the main job's runs in results/irl/
    python bench/bench_transfer.py --make-runs     # run the main job (quick budget) first
    python bench/bench_transfer.py --runs results/irl/navigation_continuous --seeds 0 1
    python bench/bench_transfer.py --robot-steps 20000 --settings robots_2 arena_5m

For each IRL run (default: the two runs of `bash scripts/main.sh`, results/irl/
searching_segmented and navigation_continuous) this runs `swarm-irl transfer` (PPO from
scratch on the run's returned reward in each unseen setting, PPO on the true reward with the
same budget and seeds, behaviour cloning from the run's expert bags, the run's returned
policy as it is), writes the run's transfer.json, and prints per setting: learned-reward
PPO, true-reward PPO, BC, the ratio learned/true and whether it reaches the target
(>= 0.9). The PPO budget defaults to the run's own per round (quick budget: 100,000
robot-steps, K = 20). One line of progress per trained policy (stderr).
"""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from irl_trainer.algorithm.transfer import SETTINGS, TARGET_RATIO, TransferConfig, format_table, \
    read_run, run_transfer
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load

DEFAULT_ROOT = Path("results/irl")
DEFAULT_RUNS = ("searching_segmented", "navigation_continuous")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=Path, nargs="+", default=None,
                   help=f"IRL run directories (default: {DEFAULT_ROOT}/<{'|'.join(DEFAULT_RUNS)}>)")
    p.add_argument("--make-runs", action="store_true",
                   help=f"first run the main job (swarm-irl reproduce, quick budget) into {DEFAULT_ROOT}")
    p.add_argument("--settings", nargs="+", default=None, choices=tuple(SETTINGS),
                   help="settings to run (default: all unseen ones); each run takes those of its task")
    p.add_argument("--robot-steps", type=int, default=None)
    p.add_argument("--ppo-epochs", type=int, default=None)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--eval-episodes", type=int, default=None)
    p.add_argument("--bc-epochs", type=int, default=None)
    args = p.parse_args()
    logging.basicConfig(level=logging.INFO, stream=sys.stderr,
                        format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    bench = BenchRun("transfer")
    runs = args.runs or [DEFAULT_ROOT / r for r in DEFAULT_RUNS]
    made = None
    if args.make_runs:
        from irl_trainer.cli import main as cli_main
        t0 = time.perf_counter()
        rc = cli_main(["reproduce", "--out", str(DEFAULT_ROOT), "--quiet", "--no-report"])
        if rc != 0:
            return rc
        made = {"command": f"swarm-irl reproduce --out {DEFAULT_ROOT} --quiet --no-report",
                "wall_s": round(time.perf_counter() - t0, 1)}
    missing = [str(r) for r in runs if not (r / "metrics.json").is_file()]
    if missing:
        print(f"bench_transfer: no IRL run in {', '.join(missing)}; run `bash scripts/main.sh` "
              "first or pass --make-runs", file=sys.stderr)
        return 2
    results, tables = [], []
    for run_dir in runs:
        task = read_run(run_dir).task
        # --settings names settings of both tasks: each run takes those of its task
        chosen = [n for n in args.settings if SETTINGS[n].applies_to(task)] if args.settings else None
        if args.settings:
            skipped = sorted(set(args.settings) - set(chosen))
            if skipped:
                print(f"bench_transfer: {run_dir}: {task} has no setting(s) {skipped}, skipped",
                      file=sys.stderr)
        tcfg = TransferConfig(settings=tuple(chosen) if chosen else None,
                              robot_steps=args.robot_steps, ppo_epochs=args.ppo_epochs,
                              seeds=tuple(args.seeds), eval_episodes=args.eval_episodes,
                              bc_epochs=args.bc_epochs)
        t0 = time.perf_counter()
        data = run_transfer(run_dir, tcfg, log=logging.getLogger("bench_transfer").info)
        table = format_table(data)
        tables.append(f"{data['run']['task']} / {data['run']['mode']} ({run_dir}):\n{table}")
        results.append({
            "run": str(run_dir), "task": data["run"]["task"], "mode": data["run"]["mode"],
            "returned_round": data["run"]["round"], "budget": data["budget"],
            "bc_training": {k: data["bc"][k] for k in ("pairs", "mse_end", "optimiser_steps", "wall_s")},
            "summary": data["summary"], "wall_s": round(time.perf_counter() - t0, 1),
            "settings_run_now": data["settings_requested"],
            "settings_kept": data.get("settings_kept", []),
            "settings": [{k: e[k] for k in ("name", "what", "metric", "ratio", "bc_ratio",
                                            "meets_target", "wall_s")}
                         | {arm: {"mean": e[arm]["mean"], **({"per_seed": e[arm]["per_seed"]}
                                                           if "per_seed" in e[arm] else {})}
                            for arm in ("irl_reward_ppo", "true_reward_ppo", "bc", "irl_policy")}
                         for e in data["settings"]],
            "transfer_json": str(Path(run_dir) / "transfer.json")})
    for t in tables:
        print(t, file=sys.stderr)
    met = sum(r["summary"]["met"] for r in results)
    total = sum(r["summary"]["settings"] for r in results)
    bench.finish({"target_ratio": TARGET_RATIO, "made_runs": made, "runs": results,
                  "met": met, "settings": total})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
