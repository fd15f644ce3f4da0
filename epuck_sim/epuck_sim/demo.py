"""`swarm-sim-demo`: run one seeded episode, print its task metrics as JSON, write a PNG and a GIF.

Robots are driven by their task's hand-written controller (epuck_sim.tasks), by uniform random
wheel commands, or by a trained actor (--actor weights.safetensors, loaded through
policy_node.actor.load_actor, imported only when asked for).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from .config import SimConfig
from .kinematics import wheels_to_twist
from .tasks import Controller, task_names


def actor_controller(path: str, cfg: SimConfig) -> Controller:
    """Load a trained actor (safetensors) with policy_node's loader, imported lazily.

    Raises ValueError naming the file when it cannot be used for `cfg.task`.
    """
    try:
        from policy_node.actor import load_actor
    except ImportError as exc:
        raise ValueError(f"--actor needs the policy_node package (import failed: {exc})") from None
    try:
        policy = load_actor(path)
    except OSError as exc:
        raise ValueError(f"--actor {path}: {exc}") from None
    if policy.obs_dim != cfg.obs_dim:
        raise ValueError(f"--actor {path}: the actor takes {policy.obs_dim} inputs, "
                         f"task {cfg.task!r} gives {cfg.obs_dim}")
    if policy.task and policy.task != cfg.task:
        raise ValueError(f"--actor {path}: trained for task {policy.task!r}, not {cfg.task!r}")
    return lambda obs: policy.act(np.asarray(obs, dtype=np.float32), deterministic=True)


def make_controller(name: str, cfg: SimConfig, seed: int, actor_path: str | None) -> Controller:
    """The controller the CLI options ask for."""
    if actor_path is not None:
        return actor_controller(actor_path, cfg)
    if name == "random":
        return cfg.task_spec.random_controller(seed)
    return cfg.task_spec.scripted_controller(cfg.goal_radius, seed)


def run_episode(cfg: SimConfig, controller: Controller, seed: int, recorder: object | None = None) -> dict:
    """Run one episode of `cfg` in a one-arena SwarmWorld; returns the world's episode metrics."""
    from .world import SwarmWorld

    world = SwarmWorld(cfg, num_arenas=1, seed=seed)
    world.reset(seed=seed)
    if recorder is not None:
        recorder.capture(world)
    for _ in range(cfg.episode_steps):
        actions = controller(np.asarray(world.observations[0]))
        v, w = wheels_to_twist(actions)
        world.step(v[None, :], w[None, :])
        if recorder is not None:
            recorder.capture(world)
    return world.episode_metrics()[0]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="swarm-sim-demo", description=__doc__.splitlines()[0])
    p.add_argument("--task", choices=task_names(), default="searching")
    p.add_argument("--robots", type=int, default=5, help="number of robots (default 5)")
    p.add_argument("--steps", type=int, default=800, help="episode length in control steps (default 800)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("demo_out"), help="output directory (default demo_out)")
    p.add_argument("--controller", choices=("scripted", "random"), default="scripted")
    p.add_argument("--actor", default=None, help="safetensors actor to drive the robots instead")
    p.add_argument("--png", action=argparse.BooleanOptionalAction, default=True, help="write the final state PNG")
    p.add_argument("--gif", action=argparse.BooleanOptionalAction, default=True, help="write the episode GIF")
    p.add_argument("--every", type=int, default=4, help="GIF: render every k-th step (default 4)")
    p.add_argument("--fps", type=float, default=12.0, help="GIF frames per second (default 12)")
    p.add_argument("--width", type=int, default=640, help="GIF width in pixels (PNG is 800)")
    p.add_argument("--sensors", action=argparse.BooleanOptionalAction, default=True,
                   help="draw light-sensor rays")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from .render import EpisodeRecorder, render_episode_gif, render_frame, with_trails

    try:
        cfg = SimConfig(task=args.task, num_robots=args.robots, episode_steps=args.steps)
    except ValueError as exc:
        print(f"swarm-sim-demo: {exc}", file=sys.stderr)
        return 2
    if args.every < 1 or not args.fps > 0 or args.width < 200:
        print("swarm-sim-demo: --every must be >= 1, --fps > 0 and --width >= 200", file=sys.stderr)
        return 2
    try:
        controller = make_controller(args.controller, cfg, args.seed, args.actor)
    except ValueError as exc:
        print(f"swarm-sim-demo: {exc}", file=sys.stderr)
        return 2
    recorder = EpisodeRecorder() if (args.png or args.gif) else None
    t0 = time.perf_counter()
    metrics = run_episode(cfg, controller, args.seed, recorder)
    sim_s = time.perf_counter() - t0

    files: dict[str, str] = {}
    stem = f"{args.task}_seed{args.seed}"
    t1 = time.perf_counter()
    if recorder is not None:
        args.out.mkdir(parents=True, exist_ok=True)
    if args.png and recorder is not None:
        png = args.out / f"{stem}.png"
        render_frame(with_trails(recorder.frames)[-1], png, show_sensors=args.sensors)
        files["png"] = str(png)
    if args.gif and recorder is not None:
        gif = args.out / f"{stem}.gif"
        n = render_episode_gif(recorder.frames, gif, fps=args.fps, every=args.every,
                               show_sensors=args.sensors, width_px=args.width, progress=True)
        files["gif"] = str(gif)
        files["gif_frames"] = str(n)
    render_s = time.perf_counter() - t1

    from .gym_env import plain

    report = {
        "task": args.task, "robots": args.robots, "steps": args.steps, "seed": args.seed,
        "controller": "actor" if args.actor else args.controller, "metrics": plain(metrics),
        "files": files, "seconds": {"simulate": round(sim_s, 3), "render": round(render_s, 3)},
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
