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

Documented deviations, both off by default here (the loop's IRLConfig turns them on for
box arenas; docs/irl.md):
* potential=True (ppo_reward): a gamma-shaped learned potential plus the learned flag value
  instead of R_omega itself.
* absorb_at_completion=True: once an arena's finds add up to its box count (task complete,
  from flags and the arena's box count only), every later step of that arena's episode is
  an absorbing state with reward 0, as for an expert whose demonstration ends at completion
  (trimmed data).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from policy_node.irl_features import features_from_obs
from ..reward_net import RewardNet

#: weight of the shaping part of the potential-shaped reward (IRLConfig's default; docs/irl.md)
DEFAULT_POTENTIAL_WEIGHT = 0.5


def _staying_rows(feats: np.ndarray, at: int) -> np.ndarray:
    """Rows of staying, without a flag, at the state of column offset `at` (0: t-1, 1: t)."""
    f = np.asarray(feats, dtype=np.float32)
    out = np.empty_like(f)
    out[:, 0] = out[:, 1] = f[:, at]
    out[:, 2] = out[:, 3] = f[:, 2 + at]
    out[:, 4] = 0.0
    return out


def still_rows(feats: np.ndarray) -> np.ndarray:
    """For rows [x1_{t-1}, x1_t, x2_{t-1}, x2_t, flag_t]: the row of staying at the t-1 state
    without a flag, [x1_{t-1}, x1_{t-1}, x2_{t-1}, x2_{t-1}, 0] (already in the rows' mode)."""
    return _staying_rows(feats, 0)


def arrived_still_rows(feats: np.ndarray) -> np.ndarray:
    """The row of staying at the arriving (t) state without a flag: [x1_t, x1_t, x2_t, x2_t, 0]."""
    return _staying_rows(feats, 1)


def unflagged_rows(feats: np.ndarray) -> np.ndarray:
    """The same rows with flag 0."""
    out = np.array(feats, dtype=np.float32, copy=True)
    out[:, 4] = 0.0
    return out


def ppo_reward(net: RewardNet, feats: np.ndarray, scale: float = 1.0, offset: float = 0.0,
               potential: bool = False, gamma: float = 1.0,
               potential_weight: float = DEFAULT_POTENTIAL_WEIGHT) -> np.ndarray:
    """The reward PPO sees for feature rows: scale * (u(feats) - offset), where u = R_omega
    (the discriminator logit), or, with potential,
    u = w * (gamma * Phi(s_t) - Phi(s_{t-1})) + [R(feats) - R(feats with flag 0)],
    Phi(s) = R(stay at s, no flag): potential-based shaping (Ng et al. 1999; with PPO's gamma
    it leaves the optimal policy to the flag term alone, so neither hovering nor cycling can
    be farmed) plus the learned value of the flag; w = potential_weight scales the shaping
    part (0: the learned flag value alone)."""
    R = lambda rows: np.asarray(net.reward(rows), dtype=np.float64)
    if potential:
        # Phi(s_t) - Phi(s_{t-1}) telescopes along any path (no cycle earns anything)
        u = (potential_weight * (gamma * R(arrived_still_rows(feats)) - R(still_rows(feats)))
             + R(feats) - R(unflagged_rows(feats)))
    else:
        u = R(feats)
    return (scale * (u - offset)).astype(np.float32)


class LearnedRewardEnv:
    """Wraps env (BatchedSwarmEnv API) and replaces its rewards with a reward network's."""

    def __init__(self, env: Any, net: RewardNet, task: str, mode: str,
                 reward_scale: float = 1.0, reward_offset: float = 0.0,
                 absorb_at_completion: bool = False, num_boxes: int | None = None,
                 potential: bool = False, reward_gamma: float = 1.0,
                 potential_weight: float = DEFAULT_POTENTIAL_WEIGHT) -> None:
        self.env = env
        self.potential = bool(potential)
        self.reward_gamma = float(reward_gamma)
        self.potential_weight = float(potential_weight)
        self.absorb_at_completion = bool(absorb_at_completion)
        if num_boxes is None:
            cfg = getattr(env, "cfg", None)
            num_boxes = int(getattr(cfg, "effective_num_boxes", 0) or 0) if cfg is not None else 0
        self.num_boxes = int(num_boxes)
        self._finds: np.ndarray | None = None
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
        self._finds = np.zeros(len(self._last_obs), dtype=np.int64)
        return obs

    def step(self, actions: np.ndarray):
        """Step the wrapped env; rewards replaced by the learned reward of each transition."""
        if self._last_obs is None:
            raise RuntimeError("LearnedRewardEnv.step called before reset()")
        obs, true_rewards, flags, dones, info = self.env.step(actions)
        prev = self._last_obs
        cur = arrived_observation(obs, dones, info)
        feats = features_from_obs(self.task, prev, cur, flags, self.mode)
        rewards = ppo_reward(self.net, feats, self.reward_scale, self.reward_offset,
                             self.potential, self.reward_gamma, self.potential_weight)
        if self.absorb_at_completion and self.num_boxes > 0:
            rewards = self._absorb(rewards, flags, dones)
        info = dict(info)
        info["true_reward"] = np.asarray(true_rewards)
        self._last_obs = np.array(obs, copy=True)
        return obs, rewards.astype(np.float32), flags, dones, info

    def _absorb(self, rewards: np.ndarray, flags: np.ndarray, dones: np.ndarray) -> np.ndarray:
        """Reward 0 for robots of arenas whose task was complete before this step."""
        n = int(getattr(self.env, "num_robots", 1))
        rows = len(rewards)
        if self._finds is None or len(self._finds) != rows:
            self._finds = np.zeros(rows, dtype=np.int64)
        arena_finds = self._finds.reshape(-1, n)               # same count for every robot
        done_before = np.repeat(arena_finds[:, 0] >= self.num_boxes, n)
        rewards = np.where(done_before, 0.0, rewards)
        step_finds = np.asarray(flags, dtype=np.int64).reshape(-1, n).sum(axis=1)
        self._finds = self._finds + np.repeat(step_finds, n)
        self._finds[np.asarray(dones, dtype=bool).reshape(-1)] = 0   # auto-reset: new episode
        return rewards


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
