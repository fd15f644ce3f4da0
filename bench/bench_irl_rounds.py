"""Benchmark: the discriminator methods of the rounds replayed on finished runs; writes JSON.

    python bench/bench_irl_rounds.py RUN_DIR [RUN_DIR ...] \\
        --variant r1=grad_penalty=1 --variant avg2=reward_average=2

No PPO: for each finished run (a `swarm-irl train` / bench_irl_table output with its bags),
the chain omega_1, omega_2, ... is trained again from the run's omega_0 on the same expert rows
and the same learner bags (the run's policies' collected states, label-0 sets and seeds), once
per variant, with the variant's Recipe fields (grad_penalty, reward_average; the accuracy cap
disc_max_accuracy was measured with it and removed, docs/irl.md).
Each round's reward, the one PPO would see, is scored like the run's own: R_omega's EPIC and
the PPO-form EPIC (box arenas) to the true reward, over a coverage mix of expert rows, the
round's collected states (the run scores its deterministic evaluation states instead, which
are not kept) and the random policy's. The baseline is replayed too (variant "run", the
run's own fields), so every variant is compared on the same coverage.

What it answers: does a method keep the learned reward the true one up to shaping (PPO-form
EPIC low) after a round whose learner matched the expert, where the run's own discriminator
turned (PPO-form EPIC near 1)? It does not say what PPO would make of it.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

from irl_trainer import loop as L
from irl_trainer.algorithm.collectors import evaluation_sim_config, learner_sim_config
from irl_trainer.algorithm import run_paths
from irl_trainer.algorithm.config import IRLConfig
from irl_trainer.algorithm.rounds import reward_seed
from irl_trainer.irl import adapters
from irl_trainer.irl.sequences import features
from irl_trainer.reward_net import (average_reward_nets, discriminator_accuracy, load_reward_net,
                                    torch_threads, train_reward_net)
from _results import REPO, BenchRun

import bench_irl_table as T


def parse_variant(text: str) -> tuple[str, dict[str, Any]]:
    """'label=field=value[,field=value]' -> (label, {field: typed value})."""
    label, sep, rest = text.partition("=")
    if not sep or not label:
        raise argparse.ArgumentTypeError(f"--variant {text!r}: expected LABEL=FIELD=VALUE[,...]")
    return label, dict(T.parse_set(part) for part in rest.split(",") if part)


def replay(run_dir: Path, changes: dict[str, Any], coverage: int) -> list[dict[str, Any]]:
    """Per round k: EPIC of the reward round k's PPO would see under cfg + changes."""
    m = json.loads((run_dir / "metrics.json").read_text())
    base = IRLConfig.from_dict(m["config"])
    cfg = dataclasses.replace(base, **changes, coverage_per_source=coverage)
    def file(stored: str) -> Path:
        return run_paths.resolve(stored, run_dir, m)
    bags = [file(b) for b in m["expert"]["bags"]]
    expert = L.load_expert(bags, cfg.task, cfg.mode,
                           trim=bool(cfg.trim_at_completion))
    sim_cfg = learner_sim_config(expert.arena, dict(m["arena"]["overrides"]))
    eval_cfg = evaluation_sim_config(sim_cfg, expert.arena.episode_steps)
    _, random_rows = L.random_policy_rows(cfg, eval_cfg)
    pr = L.PPOReward.of(cfg, sim_cfg)
    records = m["rounds"]
    net = load_reward_net(file(records[0]["reward"]))[0]          # omega_0 (round 0 averages nothing)
    omegas = [net]
    history, out = [], []
    for k, rec in enumerate(records):
        trajectories = [t for t in adapters.read_states_bags([file(rec["bag"])], cfg.task)
                        if t.complete and len(t.flags) > 1]
        rows = L.training_rows(trajectories, cfg.mode, cfg.trim_at_completion)
        collected = features(trajectories, "continuous")
        seen = average_reward_nets(omegas[-cfg.reward_average:]) if cfg.reward_average > 1 else omegas[-1]
        row = {"round": k, "run_ratio": rec["task_metric_ratio"],
               "epic": L.reward_recovery(cfg, seen, expert.continuous, collected, random_rows,
                                         eval_cfg.goal_radius)["epic"],
               "discriminator_accuracy": discriminator_accuracy(omegas[-1], expert.training, rows)}
        if pr.potential:
            row["ppo_form_epic"] = L.reward_recovery(cfg, seen, expert.continuous, collected,
                                                     random_rows, eval_cfg.goal_radius, pr)["epic"]
        history.append(rows)
        if k < cfg.rounds - 1:
            nxt = omegas[-1].copy()
            row["training"] = train_reward_net(nxt, expert.training, L.label0_rows(cfg, history, random_rows),
                                               cfg.reward_train, seed=reward_seed(cfg.seed, k),
                                               grad_penalty=cfg.grad_penalty)
            omegas.append(nxt)
            if not changes and "next_reward" in rec:   # the run's own fields: its omega_{k+1} again
                own = load_reward_net(file(rec["next_reward"]))[0].state_dict()
                row["replay_max_abs_diff_to_run"] = max(
                    float((v - own[n]).abs().max()) for n, v in nxt.state_dict().items())
        out.append(row)
    if len(omegas) > len(records):
        # an unfinished run: the discriminator its next round would have used, scored on the
        # last round's collected states (no policy of that round exists yet)
        seen = average_reward_nets(omegas[-cfg.reward_average:]) if cfg.reward_average > 1 else omegas[-1]
        row = {"round": len(records), "run_ratio": None,
               "epic": L.reward_recovery(cfg, seen, expert.continuous, collected, random_rows,
                                         eval_cfg.goal_radius)["epic"]}
        if pr.potential:
            row["ppo_form_epic"] = L.reward_recovery(cfg, seen, expert.continuous, collected,
                                                     random_rows, eval_cfg.goal_radius, pr)["epic"]
        out.append(row)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--variant", dest="variants", action="append", type=parse_variant, default=[],
                   metavar="LABEL=FIELD=VALUE[,...]")
    p.add_argument("--coverage-per-source", type=int, default=1000,
                   help="coverage rows per source (the runs use 3000; fewer keeps this cheap)")
    args = p.parse_args()
    bench = BenchRun("irl_rounds")
    variants = [("run", {})] + args.variants
    report: dict[str, Any] = {"benchmark": "bench_irl_rounds",
                              "variants": {k: v for k, v in variants},
                              "coverage_per_source": args.coverage_per_source, "runs": {}}
    with torch_threads(1):
        for run_dir in args.runs:
            per = {}
            for label, changes in variants:
                t0 = time.perf_counter()
                per[label] = replay(run_dir, changes, args.coverage_per_source)
                print(f"[bench_irl_rounds] {run_dir.name} {label}: ratios "
                      f"{[None if r['run_ratio'] is None else round(r['run_ratio'], 3) for r in per[label]]} epic "
                      f"{[round(r['epic'], 3) for r in per[label]]} ppo-form "
                      f"{[round(r.get('ppo_form_epic', float('nan')), 3) for r in per[label]]} "
                      f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
            report["runs"][str(run_dir)] = per
    bench.finish(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
