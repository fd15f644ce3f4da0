"""`swarm-irl`: offline deep IRL from demonstration bags, without a live ROS graph.

Subcommands:
  train      one IRL-RL run (task x mode) on expert bags -> rewards, policies, bags, metrics.json
  reproduce  the main job: both paper settings on the shipped expert bags + a summary table
  demos      write expert-like demonstration bags from a trained actor or the scripted controller
  transfer   retrain PPO on a finished run's learned reward in unseen settings, against
             true-reward PPO and behaviour cloning -> RUN_DIR/transfer.json
"""
from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Sequence

from epuck_sim.files import write_json
from epuck_sim.interrupts import Interrupted, StopSignals
from epuck_sim.output_paths import OutputPathError, check_output_dir
from epuck_sim.tasks import get_task, task_names

from .user_errors import REDELIVER_S, UsageError, user_errors
from policy_node.irl_features import MODES

log = logging.getLogger("swarm_irl")



def paper_tasks() -> tuple[str, ...]:
    """The registered tasks the paper has (those with paper figure numbers)."""
    return tuple(t for t in task_names() if get_task(t).paper_figures)


def paper_settings(tasks: Iterable[str] | None = None) -> tuple[tuple[str, str], ...]:
    """(task, its feature mode) of the given tasks (default: the paper's; Section 4: searching
    with segmented, navigation with continuous features)."""
    return tuple((t, get_task(t).default_mode) for t in (paper_tasks() if tasks is None else tasks))


def all_settings(tasks: Iterable[str] | None = None) -> tuple[tuple[str, str], ...]:
    """Every (task, mode) pair of the given tasks (default: the paper's)."""
    return tuple((t, m) for t in (paper_tasks() if tasks is None else tasks) for m in MODES)


DEFAULT_DEMOS = Path("recordings/demos")

def expert_dir(demos: Path, task: str) -> Path:
    """Where the shipped expert demonstrations of a task live."""
    return demos / f"{task}_expert"


def flag(name: str) -> str:
    """The one CLI spelling of an IRLConfig field: --field-name."""
    return "--" + name.replace("_", "-")


