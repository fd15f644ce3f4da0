"""Foraging: find a light box, pick it up, carry it into the nest P; the flag is a delivery.

Not in the paper; defined in its style. Robots see the 8 light sensors, (D, theta) to the
centre of P and whether they carry a box. A robot that is not carrying finds a box as in
searching (a front sensor brighter than find_threshold, the box within find_radius); the box
leaves the arena and the robot carries it, finding no other box, until it is inside P, where
it delivers it (the task flag) and searches again.

The IRL pair is (a, c): c = 1 while carrying; a is the progress of the current phase, half
the front brightness (b0 + b7) / 4 while searching (in [0, 0.5]) and 0.5 + (1 - D / D_max) / 2
while carrying (in [0.5, 1]), D_max the diagonal of the 3 m arena. The hand-made reward of a
step (a_{t-1}, c_{t-1}) -> (a_t, c_t) is

* searching (c 0 -> 0):   2 (a_t - a_{t-1})            = the front brightness gain (Eqs. 1-2)
* pick-up   (c 0 -> 1):   r_box                         (the searching box bonus)
* carrying  (c 1 -> 1):   2 D_max (a_t - a_{t-1})       = D_{t-1} - D_t, the approach to P (Eq. 3)
* delivery  (c 1 -> 0):   R_DELIVER

so the 5 IRL features (a_{t-1}, a_t, c_{t-1}, c_t, flag) determine it exactly.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..constants import ARENA_SIZE, LS_FRONT_LEFT, LS_FRONT_RIGHT
from .base import Controller, Parts, RewardParams, Task, feature_rows, flags_raised_per_episode, mean_or_none
from .navigation import NavigationController
from .phi import light_phi
from .searching import SearchingController

D_MAX: float = math.sqrt(2.0) * ARENA_SIZE
"""m, the distance that maps to progress 0.5 while carrying (the 3 m arena's diagonal)."""
R_DELIVER: float = 2.0
"""Bonus of a delivery into P."""


def progress_pair(brightness: np.ndarray, distance: np.ndarray, carrying: np.ndarray) -> np.ndarray:
    """(..., 2) = (a, c) from brightness (..., 8), D (...) in metres and carrying (...)."""
    c = np.asarray(carrying, dtype=np.float64) > 0.5
    b = np.asarray(brightness, dtype=np.float64)
    front = 0.5 * (b[..., LS_FRONT_RIGHT] + b[..., LS_FRONT_LEFT])
    closeness = 1.0 - np.clip(np.asarray(distance, dtype=np.float64) / D_MAX, 0.0, 1.0)
    a = np.where(c, 0.5 + 0.5 * closeness, 0.5 * np.clip(front, 0.0, 1.0))
    return np.stack([a, c.astype(np.float64)], axis=-1)


def foraging_reward(a_prev: np.ndarray, a: np.ndarray, c_prev: np.ndarray, c: np.ndarray,
                    r_box: float, r_deliver: float = R_DELIVER) -> np.ndarray:
    """The hand-made foraging reward of steps (a_prev, c_prev) -> (a, c) (module docstring)."""
    a_prev, a = np.asarray(a_prev, dtype=np.float64), np.asarray(a, dtype=np.float64)
    was, now = np.asarray(c_prev, dtype=np.float64) > 0.5, np.asarray(c, dtype=np.float64) > 0.5
    gain = a - a_prev
    return (np.where(~was & ~now, 2.0 * gain, 0.0) + r_box * (~was & now)
            + np.where(was & now, 2.0 * D_MAX * gain, 0.0) + r_deliver * (was & ~now))


class ForagingController:
    """Searching's light seeker until a box is picked up, then navigation's goal seeker
    (without parking: a robot delivers at P's edge and searches again)."""

    def __init__(self, goal_radius: float = 0.25, seed: int = 0) -> None:
        self.seek = SearchingController(seed=seed)
        self.home = NavigationController(goal_radius=0.0)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        light, goal = obs[:, FORAGING.part_slice("light")], obs[:, FORAGING.part_slice("goal")]
        carrying = obs[:, FORAGING.part_slice("carrying")]
        return np.where(carrying > 0.5, self.home(goal), self.seek(light)).astype(np.float32)


class Foraging(Task):
    """Foraging: search, pick up, carry home."""

    name = "foraging"
    observation = ("light", "goal", "carrying")
    feature_names = ("a_prev", "a", "carrying_prev", "carrying", "flag")
    metric = "boxes_delivered"
    metric_label = "boxes delivered into P per episode"
    default_mode = "continuous"
    flag_meaning = "delivered a box"
    success_threshold = 5.0
    uses_boxes = True
    uses_goal = True
    carries_boxes = True
    heat_axes = (("progress a at t [0-1] (light while searching, closeness to P carrying)", 0.0, 1.0),
                 ("carrying at t [0 or 1]", 0.0, 1.0))
    report_figures = ("boxes", "paths")

    def reward_state(self, parts: Parts) -> np.ndarray:
        return progress_pair(parts["light"], np.asarray(parts["goal"])[..., 0], np.asarray(parts["carrying"])[..., 0])

    def reward(self, prev_state: np.ndarray, state: np.ndarray, flags: np.ndarray,
               params: RewardParams) -> np.ndarray:
        return foraging_reward(prev_state[..., 0], state[..., 0], prev_state[..., 1], state[..., 1], params.r_box)

    def step_flags(self, world: Any, found: np.ndarray) -> np.ndarray:
        return world.delivered.copy()

    def metric_from_flags(self, episodes: list[list[np.ndarray]]) -> list[float]:
        # the flag is raised on the step a robot delivers a box, each box once
        return flags_raised_per_episode(episodes)

    def episode_metrics(self, world: Any, arena: int) -> dict[str, Any]:
        dt = world.cfg.control_period
        return {"num_boxes": world.num_boxes, "boxes_delivered": int(world.deliveries[arena].sum()),
                "boxes_picked": int(world.box_collected[arena].sum()),
                "delivery_times_s": [float(s * dt) for s in sorted(world.delivery_steps[arena])]}

    def summarise(self, episodes: list[dict[str, Any]]) -> dict[str, Any]:
        delivered = [e["boxes_delivered"] for e in episodes]
        return {"boxes_delivered": mean_or_none(delivered),
                "boxes_delivered_min": int(min(delivered)) if delivered else None,
                "boxes_picked": mean_or_none([e["boxes_picked"] for e in episodes]),
                "num_boxes": episodes[0]["num_boxes"] if episodes else None,
                "delivery_time_s_mean": mean_or_none([t for e in episodes for t in e["delivery_times_s"]])}

    def progress(self, world: Any, arena: int, robot: int) -> dict[str, Any]:
        return {"boxes_delivered": int(world.deliveries[arena].sum()),
                "carrying": bool(world.carrying[arena, robot])}

    def summary(self, frame: Any) -> str:
        return (f"boxes picked up {int(frame.box_collected.sum())}/{frame.boxes.shape[0]}  |  "
                f"{frame.poses.shape[0]} robots")

    def raw_pair(self, parts: Parts) -> np.ndarray:
        return progress_pair(light_phi(parts["light"]), np.asarray(parts["goal"])[:, 0],
                             np.asarray(parts["carrying"])[:, 0])

    def phi(self, raw: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(raw, dtype=np.float64), 0.0, 1.0)     # the pair is already in [0, 1]

    def pair_from_obs(self, obs: np.ndarray) -> np.ndarray:
        obs = self.observation_rows(obs)
        return progress_pair(obs[:, self.part_slice("light")], obs[:, self.part_slice("goal")][:, 0],
                             obs[:, self.part_slice("carrying")][:, 0])

    def denormalise(self, features: np.ndarray) -> dict[str, np.ndarray]:
        f = np.asarray(features, dtype=np.float64)
        return dict(zip(self.feature_names[:4], (f[:, i] for i in range(4)))) | {"flag": f[:, 4] > 0.5}

    def true_reward_from_features(self, features: np.ndarray, params: RewardParams) -> np.ndarray:
        f = feature_rows(features, "foraging true reward")
        return foraging_reward(f[..., 0], f[..., 1], f[..., 2], f[..., 3], params.r_box)

    def scripted_controller(self, goal_radius: float = 0.25, seed: int = 0) -> Controller:
        return ForagingController(goal_radius, seed)


FORAGING = Foraging()
