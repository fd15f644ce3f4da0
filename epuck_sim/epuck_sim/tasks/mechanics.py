"""World mechanics that tasks switch on: the navigation state to P and box finding.

Pure numpy, vectorised over leading axes and free of simulator state, so the same functions
serve the simulator, a policy node, the loader and tests. The hand-made rewards live with
their tasks (searching.py, navigation.py).
"""
from __future__ import annotations

import numpy as np


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def navigation_state(poses: np.ndarray, goal_center: tuple[float, float] | np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(D, theta) of poses (..., 3): distance to the goal centre (m) and heading minus the
    bearing to the goal, wrapped to [-pi, pi) (0 = facing the goal, positive = goal on the right)."""
    p = np.asarray(poses, dtype=np.float64)
    g = np.asarray(goal_center, dtype=np.float64)
    dx = g[..., 0] - p[..., 0]
    dy = g[..., 1] - p[..., 1]
    d = np.hypot(dx, dy)
    theta = wrap_angle(p[..., 2] - np.arctan2(dy, dx))
    return d, theta


def resolve_finds(front_brightness: np.ndarray, front_contrib: np.ndarray, front_dist2: np.ndarray,
                  lit: np.ndarray, threshold: float, find_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Which robots find which boxes this step.

    A robot finds a box when the brightness of LS0 or LS7 exceeds ``threshold`` and the box
    contributing most light to that sensor is lit and within ``find_radius`` of it. A box
    claimed by several robots in the same step is credited to the lowest robot index only,
    so every box is collected exactly once.

    front_brightness (M, N, 2) for (LS0, LS7); front_contrib and front_dist2 (M, N, 2, B):
    each box's irradiance at, and squared distance (m^2) to, those sensors; lit (M, B)
    -> found (M, N) bool, collected (M, B) bool (newly collected boxes).
    """
    m, n, _, b = front_contrib.shape
    if b == 0:
        return np.zeros((m, n), dtype=bool), np.zeros((m, 0), dtype=bool)
    c = np.where(lit[:, None, None, :], front_contrib, -1.0)
    cand = np.argmax(c, axis=-1)                                    # (M, N, 2)
    cmax = np.take_along_axis(c, cand[..., None], axis=-1)[..., 0]
    d2 = np.take_along_axis(front_dist2, cand[..., None], axis=-1)[..., 0]
    valid = (front_brightness > threshold) & (cmax > 0.0) & (d2 <= find_radius * find_radius)
    claims = ((cand[..., None] == np.arange(b)) & valid[..., None]).any(axis=2)   # (M, N, B)
    collected = claims.any(axis=1)                                  # (M, B)
    finder = np.argmax(claims, axis=1)                              # first claiming robot, (M, B)
    credited = claims & (finder[:, None, :] == np.arange(n)[None, :, None])
    return credited.any(axis=-1), collected
