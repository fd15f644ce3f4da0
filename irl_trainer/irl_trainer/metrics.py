"""Reward-recovery metrics: true reward on features, Pearson, Spearman, EPIC, ratios.

Rewards here are functions of one transition's feature row (B, 5) in *continuous* form,
[x1_{t-1}, x1_t, x2_{t-1}, x2_t, flag_t]; a segmented learned reward bins the row itself.
A "state" is (x1, x2, flag): the flag belongs to the arriving state, so a transition
s -> s' has the row [s.x1, s'.x1, s.x2, s'.x2, s'.flag].

EPIC (Gleave et al. 2021) compares two rewards up to potential shaping and positive scale:
each reward is canonicalised with a state distribution D_S,

    C(R)(s, s') = R(s, s') + gamma E[R(s', S')] - E[R(s, S')] - gamma E[R(S, S')],
    S, S' ~ D_S independently,

and the EPIC distance is the Pearson distance sqrt((1 - rho) / 2) between C(R_a) and
C(R_b) over transitions from a coverage distribution D_T. Our estimator: D_T is an equal
mix of expert, learner and random-policy transitions (the caller passes them); D_S is the
empirical distribution of the arriving states of D_T; each expectation is a Monte-Carlo
mean over the same m states drawn from D_S (common random numbers for both rewards).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy import stats

from epuck_sim import tasks as sim_tasks

from policy_node.irl_features import NUM_FEATURES, check_task, denormalise

RewardFn = Callable[[np.ndarray], np.ndarray]


def true_reward(task: str, features: np.ndarray, goal_radius: float = 0.25) -> np.ndarray:
    """The hand-made reward (Eqs. 1-4) of normalised continuous feature rows.

    Rows are mapped back to brightness / metres / radians and handed to the simulator's own
    reward functions, so metrics and training share one definition of the true reward.
    """
    check_task(task)
    f = _check_rows(features, "features")
    if task == "navigation":
        q = denormalise(task, f)
        f = np.stack([q["D_prev"], q["D"], q["theta_prev"], q["theta"], q["flag"]], axis=1)
    return np.asarray(sim_tasks.true_reward_from_features(task, f, goal_radius), dtype=np.float64)


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation; 0.0 when either side is constant (no linear relation measurable)."""
    a, b = _pair(a, b)
    if np.std(a) == 0 or np.std(b) == 0:
        return 0.0
    return float(stats.pearsonr(a, b).statistic)


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman rank correlation (average ranks for ties); 0.0 when either side is constant."""
    a, b = _pair(a, b)
    if np.all(a == a[0]) or np.all(b == b[0]):
        return 0.0
    return float(stats.spearmanr(a, b).statistic)


def pearson_distance(a: np.ndarray, b: np.ndarray) -> float:
    """sqrt((1 - rho) / 2) in [0, 1]: 0 for equal up to positive affine maps."""
    rho = pearson(a, b)
    return float(math.sqrt(max(0.0, (1.0 - rho) / 2.0)))


def transition_rows(from_states: np.ndarray, to_states: np.ndarray) -> np.ndarray:
    """Feature rows of transitions from_states[i] -> to_states[i]; states are (x1, x2, flag)."""
    s, t = np.asarray(from_states), np.asarray(to_states)
    rows = np.empty((len(s), NUM_FEATURES), dtype=np.float32)
    rows[:, 0], rows[:, 1] = s[:, 0], t[:, 0]
    rows[:, 2], rows[:, 3] = s[:, 1], t[:, 1]
    rows[:, 4] = t[:, 2]
    return rows


def canonicalise(reward: RewardFn, transitions: np.ndarray, samples: np.ndarray,
                 gamma: float) -> np.ndarray:
    """Monte-Carlo EPIC canonicalisation C(R) of each transition row.

    samples: (m, 3) states (x1, x2, flag) drawn from D_S; the same ones for every row.
    """
    x = _check_rows(transitions, "transitions")
    n, m = len(x), len(samples)
    s = np.stack([x[:, 0], x[:, 2], np.zeros(n)], axis=1)        # from-state (flag unused)
    s_next = np.stack([x[:, 1], x[:, 3], x[:, 4]], axis=1)       # arriving state
    base = np.asarray(reward(x), dtype=np.float64)

    def mean_from(states: np.ndarray) -> np.ndarray:
        """E_{S'}[R(state_i, S')] for each row state_i."""
        rep_from = np.repeat(states, m, axis=0)
        rep_to = np.tile(samples, (len(states), 1))
        r = np.asarray(reward(transition_rows(rep_from, rep_to)), dtype=np.float64)
        return r.reshape(len(states), m).mean(axis=1)

    e_next = mean_from(s_next)
    e_from = mean_from(s)
    e_all = float(mean_from(samples).mean())
    return base + gamma * e_next - e_from - gamma * e_all


def epic_distance(reward_a: RewardFn, reward_b: RewardFn, transitions: np.ndarray,
                  gamma: float = 0.99, num_samples: int = 256, seed: int = 0) -> float:
    """EPIC pseudometric between two rewards over the given coverage transitions."""
    x = _check_rows(transitions, "transitions")
    if len(x) < 2:
        raise ValueError("epic_distance needs at least 2 transitions")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    rng = np.random.default_rng(seed)
    pool = np.stack([x[:, 1], x[:, 3], x[:, 4]], axis=1)
    samples = pool[rng.integers(0, len(pool), num_samples)]
    ca = canonicalise(reward_a, x, samples, gamma)
    cb = canonicalise(reward_b, x, samples, gamma)
    return pearson_distance(ca, cb)


def coverage_mix(sets: dict[str, np.ndarray], per_set: int, seed: int) -> np.ndarray:
    """Equal-weight mix: per_set rows drawn without replacement (or all) from each set."""
    rng = np.random.default_rng(seed)
    parts = []
    for name, rows in sorted(sets.items()):
        rows = _check_rows(rows, f"coverage set {name!r}")
        take = rows if len(rows) <= per_set else rows[rng.choice(len(rows), per_set, replace=False)]
        parts.append(take)
    if not parts:
        raise ValueError("coverage_mix needs at least one set")
    return np.concatenate(parts, axis=0).astype(np.float32)


def reward_recovery(task: str, learned: RewardFn, transitions: np.ndarray,
                    gamma: float = 0.99, num_samples: int = 256, seed: int = 0,
                    goal_radius: float = 0.25) -> dict[str, float]:
    """Pearson, Spearman and EPIC distance of learned vs true reward on coverage transitions."""
    truth: RewardFn = lambda f: true_reward(task, f, goal_radius)
    r_true = truth(transitions)
    r_learned = np.asarray(learned(transitions), dtype=np.float64)
    return {"pearson": pearson(r_learned, r_true), "spearman": spearman(r_learned, r_true),
            "epic": epic_distance(learned, truth, transitions, gamma, num_samples, seed),
            "coverage_transitions": int(len(transitions))}


def ratio(value: float, reference: float) -> float | None:
    """value / reference, or None when the reference is 0 (ratio undefined)."""
    if reference == 0 or not math.isfinite(reference) or not math.isfinite(value):
        return None
    return float(value / reference)


def _check_rows(x: np.ndarray, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != NUM_FEATURES:
        raise ValueError(f"{name} must have shape (N, {NUM_FEATURES}), got {x.shape}")
    return x


def _pair(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    if len(a) != len(b) or len(a) < 2:
        raise ValueError(f"correlation needs two equal-length arrays of >= 2 values, "
                         f"got {len(a)} and {len(b)}")
    return a, b
