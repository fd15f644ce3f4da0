"""Recorded episodes for the figures: the project's bag loader, regrouped per episode.

Bags are read with `irl_trainer.data.load_bag`, the same loader (and so the same step, flag
and episode alignment rules, docs/bags.md) that feeds IRL training, so the heat maps bin
exactly the transitions the reward network saw. Its per-robot Trajectories are regrouped
into one `Episode` per recorded episode, with times in seconds from the episode's first stamp.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from epuck_sim.tasks import get_task

from .runs import ReportError


@dataclass(frozen=True)
class RobotTrack:
    """One robot in one episode. times_s (T,) from the episode start; poses (T, 3) x, y, yaw
    in metres/radians; raw_light (T, 8) raw counts of ls0..ls7 (None if the task does not see them);
    flags (T,) bool; carrying (T,) bool (None if the task does not observe it)."""

    name: str
    times_s: np.ndarray
    poses: np.ndarray
    raw_light: np.ndarray | None
    flags: np.ndarray
    carrying: np.ndarray | None = None


@dataclass(frozen=True)
class Episode:
    """One recorded episode: its arena description and the tracks of its robots."""

    bag: Path
    index: int
    description: dict[str, Any]
    tracks: list[RobotTrack]

    @property
    def task(self) -> str:
        return str(self.description["task"])

    @property
    def duration_s(self) -> float:
        """Nominal episode length: episode_steps x control_period (s)."""
        return float(self.description["episode_steps"]) * float(self.description["control_period"])


def read_episodes(bag: str | Path, task: str | None = None) -> list[Episode]:
    """Episodes of one bag in recording order; `task` (if given) must match the bag's."""
    from irl_trainer.data import LoaderError, load_bag

    bag = Path(bag)
    if not bag.exists():
        raise ReportError(f"bag {bag}: does not exist")
    try:
        robot_eps = load_bag(bag, task)
    except LoaderError as exc:
        raise ReportError(f"bag {bag}: cannot read it ({exc})") from exc
    groups: dict[int, list[Any]] = {}
    for r in robot_eps:
        groups.setdefault(int(r.episode), []).append(r)
    episodes = [_episode(bag, members) for _, members in sorted(groups.items())]
    episodes = [e for e in episodes if e.tracks]
    if not episodes:
        raise ReportError(f"bag {bag}: no recorded episode")
    return episodes


def _episode(bag: Path, members: list[Any]) -> Episode:
    """One Episode from the Trajectories of its robots."""
    t0 = min(int(m.stamps_ns[0]) for m in members if len(m.stamps_ns))
    desc = dict(members[0].description)
    tracks = []
    for m in sorted(members, key=lambda m: m.robot):
        if len(m.stamps_ns) == 0:
            continue
        raw = np.asarray(m.raw_light) if get_task(m.task).sees_light else None
        tracks.append(RobotTrack(m.robot_name, (np.asarray(m.stamps_ns) - t0) / 1e9,
                                 np.asarray(m.poses, dtype=np.float64), raw,
                                 np.asarray(m.flags, dtype=bool),
                                 None if m.carrying is None else np.asarray(m.carrying, dtype=bool)))
    index = int(members[0].episode_index)
    return Episode(bag, index, desc, tracks)


def read_many(bags: list[Path], task: str) -> list[Episode]:
    """Episodes of several bags, in order; every bag must be of `task`."""
    out: list[Episode] = []
    for bag in bags:
        out.extend(read_episodes(bag, task))
    return out
