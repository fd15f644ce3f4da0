"""Features, task scores and true returns of trajectories (data.types.Trajectory).

Bags (through the data loader) and simulated rollouts are both Trajectory objects, so the
reward network, the metrics and the task scores see recorded and simulated data the same
way. Trajectory.norm holds the two normalised Table 2 values per step (b0, b7 or D, theta
in [0, 1]).
"""
from __future__ import annotations

from collections import defaultdict
from typing import Iterable, Sequence

import numpy as np

from ..data.types import Trajectory, complete_episodes
from epuck_sim.tasks import get_task
from policy_node.irl_features import assemble


def features(sequences: Iterable[Trajectory], mode: str) -> np.ndarray:
    """(rows, 5) feature table; each sequence of T states gives T - 1 rows (no cross-sequence shift)."""
    rows = []
    for s in sequences:
        if len(s.flags) > 1:
            norm = s.norm
            rows.append(assemble(norm[:-1], norm[1:], s.flags[1:], mode))
    if not rows:
        return np.empty((0, 5), dtype=np.float32)
    return np.concatenate(rows, axis=0)


def task_scores(task: str, sequences: Sequence[Trajectory]) -> dict[str, float]:
    """The task's metric from flags alone (so it works for bags as well as rollouts), under
    the task's one metric name (`Task.metric_from_flags`, e.g. searching: boxes collected per
    episode = flags summed over the episode's robots). Only complete episodes count; returns
    {metric: mean, "episodes": count}.
    """
    spec = get_task(task)
    by_episode: dict[int, list[np.ndarray]] = defaultdict(list)
    for s in complete_episodes(sequences):
        by_episode[s.episode].append(np.asarray(s.flags))
    values = spec.metric_from_flags(list(by_episode.values()))
    mean = float(np.mean(values)) if values else float("nan")
    return {spec.metric: mean, "episodes": float(len(by_episode))}


def true_returns(task: str, sequences: Sequence[Trajectory], goal_radius: float) -> float:
    """Mean per robot-episode sum of the true reward, computed from continuous features."""
    from ..metrics import true_reward
    done = complete_episodes(sequences)
    if not done:
        return float("nan")
    sums = [float(true_reward(task, features([s], "continuous"), goal_radius).sum()) for s in done]
    return float(np.mean(sums))
