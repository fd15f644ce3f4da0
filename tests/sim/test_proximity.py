"""Proximity ranges (epuck_sim.proximity) against the pymunk geometry of epuck_sim.physics."""
from __future__ import annotations

import math

import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.constants import ROBOT_RADIUS, SENSOR_HEADINGS
from epuck_sim.physics import SwarmPhysics
from epuck_sim.proximity import (INFRARED_TABLE, NO_ECHO_RANGE, PS_FRAME_RADIUS, PS_MAX_RANGE, PS_MIN_RANGE,
                                 intensity_to_range, proximity_ranges, sensor_rays)

H = 1.5  # half the default arena


def _cfg(num_robots: int, num_boxes: int = 0) -> SimConfig:
    return SimConfig(task="searching" if num_boxes else "navigation", num_robots=num_robots,
                     num_boxes=num_boxes)


def _pymunk_ranges(cfg: SimConfig, poses: np.ndarray, boxes: np.ndarray | None) -> np.ndarray:
    """First hit along every sensor ray by pymunk segment queries on the simulator's own space."""
    phys = SwarmPhysics(cfg, num_arenas=1)
    phys.place_robots(0, poses)
    if boxes is not None:
        phys.set_boxes(0, boxes)
    phys.space.step(1e-9)           # let the spatial index see the moved bodies
    o, u = sensor_rays(poses)
    out = np.full(o.shape[:2], NO_ECHO_RANGE)
    for n in range(poses.shape[0]):
        own = phys.robot_bodies[n]
        for s in range(o.shape[1]):
            a = o[n, s]
            b = a + NO_ECHO_RANGE * u[n, s]
            hits = [q for q in phys.space.segment_query(tuple(a), tuple(b), 0.0, _all_filter())
                    if q.shape.body is not own]
            if hits:
                out[n, s] = min(out[n, s], min(q.alpha for q in hits) * NO_ECHO_RANGE)
    return out


def _all_filter():
    import pymunk
    return pymunk.ShapeFilter()


def test_driver_constants() -> None:
    assert (PS_MIN_RANGE, PS_MAX_RANGE) == (0.009, 0.025)
    # the table maps its own points back, and no echo is past max_range
    for d, i in INFRARED_TABLE:
        assert intensity_to_range(i) == pytest.approx(d, abs=1e-6)
    assert intensity_to_range(0.0) == pytest.approx(NO_ECHO_RANGE)
    assert 0.08 < NO_ECHO_RANGE < 0.083 and NO_ECHO_RANGE > PS_MAX_RANGE


def test_facing_a_wall_at_known_distance() -> None:
    gap = 0.02                                    # shell to wall along the forward axis
    poses = np.array([[H - ROBOT_RADIUS - gap, 0.0, 0.0]])
    r = proximity_ranges(poses, None, None, 3.0, 0.05)[0]
    x0 = poses[0, 0] + PS_FRAME_RADIUS * np.cos(SENSOR_HEADINGS)
    expected = np.where(np.cos(SENSOR_HEADINGS) > 0, (H - x0) / np.maximum(np.cos(SENSOR_HEADINGS), 1e-9), np.inf)
    expected = np.minimum(expected, NO_ECHO_RANGE)
    np.testing.assert_allclose(r, expected, atol=1e-9)
    # ps0 and ps7 (+-17 deg) see the wall within the driver's valid interval, the rear ones nothing
    assert PS_MIN_RANGE < r[0] < PS_MAX_RANGE and r[0] == pytest.approx(r[7])
    assert r[3] == r[4] == NO_ECHO_RANGE
    np.testing.assert_allclose(r, _pymunk_ranges(_cfg(1), poses, None)[0], atol=2e-6)


def test_box_and_robot_ahead() -> None:
    cfg = _cfg(2, num_boxes=1)
    # robot 0 faces a box 0.015 m ahead of its shell; robot 1 faces robot 0's back
    box = np.array([[0.0 + ROBOT_RADIUS + 0.015 + 0.025, 0.0]])
    poses = np.array([[0.0, 0.0, 0.0], [-2 * ROBOT_RADIUS - 0.012, 0.0, 0.0]])
    r = proximity_ranges(poses[None], box[None], np.ones((1, 1), bool), 3.0, cfg.box_size)[0]
    # ps0 at -17 deg reaches the box face x = 0.052 from the shell point
    o, u = sensor_rays(poses)
    assert r[0, 0] == pytest.approx((0.052 - o[0, 0, 0]) / u[0, 0, 0], abs=1e-9)
    assert r[1, 0] < PS_MAX_RANGE and r[1, 7] == pytest.approx(r[1, 0])      # the robot ahead
    np.testing.assert_allclose(r, _pymunk_ranges(cfg, poses, box), atol=2e-6)
    # a collected box is gone
    gone = proximity_ranges(poses[None], box[None], np.zeros((1, 1), bool), 3.0, cfg.box_size)[0]
    assert gone[0, 0] == NO_ECHO_RANGE and gone[1, 0] == r[1, 0]


def test_out_of_range_is_the_drivers_no_echo_value() -> None:
    r = proximity_ranges(np.array([[0.0, 0.0, 0.3]]), None, None, 3.0, 0.05)
    assert r.shape == (1, 8) and np.all(r == NO_ECHO_RANGE)


def test_overlapping_robots_read_zero() -> None:
    poses = np.array([[0.0, 0.0, 0.0], [ROBOT_RADIUS + 0.01, 0.0, math.pi]])
    r = proximity_ranges(poses, None, None, 3.0, 0.05)
    assert r[0, 0] == r[0, 7] == r[1, 0] == r[1, 7] == 0.0
    assert r[0, 3] == NO_ECHO_RANGE


@pytest.mark.parametrize("seed", range(6))
def test_random_crowded_scenes_match_pymunk(seed: int) -> None:
    """Robots and boxes packed near a corner, so most rays hit something; every range equals
    pymunk's first segment-query hit."""
    rng = np.random.default_rng(seed)
    cfg = _cfg(6, num_boxes=4)
    while True:
        xy = rng.uniform(H - 0.3, H - ROBOT_RADIUS - 0.002, size=(6, 2))
        bx = rng.uniform(H - 0.3, H - 0.03, size=(4, 2))
        d = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(6)
        gap = np.abs(xy[:, None] - bx[None]).max(axis=-1)
        if d.min() > 2 * ROBOT_RADIUS + 0.002 and gap.min() > ROBOT_RADIUS + 0.025 + 0.002:
            break
    poses = np.column_stack([xy, rng.uniform(-math.pi, math.pi, 6)])
    r = proximity_ranges(poses[None], bx[None], np.ones((1, 4), bool), cfg.arena_size, cfg.box_size)[0]
    assert (r < NO_ECHO_RANGE).mean() > 0.2        # the scene really is crowded
    np.testing.assert_allclose(r, _pymunk_ranges(cfg, poses, bx), atol=2e-6)


def test_batched_arenas_equal_one_by_one() -> None:
    rng = np.random.default_rng(1)
    poses = np.concatenate([rng.uniform(-1, 1, (3, 4, 2)), rng.uniform(-3, 3, (3, 4, 1))], axis=-1)
    boxes = rng.uniform(-1, 1, (3, 2, 2))
    present = rng.random((3, 2)) > 0.3
    batch = proximity_ranges(poses, boxes, present, 3.0, 0.05)
    for m in range(3):
        np.testing.assert_array_equal(batch[m], proximity_ranges(poses[m], boxes[m], present[m], 3.0, 0.05))
