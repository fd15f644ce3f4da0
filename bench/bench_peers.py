"""Benchmark: swarm-irl against imitation's GAIL and AIRL on the same demonstrations and budget.

Runs in the peers environment (imitation, Stable-Baselines3):

    bash bench/peers/setup_peers_env.sh
    bench/peers/.venv/bin/python bench/bench_peers.py --tasks navigation        # quick budget
    bench/peers/.venv/bin/python bench/bench_peers.py --tasks navigation --rounds 1 \\
        --robot-steps-per-round 3200 --eval-episodes 1                        # smoke

Per task, on recordings/demos/<task>_expert: swarm-irl (its own CLI, `swarm-irl train`, run
by the product's .venv), AIRL and GAIL (bench/peers: state-only reward nets, SB3 PPO on a
VecEnv where every robot is one env) with the same PPO robot-step budget (rounds x
robot-steps-per-round of the named budget) and arena count. Every returned policy is
evaluated on the same seeded layouts with the project's evaluation, every learned reward is
scored by the project's EPIC on one common coverage set (bench/peers/scoring.py). Wall time
is each contender's training: swarm-irl's whole command (its rounds' own evaluations and
metrics included), the peers' imitation `train` call; CPU time (user + system, of the
swarm-irl process and of this process during the peers' training) is reported beside it,
since wall time on a shared machine measures the neighbours too. One contender runs at a
time.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
# imitation's trainer draws a tqdm bar per run with no switch; in a log (not a terminal) its
# carriage-return updates make one line of thousands of characters. tqdm reads TQDM_* when
# it is imported, so this must come before the peers' imports.
if not sys.stderr.isatty():
    os.environ.setdefault("TQDM_DISABLE", "1")

try:
    from peers.adversarial import AdversarialSettings, PPOSettings, sb3_act, train_adversarial
    from peers.demos import load_peer_demos
    from peers import scoring
except ImportError as exc:                        # not the peers environment
    sys.exit(f"bench_peers.py needs the peers environment ({exc}); build it with "
             f"`bash bench/peers/setup_peers_env.sh` and run `bench/peers/.venv/bin/python "
             f"bench/bench_peers.py`")

from _results import BenchRun  # noqa: E402  (bench/_results.py)
from epuck_sim.tasks import get_task, task_names

CONTENDERS = ("swarm-irl", "airl", "gail")


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def product_env() -> dict[str, str]:
    """The environment for the product's own venv (the peers venv taken off PATH)."""
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONHOME")}
    venv_bin = str(REPO / ".venv" / "bin")
    env["PATH"] = os.pathsep.join([venv_bin] + [p for p in env.get("PATH", "").split(os.pathsep)
                                                if "bench/peers/.venv" not in p])
    env.setdefault("MPLBACKEND", "Agg")
    return env


