#!/usr/bin/env python3
"""Benchmark of the user-facing simulator APIs: wrapper overhead and rendering cost.

Times (1) EpuckEnv.step (Gymnasium, one robot) and EpuckParallelEnv.step (PettingZoo, N
robots) against the bare SwarmWorld.step they wrap, so the JSON shows the wrapper overhead;
(2) ArenaRenderer.draw per frame, and the GIF encoder per frame. CPU time (process_time) is
reported next to wall time because the machine may be shared.

    python bench/bench_sim_api.py [--steps 800] [--robots 5] [--frames 100]
"""
from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from epuck_sim.config import SimConfig
from epuck_sim.gym_env import EpuckEnv
from epuck_sim.parallel_env import EpuckParallelEnv
from epuck_sim.render import ArenaRenderer, EpisodeRecorder, frame_from_world, with_trails, write_gif
from epuck_sim.world import SwarmWorld
from epuck_sim.tasks import task_names
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load


def timed(fn: Callable[[int], object], n: int) -> dict[str, float]:
    """Run fn(i) for i < n; wall and CPU microseconds per call."""
    w0, c0 = time.perf_counter(), time.process_time()
    for i in range(n):
        fn(i)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return {"wall_us_per_call": round(1e6 * wall / n, 1), "cpu_us_per_call": round(1e6 * cpu / n, 1)}


def bench_wrappers(task: str, steps: int, robots: int) -> dict[str, object]:
    """Per-step cost of the bare world, the Gymnasium env and the PettingZoo env."""
    rng = np.random.default_rng(0)
    pool = rng.uniform(-1, 1, size=(64, robots, 2)).astype(np.float32)
    cfg = SimConfig(task=task, num_robots=robots, episode_steps=10 * steps)

    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    from epuck_sim.kinematics import wheels_to_twist
    twists = [wheels_to_twist(a) for a in pool]
    bare = timed(lambda i: world.step(twists[i % 64][0][None], twists[i % 64][1][None]), steps)

    gym_env = EpuckEnv(config=cfg.replace(num_robots=1))
    gym_env.reset(seed=0)
    gym_world = SwarmWorld(cfg.replace(num_robots=1), num_arenas=1, seed=0)
    bare1 = timed(lambda i: gym_world.step(twists[i % 64][0][:1, None], twists[i % 64][1][:1, None]), steps)
    gym = timed(lambda i: gym_env.step(pool[i % 64, 0]), steps)

    par = EpuckParallelEnv(config=cfg)
    par.reset(seed=0)
    names = par.possible_agents
    dicts = [{a: pool[k, j] for j, a in enumerate(names)} for k in range(64)]
    pz = timed(lambda i: par.step(dicts[i % 64]), steps)
    return {"task": task, "robots": robots, "steps": steps,
            "world_step_1_robot": bare1, "gym_env_step": gym,
            "world_step_n_robots": bare, "parallel_env_step": pz}


def bench_render(frames: int, width: int) -> dict[str, object]:
    """Per-frame cost of drawing a searching state with paths, and of GIF encoding."""
    cfg = SimConfig(task="searching", num_robots=5, episode_steps=frames)
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    rec = EpisodeRecorder()
    rng = np.random.default_rng(1)
    capture = timed(lambda i: (world.step(rng.uniform(0.1, 0.25, (1, 5)), rng.uniform(-2, 2, (1, 5))),
                               rec.capture(world)), frames)
    seq = with_trails(rec.frames)
    renderer = ArenaRenderer(width_px=width)
    renderer.draw(seq[0])  # builds the static layer once
    images: list[np.ndarray] = []
    draw = timed(lambda i: images.append(renderer.draw(seq[i])), frames)
    renderer.close()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.gif"
        w0, c0 = time.perf_counter(), time.process_time()
        write_gif(images, path, fps=10, palette_from=[images[0], images[-1]])
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        size = path.stat().st_size
    one = ArenaRenderer(width_px=800)
    first = timed(lambda i: one.draw(frame_from_world(world)) if i == 0 else None, 1)
    one.close()
    return {"frames": frames, "width_px": width, "capture_step": capture, "draw_frame": draw,
            "gif_encode": {"wall_us_per_frame": round(1e6 * wall / frames, 1),
                           "cpu_us_per_frame": round(1e6 * cpu / frames, 1), "bytes": size},
            "first_frame_800px_including_setup": first}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=800)
    p.add_argument("--robots", type=int, default=5)
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--width", type=int, default=640)
    args = p.parse_args()
    run = BenchRun("sim_api")
    out = {
        "bench": "sim_api", "python": platform.python_version(),
        "note": "CPU time is the better cost figure on a shared machine",
        "wrappers": [bench_wrappers(t, args.steps, args.robots) for t in task_names()],
        "render": bench_render(args.frames, args.width),
    }
    run.finish(out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
