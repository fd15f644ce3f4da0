#!/usr/bin/env python3
"""What exact resume of swarm-train rests on and costs (docs/ppo.md, "Resume").

1. physics: can a mid-episode pymunk space be saved? After 300 random steps of 4 arenas x 5
   robots (searching), the space is (a) rebuilt from every body's angle, position, velocity and
   angular velocity (box shapes re-placed) and (b) copied by pymunk itself (copy.deepcopy, which
   also keeps the cached contacts); both then step on with the same commands as the original.
   (c) does the same with BatchedSwarmEnv(fresh_physics=True).snapshot() / restore(). Reported:
   the first step at which poses differ, and the largest difference.
2. cost: one checkpoint of the default networks (PPOConfig defaults, 11 inputs) with and without
   the environments' part at its largest (an episode of 800 steps less one, 20 robots): file
   bytes and save time (median of repeats, fsync included); and restore time (replaying those
   steps). reset_cost: CPU time of the full reset an episode end now costs, against the old
   all-arena auto-reset and one step.
3. --train-task T: the expert command of recordings/experts/T/COMMAND.md run twice in-process
   (swarm-train's env and defaults, --robot-steps to shorten it), once with the old auto-reset
   (fresh_physics=False) and once with the new one; relative L2 distance of the two actors, their
   evaluation (20 episodes, seed 12345, as in COMMAND.md), and checkpoint time and size of each.

    python bench/bench_resume.py [--repeats 20] [--train-task navigation --robot-steps 1000000]
"""
from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pymunk.batch as pb
import torch

from epuck_sim.config import SimConfig
from epuck_sim.kinematics import clip_twist, wheels_to_twist
from epuck_sim.physics import _PLACE_FIELDS, SwarmPhysics
from epuck_sim.vec_env import BatchedSwarmEnv
from policy_node.actor import ActorPolicy
from policy_node.evaluate import evaluate
from policy_node.ppo import checkpoint as ckpt
from policy_node.ppo.algorithm import make_optimizer
from policy_node.ppo.config import PPOConfig
from policy_node.ppo.networks import Actor, Critic
from policy_node.train import train
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load

ARENAS, ROBOTS = 4, 5


def _first_difference(step_a, step_b, actions) -> dict:
    for t, a in enumerate(actions):
        pa, pb_ = step_a(a), step_b(a)
        if not np.array_equal(pa, pb_):
            return {"first_differing_step": t, "max_abs_difference": float(np.abs(pa - pb_).max())}
    return {"first_differing_step": None, "identical_steps": len(actions)}


def physics_restore(before: int = 300, after: int = 500) -> dict:
    """Section 1: body-state rebuild, pymunk's own copy, and the env snapshot."""
    cfg = SimConfig(task="searching", num_robots=ROBOTS)
    acts = np.random.default_rng(0).uniform(-1, 1, (before + after, ARENAS * ROBOTS, 2))
    env = BatchedSwarmEnv(cfg, num_arenas=ARENAS, seed=0, fresh_physics=True)
    for a in acts[:before]:
        env.step(a)
    phys = env.world.physics

    def twist(a):
        v, w = wheels_to_twist(a)
        return clip_twist(v.reshape(ARENAS, ROBOTS), w.reshape(ARENAS, ROBOTS))

    rebuilt = SwarmPhysics(cfg, ARENAS)
    for m in range(ARENAS):
        rebuilt.set_boxes(m, env.world.boxes[m])
    rebuilt.remove_boxes(env.world.box_collected)
    rows = phys._read_rows().copy()
    buf = pb.Buffer()
    buf.set_float_buf(rows.reshape(-1))
    pb.set_space_bodies(rebuilt.space, _PLACE_FIELDS, buf)
    rebuilt._rows_fresh = False
    same_rows = bool(np.array_equal(rebuilt._read_rows(), rows))

    copied = copy.copy(phys)
    copied.space = copy.deepcopy(phys.space)
    bodies = list(copied.space.bodies)
    copied.robot_bodies, copied.control_bodies = bodies[0::2], bodies[1::2]
    copied._index_rows()

    original = copy.copy(phys)      # the same space, stepped three times as far below: keep one reference
    ref_poses = []
    for a in acts[before:]:
        ref_poses.append(original.step(*twist(a)))
    out = {"steps_before_saving": before, "arenas": ARENAS, "robots_per_arena": ROBOTS,
           "body_rows_rebuild": {"rows_equal_after_restore": same_rows,
                                 **_first_difference(lambda a, it=iter(ref_poses): next(it),
                                                     lambda a: rebuilt.step(*twist(a)), acts[before:])},
           "pymunk_deepcopy": _first_difference(lambda a, it=iter(ref_poses): next(it),
                                                lambda a: copied.step(*twist(a)), acts[before:])}
    # (c) the env snapshot, taken at the same instant in a twin env
    twin = BatchedSwarmEnv(cfg, num_arenas=ARENAS, seed=0, fresh_physics=True)
    for a in acts[:before]:
        twin.step(a)
    state, actions = twin.snapshot()
    state = json.loads(json.dumps(state))
    restored = BatchedSwarmEnv(cfg, num_arenas=ARENAS, seed=7, fresh_physics=True)
    restored.restore(state, actions)
    out["env_snapshot"] = {"replayed_actions": int(actions.shape[0]),
                           **_first_difference(lambda a: twin.step(a)[0], lambda a: restored.step(a)[0],
                                               acts[before:])}
    return out


