"""Metrics: true reward on features, correlations, EPIC invariances."""
import math

import numpy as np
import pytest

from irl_trainer import metrics as M
from policy_node.irl_features import segment_features


def _rows(n=600, seed=0):
    rng = np.random.default_rng(seed)
    rows = rng.uniform(size=(n, 5))
    rows[:, 4] = rng.uniform(size=n) < 0.2
    return rows


def test_true_reward_hand_cases():
    s = np.array([[0.2, 0.4, 0.1, 0.3, 0.0], [0.5, 0.5, 0.5, 0.5, 1.0]])
    np.testing.assert_allclose(M.true_reward("searching", s), [0.2, 1.1])
    # navigation: D 0.3 -> 0.15 m (normalised / 3), theta_t = 0 -> cos = 1
    n = np.array([[0.1, 0.05, 0.5, 0.5, 1.0]])
    np.testing.assert_allclose(M.true_reward("navigation", n), [0.15 + 0.1 + 0.001])


def test_correlations():
    a = np.arange(10.0)
    assert M.pearson(a, 2 * a + 1) == pytest.approx(1.0)
    assert M.spearman(a, a ** 3) == pytest.approx(1.0)
    assert M.pearson(a, -a) == pytest.approx(-1.0)
    assert M.pearson(a, np.ones(10)) == 0.0
    with pytest.raises(ValueError, match="equal-length"):
        M.pearson(a, a[:5])


def test_epic_zero_for_shaped_and_rescaled_reward():
    rows = _rows()
    truth = lambda f: M.true_reward("searching", f)
    phi = lambda x1, x2: np.sin(3 * x1) + x2 ** 2
    gamma = 0.99
    shaped = lambda f: 3.0 * truth(f) + gamma * phi(f[:, 1], f[:, 3]) - phi(f[:, 0], f[:, 2]) + 5
    assert M.epic_distance(shaped, truth, rows, gamma=gamma) < 1e-6
    # plain Pearson is fooled by shaping, EPIC is not
    assert M.pearson(shaped(rows), truth(rows)) < 0.99


def test_epic_large_for_opposite_and_unrelated_rewards():
    rows = _rows()
    truth = lambda f: M.true_reward("searching", f)
    assert M.epic_distance(lambda f: -truth(f), truth, rows) > 0.95
    noise = np.random.default_rng(1)
    d = M.epic_distance(lambda f: noise.normal(size=len(f)), truth, rows)
    assert 0.5 < d < 0.9


def test_reward_recovery_of_segmented_truth_is_close():
    rows = _rows(900)
    learned = lambda f: M.true_reward("searching", segment_features(f))
    out = M.reward_recovery("searching", learned, rows)
    assert out["pearson"] > 0.8 and out["epic"] < 0.35


def test_coverage_mix_equal_parts_and_ratio():
    mix = M.coverage_mix({"a": _rows(50), "b": _rows(500, 1)}, per_set=100, seed=0)
    assert mix.shape == (150, 5)
    assert M.ratio(9.0, 10.0) == pytest.approx(0.9)
    assert M.ratio(1.0, 0.0) is None
    assert M.ratio(math.nan, 1.0) is None
