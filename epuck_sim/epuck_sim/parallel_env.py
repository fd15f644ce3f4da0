"""PettingZoo parallel environment over `SwarmWorld`: every robot is an agent, dicts keyed by name.

Agents are the robot namespaces (epuck_0, epuck_1, ...), the same names the ROS graph uses.
All robots step together; an episode ends for all of them at `config.episode_steps`
(truncation), after which `agents` is empty until the next `reset`.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .config import SimConfig
from .constants import ACTION_DIM, CONTROL_PERIOD
from .gym_env import action_space_for, check_action, make_config, observation_space_for, plain
from .kinematics import wheels_to_twist
from .render import WorldView, robot_names
from .world import SwarmWorld


class EpuckParallelEnv(ParallelEnv[str, np.ndarray, np.ndarray]):
    """A swarm of E-pucks in one arena; observations, actions and rewards per robot name."""

    metadata = {"name": "epuck_swarm_v0", "render_modes": ["rgb_array"],
                "render_fps": round(1.0 / CONTROL_PERIOD, 3), "is_parallelizable": True}

    def __init__(self, task: str | None = None, config: SimConfig | None = None,
                 render_mode: str | None = None, render_width: int = 640, **config_fields: Any) -> None:
        self.config = make_config(task, config, {}, config_fields)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {render_mode!r}")
        self.render_mode = render_mode
        self.render_width = render_width
        self.possible_agents = list(robot_names(self.config.num_robots))
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        # One space object per robot (equal, not shared), so seeding one robot's space
        # does not change the samples of another.
        self.observation_spaces = {a: observation_space_for(self.config) for a in self.possible_agents}
        self.action_spaces = {a: action_space_for() for a in self.possible_agents}
        n = self.config.num_robots
        h = self.config.arena_size / 2
        self.state_space = spaces.Box(np.tile(np.array([-h, -h, -np.pi], np.float32), n),
                                      np.tile(np.array([h, h, np.pi], np.float32), n), dtype=np.float32)
        self.world = SwarmWorld(self.config, num_arenas=1, seed=0)
        self._rng = np.random.default_rng()
        self._view = WorldView(width_px=render_width)

    # -- spaces (the same object every call, as PettingZoo requires) ---------------------
    def observation_space(self, agent: str) -> spaces.Box:
        """Observation space of robot `agent` (equal for all robots)."""
        self._require_known(agent)
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """Action space of robot `agent`: (left, right) wheel commands in [-1, 1]."""
        self._require_known(agent)
        return self.action_spaces[agent]

    # -- PettingZoo API ------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start a new episode; same `seed` -> same episode. Unseeded resets continue the stream."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.world.reset(seed=int(self._rng.integers(0, 2**31 - 1)))
        self.agents = list(self.possible_agents)
        self._view.restart(self.world)
        return self._observations(), self._infos(final=False)

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, float],
                                                     dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]]:
        """Step every robot with its (left, right) wheel command; all live robots must be given one."""
        if not self.agents:
            raise RuntimeError("EpuckParallelEnv.step called with no live agents; call reset() first")
        wheel = self._action_array(actions)
        v, w = wheels_to_twist(wheel)
        self.world.step(v[None, :], w[None, :])
        if self.render_mode is not None:  # paths are only needed for pictures
            self._view.record(self.world)
        done = self._step_count() >= self.config.episode_steps
        obs = self._observations()
        rewards = {a: float(self.world.rewards[0, i]) for a, i in self._live()}
        terminations = {a: False for a in self.agents}
        truncations = {a: done for a in self.agents}
        infos = self._infos(final=done)
        if done:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state for centralised critics: every robot's (x, y, yaw), flattened."""
        return np.asarray(self.world.poses[0], dtype=np.float32).reshape(-1).copy()

    def render(self) -> np.ndarray | None:
        """RGB image of the arena (render_mode "rgb_array"), with sensor rays and paths."""
        if self.render_mode is None:
            return None
        return self._view.draw(self.world)

    def close(self) -> None:
        """Release the renderer's figure (safe to call twice)."""
        self._view.close()

    # -- helpers -------------------------------------------------------------------------
    def _require_known(self, agent: str) -> None:
        if agent not in self._index:
            raise KeyError(f"unknown robot {agent!r}; robots are {self.possible_agents}")

    def _live(self) -> list[tuple[str, int]]:
        return [(a, self._index[a]) for a in self.agents]

    def _action_array(self, actions: dict[str, Any]) -> np.ndarray:
        """Validate the action dict against the live robots and build the (N, 2) wheel array."""
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict keyed by robot name, got {type(actions).__name__}")
        unknown = sorted(set(actions) - set(self.agents), key=str)
        if unknown:
            raise ValueError(f"actions for unknown robot(s) {unknown}; live robots are {self.agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for robot(s) {missing}; every live robot needs one")
        wheel = np.zeros((self.config.num_robots, ACTION_DIM), dtype=np.float64)
        for agent, i in self._live():
            wheel[i] = check_action(actions[agent], agent)
        return wheel

    def _step_count(self) -> int:
        return int(self.world.arena_steps[0])

    def _observations(self) -> dict[str, np.ndarray]:
        obs = np.asarray(self.world.observations[0], dtype=np.float32)
        return {a: obs[i].copy() for a, i in self._live()}

    def _infos(self, final: bool) -> dict[str, dict[str, Any]]:
        step = self._step_count()
        infos: dict[str, dict[str, Any]] = {}
        metrics = plain(self.world.episode_metrics()[0]) if final else None
        for a, i in self._live():
            info: dict[str, Any] = {"task_flag": bool(self.world.flags[0, i]), "step": step}
            if final:
                info["episode_metrics"] = metrics
            infos[a] = info
        return infos


def parallel_env(**kwargs: Any) -> EpuckParallelEnv:
    """PettingZoo-style factory: `parallel_env(task="navigation", num_robots=5)`."""
    return EpuckParallelEnv(**kwargs)
