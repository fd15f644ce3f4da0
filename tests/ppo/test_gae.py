"""Returns and advantages against hand-computed values, including episode ends."""
import numpy as np
import pytest

from policy_node.ppo.algorithm import compute_gae


def col(*values):
    return np.array(values, dtype=np.float64)[:, None]


def test_monte_carlo_returns_with_bootstrap_at_rollout_end():
    # lambda = 1: A_t = sum_k gamma^k r_{t+k} + gamma^(T-t) V_T - V_t
    r, v = col(1.0, 2.0, 3.0), col(0.5, 0.5, 0.5)
    nv = col(0.5, 0.5, 10.0)  # V(s_1), V(s_2), V(s_3) = 10 (bootstrap)
    adv, ret = compute_gae(r, v, nv, np.zeros((3, 1), bool), gamma=0.5, lam=1.0)
    expected_ret = col(1 + 0.5 * 2 + 0.25 * 3 + 0.125 * 10, 2 + 0.5 * 3 + 0.25 * 10, 3 + 0.5 * 10)
    np.testing.assert_allclose(ret, expected_ret, rtol=1e-6)
    np.testing.assert_allclose(adv, expected_ret - v, rtol=1e-6)


def test_time_limit_end_cuts_the_trace_but_bootstraps_terminal_value():
    # step 1 ends an episode (time limit): its target is r_1 + gamma * V(terminal obs) = 2 + 0.5 * 4,
    # and step 0 must not see step 2's reward.
    r, v = col(1.0, 2.0, 3.0), col(0.0, 0.0, 0.0)
    nv = col(0.0, 4.0, 6.0)   # V(s_1)=0, V(terminal obs of episode 1)=4, V(s_3)=6
    ends = np.array([[False], [True], [False]])
    _, ret = compute_gae(r, v, nv, ends, gamma=0.5, lam=1.0)
    np.testing.assert_allclose(ret, col(1 + 0.5 * (2 + 0.5 * 4), 2 + 0.5 * 4, 3 + 0.5 * 6), rtol=1e-6)


def test_true_termination_drops_the_bootstrap():
    r, v, nv = col(1.0, 2.0), col(0.0, 0.0), col(0.0, 100.0)
    ends = np.array([[False], [True]])
    _, ret = compute_gae(r, v, nv, ends, gamma=0.5, lam=1.0, terminated=ends)
    np.testing.assert_allclose(ret, col(1 + 0.5 * 2, 2.0), rtol=1e-6)


def test_gae_lambda_recursion_by_hand():
    r, v, nv = col(1.0, 0.0), col(0.2, 0.4), col(0.4, 1.0)
    gamma, lam = 0.9, 0.5
    d1 = 0.0 + gamma * 1.0 - 0.4
    d0 = 1.0 + gamma * 0.4 - 0.2
    adv, ret = compute_gae(r, v, nv, np.zeros((2, 1), bool), gamma, lam)
    np.testing.assert_allclose(adv, col(d0 + gamma * lam * d1, d1), rtol=1e-6)
    np.testing.assert_allclose(ret, adv + v, rtol=1e-6)


def test_robots_are_independent_columns():
    r = np.array([[1.0, 0.0], [1.0, 5.0]])
    v, nv = np.zeros((2, 2)), np.zeros((2, 2))
    ends = np.array([[False, True], [False, False]])
    _, ret = compute_gae(r, v, nv, ends, gamma=1.0, lam=1.0)
    np.testing.assert_allclose(ret, [[2.0, 0.0], [1.0, 5.0]])


def test_shape_mismatch_is_rejected():
    with pytest.raises(ValueError, match="shape"):
        compute_gae(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((2, 1)), np.zeros((3, 1), bool), 0.9, 0.9)


def test_explained_variance_of_the_critic():
    from policy_node.train import explained_variance
    returns = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert explained_variance(returns, returns) == 1.0
    assert explained_variance(np.full_like(returns, returns.mean()), returns) == pytest.approx(0.0)
    # residuals r - v = [0.5, -0.5, 0.5, -0.5]: Var 0.25 against Var(returns) 1.25
    assert explained_variance(returns - np.array([[0.5, -0.5], [0.5, -0.5]]), returns) == pytest.approx(0.8)
    assert explained_variance(np.zeros(3), np.ones(3)) is None      # constant targets: undefined
