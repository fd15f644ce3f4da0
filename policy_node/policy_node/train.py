"""PPO training of one shared actor on any env with the BatchedSwarmEnv API, and `swarm-train`.

`train(cfg, env)` only uses what `env.step` returns: the rewards it gives (hand-made or a
learned reward from a wrapper, never recomputed here), episode ends with
info["terminal_observation"] for bootstrapping, and info["episode_metrics"] for task metrics.
One batched actor+critic forward serves all M*N robots per step; every `robot_steps_per_update`
robot-transitions the K-epoch update runs. With out_dir it writes checkpoints (resumable after
SIGKILL), progress.csv, the final actor.safetensors, metadata.json and eval.json. A checkpoint
holds the learner and, for an env with snapshot()/restore() (`BatchedSwarmEnv(fresh_physics=True)`,
as swarm-train builds it), the environments too, so a resumed run ends with the actor of an
uninterrupted one, bit for bit (ppo/checkpoint.py says how).
"""
from __future__ import annotations

import argparse
import csv
import inspect
import json
import math
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import torch

from epuck_sim.interrupts import Interrupted, StopSignals
from epuck_sim.files import write_json
from epuck_sim.output_paths import check_output_dir
from epuck_sim.provenance import git_revision, package_versions
from epuck_sim.tasks import get_task, task_names

from .actor import ActorPolicy
from .ppo import checkpoint as ckpt
from .ppo.algorithm import (LOG_SQRT_2PI, Batch, RolloutBuffer, compute_gae, make_optimizer, policy_log_std,
                            ppo_update)
from .ppo.fast_mlp import NumpyMLP
from .ppo.config import PPOConfig, add_arguments, from_args
from .ppo.networks import Actor, Critic
from .ppo.perf import configure_torch

EvalFn = Callable[[ActorPolicy], dict]
# PPOConfig fields a resumed run may change: speed and bookkeeping, or a longer budget.
RESUMABLE_CHANGES = frozenset({"torch_threads", "parallel_update", "manual_backward", "checkpoint_every",
                               "eval_every", "eval_episodes",
                               "total_robot_steps"})
# ... of which these may change float rounding, so the resumed result may differ in the last bits
ROUNDING_CHANGES = frozenset({"torch_threads", "parallel_update", "manual_backward"})
CSV_FIELDS = ("update", "robot_steps", "wall_time_s", "robot_steps_per_s", "episodes", "mean_return",
              "metric_name", "metric", "action_std", "policy_loss", "value_loss", "explained_variance",
              "approx_kl", "clip_fraction", "entropy", "rollout_s", "inference_s", "update_s", "eval_metric")


@dataclass
class TrainResult:
    """What a training run produced."""

    policy: ActorPolicy
    robot_steps: int
    updates: int
    wall_time_s: float
    timings: dict[str, float]
    history: list[dict[str, Any]] = field(default_factory=list)
    last_eval: dict[str, Any] | None = None
    out_dir: Path | None = None
    actor_path: Path | None = None
    resumed_from_update: int | None = None


def headline_metric(metrics: dict[str, Any], task: str | None = None) -> tuple[str, float] | None:
    """The task metric shown in logs: the metric of `task` (default: the task the metrics name)."""
    task = task or metrics.get("task")
    key = get_task(task).metric if task in task_names() else None
    if key is None or metrics.get(key) is None:
        return None
    return key, float(metrics[key])


def _reset(env: Any, seed: int) -> np.ndarray:
    if "seed" in inspect.signature(env.reset).parameters:
        return np.asarray(env.reset(seed=seed), np.float32)
    return np.asarray(env.reset(), np.float32)


def _can_snapshot(env: Any) -> bool:
    """env's own class has snapshot() and restore() (a wrapper that only forwards them through
    __getattr__ would restore the inner env without its own state, so it does not count)."""
    return callable(getattr(type(env), "snapshot", None)) and callable(getattr(type(env), "restore", None))


