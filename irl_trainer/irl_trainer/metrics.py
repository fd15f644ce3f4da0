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

from epuck_sim.tasks import RewardParams, get_task

from policy_node.irl_features import NUM_FEATURES, denormalise

RewardFn = Callable[[np.ndarray], np.ndarray]


def true_reward(task: str, features: np.ndarray, goal_radius: float = 0.25) -> np.ndarray:
    """The hand-made reward (Eqs. 1-4) of normalised continuous feature rows.

    Rows are mapped back to physical units (`Task.denormalise`: brightness, metres, radians)
    and handed to the task's own reward, so metrics and training share one definition of the
    true reward.
    """
    spec = get_task(task)
    q = denormalise(task, _check_rows(features, "features"))
    f = np.stack([np.asarray(q[name], dtype=np.float64) for name in spec.feature_names], axis=1)
    return np.asarray(spec.true_reward_from_features(f, RewardParams(goal_radius=goal_radius)), dtype=np.float64)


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


def _pearson_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """pearson_distance of each row pair of two (k, n) arrays (0 correlation where constant)."""
    a = a - a.mean(axis=1, keepdims=True)
    b = b - b.mean(axis=1, keepdims=True)
    norm = np.sqrt((a * a).sum(axis=1) * (b * b).sum(axis=1))
    rho = np.divide((a * b).sum(axis=1), norm, out=np.zeros(len(a)), where=norm > 0)
    return np.sqrt(np.clip((1.0 - rho) / 2.0, 0.0, None))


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
    samples = np.asarray(samples, dtype=np.float64)
    base = np.asarray(reward(x), dtype=np.float64)
    e_next, e_from = _expected_next(reward, x, samples)
    e_all = float(sample_means(reward, samples[:, :2], samples).mean())
    return base + gamma * e_next - e_from - gamma * e_all


