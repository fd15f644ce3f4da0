"""Hand-made rewards and task flags (Eqs. 1-4 of DESIGN.md section 4) on hand-computed cases."""
import math

import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.tasks import (navigation_reward, navigation_reward_from_features, navigation_state,
                             resolve_finds, searching_reward, searching_reward_from_features,
                             RewardParams, get_task, wrap_angle)
from epuck_sim.world import SwarmWorld


def test_searching_reward_hand_computed():
    # ((0.5 - 0.2) + (0.1 - 0.3)) / 2 = 0.05 ; with a find + 1.1
    assert searching_reward(0.2, 0.5, 0.3, 0.1, False) == pytest.approx(0.05)
    assert searching_reward(0.2, 0.5, 0.3, 0.1, True) == pytest.approx(1.15)
    r = searching_reward(np.array([0.0, 1.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0]),
                         np.array([1.0, 0.0]), np.array([True, False]))
    np.testing.assert_allclose(r, [2.1, -1.0])


def test_navigation_reward_hand_computed():
    # 1.0 -> 0.9 m, outside P, facing it: 0.1 + 0 + 1/1000
    assert navigation_reward(1.0, 0.9, 0.0, 0.25) == pytest.approx(0.101)
    # inside P, moving away slightly, facing away: -0.01 + 0.1 - 0.001
    assert navigation_reward(0.20, 0.21, math.pi, 0.25) == pytest.approx(0.089)
    # exactly on the radius is outside (D < radius)
    assert navigation_reward(0.25, 0.25, math.pi / 2, 0.25) == pytest.approx(0.0, abs=1e-12)