def run_swarm_irl(args: argparse.Namespace, task: str, demos: Path, out: Path) -> dict:
    """`swarm-irl train` with the budget's settings; its metrics.json and wall time."""
    exe = args.swarm_irl
    cmd = [str(exe), "train", "--task", task, "--mode", get_task(task).default_mode, "--expert", str(demos),
           "--budget", args.budget, "--seed", str(args.seed), "--out", str(out), "--quiet"]
    if args.rounds is not None:
        cmd += ["--rounds", str(args.rounds)]
    if args.robot_steps_per_round is not None:
        cmd += ["--robot-steps-per-round", str(args.robot_steps_per_round)]
    if args.eval_episodes is not None:
        cmd += ["--eval-episodes", str(args.eval_episodes), "--collect-episodes", str(args.eval_episodes)]
    log(f"[peers] swarm-irl {task}: {' '.join(cmd)}")
    t0, c0 = time.perf_counter(), _children_cpu()
    proc = subprocess.run(cmd, cwd=REPO, env=product_env(), capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if proc.returncode != 0:
        raise RuntimeError(f"swarm-irl train failed (exit {proc.returncode}): {proc.stderr[-3000:]}")
    metrics = json.loads((out / "metrics.json").read_text())
    log(f"[peers] swarm-irl {task}: done in {wall:.1f} s, returned round {metrics['final']['round']}")
    return {"metrics": metrics, "run_dir": out, "wall_s": wall, "cpu_s": cpu, "command": cmd}


def _children_cpu() -> float:
    """User + system CPU seconds of finished child processes (robust to a loaded machine)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def budget(args: argparse.Namespace) -> tuple[int, int, int]:
    """(rounds, robot-steps per round, arenas) of the named budget with the overrides."""
    from irl_trainer.algorithm.config import BUDGETS
    b = BUDGETS[args.budget]
    rounds = args.rounds if args.rounds is not None else b.rounds
    per_round = args.robot_steps_per_round if args.robot_steps_per_round is not None else b.robot_steps_per_round
    return rounds, per_round, b.ppo_arenas


def bench_task(args: argparse.Namespace, task: str, tmp: Path) -> dict:
    from irl_trainer.algorithm import run_paths
    from irl_trainer.reward_net import load_reward_net
    from policy_node.actor import load_actor
    from policy_node.irl_features import apply_mode

    demos_dir = args.demos / f"{task}_expert"
    demos = load_peer_demos([demos_dir], task)
    sim_cfg = demos.arena.sim_config()
    rounds, per_round, arenas = budget(args)
    total = rounds * per_round
    score_s = scoring.ScoreSettings(eval_episodes=args.eval_episodes or scoring.ScoreSettings.eval_episodes,
                                    seed=args.seed)
    log(f"[peers] {task}: {len(demos.trajectories)} expert robot-episodes, {demos.transitions} "
        f"transitions ({demos.held_actions} held-over commands); budget {rounds} x {per_round} = "
        f"{total} PPO robot-steps, {arenas} arenas x {sim_cfg.num_robots} robots")
    contenders: dict[str, dict] = {}
    acts: dict[str, object] = {}
    rewards: dict[str, object] = {}

    if "swarm-irl" in args.contenders:
        got = run_swarm_irl(args, task, demos_dir, tmp / f"swarm_irl_{task}")
        final = got["metrics"]["final"]
        actor = load_actor(run_paths.resolve(final["policy_path"], got["run_dir"], got["metrics"]))
        net, _meta = load_reward_net(run_paths.resolve(final["reward_path"], got["run_dir"], got["metrics"]))
        mode = get_task(task).default_mode
        acts["swarm-irl"] = lambda o, a=actor: a.act(o, deterministic=True)
        rewards["swarm-irl"] = lambda f, n=net, m=mode: n.reward(apply_mode(f, m))
        contenders["swarm-irl"] = {
            "wall_s": round(got["wall_s"], 1), "cpu_s": round(got["cpu_s"], 1),
            "robot_steps": total, "mode": mode,
            "returned_round": final["round"],
            "own_metrics": {k: final[k] for k in ("task_metric_ratio", "epic", "pearson", "policy", "expert")},
            "timing_s": got["metrics"].get("timing_s"), "command": " ".join(got["command"][1:])}

    for algo in ("airl", "gail"):
        if algo not in args.contenders:
            continue
        s = AdversarialSettings(algo=algo, total_robot_steps=total, num_arenas=arenas, seed=args.seed,
                                ppo=PPOSettings(n_epochs=args.ppo_epochs))
        log(f"[peers] {algo} {task}: training for {total} robot-steps")
        res = train_adversarial(demos, sim_cfg, s, log=log, report_every=args.report_every)
        acts[algo] = sb3_act(res.model)
        rewards[algo] = res.learned_reward()
        contenders[algo] = {"wall_s": round(res.train_wall_s, 1), "cpu_s": round(res.train_cpu_s, 1),
                            "robot_steps": res.robot_steps,
                            "rounds": res.rounds, "settings": s.to_dict(), "progress": res.progress}
        log(f"[peers] {algo} {task}: done in {res.train_wall_s:.1f} s")

    log(f"[peers] {task}: evaluating {len(acts)} policies on {score_s.eval_episodes} episodes, "
        f"seed {score_s.eval_seed}")
    rows = {}
    for name, act in acts.items():
        scores, rows[name] = scoring.evaluate(task, act, sim_cfg, score_s)
        contenders[name]["scores"] = scores
        contenders[name]["task_ratio"] = scoring.ratio(task, scores, demos.expert.scores)
    coverage = scoring.common_coverage(demos.expert.continuous, scoring.random_rows(task, sim_cfg, score_s),
                                       rows, score_s)
    for name, fn in rewards.items():
        contenders[name]["reward_recovery"] = scoring.recovery(task, fn, coverage, sim_cfg.goal_radius, score_s)
        c = contenders[name]
        log(f"[peers] {task} {name}: ratio {c['task_ratio']}, EPIC {c['reward_recovery']['epic']:.3f}, "
            f"wall {c['wall_s']} s, CPU {c['cpu_s']} s")
    return {"mode": get_task(task).default_mode, "expert_scores": demos.expert.scores, "task_metric": scoring.task_metric(task),
            "demos": {"bags": str(demos_dir), "robot_episodes": len(demos.trajectories),
                      "transitions": demos.transitions, "held_actions": demos.held_actions},
            "budget": {"name": args.budget, "rounds": rounds, "robot_steps_per_round": per_round,
                       "total_robot_steps": total, "arenas": arenas},
            "scoring": score_s.__dict__, "contenders": contenders, "targets": targets(contenders)}


def targets(c: dict) -> dict:
    """swarm-irl >= every peer on task ratio and EPIC (lower is better), in <= 1/5 of their wall."""
    if "swarm-irl" not in c:
        return {}
    me = c["swarm-irl"]
    out = {}
    for peer in (p for p in ("airl", "gail") if p in c):
        other = c[peer]
        out[peer] = {
            "ratio_at_least": (me["task_ratio"] or 0.0) >= (other["task_ratio"] or 0.0),
            "epic_at_most": me["reward_recovery"]["epic"] <= other["reward_recovery"]["epic"],
            "wall_fraction": round(me["wall_s"] / other["wall_s"], 3),
            "wall_at_most_one_fifth": me["wall_s"] <= other["wall_s"] / 5.0,
            "cpu_fraction": round(me["cpu_s"] / other["cpu_s"], 3),
            "cpu_at_most_one_fifth": me["cpu_s"] <= other["cpu_s"] / 5.0}
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tasks", nargs="+", choices=task_names(), default=["navigation"])
    p.add_argument("--contenders", nargs="+", choices=CONTENDERS, default=list(CONTENDERS))
    p.add_argument("--budget", choices=("quick", "paper"), default="quick")
    p.add_argument("--rounds", type=int, default=None)
    p.add_argument("--robot-steps-per-round", type=int, default=None)
    p.add_argument("--eval-episodes", type=int, default=None,
                   help="evaluation episodes of every contender (default 8; also swarm-irl's "
                        "per-round evaluation and collection when given)")
    p.add_argument("--ppo-epochs", type=int, default=20, help="K of the peers' PPO (quick budget: 20)")
    p.add_argument("--report-every", type=int, default=10, help="peer rounds between progress lines")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--demos", type=Path, default=REPO / "recordings" / "demos")
    p.add_argument("--swarm-irl", type=Path, default=REPO / ".venv" / "bin" / "swarm-irl",
                   help="the product's swarm-irl executable")
    args = p.parse_args()
    if "swarm-irl" in args.contenders and not args.swarm_irl.exists():
        sys.exit(f"{args.swarm_irl} not found: build the product environment (bash scripts/setup_env.sh)")
    run = BenchRun("peers")
    report: dict = {"tasks": {}}
    with tempfile.TemporaryDirectory(prefix="bench_peers_") as tmp:
        for task in args.tasks:
            report["tasks"][task] = bench_task(args, task, Path(tmp))
    from importlib import metadata
    report["versions"] = {k: metadata.version(k) for k in ("imitation", "stable-baselines3", "gymnasium", "torch", "numpy")}
    run.finish(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
