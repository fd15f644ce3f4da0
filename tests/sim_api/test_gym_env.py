"""EpuckEnv: Gymnasium API compliance, seeding, truncation, input validation, registration."""
from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from epuck_sim.tasks import task_names
from epuck_sim.gym_env import EpuckEnv, env_id


@pytest.mark.parametrize("task", task_names())
def test_check_env_passes_without_warnings(task: str) -> None:
    env = gym.make(env_id(task), episode_steps=40)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(env.unwrapped)
    env.close()


def test_module_prefixed_id_makes_the_env() -> None:
    env = gym.make("epuck_sim.gym_env:EpuckSwarm/Navigation-v0")
    assert isinstance(env.unwrapped, EpuckEnv)
    assert env.unwrapped.config.task == "navigation"
    env.close()


def test_import_epuck_sim_does_not_import_gymnasium() -> None:
    code = "import sys, epuck_sim; assert 'gymnasium' not in sys.modules, 'gymnasium imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def _rollout(env: EpuckEnv, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, _, _, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        observations.append(obs)
        rewards.append(reward)
    return np.stack(observations), np.asarray(rewards)


@pytest.mark.parametrize("task", task_names())
def test_same_seed_same_episode_other_seed_other_episode(task: str) -> None:
    a, b = EpuckEnv(task=task), EpuckEnv(task=task)
    obs_a, rew_a = _rollout(a, seed=7, steps=30)
    obs_b, rew_b = _rollout(b, seed=7, steps=30)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    obs_c, _ = _rollout(b, seed=8, steps=30)
    assert not np.array_equal(obs_a, obs_c)


def test_unseeded_resets_after_a_seeded_one_are_reproducible() -> None:
    a, b = EpuckEnv(task="navigation"), EpuckEnv(task="navigation")
    a.reset(seed=3)
    b.reset(seed=3)
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])
    assert a.world.poses.tolist() == b.world.poses.tolist()


def test_truncated_exactly_at_the_episode_limit_then_reset_required() -> None:
    env = EpuckEnv(task="searching", episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[3] for _ in range(5)]
    assert flags == [False, False, False, False, True]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))


def test_info_carries_task_progress_and_final_metrics() -> None:
    env = EpuckEnv(task="searching", num_boxes=3, episode_steps=4)
    _, info = env.reset(seed=0)
    assert info["step"] == 0 and info["task_flag"] is False and info["boxes_collected"] == 0
    _, _, _, truncated, info = env.step(np.array([1.0, 1.0], np.float32))
    assert info["step"] == 1 and not truncated and "episode_metrics" not in info
    for _ in range(3):
        _, _, _, truncated, info = env.step(np.array([1.0, 1.0], np.float32))
    assert truncated
    assert info["episode_metrics"]["num_boxes"] == 3
    assert info["episode_metrics"]["steps"] == 4


def test_navigation_info_has_distance_to_goal() -> None:
    env = EpuckEnv(task="navigation")
    obs, info = env.reset(seed=0)
    assert info["distance_to_goal"] == pytest.approx(float(obs[0]), abs=1e-5)


def test_bad_action_is_rejected_with_its_shape() -> None:
    env = EpuckEnv(task="searching")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"robot 0.*\(3,\)"):
        env.step(np.zeros(3))


def test_step_before_reset_is_an_error() -> None:
    with pytest.raises(RuntimeError, match="reset"):
        EpuckEnv(task="searching").step(np.zeros(2))


def test_conflicting_task_and_config_are_rejected() -> None:
    from epuck_sim.config import SimConfig

    with pytest.raises(ValueError, match="contradicts"):
        EpuckEnv(task="navigation", config=SimConfig(task="searching"))


def test_other_robots_move_by_the_given_callable() -> None:
    calls: list[tuple[int, ...]] = []

    def forward(obs: np.ndarray) -> np.ndarray:
        calls.append(obs.shape)
        return np.ones((obs.shape[0], 2))

    env = EpuckEnv(task="navigation", num_robots=3, controlled_robot=1, other_robots=forward)
    env.reset(seed=0)
    before = env.world.poses[0].copy()
    for _ in range(10):
        env.step(np.zeros(2, np.float32))  # the agent stands still
    moved = np.hypot(*(env.world.poses[0, :, :2] - before[:, :2]).T)
    assert calls[0] == (2, 2)
    assert moved[1] < 1e-3 and moved[0] > 0.1 and moved[2] > 0.1


def test_other_robots_callable_with_wrong_output_shape_is_named() -> None:
    env = EpuckEnv(task="navigation", num_robots=2, other_robots=lambda obs: np.zeros(2))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="other_robots callable returned shape"):
        env.step(np.zeros(2))


def test_render_rgb_array() -> None:
    env = EpuckEnv(task="navigation", render_mode="rgb_array", render_width=400)
    env.reset(seed=0)
    env.step(np.ones(2, np.float32))
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[1] == 400 and image.shape[2] == 3
    env.close()
    env.close()


def test_non_finite_action_stops_the_robot() -> None:
    env = EpuckEnv(task="navigation")
    env.reset(seed=0)
    before = env.world.poses[0, 0].copy()
    obs, reward, _, _, _ = env.step(np.array([np.nan, 1.0], np.float32))
    np.testing.assert_allclose(env.world.poses[0, 0], before, atol=1e-6)
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


def test_works_in_a_gymnasium_vector_env() -> None:
    envs = gym.make_vec(env_id("searching"), num_envs=2, vectorization_mode="sync", num_boxes=4)
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, 8) and obs.dtype == np.float32
    obs, rewards, _, _, _ = envs.step(np.zeros((2, 2), np.float32))
    assert rewards.shape == (2,)
    envs.close()