def checkpoint_cost(repeats: int) -> dict:
    """Section 2: size and save time of one default checkpoint with and without the env part."""
    cfg_sim = SimConfig(task="foraging", num_robots=ROBOTS)
    cfg = PPOConfig()
    actor, critic = Actor(cfg_sim.obs_dim, cfg.hidden), Critic(cfg_sim.obs_dim, cfg.hidden)
    opt = make_optimizer(actor, critic, cfg)
    for p in [*actor.parameters(), *critic.parameters()]:      # Adam moments exist as after an update
        p.grad = torch.zeros_like(p)
    opt.actor.step()
    opt.critic.step()
    gen = torch.Generator().manual_seed(0)
    env = BatchedSwarmEnv(cfg_sim, num_arenas=ARENAS, seed=0, fresh_physics=True)
    acts = np.random.default_rng(1).uniform(-1, 1, (cfg_sim.episode_steps - 1, env.num_envs, 2))
    for a in acts:
        env.step(a)
    t0 = time.perf_counter()
    state, actions = env.snapshot()
    snapshot_s = time.perf_counter() - t0
    part = ckpt.EnvSnapshot(state, actions, np.zeros(env.num_envs))
    header = ActorPolicy(actor, action_std=0.6, task="foraging").metadata()
    out: dict = {"replayed_steps": int(actions.shape[0]), "robots": env.num_envs, "snapshot_s": snapshot_s}
    with tempfile.TemporaryDirectory() as d:
        for name, env_part in (("without_env", None), ("with_env", part)):
            times = []
            for i in range(repeats):
                t0 = time.perf_counter()
                path = ckpt.save_checkpoint(Path(d) / name, i + 1, actor, critic, opt, gen, {}, header, env=env_part)
                times.append(time.perf_counter() - t0)
            out[name] = {"safetensors_bytes": path.with_suffix(".safetensors").stat().st_size,
                         "json_bytes": path.stat().st_size, "save_s_median": statistics.median(times),
                         "save_s_max": max(times)}
    fresh = BatchedSwarmEnv(cfg_sim, num_arenas=ARENAS, seed=0, fresh_physics=True)
    t0 = time.perf_counter()
    fresh.restore(json.loads(json.dumps(state)), actions)
    out["restore_s"] = time.perf_counter() - t0
    out["extra_bytes"] = (out["with_env"]["safetensors_bytes"] + out["with_env"]["json_bytes"]
                          - out["without_env"]["safetensors_bytes"] - out["without_env"]["json_bytes"])
    return out


