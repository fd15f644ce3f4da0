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
    reads 0. Only bodies within reach of a robot (a centre distance test first) are
    ray-cast, so the cost grows with the robots that are close, not with N squared.
    """
    poses = np.asarray(poses, dtype=np.float64)
    lead, n = poses.shape[:-2], poses.shape[-2]
    flat = poses.reshape(-1, n, 3)                                        # (M, N, 3)
    o, u = sensor_rays(flat, headings)                                    # (M, N, S, 2)
    # Zero direction components would divide 0 by 0 on a face; nudge them.
    safe = np.where(np.abs(u) < 1e-12, 1e-12, u)
    inv = 1.0 / safe
    h = 0.5 * float(arena_size)
    # Walls: the inner face the ray is heading for, per axis.
    best = np.minimum(np.maximum(((np.sign(safe) * h - o) * inv).min(axis=-1), 0.0), NO_ECHO_RANGE)
    c = flat[..., :2]
    if n > 1:
        reach = 2.0 * ROBOT_RADIUS + NO_ECHO_RANGE
        d2 = ((c[:, :, None, :] - c[:, None, :, :]) ** 2).sum(axis=-1)   # (M, N, N)
        d2[:, np.arange(n), np.arange(n)] = np.inf                       # own body excluded
        m, i, j = np.nonzero(d2 < reach * reach)
        if len(m):
            # first root of |o + t u - c_j|^2 = R^2 with t >= 0, for the sensors of robot i
            rel = o[m, i] - c[m, j][:, None, :]                           # (P, S, 2)
            b = (rel * u[m, i]).sum(axis=-1)
            cc = (rel * rel).sum(axis=-1) - ROBOT_RADIUS * ROBOT_RADIUS
            disc = b * b - cc
            t = np.where(cc <= 0.0, 0.0, -b - np.sqrt(np.maximum(disc, 0.0)))
            t = np.where((disc >= 0.0) & (t >= 0.0), t, np.inf)
            np.minimum.at(best, (m, i), t)
    if boxes is not None and np.asarray(boxes).shape[-2] > 0:
        bxy = np.asarray(boxes, dtype=np.float64).reshape(len(flat), -1, 2)   # (M, B, 2)
        half = 0.5 * float(box_size)
        reach = ROBOT_RADIUS + NO_ECHO_RANGE + half * math.sqrt(2.0)
        d2 = ((c[:, :, None, :] - bxy[:, None, :, :]) ** 2).sum(axis=-1)  # (M, N, B)
        if present is not None:
            d2 = np.where(np.asarray(present, dtype=bool).reshape(len(flat), 1, -1), d2, np.inf)
        m, i, k = np.nonzero(d2 < reach * reach)
        if len(m):
            # slab test of the sensors of robot i against square k
            lo = (bxy[m, k] - half)[:, None, :] - o[m, i]                # (P, S, 2)
            inv_p = inv[m, i]
            t1, t2 = lo * inv_p, (lo + 2.0 * half) * inv_p
            t_near = np.minimum(t1, t2).max(axis=-1)
            t_far = np.maximum(t1, t2).min(axis=-1)
            t = np.where(t_far >= np.maximum(t_near, 0.0), np.maximum(t_near, 0.0), np.inf)
            np.minimum.at(best, (m, i), t)
    return best.reshape(*lead, n, -1)