def _assignment_type(f: Any):
    """argparse type of a mapping option: KEY=VALUE -> (key, typed value)."""
    from .algorithm.config import parse_assignment

    def parse(text: str) -> tuple[str, Any]:
        try:
            return parse_assignment(f, text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def add_config_arguments(p: argparse.ArgumentParser, budget: str, with_setting: bool) -> None:
    """--budget, --recipe and one flag per IRLConfig field (generated from the dataclass:
    types, choices and help from its metadata). Unset flags keep the preset's value.
    with_setting: also --task and --mode (required)."""
    from .algorithm.config import BUDGETS, RECIPES, IRLConfig, choices_of, fields_by_name, help_text, \
        mapping_keys, option_fields, option_kind
    if with_setting:
        for name in ("task", "mode"):
            f = fields_by_name(IRLConfig)[name]
            p.add_argument(flag(name), dest=name, choices=choices_of(f), required=True,
                           help=f.metadata["help"])
    p.add_argument("--budget", choices=tuple(BUDGETS), default=budget,
                   help="named budget the flags below start from (default %(default)s)")
    p.add_argument("--recipe", choices=tuple(RECIPES), default="default",
                   help="named recipe: default (the measured deviations, docs/irl.md) or paper "
                        "(the paper's literal loop); the flags below override single fields")
    groups = {"budget": p.add_argument_group("budget (IRLConfig, [values in the named budgets])"),
              "recipe": p.add_argument_group("recipe (IRLConfig, [values in the named recipes])")}
    recipe_fields = set(fields_by_name(type(RECIPES["paper"])))
    for f in option_fields():
        g = groups["recipe" if f.name in recipe_fields else "budget"]
        text = help_text(f).replace("%", "%%")
        kind = option_kind(f)
        if kind == "bool":
            g.add_argument(flag(f.name), dest=f.name, action=argparse.BooleanOptionalAction,
                           default=None, help=text)
        elif kind == "choice":
            g.add_argument(flag(f.name), dest=f.name, choices=choices_of(f), default=None,
                           help=text)
        elif kind == "mapping":
            g.add_argument(flag(f.name), dest=f.name, action="append", type=_assignment_type(f),
                           metavar="KEY=VALUE", default=None,
                           help=f"{text}; repeatable; keys: {', '.join(mapping_keys(f))}")
        else:
            g.add_argument(flag(f.name), dest=f.name, type={"int": int, "float": float}[kind],
                           default=None, help=text)


def config_from_args(args: argparse.Namespace, task: str | None = None,
                     mode: str | None = None) -> Any:
    """The IRLConfig of parsed flags: the named budget and recipe, then each flag given."""
    import re
    from .algorithm.config import IRLConfig
    try:
        return IRLConfig.make(budget=args.budget, recipe=args.recipe, task=task or args.task,
                              mode=mode or args.mode, **given_options(args))
    except ValueError as exc:
        named = re.match(r"IRLConfig\.(\w+)", str(exc))       # the message names the field
        raise UsageError(f"{flag(named.group(1))}: {exc}" if named else str(exc)) from None


def given_options(args: argparse.Namespace) -> dict[str, Any]:
    """The IRLConfig fields set by a flag (mapping flags as dicts), for the config and the log."""
    from .algorithm.config import option_fields
    out: dict[str, Any] = {}
    for f in option_fields():
        value = getattr(args, f.name, None)
        if value is not None:
            out[f.name] = dict(value) if isinstance(value, list) else value
    return out


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of swarm-irl."""
    parser = argparse.ArgumentParser(prog="swarm-irl", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="one IRL-RL run on expert bags")
    t.add_argument("--expert", type=Path, nargs="+", required=True,
                   help="rosbag2 directories (or folders of them) with expert demonstrations")
    t.add_argument("--out", type=Path, required=True, help="output directory")
    from .data.loader import INVALID_MODES
    t.add_argument("--invalid", choices=INVALID_MODES, default="refuse",
                   help="a value in an expert bag that breaks the topic contract (a raw light "
                        "count outside [0, 4095], a pose outside the arena, a stamp going back "
                        "within a run): refuse the bag naming it, or drop the steps it touches "
                        "(counted in metrics.json and logged); default %(default)s")
    add_config_arguments(t, budget="paper", with_setting=True)
    _add_run_args(t)

    r = sub.add_parser("reproduce", help="the paper's settings on the shipped expert bags")
    r.add_argument("--tasks", nargs="+", choices=task_names(), default=None,
                   help="tasks to run, each in its default feature mode (default: the paper's, "
                        f"{' and '.join(paper_tasks())}; e.g. --tasks foraging)")
    r.add_argument("--all-modes", action="store_true",
                   help="every feature mode of each task instead of its default one")
    r.add_argument("--demos", type=Path, default=DEFAULT_DEMOS,
                   help="folder holding <task>_expert bag directories (default %(default)s)")
    r.add_argument("--out", type=Path, default=Path("results/irl"), help="default %(default)s")
    r.add_argument("--no-report", action="store_true",
                   help="skip the figure report (report/report.md and report.html under --out)")
    r.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="settings run at the same time, each in its own process (default: one "
                        "per usable core, at most one per setting; 1: one after the other, with "
                        "progress bars). The same seeds give the same figures either way")
    add_config_arguments(r, budget="quick", with_setting=False)
    _add_run_args(r)

    d = sub.add_parser("demos", help="record demonstration bags from an actor or the scripted expert")
    d.add_argument("--task", choices=task_names(), required=True)
    d.add_argument("--actor", type=Path, default=None,
                   help="actor.safetensors of a trained expert (default: the scripted controller)")
    d.add_argument("--episodes", type=int, default=4, help="arena-episodes (default %(default)s)")
    d.add_argument("--seed", type=int, default=12345)
    d.add_argument("--out", type=Path, required=True, help="bag directory to create")
    _add_transfer_parser(sub)
    return parser


def _add_transfer_parser(sub: Any) -> None:
    """swarm-irl transfer RUN_DIR (irl_trainer.algorithm.transfer)."""
    from .algorithm.transfer import SETTINGS, TARGET_RATIO
    x = sub.add_parser("transfer", help="the learned reward of a finished run, retrained on in "
                                        "unseen settings, against true-reward PPO and BC")
    x.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                   help="a finished `swarm-irl train` output directory (metrics.json); "
                        "transfer.json and transfer/ are written into it")
    x.add_argument("--settings", nargs="+", default=None, metavar="NAME",
                   help="settings to run (default: every unseen one of the run's task); known: "
                        + ", ".join(f"{n} ({s.what})" for n, s in SETTINGS.items()))
    x.add_argument("--robot-steps", type=int, default=None,
                   help="PPO budget per policy in robot-steps (default: the run's per round)")
    x.add_argument("--ppo-epochs", type=int, default=None, help="PPO epochs K (default: the run's)")
    x.add_argument("--seeds", type=int, nargs="+", default=[0],
                   help="PPO seeds, one policy per seed and reward (default %(default)s)")
    x.add_argument("--eval-episodes", type=int, default=None,
                   help="deterministic evaluation episodes per policy and setting (default: the run's)")
    x.add_argument("--eval-seed", type=int, default=12345,
                   help="seed of the evaluation layouts (default %(default)s)")
    x.add_argument("--bc-epochs", type=int, default=None,
                   help="behaviour-cloning epochs (default: BCConfig's)")
    x.add_argument("--quiet", action="store_true", help="no PPO progress bars")
    x.epilog = f"target: learned-reward PPO >= {TARGET_RATIO} x true-reward PPO in every setting"


def _add_run_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("run")
    g.add_argument("--no-bags", action="store_true",
                   help="keep learner states in memory instead of writing/reading bags")
    g.add_argument("--fresh", action="store_true",
                   help="start afresh in --out: an earlier run there is moved to "
                        "<out>/superseded_<n>/ (default: rerunning the same command continues "
                        "after its last finished round)")
    g.add_argument("--quiet", action="store_true", help="no progress bars")


def cmd_train(args: argparse.Namespace) -> int:
    """swarm-irl train."""
    from .algorithm.rounds import run_irl
    cfg = config_from_args(args)
    check_out_dir(args.out)
    log.info("IRL %s/%s: budget %s, recipe %s", cfg.task, cfg.mode, args.budget, cfg.recipe_name())
    result = run_irl(cfg, args.expert, args.out, progress=not args.quiet, write_bags=not args.no_bags,
                     fresh=args.fresh, invalid=args.invalid)
    print(json.dumps(result["final"], indent=2))
    print(f"metrics: {args.out / 'metrics.json'}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    """swarm-irl reproduce: run each setting, write <out>/<task>_<mode>/ and summary.json."""
    from .settings_pool import RunFailed, RunJob, run_jobs, usable_cpus
    settings = all_settings(args.tasks) if args.all_modes else paper_settings(args.tasks)
    missing = [expert_dir(args.demos, t) for t in sorted({t for t, _ in settings})
               if not expert_dir(args.demos, t).exists()]
    if missing:
        raise UsageError("shipped expert bags missing: " + ", ".join(str(p) for p in missing)
                         + " (record them with the live graph, or `swarm-irl demos --task <task> "
                           "--actor recordings/experts/<task>/actor.safetensors --out <path>`)")
    configs = [config_from_args(args, task, mode) for task, mode in settings]   # all checked first
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    workers = min(len(configs), args.jobs or usable_cpus())
    check_out_dir(args.out)
    jobs = [RunJob(cfg, (expert_dir(args.demos, cfg.task),), args.out / f"{cfg.task}_{cfg.mode}",
                   write_bags=not args.no_bags, fresh=args.fresh) for cfg in configs]
    for job in jobs:
        log.info("IRL %s/%s: budget %s, recipe %s", job.cfg.task, job.cfg.mode, args.budget,
                 job.cfg.recipe_name())
    if workers > 1:
        log.info("running %d settings, %d at a time in their own processes (--jobs 1: one "
                 "after the other)", len(jobs), workers)
    walls: dict[str, float] = {}
    t_start = time.perf_counter()
    try:
        results = run_jobs(jobs, workers, progress=not args.quiet,
                           on_done=lambda job, _m, wall: walls.__setitem__(job.name, wall))
    except RunFailed as exc:
        print(f"swarm-irl: error: {exc}", file=sys.stderr)
        return exc.exit_code
    rows = [{"task": job.cfg.task, "mode": job.cfg.mode, "wall_s": round(walls[job.name], 1),
             **_paths_from(args.out, job.out_dir, {"metrics": "metrics.json", **result["final"]})}
            for job, result in zip(jobs, results)]
    summary = {"budget": args.budget, "recipe": args.recipe, "options": given_options(args),
               "settings": rows, "jobs": workers, "wall_s": round(time.perf_counter() - t_start, 1)}
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "summary.json", summary)
    print(summary_table(rows))
    print(f"summary: {args.out / 'summary.json'}")
    if not args.no_report:
        from .report import build_report
        log.info("building the report from the runs' bags and metrics")
        print(f"report: {build_report(args.out, args.out / 'report')}")
    return 0


def _paths_from(root: Path, run_dir: Path, final: dict[str, Any]) -> dict[str, Any]:
    """A run's final entry for summary.json: its paths (metrics.json's are relative to the run
    directory) relative to the summary's folder, so a copied reproduce output stays whole."""
    from .algorithm import run_paths
    return {k: run_paths.store(run_paths.in_run(run_dir, v), root)
            if k in ("metrics",) + run_paths.SUMMARY_FILES and isinstance(v, str) else v
            for k, v in final.items()}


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
    from .irl.rollouts import collect_episodes
    check_out_dir(args.out, create=False)
    cfg = SimConfig(task=args.task)
    if args.actor is not None:
        actor = adapters.load_actor_policy(args.actor)
        act = lambda o: actor.act(o, deterministic=True)
    else:
        act = cfg.task_spec.scripted_controller(cfg.goal_radius, seed=args.seed)
    world = adapters.make_world(cfg, args.episodes, args.seed)
    _, episodes = collect_episodes(world, act, seed=args.seed)
    path = adapters.write_states_bag(args.out, args.task, episodes, cfg, seed=args.seed)
    print(f"wrote {path} ({args.episodes} episodes, "
          f"{'actor ' + str(args.actor) if args.actor else 'scripted controller'})")
    return 0


