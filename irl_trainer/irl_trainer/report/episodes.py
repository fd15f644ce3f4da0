"""Read rosbag2 bags into per-episode, per-robot tracks: stamps, poses, LS0/LS7, task flags.

Only contract topics are read (DESIGN.md s.5, ARCHITECTURE.md "ROS conventions"):
`/arena/description` and `/arena/episode` mark episodes, `/<ns>/pose` gives the steps (one
PoseStamped per robot and step, ground truth in frame `arena`), `/<ns>/ls0` and `/<ns>/ls7`
the raw light counts with the same header stamp, and `/<ns>/task_flag` (std_msgs/Bool, no
header) the flag, matched to the pose published with it (k-th flag to k-th pose of that
robot in the episode, or to the nearest pose by log time when counts differ).
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from epuck_sim import ros_contract as rc

from .runs import ReportError


@dataclass(frozen=True)
class RobotTrack:
    """One robot in one episode. times_s (T,) from the episode start; poses (T, 3) x, y, yaw
    in metres/radians; raw_light (T, 2) raw counts of LS0 and LS7 (searching only, else None);
    flags (T,) bool."""

    name: str
    times_s: np.ndarray
    poses: np.ndarray
    raw_light: np.ndarray | None
    flags: np.ndarray


@dataclass(frozen=True)
class Episode:
    """One recorded episode: its arena description and the tracks of its robots."""

    bag: Path
    index: int
    description: dict[str, Any]
    tracks: list[RobotTrack]

    @property
    def task(self) -> str:
        return str(self.description["task"])

    @property
    def duration_s(self) -> float:
        """Nominal episode length: episode_steps x control_period (s)."""
        return float(self.description["episode_steps"]) * float(self.description["control_period"])


class _Builder:
    """Collects one episode's messages before they are aligned into tracks."""

    def __init__(self, index: int, description: dict[str, Any] | None) -> None:
        self.index = index
        self.description = description
        self.poses: dict[str, list[tuple[int, int, np.ndarray]]] = defaultdict(list)
        self.light: dict[tuple[str, int], dict[int, float]] = defaultdict(dict)
        self.flags: dict[str, list[tuple[int, bool]]] = defaultdict(list)


def read_episodes(bag: str | Path, task: str | None = None) -> list[Episode]:
    """Episodes of a bag in recording order; `task` (if given) must match the description."""
    from irl_trainer.bags import BagReader
    from irl_trainer.bags.writer import BagError

    bag = Path(bag)
    try:
        reader = BagReader(bag)
        topics = reader.topics()
    except (BagError, OSError) as exc:
        raise ReportError(f"bag {bag}: cannot read it ({exc})") from exc
    if rc.DESCRIPTION_TOPIC not in topics:
        raise ReportError(f"bag {bag}: no {rc.DESCRIPTION_TOPIC} topic, so its task and arena "
                          "are unknown")
    wanted = {rc.DESCRIPTION_TOPIC, rc.EPISODE_TOPIC}
    for t in topics:
        parsed = rc.parse_robot_topic(t)
        if parsed and parsed[1] in ("pose", "ls0", "ls7", "task_flag"):
            wanted.add(t)
    try:
        msgs = sorted(reader.messages(wanted), key=lambda m: m.log_time_ns)
    except BagError as exc:
        raise ReportError(f"bag {bag}: {exc}") from exc
    builders = _split(bag, msgs)
    episodes = [_finish(bag, b) for b in builders]
    episodes = [e for e in episodes if e.tracks]
    if not episodes:
        raise ReportError(f"bag {bag}: no episode with pose messages")
    if task is not None:
        for e in episodes:
            if e.task != task:
                raise ReportError(f"bag {bag}: episode {e.index} is a {e.task!r} episode, "
                                  f"expected {task!r}")
    return episodes


def _split(bag: Path, msgs: list[Any]) -> list[_Builder]:
    """Cut the time-ordered messages into episodes at each new episode index."""
    builders: list[_Builder] = []
    cur: _Builder | None = None
    for m in msgs:
        if m.topic == rc.DESCRIPTION_TOPIC:
            try:
                desc = rc.parse_description(m.data.data)
            except rc.ContractError as exc:
                raise ReportError(f"bag {bag}: {rc.DESCRIPTION_TOPIC}: {exc}") from exc
            if cur is None or cur.index != desc["episode"]:
                cur = _Builder(int(desc["episode"]), desc)
                builders.append(cur)
            else:
                cur.description = desc
            continue
        if m.topic == rc.EPISODE_TOPIC:
            index = int(m.data.data)
            if cur is None or cur.index != index:
                last = cur.description if cur is not None else None
                cur = _Builder(index, last)
                builders.append(cur)
            continue
        if cur is None:
            continue                      # before the first episode marker: unknown episode
        name, kind = rc.parse_robot_topic(m.topic)
        if kind == "pose":
            cur.poses[name].append((rc.stamp_to_ns(m.data.header.stamp), m.log_time_ns,
                                    rc.pose_to_array(m.data)))
        elif kind in ("ls0", "ls7"):
            cur.light[(name, int(kind[2]))][rc.stamp_to_ns(m.data.header.stamp)] = \
                float(m.data.illuminance)
        else:
            cur.flags[name].append((m.log_time_ns, bool(m.data.data)))
    for b in builders:
        if b.description is None:
            raise ReportError(f"bag {bag}: episode {b.index} has no {rc.DESCRIPTION_TOPIC}")
    return builders


def _finish(bag: Path, b: _Builder) -> Episode:
    desc = b.description
    assert desc is not None
    searching = desc["task"] == "searching"
    starts = [p[0][0] for p in b.poses.values() if p]
    t0 = min(starts) if starts else 0
    tracks = []
    for name in desc["robots"]:
        poses = sorted(b.poses.get(name, []), key=lambda p: p[0])
        if not poses:
            continue
        stamps = np.array([p[0] for p in poses], dtype=np.int64)
        arr = np.array([p[2] for p in poses], dtype=np.float64)
        flags = _align_flags([p[1] for p in poses], b.flags.get(name, []))
        raw = None
        keep = np.ones(len(stamps), dtype=bool)
        if searching:
            l0, l7 = b.light.get((name, 0), {}), b.light.get((name, 7), {})
            keep = np.array([s in l0 and s in l7 for s in stamps.tolist()], dtype=bool)
            raw = np.array([[l0[s], l7[s]] for s in stamps[keep].tolist()],
                           dtype=np.float64).reshape(-1, 2)
        times = (stamps[keep] - t0) / 1e9
        tracks.append(RobotTrack(name, times, arr[keep], raw, flags[keep]))
    return Episode(bag, b.index, desc, [t for t in tracks if len(t.times_s) > 0])


def _align_flags(pose_log_ns: list[int], flags: list[tuple[int, bool]]) -> np.ndarray:
    """Flag of each pose step: by order when counts match, else each flag goes to the pose
    nearest to it in log time (so a lost message never duplicates a flag)."""
    n = len(pose_log_ns)
    out = np.zeros(n, dtype=bool)
    if not flags or n == 0:
        return out
    flags = sorted(flags, key=lambda f: f[0])
    if len(flags) == n:
        return np.array([f[1] for f in flags], dtype=bool)
    pose_t = np.asarray(pose_log_ns, dtype=np.int64)
    for t, value in flags:
        if value:
            out[int(np.argmin(np.abs(pose_t - t)))] = True
    return out


def read_many(bags: list[Path], task: str) -> list[Episode]:
    """Episodes of several bags, in order; every bag must be of `task`."""
    out: list[Episode] = []
    for bag in bags:
        out.extend(read_episodes(bag, task))
    return out
