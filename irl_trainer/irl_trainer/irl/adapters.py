"""Thin adapters onto the other packages' public APIs, in one place.

The loop talks to the simulator (BatchedSwarmEnv), PPO (policy_node.train.train), the
actor (ActorPolicy) and the bag layer (write_rollout_bag, the data loader) only through
these functions, so an interface change elsewhere is absorbed here.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from epuck_sim.config import SimConfig

from ..data.types import Trajectory, complete_episodes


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


def write_states_bag(path: Path, task: str, episodes: list[Any], sim_cfg: SimConfig,
                     seed: int) -> Path:
    """Write complete arena episodes (rollouts.ArenaEpisode) as contract rosbag2 directories."""
    from irl_trainer.data import write_rollout_bag
    return Path(write_rollout_bag(path, episodes, sim_cfg, seed=seed))


def read_states_bags(paths: list[Path], task: str) -> list[Trajectory]:
    """Read rosbag2 directories with the data loader -> Trajectory list (loader order).

    Each trajectory's Table 2 input (raw LS0 / LS7 counts, or D and theta from the poses and
    the recorded goal) goes through phi (Eq. 6) in Trajectory.norm, exactly as recorded
    real data would; num_boxes is the box count of its episode's description.
    """
    from irl_trainer.data import load_bags
    return list(load_bags([Path(p) for p in paths], task=task))


def read_demonstrations(paths: list[Path], task: str,
                        invalid: str = "refuse") -> tuple[list[Trajectory], Any, list[Any]]:
    """Expert bags -> (complete robot-episodes, the Arena the bags describe, one BagAccount
    per bag), through data.loader.load_demonstrations: bags of different arenas, invalid
    values (unless invalid="drop") and bags without a complete episode are refused."""
    from irl_trainer.data.loader import load_demonstrations
    demos = load_demonstrations([Path(p) for p in paths], task, invalid=invalid)
    complete = complete_episodes(demos.trajectories)
    return complete, demos.arena, list(demos.accounts)
