"""An SB3 `VecEnv` over the project's batched simulator: every robot of every arena is one env.

This is parameter sharing as swarm-train does it: one policy acts for all M x N robots, each
robot-step is one transition. Observation and action spaces are swarm-train's (searching:
8 brightness values in [0, 1]; navigation: D in [0, arena diagonal] m and theta in
[-pi, pi]; actions: (left, right) wheel commands in [-1, 1]). Episodes end by time limit
only, so every finished env reports ``TimeLimit.truncated`` and its
``terminal_observation``: SB3's PPO then bootstraps the value of the last state, as
swarm-train does. Needs stable-baselines3, which the product does not depend on, so it lives
here and runs in the peers environment (bench/peers/.venv).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv


class SwarmVecEnv(VecEnv):
    """M arenas x N robots of :class:`BatchedSwarmEnv` as M*N SB3 envs (row = arena * N + robot).

    step_wait returns the simulator's hand-made reward (reward wrappers such as imitation's
    replace it) and, per env, info {"task_flag", "TimeLimit.truncated", and on the last step
    of an episode "terminal_observation" and, for the arena's robot 0, "episode_metrics"}.
    """

    def __init__(self, cfg: SimConfig, num_arenas: int = 4, seed: int = 0) -> None:
        self.sim = BatchedSwarmEnv(cfg, num_arenas=num_arenas, seed=seed)
        self.cfg = cfg
        observation_space = spaces.Box(self.sim.obs_low, self.sim.obs_high, dtype=np.float32)
        action_space = spaces.Box(self.sim.act_low, self.sim.act_high, dtype=np.float32)
        self.render_mode = None
        super().__init__(self.sim.num_envs, observation_space, action_space)
        self._actions: np.ndarray | None = None
        self._next_seed: int | None = seed
        self.finished_metrics: list[dict[str, Any]] = []
        """Metrics of every arena-episode finished so far (what swarm-train logs as 'metric')."""

    # -- the VecEnv protocol ------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Reset every arena; the first reset uses the constructor's seed, later ones the
        one given to :meth:`seed` (if any) or the world's own stream."""
        obs = self.sim.reset(seed=self._next_seed)
        self._next_seed = None
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        if a.shape[1] != self.sim.act_dim:
            raise ValueError(f"SwarmVecEnv.step_async: actions must be ({self.num_envs}, "
                             f"{self.sim.act_dim}), got {np.shape(actions)}")
        self._actions = np.clip(a, -1.0, 1.0)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("SwarmVecEnv.step_wait called before step_async")
        obs, rewards, flags, dones, info = self.sim.step(self._actions)
        self._actions = None
        infos: list[dict[str, Any]] = [{"task_flag": bool(f)} for f in flags]
        if dones.any():
            term = info["terminal_observation"]
            n = self.sim.num_robots
            for i in np.nonzero(dones)[0]:
                infos[i]["terminal_observation"] = term[i].astype(np.float32)
                infos[i]["TimeLimit.truncated"] = True
            finished_arenas = sorted({int(i) // n for i in np.nonzero(dones)[0]})
            for arena, metrics in zip(finished_arenas, info["episode_metrics"]):
                infos[arena * n]["episode_metrics"] = metrics
            self.finished_metrics.extend(info["episode_metrics"])
        return (obs.astype(np.float32), rewards.astype(np.float32), dones.astype(bool), infos)

    def close(self) -> None:
        self.sim.close()

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Seed of the next reset (the whole batch shares one world seed)."""
        self._next_seed = seed
        return [seed] * self.num_envs

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        result = getattr(self, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)
