"""`Task`: everything one behaviour is, in one object the rest of the project looks up.

A task names what its robots observe (parts of the world's per-robot state), its hand-made
reward and task flag, the IRL feature pair with its normalisation phi, its metric, its
scripted controller and the defaults it needs. The simulator, the nodes, the loader, the IRL
loop and the report hold no task names: they ask the task (:mod:`epuck_sim.tasks.registry`).

Everything here is pure numpy, vectorised over leading axes, and free of simulator state:
the world passes itself (or arrays) in, so the same functions serve the simulator, a policy
node on a robot, the offline IRL and tests.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from ..constants import NUM_LIGHT_SENSORS

Controller = Callable[[np.ndarray], np.ndarray]
"""Observations (B, obs_dim) -> wheel commands (B, 2) in [-1, 1], like ActorPolicy.act."""

OBSERVATION_PARTS: dict[str, int] = {"light": NUM_LIGHT_SENSORS, "goal": 2, "carrying": 1}
"""Per-robot quantities the simulator can observe and their sizes, in the order a task lists
them: "light" the 8 brightness values (ls0..ls7, DESIGN.md s.3), "goal" (D, theta) to the
centre of P from the pose and the goal (`mechanics.navigation_state`), "carrying" 1.0 while
the robot carries a box (tasks whose boxes are carried)."""

PART_TOPICS: dict[str, str] = {"light": "ls", "goal": "pose", "carrying": "carrying"}
"""The per-robot topic kind each observation part is read from (ls = ls0..ls7)."""

Parts = Mapping[str, "np.ndarray | None"]
"""Observation parts by name (OBSERVATION_PARTS), each (..., size); "light" holds brightness
in observations and raw counts in `raw_pair`. A part the task does not use may be absent."""


@dataclass(frozen=True)
class RewardParams:
    """The constants of the hand-made rewards, as SimConfig carries them."""

    goal_radius: float = 0.25
    r_box: float = 1.1
    r_goal: float = 0.1
    heading_weight: float = 1.0e-3

    @classmethod
    def of(cls, cfg: Any) -> "RewardParams":
        """The reward constants of a SimConfig (or any object with those attributes)."""
        return cls(float(cfg.goal_radius), float(cfg.r_box), float(cfg.r_goal), float(cfg.heading_weight))


def mean_or_none(values: list[float]) -> float | None:
    """The mean of a list, None for an empty one (JSON-able)."""
    return float(np.mean(values)) if values else None


def feature_rows(features: np.ndarray, name: str) -> np.ndarray:
    """IRL feature rows (..., 5) as float64; ValueError naming `name` for another shape."""
    f = np.asarray(features, dtype=np.float64)
    if f.ndim == 0 or f.shape[-1] != 5:
        raise ValueError(f"{name}: features must have a last axis of size 5 (got shape {f.shape})")
    return f


def flags_raised_per_episode(episodes: list[list[np.ndarray]]) -> list[float]:
    """Per episode, the flags raised over its robots after the first state: the metric of
    tasks whose flag marks an event (a find, a delivery) that happens once per box."""
    return [sum(float(np.sum(f[1:])) for f in robots) for robots in episodes]


class RandomController:
    """Uniform random wheel commands in [-1, 1] (seeded): every task's random baseline and the
    random part of the EPIC coverage distribution."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(np.asarray(obs).shape[0], 2)).astype(np.float32)


