#!/usr/bin/env python3
"""Benchmark PPO training wall time per 1,000,000 robot-steps, split into rollout, inference, update.

Runs `policy_node.train.train` with the Table 1 defaults (K=80 full-batch epochs, 3200
robot-transitions per update) for --robot-steps steps (default 1M; a shorter run is scaled
linearly, which is exact for the update share since every update costs the same) and
prints JSON. Also times a bare update on a fixed batch (sequential and parallel actor/critic
epochs), and the CPU time of one actor and one critic epoch for the hand-written backward
(`mlp_grad.py`, the default) against the autograd reference, interleaved in one process.
The machine's load average is reported because other jobs on a shared CPU inflate times.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import time

import torch

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.tasks import task_names
from policy_node.ppo.algorithm import Batch, actor_epochs, critic_epochs, make_optimizer, policy_log_std, ppo_update
from policy_node.ppo.config import PPOConfig
from policy_node.ppo.networks import Actor, Critic
from policy_node.ppo.perf import configure_torch
from policy_node.train import train
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load

PER = 1_000_000


def bare_update_seconds(obs_dim: int, parallel: bool, repeats: int, cfg: PPOConfig) -> dict[str, float]:
    """Wall and CPU seconds of one K-epoch update on a fixed random batch of cfg.robot_steps_per_update rows."""
    configure_torch(1)
    cfg = dataclasses.replace(cfg, parallel_update=parallel)
    torch.manual_seed(0)
    actor, critic = Actor(obs_dim, cfg.hidden), Critic(obs_dim, cfg.hidden)
    opt = make_optimizer(actor, critic, cfg)
    n = cfg.robot_steps_per_update
    batch = Batch(torch.randn(n, obs_dim), torch.rand(n, 2) * 2 - 1, torch.randn(n) - 2, torch.randn(n), torch.randn(n))
    ppo_update(actor, critic, opt, batch, cfg, 0.5)  # warm-up
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(repeats):
        ppo_update(actor, critic, opt, batch, cfg, 0.5)
    return {"wall": round((time.perf_counter() - t0) / repeats, 4),
            "cpu": round((time.process_time() - c0) / repeats, 4)}


def epoch_cpu_ms(obs_dim: int, cfg: PPOConfig, blocks: int = 8, block_epochs: int = 10) -> dict[str, dict]:
    """CPU ms of one actor and one critic epoch (one thread), hand-written backward vs the autograd reference.

    The two paths alternate in blocks of `block_epochs` epochs in one process, so both see the
    same machine load; the median and the minimum over the blocks are reported (on a shared
    machine the minimum is the better estimate of the idle cost).
    """
    configure_torch(1)
    torch.manual_seed(0)
    actor, critic = Actor(obs_dim, cfg.hidden), Critic(obs_dim, cfg.hidden)
    n = cfg.robot_steps_per_update
    batch = Batch(torch.randn(n, obs_dim), torch.rand(n, 2) * 2 - 1, torch.randn(n) - 2, torch.randn(n), torch.randn(n))
    log_std = policy_log_std(actor, 0.5)
    samples: dict[tuple[str, str], list[float]] = {}
    for block in range(blocks + 1):   # block 0 warms up
        for path, manual in (("manual_backward", True), ("autograd", False)):
            c = dataclasses.replace(cfg, epochs=block_epochs, manual_backward=manual)
            opt = make_optimizer(actor, critic, c)
            for net, run in (("actor", lambda: actor_epochs(actor, opt.actor, batch, batch.advantages, c, log_std)),
                             ("critic", lambda: critic_epochs(critic, opt.critic, batch, c))):
                c0 = time.thread_time()
                run()
                if block:
                    samples.setdefault((path, net), []).append((time.thread_time() - c0) / block_epochs * 1e3)
    out: dict[str, dict] = {}
    for (path, net), values in samples.items():
        out.setdefault(path, {})[net] = {"median": round(statistics.median(values), 3), "min": round(min(values), 3)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=task_names(), default="searching")
    parser.add_argument("--num-robots", type=int, default=5)
    parser.add_argument("--num-arenas", type=int, default=4)
    parser.add_argument("--robot-steps", type=int, default=PER, help="robot-steps actually run (default 1M)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads of the training run")
    parser.add_argument("--repeats", type=int, default=3, help="bare updates timed per variant")
    parser.add_argument("--backward", choices=("manual", "autograd"), default="manual",
                        help="gradient path of the training run and the bare updates (default manual)")
    args = parser.parse_args()
    run = BenchRun("ppo")

    load_before = os.getloadavg()
    sim_cfg = SimConfig(task=args.task, num_robots=args.num_robots)
    cfg = PPOConfig(total_robot_steps=args.robot_steps, torch_threads=args.threads, eval_every=0, checkpoint_every=0,
                    manual_backward=args.backward == "manual")
    env = BatchedSwarmEnv(sim_cfg, num_arenas=args.num_arenas, seed=0)
    t0 = time.perf_counter()
    result = train(cfg, env, progress=False, eval_fn=lambda policy: {})
    wall = time.perf_counter() - t0
    scale = PER / result.robot_steps
    t = result.timings
    bare = {name: bare_update_seconds(sim_cfg.obs_dim, parallel, args.repeats, cfg)
            for name, parallel in (("sequential", False), ("parallel", True))}
    epoch_ms = epoch_cpu_ms(sim_cfg.obs_dim, cfg)
    split = {net: round(cfg.epochs * epoch_ms["manual_backward" if cfg.manual_backward else "autograd"][net]["median"] / 1e3, 4) for net in ("actor", "critic")}
    updates_per_1m = PER / cfg.robot_steps_per_update
    rollout_cpu = t["rollout_cpu_s"] * scale
    report = {
        "benchmark": "ppo_train", "task": args.task, "num_robots": args.num_robots, "num_arenas": args.num_arenas,
        "epochs": cfg.epochs, "robot_steps_per_update": cfg.robot_steps_per_update, "torch_threads": args.threads,
        "manual_backward": cfg.manual_backward, "parallel_update": cfg.parallel_update,
        "robot_steps_run": result.robot_steps, "updates_run": result.updates,
        "wall_s_measured": round(wall, 2),
        "per_1M_robot_steps_s": {
            "total": round(wall * scale, 1),
            "rollout_env": round(t["rollout_s"] * scale, 1),
            "inference": round(t["inference_s"] * scale, 1),
            "update": round(t["update_s"] * scale, 1),
            "update_cpu": round(t["update_cpu_s"] * scale, 1),
            "rollout_and_inference_cpu": round(rollout_cpu, 1),
        },
        "update_s_each": round(t["update_s"] / result.updates, 4),
        "bare_update_s": bare,
        "epoch_cpu_ms": epoch_ms,
        "update_cpu_s_split": split,
        "estimate_idle_2core_per_1M_s": round(updates_per_1m * max(split.values()) + rollout_cpu, 1),
        "estimate_idle_1core_per_1M_s": round(updates_per_1m * sum(split.values()) + rollout_cpu, 1),
        "target_s_per_1M": 180,
        "loadavg_before": [round(x, 2) for x in load_before], "loadavg_after": [round(x, 2) for x in os.getloadavg()],
        "cpu_count": os.cpu_count(), "python": platform.python_version(), "torch": torch.__version__,
    }
    run.finish(report)


if __name__ == "__main__":
    main()
