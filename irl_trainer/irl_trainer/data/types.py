"""Trajectory data types: what a demonstration is, kept apart from how it is loaded or used.

A :class:`RobotEpisode` is one robot's states and task flags over one episode, aligned into
steps, exactly as recorded; never actions (IRL learns from states only, DESIGN.md section 6).
A :class:`TrajectorySet` is an ordered collection of them from one or more bags.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, Sequence

import numpy as np
from epuck_sim.light import raw_to_brightness
from epuck_sim.tasks import navigation_state

TASKS = ("searching", "navigation")


def _frozen(a: Any, dtype: Any) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class RobotEpisode:
    """One robot in one episode: T aligned steps of raw light, pose and flag.

    episode: index unique within one load (bags in the order given, episodes in bag order);
    episode_index: the number the bag itself gave the episode (/arena/episode or the
    description's ``episode``). poses are NaN where the bag has no pose for the robot.
    """

    task: str
    bag: str
    robot_name: str
    robot: int
    episode: int
    episode_index: int
    stamps_ns: np.ndarray          # (T,) int64 header stamps of the light messages
    raw_light: np.ndarray          # (T, 8) raw counts 0..4095, higher = darker
    poses: np.ndarray              # (T, 3) x, y, yaw in frame arena
    flags: np.ndarray              # (T,) bool task flag
    goal_center: tuple[float, float]
    goal_radius: float
    complete: bool                 # the episode has at least episode_steps steps
    description: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"RobotEpisode.task must be one of {TASKS}, got {self.task!r}")
        t = len(self.stamps_ns)
        object.__setattr__(self, "stamps_ns", _frozen(self.stamps_ns, np.int64))
        object.__setattr__(self, "raw_light", _frozen(self.raw_light, np.float64))
        object.__setattr__(self, "poses", _frozen(self.poses, np.float64))
        object.__setattr__(self, "flags", _frozen(self.flags, bool))
        for name, shape in (("raw_light", (t, 8)), ("poses", (t, 3)), ("flags", (t,))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"RobotEpisode.{name} has shape {getattr(self, name).shape}, "
                                 f"expected {shape} for {t} steps")

    def __len__(self) -> int:
        return len(self.stamps_ns)

    @property
    def brightness(self) -> np.ndarray:
        """(T, 8) brightness in [0, 1] (DESIGN.md section 3)."""
        return raw_to_brightness(self.raw_light)

    @property
    def navigation(self) -> np.ndarray:
        """(T, 2) D (m) and theta (rad) from the poses and the description's goal."""
        d, theta = navigation_state(self.poses, np.asarray(self.goal_center))
        return np.stack([d, theta], axis=-1)

    @property
    def states(self) -> np.ndarray:
        """Raw task state per step: searching the 8 raw counts; navigation (D, theta)."""
        return np.array(self.raw_light) if self.task == "searching" else self.navigation

    @property
    def observations(self) -> np.ndarray:
        """What the simulator observes: searching 8 brightness values; navigation (D, theta)."""
        return self.brightness if self.task == "searching" else self.navigation


@dataclass(frozen=True)
class TrajectorySet:
    """Robot episodes loaded from one or more bags, in bag order then episode then robot."""

    task: str
    episodes: tuple[RobotEpisode, ...]
    bags: tuple[str, ...]

    def __iter__(self) -> Iterator[RobotEpisode]:
        return iter(self.episodes)

    def __len__(self) -> int:
        return len(self.episodes)

    def __getitem__(self, i: int) -> RobotEpisode:
        return self.episodes[i]

    @property
    def num_steps(self) -> int:
        """Total robot-steps."""
        return sum(len(e) for e in self.episodes)

    def by_episode(self) -> dict[int, list[RobotEpisode]]:
        """{episode: its robots' RobotEpisodes}."""
        out: dict[int, list[RobotEpisode]] = {}
        for e in self.episodes:
            out.setdefault(e.episode, []).append(e)
        return out

    def complete_only(self) -> "TrajectorySet":
        """The subset of episodes that ran to their end."""
        return TrajectorySet(self.task, tuple(e for e in self.episodes if e.complete), self.bags)

    @staticmethod
    def concat(sets: Sequence["TrajectorySet"]) -> "TrajectorySet":
        """Join sets of one task (episode numbers are kept as they are)."""
        tasks = {s.task for s in sets}
        if len(tasks) > 1:
            raise ValueError(f"cannot join trajectory sets of different tasks {sorted(tasks)}")
        return TrajectorySet(tasks.pop() if tasks else "searching",
                             tuple(e for s in sets for e in s.episodes),
                             tuple(b for s in sets for b in s.bags))
