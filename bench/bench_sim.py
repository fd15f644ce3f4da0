#!/usr/bin/env python3
"""Benchmark of the epuck_sim core: robot-steps per second of BatchedSwarmEnv.step.

For each (M arenas, N robots) configuration it times full env steps (wheel mapping,
physics, light sensors, box finding, rewards, bookkeeping, auto-reset) under random wheel
commands, and then the two big parts on their own (physics.step and the light model on the
same states), so the JSON says where the time goes. CPU time (process_time) is reported
next to wall time because the machine may be shared: CPU time is the better cost figure.

    python bench/bench_sim.py [--task searching] [--configs 1x5,16x5,64x5,8x20] [--seconds 3]
    python bench/bench_sim.py --light-table     # the light calibration table of docs/simulator.md
"""
from __future__ import annotations

import argparse
import platform
import sys
import time

import numpy as np
import pymunk

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.tasks import task_names
from _results import BenchRun  # bench/_results.py: the results file with command, commit, dates, load

TARGET_CONFIG = (64, 5)
TARGET_ROBOT_STEPS_PER_S = 250_000


def _timed(fn, steps: int) -> tuple[float, float]:
    """Run fn(i) for i < steps; return (wall s, cpu s)."""
    w0, c0 = time.perf_counter(), time.process_time()
    for i in range(steps):
        fn(i)
    return time.perf_counter() - w0, time.process_time() - c0


