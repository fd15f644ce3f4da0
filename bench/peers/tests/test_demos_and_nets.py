"""Demonstrations -> imitation trajectories; state-only reward nets; settings validation."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch as th

from epuck_sim.config import SimConfig
from epuck_sim.kinematics import twist_to_wheels
from epuck_sim.vec_env import BatchedSwarmEnv
from irl_trainer.data.types import Trajectory
from policy_node.irl_features import features_from_obs, normalise_obs
from peers.adversarial import AdversarialSettings, PPOSettings
from peers.demos import DemoError, hold_missing, load_peer_demos, trajectory_to_imitation
from peers.reward_nets import StateRewardNet, airl_reward_net, normalised_pair

REPO = Path(__file__).resolve().parents[3]


def _traj(task: str, cmd: np.ndarray | None, t: int = 6) -> Trajectory:
    dim = 8 if task == "searching" else 2
    obs = np.random.default_rng(1).uniform(0.0, 1.0, size=(t, dim))
    return Trajectory.from_observations(task, obs, np.zeros(t, bool), cmd=cmd)


def test_trajectory_conversion_actions_are_the_recorded_commands():
    cmd = np.column_stack([np.linspace(0.0, 0.2, 6), np.linspace(-1.0, 1.0, 6)])
    out, held = trajectory_to_imitation(_traj("searching", cmd))
    assert held == 0 and out.obs.shape == (6, 8) and out.acts.shape == (5, 2) and not out.terminal
    np.testing.assert_allclose(out.acts, twist_to_wheels(cmd[:5, 0], cmd[:5, 1]), rtol=1e-6)


def test_missing_commands_are_held_and_counted():
    cmd = np.array([[np.nan, np.nan], [0.1, 0.5], [np.nan, np.nan], [0.2, -0.5], [0.0, 0.0], [0.1, 0.1]])
    filled, held = hold_missing(cmd)
    assert held == 2
    np.testing.assert_array_equal(filled[:4], [[0.1, 0.5], [0.1, 0.5], [0.1, 0.5], [0.2, -0.5]])
    with pytest.raises(DemoError, match="no command at all"):
        hold_missing(np.full((3, 2), np.nan))
    with pytest.raises(DemoError, match="recorded no cmd_vel"):
        trajectory_to_imitation(_traj("navigation", None))
    with pytest.raises(DemoError, match="AIRL needs"):
        trajectory_to_imitation(_traj("navigation", np.full((6, 2), np.nan)))


def test_shipped_bag_becomes_imitation_trajectories():
    bag = REPO / "recordings" / "demos" / "navigation_expert" / "seed_0"
    demos = load_peer_demos([bag], "navigation")
    assert len(demos.trajectories) == len(demos.expert.sequences) == 5
    for ours, theirs in zip(demos.expert.sequences, demos.trajectories):
        np.testing.assert_allclose(theirs.obs, ours.observations, rtol=1e-6)
        assert len(theirs.acts) == len(ours) - 1
    assert demos.transitions == sum(len(s) - 1 for s in demos.expert.sequences)
    assert 0 <= demos.held_actions < demos.transitions
    assert demos.arena.sim_config().task == "navigation"


@pytest.mark.parametrize("task", ["navigation", "searching"])
def test_normalised_pair_is_the_projects_phi(task):
    dim = 8 if task == "searching" else 2
    obs = np.random.default_rng(2).uniform(-4.0, 4.0, size=(50, dim)).astype(np.float32)
    got = normalised_pair(task, th.as_tensor(obs)).numpy()
    np.testing.assert_allclose(got, normalise_obs(task, obs), atol=1e-6)


@pytest.mark.parametrize("task", ["navigation", "searching"])
def test_state_reward_on_observations_equals_it_on_feature_rows(task):
    """What the discriminator saw in training is what EPIC scores (the arriving state's pair)."""
    env = BatchedSwarmEnv(SimConfig(task=task, num_robots=3), num_arenas=1, seed=0)
    prev = env.reset()
    obs, _r, flags, _d, _i = env.step(np.random.default_rng(0).uniform(-1, 1, (3, 2)))
    venv_space = __import__("gymnasium").spaces.Box(env.obs_low, env.obs_high, dtype=np.float32)
    net = StateRewardNet(venv_space, __import__("gymnasium").spaces.Box(-1, 1, (2,)), task)
    with th.no_grad():
        direct = net(th.as_tensor(prev), th.zeros(3, 2), th.as_tensor(obs), th.zeros(3)).numpy()
    rows = features_from_obs(task, prev, obs, flags, "continuous")
    np.testing.assert_allclose(net.feature_reward(rows), direct, rtol=1e-5, atol=1e-6)
    # state-only: neither the action nor the from-state changes it
    with th.no_grad():
        other = net(th.as_tensor(obs), th.ones(3, 2), th.as_tensor(obs), th.ones(3)).numpy()
    np.testing.assert_allclose(other, direct, rtol=1e-6)


def test_airl_net_is_g_plus_potential_shaping():
    import gymnasium
    space = gymnasium.spaces.Box(np.array([0.0, -math.pi], np.float32), np.array([4.3, math.pi], np.float32))
    net = airl_reward_net(space, gymnasium.spaces.Box(-1, 1, (2,)), "navigation", gamma=0.9)
    assert isinstance(net.base, StateRewardNet)
    s, s2 = th.tensor([[1.0, 0.2], [2.0, -1.0]]), th.tensor([[0.9, 0.1], [2.1, -0.8]])
    done = th.tensor([0.0, 1.0])
    with th.no_grad():
        f = net(s, th.zeros(2, 2), s2, done)
        g = net.base(s, th.zeros(2, 2), s2, done)
        h, h2 = net.potential(s).flatten(), net.potential(s2).flatten()
    np.testing.assert_allclose(f.numpy(), (g + 0.9 * (1 - done) * h2 - h).numpy(), rtol=1e-5, atol=1e-6)


def test_settings_are_validated():
    with pytest.raises(ValueError, match="algo must be one of"):
        AdversarialSettings(algo="bc")
    with pytest.raises(ValueError, match="total_robot_steps"):
        AdversarialSettings(algo="gail", total_robot_steps=0)
    with pytest.raises(ValueError, match="n_epochs"):
        PPOSettings(n_epochs=0)
    assert AdversarialSettings(algo="gail").disc_updates == 8
    assert AdversarialSettings(algo="airl").disc_updates == 16
    assert AdversarialSettings(algo="airl", n_disc_updates_per_round=3).to_dict()["n_disc_updates_per_round"] == 3
