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

Documented deviations, all off by default here (the loop's IRLConfig turns some on for
box arenas; docs/irl.md):
* reward_baseline="still" / "potential" (ppo_reward): the step's learned reward minus that
  of staying put, or a gamma-shaped learned potential plus the learned flag value.
* reward_form="log_d": PPO sees scale * log sigmoid(R_omega) = scale * log D (always < 0)
  instead of the logit R_omega; same network, a monotone transform of its output.
* absorb_at_completion=True: once an arena's finds add up to its box count (task complete,
  from flags and the arena's box count only), every later step of that arena's episode is
  an absorbing state with reward 0. With log D < 0 elsewhere, finishing the task sooner is
  worth more, as for an expert whose demonstration ends at completion (trimmed data).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from policy_node.irl_features import features_from_obs
from ..reward_net import RewardNet

REWARD_FORMS = ("logit", "log_d")
BASELINES = ("none", "still", "potential")
#: weight of the shaping part of the "potential" baseline (IRLConfig's default; docs/irl.md)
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


def reward_transform(raw: np.ndarray, form: str) -> np.ndarray:
    """R_omega (the discriminator logit) -> the quantity PPO's reward is a rescaling of."""
    raw = np.asarray(raw, dtype=np.float64)
    if form == "logit":
        return raw
    if form == "log_d":
        return -np.logaddexp(0.0, -raw)          # log sigmoid(R), stable
    raise ValueError(f"reward form must be one of {REWARD_FORMS}, got {form!r}")


def ppo_reward(net: RewardNet, feats: np.ndarray, form: str = "logit", scale: float = 1.0,
               offset: float = 0.0, baseline: str = "none", gamma: float = 1.0,
               potential_weight: float = DEFAULT_POTENTIAL_WEIGHT) -> np.ndarray:
    """The reward PPO sees for feature rows: scale * (u(feats) - offset), where
    u = transform(R_omega(feats)) (baseline "none"), or with baseline "still"
    u = transform(R_omega(feats)) - transform(R_omega(still_rows(feats))): what the step earns
    over staying where the robot was. Standing still without a flag then earns exactly 0
    whatever the state, so a reward of state *level* (brightness) cannot be farmed by
    hovering. With baseline "potential"
    u = gamma * Phi(s_t) - Phi(s_{t-1}) + [transform(R(feats)) - transform(R(feats with flag 0))],
    Phi(s) = transform(R(stay at s, no flag)): potential-based shaping (Ng et al. 1999; with
    PPO's gamma it leaves the optimal policy to the flag term alone, so neither hovering nor
    cycling can be farmed) plus the learned value of the flag; potential_weight scales the
    shaping part (0: the learned flag value alone)."""
    T = lambda rows: reward_transform(net.reward(rows), form)
    if baseline == "none":
        u = T(feats)
    elif baseline == "still":
        u = T(feats) - T(still_rows(feats))
    elif baseline == "potential":
        # potential Phi(s) = u(stay at s, no flag): Phi(s_t) - Phi(s_{t-1}) telescopes along
        # any path (no cycle earns anything), plus what the flag adds to this transition
        u = (potential_weight * (gamma * T(arrived_still_rows(feats)) - T(still_rows(feats)))
             + T(feats) - T(unflagged_rows(feats)))
    else:
        raise ValueError(f"baseline must be one of {BASELINES}, got {baseline!r}")
    return (scale * (u - offset)).astype(np.float32)


class LearnedRewardEnv:
    """Wraps env (BatchedSwarmEnv API) and replaces its rewards with a reward network's."""

    def __init__(self, env: Any, net: RewardNet, task: str, mode: str,
                 reward_scale: float = 1.0, reward_offset: float = 0.0,
                 reward_form: str = "logit", absorb_at_completion: bool = False,
                 num_boxes: int | None = None, reward_baseline: str = "none",
                 reward_gamma: float = 1.0,
                 potential_weight: float = DEFAULT_POTENTIAL_WEIGHT) -> None:
        if reward_form not in REWARD_FORMS:
            raise ValueError(f"reward_form must be one of {REWARD_FORMS}, got {reward_form!r}")
        if reward_baseline not in BASELINES:
            raise ValueError(f"reward_baseline must be one of {BASELINES}, got {reward_baseline!r}")
        self.env = env
        self.reward_form = reward_form
        self.reward_baseline = reward_baseline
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
        rewards = ppo_reward(self.net, feats, self.reward_form, self.reward_scale,
                             self.reward_offset, self.reward_baseline, self.reward_gamma,
                             self.potential_weight)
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
