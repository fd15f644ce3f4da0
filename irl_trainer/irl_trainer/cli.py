"""`swarm-irl`: offline deep IRL from demonstration bags, without a live ROS graph.

Subcommands:
  train      one IRL-RL run (task x mode) on expert bags -> rewards, policies, bags, metrics.json
  reproduce  the main job: both paper settings on the shipped expert bags + a summary table
  demos      write expert-like demonstration bags from a trained actor or the scripted controller
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from policy_node.irl_features import MODES, TASKS

log = logging.getLogger("swarm_irl")

#: the paper's two settings (Section 4): searching with segmented, navigation with continuous features
PAPER_SETTINGS = (("searching", "segmented"), ("navigation", "continuous"))
ALL_SETTINGS = tuple((t, m) for t in TASKS for m in MODES)
DEFAULT_DEMOS = Path("recordings/demos")

#: budgets of `reproduce`: quick fits the whole job in a few minutes on 2 cores
PRESETS: dict[str, dict[str, Any]] = {
    "quick": {"rounds": 3, "robot_steps_per_round": 100_000, "ppo_epochs": 20,
              "ppo": {"lr_actor": 1e-3}, "collect_episodes": 4, "eval_episodes": 4},
    "paper": {"rounds": 3, "robot_steps_per_round": 250_000, "ppo_epochs": 80,
              "collect_episodes": 8, "eval_episodes": 8},
}


def expert_dir(demos: Path, task: str) -> Path:
    """Where the shipped expert demonstrations of a task live."""
    return demos / f"{task}_expert"


def _add_loop_args(p: argparse.ArgumentParser, defaults: dict[str, Any] | None = None) -> None:
    from .loop import IRLConfig
    base = IRLConfig()
    g = p.add_argument_group("IRL-RL loop (IRLConfig)")
    for name in ("rounds", "robot_steps_per_round", "ppo_epochs", "ppo_arenas", "collect_episodes",
                 "eval_episodes", "num_robots", "episode_steps", "seed"):
        default = (defaults or {}).get(name, getattr(base, name))
        g.add_argument("--" + name.replace("_", "-"), dest=name, type=int, default=None,
                       help=f"default {default}")
    g.add_argument("--reward-std", type=float, default=None,
                   help=f"std of the standardised learned reward PPO sees, default {base.reward_std}")
    g.add_argument("--learner-history", choices=("all", "last"), default=None,
                   help=f"default {base.learner_history}")
    g.add_argument("--warm-start", action="store_true",
                   help="start PPO of round k from pi_{k-1} (default: from the best earlier round "
                        "by state match if it beats a random policy, else fresh)")
    g.add_argument("--fresh-start", action="store_true",
                   help="a fresh policy every round (the paper)")
    g.add_argument("--omega0", choices=("random", "random_policy"), default=None,
                   help="omega_0: random weights (paper) or trained on expert vs uniform-random-"
                        "policy states")
    g.add_argument("--warm-start-best", action="store_true",
                   help="start PPO of round k from the best earlier round by state match, if that "
                        "round is more expert-like than a random policy (else fresh)")
    g.add_argument("--no-random-negatives", action="store_true",
                   help="train the reward against learner states only (no random-policy states)")
    g.add_argument("--no-trim", action="store_true",
                   help="train the reward on whole episodes (default: cut at task completion, "
                        "i.e. once all boxes are found; no-op without boxes)")
    g.add_argument("--no-absorb", action="store_true",
                   help="PPO keeps the learned reward after task completion (default: reward 0, "
                        "absorbing; no-op without boxes)")
    g.add_argument("--reward-form", choices=("auto", "logit", "log_d"), default=None,
                   help=f"what PPO's reward rescales: the logit R (paper), log D, or auto "
                        f"(log D iff absorbing); default {base.reward_form}")
    g.add_argument("--reward-baseline", choices=("auto", "none", "still", "potential"), default=None,
                   help=f"none (paper): PPO's reward is the learned reward; still: minus the "
                        f"learned reward of staying at the previous state; potential: the "
                        f"difference of a learned potential (staying at s) plus the learned "
                        f"value of the flag; auto: potential iff the arena has boxes; default "
                        f"{base.reward_baseline}")
    g.add_argument("--potential-weight", type=float, default=None,
                   help=f"weight of the shaping part of the potential baseline (0: learned flag "
                        f"value only); default {base.potential_weight}")
    g.add_argument("--select-round", choices=("last", "state_match"), default=None,
                   help=f"returned policy: the last round (paper) or the round whose states best "
                        f"match the expert's; default {base.select_round}")
    g.add_argument("--paper-literal", action="store_true",
                   help="the literal paper loop (IRLConfig.paper(): last-round history, no random "
                        "negatives, no trimming/absorbing, logit reward, last policy); other "
                        "flags still override")
    g.add_argument("--no-bags", action="store_true",
                   help="keep learner states in memory instead of writing/reading bags")
    g.add_argument("--quiet", action="store_true", help="no progress bars")


def _loop_overrides(args: argparse.Namespace) -> dict[str, Any]:
    out = {k: getattr(args, k) for k in ("rounds", "robot_steps_per_round", "ppo_epochs",
                                         "ppo_arenas", "collect_episodes", "eval_episodes",
                                         "num_robots", "episode_steps", "seed", "reward_std",
                                         "learner_history", "reward_form", "select_round",
                                         "reward_baseline", "potential_weight", "omega0")
           if getattr(args, k) is not None}
    if args.paper_literal:
        out = {"learner_history": "last", "random_negatives": False, "trim_at_completion": False,
               "omega0": "random", "warm_start": False,
               "absorb_at_completion": False, "reward_form": "logit", "select_round": "last",
               "reward_baseline": "none",
               **out}
    if args.no_trim:
        out["trim_at_completion"] = False
    if args.no_absorb:
        out["absorb_at_completion"] = False
    if args.warm_start:
        out["warm_start"] = True
    if getattr(args, "warm_start_best", False):
        out["warm_start"] = "best"
    if getattr(args, "fresh_start", False):
        out["warm_start"] = False
    if args.no_random_negatives:
        out["random_negatives"] = False
    return out


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of swarm-irl."""
    parser = argparse.ArgumentParser(prog="swarm-irl", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="one IRL-RL run on expert bags")
    t.add_argument("--task", choices=TASKS, required=True)
    t.add_argument("--mode", choices=MODES, required=True)
    t.add_argument("--expert", type=Path, nargs="+", required=True,
                   help="rosbag2 directories (or folders of them) with expert demonstrations")
    t.add_argument("--out", type=Path, required=True, help="output directory")
    t.add_argument("--preset", choices=sorted(PRESETS), default=None,
                   help="start from a reproduce budget (quick / paper); flags override it")
    _add_loop_args(t)

    r = sub.add_parser("reproduce", help="the paper's settings on the shipped expert bags")
    r.add_argument("--preset", choices=sorted(PRESETS), default="quick",
                   help="quick (default, a few minutes) or paper (250k robot-steps x 3 rounds)")
    r.add_argument("--all-modes", action="store_true",
                   help="all four task x mode combinations instead of the paper's two")
    r.add_argument("--demos", type=Path, default=DEFAULT_DEMOS,
                   help="folder holding <task>_expert bag directories (default %(default)s)")
    r.add_argument("--out", type=Path, default=Path("results/irl"), help="default %(default)s")
    r.add_argument("--no-report", action="store_true",
                   help="skip the figure report (report/report.md and report.html under --out)")
    _add_loop_args(r)

    d = sub.add_parser("demos", help="record demonstration bags from an actor or the scripted expert")
    d.add_argument("--task", choices=TASKS, required=True)
    d.add_argument("--actor", type=Path, default=None,
                   help="actor.safetensors of a trained expert (default: the scripted controller)")
    d.add_argument("--episodes", type=int, default=4, help="arena-episodes (default %(default)s)")
    d.add_argument("--seed", type=int, default=12345)
    d.add_argument("--out", type=Path, required=True, help="bag directory to create")
    return parser


