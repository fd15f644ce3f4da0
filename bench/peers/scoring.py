"""Score every contender the same way: task ratio on common layouts, EPIC on common coverage.

* Task ratio: the policy's deterministic evaluation (irl_trainer.loop.evaluate_policy, the
  function swarm-irl's rounds use) on the same seeded layouts for every contender, divided by
  the expert bags' score (irl_trainer.loop.ExpertData.scores), as swarm-irl's
  task_metric_ratio is.
* EPIC: irl_trainer.metrics.reward_recovery of each learned reward against the true reward
  on one coverage set for all: an equal mix (irl_trainer.metrics.coverage_mix) of the expert
  rows, the uniform-random policy's rows and every contender's evaluation rows, so no
  contender is scored on states only it visits.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

Act = Callable[[np.ndarray], np.ndarray]
RewardFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ScoreSettings:
    """Evaluation layouts and EPIC estimator settings (swarm-irl's defaults)."""

    eval_episodes: int = 8
    eval_seed: int = 12345
    coverage_per_source: int = 3000
    epic_samples: int = 256
    gamma: float = 0.99
    seed: int = 0


def task_metric(task: str) -> str:
    from epuck_sim.tasks import get_task
    return get_task(task).metric


def evaluate(task: str, act: Act, sim_cfg: Any, s: ScoreSettings) -> tuple[dict[str, Any], np.ndarray]:
    """(scores, continuous feature rows) of `act` on s.eval_episodes seeded episodes."""
    from irl_trainer.loop import evaluate_policy
    return evaluate_policy(task, act, sim_cfg, s.eval_episodes, s.eval_seed)


def random_rows(task: str, sim_cfg: Any, s: ScoreSettings) -> np.ndarray:
    """The uniform-random policy's rows (2 episodes, as swarm-irl's coverage uses)."""
    from epuck_sim.tasks import RandomController
    from irl_trainer.loop import evaluate_policy
    _scores, rows = evaluate_policy(task, RandomController(s.seed), sim_cfg, 2, s.seed + 7)
    return rows


def common_coverage(expert_rows: np.ndarray, random: np.ndarray, learners: dict[str, np.ndarray],
                    s: ScoreSettings) -> np.ndarray:
    from irl_trainer import metrics as M
    sets = {"expert": expert_rows, "random": random, **{f"learner:{k}": v for k, v in learners.items()}}
    return M.coverage_mix(sets, s.coverage_per_source, s.seed)


def recovery(task: str, learned: RewardFn, coverage: np.ndarray, goal_radius: float,
             s: ScoreSettings) -> dict[str, float]:
    """Pearson, Spearman, EPIC of `learned` vs the true reward on `coverage`."""
    from irl_trainer import metrics as M
    return M.reward_recovery(task, learned, coverage, s.gamma, s.epic_samples, s.seed, goal_radius)


def ratio(task: str, scores: dict[str, Any], expert_scores: dict[str, Any]) -> float | None:
    from irl_trainer import metrics as M
    metric = task_metric(task)
    return M.ratio(scores[metric], expert_scores[metric])