def _restore_env(env: Any, record: dict[str, Any], tensors: dict[str, torch.Tensor], cfg: PPOConfig,
                 json_name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Put env where the checkpoint left it: (obs, running episode returns). Without a saved
    env state (older checkpoint, or an env that cannot snapshot) fresh episodes start instead,
    with a note: the result then differs from an uninterrupted run."""
    saved = ckpt.env_snapshot(record, tensors)
    update = int(record["update"])
    if saved is not None and _can_snapshot(env):
        try:
            obs = np.asarray(env.restore(saved.state, saved.actions), np.float32)
        except ValueError as exc:
            raise ckpt.ResumeError(f"{json_name}: its environment state does not fit this run ({exc}); rerun with "
                                   "the settings it was made with, or pass --no-resume / resume=False") from None
        if obs.shape[0] != saved.ep_return.shape[0]:
            raise ckpt.ResumeError(f"{json_name}: {saved.ep_return.shape[0]} saved episode returns for "
                                   f"{obs.shape[0]} robots")
        return obs, saved.ep_return
    why = ("the checkpoint holds no environment state" if saved is None
           else f"{type(env).__name__} has no snapshot()/restore()")
    print(f"[swarm-train] note: {why}; resumed episodes start afresh (seed derived from seed {cfg.seed} and "
          f"update {update}), so the result will differ from an uninterrupted run", file=sys.stderr)
    return _reset(env, _episode_seed(cfg.seed, update)), None


def _episode_seed(seed: int, update: int) -> int:
    return int(np.random.SeedSequence([seed, update]).generate_state(1)[0])


def _default_eval_fn(env: Any, cfg: PPOConfig) -> EvalFn | None:
    sim_cfg = getattr(env, "cfg", None)
    from epuck_sim.config import SimConfig
    if not isinstance(sim_cfg, SimConfig):
        return None
    from .evaluate import evaluate
    return lambda policy: evaluate(policy, sim_cfg, cfg.eval_episodes, seed=cfg.seed + 10_000)


class _Learner:
    """Actor, critic, optimizer and the sampler RNG of one run."""

    def __init__(self, cfg: PPOConfig, obs_dim: int) -> None:
        torch.manual_seed(cfg.seed)
        learned = cfg.noise == "learned"
        self.actor = Actor(obs_dim, cfg.hidden, learned_std=learned, log_std_init=math.log(cfg.action_std_init))
        self.critic = Critic(obs_dim, cfg.hidden)
        self.optimizer = make_optimizer(self.actor, self.critic, cfg)
        self.generator = torch.Generator().manual_seed(cfg.seed)

    def policy(self, cfg: PPOConfig, robot_steps: int, task: str) -> ActorPolicy:
        std = None if self.actor.log_std is not None else cfg.action_std(robot_steps)
        copy = Actor(self.actor.obs_dim, self.actor.hidden, learned_std=self.actor.log_std is not None)
        copy.load_state_dict(self.actor.state_dict())
        return ActorPolicy(copy, action_std=std, task=task)


def _rewrite_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def _read_csv(path: Path, max_update: int) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return [row for row in csv.DictReader(fh) if row.get("update", "").isdigit() and int(row["update"]) <= max_update]


def train(cfg: PPOConfig, env: Any, *, out_dir: str | Path | None = None, progress: bool = True,
          eval_fn: EvalFn | None = None, init_actor: ActorPolicy | None = None, resume: bool = True,
          task: str | None = None, extra_metadata: dict[str, Any] | None = None) -> TrainResult:
    """Train a shared actor with PPO on `env` (BatchedSwarmEnv API); see the module docstring.

    eval_fn(policy) -> metrics dict runs every cfg.eval_every updates and at the end (default:
    `evaluate` on env.cfg when env.cfg is a SimConfig). init_actor warm-starts the actor.
    With out_dir and resume=True an existing checkpoint there is continued.
    """
    configure_torch(cfg.torch_threads)
    if cfg.noise == "decay" and cfg.entropy_coef != PPOConfig.entropy_coef:
        print(f"[swarm-train] note: entropy_coef={cfg.entropy_coef} has no effect with noise='decay' "
              "(the std follows its schedule); it acts with --noise learned", file=sys.stderr)
    sim_cfg = getattr(env, "cfg", None)
    task = task or str(getattr(sim_cfg, "task", "") or "")
    eval_fn = eval_fn if eval_fn is not None else _default_eval_fn(env, cfg)
    out = Path(out_dir) if out_dir is not None else None
    ckpt_dir = out / "checkpoints" if out else None

    obs = _reset(env, cfg.seed)
    if obs.ndim != 2:
        raise ValueError(f"env.reset() must return (num_robots, obs_dim) observations, got shape {obs.shape}")
    num_robots, obs_dim = obs.shape
    steps_per_rollout = math.ceil(cfg.robot_steps_per_update / num_robots)
    robot_steps_per_rollout = steps_per_rollout * num_robots
    num_updates = math.ceil(cfg.total_robot_steps / robot_steps_per_rollout)

    learner = _Learner(cfg, obs_dim)
    actor, critic = learner.actor, learner.critic
    if init_actor is not None:
        if init_actor.obs_dim != obs_dim or (init_actor.actor.log_std is None) != (actor.log_std is None):
            raise ValueError(f"init_actor (obs_dim {init_actor.obs_dim}, noise {init_actor.noise}) does not fit "
                             f"this run (obs_dim {obs_dim}, noise {cfg.noise})")
        actor.load_state_dict(init_actor.actor.state_dict())

    start_update, robot_steps, history, resumed_from, saved_returns = 0, 0, [], None, None
    timings = {"rollout_s": 0.0, "inference_s": 0.0, "rollout_cpu_s": 0.0, "update_s": 0.0, "update_cpu_s": 0.0,
               "eval_s": 0.0, "checkpoint_s": 0.0}
    if out and resume:
        found = ckpt.latest_checkpoint(ckpt_dir, actor, critic)
        if found is not None:
            record, tensors = found
            saved_cfg = record.get("ppo_config", {})
            changed = sorted(k for k, v in cfg.to_dict().items()
                             if k not in RESUMABLE_CHANGES and saved_cfg.get(k) != v)
            if changed:
                raise ckpt.ResumeError(f"{ckpt_dir}: checkpoint was made with different PPOConfig field(s) "
                                       f"{changed}; pass resume=False (--no-resume) or use another output directory")
            name = f"{ckpt_dir}/ckpt_{int(record['update']):06d}.json"
            obs, saved_returns = _restore_env(env, record, tensors, cfg, name)
            ckpt.apply_checkpoint(tensors, actor, critic, learner.optimizer, learner.generator)
            start_update, robot_steps = int(record["update"]), int(record["robot_steps"])
            timings.update(record.get("timings", {}))
            history = _read_csv(out / "progress.csv", start_update)
            resumed_from = start_update
            print(f"[swarm-train] resumed from checkpoint at update {start_update} ({robot_steps} robot-steps)",
                  file=sys.stderr)
            rounding = sorted(k for k in ROUNDING_CHANGES if saved_cfg.get(k) != getattr(cfg, k))
            if rounding:
                print(f"[swarm-train] note: {', '.join(rounding)} changed since the checkpoint; float rounding may "
                      "differ, so the result may differ slightly from an uninterrupted run", file=sys.stderr)
    if out:
        out.mkdir(parents=True, exist_ok=True)
        if resumed_from is None:  # starting over: stale checkpoints must not outrank the new ones
            for old in ckpt.list_checkpoints(ckpt_dir):
                old.unlink(missing_ok=True)
                old.with_suffix(".safetensors").unlink(missing_ok=True)
        _rewrite_csv(out / "progress.csv", history)

    base_meta = {"task": task, "ppo_config": cfg.to_dict(), "seed": cfg.seed, "obs_dim": obs_dim,
                 "num_robots_batched": num_robots, "steps_per_rollout": steps_per_rollout,
                 "packages": package_versions(), "git_revision": git_revision(),
                 "sim_config": sim_cfg.to_dict() if hasattr(sim_cfg, "to_dict") else None,
                 **(extra_metadata or {})}

    def save(update: int) -> None:
        t0 = time.perf_counter()
        policy = learner.policy(cfg, robot_steps, task)
        meta = {**base_meta, "robot_steps": robot_steps, "timings": timings,
                "action_std": policy.action_std}
        snap = env.snapshot() if _can_snapshot(env) else None
        env_part = ckpt.EnvSnapshot(snap[0], snap[1], ep_return) if snap is not None else None
        ckpt.save_checkpoint(ckpt_dir, update, actor, critic, learner.optimizer, learner.generator,
                             meta, policy.metadata(), env=env_part)
        timings["checkpoint_s"] += time.perf_counter() - t0

    buf = RolloutBuffer(steps_per_rollout, num_robots, obs_dim)
    terminal_values = np.zeros((steps_per_rollout, num_robots), np.float32)
    ep_return = np.zeros(num_robots, np.float64) if saved_returns is None else saved_returns.copy()
    last_eval: dict[str, Any] | None = None
    wall0 = time.perf_counter() - float(history[-1]["wall_time_s"]) if history else time.perf_counter()

    from tqdm.auto import tqdm
    # a bar only on a terminal (disable=None); in a log, one summary line when PPO ends
    bar = tqdm(total=num_updates * robot_steps_per_rollout, initial=robot_steps, unit="robot-step",
               unit_scale=True, disable=None if progress else True, desc=f"PPO {task}".strip(),
               dynamic_ncols=True)
    update = start_update
    for update in range(start_update + 1, num_updates + 1):
        action_std = cfg.action_std(robot_steps) if actor.log_std is None else None
        finished_returns: list[float] = []
        finished_metrics: list[float] = []
        metric_name = ""
        t_roll, c_roll = time.perf_counter(), time.process_time()
        t_inf = 0.0
        with torch.no_grad():
            log_std = policy_log_std(actor, action_std).detach().numpy().astype(np.float32)
        std = np.exp(log_std)
        log_norm = np.float32(-(log_std + LOG_SQRT_2PI).sum())
        actor_np, critic_np = NumpyMLP(actor.layers, tanh_output=True), NumpyMLP(critic.layers, tanh_output=False)
        for t in range(steps_per_rollout):
            t0 = time.perf_counter()
            mean = actor_np(obs)
            noise = torch.randn(mean.shape, generator=learner.generator).numpy()
            action = mean + std * noise
            buf.log_probs[t] = log_norm - 0.5 * (noise * noise).sum(1)   # log N(action | mean, std)
            buf.values[t] = critic_np(obs)[:, 0]
            t_inf += time.perf_counter() - t0
            next_obs, rewards, _flags, dones, info = env.step(np.clip(action, -1.0, 1.0))
            rewards = np.asarray(rewards, np.float32)
            dones = np.asarray(dones, bool)
            if not np.isfinite(rewards).all():
                raise ValueError(f"env.step returned non-finite rewards at update {update}, step {t}")
            buf.obs[t], buf.actions[t] = obs, action
            buf.rewards[t], buf.episode_ends[t] = rewards, dones
            ep_return += rewards
            if dones.any():
                t0 = time.perf_counter()
                term_obs = np.asarray(info["terminal_observation"], np.float32)[dones]
                terminal_values[t, dones] = critic_np(term_obs)[:, 0]
                t_inf += time.perf_counter() - t0
                finished_returns.extend(ep_return[dones].tolist())
                ep_return[dones] = 0.0
                for m in info.get("episode_metrics", []):
                    head = headline_metric(m, task)
                    if head is not None:
                        metric_name = head[0]
                        finished_metrics.append(head[1])
            obs = np.asarray(next_obs, np.float32)
        last_values = critic_np(obs)[:, 0]
        buf.next_values[:-1] = buf.values[1:]
        buf.next_values[-1] = last_values
        buf.next_values[buf.episode_ends] = terminal_values[buf.episode_ends]
        robot_steps += robot_steps_per_rollout
        timings["inference_s"] += t_inf
        timings["rollout_s"] += time.perf_counter() - t_roll - t_inf
        timings["rollout_cpu_s"] += time.process_time() - c_roll   # env + inference, CPU time

        t_upd, c_upd = time.perf_counter(), time.process_time()
        advantages, returns = compute_gae(buf.rewards, buf.values, buf.next_values, buf.episode_ends,
                                          cfg.gamma, cfg.gae_lambda)
        ev = explained_variance(buf.values, returns)
        stats = ppo_update(actor, critic, learner.optimizer, Batch.from_buffer(buf, advantages, returns),
                           cfg, action_std)
        timings["update_s"] += time.perf_counter() - t_upd
        timings["update_cpu_s"] += time.process_time() - c_upd   # CPU time: robust to a busy machine

        row: dict[str, Any] = {
            "update": update, "robot_steps": robot_steps,
            "wall_time_s": round(time.perf_counter() - wall0, 3),
            "episodes": len(finished_metrics) if finished_metrics else len(finished_returns) // max(1, num_robots),
            "mean_return": float(np.mean(finished_returns)) if finished_returns else "",
            "metric_name": metric_name,
            "metric": float(np.mean(finished_metrics)) if finished_metrics else "",
            "action_std": action_std if action_std is not None else float(torch.exp(actor.log_std.detach()).mean()),
            **{k: round(v, 6) for k, v in stats.items()},
            "explained_variance": round(ev, 6) if ev is not None else "",
            **{k: round(timings[k], 3) for k in ("rollout_s", "inference_s", "update_s")},
            "eval_metric": "",
        }
        row["robot_steps_per_s"] = round(robot_steps / max(row["wall_time_s"], 1e-9), 1)
        if eval_fn is not None and ((cfg.eval_every and update % cfg.eval_every == 0) or update == num_updates):
            t0 = time.perf_counter()
            last_eval = eval_fn(learner.policy(cfg, robot_steps, task))
            timings["eval_s"] += time.perf_counter() - t0
            head = headline_metric(last_eval.get("summary", last_eval), task)
            row["eval_metric"] = head[1] if head else ""
            if out:
                write_json(out / "eval.json", {"update": update, "robot_steps": robot_steps, **last_eval},
                           sort_keys=True, default=str)
        history.append(row)
        if out:
            with open(out / "progress.csv", "a", newline="") as fh:
                csv.DictWriter(fh, CSV_FIELDS, extrasaction="ignore").writerow(row)
            if (cfg.checkpoint_every and update % cfg.checkpoint_every == 0) or update == num_updates:
                save(update)
        bar.update(robot_steps_per_rollout)
        bar.set_postfix(ret=_fmt(row["mean_return"]), metric=_fmt(row["metric"]),
                        eval=_fmt(row["eval_metric"]), std=f"{row['action_std']:.2f}", refresh=False)
    bar.close()
    if progress and bar.disable:
        print(summary_line(task, robot_steps, time.perf_counter() - wall0, history), file=sys.stderr)

    policy = learner.policy(cfg, robot_steps, task)
    actor_path = None
    wall = time.perf_counter() - wall0
    if out:
        actor_path = policy.save(out / "actor.safetensors")
        write_json(out / "metadata.json", {**base_meta, "robot_steps": robot_steps, "updates": update,
                                            "wall_time_s": wall, "timings": timings,
                                            "action_std": policy.action_std, "noise": policy.noise,
                                            "actor": actor_path.name, "last_eval": last_eval},
                   sort_keys=True, default=str)
    return TrainResult(policy, robot_steps, update, wall, dict(timings), history, last_eval, out,
                       actor_path, resumed_from)


def summary_line(task: str, robot_steps: int, wall_s: float, history: list[dict[str, Any]]) -> str:
    """The log line of a finished PPO phase (instead of a progress bar off a terminal)."""
    last = next((r for r in reversed(history) if r.get("mean_return") != ""), {})
    metric = f", {last['metric_name']} {_fmt(last['metric'])}" if last.get("metric_name") else ""
    std = f", std {history[-1]['action_std']:.2f}" if history else ""
    name = f"PPO {task}".strip()
    return (f"[{name}] {robot_steps} robot-steps in {wall_s:.1f} s "
            f"({robot_steps / max(wall_s, 1e-9):.0f}/s); last return {_fmt(last.get('mean_return', ''))}"
            f"{metric}{std}")


def explained_variance(values: np.ndarray, returns: np.ndarray) -> float | None:
    """1 - Var(returns - values) / Var(returns) of the rollout's critic values (before the update):
    1 = the critic predicts the value targets, 0 = no better than their mean, < 0 worse.
    None when the targets do not vary (undefined)."""
    returns = np.asarray(returns, np.float64).ravel()
    var = float(np.var(returns))
    if not var > 0.0:
        return None
    return 1.0 - float(np.var(returns - np.asarray(values, np.float64).ravel())) / var


def _fmt(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else "-"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarm-train", description="Train a shared PPO actor for an E-puck swarm task.")
    parser.add_argument("--task", choices=task_names(), required=True)
    parser.add_argument("--num-robots", type=int, default=5, help="robots per arena (default %(default)s)")
    parser.add_argument("--num-boxes", type=int, default=10, help="boxes per arena, searching (default %(default)s)")
    parser.add_argument("--num-arenas", type=int, default=4,
                        help="arenas simulated side by side; one policy call serves all (default %(default)s)")
    parser.add_argument("--episode-steps", type=int, default=800, help="steps per episode (default %(default)s)")
    parser.add_argument("--light-preset", default="paper",
                        help="light calibration, a name of epuck_sim.config.LIGHT_PRESETS (default %(default)s)")
    parser.add_argument("--out", type=Path, required=True, help="run directory (checkpoints, logs, actor)")
    parser.add_argument("--no-resume", action="store_true", help="ignore checkpoints already in --out")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_arguments(parser)
    return parser


def _interrupted_message(out: Path, exc: KeyboardInterrupt) -> str:
    by = f" by {exc.name}" if isinstance(exc, Interrupted) and exc.signum != signal.SIGINT else ""
    saved = ckpt.list_checkpoints(out / "checkpoints")
    if not saved:
        return f"swarm-train: interrupted{by}; no checkpoint in {out} yet, a rerun starts from update 0"
    update = int(saved[-1].stem.split("_")[1])
    return (f"swarm-train: interrupted{by}; checkpoints in {out / 'checkpoints'} kept (latest: update {update}), "
            "rerun the same command to resume")


def main(argv: Sequence[str] | None = None) -> int:
    """swarm-train: exit 0 done, 2 bad input, 130 / 143 stopped by SIGINT / SIGTERM (checkpoints kept)."""
    args = build_parser().parse_args(argv)
    with StopSignals() as stop:
        try:
            return _main(args, argv)
        except KeyboardInterrupt as exc:
            stop.caught()
            print(_interrupted_message(args.out, exc), file=sys.stderr)
            return exc.exit_code if isinstance(exc, Interrupted) else 130


def _main(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    from epuck_sim.config import SimConfig
    from epuck_sim.vec_env import BatchedSwarmEnv
    try:
        cfg = from_args(args)
        sim_cfg = SimConfig(task=args.task, num_robots=args.num_robots, num_boxes=args.num_boxes,
                            episode_steps=args.episode_steps,
                            light_preset=args.light_preset)
        if args.num_arenas < 1:
            raise ValueError(f"--num-arenas must be >= 1, got {args.num_arenas}")
        check_output_dir(args.out)
    except (ValueError, OSError) as exc:
        print(f"swarm-train: {exc}", file=sys.stderr)
        return 2
    env = BatchedSwarmEnv(sim_cfg, num_arenas=args.num_arenas, seed=cfg.seed, fresh_physics=True)
    command = "swarm-train " + " ".join(sys.argv[1:] if argv is None else argv)
    try:
        result = train(cfg, env, out_dir=args.out, progress=not args.no_progress, resume=not args.no_resume,
                       extra_metadata={"command": command, "num_arenas": args.num_arenas})
    except ckpt.ResumeError as exc:
        print(f"swarm-train: {exc}", file=sys.stderr)
        return 2
    summary = {"robot_steps": result.robot_steps, "updates": result.updates,
               "wall_time_s": round(result.wall_time_s, 1), "actor": str(result.actor_path),
               "eval": (result.last_eval or {}).get("summary")}
    print(json.dumps(summary, indent=2))
    return 0

if __name__ == "__main__":
    sys.exit(main())