def bench_config(task: str, m: int, n: int, seconds: float, repeats: int) -> dict:
    """Time one (M, N) configuration; best of `repeats` runs of about `seconds` each.

    The timed runs are shorter than an episode, so the per-arena auto-reset (every 800
    steps) is timed separately and reported amortised over an episode."""
    cfg = SimConfig(task=task, num_robots=n)
    env = BatchedSwarmEnv(cfg, num_arenas=m, seed=0)
    rng = np.random.default_rng(0)
    pool = rng.uniform(-1.0, 1.0, size=(64, env.num_envs, 2))
    for i in range(20):                                   # warm-up
        env.step(pool[i % 64])
    # size the run from a short probe so each repeat takes about `seconds`
    wall, _ = _timed(lambda i: env.step(pool[i % 64]), 20)
    steps = max(50, int(seconds / max(wall / 20, 1e-6)))
    best = None
    for _ in range(repeats):
        wall, cpu = _timed(lambda i: env.step(pool[i % 64]), steps)
        if best is None or cpu < best[1]:
            best = (wall, cpu)
    wall, cpu = best
    robot_steps = steps * env.num_envs
    world = env.world
    v = rng.uniform(0.0, 0.25, size=(64, m, n))
    w = rng.uniform(-3.14, 3.14, size=(64, m, n))
    k = max(20, steps // 2)
    _, cpu_phys = _timed(lambda i: world.physics.step(v[i % 64], w[i % 64]), k)
    lit = ~world.box_collected
    _, cpu_light = _timed(lambda i: world.light.measure(world.poses, world.boxes, lit, world._noise_rng), k)
    resets = 5
    _, cpu_reset = _timed(lambda i: world.reset_arenas(np.arange(m)), resets)
    reset_us = cpu_reset / resets / (cfg.episode_steps * env.num_envs) * 1e6     # amortised per robot-step
    us = 1e6 / (k * env.num_envs)
    per_step_us = cpu / robot_steps * 1e6
    phys_us, light_us = cpu_phys * us, cpu_light * us
    return {
        "num_arenas": m, "num_robots": n, "task": task, "env_steps": steps, "robot_steps": robot_steps,
        "robot_steps_per_s_cpu": round(robot_steps / cpu),
        "robot_steps_per_s_wall": round(robot_steps / wall),
        "us_per_robot_step_cpu": round(per_step_us, 3),
        "auto_reset_ms_cpu": round(cpu_reset / resets * 1e3, 2),
        "robot_steps_per_s_cpu_incl_auto_reset": round(1e6 / (per_step_us + reset_us)),
        "breakdown_us_per_robot_step_cpu": {
            "physics": round(phys_us, 3),
            "light_sensors": round(light_us, 3),
            "rest (actions, finding, rewards, bookkeeping, resets)": round(max(per_step_us - phys_us - light_us, 0.0), 3),
        },
    }


def light_table(samples: int = 2000) -> dict:
    """LS0 reading of a robot facing one box, by centre-to-centre distance: noise-free raw
    count and brightness, and mean/std of the noisy raw count over `samples` draws."""
    from epuck_sim.constants import ROBOT_RADIUS
    from epuck_sim.light import LightModel

    cfg = SimConfig()
    model = LightModel(cfg.light_intensity, cfg.light_softening, cfg.light_noise)
    rng = np.random.default_rng(0)
    rows = []
    for d in (0.07, 0.10, 0.12, 0.137, 0.15, 0.20, 0.30, 0.50, 0.75, 1.00, 1.50, 2.00, 3.00):
        poses = np.zeros((1, samples, 3))
        boxes = np.array([[[d, 0.0]]])
        lit = np.ones((1, 1), dtype=bool)
        clean = int(model.measure(poses[:, :1], boxes, lit, None).raw[0, 0, 0])
        noisy = model.measure(poses, boxes, lit, rng).raw[0, :, 0]
        rows.append({"center_distance_m": d, "front_distance_m": round(d - ROBOT_RADIUS, 3),
                     "raw_ls0": clean, "brightness_ls0": round((4095 - clean) / 4095, 4),
                     "noisy_raw_mean": round(float(noisy.mean()), 1), "noisy_raw_std": round(float(noisy.std()), 2),
                     "above_find_threshold": (4095 - clean) / 4095 > cfg.find_threshold})
    return {"light_intensity": cfg.light_intensity, "light_softening_m": cfg.light_softening,
            "light_noise_rel": cfg.light_noise, "find_threshold": cfg.find_threshold,
            "find_radius_m": cfg.find_radius, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", default="searching", choices=task_names())
    ap.add_argument("--configs", default="1x5,16x5,64x5,8x20", help="comma-separated MxN list")
    ap.add_argument("--seconds", type=float, default=2.0, help="approximate length of one timed run")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per configuration (best CPU time kept)")
    ap.add_argument("--light-table", action="store_true", help="print the light calibration table instead")
    args = ap.parse_args(argv)
    run = BenchRun("sim_light_table" if args.light_table else "sim", argv=[__file__, *(sys.argv[1:] if argv is None else argv)])
    if args.light_table:
        run.finish(light_table())
        return 0
    try:
        configs = [tuple(int(x) for x in c.lower().split("x")) for c in args.configs.split(",")]
        if any(len(c) != 2 or min(c) < 1 for c in configs):
            raise ValueError
    except ValueError:
        ap.error(f"--configs must look like 1x5,64x5 (got {args.configs!r})")
    cfg = SimConfig(task=args.task)
    results = [bench_config(args.task, m, n, args.seconds, args.repeats) for m, n in configs]
    target = next((r for r in results if (r["num_arenas"], r["num_robots"]) == TARGET_CONFIG), None)
    report = {
        "benchmark": "epuck_sim BatchedSwarmEnv.step",
        "python": platform.python_version(), "pymunk": pymunk.version, "numpy": np.__version__,
        "physics_substeps": cfg.physics_substeps, "control_period_s": cfg.control_period,
        "load_average_1min": round(__import__("os").getloadavg()[0], 2),
        "results": results,
    }
    if target is not None:
        report["target"] = {"config": list(TARGET_CONFIG), "robot_steps_per_s": TARGET_ROBOT_STEPS_PER_S,
                            "met_cpu": target["robot_steps_per_s_cpu"] >= TARGET_ROBOT_STEPS_PER_S,
                            "met_wall": target["robot_steps_per_s_wall"] >= TARGET_ROBOT_STEPS_PER_S}
    run.finish(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
