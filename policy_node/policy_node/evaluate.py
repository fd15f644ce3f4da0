"""Deterministic evaluation of a shared actor on the simulator, and the `swarm-eval` command.

`evaluate(actor, sim_cfg, episodes, seed)` runs `episodes` complete episodes with the actor's
mean action (arenas in parallel, one policy call per step), and returns JSON-able task metrics
per episode and summarised: searching - boxes collected and the time of each; navigation -
fraction of robots inside P at the end, time to first reach, path length. Returns are the
simulator's hand-made (true) rewards. Optionally renders the first episode as a GIF.

`swarm-eval --policy random|scripted --task T` evaluates a baseline through the same code:
uniform random wheel commands, or the hand-written controller of the task from
`epuck_sim.demo` (phototaxis for searching, goal seeking for navigation), both seeded.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from epuck_sim.config import SimConfig
from epuck_sim.interrupts import Interrupted, StopSignals
from epuck_sim.output_paths import check_output_file
from epuck_sim.tasks import get_task, task_names
from epuck_sim.tasks.base import mean_or_none
from epuck_sim.vec_env import BatchedSwarmEnv

from .actor import ActorPolicy, load_actor

MAX_PARALLEL_ARENAS = 8
BASELINES = ("random", "scripted")


class ControllerPolicy:
    """A baseline controller behind the `act(obs, deterministic)` interface `evaluate` uses.

    "random": uniform wheel commands in [-1, 1]; "scripted": the task's hand-written
    controller (epuck_sim.tasks). Both are seeded, so a run repeats;
    `deterministic` does not apply (random stays random). The controller is built at the first
    call, when the batch size (arenas x robots) is known.
    """

    def __init__(self, name: str, sim_cfg: SimConfig, seed: int) -> None:
        if name not in BASELINES:
            raise ValueError(f"unknown baseline policy {name!r}; expected one of {BASELINES}")
        self.name, self.task, self.obs_dim = name, sim_cfg.task, sim_cfg.obs_dim
        self._goal_radius, self._seed = sim_cfg.goal_radius, seed
        self._controller = None

    def describe(self) -> str:
        if self.name == "random":
            return "random: uniform wheel commands in [-1, 1]"
        kind = type(get_task(self.task).scripted_controller(self._goal_radius, self._seed))
        return f"scripted: {kind.__module__}.{kind.__name__}"

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        if self._controller is None:
            task = get_task(self.task)
            self._controller = (task.random_controller(self._seed) if self.name == "random"
                                else task.scripted_controller(self._goal_radius, self._seed))
        return np.asarray(self._controller(obs), np.float32)


def summarise(task: str, episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Aggregate per-episode metric dicts (from the simulator) into one summary."""
    out: dict[str, Any] = {"episodes": len(episodes),
                           "episode_return_mean": mean_or_none([e["episode_return_mean"] for e in episodes]),
                           "path_length_m_mean": mean_or_none([p for e in episodes for p in e["path_length_m"]])}
    out.update(get_task(task).summarise(episodes))
    return out


