"""Gymnasium single-robot environment over `SwarmWorld`, so standard RL libraries can drive it.

One robot (index `controlled_robot`) is the agent; any other robots in the arena follow a
fixed behaviour ("still", "random" or a callable). Importing this module registers
``EpuckSwarm/Searching-v0`` and ``EpuckSwarm/Navigation-v0``; ``import epuck_sim`` alone does
not import gymnasium. Without importing first, use ``gymnasium.make("epuck_sim.gym_env:EpuckSwarm/Searching-v0")``.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Union

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .config import SimConfig
from .constants import ACTION_DIM, CONTROL_PERIOD
from .kinematics import wheels_to_twist
from .render import WorldView
from .tasks import task_names
from .world import SwarmWorld

OtherRobots = Union[str, Callable[[np.ndarray], np.ndarray]]
"""How robots other than the agent move: "still", "random", or obs (K, d) -> actions (K, 2)."""



def env_id(task: str) -> str:
    """The Gymnasium id of a task's single-robot env: EpuckSwarm/<Task>-v0."""
    return f"EpuckSwarm/{task.capitalize()}-v0"


def make_config(task: str | None, config: SimConfig | None, defaults: dict[str, Any],
                overrides: dict[str, Any]) -> SimConfig:
    """Resolve the (task, config, field overrides) constructor arguments into one SimConfig.

    `defaults` apply only when no config is given (e.g. num_robots=1 for the single-robot env).
    """
    if config is not None:
        if not isinstance(config, SimConfig):
            raise TypeError(f"config must be a SimConfig, got {type(config).__name__}")
        if task is not None and task != config.task:
            raise ValueError(f"task={task!r} contradicts config.task={config.task!r}")
        return config.replace(**overrides) if overrides else config
    fields = {**defaults, **overrides}
    if task is not None:
        fields["task"] = task
    return SimConfig(**fields)


def observation_space_for(cfg: SimConfig) -> spaces.Box:
    """Box of one robot's observation: the task's parts (brightness in [0, 1], (D, theta)).

    D is bounded by the arena diagonal (the largest distance a robot can be from P).
    """
    low, high = cfg.task_spec.observation_bounds(cfg.arena_size)
    return spaces.Box(low, high, dtype=np.float32)


def action_space_for() -> spaces.Box:
    """Box of one robot's action: (left, right) wheel commands in [-1, 1]."""
    return spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)


def check_action(action: Any, who: str) -> np.ndarray:
    """Validate one robot's action and return it as a float64 (2,) array; errors name `who`."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action for {who}: not numeric ({action!r})") from None
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"action for {who}: expected shape ({ACTION_DIM},) (left, right wheel), got {a.shape}")
    return a


def plain(value: Any) -> Any:
    """JSON- and comparison-friendly copy of metrics: numpy -> Python, non-finite floats -> None."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


