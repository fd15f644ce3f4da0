"""`BatchedSwarmEnv`: M arenas x N robots as one flat batch for a single shared policy.

Row i of every array is robot ``i % N`` of arena ``i // N``. Episodes end by time limit
only (truncation); a finished arena is reset at once, so the returned observation is already
the first of its next episode and the last one is kept in ``info["terminal_observation"]``.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .config import SimConfig
from .constants import ACTION_DIM
from .kinematics import wheels_to_twist
from .world import SwarmWorld


class BatchedSwarmEnv:
    """Flat-array training env over a :class:`SwarmWorld` with per-arena auto-reset."""

    def __init__(self, cfg: SimConfig, num_arenas: int = 1, seed: int | None = None) -> None:
        self.cfg = cfg
        self.world = SwarmWorld(cfg, num_arenas=num_arenas, seed=seed)
        self.num_arenas = self.world.num_arenas
        self.num_robots = cfg.num_robots
        self.num_envs = self.num_arenas * self.num_robots
        self.obs_dim = cfg.obs_dim
        self.act_dim = ACTION_DIM
        self.obs_low, self.obs_high = cfg.task_spec.observation_bounds(cfg.arena_size)
        self.act_low = -np.ones(ACTION_DIM, dtype=np.float32)
        self.act_high = np.ones(ACTION_DIM, dtype=np.float32)
        self._obs = self._flat_obs()

    def _flat_obs(self) -> np.ndarray:
        return self.world.observations.reshape(self.num_envs, self.obs_dim)

    @property
    def seed(self) -> int:
        """Seed of the underlying world."""
        return self.world.seed

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every arena (seeded like :meth:`SwarmWorld.reset`); returns obs (M*N, obs_dim)."""
        self.world.reset(seed)
        self._obs = self._flat_obs()
        return self._obs.copy()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply wheel commands (M*N, 2) in [-1, 1]; NaN/inf rows stop their robot.

        Returns obs (M*N, obs_dim) float32, rewards (M*N,) float32, flags (M*N,) bool,
        dones (M*N,) bool and info with "prev_observation", "terminal_observation" (the
        pre-reset observation of every row; equal to obs for rows that did not finish),
        "episode_metrics" (list of finished arenas' metric dicts) and "truncated" (= dones).
        """
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, ACTION_DIM):
            raise ValueError(f"BatchedSwarmEnv.step: actions must have shape ({self.num_envs}, {ACTION_DIM}) "
                             f"(got {a.shape})")
        v, w = wheels_to_twist(a)
        world = self.world
        world.step(v.reshape(self.num_arenas, self.num_robots), w.reshape(self.num_arenas, self.num_robots))
        prev_obs = self._obs
        obs = self._flat_obs()
        rewards = world.rewards.reshape(-1).astype(np.float32)
        flags = world.flags.reshape(-1).copy()
        arena_done = world.arena_done.copy()
        dones = np.repeat(arena_done, self.num_robots)
        info: dict[str, Any] = {"prev_observation": prev_obs, "terminal_observation": obs.copy(),
                                "episode_metrics": [], "truncated": dones.copy()}
        if arena_done.any():
            finished = np.nonzero(arena_done)[0]
            metrics = world.episode_metrics()
            info["episode_metrics"] = [metrics[m] for m in finished]
            world.reset_arenas(finished)
            obs = self._flat_obs()
        self._obs = obs
        return obs.copy(), rewards, flags, dones, info

    def close(self) -> None:
        """Nothing to release; present for API symmetry with Gymnasium vector envs."""
