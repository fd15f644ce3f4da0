"""EPIC (irl_trainer.metrics.epic_distance) is a distance between rewards *up to* potential
shaping and positive scale: any shaped, rescaled copy of a reward is at distance 0 from it,
whatever the reward, the potential, the scale, gamma and the coverage transitions."""
import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from irl_trainer import metrics as M

SETTINGS = settings(max_examples=30, deadline=None)
COEFS = hnp.arrays(np.float64, 6, elements=st.floats(-3, 3))


def reward_of(c):
    """A reward with a state-level part, a transition part and a flag bonus (nonlinear in the row)."""
    def reward(rows):
        r = np.asarray(rows, np.float64)
        return (c[0] * r[:, 1] + c[1] * np.sin(3 * r[:, 3]) + c[2] * (r[:, 1] - r[:, 0]) * r[:, 2]
                + c[3] * r[:, 4] + 1.5 * (r[:, 3] - r[:, 2]) ** 2 + 0.7 * r[:, 1] * r[:, 3])
    return reward


def potential_of(p):
    """A potential of the state (x1, x2); the flag of a from-state is not in a row, so not in Phi."""
    return lambda x1, x2: p[0] * x1 + p[1] * x2 ** 2 + p[2] * np.cos(2 * x1 * x2) + p[3]


def shaped(reward, phi, scale, gamma):
    def out(rows):
        r = np.asarray(rows, np.float64)
        return scale * reward(r) + gamma * phi(r[:, 1], r[:, 3]) - phi(r[:, 0], r[:, 2])
    return out


@SETTINGS
@given(COEFS, hnp.arrays(np.float64, 4, elements=st.floats(-5, 5)), st.floats(0.01, 100.0), st.floats(0.0, 1.0),
       st.integers(0, 2**31 - 1), st.integers(20, 200))
def test_shaping_and_positive_scale_leave_epic_at_zero(c, p, scale, gamma, seed, n):
    rng = np.random.default_rng(seed)
    rows = rng.random((n, 5)).astype(np.float32)
    rows[:, 4] = rng.random(n) < 0.3
    truth = reward_of(c)
    d = M.epic_distance(shaped(truth, potential_of(p), scale, gamma), truth, rows, gamma=gamma,
                        num_samples=64, seed=seed)
    assert d < 1e-3
    # and a *negative* scale is the opposite reward, at the far end (unless the reward is a pure potential)
    flipped = M.epic_distance(shaped(truth, potential_of(p), -scale, gamma), truth, rows, gamma=gamma,
                              num_samples=64, seed=seed)
    assert flipped > 0.99


@SETTINGS
@given(COEFS, COEFS, st.integers(0, 2**31 - 1))
def test_epic_is_symmetric_and_in_range(a, b, seed):
    rows = np.random.default_rng(seed).random((80, 5)).astype(np.float32)
    d_ab = M.epic_distance(reward_of(a), reward_of(b), rows, num_samples=32, seed=seed)
    d_ba = M.epic_distance(reward_of(b), reward_of(a), rows, num_samples=32, seed=seed)
    assert 0.0 <= d_ab <= 1.0 and abs(d_ab - d_ba) < 1e-9
