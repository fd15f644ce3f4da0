"""The E-puck's eight infrared proximity sensors ps0..ps7, as ranges from the arena geometry.

What the real epuck_ros2 driver (cyberbotics, ``epuck_ros2_driver/src/driver.cpp``) reports,
and so what this module reproduces: per sensor a ``sensor_msgs/Range`` of radiation type
INFRARED, field of view 15 deg, ``min_range`` 0.009 m and ``max_range`` 0.025 m, whose
``range`` is the reflected intensity turned into metres through the driver's calibration table
(intensity 4095 at 0 m down to 120 at 0.05 m, linear in between and extrapolated past the
ends). The driver neither clamps nor marks an out-of-range reading: with no echo (intensity 0)
it reports the table's extrapolation, :data:`NO_ECHO_RANGE` (about 0.082 m), above
``max_range``, so a consumer discards it as Range.msg says ("values > range_max should be
discarded"). The simulated sensor therefore reports the distance to the first surface along
its axis (walls, other robots, boxes present in the arena), capped at :data:`NO_ECHO_RANGE`:
within the table's 0..0.05 m that is the distance the driver would compute from an exact
reading, and beyond it what the driver reports when nothing reflects.

Geometry: the ray of sensor i starts on the robot's shell (radius ROBOT_RADIUS) at heading
``SENSOR_HEADINGS[i]`` (the same directions as the light sensors, DESIGN.md section 3) and
points outward; the ``ps<i>`` frame sits there. Walls are the arena's inner faces, robots are
discs of ROBOT_RADIUS, boxes axis-aligned squares of ``box_size`` (the pymunk shapes of
:mod:`epuck_sim.physics`; tests compare against pymunk segment queries). One ray per sensor:
the 15 deg cone of the real sensor is not integrated. Pure numpy over (..., N robots, 8
sensors), no Python loop per robot.
"""
from __future__ import annotations

import math

import numpy as np

from .constants import ROBOT_RADIUS, SENSOR_HEADINGS

NUM_PROXIMITY_SENSORS: int = 8
PS_MIN_RANGE: float = 0.009
"""``min_range`` of the driver's ps<i> Range messages (m)."""
PS_MAX_RANGE: float = 0.025
"""``max_range`` of the driver's ps<i> Range messages (m)."""
PS_FIELD_OF_VIEW: float = math.radians(15.0)
"""``field_of_view`` of the driver's ps<i> Range messages (rad)."""
PS_RADIATION_INFRARED: int = 1
"""sensor_msgs/Range INFRARED."""
PS_FRAME_RADIUS: float = ROBOT_RADIUS
"""Distance of the ps<i> frames (the rays' origins) from the robot centre (m): on the shell."""

# The driver's calibration table, (distance m, intensity): intensity falls with distance.
INFRARED_TABLE: tuple[tuple[float, float], ...] = (
    (0.0, 4095.0), (0.005, 2133.33), (0.01, 1465.73), (0.015, 601.46),
    (0.02, 383.84), (0.03, 234.93), (0.04, 158.03), (0.05, 120.0))


def _no_echo_range() -> float:
    (d0, i0), (d1, i1) = INFRARED_TABLE[-2], INFRARED_TABLE[-1]
    return d1 + (0.0 - i1) * (d1 - d0) / (i1 - i0)


NO_ECHO_RANGE: float = _no_echo_range()
"""What the driver reports for intensity 0 (nothing reflects): the last table segment
extrapolated to zero intensity, ~0.0816 m. Every simulated range is at most this."""


def intensity_to_range(intensity: np.ndarray | float) -> np.ndarray:
    """The driver's conversion of a raw proximity intensity to metres (its table, linear
    inside, the first or last segment extrapolated outside). For documentation and tests:
    the simulator computes ranges directly."""
    x = np.asarray(intensity, dtype=np.float64)
    dist = np.array([d for d, _ in INFRARED_TABLE])
    inten = np.array([i for _, i in INFRARED_TABLE])
    out = np.interp(-x, -inten, dist)             # np.interp needs increasing x: negate
    lo = x < inten[-1]
    out = np.where(lo, dist[-1] + (x - inten[-1]) * (dist[-1] - dist[-2]) / (inten[-1] - inten[-2]), out)
    hi = x > inten[0]
    return np.where(hi, dist[0] + (x - inten[0]) * (dist[1] - dist[0]) / (inten[1] - inten[0]), out)