class EpuckEnv(gym.Env[np.ndarray, np.ndarray]):
    """One E-puck in the arena of a registered task, as a Gymnasium environment.

    Observation: the task's parts in its order (Task.observation_parts: searching the 8
    brightness values, navigation (D, theta), foraging both and the carrying state).
    Action: (left, right) wheel commands in [-1, 1], mapped by `wheels_to_twist`.
    Reward: the task's hand-made reward (Task.reward). `terminated` is always False (the
    tasks have no terminal state); `truncated` is True at `config.episode_steps`.
    Info: task_flag, step, time_s and the task's progress values (Task.progress) every step;
    episode_metrics (SwarmWorld.episode_metrics) on the last step.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1.0 / CONTROL_PERIOD, 3)}

    def __init__(self, task: str | None = None, config: SimConfig | None = None,
                 controlled_robot: int = 0, other_robots: OtherRobots = "still",
                 render_mode: str | None = None, render_width: int = 640,
                 **config_fields: Any) -> None:
        self.config = make_config(task, config, {"num_robots": 1}, config_fields)
        n = self.config.num_robots
        if not 0 <= controlled_robot < n:
            raise ValueError(f"controlled_robot={controlled_robot} out of range for num_robots={n}")
        if not (callable(other_robots) or other_robots in ("still", "random")):
            raise ValueError(f"other_robots must be 'still', 'random' or a callable, got {other_robots!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {render_mode!r}")
        self.controlled_robot = controlled_robot
        self.other_robots = other_robots
        self.render_mode = render_mode
        self.render_width = render_width
        self.observation_space = observation_space_for(self.config)
        self.action_space = action_space_for()
        self.world = SwarmWorld(self.config, num_arenas=1, seed=0)
        self._others = np.array([i for i in range(n) if i != controlled_robot], dtype=np.int64)
        self._needs_reset = True
        self._view = WorldView(width_px=render_width)

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode; the layout comes from `seed` (or the env's seeded RNG stream)."""
        super().reset(seed=seed)
        # Derive the world seed from the env RNG: same reset seed -> same episode, and a seeded
        # first reset makes every later unseeded reset reproducible too.
        self.world.reset(seed=int(self.np_random.integers(0, 2**31 - 1)))
        self._needs_reset = False
        self._view.restart(self.world)
        return self._obs(), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply wheel commands for one control period (64 ms by default)."""
        if self._needs_reset:
            raise RuntimeError("EpuckEnv.step called before reset() or after the episode ended; call reset()")
        a = check_action(action, f"robot {self.controlled_robot}")
        actions = np.zeros((self.config.num_robots, ACTION_DIM), dtype=np.float64)
        actions[self.controlled_robot] = a
        if self._others.size:
            actions[self._others] = self._other_actions()
        v, w = wheels_to_twist(actions)
        self.world.step(v[None, :], w[None, :])
        if self.render_mode is not None:  # paths are only needed for pictures
            self._view.record(self.world)
        truncated = self._step_count() >= self.config.episode_steps
        self._needs_reset = truncated
        reward = float(self.world.rewards[0, self.controlled_robot])
        return self._obs(), reward, False, truncated, self._info(final=truncated)

    def render(self) -> np.ndarray | None:
        """RGB image of the arena (render_mode "rgb_array"), with sensor rays and paths."""
        if self.render_mode is None:
            gym.logger.warn("EpuckEnv.render called without render_mode; pass render_mode='rgb_array'")
            return None
        return self._view.draw(self.world)

    def close(self) -> None:
        """Release the renderer's figure (safe to call twice)."""
        self._view.close()

    # -- helpers -------------------------------------------------------------------------
    def _step_count(self) -> int:
        return int(self.world.arena_steps[0])

    def _obs(self) -> np.ndarray:
        return np.array(self.world.observations[0, self.controlled_robot], dtype=np.float32)

    def _info(self, final: bool = False) -> dict[str, Any]:
        """Per-step task progress; the full episode metrics on the last step only (they cost
        ~60 us to build, as much as a navigation physics step)."""
        step = self._step_count()
        i = self.controlled_robot
        info: dict[str, Any] = {"task_flag": bool(self.world.flags[0, i]), "step": step,
                                "time_s": step * self.config.control_period}
        info.update(self.config.task_spec.progress(self.world, 0, i))
        if final:
            info["episode_metrics"] = plain(self.world.episode_metrics()[0])
        return info

    def _other_actions(self) -> np.ndarray:
        k = self._others.size
        if self.other_robots == "still":
            return np.zeros((k, ACTION_DIM))
        if self.other_robots == "random":
            return self.np_random.uniform(-1.0, 1.0, size=(k, ACTION_DIM))
        obs = np.asarray(self.world.observations[0, self._others], dtype=np.float32)
        out = np.asarray(self.other_robots(obs), dtype=np.float64)
        if out.shape != (k, ACTION_DIM):
            raise ValueError(f"other_robots callable returned shape {out.shape}, expected ({k}, {ACTION_DIM})")
        return out


def register_envs() -> None:
    """Register one Gymnasium id per registered task (idempotent; call again after registering
    a task of your own)."""
    for task in task_names():
        if env_id(task) not in gym.registry:
            gym.register(id=env_id(task), entry_point="epuck_sim.gym_env:EpuckEnv", kwargs={"task": task})


register_envs()
