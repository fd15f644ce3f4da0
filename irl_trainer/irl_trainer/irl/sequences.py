"""StateSequence: the one in-memory form of states that feeds features and task metrics.

Bags (through the data loader) and simulated rollouts are both turned into these, so the
reward network, the metrics and the task scores see recorded and simulated data the same
way. norm holds the two normalised Table 2 values per step (b0, b7 or D, theta in [0, 1]).
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from policy_node.irl_features import assemble, check_task, normalise_obs

#: name of the per-episode task score of each task (higher is better)
TASK_METRIC = {"searching": "boxes_collected", "navigation": "fraction_in_goal"}


@dataclass(frozen=True)
class StateSequence:
    """One robot in one episode: normalised pairs (T, 2), flags (T,), identifiers."""

    norm: np.ndarray
    flags: np.ndarray
    episode: int          # episode key (unique per arena and episode within one source)
    robot: int
    complete: bool = True
    num_boxes: int = 0    # boxes in the arena description (0: no box task / unknown)


def from_observations(task: str, obs: np.ndarray, flags: np.ndarray, episode: int, robot: int,
                      complete: bool = True, num_boxes: int = 0) -> StateSequence:
    """Sequence from simulator observations (searching brightness x8, navigation (D, theta))."""
    return StateSequence(normalise_obs(task, obs), np.asarray(flags, dtype=bool), episode, robot,
                         complete, int(num_boxes))


def features(sequences: Iterable[StateSequence], mode: str) -> np.ndarray:
    """(rows, 5) feature table; each sequence of T states gives T - 1 rows (no cross-sequence shift)."""
    rows = [assemble(s.norm[:-1], s.norm[1:], s.flags[1:], mode) for s in sequences if len(s.norm) > 1]
    if not rows:
        return np.empty((0, 5), dtype=np.float32)
    return np.concatenate(rows, axis=0)


def task_scores(task: str, sequences: Sequence[StateSequence]) -> dict[str, float]:
    """Task metric from states and flags alone (so it works for bags as well as rollouts).

    searching: boxes collected per episode = flags summed over the episode's robots
    (the flag is true on the step a robot finds a box, each box once).
    navigation: fraction of robots whose last state of the episode is inside P.
    Only complete episodes count; returns {metric: mean, "episodes": count}.
    """
    check_task(task)
    done = [s for s in sequences if s.complete and len(s.flags) > 1]
    if task == "searching":
        per_episode: dict[int, float] = defaultdict(float)
        for s in done:
            per_episode[s.episode] += float(np.sum(s.flags[1:]))
        values = list(per_episode.values())
    else:
        values = [float(s.flags[-1]) for s in done]
        per_episode = {s.episode for s in done}        # type: ignore[assignment]
    mean = float(np.mean(values)) if values else float("nan")
    return {TASK_METRIC[task]: mean, "episodes": float(len(per_episode))}


def true_returns(task: str, sequences: Sequence[StateSequence], goal_radius: float) -> float:
    """Mean per robot-episode sum of the true reward, computed from continuous features."""
    from ..metrics import true_reward
    done = [s for s in sequences if s.complete and len(s.norm) > 1]
    if not done:
        return float("nan")
    sums = [float(true_reward(task, features([s], "continuous"), goal_radius).sum()) for s in done]
    return float(np.mean(sums))
