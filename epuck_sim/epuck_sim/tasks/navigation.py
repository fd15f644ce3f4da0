"""Navigation (paper, Eqs. 3-4): drive into the goal area P; the flag is raised inside P.

Robots see (D, theta): the distance to the centre of P and the heading minus the bearing to
it, from their pose. The reward is the approach D_{t-1} - D_t, r_goal inside P and a small
heading term. IRL features: (D_{t-1}, D_t, theta_{t-1}, theta_t, flag), phi over [0, 3] m
and [-pi, pi] rad.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..constants import OMEGA_MAX, V_MAX
from ..kinematics import twist_to_wheels
from .base import Controller, Parts, RewardParams, Task, feature_rows, mean_or_none
from .phi import MAX_DISTANCE, angle_phi, distance_phi

R_GOAL: float = 0.1
HEADING_WEIGHT: float = 1.0e-3


def navigation_reward(d_prev: np.ndarray, d: np.ndarray, theta: np.ndarray, goal_radius: float,
                      r_goal: float = R_GOAL, heading_weight: float = HEADING_WEIGHT) -> np.ndarray:
    """Eqs. 3-4: (D_prev - D) + r_goal * [D < radius] + heading_weight * cos(theta)."""
    d_prev, d, theta = (np.asarray(a, dtype=np.float64) for a in (d_prev, d, theta))
    return (d_prev - d) + r_goal * (d < goal_radius) + heading_weight * np.cos(theta)


def navigation_reward_from_features(features: np.ndarray, goal_radius: float = 0.25,
                                    r_goal: float = R_GOAL,
                                    heading_weight: float = HEADING_WEIGHT) -> np.ndarray:
    """True navigation reward of IRL features (..., 5) = (D_prev, D, theta_prev, theta, flag)
    in metres and radians. r_goal follows Eq. 3 (D < goal_radius); the flag column, which
    equals that condition in recorded data, is not needed and is ignored."""
    f = feature_rows(features, "navigation_reward_from_features")
    return navigation_reward(f[..., 0], f[..., 1], f[..., 3], goal_radius, r_goal, heading_weight)


class NavigationController:
    """Turn towards P (proportional on theta), drive when roughly facing it, park inside P.

    theta is heading minus bearing to P (positive = P on the right), so omega = -gain * theta.
    """

    def __init__(self, goal_radius: float = 0.25, gain: float = 3.0) -> None:
        self.goal_radius = goal_radius
        self.gain = gain

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        d, theta = obs[:, 0].astype(np.float64), obs[:, 1].astype(np.float64)
        w = np.clip(-self.gain * theta, -OMEGA_MAX, OMEGA_MAX)
        v = V_MAX * np.clip(np.cos(theta), 0.0, 1.0)
        v = np.where(d < 0.5 * self.goal_radius, 0.0, v)      # park well inside P
        return twist_to_wheels(v, w).astype(np.float32)


class Navigation(Task):
    """The paper's navigation task."""

    name = "navigation"
    observation = ("goal",)
    feature_names = ("D_prev", "D", "theta_prev", "theta", "flag")
    metric = "fraction_in_goal_at_end"
    metric_label = "fraction of robots inside P at the episode's end"
    default_mode = "continuous"
    flag_meaning = "inside P"
    success_threshold = 0.95
    uses_goal = True
    heat_axes = (("distance D to P at t [m]", 0.0, MAX_DISTANCE), ("angle theta to P at t [rad]", -math.pi, math.pi))
    heat_angle_y = True
    paper_figures = {"trace": 7, "heat": 8, "paths": 9}
    report_figures = ("goal", "paths")

    def reward_state(self, parts: Parts) -> np.ndarray:
        return np.asarray(parts["goal"])

    def reward(self, prev_state: np.ndarray, state: np.ndarray, flags: np.ndarray,
               params: RewardParams) -> np.ndarray:
        return navigation_reward(prev_state[..., 0], state[..., 0], state[..., 1], params.goal_radius,
                                 params.r_goal, params.heading_weight)

    def step_flags(self, world: Any, found: np.ndarray) -> np.ndarray:
        return world.nav_distance < world.cfg.goal_radius

    def reset_flags(self, world: Any, mask: np.ndarray) -> None:
        world.flags[mask] = world.nav_distance[mask] < world.cfg.goal_radius

    def after_step(self, world: Any) -> None:
        first = world.flags & (world.first_reach_step < 0)
        if first.any():
            world.first_reach_step[first] = np.broadcast_to(world.arena_steps[:, None], first.shape)[first]

    def episode_metrics(self, world: Any, arena: int) -> dict[str, Any]:
        dt = world.cfg.control_period
        return {"fraction_in_goal_at_end": float(world.flags[arena].mean()),
                "time_to_first_reach_s": [float(s * dt) if s >= 0 else None for s in world.first_reach_step[arena]]}

    def metric_from_flags(self, episodes: list[list[np.ndarray]]) -> list[float]:
        # per robot-episode: is its last state inside P
        return [float(f[-1]) for robots in episodes for f in robots]

    def summarise(self, episodes: list[dict[str, Any]]) -> dict[str, Any]:
        reach = [t for e in episodes for t in e["time_to_first_reach_s"]]
        reached = [t for t in reach if t is not None]
        return {
            "fraction_in_goal_at_end": mean_or_none([e["fraction_in_goal_at_end"] for e in episodes]),
            "fraction_in_goal_at_end_min": min(e["fraction_in_goal_at_end"] for e in episodes) if episodes else None,
            "fraction_reached": len(reached) / len(reach) if reach else None,
            "time_to_first_reach_s_mean": mean_or_none(reached),
            "time_to_first_reach_s_max": max(reached) if reached else None,
        }

    def progress(self, world: Any, arena: int, robot: int) -> dict[str, Any]:
        return {"distance_to_goal": float(world.nav_distance[arena, robot])}

    def summary(self, frame: Any) -> str:
        n = frame.poses.shape[0]
        if frame.goal_center is None:
            return f"{n} robots"
        d = np.hypot(frame.poses[:, 0] - frame.goal_center[0], frame.poses[:, 1] - frame.goal_center[1])
        return f"robots inside P {int((d < frame.goal_radius).sum())}/{n}"

    def raw_pair(self, parts: Parts) -> np.ndarray:
        return np.asarray(parts["goal"])

    def phi(self, raw: np.ndarray) -> np.ndarray:
        return np.stack([distance_phi(raw[:, 0]), angle_phi(raw[:, 1])], axis=1)

    def pair_from_obs(self, obs: np.ndarray) -> np.ndarray:
        return self.phi(self.observation_rows(obs))

    def denormalise(self, features: np.ndarray) -> dict[str, np.ndarray]:
        f = np.asarray(features, dtype=np.float64)
        return {"D_prev": f[:, 0] * MAX_DISTANCE, "D": f[:, 1] * MAX_DISTANCE,
                "theta_prev": f[:, 2] * 2 * math.pi - math.pi,
                "theta": f[:, 3] * 2 * math.pi - math.pi, "flag": f[:, 4] > 0.5}

    def true_reward_from_features(self, features: np.ndarray, params: RewardParams) -> np.ndarray:
        return navigation_reward_from_features(features, params.goal_radius, params.r_goal, params.heading_weight)

    def scripted_controller(self, goal_radius: float = 0.25, seed: int = 0) -> Controller:
        return NavigationController(goal_radius)


NAVIGATION = Navigation()
