"""Hand-written swarm controllers: expert-like demonstrators and a random baseline.

They produce demonstration bags for tests (and for trying the pipeline before trained PPO
experts exist) and the random-policy transitions of the EPIC coverage distribution. Each is
a callable obs (B, obs_dim) -> wheel commands (B, 2) in [-1, 1], like ActorPolicy.act.
"""
from __future__ import annotations

import numpy as np

from epuck_sim.constants import OMEGA_MAX, V_MAX
from epuck_sim.kinematics import twist_to_wheels


class NavigationController:
    """Turn towards P (proportional on theta), drive when roughly facing it, park inside P.

    theta is heading minus bearing to P (positive = P on the right), so omega = -gain * theta.
    """

    def __init__(self, goal_radius: float = 0.25, gain: float = 3.0) -> None:
        self.goal_radius = goal_radius
        self.gain = gain

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        d, theta = obs[:, 0].astype(np.float64), obs[:, 1].astype(np.float64)
        w = np.clip(-self.gain * theta, -OMEGA_MAX, OMEGA_MAX)
        v = V_MAX * np.clip(np.cos(theta), 0.0, 1.0)
        v = np.where(d < 0.5 * self.goal_radius, 0.0, v)      # park well inside P
        return twist_to_wheels(v, w).astype(np.float32)


class SearchingController:
    """Braitenberg-style light seeker: steer to the brighter side, wander when all is dark."""

    def __init__(self, gain: float = 12.0, seed: int = 0) -> None:
        self.gain = gain
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        b = obs.astype(np.float64)
        left = b[:, 5] + b[:, 6] + b[:, 7] + 0.5 * b[:, 4]      # +90, +46, +17, +151 deg
        right = b[:, 2] + b[:, 1] + b[:, 0] + 0.5 * b[:, 3]     # -90, -46, -17, -152 deg
        total = left + right
        w = self.gain * (left - right) / np.maximum(total, 1e-3)
        dark = b.max(axis=1) < 0.02
        w = np.where(dark, self.rng.uniform(-1.0, 1.0, len(b)) * 1.5, w)
        w = np.clip(w, -OMEGA_MAX, OMEGA_MAX)
        v = np.full(len(b), V_MAX)
        return twist_to_wheels(v, w).astype(np.float32)


class RandomController:
    """Uniform random wheel commands (the random part of the EPIC coverage distribution)."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(len(obs), 2)).astype(np.float32)


def expert_controller(task: str, goal_radius: float = 0.25, seed: int = 0):
    """The hand-written demonstrator of a task."""
    if task == "navigation":
        return NavigationController(goal_radius)
    if task == "searching":
        return SearchingController(seed=seed)
    raise ValueError(f"no hand-written controller for task {task!r}")
