"""`BatchedSwarmEnv`: M arenas x N robots as one flat batch for a single shared policy.

Row i of every array is robot ``i % N`` of arena ``i // N``. Episodes end by time limit
only (truncation); a finished arena is reset at once, so the returned observation is already
the first of its next episode and the last one is kept in ``info["terminal_observation"]``.

With ``fresh_physics=True`` (what `swarm-train` uses) an auto-reset in which every arena ends
together is a full :meth:`SwarmWorld.reset`: a fresh pymunk space, as at the first episode.
Then every such episode start is determined by a few numbers (`SwarmWorld.episode_start`),
and :meth:`snapshot` / :meth:`restore` can save and rebuild the env exactly: that start plus
the actions stepped since (at most one episode of them), replayed on restore.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .config import SimConfig
from .constants import ACTION_DIM
from .files import json_round_trip
from .kinematics import wheels_to_twist
from .world import SwarmWorld


class BatchedSwarmEnv:
    """Flat-array training env over a :class:`SwarmWorld` with per-arena auto-reset."""

    def __init__(self, cfg: SimConfig, num_arenas: int = 1, seed: int | None = None,
                 fresh_physics: bool = False) -> None:
        self.cfg = cfg
        self.fresh_physics = bool(fresh_physics)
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
        self._actions: list[np.ndarray] = []     # every step's actions since the world's last full reset
        self._replayable = True                  # False once an auto-reset kept the old space

    def _flat_obs(self) -> np.ndarray:
        return self.world.observations.reshape(self.num_envs, self.obs_dim)

    @property
    def seed(self) -> int:
        """Seed of the underlying world."""
        return self.world.seed

    def reset(self, seed: int | None = None) -> np.ndarray:
        """Reset every arena (seeded like :meth:`SwarmWorld.reset`); returns obs (M*N, obs_dim)."""
        self.world.reset(seed)
        self._actions.clear()
        self._replayable = True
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
        if self._replayable:
            self._actions.append(a.copy())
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
            if self.fresh_physics and arena_done.all():
                world.reset()                  # a fresh space: this start is a few numbers
                self._actions.clear()
            else:
                world.reset_arenas(finished)   # same space: replayable only from the last full reset
                self._replayable = self.fresh_physics and self._replayable
                if not self._replayable:
                    self._actions.clear()
            obs = self._flat_obs()
        self._obs = obs
        return obs.copy(), rewards, flags, dones, info

    def snapshot(self) -> tuple[dict[str, Any], np.ndarray] | None:
        """(JSON-able state, actions (T, M*N, 2) float64) from which :meth:`restore` rebuilds
        this env bit for bit: the world's last full reset and the T actions stepped since
        (T < episode_steps with fresh_physics). None when that is impossible: without
        fresh_physics once an auto-reset has happened since the last reset()."""
        if not self._replayable:
            return None
        actions = (np.stack(self._actions) if self._actions
                   else np.zeros((0, self.num_envs, ACTION_DIM), dtype=np.float64))
        state = {"num_arenas": self.num_arenas, "fresh_physics": self.fresh_physics,
                 "sim_config": json_round_trip(self.cfg.to_dict()), "world": self.world.episode_start()}
        return state, actions

    def restore(self, state: dict[str, Any], actions: np.ndarray) -> np.ndarray:
        """Rebuild the env a :meth:`snapshot` describes (replaying its actions); returns the
        current observation (M*N, obs_dim). ValueError names what does not fit this env."""
        if not isinstance(state, dict):
            raise ValueError(f"BatchedSwarmEnv.restore: state must be a dict (got {type(state).__name__})")
        mine = {"num_arenas": self.num_arenas, "fresh_physics": self.fresh_physics,
                "sim_config": json_round_trip(self.cfg.to_dict())}
        differ = sorted(k for k, v in mine.items() if state.get(k) != v)
        if "sim_config" in differ and isinstance(state.get("sim_config"), dict):
            fields = sorted(k for k in {*mine["sim_config"], *state["sim_config"]}
                            if mine["sim_config"].get(k) != state["sim_config"].get(k))
            differ[differ.index("sim_config")] = f"sim_config ({', '.join(fields)})"
        if differ:
            raise ValueError(f"BatchedSwarmEnv.restore: the saved env differs from this one in {', '.join(differ)}")
        a = np.asarray(actions)
        if a.dtype != np.float64 or a.ndim != 3 or a.shape[1:] != (self.num_envs, ACTION_DIM):
            raise ValueError(f"BatchedSwarmEnv.restore: actions must be float64 of shape (T, {self.num_envs}, "
                             f"{ACTION_DIM}) (got {a.dtype} {a.shape})")
        self.world.restore_episode_start(state.get("world"))
        self._actions.clear()
        self._replayable = True
        self._obs = self._flat_obs()
        for row in a:
            self.step(row)
        return self._obs.copy()

    def close(self) -> None:
        """Nothing to release; present for API symmetry with Gymnasium vector envs."""
