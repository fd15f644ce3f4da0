"""EpuckParallelEnv: PettingZoo parallel API compliance, seeding and action-dict validation."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from epuck_sim.tasks import task_names
from epuck_sim.parallel_env import EpuckParallelEnv, parallel_env


@pytest.mark.parametrize("task", task_names())
def test_parallel_api_test_passes_through_truncation(task: str) -> None:
    env = parallel_env(task=task, num_robots=4, episode_steps=30)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(env, num_cycles=60)  # runs past the limit: every agent is truncated


def test_pettingzoo_seed_test_passes() -> None:
    parallel_seed_test(lambda: parallel_env(task="searching", num_robots=3, episode_steps=40), num_cycles=50)


def test_agents_are_the_ros_robot_names() -> None:
    env = EpuckParallelEnv(task="navigation", num_robots=3)
    assert env.possible_agents == ["epuck_0", "epuck_1", "epuck_2"]
    obs, infos = env.reset(seed=1)
    assert set(obs) == set(infos) == set(env.possible_agents)
    assert env.observation_space("epuck_1").contains(obs["epuck_1"])


def _run(env: EpuckParallelEnv, seed: int, steps: int) -> list[dict]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(5)
    out = [obs]
    for _ in range(steps):
        actions = {a: rng.uniform(-1, 1, 2) for a in env.agents}
        obs, rewards, _, _, _ = env.step(actions)
        out.append({**obs, "rewards": rewards})
    return out


def test_same_seed_same_episode() -> None:
    a = _run(EpuckParallelEnv(task="searching", num_robots=3), seed=11, steps=25)
    b = _run(EpuckParallelEnv(task="searching", num_robots=3), seed=11, steps=25)
    c = _run(EpuckParallelEnv(task="searching", num_robots=3), seed=12, steps=25)
    for x, y in zip(a, b):
        for k in x:
            if k == "rewards":
                assert x[k] == y[k]
            else:
                np.testing.assert_array_equal(x[k], y[k])
    assert not np.array_equal(a[0]["epuck_0"], c[0]["epuck_0"])


def test_missing_robot_action_names_the_robot() -> None:
    env = EpuckParallelEnv(task="navigation", num_robots=3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="epuck_2"):
        env.step({"epuck_0": np.zeros(2), "epuck_1": np.zeros(2)})


def test_unknown_robot_action_names_the_robot() -> None:
    env = EpuckParallelEnv(task="navigation", num_robots=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="epuck_9"):
        env.step({"epuck_0": np.zeros(2), "epuck_1": np.zeros(2), "epuck_9": np.zeros(2)})


def test_bad_action_shape_names_the_robot_and_state_is_kept() -> None:
    env = EpuckParallelEnv(task="navigation", num_robots=2)
    env.reset(seed=0)
    before = env.world.poses.copy()
    with pytest.raises(ValueError, match=r"epuck_1.*\(2, 2\)"):
        env.step({"epuck_0": np.zeros(2), "epuck_1": np.zeros((2, 2))})
    np.testing.assert_array_equal(env.world.poses, before)
    assert env.world.arena_steps[0] == 0


def test_unknown_agent_space_lookup_is_a_clear_error() -> None:
    with pytest.raises(KeyError, match="epuck_7"):
        EpuckParallelEnv(task="searching", num_robots=2).action_space("epuck_7")


def test_truncation_empties_agents_and_reports_metrics() -> None:
    env = EpuckParallelEnv(task="searching", num_robots=2, episode_steps=3)
    env.reset(seed=0)
    for _ in range(3):
        _, _, terms, truncs, infos = env.step({a: np.ones(2) for a in env.agents})
    assert truncs == {"epuck_0": True, "epuck_1": True}
    assert terms == {"epuck_0": False, "epuck_1": False}
    assert infos["epuck_0"]["episode_metrics"]["steps"] == 3
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_state_is_flattened_poses() -> None:
    env = EpuckParallelEnv(task="navigation", num_robots=3)
    env.reset(seed=2)
    state = env.state()
    assert state.shape == (9,) and env.state_space.contains(state)


def test_render_rgb_array_draws_paths() -> None:
    env = EpuckParallelEnv(task="searching", num_robots=2, render_mode="rgb_array", render_width=300)
    env.reset(seed=0)
    first = env.render()
    for _ in range(10):
        env.step({a: np.ones(2) for a in env.agents})
    later = env.render()
    assert first.shape == later.shape == (312, 300, 3) and first.dtype == np.uint8
    assert not np.array_equal(first, later)
    env.close()
    assert EpuckParallelEnv(task="searching", num_robots=1).render() is None
