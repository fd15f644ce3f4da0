"""Behaviour cloning and its (observation, action) pairs.

The pairs must line up in time: the shipped expert bags were driven by the shipped expert
actor with deterministic actions, so the actor applied to each bag observation must give
the command recorded for that very step, and not the one of the step before or after.
"""
from pathlib import Path

import numpy as np
import pytest

from epuck_sim.kinematics import twist_to_wheels, wheels_to_twist
from irl_trainer.algorithm.bc import BCConfig, split_by_trajectory, train_bc
from irl_trainer.data.loader import load_demonstrations
from irl_trainer.data.transitions import Transitions, transitions_from_trajectories
from irl_trainer.data.types import Trajectory
from policy_node.actor import load_actor

REPO = Path(__file__).resolve().parents[2]


def _shipped(task: str):
    bag = REPO / "recordings" / "demos" / f"{task}_expert" / "seed_0"
    demos = load_demonstrations([bag], task)
    return demos.trajectories, load_actor(REPO / "recordings" / "experts" / task)


@pytest.mark.parametrize("task", ["searching", "navigation"])
def test_pairs_line_up_with_the_observations_they_answer(task):
    trajectories, expert = _shipped(task)
    pairs = transitions_from_trajectories(trajectories)
    # every step of every robot has its command (801 per robot: reset state + 800 steps)
    assert pairs.missing == 0 and pairs.without_cmd == 0
    assert len(pairs) == sum(len(t) for t in trajectories)
    assert pairs.obs_dim == (8 if task == "searching" else 2)
    replay = np.stack(wheels_to_twist(expert.act(pairs.obs)), axis=1)
    recorded = np.stack(wheels_to_twist(pairs.acts), axis=1)
    # the same step: equal up to float32 rounding
    np.testing.assert_allclose(recorded, replay, atol=1e-4)
    # one step early or late: clearly different (the command changes from step to step)
    for shift in (1, -1):
        same_traj = pairs.trajectory[1:] == pairs.trajectory[:-1]
        a = replay[1:] if shift == 1 else replay[:-1]
        b = recorded[:-1] if shift == 1 else recorded[1:]
        gap = np.abs(a - b)[same_traj, 1].mean()
        assert gap > 0.02, (shift, gap)


def test_recorded_twists_map_to_actions_that_reproduce_them():
    trajectories, _ = _shipped("navigation")
    pairs = transitions_from_trajectories(trajectories)
    cmd = np.concatenate([t.cmd for t in trajectories])
    assert np.abs(pairs.acts).max() <= 1.0
    np.testing.assert_allclose(np.stack(wheels_to_twist(pairs.acts), axis=1), cmd, atol=1e-6)


def _traj(obs, cmd, robot=0, bag="b"):
    return Trajectory.from_observations("navigation", obs, np.zeros(len(obs), bool), robot=robot,
                                        cmd=cmd, bag=bag)


def test_steps_without_command_are_left_out_and_counted():
    obs = np.array([[1.0, 0.1], [0.9, 0.2], [0.8, 0.3]])
    cmd = np.array([[0.1, 0.0], [np.nan, np.nan], [0.2, 1.0]])
    pairs = transitions_from_trajectories([_traj(obs, cmd), _traj(obs, None, robot=1)])
    assert pairs.missing == 1 and pairs.without_cmd == 1
    assert pairs.step.tolist() == [0, 2] and pairs.trajectory.tolist() == [0, 0]
    np.testing.assert_allclose(pairs.obs, obs[[0, 2]])
    np.testing.assert_allclose(pairs.acts, twist_to_wheels(cmd[[0, 2], 0], cmd[[0, 2], 1]))


def test_bags_without_commands_are_refused_by_name():
    obs = np.array([[1.0, 0.1], [0.9, 0.2]])
    with pytest.raises(ValueError, match="no recorded commands.*my_bag"):
        transitions_from_trajectories([_traj(obs, None, bag="my_bag")])


def _known_mapping(n: int, seed: int):
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1.0, 1.0, size=(n, 2)).astype(np.float32)
    acts = np.stack([0.6 * obs[:, 0] - 0.3 * obs[:, 1], np.tanh(0.2 + 0.5 * obs[:, 1] * obs[:, 0])],
                    axis=1).astype(np.float32)
    traj = np.repeat(np.arange(n // 100), 100)
    return Transitions("navigation", obs, acts, traj, np.tile(np.arange(100), n // 100))


def test_bc_learns_a_known_mapping_and_saves_a_policy_node_actor(tmp_path):
    data = _known_mapping(4000, 0)
    policy, info = train_bc(data, BCConfig(epochs=60, max_steps=3000, seed=1))
    assert info["mse_start"]["train"] > 0.05
    assert info["mse_end"]["holdout"] < 2e-3, info
    assert info["holdout_pairs"] == 400 and info["train_pairs"] == 3600
    test = _known_mapping(1000, 7)
    np.testing.assert_allclose(policy.act(test.obs), test.acts, atol=0.1)
    assert np.abs(policy.act(test.obs) - test.acts).mean() < 0.02
    # the same network as PPO's actor: loadable by policy_node and equal outputs
    path = policy.save(tmp_path / "actor.safetensors")
    again = load_actor(path)
    assert again.task == "navigation" and again.obs_dim == 2
    np.testing.assert_allclose(again.act(test.obs), policy.act(test.obs), atol=1e-6)
    assert again.action_std == pytest.approx(info["action_std"])


def test_holdout_keeps_whole_trajectories_apart():
    data = _known_mapping(2000, 3)
    train, hold = split_by_trajectory(data, 0.25, 0)
    assert set(data.trajectory[train]).isdisjoint(set(data.trajectory[hold]))
    assert len(set(data.trajectory[hold])) == 5 and len(train) + len(hold) == 2000


@pytest.mark.parametrize("field, value", [("epochs", 0), ("lr", -1.0), ("holdout_fraction", 1.0)])
def test_bc_config_names_a_bad_field(field, value):
    with pytest.raises(ValueError, match=f"BCConfig.{field}"):
        BCConfig(**{field: value})


def test_bc_refuses_actions_outside_the_wheel_range():
    data = _known_mapping(200, 0)
    bad = Transitions("navigation", data.obs, data.acts * 3.0, data.trajectory, data.step)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        train_bc(bad, BCConfig(max_steps=1))
