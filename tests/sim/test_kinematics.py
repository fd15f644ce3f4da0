"""Command mapping and the simulated robot's response to (v, omega)."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.constants import AXLE_LENGTH, OMEGA_MAX, V_MAX
from epuck_sim.kinematics import clip_twist, twist_to_wheels, wheels_to_twist
from epuck_sim.world import SwarmWorld


def test_wheels_to_twist_mapping_and_limits():
    v, w = wheels_to_twist(np.array([[1.0, 1.0], [0.5, 0.5], [-1.0, 1.0], [0.2, 0.4], [-1.0, -1.0], [3.0, 9.0]]))
    np.testing.assert_allclose(v, [0.25, 0.125, 0.0, 0.075, 0.0, 0.25])
    np.testing.assert_allclose(w, [0.0, 0.0, OMEGA_MAX, 0.05 / AXLE_LENGTH, 0.0, 0.0])


def test_non_finite_actions_stop():
    v, w = wheels_to_twist(np.array([[np.nan, 1.0], [1.0, np.inf], [-np.inf, 0.0], [1.0, 1.0]]))
    np.testing.assert_array_equal(v, [0.0, 0.0, 0.0, 0.25])
    np.testing.assert_array_equal(w, [0.0, 0.0, 0.0, 0.0])
    v, w = clip_twist([np.nan, 0.1, 2.0, -1.0], [1.0, np.inf, -9.0, 1.0])
    np.testing.assert_array_equal(v, [0.0, 0.0, V_MAX, 0.0])
    np.testing.assert_array_equal(w, [0.0, 0.0, -OMEGA_MAX, 1.0])


def test_wheels_to_twist_rejects_wrong_shape():
    with pytest.raises(ValueError, match="last axis of size 2"):
        wheels_to_twist(np.zeros((4, 3)))


def test_twist_to_wheels_inverts_within_limits():
    a = twist_to_wheels(np.array([0.1, 0.2]), np.array([1.0, -0.5]))
    v, w = wheels_to_twist(a)
    np.testing.assert_allclose(v, [0.1, 0.2])
    np.testing.assert_allclose(w, [1.0, -0.5])


def _single_robot(pose):
    cfg = SimConfig(task="navigation", num_robots=1, goal_center=(1.2, 1.2), goal_radius=0.1)
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    world.place(robot_poses=np.array([[pose]], dtype=float))
    return world


@pytest.mark.parametrize("v", [0.05, 0.15, 0.25])
def test_driving_straight_covers_v_t(v):
    world = _single_robot((-1.2, 0.0, 0.0))
    steps = 50                                       # 3.2 s
    for _ in range(steps):
        world.step(v, 0.0)
    t = steps * world.cfg.control_period
    dist = world.poses[0, 0, 0] + 1.2
    assert abs(dist - v * t) <= 0.02 * v * t + 0.005          # 2 % plus the spin-up lag
    assert abs(world.poses[0, 0, 1]) < 1e-6 and abs(world.poses[0, 0, 2]) < 1e-6


@pytest.mark.parametrize("w", [-3.0, -0.5, 1.0, 3.14])
def test_turning_in_place_turns_w_t(w):
    world = _single_robot((0.0, 0.0, 0.3))
    steps = 30                                       # 1.92 s
    yaw = [world.poses[0, 0, 2]]
    for _ in range(steps):
        world.step(0.0, w)
        yaw.append(world.poses[0, 0, 2])
    turned = np.unwrap(np.asarray(yaw))[-1] - yaw[0]
    t = steps * world.cfg.control_period
    assert abs(turned - w * t) <= 0.02 * abs(w * t) + 0.02
    assert np.hypot(world.poses[0, 0, 0], world.poses[0, 0, 1]) < 1e-6


def test_commands_beyond_limits_are_clipped():
    world = _single_robot((-1.0, 0.0, 0.0))
    for _ in range(40):
        world.step(5.0, 0.0)
    assert abs((world.poses[0, 0, 0] + 1.0) - V_MAX * 40 * 0.064) < 0.01
    start = world.poses.copy()
    for _ in range(20):
        world.step(-1.0, 0.0)               # no reverse: stops
    assert world.poses[0, 0, 0] >= start[0, 0, 0] - 1e-9
    world = _single_robot((0.0, 0.0, 0.0))
    yaw = [0.0]
    for _ in range(10):
        world.step(0.0, 100.0)
        yaw.append(world.poses[0, 0, 2])
    assert np.unwrap(yaw)[-1] <= OMEGA_MAX * 10 * 0.064 + 1e-6


def test_non_finite_command_stops_robot_without_corrupting_state():
    world = _single_robot((0.0, 0.0, 0.0))
    for _ in range(10):
        world.step(0.2, 0.0)
    for bad in (np.nan, np.inf, -np.inf):
        world.step(bad, 1.0)
        world.step(0.1, bad)
    for _ in range(5):
        world.step(np.nan, np.nan)
    before = world.poses.copy()
    world.step(np.nan, 0.0)
    assert np.isfinite(world.poses).all() and np.isfinite(world.rewards).all()
    assert np.hypot(*(world.poses[0, 0, :2] - before[0, 0, :2])) < 1e-9
    world.step(0.2, 0.0)                     # and it still drives afterwards
    assert world.poses[0, 0, 0] > before[0, 0, 0]


def test_step_rejects_wrong_command_shape():
    world = SwarmWorld(SimConfig(num_robots=3), num_arenas=2, seed=0)
    with pytest.raises(ValueError, match="v must broadcast"):
        world.step(np.zeros((2, 4)), 0.0)
    world.step(np.zeros(3), np.zeros((2, 3)))     # broadcasting is fine


def test_arc_has_radius_v_over_w():
    world = _single_robot((0.0, 0.0, 0.0))
    pts = []
    for _ in range(200):                              # two full circles of radius 0.2 m
        world.step(0.2, 1.0)
        pts.append(world.poses[0, 0, :2].copy())
    r = np.linalg.norm(np.asarray(pts) - np.array([0.0, 0.2]), axis=1)
    assert np.abs(r - 0.2).max() < 0.01                # centre offset by the spin-up only
