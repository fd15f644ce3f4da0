"""Pure numpy task maths: navigation state, hand-made rewards (Eqs. 1-4), box finding.

Everything here is vectorised over leading axes and free of simulator state, so the same
functions serve the simulator, the IRL metrics (true reward of the 5 IRL features) and tests.
"""
from __future__ import annotations

import numpy as np

from .constants import RAW_MAX

R_BOX: float = 1.1
R_GOAL: float = 0.1
HEADING_WEIGHT: float = 1.0e-3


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


def searching_reward(b0_prev: np.ndarray, b0: np.ndarray, b7_prev: np.ndarray, b7: np.ndarray,
                     found: np.ndarray, r_box: float = R_BOX) -> np.ndarray:
    """Eqs. 1-2 in brightness: ((b0 - b0_prev) + (b7 - b7_prev)) / 2 + r_box * found."""
    b0_prev, b0, b7_prev, b7 = (np.asarray(a, dtype=np.float64) for a in (b0_prev, b0, b7_prev, b7))
    return 0.5 * ((b0 - b0_prev) + (b7 - b7_prev)) + r_box * np.asarray(found, dtype=np.float64)


def navigation_reward(d_prev: np.ndarray, d: np.ndarray, theta: np.ndarray, goal_radius: float,
                      r_goal: float = R_GOAL, heading_weight: float = HEADING_WEIGHT) -> np.ndarray:
    """Eqs. 3-4: (D_prev - D) + r_goal * [D < radius] + heading_weight * cos(theta)."""
    d_prev, d, theta = (np.asarray(a, dtype=np.float64) for a in (d_prev, d, theta))
    return (d_prev - d) + r_goal * (d < goal_radius) + heading_weight * np.cos(theta)


def _split_features(features: np.ndarray, name: str) -> tuple[np.ndarray, ...]:
    f = np.asarray(features, dtype=np.float64)
    if f.ndim == 0 or f.shape[-1] != 5:
        raise ValueError(f"{name}: features must have a last axis of size 5 (got shape {f.shape})")
    return tuple(f[..., i] for i in range(5))


def searching_reward_from_features(features: np.ndarray, units: str = "brightness",
                                   r_box: float = R_BOX) -> np.ndarray:
    """True searching reward of IRL features (..., 5) = (b0_prev, b0, b7_prev, b7, flag).

    ``units="brightness"`` takes light values in [0, 1]; ``units="raw"`` takes e-puck raw
    counts (4095 = dark) and converts them first. flag is 1 on the step a box is found.
    """
    b0p, b0, b7p, b7, flag = _split_features(features, "searching_reward_from_features")
    if units == "raw":
        b0p, b0, b7p, b7 = ((RAW_MAX - a) / RAW_MAX for a in (b0p, b0, b7p, b7))
    elif units != "brightness":
        raise ValueError(f"searching_reward_from_features: units must be 'brightness' or 'raw' (got {units!r})")
    return searching_reward(b0p, b0, b7p, b7, flag > 0.5, r_box)


def navigation_reward_from_features(features: np.ndarray, goal_radius: float = 0.25,
                                    r_goal: float = R_GOAL,
                                    heading_weight: float = HEADING_WEIGHT) -> np.ndarray:
    """True navigation reward of IRL features (..., 5) = (D_prev, D, theta_prev, theta, flag)
    in metres and radians. r_goal follows Eq. 3 (D < goal_radius); the flag column, which
    equals that condition in recorded data, is not needed and is ignored."""
    d_prev, d, _theta_prev, theta, _flag = _split_features(features, "navigation_reward_from_features")
    return navigation_reward(d_prev, d, theta, goal_radius, r_goal, heading_weight)


def true_reward_from_features(task: str, features: np.ndarray, goal_radius: float = 0.25) -> np.ndarray:
    """Dispatch to the task's true reward of raw-unit IRL features (brightness for searching)."""
    if task == "searching":
        return searching_reward_from_features(features)
    if task == "navigation":
        return navigation_reward_from_features(features, goal_radius)
    raise ValueError(f"true_reward_from_features: unknown task {task!r}")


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
