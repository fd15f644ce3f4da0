"""The learned reward as the metrics see it: a function of continuous feature rows.

LearnedReward(net, mode) is R_omega in the run's mode (segmented rows are binned first);
with `shaped` it is the potential-shaped reward PPO optimises (reward_env.ppo_reward at
scale 1, offset 0). Besides evaluating rows it computes EPIC's sample means,
E_j[R(s_i -> S'_j)] for many states s_i, without building the n x m grid of rows: the net
does the grid from its layers (RewardNet.transition_means), and in segmented mode at most
25 distinct from-states and 50 distinct samples are evaluated. The values are those of
evaluating the rows (float32 precision; tests/irl/test_metrics.py checks it).
"""
from __future__ import annotations

import numpy as np

from policy_node.irl_features import apply_mode, segment

from ..reward_net import RewardNet
from .reward_env import ppo_reward


class LearnedReward:
    """R_omega (or, with shaped=(gamma, potential_weight), the potential-shaped reward PPO
    sees) of continuous feature rows, for metrics.reward_recoveries."""

    def __init__(self, net: RewardNet, mode: str, shaped: tuple[float, float] | None = None) -> None:
        self.net, self.mode, self.shaped = net, mode, shaped

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        f = apply_mode(rows, self.mode)
        if self.shaped is None:
            return self.net.reward(f)
        gamma, weight = self.shaped
        return ppo_reward(self.net, f, 1.0, 0.0, True, gamma, weight)

    def sample_means(self, states: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """E_j[reward(states_i -> samples_j)]: states (n, 2) from-states (x1, x2), samples
        (m, 3) arriving states (x1, x2, flag), all continuous; returns (n,)."""
        s = self._values(states)
        inverse = None
        if self.mode == "segmented":          # at most 25 distinct binned states
            s, inverse = np.unique(s, axis=0, return_inverse=True)
        t = np.array(samples, dtype=np.float64)
        t[:, :2] = self._values(t[:, :2])
        means = self._grid_mean(s, t)
        if self.shaped is not None:
            gamma, weight = self.shaped
            # u(s -> t) = w (gamma Phi(t) - Phi(s)) + R(s -> t) - R(s -> t without its flag),
            # Phi(x) = R(stay at x, no flag): the means over t split into these four terms
            unflagged = t.copy()
            unflagged[:, 2] = 0.0
            means += (weight * (gamma * self._potential(t[:, :2]).mean() - self._potential(s))
                      - self._grid_mean(s, unflagged))
        return means if inverse is None else means[inverse.reshape(-1)]

    def _values(self, states: np.ndarray) -> np.ndarray:
        """State values in the net's mode (segmented: bin centres), float64."""
        x = np.asarray(states, dtype=np.float64)
        return segment(x) if self.mode == "segmented" else x

    def _potential(self, s: np.ndarray) -> np.ndarray:
        """R of staying at each state (mode values) without a flag: [x1, x1, x2, x2, 0]."""
        rows = np.stack([s[:, 0], s[:, 0], s[:, 1], s[:, 1], np.zeros(len(s))], axis=1)
        return self.net.reward(rows).astype(np.float64)

    def _grid_mean(self, s: np.ndarray, t: np.ndarray) -> np.ndarray:
        """mean_j R(s_i -> t_j); repeated samples (segmented mode) are evaluated once."""
        t_u, counts = np.unique(t, axis=0, return_counts=True)
        return self.net.transition_means(s, t_u, counts / counts.sum())
