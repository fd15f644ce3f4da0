"""Run a policy in the simulator and keep each robot's episode as a data.types.Trajectory.

A trajectory holds the observations a robot saw in one episode, in order: the reset
observation first, then the observation after each step (the terminal one at the episode's
end). flags[t] and the true reward of step t belong to the step that arrived at obs[t]
(flags[0] = False, reward 0); the wheel command issued at obs[t] is Rollout.actions[i][t]
(the last row NaN: the episode ended before another command). This is the shape the data
loader gives for bags, so simulated and recorded data share one type and one feature path.
Episode keys are arena * EPISODE_KEY + episode, unique over a batch of arenas.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..data.types import Trajectory
from .reward_env import arrived_observation

Policy = Callable[[np.ndarray], np.ndarray]
#: episode key = arena * EPISODE_KEY + episode
EPISODE_KEY = 100_000


@dataclass
class Rollout:
    """What a policy did: trajectories, per trajectory its wheel commands and true rewards,
    finished episodes' metrics, robot-steps."""

    sequences: list[Trajectory]
    actions: list[np.ndarray] = field(default_factory=list)        # (T, 2) float32, last row NaN
    true_rewards: list[np.ndarray] = field(default_factory=list)   # (T,) float64, first entry 0
    episode_metrics: list[dict[str, Any]] = field(default_factory=list)
    robot_steps: int = 0


def _trajectory(task: str, arena: int, robot: int, episode: int, obs: np.ndarray,
                flags: np.ndarray, complete: bool, num_boxes: int, **extra: Any) -> Trajectory:
    return Trajectory.from_observations(task, obs, flags, robot=robot,
                                        episode=arena * EPISODE_KEY + episode,
                                        episode_index=episode, complete=complete,
                                        num_boxes=num_boxes, **extra)


class _Builder:
    def __init__(self, arena: int, robot: int, episode: int, obs0: np.ndarray) -> None:
        self.key = (arena, robot, episode)
        self.obs, self.flags, self.actions, self.rewards = [obs0], [False], [], [0.0]

    def add(self, action: np.ndarray, obs: np.ndarray, flag: bool, reward: float) -> None:
        self.actions.append(action)
        self.obs.append(obs)
        self.flags.append(bool(flag))
        self.rewards.append(float(reward))

    def build(self, task: str, complete: bool, num_boxes: int, out: Rollout) -> None:
        actions = np.full((len(self.obs), 2), np.nan, dtype=np.float32)
        if self.actions:
            actions[:-1] = np.asarray(self.actions, dtype=np.float32)
        out.sequences.append(_trajectory(task, *self.key, np.asarray(self.obs, dtype=np.float32),
                                         np.asarray(self.flags, dtype=bool), complete, num_boxes))
        out.actions.append(actions)
        out.true_rewards.append(np.asarray(self.rewards, dtype=np.float64))


