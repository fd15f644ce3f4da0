"""Benchmark: the IRL table, per seed and per round, for one or more settings; writes JSON.

    python bench/bench_irl_table.py --budget quick                       # every setting, seeds 0-4
    python bench/bench_irl_table.py --budget paper --settings searching_hard --seeds 0
    python bench/bench_irl_table.py --settings searching_paper --set reward_average=2 --label avg2

A setting is a task, a feature mode and the expert bags (SETTINGS; the bags' description
names the light preset, so searching_hard trains and evaluates on the epuck_ambient preset).
For every run and round it reports the task score and its ratio to the expert, R_omega's own
EPIC to the true reward, the EPIC of the reward PPO optimised (box arenas: the potential-
shaped form), the discriminator's accuracy and its training account; per run the returned
round, wall time and load; per setting the issue's targets: the returned round's ratio
(>= 0.9), whether a round after a round >= 0.9 fell below 0.8 ("turned"), and the EPIC of
the returned round's reward. One line of progress per finished run goes to stderr. wall_s is
this invocation's; with --out, runs (and rounds) finished by an earlier invocation are read
back (rounds_read_back), and phases_sum_s is the compute of all their rounds.
`--set FIELD=VALUE` changes single Recipe / Budget fields (e.g. the round methods
grad_penalty, reward_average) for every run of the invocation.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import time
import typing
from pathlib import Path
from typing import Any

from irl_trainer.algorithm.config import BUDGETS, RECIPES, IRLConfig, fields_by_name
from epuck_sim.tasks import get_task, task_names
from irl_trainer.algorithm.rounds import run_irl
from _results import REPO, BenchRun  # bench/_results.py: command, commit, dates, load

#: name -> (task, mode, expert bags relative to the repository): every registered task in its
#: paper mode on its shipped demonstrations (searching under the name searching_paper), and the
#: hard searching calibration
SETTINGS: dict[str, tuple[str, str, str]] = {
    **{("searching_paper" if t == "searching" else t): (t, get_task(t).default_mode, f"recordings/demos/{t}_expert")
       for t in task_names()},
    "searching_hard": ("searching", "segmented", "recordings/demos/searching_hard_expert"),
}
GOOD, FLOOR = 0.9, 0.8          # the targets: >= 0.9 of the expert; never below 0.8 after


def parse_set(text: str) -> tuple[str, Any]:
    """'field=value' of a scalar IRLConfig field, typed as the field."""
    key, sep, raw = text.partition("=")
    fields = fields_by_name(IRLConfig)
    if not sep or key not in fields:
        raise argparse.ArgumentTypeError(f"--set {text!r}: expected FIELD=VALUE with FIELD an "
                                         f"IRLConfig field")
    hint = typing.get_type_hints(IRLConfig)[key]
    if hint is bool:
        return key, raw.lower() in ("1", "true", "yes", "on")
    if hint in (int, float, str):
        return key, hint(raw)
    raise argparse.ArgumentTypeError(f"--set {key}: only scalar fields (use swarm-irl for mappings)")


def turned(ratios: list[float | None]) -> bool:
    """A round after a round >= GOOD fell below FLOOR (the issue's 'rounds that turn')."""
    seen_good = False
    for r in ratios:
        if r is None:
            continue
        if seen_good and r < FLOOR:
            return True
        seen_good = seen_good or r >= GOOD
    return False


def round_row(rec: dict[str, Any]) -> dict[str, Any]:
    metric = rec["task_metric"]
    ppo = rec.get("ppo_reward_recovery") or {}
    training = rec.get("reward_training") or {}
    return {"round": rec["round"], "score": rec["policy_scores"][metric],
            "ratio": rec["task_metric_ratio"], "true_return_ratio": rec["true_return_ratio"],
            "epic": rec["reward_recovery"]["epic"], "pearson": rec["reward_recovery"]["pearson"],
            "ppo_form_epic": ppo.get("epic"),
            "discriminator_accuracy": rec["discriminator_accuracy"],
            "warm_start_from": rec.get("warm_start_from"),
            "next_reward_training": {k: training.get(k) for k in
                                     ("holdout_accuracy", "r1_penalty")
                                     if k in training}}


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The targets over the finished runs (an interrupted run counts in the per-round lists)."""
    done = [r for r in runs if r["status"] == "finished"]
    returned = [r["returned"]["ratio"] for r in done]
    return {"seeds": [r["seed"] for r in runs], "finished_seeds": [r["seed"] for r in done],
            "returned_ratio": returned,
            "returned_ratio_mean": sum(returned) / len(returned) if returned else None,
            "returned_ratio_min": min(returned) if returned else None,
            "runs_returned_ge_0.9": sum(x >= GOOD for x in returned),
            "best_round_ratio": [max((x["ratio"] for x in r["rounds"]), default=None) for r in runs],
            "runs_turned": sum(r["turned"] for r in runs),
            "returned_epic": [r["returned"]["epic"] for r in done],
            "returned_ppo_form_epic": [r["returned"]["ppo_form_epic"] for r in done],
            "per_round_ratio": [[x["ratio"] for x in r["rounds"]] for r in runs],
            "per_round_epic": [[x["epic"] for x in r["rounds"]] for r in runs],
            "per_round_ppo_form_epic": [[x["ppo_form_epic"] for x in r["rounds"]] for r in runs]}


def _finished_rounds(out: Path) -> int:
    """Rounds an earlier invocation finished in out (read back, not rerun; 0 if none)."""
    try:
        return len(json.loads((out / "metrics.json").read_text()).get("rounds") or [])
    except (OSError, ValueError):
        return 0


def _interrupt(signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _interrupted_state(out: Path) -> dict[str, Any]:
    """metrics.json of an interrupted run, or (stopped before the loop wrote it) an empty one."""
    try:
        return json.loads((out / "metrics.json").read_text())
    except (OSError, ValueError):
        return {"status": "interrupted before round 0", "rounds": [], "timing_s": {},
                "expert": {"scores": {}}, "arena": {"learner": {}}}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--budget", choices=tuple(BUDGETS), default="quick")
    p.add_argument("--recipe", choices=tuple(RECIPES), default="default")
    p.add_argument("--settings", nargs="+", choices=tuple(SETTINGS), default=list(SETTINGS))
    p.add_argument("--mode", choices=("segmented", "continuous"), default=None,
                   help="feature mode for every setting (default: the setting's)")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--set", dest="sets", action="append", type=parse_set, default=[],
                   metavar="FIELD=VALUE", help="an IRLConfig field for every run (repeatable)")
    p.add_argument("--label", default="", help="names this variant in the results file")
    p.add_argument("--out", type=Path, default=None, help=(
        "keep the runs here (default: temp); a rerun with the same --out continues each run "
        "after its last finished round (the loop's resume), a finished run is read back"))
    p.add_argument("--fresh", action="store_true", help="start every run again (--out kept aside)")
    p.add_argument("--read-finished", action="store_true", help=(
        "a finished run in --out is read from its metrics.json as it is, without the loop's "
        "resume check (e.g. one made before a since-removed option; its config is reported)"))
    args = p.parse_args()
    signal.signal(signal.SIGTERM, _interrupt)     # at any moment, also between runs
    bench = BenchRun("irl_table" + (f"_{args.label}" if args.label else ""))
    overrides = dict(args.sets)
    report: dict[str, Any] = {"benchmark": "bench_irl_table", "budget": args.budget,
                              "recipe": args.recipe, "overrides": overrides, "label": args.label,
                              "targets": {"returned_ratio_ge": GOOD, "no_round_after_good_below": FLOOR},
                              "settings": {}}
    interrupted = False
    with tempfile.TemporaryDirectory() as tmpdir:
        root = args.out or Path(tmpdir)
        for name in args.settings:
            task, mode, bags = SETTINGS[name]
            mode = args.mode or mode
            runs = []
            for seed in args.seeds:
                cfg = IRLConfig.make(budget=args.budget, recipe=args.recipe, task=task, mode=mode,
                                     **{**overrides, "seed": seed})
                out = root / f"{name}_{mode}_s{seed}"
                before = _finished_rounds(out)
                t0, load0 = time.perf_counter(), os.getloadavg()[0]
                try:
                    old = _interrupted_state(out) if args.read_finished else {}
                    if old.get("status") == "finished":
                        result = old
                        print(f"[bench_irl_table] {out}: read back as it is (config "
                              f"{json.dumps(old['config']['recipe'])})", file=sys.stderr)
                    else:
                        result = run_irl(cfg, [REPO / bags], out, progress=False, fresh=args.fresh)
                except KeyboardInterrupt:       # Ctrl-C / SIGTERM: keep the rounds finished so far
                    result = _interrupted_state(out)
                    interrupted = True
                wall = time.perf_counter() - t0
                rows = [round_row(rec) for rec in result["rounds"]]
                sel = (result.get("round_selection") or {}).get("selected")
                run = {"seed": seed, "mode": mode, "status": result["status"], "rounds": rows,
                       "returned_round": sel, "returned": rows[sel] if sel is not None else None,
                       "turned": turned([x["ratio"] for x in rows]),
                       "expert": result["expert"]["scores"].get(get_task(task).metric),
                       "light_preset": result["arena"]["learner"].get("light_preset"),
                       "wall_s": round(wall, 1), "phases_s": result["timing_s"],
                       "rounds_read_back": 0 if args.fresh else before,
                       "phases_sum_s": round(sum(result["timing_s"].values()), 1),
                       "load_avg_1m": [round(load0, 2), round(os.getloadavg()[0], 2)],
                       "config": result.get("config")}
                runs.append(run)
                print(f"[bench_irl_table] {name} {mode} seed {seed}: ratios "
                      f"{[round(x['ratio'], 3) for x in rows]} returned pi_{sel} "
                      f"epic {[round(x['epic'], 3) for x in rows]} ppo-form "
                      f"{[None if x['ppo_form_epic'] is None else round(x['ppo_form_epic'], 3) for x in rows]} "
                      f"{result['status']}, {wall:.0f} s, load {load0:.1f}->{os.getloadavg()[0]:.1f}",
                      file=sys.stderr, flush=True)
                if interrupted:
                    break
            report["settings"][f"{name}_{mode}"] = {"task": task, "mode": mode, "expert_bags": bags,
                                                    "runs": runs, "summary": summarise(runs)}
            if interrupted:
                report["interrupted"] = (f"stopped during {name} seed {seed} ({result['status']}); "
                                         "the settings and seeds after it were not run")
                break
    bench.finish(report)
    return 130 if interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