def sensor_rays(poses: np.ndarray, headings: np.ndarray = SENSOR_HEADINGS,
                radius: float = PS_FRAME_RADIUS) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins and unit directions (..., N, S, 2) of every robot's sensors in the arena frame."""
    poses = np.asarray(poses, dtype=np.float64)
    ang = poses[..., 2:3] + np.asarray(headings, dtype=np.float64)        # (..., N, S)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    o = poses[..., None, :2] + radius * u
    return o, u


def proximity_ranges(poses: np.ndarray, boxes: np.ndarray | None, present: np.ndarray | None,
                     arena_size: float, box_size: float,
                     headings: np.ndarray = SENSOR_HEADINGS) -> np.ndarray:
    """Ranges (..., N, S) in metres of every robot's proximity sensors, capped at NO_ECHO_RANGE.

    poses (..., N, 3) x, y, yaw in the arena frame; boxes (..., B, 2) square centres and
    present (..., B) bool (collected boxes are gone), or None for none; walls at
    +-arena_size / 2. A sensor whose origin lies inside another body (overlapping robots)
    reads 0.
    """
    poses = np.asarray(poses, dtype=np.float64)
    o, u = sensor_rays(poses, headings)                                   # (..., N, S, 2)
    # Zero direction components would divide 0 by 0 on a face; nudge them.
    safe = np.where(np.abs(u) < 1e-12, 1e-12, u)
    inv = 1.0 / safe
    h = 0.5 * float(arena_size)
    # Walls: the inner face the ray is heading for, per axis.
    t_wall = ((np.sign(safe) * h - o) * inv).min(axis=-1)
    best = np.minimum(np.maximum(t_wall, 0.0), NO_ECHO_RANGE)
    # Other robots: first root of |o + t u - c|^2 = R^2 with t >= 0.
    n = poses.shape[-2]
    if n > 1:
        c = poses[..., :2]
        rel = o[..., :, :, None, :] - c[..., None, None, :, :]            # (..., N, S, N, 2)
        b = (rel * u[..., None, :]).sum(axis=-1)
        cc = (rel * rel).sum(axis=-1) - ROBOT_RADIUS * ROBOT_RADIUS
        disc = b * b - cc
        hit = disc >= 0.0
        t = np.where(cc <= 0.0, 0.0, -b - np.sqrt(np.where(hit, disc, 0.0)))
        valid = hit & (t >= 0.0)
        eye = np.eye(n, dtype=bool)[:, None, :]                          # own body excluded
        valid &= ~eye
        t = np.where(valid, t, np.inf).min(axis=-1)
        best = np.minimum(best, t)
    # Boxes: slab test of the ray against each present axis-aligned square.
    if boxes is not None and np.asarray(boxes).shape[-2] > 0:
        boxes = np.asarray(boxes, dtype=np.float64)
        half = 0.5 * float(box_size)
        lo = boxes[..., None, None, :, :] - half - o[..., :, :, None, :]  # (..., N, S, B, 2)
        hi = lo + 2.0 * half
        inv_b = inv[..., None, :]
        t1, t2 = lo * inv_b, hi * inv_b
        t_near = np.minimum(t1, t2).max(axis=-1)
        t_far = np.maximum(t1, t2).min(axis=-1)
        hit = (t_far >= np.maximum(t_near, 0.0))
        if present is not None:
            hit &= np.asarray(present, dtype=bool)[..., None, None, :]
        t = np.where(hit, np.maximum(t_near, 0.0), np.inf).min(axis=-1)
        best = np.minimum(best, t)
    return best