class Task(ABC):
    """One behaviour. Subclasses set the class attributes and implement the abstract methods."""

    name: str
    """Registry key: CLI choice, SimConfig.task, the `task` of descriptions, bags and files."""
    observation: tuple[str, ...]
    """Parts of OBSERVATION_PARTS the actor sees, concatenated in this order."""
    feature_names: tuple[str, str, str, str, str]
    """The 5 IRL features (a_prev, a, b_prev, b, flag) of Table 2, for tables and plots."""
    metric: str
    """The one episode metric (a key of `episode_metrics`) every evaluation compares."""
    metric_label: str
    """The metric in words, for reports (with its unit)."""
    default_mode: str
    """The paper's IRL feature mode for the task: "segmented" or "continuous"."""
    flag_meaning: str
    """What a raised task flag means, in words ("found a box")."""
    success_threshold: float
    """The metric value counted as success in time-to-success benchmarks (8 of 10 boxes)."""
    uses_boxes: bool = False
    """The arena holds light boxes (placed at reset, removed when collected)."""
    uses_goal: bool = False
    """The goal area P matters (drawn, described, and robots start outside it)."""
    carries_boxes: bool = False
    """A found box is picked up and carried (the robot finds no other box meanwhile) until it
    is delivered inside P; the world tracks `carrying`."""
    heat_axes: tuple[tuple[str, float, float], tuple[str, float, float]]
    """(label, low, high) of the pair's arriving values a_t and b_t in physical units: the axes
    of the report's reward heat map."""
    heat_angle_y: bool = False
    """The heat map's y axis is an angle (ticks in multiples of pi)."""
    paper_figures: dict[str, int] = {}
    """The paper's figure number of each report figure ("trace", "heat", "boxes", "paths")."""
    report_figures: tuple[str, ...] = ()
    """The report's task figures besides the reward trace and heat map: "boxes" (flags over
    time, cumulative), "goal" (share of robots with the flag raised over time), "paths"."""

    # -- observation -----------------------------------------------------------------------
    @property
    def obs_dim(self) -> int:
        """Size of one robot's observation."""
        return sum(OBSERVATION_PARTS[p] for p in self.observation)

    @property
    def topics(self) -> tuple[str, ...]:
        """Per-robot topic kinds a policy needs besides task_flag ("ls", "pose")."""
        return tuple(PART_TOPICS[p] for p in self.observation)

    @property
    def uses(self) -> tuple[str, ...]:
        """Observation parts the task's observation, reward or IRL pair read."""
        return self.observation

    @property
    def needs_pose(self) -> bool:
        """A policy, the recorder's completeness and the loader need the pose topic."""
        return "pose" in self.topics

    @property
    def sees_light(self) -> bool:
        """The light sensors carry information (drawn, decoded into observations)."""
        return "light" in self.observation

    def part_slice(self, part: str) -> slice | None:
        """Columns of `part` in the observation vector, or None if the task does not see it."""
        start = 0
        for p in self.observation:
            if p == part:
                return slice(start, start + OBSERVATION_PARTS[p])
            start += OBSERVATION_PARTS[p]
        return None

    def compose(self, parts: Parts, dtype: type = np.float32) -> np.ndarray:
        """Observation (..., obs_dim) from the parts: brightness (..., 8), goal (..., 2), ..."""
        missing = [p for p in self.observation if parts.get(p) is None]
        if missing:
            raise ValueError(f"task {self.name!r}: observation part(s) {missing} not given")
        if len(self.observation) == 1:
            return np.asarray(parts[self.observation[0]], dtype=dtype)
        return np.concatenate([np.asarray(parts[p], dtype=np.float64) for p in self.observation],
                              axis=-1).astype(dtype)

    def observation_bounds(self, arena_size: float) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) float32 of one observation; D is bounded by the arena diagonal."""
        bounds = {"light": (np.zeros(NUM_LIGHT_SENSORS), np.ones(NUM_LIGHT_SENSORS)),
                  "goal": (np.array([0.0, -math.pi]), np.array([math.sqrt(2.0) * arena_size, math.pi])),
                  "carrying": (np.zeros(1), np.ones(1))}
        low = np.concatenate([bounds[p][0] for p in self.observation]).astype(np.float32)
        high = np.concatenate([bounds[p][1] for p in self.observation]).astype(np.float32)
        return low, high

    # -- simulator -------------------------------------------------------------------------
    def validate_config(self, cfg: Any) -> None:
        """Raise ValueError naming a SimConfig field this task cannot run with (default: a
        task with boxes needs at least one)."""
        if self.uses_boxes and cfg.num_boxes < 1:
            raise ValueError(f"SimConfig.num_boxes must be >= 1 for task {self.name!r} (got {cfg.num_boxes!r})")

    @abstractmethod
    def reward_state(self, parts: Parts) -> np.ndarray:
        """The (..., k) state the hand-made reward compares between steps, from the parts
        (brightness "light", (D, theta) "goal", "carrying")."""

    @abstractmethod
    def reward(self, prev_state: np.ndarray, state: np.ndarray, flags: np.ndarray,
               params: RewardParams) -> np.ndarray:
        """The hand-made reward of the steps prev_state -> state (..., 2) with task flags (...)."""

    @abstractmethod
    def step_flags(self, world: Any, found: np.ndarray) -> np.ndarray:
        """Task flags (M, N) after a world step; found (M, N) = a box was found this step."""

    def reset_flags(self, world: Any, mask: np.ndarray) -> None:
        """Set the flags of the arenas in mask at a reset state (default: leave them)."""

    def after_step(self, world: Any) -> None:
        """Task bookkeeping after the flags and rewards of a step (default: none)."""

    @abstractmethod
    def episode_metrics(self, world: Any, arena: int) -> dict[str, Any]:
        """The task's metrics of arena `arena`'s current episode (`metric` among them)."""

    @abstractmethod
    def metric_from_flags(self, episodes: list[list[np.ndarray]]) -> list[float]:
        """Values whose mean is `metric`, from the task flags alone (per episode, the flag
        series (T,) of each of its robots): so a bag without the simulator's metrics scores."""

    @abstractmethod
    def summarise(self, episodes: list[dict[str, Any]]) -> dict[str, Any]:
        """The task's part of an evaluation summary over episode metric dicts (`metric` among
        its keys, as the mean over the episodes)."""

    @abstractmethod
    def progress(self, world: Any, arena: int, robot: int) -> dict[str, Any]:
        """A few per-step progress values of one robot (Gymnasium info)."""

    @abstractmethod
    def summary(self, frame: Any) -> str:
        """One line of task progress of a rendered frame (render.ArenaFrame)."""

    # -- IRL features ----------------------------------------------------------------------
    @abstractmethod
    def raw_pair(self, parts: Parts) -> np.ndarray:
        """Table 2 input (T, 2) in raw units from the parts ("light" as raw counts (T, 8),
        "goal" (D, theta) (T, 2), "carrying" (T, 1))."""

    @abstractmethod
    def phi(self, raw: np.ndarray) -> np.ndarray:
        """Eq. 6 on a raw pair (T, 2) -> (T, 2) in [0, 1]."""

    @abstractmethod
    def pair_from_obs(self, obs: np.ndarray) -> np.ndarray:
        """The normalised pair (T, 2) from simulator observations (T, obs_dim)."""

    def observation_rows(self, obs: np.ndarray) -> np.ndarray:
        """Observations (T, obs_dim) as float64; ValueError naming the parts for another shape."""
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            parts = " + ".join(f"{p} ({OBSERVATION_PARTS[p]})" for p in self.observation)
            raise ValueError(f"{self.name} obs needs {self.obs_dim} columns ({parts}), got shape {obs.shape}")
        return obs

    @abstractmethod
    def denormalise(self, features: np.ndarray) -> dict[str, np.ndarray]:
        """Continuous feature rows (B, 5) back to physical quantities, keyed by feature name."""

    @abstractmethod
    def true_reward_from_features(self, features: np.ndarray, params: RewardParams) -> np.ndarray:
        """The hand-made reward of raw-unit IRL feature rows (..., 5) (brightness for light)."""

    # -- controllers -----------------------------------------------------------------------
    @abstractmethod
    def scripted_controller(self, goal_radius: float = 0.25, seed: int = 0) -> Controller:
        """The hand-written demonstrator: test demonstrations and the scripted baseline."""

    def random_controller(self, seed: int = 0) -> Controller:
        """Uniform random wheel commands: the random baseline."""
        return RandomController(seed)

    def __repr__(self) -> str:
        return f"<task {self.name}: observes {'+'.join(self.observation)}, metric {self.metric}>"
