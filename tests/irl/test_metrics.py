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


def _naive_epic(a, b, rows, gamma, m, seed):
    """EPIC as defined (module docstring): every grid row evaluated, one group of samples."""
    rng = np.random.default_rng(seed)
    pool = np.stack([rows[:, 1], rows[:, 3], rows[:, 4]], axis=1)
    samples = pool[rng.integers(0, len(pool), m)]

    def canon(r):
        s = np.stack([rows[:, 0], rows[:, 2]], axis=1)
        s2 = np.stack([rows[:, 1], rows[:, 3]], axis=1)
        mean = lambda st: r(M.transition_rows(np.repeat(st, m, axis=0),
                                              np.tile(samples, (len(st), 1)))).reshape(len(st), m).mean(1)
        return r(rows) + gamma * mean(s2) - mean(s)
    return M.pearson_distance(canon(a), canon(b))


def test_epic_estimate_reports_its_error_and_matches_the_definition():
    rows = _rows(400, seed=3)
    truth = lambda f: M.true_reward("searching", f)
    noisy = lambda f: M.true_reward("searching", f) + 0.3 * np.sin(7 * f[:, 1]) + 0.2 * f[:, 2] ** 2
    est = M.epic_estimate(noisy, truth, rows, gamma=0.9, num_samples=32, seed=5)
    assert est["epic"] == pytest.approx(_naive_epic(noisy, truth, rows, 0.9, 32, 5), abs=1e-9)
    assert est["epic_se"] > 0 and est["epic_se"] >= est["epic_se_coverage"] > 0
    assert est["epic_se_samples"] >= 0 and est["epic_samples"] == 32
    # the error shrinks with more coverage rows
    more = M.epic_estimate(noisy, truth, _rows(3000, seed=3), gamma=0.9, num_samples=32, seed=5)
    assert more["epic_se_coverage"] < est["epic_se_coverage"]


@pytest.mark.parametrize("mode", ["segmented", "continuous"])
@pytest.mark.parametrize("shaped", [None, (0.99, 0.5)])
def test_learned_reward_sample_means_equal_the_rows(mode, shaped):
    """LearnedReward's split-first-layer grid gives the means of evaluating every row."""
    from irl_trainer.irl.learned_reward import LearnedReward
    from irl_trainer.reward_net import init_reward_net
    rows = _rows(500, seed=8).astype(np.float32)
    fn = LearnedReward(init_reward_net(seed=2), mode, shaped)
    states, samples = rows[:300, [0, 2]], rows[100:164][:, [1, 3, 4]]
    slow = M.sample_means(lambda r: fn(r), states, samples)
    np.testing.assert_allclose(fn.sample_means(states, samples), slow, atol=1e-6)
    a = M.epic_estimate(fn, lambda f: M.true_reward("navigation", f), rows, 0.99, 16, 1)["epic"]
    b = _naive_epic(lambda r: fn(r), lambda f: M.true_reward("navigation", f), rows.astype(np.float64), 0.99, 16, 1)
    assert a == pytest.approx(b, abs=1e-5)
