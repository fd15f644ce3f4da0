"""Builds a tiny IRL run directory of the loop's shape for the report tests.

Short simulated episodes (scripted demonstrator as the expert, a random controller as the
"learner") are written as contract rosbag2 bags with the bag layer; reward networks are
seeded initialisations saved with reward_net; metrics.json follows loop._write_metrics.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from epuck_sim import ros_contract as rc
from epuck_sim.config import SimConfig
from irl_trainer.bags import BagWriter
from irl_trainer.irl.adapters import make_world
from irl_trainer.irl.controllers import RandomController, expert_controller
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.reward_net import init_reward_net, save_reward_net

STEPS = 60
ROBOTS = 3


def sim_config(task: str) -> SimConfig:
    """A small arena setup: 3 robots, 60-step episodes, 4 boxes when searching."""
    return SimConfig(task=task, num_robots=ROBOTS, num_boxes=4, episode_steps=STEPS)


def simulate(task: str, episodes: int, seed: int, expert: bool):
    """Complete arena episodes (rollouts.ArenaEpisode) of the demonstrator or a random policy."""
    cfg = sim_config(task)
    act = expert_controller(task, cfg.goal_radius, seed=seed) if expert else RandomController(seed)
    world = make_world(cfg, episodes, seed)
    return collect_episodes(world, act, seed=seed)[1], cfg


def write_bag(path: Path, task: str, arena_episodes, cfg: SimConfig, seed: int) -> Path:
    """Episodes one after another in simulated time, as the simulator node publishes them."""
    names = rc.robot_names(cfg.num_robots)
    topics = {rc.DESCRIPTION_TOPIC: rc.GLOBAL_TYPES[rc.DESCRIPTION_TOPIC],
              rc.EPISODE_TOPIC: rc.GLOBAL_TYPES[rc.EPISODE_TOPIC]}
    for n in names:
        for t in rc.robot_topics(n).sensors():
            topics[t] = rc.topic_type(t)
    period = int(round(cfg.control_period * 1e9))
    step = 0
    with BagWriter(path, topics, qos={t: rc.topic_qos(t) for t in topics}) as w:
        for e_index, ep in enumerate(arena_episodes):
            t0 = step * period
            desc = rc.build_description(task, names, ep.boxes.tolist() if task == "searching" else [],
                                        cfg.goal_center, cfg.goal_radius, seed, e_index,
                                        cfg.control_period, cfg.episode_steps)
            w.write(rc.EPISODE_TOPIC, rc.episode_message(e_index), t0)
            w.write(rc.DESCRIPTION_TOPIC, rc.description_message(desc), t0)
            for k in range(len(ep.poses)):
                stamp = step * period
                for r, n in enumerate(names):
                    msgs = rc.robot_step_messages(n, np.clip(ep.raw_light[k, r], 0, 4095),
                                                  ep.poses[k, r], bool(ep.flags[k, r]), stamp)
                    for topic, msg in msgs.items():
                        w.write(topic, msg, stamp)
                step += 1
    return path


def round_record(k: int, task: str, directory: Path, rng: np.random.Generator) -> dict:
    """One rounds[] entry of metrics.json with plausible numbers."""
    metric = "boxes_collected" if task == "searching" else "fraction_in_goal"
    expert, policy = 3.0 if task == "searching" else 0.6, float(rng.uniform(0.2, 1.0))
    return {"round": k, "reward": str(directory / f"reward_round{k}.safetensors"),
            "policy": str(directory / f"policy_round{k}" / "actor.safetensors"),
            "bag": str(directory / "bags" / f"round{k}_learner"),
            "policy_scores": {metric: policy, "episodes": 2.0, "true_return": 0.1 * k},
            "expert_scores": {metric: expert, "episodes": 2.0, "true_return": 0.5},
            "task_metric": metric, "task_metric_ratio": policy / expert,
            "true_return_ratio": 0.2 * k,
            "reward_recovery": {"pearson": 0.1 * k, "spearman": 0.12 * k, "epic": 0.6 - 0.1 * k},
            "discriminator_accuracy": 0.9 - 0.1 * k}


def make_run(directory: Path, task: str, mode: str, rounds: int = 2, seed: int = 0,
             expert_bag: Path | None = None) -> Path:
    """A run directory: expert bag, learner bags, reward nets and metrics.json."""
    directory.mkdir(parents=True, exist_ok=True)
    if expert_bag is None:
        eps, cfg = simulate(task, 2, seed + 11, expert=True)
        expert_bag = write_bag(directory.parent / f"{directory.name}_expert", task, eps, cfg, seed)
    rng = np.random.default_rng(seed)
    recs = []
    for k in range(rounds):
        save_reward_net(init_reward_net(seed + k), directory / f"reward_round{k}.safetensors",
                        task, mode, {"round": k})
        eps, cfg = simulate(task, 3, seed + 100 * k + 1, expert=False)
        write_bag(directory / "bags" / f"round{k}_learner", task, eps, cfg, seed + k)
        recs.append(round_record(k, task, directory, rng))
    metrics = {"task": task, "mode": mode,
               "config": {"task": task, "mode": mode, "rounds": rounds, "seed": seed,
                          "episode_steps": STEPS, "num_robots": ROBOTS,
                          "reward_train": {"lr": 0.001, "batch_size": 256}},
               "versions": {"epuck_sim": "0.1.0", "torch": "2.13.0"},
               "expert": {"bags": [str(expert_bag)], "transitions": 2 * ROBOTS * STEPS,
                          "scores": recs[0]["expert_scores"]},
               "random_policy_scores": {}, "rounds": recs, "final": {},
               "timing_s": {"ppo": 1.0, "bag_io": 0.5}}
    (directory / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return directory
