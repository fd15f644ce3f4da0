"""Write simulated rollouts as contract bags, so learner data takes the same path as real data.

The bag has the topics, types and frames the live graph records (the recorder's default set):
per step and robot 8 Illuminance (raw counts, one stamp), Odometry, PoseStamped and the task
flag, the carrying state for tasks that observe it (foraging), plus cmd_vel when twists are given; the description (latched) and /arena/episode at
each episode start. Log time = header stamp (simulated time). Encoding uses the fast CDR
codecs (bags/cdr.py); rclpy is not needed on this path.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from epuck_sim import ros_contract as rc
from epuck_sim.tasks import get_task

from ..bags import BagWriter
from ..bags import cdr


def _check(name: str, arr: np.ndarray, shape: tuple) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim != len(shape) or any(s is not None and a.shape[i] != s for i, s in enumerate(shape)):
        raise ValueError(f"write_contract_bag: {name} has shape {a.shape}, expected {shape}")
    return a


def write_contract_bag(path: str | Path, descriptions: Sequence[Mapping[str, Any]],
                       stamps_ns: np.ndarray, raw_light: np.ndarray, poses: np.ndarray,
                       flags: np.ndarray, episode_starts: Sequence[int],
                       twists: np.ndarray | None = None,
                       custom_data: Mapping[str, str] | None = None,
                       carrying: np.ndarray | None = None) -> Path:
    """Write T steps of N robots as a contract bag.

    descriptions[e] describes the episode starting at step episode_starts[e] (its
    ``episode`` field is published on /arena/episode). stamps_ns (T,) strictly increasing;
    raw_light (T, N, 8) raw counts; poses (T, N, 3); flags (T, N); twists (T, N, 2) or None
    (NaN rows are skipped: no command was issued there); carrying (T, N) bool, required for
    tasks that observe it (their bags hold the carrying topic) and refused for the others.
    """
    stamps = _check("stamps_ns", stamps_ns, (None,)).astype(np.int64)
    t_len = len(stamps)
    if t_len == 0:
        raise ValueError("write_contract_bag: no steps")
    if np.any(np.diff(stamps) <= 0) or stamps[0] < 0:
        raise ValueError("write_contract_bag: stamps_ns must be non-negative and strictly increasing")
    raw = _check("raw_light", raw_light, (t_len, None, 8)).astype(np.float64)
    n = raw.shape[1]
    pose = _check("poses", poses, (t_len, n, 3)).astype(np.float64)
    flag = _check("flags", flags, (t_len, n)).astype(bool)
    tw = None if twists is None else _check("twists", twists, (t_len, n, 2)).astype(np.float64)
    if not np.all(np.isfinite(raw)) or raw.min() < 0 or raw.max() > rc.RAW_MAX:
        raise ValueError("write_contract_bag: raw_light must be finite counts in [0, 4095]")
    if not np.all(np.isfinite(pose)):
        raise ValueError("write_contract_bag: poses must be finite")
    starts = [int(s) for s in episode_starts]
    if len(starts) != len(descriptions) or not starts or starts[0] != 0 or \
            any(b <= a for a, b in zip(starts, starts[1:])) or starts[-1] >= t_len:
        raise ValueError(f"write_contract_bag: episode_starts {starts} must begin at 0, increase, "
                         f"stay below {t_len} and match the {len(descriptions)} descriptions")
    descs = [rc.validate_description(d) for d in descriptions]
    robots = descs[0]["robots"]
    if len(robots) != n or any(d["robots"] != robots for d in descs):
        raise ValueError(f"write_contract_bag: descriptions must all list the {n} robots")
    task = descs[0]["task"]
    wants_carrying = rc.CARRYING_KIND in rc.task_sensor_kinds(task)
    if wants_carrying and carrying is None:
        raise ValueError(f"write_contract_bag: task {task!r} observes the carrying state: give carrying (T, N)")
    if not wants_carrying and carrying is not None:
        raise ValueError(f"write_contract_bag: task {task!r} has no carrying topic; carrying must be None")
    carry_l = None if carrying is None else _check("carrying", carrying, (t_len, n)).astype(bool).tolist()
    topics = rc.recorded_topics(robots, task=task)
    # Offline: chunks close by size only, metadata.yaml is written at open and close.
    with BagWriter(path, topics, qos={t: rc.topic_qos(t) for t in topics},
                   custom_data=dict(custom_data or {}), flush_interval=math.inf,
                   metadata_interval=math.inf) as w:
        names = [rc.robot_topics(r) for r in robots]
        light_frames = [[rc.light_frame(r, i) for i in range(8)] for r in robots]
        odom_frames = [(rc.odom_frame(r), rc.base_frame(r)) for r in robots]
        next_episode = 0
        raw_l, pose_l, flag_l = raw.tolist(), pose.tolist(), flag.tolist()
        has_cmd = (np.zeros((t_len, n), dtype=bool) if tw is None
                   else np.all(np.isfinite(tw), axis=-1)).tolist()
        tw_l = None if tw is None else np.nan_to_num(tw).tolist()
        for k in range(t_len):
            t = int(stamps[k])
            step: list[tuple[str, bytes, int]] = []      # the step's messages, in recorder order
            if next_episode < len(starts) and k == starts[next_episode]:
                d = descs[next_episode]
                step.append((rc.DESCRIPTION_TOPIC, cdr.encode_string(rc.description_to_json(d)), t))
                step.append((rc.EPISODE_TOPIC, cdr.encode_uint32(d["episode"]), t))
                next_episode += 1
            for j, topics_j in enumerate(names):
                frames, values = light_frames[j], raw_l[k][j]
                for i in range(8):
                    step.append((topics_j.ls[i], cdr.encode_illuminance(t, frames[i], values[i]), t))
                x, y, yaw = pose_l[k][j]
                v, om = tw_l[k][j] if has_cmd[k][j] else (0.0, 0.0)
                step.append((topics_j.odom, cdr.encode_odometry(t, *odom_frames[j], x, y, yaw, v, om), t))
                step.append((topics_j.pose, cdr.encode_pose_stamped(t, rc.ARENA_FRAME, x, y, yaw), t))
                step.append((topics_j.task_flag, cdr.encode_bool(flag_l[k][j]), t))
                if carry_l is not None:
                    step.append((topics_j.carrying, cdr.encode_bool(carry_l[k][j]), t))
                if has_cmd[k][j]:
                    step.append((topics_j.cmd_vel, cdr.encode_twist(v, om), t))
            w.write_serialized(step)
    return Path(path)


def write_rollout_bag(path: str | Path, episodes: Sequence[Any], sim_cfg: Any,
                      seed: int | None = None) -> Path:
    """Write complete simulated episodes one after another as one contract bag.

    episodes: objects with ``boxes`` (B, 2), ``poses`` (T, N, 3), ``raw_light`` (T, N, 8),
    ``flags`` (T, N), optional ``twists`` (T, N, 2), ``arena``, ``episode``, ``seed``
    (irl_trainer.irl.rollouts.ArenaEpisode); for tasks that observe the carrying state,
    ``carrying`` (T, N) or else ``obs`` (T, N, obs_dim) whose carrying column is taken. sim_cfg: the SimConfig they ran with. The
    episodes are numbered 0.. in the bag; each description keeps ``arena`` and
    ``source_episode``. Simulated time runs on across episodes, one control period apart.
    """
    if not episodes:
        raise ValueError("write_rollout_bag: no episodes")
    period_ns = int(round(float(sim_cfg.control_period) * 1e9))
    arena_size = getattr(sim_cfg, "arena_size", None)
    has_light = all(hasattr(sim_cfg, f) for f in rc.LIGHT_PARAMS.values())
    light = (rc.light_description(sim_cfg, preset=getattr(sim_cfg, "described_light_preset", None))
             if has_light else None)
    robots = rc.robot_names(int(np.asarray(episodes[0].poses).shape[1]))
    descs, starts, stamps, raws, poses, flags, twists = [], [], [], [], [], [], []
    carry_col = get_task(sim_cfg.task).part_slice("carrying")
    carrying: list[np.ndarray] | None = [] if carry_col is not None else None
    step = 0
    for e, ep in enumerate(episodes):
        t_len = len(ep.poses)
        starts.append(step)
        stamps.append((step + np.arange(t_len, dtype=np.int64)) * period_ns)
        step += t_len
        ep_seed = getattr(ep, "seed", seed)
        descs.append(rc.build_description(
            sim_cfg.task, robots, np.asarray(ep.boxes).reshape(-1, 2).tolist(),
            sim_cfg.goal_center, sim_cfg.goal_radius,
            None if ep_seed is None else int(ep_seed), e, sim_cfg.control_period,
            sim_cfg.episode_steps, arena_size=arena_size, light=light,
            arena=int(getattr(ep, "arena", 0)),
            source_episode=int(getattr(ep, "episode", e)),
            num_boxes=int(getattr(sim_cfg, "num_boxes", len(ep.boxes))),
            **{rc.EPISODE_START_STAMP_KEY: int(starts[-1] * period_ns)}))
        raws.append(np.asarray(ep.raw_light))
        poses.append(np.asarray(ep.poses))
        flags.append(np.asarray(ep.flags))
        if carrying is not None:
            c = getattr(ep, "carrying", None)
            if c is None:
                obs = getattr(ep, "obs", None)
                if obs is None:
                    raise ValueError(f"write_rollout_bag: {sim_cfg.task} episode {e} has neither carrying "
                                     "nor obs to take the carrying state from")
                c = np.asarray(obs)[..., carry_col][..., 0] > 0.5
            carrying.append(np.asarray(c, dtype=bool))
        tw = getattr(ep, "twists", None)
        twists.append(np.full((t_len, len(robots), 2), np.nan) if tw is None else np.asarray(tw))
    custom = {"source": "irl_trainer.data.write_rollout_bag", "task": sim_cfg.task,
              "seed": "" if seed is None else str(seed)}
    return write_contract_bag(path, descs, np.concatenate(stamps), np.concatenate(raws),
                              np.concatenate(poses), np.concatenate(flags), starts,
                              twists=np.concatenate(twists), custom_data=custom,
                              carrying=None if carrying is None else np.concatenate(carrying))
