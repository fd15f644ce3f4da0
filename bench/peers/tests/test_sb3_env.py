"""SwarmVecEnv steps exactly as BatchedSwarmEnv does, in SB3's VecEnv protocol."""
from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from peers.sb3_env import SwarmVecEnv


@pytest.mark.parametrize("task", ["navigation", "searching"])
def test_vec_env_matches_direct_stepping(task):
    cfg = SimConfig(task=task, num_robots=3, num_boxes=4, episode_steps=7)
    direct = BatchedSwarmEnv(cfg, num_arenas=2, seed=5)
    venv = SwarmVecEnv(cfg, num_arenas=2, seed=5)
    assert venv.num_envs == 6
    assert venv.observation_space.shape == (cfg.obs_dim,) and venv.action_space.shape == (2,)
    np.testing.assert_array_equal(venv.observation_space.low, direct.obs_low)
    np.testing.assert_array_equal(venv.observation_space.high, direct.obs_high)
    np.testing.assert_array_equal(venv.reset(), direct.reset(seed=5))
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(16):
        actions = rng.uniform(-1.5, 1.5, size=(6, 2))          # out of range: both clip to [-1, 1]
        obs_d, rew_d, flags_d, dones_d, info_d = direct.step(np.clip(actions, -1, 1))
        obs_v, rew_v, dones_v, infos = venv.step(actions)
        np.testing.assert_array_equal(obs_v, obs_d)
        np.testing.assert_array_equal(rew_v, rew_d)
        np.testing.assert_array_equal(dones_v, dones_d)
        assert [i["task_flag"] for i in infos] == flags_d.tolist()
        for i, info in enumerate(infos):
            if dones_d[i]:
                np.testing.assert_array_equal(info["terminal_observation"], info_d["terminal_observation"][i])
                assert info["TimeLimit.truncated"] is True
            else:
                assert "terminal_observation" not in info and "TimeLimit.truncated" not in info
        if dones_d.any():
            ends += 1
            assert (t + 1) % cfg.episode_steps == 0
            assert [infos[a * 3]["episode_metrics"] for a in range(2)] == info_d["episode_metrics"]
    assert ends == 2 and len(venv.finished_metrics) == 4


def test_vec_env_refuses_wrong_action_shape():
    venv = SwarmVecEnv(SimConfig(task="navigation", num_robots=2), num_arenas=1, seed=0)
    venv.reset()
    with pytest.raises(ValueError, match=r"actions must be \(2, 2\)"):
        venv.step(np.zeros((3, 2)))


def test_sb3_ppo_learns_on_it_with_truncation():
    """One PPO update across an episode end: SB3 reads terminal_observation for bootstrapping."""
    cfg = SimConfig(task="navigation", num_robots=2, episode_steps=5)
    venv = SwarmVecEnv(cfg, num_arenas=2, seed=1)
    model = PPO("MlpPolicy", venv, n_steps=8, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=32)
    assert model.num_timesteps == 32 and len(venv.finished_metrics) == 2
