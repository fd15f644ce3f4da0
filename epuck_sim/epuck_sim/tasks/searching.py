"""Searching (paper, Eqs. 1-2): find the light boxes; the flag is raised on a find.

Robots see the 8 light sensors. The reward follows the front sensors' brightness (LS0, LS7)
and adds r_box when a box is found; a found box is switched off and removed. IRL features:
(b0_{t-1}, b0_t, b7_{t-1}, b7_t, flag), phi of the raw LS0 / LS7 counts.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..constants import LS_FRONT_LEFT, LS_FRONT_RIGHT, OMEGA_MAX, RAW_MAX, V_MAX
from ..kinematics import twist_to_wheels
from .base import Controller, Parts, RewardParams, Task, feature_rows, flags_raised_per_episode, mean_or_none
from .phi import light_phi

R_BOX: float = 1.1
FRONT = [LS_FRONT_RIGHT, LS_FRONT_LEFT]


def searching_reward(b0_prev: np.ndarray, b0: np.ndarray, b7_prev: np.ndarray, b7: np.ndarray,
                     found: np.ndarray, r_box: float = R_BOX) -> np.ndarray:
    """Eqs. 1-2 in brightness: ((b0 - b0_prev) + (b7 - b7_prev)) / 2 + r_box * found."""
    b0_prev, b0, b7_prev, b7 = (np.asarray(a, dtype=np.float64) for a in (b0_prev, b0, b7_prev, b7))
    return 0.5 * ((b0 - b0_prev) + (b7 - b7_prev)) + r_box * np.asarray(found, dtype=np.float64)


def searching_reward_from_features(features: np.ndarray, units: str = "brightness",
                                   r_box: float = R_BOX) -> np.ndarray:
    """True searching reward of IRL features (..., 5) = (b0_prev, b0, b7_prev, b7, flag).

    ``units="brightness"`` takes light values in [0, 1]; ``units="raw"`` takes e-puck raw
    counts (4095 = dark) and converts them first. flag is 1 on the step a box is found.
    """
    f = feature_rows(features, "searching_reward_from_features")
    b0p, b0, b7p, b7, flag = (f[..., i] for i in range(5))
    if units == "raw":
        b0p, b0, b7p, b7 = ((RAW_MAX - a) / RAW_MAX for a in (b0p, b0, b7p, b7))
    elif units != "brightness":
        raise ValueError(f"searching_reward_from_features: units must be 'brightness' or 'raw' (got {units!r})")
    return searching_reward(b0p, b0, b7p, b7, flag > 0.5, r_box)


class SearchingController:
    """Braitenberg-style light seeker: steer to the brighter side, wander when all is dark."""

    def __init__(self, gain: float = 12.0, seed: int = 0) -> None:
        self.gain = gain
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        b = np.asarray(obs, dtype=np.float64)
        left = b[:, 5] + b[:, 6] + b[:, 7] + 0.5 * b[:, 4]      # +90, +46, +17, +151 deg
        right = b[:, 2] + b[:, 1] + b[:, 0] + 0.5 * b[:, 3]     # -90, -46, -17, -152 deg
        total = left + right
        w = self.gain * (left - right) / np.maximum(total, 1e-3)
        dark = b.max(axis=1) < 0.02
        w = np.where(dark, self.rng.uniform(-1.0, 1.0, len(b)) * 1.5, w)
        w = np.clip(w, -OMEGA_MAX, OMEGA_MAX)
        v = np.full(len(b), V_MAX)
        return twist_to_wheels(v, w).astype(np.float32)


class Searching(Task):
    """The paper's searching task."""

    name = "searching"
    observation = ("light",)
    feature_names = ("b0_prev", "b0", "b7_prev", "b7", "flag")
    metric = "boxes_collected"
    metric_label = "boxes collected per episode"
    default_mode = "segmented"
    flag_meaning = "found a box"
    success_threshold = 8.0
    uses_boxes = True
    heat_axes = (("LS0 brightness at t [0-1]", 0.0, 1.0), ("LS7 brightness at t [0-1]", 0.0, 1.0))
    paper_figures = {"trace": 4, "heat": 5, "boxes": 6}
    report_figures = ("boxes",)

    def reward_state(self, parts: Parts) -> np.ndarray:
        return np.asarray(parts["light"])[..., FRONT]

    def reward(self, prev_state: np.ndarray, state: np.ndarray, flags: np.ndarray,
               params: RewardParams) -> np.ndarray:
        return searching_reward(prev_state[..., 0], state[..., 0], prev_state[..., 1], state[..., 1],
                                flags, params.r_box)

    def step_flags(self, world: Any, found: np.ndarray) -> np.ndarray:
        return found

    def episode_metrics(self, world: Any, arena: int) -> dict[str, Any]:
        dt = world.cfg.control_period
        cs = np.sort(world.box_collect_step[arena][world.box_collected[arena]])
        return {"num_boxes": world.num_boxes, "boxes_collected": int(world.box_collected[arena].sum()),
                "collect_times_s": [float(s * dt) for s in cs],
                "time_all_collected_s": float(cs[-1] * dt) if len(cs) == world.num_boxes else None}

    def metric_from_flags(self, episodes: list[list[np.ndarray]]) -> list[float]:
        # the flag is raised on the step a robot finds a box, each box once: finds per episode
        return flags_raised_per_episode(episodes)

    def summarise(self, episodes: list[dict[str, Any]]) -> dict[str, Any]:
        collected = [e["boxes_collected"] for e in episodes]
        all_times = [e["time_all_collected_s"] for e in episodes if e.get("time_all_collected_s") is not None]
        return {
            "boxes_collected": mean_or_none(collected),
            "boxes_collected_min": int(min(collected)) if collected else None,
            "num_boxes": episodes[0]["num_boxes"] if episodes else None,
            "fraction_episodes_all_collected": len(all_times) / len(episodes) if episodes else None,
            "time_all_collected_s_mean": mean_or_none(all_times),
            "collect_time_s_mean": mean_or_none([t for e in episodes for t in e["collect_times_s"]]),
        }

    def progress(self, world: Any, arena: int, robot: int) -> dict[str, Any]:
        return {"boxes_collected": int(world.box_collected[arena].sum())}

    def summary(self, frame: Any) -> str:
        return (f"boxes collected {int(frame.box_collected.sum())}/{frame.boxes.shape[0]}  |  "
                f"{frame.poses.shape[0]} robots")

    def raw_pair(self, parts: Parts) -> np.ndarray:
        return np.asarray(parts["light"])[:, FRONT]

    def phi(self, raw: np.ndarray) -> np.ndarray:
        return light_phi(raw)

    def pair_from_obs(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(self.observation_rows(obs)[:, FRONT], 0.0, 1.0)

    def denormalise(self, features: np.ndarray) -> dict[str, np.ndarray]:
        f = np.asarray(features, dtype=np.float64)
        return {"b0_prev": f[:, 0], "b0": f[:, 1], "b7_prev": f[:, 2], "b7": f[:, 3], "flag": f[:, 4] > 0.5}

    def true_reward_from_features(self, features: np.ndarray, params: RewardParams) -> np.ndarray:
        return searching_reward_from_features(features, r_box=params.r_box)

    def scripted_controller(self, goal_radius: float = 0.25, seed: int = 0) -> Controller:
        return SearchingController(seed=seed)


SEARCHING = Searching()
