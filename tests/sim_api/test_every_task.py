"""The task contract: every registered task runs through the same simulator paths, and a task
defined inside a test (no edit anywhere else) runs end to end.

Per task: the batched env's observations lie in the task's bounds; the IRL pair of the
observations is in [0, 1] and the task's true reward of the features equals the reward the
simulator paid (the 5 features determine the hand-made reward); the scripted controller beats
the random one on the task's metric, and the metric from the flags alone equals the
simulator's.
"""
from __future__ import annotations

import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.demo import run_episode
from epuck_sim.tasks import get_task, register, task_names, unregister
from epuck_sim.tasks.navigation import Navigation
from epuck_sim.vec_env import BatchedSwarmEnv
from irl_trainer.metrics import true_reward
from irl_trainer.irl.sequences import task_scores
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.irl import adapters
from policy_node.irl_features import features_from_obs


def scripted_rows(task: str, steps: int = 300, seed: int = 2):
    """(features, env rewards) of a scripted run of the batched env (2 arenas x 4 robots)."""
    spec = get_task(task)
    cfg = SimConfig(task=task, num_robots=4, num_boxes=6, episode_steps=steps)
    env = BatchedSwarmEnv(cfg, num_arenas=2, seed=seed)
    ctrl = spec.scripted_controller(cfg.goal_radius, seed)
    obs = env.reset(seed)
    low, high = env.obs_low, env.obs_high
    feats, rewards = [], []
    for _ in range(steps - 1):
        nxt, r, flags, _dones, info = env.step(ctrl(obs))
        assert np.all(nxt >= low - 1e-6) and np.all(nxt <= high + 1e-6)
        feats.append(features_from_obs(task, obs, nxt, flags, "continuous"))
        rewards.append(r)
        obs = nxt
    return np.concatenate(feats), np.concatenate(rewards)


@pytest.mark.parametrize("task", task_names())
def test_the_features_determine_the_simulators_reward(task: str) -> None:
    feats, rewards = scripted_rows(task)
    assert feats.shape[1] == 5 and np.all((feats >= 0) & (feats <= 1))
    recomputed = true_reward(task, feats)
    inside = np.ones(len(feats), bool)
    if task == "navigation":
        # phi clips D at 3 m (Table 2): rows beyond it lose the exact approach term
        inside = np.all((feats[:, :2] > 0) & (feats[:, :2] < 1), axis=1)
    np.testing.assert_allclose(recomputed[inside], rewards[inside], atol=1e-5)
    assert inside.mean() > 0.5


@pytest.mark.parametrize("task", task_names())
def test_scripted_beats_random_and_flags_give_the_metric(task: str) -> None:
    spec = get_task(task)
    cfg = SimConfig(task=task, num_robots=4, num_boxes=6, episode_steps=300)
    scripted = run_episode(cfg, spec.scripted_controller(cfg.goal_radius, 1), seed=1)
    random = run_episode(cfg, spec.random_controller(1), seed=1)
    assert scripted[spec.metric] > random[spec.metric]
    world = adapters.make_world(cfg, 2, 3)
    rollout, _ = collect_episodes(world, spec.scripted_controller(cfg.goal_radius, 3), seed=3)
    scores = task_scores(task, rollout.sequences)
    assert scores[spec.metric] == pytest.approx(np.mean([m[spec.metric] for m in rollout.episode_metrics]))


class Homing(Navigation):
    """A throwaway task: navigation under another name and success level."""

    name = "homing"
    success_threshold = 0.5


def test_a_task_defined_in_a_test_runs_through_the_simulator_and_the_features() -> None:
    register(Homing())
    try:
        assert "homing" in task_names()
        feats, rewards = scripted_rows("homing", steps=120)
        assert len(feats) == len(rewards) and np.isfinite(true_reward("homing", feats)).all()
        with pytest.raises(ValueError, match="already registered"):
            register(Homing())
    finally:
        unregister("homing")
    with pytest.raises(ValueError, match="task must be one of"):
        get_task("homing")
