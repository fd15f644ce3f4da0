"""Physics: under random and adversarial commands nobody leaves the arena or passes through
a wall, a box or another robot, and the worst overlap stays below the documented bounds."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.constants import ROBOT_RADIUS
from epuck_sim.physics import penetrations
from epuck_sim.world import SwarmWorld

# Bounds documented in docs/simulator.md ("Overlap bound"); measured worst cases are lower.
MAX_WALL_OVERLAP = 0.012
MAX_ROBOT_OVERLAP = 0.015
MAX_BOX_OVERLAP = 0.010


def _adversarial_commands(world, k, rng):
    """Cycle through phases of 250 steps: random twists, everybody to the centre, into a
    corner, into the nearest wall, into the nearest box, spinning while pushing."""
    p = world.poses
    m, n = p.shape[:2]
    phase = (k // 250) % 6
    if phase == 0:
        return rng.uniform(-0.1, 0.4, (m, n)), rng.uniform(-5.0, 5.0, (m, n))
    if phase == 1:
        target = np.zeros((m, n, 2))
    elif phase == 2:
        target = np.full((m, n, 2), 1.49)
    elif phase == 3:
        target = np.where(np.abs(p[..., :2]) == np.abs(p[..., :2]).max(-1, keepdims=True),
                          np.sign(p[..., :2]) * 2.0, p[..., :2])
    elif phase == 4:
        rel = world.boxes[:, None, :, :] - p[:, :, None, :2]
        nearest = np.argmin(np.linalg.norm(rel, axis=-1), axis=-1)
        target = np.take_along_axis(world.boxes[:, None, :, :], nearest[..., None, None], axis=2)[:, :, 0]
    else:
        return np.full((m, n), 0.25), np.full((m, n), 3.14) * np.sign(rng.standard_normal((m, n)))
    bearing = np.arctan2(target[..., 1] - p[..., 1], target[..., 0] - p[..., 0])
    err = (bearing - p[..., 2] + np.pi) % (2 * np.pi) - np.pi
    return np.full((m, n), 0.25), np.clip(6.0 * err, -3.14, 3.14)


@pytest.mark.parametrize("num_robots, num_arenas", [(5, 4), (20, 1)])
def test_no_escape_no_tunnelling_bounded_overlap(num_robots, num_arenas):
    # find_threshold near 1 keeps boxes from being collected, so robots keep pushing on them
    cfg = SimConfig(num_robots=num_robots, num_boxes=8, find_threshold=0.999)
    world = SwarmWorld(cfg, num_arenas=num_arenas, seed=11)
    rng = np.random.default_rng(11)
    half = 0.5 * cfg.arena_size
    worst = {"wall": 0.0, "robot": 0.0, "box": 0.0}
    prev = world.poses.copy()
    for k in range(10_000):
        world.step(*_adversarial_commands(world, k, rng))
        p = world.poses
        assert np.isfinite(p).all()
        assert (np.abs(p[..., :2]) < half).all(), f"a robot left the arena at step {k}"
        # a step is at most v_max * dt = 16 mm plus contact pushes: never a jump across a body
        assert np.linalg.norm(p[..., :2] - prev[..., :2], axis=-1).max() < 0.05
        pen = penetrations(cfg, p, world.boxes, ~world.box_collected)
        for key in worst:
            worst[key] = max(worst[key], float(pen[key].max()))
        prev = p.copy()
    assert not world.box_collected.any()
    assert worst["wall"] < MAX_WALL_OVERLAP, worst
    assert worst["robot"] < MAX_ROBOT_OVERLAP, worst
    assert worst["box"] < MAX_BOX_OVERLAP, worst
    # an overlap below one robot radius cannot hide a pass-through between two steps of < 5 cm
    assert max(worst.values()) < ROBOT_RADIUS / 2


def test_robots_pushing_into_a_wall_stay_out():
    cfg = SimConfig(task="navigation", num_robots=3, goal_center=(-1.0, -1.0))
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    world.place(robot_poses=np.array([[[1.2, -0.5, 0.0], [1.2, 0.0, 0.1], [1.3, 0.5, -0.2]]]))
    for _ in range(300):
        world.step(0.25, 0.0)
    assert (world.poses[0, :, 0] + ROBOT_RADIUS <= 1.5 + MAX_WALL_OVERLAP).all()
    assert (world.poses[0, :, 0] + ROBOT_RADIUS > 1.5 - 0.005).all()    # and they do reach it


def test_head_on_robots_do_not_pass_through_each_other():
    cfg = SimConfig(task="navigation", num_robots=2, goal_center=(-1.0, -1.0))
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    world.place(robot_poses=np.array([[[-0.5, 0.0, 0.0], [0.5, 0.0, np.pi]]]))
    for _ in range(200):
        world.step(0.25, 0.0)
        assert world.poses[0, 0, 0] < world.poses[0, 1, 0]
    gap = world.poses[0, 1, 0] - world.poses[0, 0, 0]
    assert gap > 2 * ROBOT_RADIUS - MAX_ROBOT_OVERLAP


def test_arenas_are_independent():
    """Robots of different arenas never interact: the same layout in arena 0 evolves the
    same whatever arena 1 does."""
    cfg = SimConfig(task="navigation", num_robots=3)
    poses = np.array([[[0.0, 0.0, 0.0], [0.2, 0.0, np.pi], [1.3, 1.3, 0.7]]] * 2)
    runs = []
    for cmd1 in (0.0, 0.25):
        world = SwarmWorld(cfg, num_arenas=2, seed=0)
        world.place(robot_poses=poses)
        for _ in range(100):
            world.step(np.array([[0.2] * 3, [cmd1] * 3]), np.array([[0.5] * 3, [2.0] * 3]))
        runs.append(world.poses[0].copy())
    np.testing.assert_allclose(runs[0], runs[1], atol=1e-9)
