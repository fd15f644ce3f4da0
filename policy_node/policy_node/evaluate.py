"""Deterministic evaluation of a shared actor on the simulator, and the `swarm-eval` command.

`evaluate(actor, sim_cfg, episodes, seed)` runs `episodes` complete episodes with the actor's
mean action (arenas in parallel, one policy call per step), and returns JSON-able task metrics
per episode and summarised: searching - boxes collected and the time of each; navigation -
fraction of robots inside P at the end, time to first reach, path length. Returns are the
simulator's hand-made (true) rewards. Optionally renders the first episode as a GIF.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv

from .actor import ActorPolicy, load_actor

MAX_PARALLEL_ARENAS = 8


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def summarise(task: str, episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Aggregate per-episode metric dicts (from the simulator) into one summary."""
    out: dict[str, Any] = {"episodes": len(episodes),
                           "episode_return_mean": _mean([e["episode_return_mean"] for e in episodes]),
                           "path_length_m_mean": _mean([p for e in episodes for p in e["path_length_m"]])}
    if task == "searching":
        collected = [e["boxes_collected"] for e in episodes]
        all_times = [e["time_all_collected_s"] for e in episodes if e.get("time_all_collected_s") is not None]
        out.update({
            "boxes_collected": _mean(collected),
            "boxes_collected_min": int(min(collected)) if collected else None,
            "num_boxes": episodes[0]["num_boxes"] if episodes else None,
            "fraction_episodes_all_collected": len(all_times) / len(episodes) if episodes else None,
            "time_all_collected_s_mean": _mean(all_times),
            "collect_time_s_mean": _mean([t for e in episodes for t in e["collect_times_s"]]),
        })
    else:
        reach = [t for e in episodes for t in e["time_to_first_reach_s"]]
        reached = [t for t in reach if t is not None]
        out.update({
            "fraction_in_goal_at_end": _mean([e["fraction_in_goal_at_end"] for e in episodes]),
            "fraction_in_goal_at_end_min": min(e["fraction_in_goal_at_end"] for e in episodes) if episodes else None,
            "fraction_reached": len(reached) / len(reach) if reach else None,
            "time_to_first_reach_s_mean": _mean(reached),
            "time_to_first_reach_s_max": max(reached) if reached else None,
        })
    return out


def evaluate(actor: ActorPolicy, sim_cfg: SimConfig, episodes: int, seed: int,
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
    parser.add_argument("actor", type=Path, help="actor.safetensors, a checkpoint, or a run directory")
    parser.add_argument("--task", choices=("searching", "navigation"),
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
    try:
        actor = load_actor(args.actor)
        task = args.task or actor.task
        if task not in ("searching", "navigation"):
            raise ValueError(f"{args.actor}: no task recorded in the actor file; pass --task")
        sim_cfg = SimConfig(task=task, num_robots=args.num_robots, num_boxes=args.num_boxes,
                            episode_steps=args.episode_steps,
                            light_preset=args.light_preset)
        result = evaluate(actor, sim_cfg, args.episodes, args.seed, render_path=args.render)
    except ValueError as exc:
        print(f"swarm-eval: {exc}", file=sys.stderr)
        return 2
    result["actor"] = str(args.actor)
    text = json.dumps(result, indent=2)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    print(json.dumps({"task": task, "summary": result["summary"]}, indent=2) if args.out else text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
