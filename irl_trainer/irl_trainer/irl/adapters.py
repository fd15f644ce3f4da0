"""Thin adapters onto the other packages' public APIs, in one place.

The loop talks to the simulator (BatchedSwarmEnv), PPO (policy_node.train.train), the
actor (ActorPolicy) and the bag layer (write_rollout_bag, the data loader) only through
these functions, so an interface change elsewhere is absorbed here.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from epuck_sim.config import SimConfig

from .rollouts import Rollout
from ..features import normalise_raw
from .sequences import StateSequence, from_observations


def make_env(sim_cfg: SimConfig, num_arenas: int, seed: int) -> Any:
    """The batched embedded simulator (M arenas x N robots, auto-reset)."""
    from epuck_sim.vec_env import BatchedSwarmEnv
    return BatchedSwarmEnv(sim_cfg, num_arenas=num_arenas, seed=seed)


def make_world(sim_cfg: SimConfig, num_arenas: int, seed: int) -> Any:
    """The simulator core without auto-reset (for complete, bag-ready episodes)."""
    from epuck_sim.world import SwarmWorld
    return SwarmWorld(sim_cfg, num_arenas=num_arenas, seed=seed)


def train_policy(ppo_cfg: Any, env: Any, init_actor: Any | None, out_dir: Path,
                 progress: bool) -> Any:
    """Run PPO on env and return an ActorPolicy; warm-starts from init_actor when given.

    PPO's own periodic evaluation is switched off (the loop evaluates on its own seeds) and
    so is resuming, so a rerun into the same folder starts fresh.
    """
    from policy_node.train import train
    return train(ppo_cfg, env, out_dir=out_dir, progress=progress, eval_fn=_no_eval,
                 init_actor=init_actor, resume=False).policy


def _no_eval(policy: Any) -> dict:
    return {}


def load_actor_policy(path: str | Path) -> Any:
    """ActorPolicy from an actor.safetensors file."""
    from policy_node.actor import load_actor
    return load_actor(path)


def rollout_to_sequences(task: str, rollout: Rollout, num_boxes: int = 0) -> list[StateSequence]:
    """Simulated rollout -> StateSequence list (episode key = arena * 100000 + episode).

    num_boxes: boxes in the arenas (SimConfig.effective_num_boxes), kept on each sequence
    for trimming at task completion."""
    return [from_observations(task, s.obs, s.flags, s.arena * 100000 + s.episode, s.robot,
                              s.complete, num_boxes) for s in rollout.sequences]


def write_states_bag(path: Path, task: str, episodes: list[Any], sim_cfg: SimConfig,
                     seed: int) -> Path:
    """Write complete arena episodes (rollouts.ArenaEpisode) as contract rosbag2 directories."""
    from irl_trainer.data import write_rollout_bag
    return Path(write_rollout_bag(path, episodes, sim_cfg, seed=seed))


def read_states_bags(paths: list[Path], task: str) -> list[StateSequence]:
    """Read rosbag2 directories with the data loader -> StateSequence list.

    num_boxes of each sequence is the number of boxes its episode's arena description lists.
    Each RobotEpisode's Table 2 input (raw LS0 / LS7 counts, or D and theta from the poses
    and the recorded goal) goes through phi (Eq. 6), exactly as recorded real data would.
    """
    from irl_trainer.data import load_bags
    return _to_sequences(load_bags([Path(p) for p in paths], task=task), task)


def read_demonstrations(paths: list[Path], task: str) -> tuple[list[StateSequence], Any, list[dict]]:
    """Expert bags -> (complete robot-episodes, the arena their descriptions describe,
    per-bag completeness accounts)."""
    from irl_trainer.data import load_bags
    reports: list[Any] = []
    trajectories = load_bags([Path(p) for p in paths], task=task, reports=reports)
    descs = [ep.description for ep in trajectories if ep.description]
    if not descs:
        raise ValueError(f"expert bags {[str(p) for p in paths]}: no /arena/description")
    arena = _BagArena.from_description(descs[0])
    accounts = [{"bag": r.bag, "dropped_steps": dict(r.dropped_steps),
                 "missing_flags": dict(r.missing_flags), "truncated": r.truncated} for r in reports]
    seqs = [s for s in _to_sequences(trajectories, task) if s.complete and len(s.flags) > 1]
    return seqs, arena, accounts


def _to_sequences(trajectories: Any, task: str) -> list[StateSequence]:
    sequences: list[StateSequence] = []
    for ep in trajectories:
        states = np.asarray(ep.states, dtype=np.float64)
        pair = states[:, [0, 7]] if task == "searching" else states
        boxes = (ep.description or {}).get("boxes") or []
        sequences.append(StateSequence(normalise_raw(task, pair), np.asarray(ep.flags, dtype=bool),
                                       int(ep.episode), int(ep.robot), bool(ep.complete),
                                       len(boxes)))
    return sequences


class _BagArena:
    """The arena of a description (task, robots, goal, boxes, episode length, period)."""

    def __init__(self, fields: dict[str, Any]) -> None:
        self.fields = fields
        self.episode_steps = int(fields["episode_steps"])
        self.goal_radius = float(fields["goal_radius"])

    @classmethod
    def from_description(cls, d: dict[str, Any]) -> "_BagArena":
        return cls({"task": d["task"], "num_robots": len(d["robots"]),
                    "num_boxes": len(d.get("boxes") or []) or SimConfig().num_boxes,
                    "goal_center": tuple(float(v) for v in d["goal"]["center"]),
                    "goal_radius": float(d["goal"]["radius"]),
                    "episode_steps": int(d["episode_steps"]),
                    "control_period": float(d["control_period"])})

    def sim_config(self, **overrides: Any) -> SimConfig:
        return SimConfig(**{**self.fields, **overrides})

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self.fields.items()}
