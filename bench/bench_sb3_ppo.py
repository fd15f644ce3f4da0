"""Benchmark: Stable-Baselines3 PPO against swarm-train on the true reward, time to the same success.

Runs in the peers environment (Stable-Baselines3):

    bash bench/peers/setup_peers_env.sh
    bench/peers/.venv/bin/python bench/bench_sb3_ppo.py                       # navigation, 200k robot-steps
    bench/peers/.venv/bin/python bench/bench_sb3_ppo.py --robot-steps 6400 --eval-every 3200 --eval-episodes 1

Contenders, one after the other, same task, simulator (4 arenas x 5 robots, every robot one
env: bench/peers/sb3_env.py), budget and seed: SB3 PPO with its defaults
(`PPO("MlpPolicy", env)`), SB3 PPO with the paper's Table 1 values (update every 3200
robot-steps, full batch, K = 80 epochs, lr 3e-4, gamma 0.99, clip 0.2, entropy 0.01, tanh
128-64-32, action std 0.6 at the start), and swarm-train (policy_node.train.train with its
PPOConfig defaults, i.e. Table 1). Every `--eval-every` robot-steps (at the next update
boundary for swarm-train) the policy is evaluated deterministically on the same seeded
layouts (policy_node.evaluate.evaluate); evaluation time is taken off the training clock.
Time to success: the training wall (and CPU) time at the first evaluation reaching
`--threshold` of the task metric (navigation: fraction of robots inside P at the end).
Torch runs on one thread for every contender (swarm-train's own default).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

try:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from peers.adversarial import PPOSettings, make_ppo, sb3_act
    from peers.sb3_env import SwarmVecEnv
except ImportError as exc:                        # not the peers environment
    sys.exit(f"bench_sb3_ppo.py needs the peers environment ({exc}); build it with "
             f"`bash bench/peers/setup_peers_env.sh` and run `bench/peers/.venv/bin/python "
             f"bench/bench_sb3_ppo.py`")

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.tasks import get_task, task_names
from policy_node.evaluate import evaluate
from policy_node.ppo.config import PPOConfig
from policy_node.train import headline_metric, train

from _results import BenchRun  # noqa: E402  (bench/_results.py)

CONTENDERS = ("sb3-defaults", "sb3-table1", "swarm-train")
TABLE1 = PPOSettings(robot_steps_per_update=3200, n_epochs=80, learning_rate=3e-4, ent_coef=0.01)


def log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


class _Act:
    """ActorPolicy-like adapter so policy_node.evaluate can run an SB3 model."""

    def __init__(self, act: Callable[[np.ndarray], np.ndarray], obs_dim: int) -> None:
        self._act, self.obs_dim = act, obs_dim

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self._act(obs)


class Clock:
    """Training clock: wall and CPU time with the evaluations taken off; the eval curve."""

    def __init__(self, name: str, sim_cfg: SimConfig, args: argparse.Namespace) -> None:
        self.name, self.sim_cfg, self.args = name, sim_cfg, args
        self.paused_wall = self.paused_cpu = 0.0
        self.curve: list[dict[str, Any]] = []
        self.t0, self.c0 = time.perf_counter(), time.process_time()

    def evaluate(self, actor: Any, robot_steps: int) -> float:
        w, c = time.perf_counter(), time.process_time()
        train_wall, train_cpu = w - self.t0 - self.paused_wall, c - self.c0 - self.paused_cpu
        res = evaluate(actor, self.sim_cfg, self.args.eval_episodes, self.args.eval_seed)
        head = headline_metric(res["summary"], self.sim_cfg.task)
        metric = float(head[1]) if head else float("nan")
        self.curve.append({"robot_steps": int(robot_steps), "train_wall_s": round(train_wall, 2),
                           "train_cpu_s": round(train_cpu, 2), "metric": metric})
        log(f"[sb3-ppo] {self.name}: {robot_steps} robot-steps, training {train_wall:.1f} s wall / "
            f"{train_cpu:.1f} s CPU, {head[0] if head else 'metric'} {metric:.3f}")
        self.paused_wall += time.perf_counter() - w
        self.paused_cpu += time.process_time() - c
        return metric

    def summary(self, threshold: float) -> dict[str, Any]:
        first = next((p for p in self.curve if p["metric"] >= threshold), None)
        last = self.curve[-1] if self.curve else None
        return {"curve": self.curve, "final_metric": last["metric"] if last else None,
                "train_wall_s": last["train_wall_s"] if last else None,
                "train_cpu_s": last["train_cpu_s"] if last else None,
                "success": first is not None,
                "time_to_success_wall_s": first["train_wall_s"] if first else None,
                "time_to_success_cpu_s": first["train_cpu_s"] if first else None,
                "robot_steps_to_success": first["robot_steps"] if first else None}


class _EvalCallback(BaseCallback):
    """Evaluates at the start of a rollout (the policy only changes in the update before it)
    once `every` more robot-steps have passed; the final policy is evaluated after learn()."""

    def __init__(self, clock: Clock, every: int, obs_dim: int) -> None:
        super().__init__()
        self.clock, self.every, self.obs_dim, self.next = clock, every, obs_dim, every

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.next:
            self.clock.evaluate(_Act(sb3_act(self.model), self.obs_dim), self.num_timesteps)
            self.next = (self.num_timesteps // self.every + 1) * self.every

    def _on_step(self) -> bool:
        return True


def run_sb3(name: str, sim_cfg: SimConfig, args: argparse.Namespace) -> dict[str, Any]:
    venv = SwarmVecEnv(sim_cfg, num_arenas=args.num_arenas, seed=args.seed)
    clock = Clock(name, sim_cfg, args)
    if name == "sb3-defaults":
        from stable_baselines3 import PPO
        model = PPO("MlpPolicy", venv, seed=args.seed, verbose=0, device="cpu")
        settings: dict[str, Any] = {"defaults": True}
    else:
        model = make_ppo(venv, TABLE1, args.seed)
        settings = TABLE1.__dict__
    settings = {**settings, "n_steps": model.n_steps, "batch_size": model.batch_size,
                "n_epochs": model.n_epochs, "num_envs": venv.num_envs}
    cb = _EvalCallback(clock, args.eval_every, sim_cfg.obs_dim)
    model.learn(total_timesteps=args.robot_steps, callback=cb)
    if not clock.curve or clock.curve[-1]["robot_steps"] != model.num_timesteps:
        clock.evaluate(_Act(sb3_act(model), sim_cfg.obs_dim), model.num_timesteps)
    return {"settings": settings, "robot_steps": int(model.num_timesteps), **clock.summary(args.threshold)}


def run_swarm_train(sim_cfg: SimConfig, args: argparse.Namespace) -> dict[str, Any]:
    per_update = PPOConfig.robot_steps_per_update
    every = max(1, round(args.eval_every / per_update))
    cfg = PPOConfig(total_robot_steps=args.robot_steps, seed=args.seed, eval_every=every,
                    eval_episodes=args.eval_episodes, checkpoint_every=0)
    env = BatchedSwarmEnv(sim_cfg, num_arenas=args.num_arenas, seed=args.seed)
    clock = Clock("swarm-train", sim_cfg, args)
    steps_per_rollout = math.ceil(per_update / env.num_envs) * env.num_envs
    calls = [0]

    def eval_fn(policy: Any) -> dict[str, Any]:
        calls[0] += 1
        steps = min(calls[0] * every, math.ceil(args.robot_steps / steps_per_rollout)) * steps_per_rollout
        metric = clock.evaluate(policy, steps)
        return {"summary": {"metric": metric}}

    res = train(cfg, env, progress=False, eval_fn=eval_fn)
    clock.curve[-1]["robot_steps"] = int(res.robot_steps)
    return {"settings": cfg.to_dict(), "robot_steps": int(res.robot_steps), **clock.summary(args.threshold)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", choices=task_names(), default="navigation")
    p.add_argument("--robot-steps", type=int, default=200_000)
    p.add_argument("--contenders", nargs="+", choices=CONTENDERS, default=list(CONTENDERS))
    p.add_argument("--num-arenas", type=int, default=4)
    p.add_argument("--eval-every", type=int, default=19_200, help="robot-steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=4)
    p.add_argument("--eval-seed", type=int, default=12345)
    p.add_argument("--threshold", type=float, default=None,
                   help="success = task metric >= this (default: the task's success_threshold, "
                        "0.95 in P, 8 boxes)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if args.threshold is None:
        args.threshold = get_task(args.task).success_threshold
    run = BenchRun("sb3_ppo")
    torch.set_num_threads(1)
    sim_cfg = SimConfig(task=args.task)
    results: dict[str, Any] = {}
    for name in args.contenders:
        log(f"[sb3-ppo] {name}: {args.task}, {args.robot_steps} robot-steps, {args.num_arenas} arenas")
        results[name] = run_swarm_train(sim_cfg, args) if name == "swarm-train" else run_sb3(name, sim_cfg, args)
    speedups: dict[str, Any] = {}
    mine = results.get("swarm-train")
    for name in (n for n in results if n != "swarm-train"):
        other = results[name]
        both = mine is not None and mine["success"] and other["success"]
        speedups[name] = {
            "wall": round(other["time_to_success_wall_s"] / mine["time_to_success_wall_s"], 2) if both else None,
            "cpu": round(other["time_to_success_cpu_s"] / mine["time_to_success_cpu_s"], 2) if both else None,
            "note": None if both else "a contender did not reach the threshold within the budget"}
        if speedups[name]["wall"] is not None:
            speedups[name]["at_least_5x_wall"] = speedups[name]["wall"] >= 5.0
    from importlib import metadata
    run.finish({"task": args.task, "robot_steps": args.robot_steps, "num_arenas": args.num_arenas,
                "threshold": args.threshold, "eval_episodes": args.eval_episodes, "eval_seed": args.eval_seed,
                "contenders": results, "speedup_of_swarm_train_to_success": speedups,
                "versions": {k: metadata.version(k) for k in ("stable-baselines3", "gymnasium", "torch", "numpy")}})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
