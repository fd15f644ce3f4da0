"""The expert bags as `imitation` trajectories: the same demonstrations swarm-irl learns from.

Bags are read by the project's loader (irl_trainer.loop.load_expert: the contract checks,
the arena description, the completeness accounts), so the peers see exactly the robot-episodes
swarm-irl sees. Each robot-episode becomes one ``imitation.data.types.Trajectory`` whose
observations are what the simulator (and so the peers' policy) observes: searching the 8
brightness values, navigation (D, theta).

Actions. The peers' reward and discriminator networks see states only (as swarm-irl's
reward does), but `imitation` needs an action per transition: GAIL ignores it with a
state-only discriminator, AIRL uses it in its policy term log pi(a|s). The bags record each
robot's cmd_vel, so the action is the wheel command that gives that twist
(epuck_sim.kinematics.twist_to_wheels, the inverse of the actor's mapping). A step whose
command the bag lacks (the shipped navigation bags miss a few per robot-episode) gets the
robot's previous command, since a robot keeps driving on its last cmd_vel (the e-puck
driver has no command timeout), or the next one at the very start; these steps are counted
(PeerDemos.held_actions) and logged. A robot-episode without any command is refused.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from imitation.data import types as itypes

from epuck_sim.kinematics import twist_to_wheels

log = logging.getLogger("peers.demos")


class DemoError(ValueError):
    """Demonstrations that cannot become imitation trajectories; names the robot-episode."""


@dataclass
class PeerDemos:
    """What the peers learn from, with the project's view of the same data."""

    trajectories: list[itypes.Trajectory]
    expert: Any                  # irl_trainer.loop.ExpertData (features, scores, arena)
    transitions: int
    held_actions: int = 0        # steps whose missing command was taken from a neighbour

    @property
    def arena(self) -> Any:
        return self.expert.arena


def hold_missing(cmd: np.ndarray) -> tuple[np.ndarray, int]:
    """Rows with a non-finite value take the previous finite row (the next one before the
    first); returns the filled copy and how many rows were filled."""
    cmd = np.array(cmd, dtype=np.float64)
    ok = np.isfinite(cmd).all(axis=1)
    missing = int((~ok).sum())
    if missing == 0:
        return cmd, 0
    if not ok.any():
        raise DemoError("no command at all")
    idx = np.where(ok, np.arange(len(cmd)), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.argmax(ok))
    return cmd[idx], missing


def trajectory_to_imitation(t: Any) -> tuple[itypes.Trajectory, int]:
    """One project Trajectory (irl_trainer.data.types) -> imitation Trajectory.

    obs (T, obs_dim) float32; acts (T-1, 2): the wheel commands of the commands issued at
    steps 0..T-2 (the command of step t moves the robot to the state of step t+1); the
    episode ended by time limit (terminal=False, as the simulator truncates). Also returns
    how many commands were held over (hold_missing).
    """
    name = f"{t.bag} {t.robot_name} episode {t.episode_index}"
    obs = np.asarray(t.observations, dtype=np.float32)
    if len(obs) < 2:
        raise DemoError(f"{name}: {len(obs)} step(s), a trajectory needs at least 2")
    if not np.isfinite(obs).all():
        raise DemoError(f"{name}: non-finite observation at step {int(np.argwhere(~np.isfinite(obs))[0, 0])}")
    if t.cmd is None:
        raise DemoError(f"{name}: the bag recorded no cmd_vel, AIRL needs the expert's actions")
    try:
        cmd, held = hold_missing(np.asarray(t.cmd[:-1], dtype=np.float64))
    except DemoError as exc:
        raise DemoError(f"{name}: {exc}, AIRL needs the expert's actions") from None
    acts = twist_to_wheels(cmd[:, 0], cmd[:, 1]).astype(np.float32)
    return itypes.Trajectory(obs=obs, acts=acts, infos=None, terminal=False), held


def load_peer_demos(bags: Sequence[str | Path], task: str) -> PeerDemos:
    """Read expert bags (or folders of bags) with the project's loader; complete
    robot-episodes only, as swarm-irl trains on."""
    from irl_trainer.loop import load_expert
    expert = load_expert([Path(b) for b in bags], task, "continuous")
    converted = [trajectory_to_imitation(t) for t in expert.sequences]
    trajs = [c[0] for c in converted]
    held = int(sum(c[1] for c in converted))
    transitions = int(sum(len(t.acts) for t in trajs))
    log.info("peer demos: %d robot-episodes, %d transitions; %d steps without a recorded "
             "command took the robot's previous command", len(trajs), transitions, held)
    return PeerDemos(trajs, expert, transitions, held)