def evaluate(actor: ActorPolicy | ControllerPolicy, sim_cfg: SimConfig, episodes: int, seed: int,
             render_path: str | Path | None = None, num_arenas: int | None = None,
             deterministic: bool = True) -> dict[str, Any]:
    """Run `episodes` episodes (mean actions unless deterministic=False); JSON-able
    {"task", "seed", "summary", "per_episode"}."""
    if episodes < 1:
        raise ValueError(f"evaluate: episodes must be >= 1, got {episodes}")
    if actor.obs_dim != sim_cfg.obs_dim:
        raise ValueError(f"evaluate: actor obs_dim {actor.obs_dim} does not match task "
                         f"{sim_cfg.task!r} (obs_dim {sim_cfg.obs_dim})")
    arenas = num_arenas or min(episodes, MAX_PARALLEL_ARENAS)
    env = BatchedSwarmEnv(sim_cfg, num_arenas=arenas, seed=seed)
    obs = env.reset(seed=seed)
    recorder = None
    if render_path is not None:
        from epuck_sim.render import EpisodeRecorder
        recorder = EpisodeRecorder(arena=0)
        recorder.capture(env.world)
    finished: list[dict[str, Any]] = []
    while len(finished) < episodes:
        obs, _rewards, _flags, dones, info = env.step(actor.act(obs, deterministic=deterministic))
        finished.extend(info["episode_metrics"])
        if recorder is not None:
            if dones.any():
                recorder.save_gif(render_path, fps=1.0 / sim_cfg.control_period / 4, every=4)
                recorder = None
            else:
                recorder.capture(env.world)
    per_episode = finished[:episodes]
    return {"task": sim_cfg.task, "seed": seed, "episodes": episodes, "deterministic": deterministic,
            "sim_config": sim_cfg.to_dict(), "summary": summarise(sim_cfg.task, per_episode),
            "per_episode": per_episode}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarm-eval", description="Evaluate a trained swarm actor (JSON task metrics).")
    parser.add_argument("actor", type=Path, nargs="?",
                        help="actor.safetensors, a checkpoint, or a run directory (with --policy actor)")
    parser.add_argument("--policy", choices=("actor", *BASELINES), default="actor",
                        help="what drives the robots: the trained actor (default), uniform random wheel "
                             "commands, or the task's hand-written controller (needs --task)")
    parser.add_argument("--task", choices=task_names(),
                        help="task (default: the one recorded in the actor file)")
    parser.add_argument("--episodes", type=int, default=10, help="deterministic episodes (default %(default)s)")
    parser.add_argument("--seed", type=int, default=12345, help="layout seed (default %(default)s)")
    parser.add_argument("--num-robots", type=int, default=5)
    parser.add_argument("--num-boxes", type=int, default=10)
    parser.add_argument("--episode-steps", type=int, default=800)
    parser.add_argument("--light-preset", default="paper",
                        help="light calibration, a name of epuck_sim.config.LIGHT_PRESETS (default %(default)s)")
    parser.add_argument("--render", type=Path, help="write the first episode as a GIF here")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    with StopSignals() as stop:
        try:
            return _main(args)
        except KeyboardInterrupt as exc:
            stop.caught()
            print("swarm-eval: interrupted; nothing written", file=sys.stderr)
            return exc.exit_code if isinstance(exc, Interrupted) else 130


def _main(args: argparse.Namespace) -> int:
    try:
        for path, flag in ((args.out, "--out"), (args.render, "--render")):
            if path is not None:       # checked before the episodes run
                check_output_file(path, flag)
        if args.policy == "actor":
            if args.actor is None:
                raise ValueError("give an actor file or run directory, or --policy random|scripted")
            actor: ActorPolicy | ControllerPolicy = load_actor(args.actor)
            task = args.task or actor.task
            if task not in task_names():
                raise ValueError(f"{args.actor}: no task recorded in the actor file; pass --task")
        else:
            if args.actor is not None:
                raise ValueError(f"--policy {args.policy} takes no actor file (got {args.actor})")
            if args.task is None:
                raise ValueError(f"--policy {args.policy} needs --task")
            task = args.task
        sim_cfg = SimConfig(task=task, num_robots=args.num_robots, num_boxes=args.num_boxes,
                            episode_steps=args.episode_steps,
                            light_preset=args.light_preset)
        if args.policy != "actor":
            actor = ControllerPolicy(args.policy, sim_cfg, args.seed)
        result = evaluate(actor, sim_cfg, args.episodes, args.seed, render_path=args.render)
        result["policy"] = args.policy if args.policy == "actor" else actor.describe()
        result["actor"] = str(args.actor) if args.actor is not None else None
        text = json.dumps(result, indent=2)
        if args.out:
            args.out.write_text(text + "\n")
    except (ValueError, OSError) as exc:
        print(f"swarm-eval: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({"task": task, "policy": result["policy"], "summary": result["summary"]}, indent=2)
          if args.out else text)
    return 0

if __name__ == "__main__":
    sys.exit(main())