def test_navigation_state_geometry():
    goal = (1.0, 1.0)
    d, th = navigation_state(np.array([[0.0, 0.0, math.pi / 4], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]]), goal)
    np.testing.assert_allclose(d, [math.sqrt(2), 1.0, 1.0])
    np.testing.assert_allclose(th, [0.0, -math.pi / 2, math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(wrap_angle([3 * math.pi / 2, -3 * math.pi / 2, 0.1]), [-math.pi / 2, math.pi / 2, 0.1])


def test_true_reward_of_irl_features():
    feats = np.array([[0.2, 0.5, 0.3, 0.1, 0.0], [0.2, 0.5, 0.3, 0.1, 1.0]])
    np.testing.assert_allclose(searching_reward_from_features(feats), [0.05, 1.15])
    raw = np.column_stack([4095 * (1 - feats[:, :4]), feats[:, 4]])
    np.testing.assert_allclose(searching_reward_from_features(raw, units="raw"), [0.05, 1.15])
    nav = np.array([[1.0, 0.9, 0.3, 0.0, 0.0], [0.20, 0.21, 3.0, math.pi, 1.0]])
    np.testing.assert_allclose(navigation_reward_from_features(nav, goal_radius=0.25), [0.101, 0.089])
    np.testing.assert_allclose(get_task("navigation").true_reward_from_features(nav, RewardParams()),
                               [0.101, 0.089])
    with pytest.raises(ValueError, match="size 5"):
        searching_reward_from_features(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="units"):
        searching_reward_from_features(feats, units="lux")


def test_resolve_finds_credits_each_box_once():
    # 1 arena, 3 robots, 2 boxes; robots 0 and 2 both see box 1 close and bright; robot 1 is dim
    bright = np.array([[[0.9, 0.5], [0.3, 0.2], [0.95, 0.95]]])
    contrib = np.zeros((1, 3, 2, 2))
    contrib[0, 0, 0] = [0.1, 5.0]
    contrib[0, 2, :] = [0.2, 6.0]
    contrib[0, 1, :] = [3.0, 0.0]
    d2 = np.full((1, 3, 2, 2), 0.05 ** 2)
    found, collected = resolve_finds(bright, contrib, d2, np.array([[True, True]]), 0.8, 0.15)
    np.testing.assert_array_equal(found, [[True, False, False]])
    np.testing.assert_array_equal(collected, [[False, True]])
    # an already collected box cannot be found again; too far away is not a find either
    contrib[0, [0, 2], :, 0] = 0.0
    found, collected = resolve_finds(bright, contrib, d2, np.array([[True, False]]), 0.8, 0.15)
    assert not found.any() and not collected.any()
    found, _ = resolve_finds(bright, contrib, np.full((1, 3, 2, 2), 0.5), np.array([[True, True]]), 0.8, 0.15)
    assert not found.any()


def _facing_box_world(distance=0.25):
    cfg = SimConfig(num_robots=1, num_boxes=2)
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    world.place(robot_poses=np.array([[[0.0, 0.0, 0.0]]]), boxes=np.array([[[distance, 0.0], [-1.2, -1.2]]]))
    return world


def test_world_searching_reward_flag_and_single_collection():
    world = _facing_box_world()
    found_steps = []
    for k in range(1, 45):                         # 0.28 m at 0.1 m/s
        b_prev = world.brightness.copy()
        world.step(0.1, 0.0)
        b = world.brightness
        expected = ((b[0, 0, 0] - b_prev[0, 0, 0]) + (b[0, 0, 7] - b_prev[0, 0, 7])) / 2
        if world.flags[0, 0]:
            found_steps.append(k)
            expected += 1.1
            assert max(b[0, 0, 0], b[0, 0, 7]) > world.cfg.find_threshold
        assert world.rewards[0, 0] == pytest.approx(expected, abs=1e-12)
    assert len(found_steps) == 1                       # found once, never again
    assert world.box_collected[0].tolist() == [True, False]
    assert world.physics.box_enabled()[0].tolist() == [False, True]
    assert world.box_collect_step[0, 0] == found_steps[0]
    m = world.episode_metrics()[0]
    assert m["boxes_collected"] == 1
    assert m["collect_times_s"] == [pytest.approx(found_steps[0] * 0.064)]
    assert m["time_all_collected_s"] is None
    assert m["episode_return"][0] == pytest.approx(world.episode_returns[0, 0])
    # the collected box is dark and gone from physics: the robot drives through its place
    assert world.brightness[0, 0, 0] < 0.05
    assert world.poses[0, 0, 0] > 0.25 - 0.025 - 0.037 + 0.02


def test_find_happens_only_close_to_the_box():
    world = _facing_box_world(distance=0.6)
    while not world.flags[0, 0]:
        world.step(0.1, 0.0)
        assert world.step_count < 100
    front = world.poses[0, 0, 0] + 0.037
    assert 0.6 - front < 0.1


def test_world_navigation_reward_and_flag():
    cfg = SimConfig(task="navigation", num_robots=2, goal_center=(0.5, 0.0), goal_radius=0.25)
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    world.place(robot_poses=np.array([[[-0.5, 0.0, 0.0], [0.5, 1.0, 0.0]]]))
    d0 = world.nav_distance.copy()
    np.testing.assert_allclose(d0, [[1.0, 1.0]])
    np.testing.assert_allclose(world.observations[0], [[1.0, 0.0], [1.0, math.pi / 2]], atol=1e-6)
    inside_seen = False
    for _ in range(90):                            # 1.44 m: through P and out again
        d_prev = world.nav_distance.copy()
        world.step(np.array([[0.25, 0.0]]), 0.0)
        d, th = navigation_state(world.poses, cfg.goal_center)
        expected = (d_prev - d) + 0.1 * (d < 0.25) + np.cos(th) / 1000
        np.testing.assert_allclose(world.rewards, expected, atol=1e-12)
        np.testing.assert_array_equal(world.flags, d < 0.25)
        inside_seen |= bool(world.flags[0, 0])
    assert inside_seen
    m = world.episode_metrics()[0]
    assert m["time_to_first_reach_s"][0] is not None and m["time_to_first_reach_s"][1] is None
    assert m["path_length_m"][0] == pytest.approx(0.25 * 90 * 0.064, rel=0.03)
    assert m["fraction_in_goal_at_end"] == 0.0          # robot 0 drove through and out of P


def test_first_reward_uses_reset_state_as_t_minus_1():
    cfg = SimConfig(task="navigation", num_robots=1, goal_center=(0.5, 0.0))
    world = SwarmWorld(cfg, num_arenas=1, seed=1)
    d0 = world.nav_distance.copy()
    world.step(0.0, 0.0)                           # standing still: only the heading term
    np.testing.assert_allclose(world.rewards, np.cos(world.nav_theta) / 1000, atol=1e-12)
    np.testing.assert_allclose(world.nav_distance, d0, atol=1e-12)


def test_a_light_seeker_collects_the_boxes():
    """The calibration gives a usable gradient: turning towards the brighter side and
    driving on collects (nearly) every box of every arena within one episode."""
    world = SwarmWorld(SimConfig(), num_arenas=4, seed=0)
    rng = np.random.default_rng(0)
    while not world.done:
        b = world.brightness
        left, right, back = b[..., 5:8].sum(-1), b[..., 0:3].sum(-1), b[..., 3:5].sum(-1)
        total = b.sum(-1)
        w = np.clip(20 * (left - right) / (total + 1e-3), -3.14, 3.14)
        w = np.where(back > left + right, 3.0, w)
        w = np.where(total < 0.02, rng.uniform(-1, 1, w.shape), w)
        world.step(0.2, w)
    metrics = world.episode_metrics()
    assert all(m["boxes_collected"] >= 9 for m in metrics), [m["boxes_collected"] for m in metrics]
    assert all(m["episode_return_mean"] > 1.0 for m in metrics)
    random_world = SwarmWorld(SimConfig(), num_arenas=4, seed=0)
    while not random_world.done:
        random_world.step(rng.uniform(0, 0.25, (4, 5)), rng.uniform(-3.14, 3.14, (4, 5)))
    assert sum(m["boxes_collected"] for m in random_world.episode_metrics()) < sum(
        m["boxes_collected"] for m in metrics)