def collect(env: Any, policy: Policy, env_steps: int, num_robots: int,
            seed: int | None = None, keep_partial: bool = True) -> Rollout:
    """Run policy for env_steps batched steps from a fresh reset; rows are arena * N + robot.

    env.step's info["true_reward"] (set by LearnedRewardEnv) is used as the true reward when
    present, else the env's own reward. Episodes cut off by env_steps are kept only when
    keep_partial is True.
    """
    if env_steps < 1:
        raise ValueError(f"collect: env_steps must be >= 1, got {env_steps}")
    obs = env.reset(seed=seed) if seed is not None else env.reset()
    obs = np.asarray(obs)
    rows = len(obs)
    episode = np.zeros(rows, dtype=np.int64)
    builders = [_Builder(i // num_robots, i % num_robots, 0, obs[i]) for i in range(rows)]
    cfg = getattr(env, "cfg", None)
    if cfg is None or not isinstance(getattr(cfg, "task", None), str):
        raise ValueError("collect: the env must carry its SimConfig as env.cfg (its task names the "
                         "trajectories; it is never guessed from the observation size)")
    task = cfg.task
    num_boxes = int(getattr(cfg, "effective_num_boxes", 0) or 0)
    out = Rollout([])
    for _ in range(env_steps):
        actions = np.asarray(policy(obs), dtype=np.float32)
        nxt, rewards, flags, dones, info = env.step(actions)
        true_r = np.asarray(info.get("true_reward", rewards), dtype=np.float64)
        dones = np.asarray(dones, dtype=bool).reshape(-1)
        cur = arrived_observation(nxt, dones, info)
        for i in range(rows):
            builders[i].add(actions[i], cur[i], flags[i], true_r[i])
        out.episode_metrics.extend(info.get("episode_metrics", []) or [])
        for i in np.nonzero(dones)[0]:
            builders[i].build(task, True, num_boxes, out)
            episode[i] += 1
            builders[i] = _Builder(i // num_robots, i % num_robots, int(episode[i]), nxt[i])
        obs = np.asarray(nxt)
    if keep_partial:
        for b in builders:
            if len(b.obs) > 1:
                b.build(task, False, num_boxes, out)
    out.robot_steps = env_steps * rows
    return out


@dataclass
class ArenaEpisode:
    """Everything a bag needs about one arena's complete episode (T = episode_steps + 1).

    Step 0 is the reset state; actions[t] / twists[t] were issued at state t (last row NaN).
    """

    arena: int
    episode: int
    seed: int
    boxes: np.ndarray          # (B, 2) box layout at the start
    poses: np.ndarray          # (T, N, 3) x, y, yaw in frame arena
    raw_light: np.ndarray      # (T, N, 8) raw counts, higher = darker
    obs: np.ndarray            # (T, N, obs_dim)
    flags: np.ndarray          # (T, N) bool
    actions: np.ndarray        # (T, N, 2) wheel commands
    twists: np.ndarray         # (T, N, 2) (v, omega) after clipping
    metrics: dict[str, Any]


def collect_episodes(world: Any, policy: Policy, seed: int) -> tuple[Rollout, list[ArenaEpisode]]:
    """Run one complete episode in every arena of a SwarmWorld (no auto-reset in between).

    Returns the per-robot Rollout (trajectories with poses and (v, omega) commands) and the
    per-arena ArenaEpisode records a bag is written from (all robots of one arena at once).
    """
    from epuck_sim.kinematics import wheels_to_twist

    world.reset(seed=seed)
    m, n = world.num_arenas, world.num_robots
    steps = world.cfg.episode_steps
    boxes = np.array(world.boxes, copy=True)
    poses, raw, obs, flags = [world.poses.copy()], [world.raw_light.copy()], \
        [world.observations.copy()], [world.flags.copy()]
    acts, twists, rewards = [], [], [np.zeros((m, n))]
    for _ in range(steps):
        o = obs[-1].reshape(m * n, -1)
        a = np.asarray(policy(o), dtype=np.float32).reshape(m, n, 2)
        v, w = wheels_to_twist(a)
        world.step(v, w)
        acts.append(a)
        twists.append(np.stack([v, w], axis=-1))
        poses.append(world.poses.copy())
        raw.append(world.raw_light.copy())
        obs.append(world.observations.copy())
        flags.append(world.flags.copy())
        rewards.append(world.rewards.copy())
    metrics = world.episode_metrics()
    nan_row = np.full((1, m, n, 2), np.nan, dtype=np.float32)
    acts_a = np.concatenate([np.asarray(acts, dtype=np.float32), nan_row])
    twists_a = np.concatenate([np.asarray(twists, dtype=np.float32), nan_row])
    poses_a, raw_a, obs_a = np.asarray(poses), np.asarray(raw), np.asarray(obs)
    flags_a, rew_a = np.asarray(flags, dtype=bool), np.asarray(rewards)
    flags_a[0] = False          # no step arrived at the reset state
    task = world.cfg.task
    num_boxes = int(getattr(world.cfg, "effective_num_boxes", 0) or 0)
    out = Rollout([], episode_metrics=metrics, robot_steps=steps * m * n)
    episodes = []
    for a in range(m):
        ep = int(metrics[a].get("episode", 0))
        episodes.append(ArenaEpisode(a, ep, seed, boxes[a], poses_a[:, a], raw_a[:, a], obs_a[:, a],
                                     flags_a[:, a], acts_a[:, a], twists_a[:, a], metrics[a]))
        for r in range(n):
            out.sequences.append(_trajectory(task, a, r, ep, obs_a[:, a, r].astype(np.float32),
                                             flags_a[:, a, r], True, num_boxes,
                                             poses=poses_a[:, a, r], cmd=twists_a[:, a, r]))
            out.actions.append(acts_a[:, a, r])
            out.true_rewards.append(rew_a[:, a, r].astype(np.float64))
    return out, episodes
