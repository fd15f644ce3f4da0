"""Round selection: which pi_k to return, judged by how expert-like its collected states are.

The paper returns the last policy. Measured on searching (docs/irl.md), the adversarial
rounds are unstable (a round that matches the expert is followed by a reward that turns
against it), so IRLConfig.select_round="state_match" returns the round whose collected
states best match the expert's instead. The judge uses states and flags only:

    distance_k = mean_j |mean_L[j] - mean_E[j]|          (the 4 normalised features)
                 + flag_weight * |rate_L - rate_E| / max(rate_E, eps)

rate = mean of the flag column, i.e. finds per robot-step (searching) or the fraction of
steps inside P (navigation). The flag term is relative to the expert's rate, so a learner
with half the expert's find rate pays 0.5 * flag_weight whatever the task's base rate.
Rows are continuous features of complete (untrimmed) episodes.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

SELECTIONS = ("last", "state_match")


def state_match_distance(expert_rows: np.ndarray, learner_rows: np.ndarray,
                         flag_weight: float = 1.0, eps: float = 1e-6) -> dict[str, float]:
    """Distance of learner rows from expert rows by feature means and flag rate (see module)."""
    e = np.asarray(expert_rows, dtype=np.float64)
    lr = np.asarray(learner_rows, dtype=np.float64)
    if e.ndim != 2 or lr.ndim != 2 or e.shape[1] != 5 or lr.shape[1] != 5 or not len(e) or not len(lr):
        raise ValueError(f"state_match_distance needs non-empty (N, 5) arrays, got {e.shape}, {lr.shape}")
    mean_gap = float(np.abs(e[:, :4].mean(axis=0) - lr[:, :4].mean(axis=0)).mean())
    rate_e, rate_l = float(e[:, 4].mean()), float(lr[:, 4].mean())
    flag_gap = abs(rate_l - rate_e) / max(rate_e, eps)
    return {"distance": mean_gap + flag_weight * flag_gap, "feature_mean_gap": mean_gap,
            "flag_rate": rate_l, "expert_flag_rate": rate_e, "flag_rate_gap": flag_gap}


def select_round(expert_rows: np.ndarray, rounds_rows: Sequence[np.ndarray], method: str = "state_match",
                 flag_weight: float = 1.0) -> dict[str, Any]:
    """Pick the round to return: the last one, or the smallest state_match distance.

    Returns {"method", "selected", "distances": [...], "per_round": [details]}; ties go to
    the later round.
    """
    if method not in SELECTIONS:
        raise ValueError(f"round selection must be one of {SELECTIONS}, got {method!r}")
    if not rounds_rows:
        raise ValueError("select_round needs at least one round")
    per_round = [state_match_distance(expert_rows, rows, flag_weight) for rows in rounds_rows]
    dist = [d["distance"] for d in per_round]
    if method == "last":
        selected = len(rounds_rows) - 1
    else:
        best = min(dist)
        selected = max(i for i, d in enumerate(dist) if d <= best)
    return {"method": method, "flag_weight": flag_weight, "selected": selected,
            "distances": dist, "per_round": per_round}


def warm_start_round(expert_rows: np.ndarray, rounds_rows: Sequence[np.ndarray],
                     reference_rows: np.ndarray, flag_weight: float = 1.0,
                     first: int = 0) -> int | None:
    """The earlier round to warm-start the next PPO from (IRLConfig.warm_start).

    The round with the smallest state_match distance so far, if it is closer to the expert
    than reference_rows (the uniform-random policy's rows) are; else None (fresh weights).
    A policy no more expert-like than random behaviour is not worth starting from. Rounds
    before `first` are not candidates (the loop passes 1 when omega_0 is random weights: pi_0
    then learned a random reward, and measured in navigation a warm start from it failed).
    """
    if len(rounds_rows) <= first:
        return None
    sel = select_round(expert_rows, rounds_rows[first:], "state_match", flag_weight)
    ref = state_match_distance(expert_rows, reference_rows, flag_weight)["distance"]
    k = sel["selected"]
    return k + first if sel["distances"][k] < ref else None
