"""Observation-action pairs of demonstrations, for behaviour cloning and other baselines.

IRL learns from states only; baselines that imitate actions need what the expert did in each
state. A :class:`Transitions` holds, per demonstrated step, the actor's observation (what
``policy_node`` feeds its actor: searching the 8 brightness values, navigation (D, theta)
from the pose and the episode's goal) and the recorded ``cmd_vel`` turned into the actor's
action space (left, right wheel commands in [-1, 1]).

Time alignment: the loader gives ``Trajectory.cmd[t]`` = the command published after the
robot observed step t (the policy answers every observation), so obs[t] pairs with cmd[t]
(checked against the shipped expert actor in tests/irl/test_transfer_bc.py).

Twist -> action: ``epuck_sim.kinematics.twist_to_wheels``, the inverse of the mapping the
actor's output goes through. The mapping from actions to twists is not one-to-one (v < 0
is clipped to 0, |omega| to 3.14 rad/s), so a recorded twist maps to the wheel command that
reproduces it exactly; wheels_to_twist(twist_to_wheels(v, w)) == (v, w) for every twist
inside the limits. Steps without a command (NaN rows) are left out and counted.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np
from epuck_sim.kinematics import twist_to_wheels

from .types import Trajectory


@dataclass(frozen=True)
class Transitions:
    """obs (n, obs_dim) float32, acts (n, 2) float32 wheel commands in [-1, 1], and where
    each pair came from (index of its trajectory in the input, step within it)."""

    task: str
    obs: np.ndarray
    acts: np.ndarray
    trajectory: np.ndarray     # (n,) int index into the trajectories given
    step: np.ndarray           # (n,) int step t of obs[t] within its trajectory
    missing: int = 0           # demonstrated steps without a recorded command (left out)
    without_cmd: int = 0       # trajectories that carry no commands at all (left out)

    def __post_init__(self) -> None:
        n = len(self.obs)
        for name, arr in (("acts", self.acts), ("trajectory", self.trajectory), ("step", self.step)):
            if len(arr) != n:
                raise ValueError(f"Transitions.{name} has {len(arr)} rows, obs has {n}")
        if self.acts.ndim != 2 or self.acts.shape[1] != 2:
            raise ValueError(f"Transitions.acts must have shape (n, 2), got {self.acts.shape}")

    def __len__(self) -> int:
        return len(self.obs)

    @property
    def obs_dim(self) -> int:
        """Observation size (searching 8, navigation 2)."""
        return int(self.obs.shape[1])


def transitions_from_trajectories(trajectories: Iterable[Trajectory]) -> Transitions:
    """(observation, action) pairs of every step with a recorded command.

    Raises ValueError when no trajectory has commands (the bags were recorded without
    cmd_vel) or the trajectories mix tasks."""
    trajs = list(trajectories)
    if not trajs:
        raise ValueError("transitions_from_trajectories: no trajectories given")
    tasks = {t.task for t in trajs}
    if len(tasks) > 1:
        raise ValueError(f"transitions_from_trajectories: trajectories of several tasks {sorted(tasks)}")
    obs, acts, which, steps = [], [], [], []
    missing = without = 0
    for i, tr in enumerate(trajs):
        if tr.cmd is None:
            without += 1
            continue
        ok = np.isfinite(tr.cmd).all(axis=1)
        missing += int((~ok).sum())
        idx = np.nonzero(ok)[0]
        obs.append(np.asarray(tr.observations, dtype=np.float32)[idx])
        acts.append(twist_to_wheels(tr.cmd[idx, 0], tr.cmd[idx, 1]).astype(np.float32))
        which.append(np.full(len(idx), i, dtype=np.int64))
        steps.append(idx.astype(np.int64))
    if not obs or not sum(len(o) for o in obs):
        bags = sorted({t.bag for t in trajs})
        raise ValueError(f"no recorded commands (cmd_vel) in {', '.join(bags) or 'the trajectories'}: "
                         "behaviour cloning needs them")
    return Transitions(task=tasks.pop(), obs=np.concatenate(obs), acts=np.concatenate(acts),
                       trajectory=np.concatenate(which), step=np.concatenate(steps),
                       missing=missing, without_cmd=without)