def cmd_transfer(args: argparse.Namespace) -> int:
    """swarm-irl transfer: write RUN_DIR/transfer.json and print its table."""
    from .algorithm.transfer import TRANSFER_FILE, TransferConfig, format_table, read_run, \
        resolve_settings, run_transfer
    try:
        tcfg = TransferConfig(settings=tuple(args.settings) if args.settings else None,
                              robot_steps=args.robot_steps, ppo_epochs=args.ppo_epochs,
                              seeds=tuple(args.seeds), eval_episodes=args.eval_episodes,
                              eval_seed=args.eval_seed, bc_epochs=args.bc_epochs)
        resolve_settings(read_run(args.run_dir).task, tcfg.settings)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    data = run_transfer(args.run_dir, tcfg, log=logging.getLogger("swarm_irl.transfer").info,
                        progress=not args.quiet)
    print(format_table(data))
    print(f"transfer: {args.run_dir / TRANSFER_FILE}")
    return 0


def check_out_dir(out: Path, create: bool = True) -> None:
    """--out must be a directory or creatable as one; checked (and created) before any work.
    create=False (a bag directory the writer makes): only its parents are checked."""
    try:
        check_output_dir(out, "--out", create=create)
    except OutputPathError as exc:
        raise UsageError(str(exc)) from None



def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the swarm-irl console script: exit 0 done, 2 bad input (one line
    `swarm-irl: error: ...`), 130 interrupted by Ctrl-C, 143 by SIGTERM (one line)."""
    with StopSignals(redeliver_s=REDELIVER_S) as interrupts:
        args = None
        try:
            args = build_parser().parse_args(argv)
            logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                                format="%(asctime)s %(name)s %(levelname)s: %(message)s")
            handlers = {"train": cmd_train, "reproduce": cmd_reproduce, "demos": cmd_demos,
                        "transfer": cmd_transfer}
            return handlers[args.command](args)
        except KeyboardInterrupt as exc:
            interrupts.caught()
            where = getattr(args, "out", None) if args is not None and args.command != "demos" else None
            by = f" by {exc.name}" if isinstance(exc, Interrupted) and exc.signum != signal.SIGINT else ""
            print(f"swarm-irl: interrupted{by}" + (f"; the finished rounds are in {where}" if where else ""),
                  file=sys.stderr)
            return exc.exit_code if isinstance(exc, Interrupted) else 130
        except user_errors() as exc:
            interrupts.caught()
            print(f"swarm-irl: error: {exc}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    raise SystemExit(main())
