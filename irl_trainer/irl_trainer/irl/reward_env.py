"""LearnedRewardEnv: a BatchedSwarmEnv-like env whose rewards come from R_omega.

PPO trains on this wrapper exactly as on the plain env. Each step's reward is
R_omega(features(obs_{t-1}, obs_t, flag_t)) per robot. The t-1 observation is the one the
wrapper returned last (after an auto-reset that is the new episode's first observation), and
on a step that ends an episode obs_t is info["terminal_observation"], not the next
episode's first observation, so the shift never crosses an episode boundary. The env's own
(true, hand-made) reward stays available as info["true_reward"] for metrics.
PPO sees reward_scale * (R_omega - reward_offset): with fixed-length episodes a constant
offset and a positive scale leave the optimal policy unchanged, and they keep value targets
in a range the critic learns quickly.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..features import features_from_obs
from ..reward_net import RewardNet


class LearnedRewardEnv:
    """Wraps env (BatchedSwarmEnv API) and replaces its rewards with a reward network's."""

    def __init__(self, env: Any, net: RewardNet, task: str, mode: str,
                 reward_scale: float = 1.0, reward_offset: float = 0.0) -> None:
        self.env = env
        self.net = net
        self.task = task
        self.mode = mode
        self.reward_scale = float(reward_scale)
        self.reward_offset = float(reward_offset)
        self._last_obs: np.ndarray | None = None

    def __getattr__(self, name: str) -> Any:
        # Everything not overridden (num_arenas, obs_dim, cfg, ...) is the wrapped env's.
        if name == "env":
            raise AttributeError(name)
        return getattr(self.env, name)

    def reset(self, *args: Any, **kwargs: Any) -> np.ndarray:
        """Reset the wrapped env and remember the first observation as the t-1 state."""
        obs = self.env.reset(*args, **kwargs)
        self._last_obs = np.array(obs, copy=True)
        return obs

    def step(self, actions: np.ndarray):
        """Step the wrapped env; rewards replaced by the learned reward of each transition."""
        if self._last_obs is None:
            raise RuntimeError("LearnedRewardEnv.step called before reset()")
        obs, true_rewards, flags, dones, info = self.env.step(actions)
        prev = self._last_obs
        cur = arrived_observation(obs, dones, info)
        feats = features_from_obs(self.task, prev, cur, flags, self.mode)
        rewards = self.reward_scale * (self.net.reward(feats) - self.reward_offset)
        info = dict(info)
        info["true_reward"] = np.asarray(true_rewards)
        self._last_obs = np.array(obs, copy=True)
        return obs, rewards.astype(np.float32), flags, dones, info


def arrived_observation(obs: np.ndarray, dones: np.ndarray, info: dict) -> np.ndarray:
    """The observation each robot arrived in this step (terminal obs where an episode ended)."""
    dones = np.asarray(dones, dtype=bool).reshape(-1)
    if not dones.any():
        return np.asarray(obs)
    if "terminal_observation" not in info:
        raise KeyError("env.step reported dones but info has no 'terminal_observation'")
    term = info["terminal_observation"]
    cur = np.array(obs, copy=True)
    if isinstance(term, dict):                      # {row index: obs row}
        for i, row in term.items():
            cur[int(i)] = row
        return cur
    term = np.asarray(term)
    if term.shape == cur.shape:                     # full array, valid where done
        cur[dones] = term[dones]
    elif term.shape == (int(dones.sum()), cur.shape[1]):   # only the done rows, in order
        cur[dones] = term
    else:
        raise ValueError(f"info['terminal_observation'] has shape {term.shape}, "
                         f"expected {cur.shape} or ({int(dones.sum())}, {cur.shape[1]})")
    return cur
