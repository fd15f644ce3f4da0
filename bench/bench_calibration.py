#!/usr/bin/env python3
"""Benchmark how hard a task is under a light preset: its metric per episode.

Runs 10 seeded episodes (5 robots, 10 boxes, 800 steps by default) of each policy named on
the command line, for one task (--task, default searching; the task's metric: boxes collected,
boxes delivered, ...) under one light preset (epuck_sim.config.LIGHT_PRESETS), and prints JSON:

- ``random``: uniform wheel commands in [-1, 1] (the task's random baseline, DESIGN.md);
- ``scripted``: the task's hand-written controller (epuck_sim.tasks);
- ``seeker`` (searching only): the searching controller fed the brightness above the
  preset's ambient baseline (a probe of how far light is seen: with a long-range light it
  collects everything, with a short-range one it must stumble on boxes);
- ``actor:<path>``: a trained PPO actor (run directory, checkpoint or actor.safetensors),
  deterministic (mean action), e.g. the 50k-step policy and the 1M-step expert.

The JSON goes to bench/results/calibration-<UTC date>.json with the run block of
bench/_results.py (command, commit, dates, CPU count, load at start and end); `--out` also
writes a copy to a path of your choice.

Also reports the preset's sensor profile: the noise-free brightness of a front sensor facing a
box at several distances and the additive noise in brightness units, so "seen only nearby"
is a number. The load average is recorded since the machine is shared (times are not the
point here; counts are deterministic given the seeds).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from epuck_sim.config import LIGHT_PRESETS, SimConfig
from epuck_sim.light import LightModel, irradiance_to_brightness
from epuck_sim.tasks import task_names
from epuck_sim.vec_env import BatchedSwarmEnv
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load

DISTANCES = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0, 1.5)


def sensor_profile(cfg: SimConfig, draws: int = 2000) -> dict[str, Any]:
    """LS0 with one box straight ahead at DISTANCES (m from the sensor to the box centre):
    noise-free brightness, how many noise sigmas it stands above the ambient baseline, and
    the mean / std of the noisy raw count and the fraction of draws over the find threshold
    (`draws` seeded noisy readings per row)."""
    model = LightModel.from_config(cfg)
    heading = np.deg2rad(-17.0)                       # LS0's direction; the box on its axis
    base = float(irradiance_to_brightness(cfg.light_ambient))
    sigma_b = cfg.light_noise_raw / 4095.0 + cfg.light_noise * base
    rng = np.random.default_rng(0)
    rows = []
    for d in DISTANCES:
        pose = np.array([[[0.0, 0.0, -heading]]])     # turn the robot so LS0 faces +x
        box = np.array([[[0.034 + d, 0.0]]])
        lit = np.ones((1, 1), bool)
        e = model.measure(pose, box, lit, None).irradiance[0, 0, 0]
        b = float(irradiance_to_brightness(e))
        poses = np.repeat(pose, draws, axis=0)
        raw = model.measure(poses, np.repeat(box, draws, axis=0), np.ones((draws, 1), bool), rng).raw[:, 0, 0]
        rows.append({"distance_m": d, "brightness": round(b, 5),
                     "above_ambient_sigmas": round((b - base) / sigma_b, 1) if sigma_b > 0 else None,
                     "raw_mean": round(float(raw.mean()), 1), "raw_std": round(float(raw.std()), 1),
                     "over_find_threshold": float(np.mean((4095 - raw) / 4095 > cfg.find_threshold))})
    return {"ambient_brightness": round(base, 5), "noise_sigma_brightness": round(sigma_b, 5), "profile": rows}


def seeker_policy(cfg: SimConfig, seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """Braitenberg seeker on the brightness above ambient + 3 noise sigmas (a light-only task)."""
    if cfg.task_spec.observation != ("light",):
        raise SystemExit(f"bench_calibration: the seeker probe drives light-only tasks, not {cfg.task!r}")
    ctrl = cfg.task_spec.scripted_controller(seed=seed)
    prof = sensor_profile(cfg)
    floor = prof["ambient_brightness"] + 3.0 * prof["noise_sigma_brightness"]
    return lambda obs: ctrl(np.maximum(np.asarray(obs, np.float64) - floor, 0.0))


def actor_policy(path: str) -> Callable[[np.ndarray], np.ndarray]:
    from policy_node.actor import load_actor
    actor = load_actor(Path(path))
    return lambda obs: actor.act(obs, deterministic=True)


def run(cfg: SimConfig, policy: Callable[[np.ndarray], np.ndarray], episodes: int, seed: int) -> dict[str, Any]:
    """The task's metric in `episodes` episodes (all arenas side by side, layouts from seed)."""
    env = BatchedSwarmEnv(cfg, num_arenas=episodes, seed=seed)
    obs = env.reset(seed=seed)
    done = []
    while len(done) < episodes:
        obs, _r, _f, _d, info = env.step(policy(obs))
        done.extend(info["episode_metrics"])
    metric = cfg.task_spec.metric
    values = [float(m[metric]) for m in done[:episodes]]
    return {"episodes": episodes, "seed": seed, "metric": metric, "mean": float(np.mean(values)),
            "min": min(values), "max": max(values), "per_episode": values}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="searching", choices=task_names())
    p.add_argument("--preset", default="epuck_ambient", choices=sorted(LIGHT_PRESETS))
    p.add_argument("--policies", nargs="+", default=["random", "seeker"],
                   help="random, scripted, seeker, or actor:<path> (default: %(default)s)")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--num-robots", type=int, default=5)
    p.add_argument("--num-boxes", type=int, default=10)
    p.add_argument("--episode-steps", type=int, default=800)
    p.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    a = p.parse_args()
    bench_run = BenchRun("calibration")
    cfg = SimConfig(task=a.task, num_robots=a.num_robots, num_boxes=a.num_boxes,
                    episode_steps=a.episode_steps, light_preset=a.preset)
    result: dict[str, Any] = {"task": a.task, "preset": a.preset, "light": {k: v for k, v in cfg.to_dict().items()
                                                            if k.startswith("light_") or k.startswith("find_")},
                              "sensor": sensor_profile(cfg), "policies": {}}
    for name in a.policies:
        t0 = time.perf_counter()
        if name == "random":
            pol = cfg.task_spec.random_controller(a.seed)
        elif name == "scripted":
            pol = cfg.task_spec.scripted_controller(cfg.goal_radius, a.seed)
        elif name == "seeker":
            pol = seeker_policy(cfg, a.seed)
        elif name.startswith("actor:"):
            pol = actor_policy(name.split(":", 1)[1])
        else:
            raise SystemExit(f"bench_calibration: unknown policy {name!r} (random, scripted, seeker, actor:<path>)")
        res = run(cfg, pol, a.episodes, a.seed)
        res["wall_s"] = round(time.perf_counter() - t0, 1)
        result["policies"][name] = res
        print(f"[bench] {name}: {res['mean']} {res['metric']} per episode ({res['wall_s']} s)", file=sys.stderr)
    path = bench_run.finish(result)
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(path.read_text())


if __name__ == "__main__":
    main()