def cmd_train(args: argparse.Namespace) -> int:
    """swarm-irl train."""
    from .loop import IRLConfig, run_irl
    base = PRESETS[args.preset] if args.preset else {}
    cfg = IRLConfig(task=args.task, mode=args.mode, **{**base, **_loop_overrides(args)})
    result = run_irl(cfg, args.expert, args.out, progress=not args.quiet, write_bags=not args.no_bags)
    print(json.dumps(result["final"], indent=2))
    print(f"metrics: {args.out / 'metrics.json'}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """swarm-irl reproduce: run each setting, write <out>/<task>_<mode>/ and summary.json."""
    from .loop import IRLConfig, run_irl
    settings = ALL_SETTINGS if args.all_modes else PAPER_SETTINGS
    missing = [expert_dir(args.demos, t) for t in sorted({t for t, _ in settings})
               if not expert_dir(args.demos, t).exists()]
    if missing:
        print("swarm-irl reproduce: shipped expert bags missing: "
              + ", ".join(str(p) for p in missing)
              + " (record them with the live graph, or `swarm-irl demos --task <task> --actor "
                "recordings/experts/<task>/actor.safetensors --out <path>`)", file=sys.stderr)
        return 2
    overrides = {**PRESETS[args.preset], **_loop_overrides(args)}
    rows, t_start = [], time.perf_counter()
    for task, mode in settings:
        cfg = IRLConfig(task=task, mode=mode, **overrides)
        out = args.out / f"{task}_{mode}"
        t0 = time.perf_counter()
        result = run_irl(cfg, [expert_dir(args.demos, task)], out, progress=not args.quiet,
                         write_bags=not args.no_bags)
        rows.append({"task": task, "mode": mode, "wall_s": round(time.perf_counter() - t0, 1),
                     "metrics": str(out / "metrics.json"), **result["final"]})
    summary = {"preset": args.preset, "overrides": overrides, "settings": rows,
               "wall_s": round(time.perf_counter() - t_start, 1)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(summary_table(rows))
    print(f"summary: {args.out / 'summary.json'}")
    if not args.no_report:
        from .report import build_report
        log.info("building the report from the runs' bags and metrics")
        print(f"report: {build_report(args.out, args.out / 'report')}")
    return 0


def summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """Plain-text table of the final round of each setting."""
    cols = ("task", "mode", "round", "task_metric", "expert", "policy", "omega0_policy",
            "task_metric_ratio", "true_return_ratio", "pearson", "spearman", "epic",
            "discriminator_accuracy", "wall_s")
    head = ("task", "mode", "round", "metric", "expert", "IRL", "pi_0", "ratio",
            "ret.ratio", "pearson", "spearman", "EPIC", "disc.acc", "wall s")

    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.3f}"
        return "-" if v is None else str(v)

    table = [head] + [tuple(fmt(r.get(c)) for c in cols) for r in rows]
    widths = [max(len(line[i]) for line in table) for i in range(len(head))]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(line, widths)) for line in table)


def cmd_demos(args: argparse.Namespace) -> int:
    """swarm-irl demos: simulate expert episodes and write them as a contract bag."""
    from epuck_sim.config import SimConfig
    from .irl import adapters
    from .irl.controllers import expert_controller
    from .irl.rollouts import collect_episodes
    cfg = SimConfig(task=args.task)
    if args.actor is not None:
        actor = adapters.load_actor_policy(args.actor)
        act = lambda o: actor.act(o, deterministic=True)
    else:
        act = expert_controller(args.task, cfg.goal_radius, seed=args.seed)
    world = adapters.make_world(cfg, args.episodes, args.seed)
    _, episodes = collect_episodes(world, act, seed=args.seed)
    path = adapters.write_states_bag(args.out, args.task, episodes, cfg, seed=args.seed)
    print(f"wrote {path} ({args.episodes} episodes, "
          f"{'actor ' + str(args.actor) if args.actor else 'scripted controller'})")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the swarm-irl console script."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    handlers = {"train": cmd_train, "reproduce": cmd_reproduce, "demos": cmd_demos}
    try:
        return handlers[args.command](args)
    except (FileNotFoundError, ValueError) as exc:
        print(f"swarm-irl {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