def reset_cost(repeats: int) -> dict:
    """CPU ms of a full reset (fresh space, what fresh_physics does at an episode end) against
    the old all-arena auto-reset (reset_arenas), and of one step, 4 arenas x 5 robots, searching."""
    from epuck_sim.world import SwarmWorld
    world = SwarmWorld(SimConfig(task="searching", num_robots=ROBOTS), num_arenas=ARENAS, seed=0)

    def cpu_ms(fn, n):
        t0 = time.process_time()
        for _ in range(n):
            fn()
        return (time.process_time() - t0) / n * 1e3

    v, w = np.full((ARENAS, ROBOTS), 0.1), np.full((ARENAS, ROBOTS), 0.5)
    return {"full_reset_ms": cpu_ms(world.reset, repeats),
            "reset_arenas_all_ms": cpu_ms(lambda: world.reset_arenas(np.arange(ARENAS)), repeats),
            "step_ms": cpu_ms(lambda: world.step(v, w), 10 * repeats)}


def _rel_l2(a: dict, b: dict) -> float:
    num = sum(float(((a[k] - b[k]) ** 2).sum()) for k in a)
    den = sum(float((a[k] ** 2).sum()) for k in a)
    return (num / den) ** 0.5


def train_change(task: str, robot_steps: int) -> dict:
    """Section 3: the expert command with the old and the new auto-reset."""
    sim_cfg = SimConfig(task=task, num_robots=5, num_boxes=10, episode_steps=800, light_preset="paper")
    cfg = PPOConfig(seed=0, total_robot_steps=robot_steps)
    out: dict = {"task": task, "robot_steps": robot_steps, "command": f"swarm-train --task {task} --seed 0"
                 + ("" if robot_steps == PPOConfig.total_robot_steps else f" --total-robot-steps {robot_steps}")}
    actors = {}
    with tempfile.TemporaryDirectory() as d:
        for fresh in (False, True):
            name = "fresh_physics" if fresh else "old_auto_reset"
            env = BatchedSwarmEnv(sim_cfg, num_arenas=4, seed=cfg.seed, fresh_physics=fresh)
            res = train(cfg, env, out_dir=Path(d) / name, progress=False)
            actors[name] = {k: v.clone() for k, v in res.policy.actor.state_dict().items()}
            saved = ckpt.list_checkpoints(Path(d) / name / "checkpoints")[-1]
            ev = evaluate(res.policy, sim_cfg, 20, seed=12345)["summary"]
            out[name] = {"wall_time_s": res.wall_time_s, "checkpoint_s_total": res.timings["checkpoint_s"],
                         "checkpoints": res.updates // cfg.checkpoint_every + (res.updates % cfg.checkpoint_every > 0),
                         "last_checkpoint_bytes": saved.with_suffix(".safetensors").stat().st_size
                         + saved.stat().st_size, "eval_20_seed_12345": ev}
    out["actor_relative_l2"] = _rel_l2(actors["old_auto_reset"], actors["fresh_physics"])
    shipped = Path(__file__).resolve().parents[1] / "recordings" / "experts" / task / "actor.safetensors"
    if shipped.is_file() and robot_steps == PPOConfig.total_robot_steps:
        from safetensors.torch import load_file
        ship = {k: v for k, v in load_file(str(shipped)).items()}
        out["relative_l2_to_shipped"] = {n: _rel_l2(ship, a) for n, a in actors.items() if a.keys() == ship.keys()}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="checkpoint saves timed per variant")
    parser.add_argument("--train-task", default=None, help="also run section 3 for this task")
    parser.add_argument("--robot-steps", type=int, default=PPOConfig.total_robot_steps)
    args = parser.parse_args(argv)
    run = BenchRun("resume", sys.argv if argv is None else ["bench/bench_resume.py", *argv])
    report = {"physics_restore": physics_restore(), "checkpoint_cost": checkpoint_cost(args.repeats),
              "reset_cost": reset_cost(5 * args.repeats)}
    if args.train_task:
        report["training_change"] = train_change(args.train_task, args.robot_steps)
    run.finish(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