def _expected_next(reward: RewardFn, x: np.ndarray, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E_S'[R(s'_i, S')], E_S'[R(s_i, S')]) for the arriving and the from-state of each row."""
    n = len(x)
    both = np.concatenate([np.stack([x[:, 1], x[:, 3]], axis=1), np.stack([x[:, 0], x[:, 2]], axis=1)])
    means = sample_means(reward, both, samples)
    return means[:n], means[n:]


#: reward rows evaluated per block of a sample grid (about 4 MB of float64 rows): big enough
#: that numpy's per-call overhead vanishes, small enough to stay in cache and bound memory
GRID_BLOCK_ROWS = 1 << 17


def sample_means(reward: RewardFn, states: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """E_j[R(states_i -> samples_j)] for each state (x1, x2): the mean over the m samples of
    the reward of the transition from state i to sample j, shape (len(states),).

    A reward that knows a faster way (reward_net's learned reward: its first layer splits
    into a from-part and a to-part, and segmented states repeat) provides
    `sample_means(states, samples)`; any other is evaluated on the rows, block by block."""
    states = np.asarray(states, dtype=np.float64)[:, :2]
    samples = np.asarray(samples, dtype=np.float64)
    fast = getattr(reward, "sample_means", None)
    if fast is not None:
        return np.asarray(fast(states, samples), dtype=np.float64)
    n, m = len(states), len(samples)
    out = np.empty(n, dtype=np.float64)
    per_block = max(1, GRID_BLOCK_ROWS // max(m, 1))
    rep_to = np.tile(samples, (per_block, 1))
    for start in range(0, n, per_block):
        block = states[start:start + per_block]
        rows = transition_rows(np.repeat(block, m, axis=0), rep_to[:len(block) * m])
        r = np.asarray(reward(rows), dtype=np.float64)
        out[start:start + len(block)] = r.reshape(len(block), m).mean(axis=1)
    return out


#: groups the EPIC samples are split into for the jackknife of their share of the error
EPIC_SAMPLE_GROUPS = 4
#: bootstrap resamples of the coverage rows for their share of the error
EPIC_BOOTSTRAP = 200


def epic_distance(reward_a: RewardFn, reward_b: RewardFn, transitions: np.ndarray,
                  gamma: float = 0.99, num_samples: int = 256, seed: int = 0) -> float:
    """EPIC pseudometric between two rewards over the given coverage transitions."""
    return epic_estimate(reward_a, reward_b, transitions, gamma, num_samples, seed)["epic"]


def epic_estimate(reward_a: RewardFn, reward_b: RewardFn, transitions: np.ndarray,
                  gamma: float = 0.99, num_samples: int = 256, seed: int = 0,
                  canonical_b: np.ndarray | None = None) -> dict[str, float]:
    """EPIC distance with its standard error.

    The error has two sources, both reported: the m states the expectations are averaged
    over (a jackknife over EPIC_SAMPLE_GROUPS groups of them: the distance recomputed without
    each group) and the n coverage rows the correlation is taken over (a bootstrap of the
    rows); epic_se combines them. canonical_b: C(reward_b) of these transitions and samples
    when the caller has it already (canonical_parts of an earlier call with the same seed)."""
    parts_a = canonical_parts(reward_a, transitions, gamma, num_samples, seed)
    parts_b = canonical_b if canonical_b is not None else \
        canonical_parts(reward_b, transitions, gamma, num_samples, seed)
    ca, cb = parts_a.mean(axis=0), parts_b.mean(axis=0)
    d = pearson_distance(ca, cb)
    g = len(parts_a)
    if g > 1:
        loo = [pearson_distance((ca * g - parts_a[i]) / (g - 1), (cb * g - parts_b[i]) / (g - 1))
               for i in range(g)]
        se_samples = float(np.sqrt((g - 1) / g * np.sum((np.asarray(loo) - np.mean(loo)) ** 2)))
    else:
        se_samples = float("nan")
    idx = np.random.default_rng(seed + 1).integers(0, len(ca), size=(EPIC_BOOTSTRAP, len(ca)))
    se_rows = float(np.std(_pearson_distances(ca[idx], cb[idx]), ddof=1))
    se = float(np.hypot(se_rows, se_samples)) if math.isfinite(se_samples) else se_rows
    return {"epic": d, "epic_se": se, "epic_se_samples": se_samples, "epic_se_coverage": se_rows,
            "epic_samples": int(num_samples)}


def canonical_parts(reward: RewardFn, transitions: np.ndarray, gamma: float, num_samples: int,
                    seed: int) -> np.ndarray:
    """C(reward) of each transition with the seed's m samples split into EPIC_SAMPLE_GROUPS
    equal groups, shape (groups, n): the mean over groups is C(reward) with all m samples
    (the same rows and samples for every reward of one seed: common random numbers)."""
    x = _check_rows(transitions, "transitions")
    if len(x) < 2:
        raise ValueError("epic_distance needs at least 2 transitions")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    if num_samples < 1:
        raise ValueError(f"num_samples must be >= 1, got {num_samples}")
    rng = np.random.default_rng(seed)
    pool = np.stack([x[:, 1], x[:, 3], x[:, 4]], axis=1)
    samples = pool[rng.integers(0, len(pool), num_samples)]
    groups = EPIC_SAMPLE_GROUPS if num_samples % EPIC_SAMPLE_GROUPS == 0 else 1
    return np.stack([canonicalise(reward, x, part, gamma)
                     for part in np.split(samples, groups)])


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
    """Pearson, Spearman and EPIC distance (with its standard error) of learned vs true
    reward on coverage transitions."""
    return reward_recoveries(task, {"learned": learned}, transitions, gamma, num_samples, seed,
                             goal_radius)["learned"]


def reward_recoveries(task: str, learned: dict[str, RewardFn], transitions: np.ndarray,
                      gamma: float = 0.99, num_samples: int = 256, seed: int = 0,
                      goal_radius: float = 0.25) -> dict[str, dict[str, float]]:
    """reward_recovery of several learned rewards on the same transitions and EPIC samples:
    the true reward is canonicalised once for all of them."""
    truth: RewardFn = lambda f: true_reward(task, f, goal_radius)
    x = _check_rows(transitions, "transitions")
    r_true = truth(x)
    c_true = canonical_parts(truth, x, gamma, num_samples, seed)
    out = {}
    for name, fn in learned.items():
        r_learned = np.asarray(fn(x), dtype=np.float64)
        out[name] = {"pearson": pearson(r_learned, r_true), "spearman": spearman(r_learned, r_true),
                     **epic_estimate(fn, truth, x, gamma, num_samples, seed, canonical_b=c_true),
                     "coverage_transitions": int(len(x))}
    return out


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
