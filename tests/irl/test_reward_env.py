"""LearnedRewardEnv and rollouts on the real batched simulator: no shift across episodes."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.world import SwarmWorld
from policy_node.irl_features import features_from_obs
from epuck_sim.tasks import RandomController, get_task
from irl_trainer.irl.reward_env import LearnedRewardEnv, arrived_observation
from irl_trainer.irl.rollouts import collect, collect_episodes
from irl_trainer.irl.sequences import task_scores, true_returns
from irl_trainer.reward_net import init_reward_net


class _RecordingNet:
    """Stands in for RewardNet and keeps every feature batch it is asked about."""

    def __init__(self):
        self.batches = []

    def reward(self, feats):
        self.batches.append(np.array(feats))
        return np.zeros(len(feats), dtype=np.float32)


@pytest.mark.parametrize("task", ["navigation", "searching"])
def test_wrapper_features_use_terminal_obs_and_restart_after_reset(task):
    cfg = SimConfig(task=task, num_robots=2, episode_steps=3)
    env = BatchedSwarmEnv(cfg, num_arenas=2, seed=4)
    twin = BatchedSwarmEnv(cfg, num_arenas=2, seed=4)      # the same env, unwrapped: the true rewards
    rec = _RecordingNet()
    wrapped = LearnedRewardEnv(env, rec, task, "continuous")
    obs = wrapped.reset()
    np.testing.assert_array_equal(obs, twin.reset())
    ctrl = RandomController(1)
    history = [obs]
    boundaries, nonzero_true = 0, False
    for step in range(7):
        actions = ctrl(obs)
        nxt, r, flags, dones, info = wrapped.step(actions)
        twin_obs, twin_rewards, twin_flags, twin_dones, _ = twin.step(actions)
        cur = np.where(dones[:, None], info["terminal_observation"], nxt)
        expected = features_from_obs(task, history[-1], cur, flags, "continuous")
        np.testing.assert_allclose(rec.batches[-1], expected)
        # the env's own reward passes through as true_reward; PPO sees the net's (all zeros here)
        np.testing.assert_array_equal(info["true_reward"], twin_rewards)
        nonzero_true |= bool(np.any(twin_rewards != 0))
        np.testing.assert_array_equal(r, np.zeros_like(twin_rewards))
        np.testing.assert_array_equal(nxt, twin_obs)
        np.testing.assert_array_equal(flags, twin_flags)
        np.testing.assert_array_equal(dones, twin_dones)
        if dones.any():
            boundaries += 1
            # next step's t-1 state must be the *new* episode's first observation
            assert not np.allclose(nxt[dones], info["terminal_observation"][dones])
        history.append(nxt)
        obs = nxt
    assert boundaries == 2               # episodes of 3 steps: the boundaries after steps 3 and 6
    assert nonzero_true                  # the true-reward comparison was not between zeros


def test_wrapper_true_reward_kept_and_learned_reward_used():
    cfg = SimConfig(task="navigation", num_robots=3, episode_steps=10)
    env = LearnedRewardEnv(BatchedSwarmEnv(cfg, 1, seed=0), init_reward_net(0), "navigation", "segmented")
    obs = env.reset()
    _, r, _, _, info = env.step(np.zeros((3, 2), np.float32))
    assert r.dtype == np.float32 and r.shape == (3,)
    assert not np.allclose(r, info["true_reward"])
    assert env.num_envs == 3 and env.obs_dim == 2      # attributes delegate to the wrapped env


def test_arrived_observation_rejects_bad_terminal_shape():
    with pytest.raises(ValueError, match="terminal_observation"):
        arrived_observation(np.zeros((4, 2)), np.array([1, 0, 0, 0], bool),
                            {"terminal_observation": np.zeros((3, 3))})
    with pytest.raises(KeyError, match="terminal_observation"):
        arrived_observation(np.zeros((4, 2)), np.array([1, 0, 0, 0], bool), {})


def test_env_collect_sequences_split_at_episode_boundaries():
    cfg = SimConfig(task="navigation", num_robots=2, episode_steps=4)
    env = BatchedSwarmEnv(cfg, num_arenas=1, seed=2)
    roll = collect(env, RandomController(0), env_steps=10, num_robots=2, seed=2)
    complete = [s for s in roll.sequences if s.complete]
    assert len(complete) == 4 and all(len(s.obs) == 5 for s in complete)
    assert sorted({(s.robot, s.episode_index) for s in complete}) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert len(roll.actions) == len(roll.true_rewards) == len(roll.sequences)
    assert len(roll.episode_metrics) == 2


@pytest.mark.parametrize("task", ["navigation", "searching"])
def test_scores_from_states_match_simulator_metrics(task):
    cfg = SimConfig(task=task, episode_steps=200)
    roll, episodes = collect_episodes(SwarmWorld(cfg, 2, 0), get_task(task).scripted_controller(), seed=5)
    seqs = roll.sequences
    key = {"searching": "boxes_collected", "navigation": "fraction_in_goal_at_end"}[task]
    mine = task_scores(task, seqs)
    assert mine["episodes"] == 2
    assert mine[get_task(task).metric] == \
        pytest.approx(np.mean([m[key] for m in roll.episode_metrics]))
    env_return = np.mean([m["episode_return_mean"] for m in roll.episode_metrics])
    assert true_returns(task, seqs, cfg.goal_radius) == pytest.approx(env_return, rel=1e-3, abs=1e-3)
    assert episodes[0].poses.shape == (201, cfg.num_robots, 3)
