"""Demonstration loader: rosbag2 MCAP bags that follow the topic contract -> RobotEpisodes.

Works on bags from this project's recorder, from write_rollout_bag, or from any recorder of
real robots that publish the contract topics. It reads states and flags only, never actions.

Alignment rules (docs/bags.md):

* A step of a robot is one header stamp shared by all 8 of its /<ns>/ls<i> messages; stamps
  at which some sensor is missing are dropped (counted in the loader's report). Stamps are
  assumed to identify a step across the whole bag (time never runs backwards).
* Episodes are split at /arena/episode messages (or, if a bag has none, where the
  description's ``episode`` changes). If every episode's description carries
  ``episode_start_stamp_ns`` (the header stamp of its first step, as this project's
  simulator publishes), a step belongs to the episode with the latest start stamp at or
  before its own stamp: exact however late DDS delivered the sample to the recorder.
  Otherwise (other recorders, real robots) a step belongs to the new episode if any of its
  light messages was logged at or after the marker. Steps before the first marker form a
  partial episode (the recording started mid-episode).
* Flags (std_msgs/Bool has no stamp): if a robot has exactly one flag per step, the n-th flag
  belongs to the n-th step; otherwise each flag goes to the step whose light messages were
  logged nearest to it (before or after), and a step without a flag gets False.
* Poses: the PoseStamped with the latest stamp at or before the step's stamp (the first pose
  if none precedes it); NaN if the robot has no pose topic (searching only).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
from epuck_sim import ros_contract as rc

from ..bags import BagError, BagReader
from ..bags import cdr
from .types import Arena, RobotEpisode, TrajectorySet


class LoaderError(ValueError):
    """A bag cannot be turned into demonstrations; the message names the bag and the topic."""


@dataclass
class LoadReport:
    """What the loader skipped or repaired in one bag (for logs, never silently lost)."""

    bag: str
    dropped_steps: dict[str, int] = field(default_factory=dict)     # robot -> incomplete steps
    missing_flags: dict[str, int] = field(default_factory=dict)     # robot -> steps without flag
    truncated: str | None = None


def _fail(bag: Path, topic: str, problem: str) -> LoaderError:
    return LoaderError(f"bag {bag}: topic {topic}: {problem}")


def _decode(bag: Path, topic: str, fn: Any, data: bytes) -> Any:
    try:
        return fn(data)
    except (cdr.CdrError, ValueError, IndexError) as exc:
        raise _fail(bag, topic, f"malformed message: {exc}") from exc


def _descriptions(bag: Path, msgs: list[tuple[int, bytes]], override: Mapping | None
                  ) -> list[tuple[int, dict]]:
    out = []
    for log, data in msgs:
        text = _decode(bag, rc.DESCRIPTION_TOPIC, cdr.decode_string, data)
        try:
            out.append((log, rc.parse_description(text)))
        except rc.ContractError as exc:
            raise _fail(bag, rc.DESCRIPTION_TOPIC, str(exc)) from exc
    if not out:
        if override is None:
            raise _fail(bag, rc.DESCRIPTION_TOPIC, "no message: the bag does not describe its "
                        "arena (pass description= for bags of other recorders)")
        try:
            out = [(0, rc.validate_description(override))]
        except rc.ContractError as exc:
            raise LoaderError(f"bag {bag}: description argument: {exc}") from exc
    out.sort(key=lambda x: x[0])
    return out


def _start_stamps(marks: list[tuple[int, int]], descs: list[tuple[int, dict]]) -> np.ndarray | None:
    """Start stamp of every marked episode from its description, or None if one lacks it."""
    starts: dict[int, int] = {}
    for _, d in descs:
        stamp = d.get(rc.EPISODE_START_STAMP_KEY)
        if isinstance(stamp, int) and not isinstance(stamp, bool) and stamp >= 0:
            starts.setdefault(int(d["episode"]), stamp)
    if not marks or any(index not in starts for _, index in marks):
        return None
    out = np.array([starts[index] for _, index in marks], dtype=np.int64)
    return out if np.all(np.diff(out) > 0) else None


def _episode_markers(bag: Path, ep_msgs: list[tuple[int, bytes]],
                     descs: list[tuple[int, dict]]) -> list[tuple[int, int]]:
    """(log time, episode index) where an episode starts, sorted.

    /arena/episode messages mark starts; a description whose ``episode`` no such message
    marks (e.g. the latched description a recorder receives when it joins) marks one too.
    """
    marks = {}
    for log, d in ep_msgs:
        index = int(_decode(bag, rc.EPISODE_TOPIC, cdr.decode_uint32, d))
        marks[index] = min(log, marks.get(index, log))
    from_topic = set(marks)
    for log, d in descs:
        index = int(d["episode"])
        if index not in from_topic:
            marks[index] = min(log, marks.get(index, log))
    return sorted((log, index) for index, log in marks.items())


def _light_steps(bag: Path, name: str, per_sensor: list[list[tuple[int, bytes]]]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """(stamps, raw (T, 8), first log, last log, dropped) of the complete steps of one robot."""
    values: dict[int, list] = {}
    for i, msgs in enumerate(per_sensor):
        topic = f"/{name}/ls{i}"
        for log, data in msgs:
            stamp, _frame, value = _decode(bag, topic, cdr.decode_illuminance, data)
            row = values.get(stamp)
            if row is None:
                row = values[stamp] = [None] * 8 + [log, log]
            row[i] = value
            row[8] = min(row[8], log)
            row[9] = max(row[9], log)
    complete = sorted((s, r) for s, r in values.items() if None not in r[:8])
    dropped = len(values) - len(complete)
    if not complete:
        return (np.empty(0, np.int64), np.empty((0, 8)), np.empty(0, np.int64),
                np.empty(0, np.int64), dropped)
    stamps = np.array([s for s, _ in complete], dtype=np.int64)
    table = np.array([r for _, r in complete], dtype=np.float64)
    return stamps, table[:, :8], table[:, 8].astype(np.int64), table[:, 9].astype(np.int64), dropped


def _flags(bag: Path, topic: str, msgs: list[tuple[int, bytes]], first_log: np.ndarray,
           last_log: np.ndarray) -> tuple[np.ndarray, int]:
    """Flag per step and the number of steps that had none."""
    n = len(first_log)
    ordered = sorted(msgs, key=lambda x: x[0])
    values = [_decode(bag, topic, cdr.decode_bool, d) for _, d in ordered]
    if len(values) == n:
        return np.array(values, dtype=bool), 0
    # Counts differ: give each flag to the step whose light messages were logged nearest to it
    # (a publisher may send the flag just before or just after the step's light messages).
    flags = np.zeros(n, dtype=bool)
    seen = np.zeros(n, dtype=bool)
    order = np.argsort(first_log, kind="stable")
    lo, hi = first_log[order], last_log[order]
    for (log, _), value in zip(ordered, values):
        k = int(np.searchsorted(lo, log, side="right"))
        best, best_gap = -1, None
        for c in (k - 1, k):
            if 0 <= c < n:
                gap = max(lo[c] - log, log - hi[c], 0)
                if best_gap is None or gap < best_gap:
                    best, best_gap = c, gap
        if best >= 0:
            flags[order[best]] = value
            seen[order[best]] = True
    return flags, int(n - seen.sum())


def _poses(bag: Path, topic: str, msgs: list[tuple[int, bytes]], stamps: np.ndarray) -> np.ndarray:
    out = np.full((len(stamps), 3), np.nan)
    if not msgs:
        return out
    decoded = sorted(_decode(bag, topic, cdr.decode_pose_stamped, d) for _, d in msgs)
    pose_stamps = np.array([p[0] for p in decoded], dtype=np.int64)
    xyz = np.array([[p[2], p[3], p[4]] for p in decoded], dtype=np.float64)
    idx = np.clip(np.searchsorted(pose_stamps, stamps, side="right") - 1, 0, len(decoded) - 1)
    return xyz[idx]


def _check_types(bag: Path, reader: BagReader) -> None:
    for topic, type_name in reader.topics().items():
        try:
            expected = rc.topic_type(topic)
        except rc.ContractError:
            continue        # topics outside the contract are ignored
        if type_name != expected:
            raise _fail(bag, topic, f"has message type {type_name}, the contract says {expected}")


def load_bag(path: str | Path, task: str | None = None, *, allow_truncated: bool = False,
             description: Mapping[str, Any] | None = None, episode_offset: int = 0,
             report: LoadReport | None = None) -> list[RobotEpisode]:
    """RobotEpisodes of one bag (episodes in order, robots in description order)."""
    bag = Path(path)
    try:
        reader = BagReader(bag, allow_truncated=allow_truncated)
    except BagError as exc:
        raise LoaderError(str(exc)) from exc
    _check_types(bag, reader)
    topics = reader.topics()
    by_topic: dict[str, list[tuple[int, bytes]]] = {t: [] for t in topics}
    try:
        for m in reader.messages(raw=True):
            by_topic[m.topic].append((m.log_time_ns, m.data))
    except BagError as exc:
        raise LoaderError(str(exc)) from exc
    descs = _descriptions(bag, by_topic.get(rc.DESCRIPTION_TOPIC, []), description)
    tasks = {d["task"] for _, d in descs}
    if len(tasks) > 1:
        raise _fail(bag, rc.DESCRIPTION_TOPIC, f"mixes tasks {sorted(tasks)}")
    bag_task = tasks.pop()
    if task is not None and bag_task != task:
        raise _fail(bag, rc.DESCRIPTION_TOPIC, f"is a {bag_task} bag, expected {task}")
    robots = descs[0][1]["robots"]
    for _, d in descs[1:]:
        if d["robots"] != robots:
            raise _fail(bag, rc.DESCRIPTION_TOPIC, f"robot list changes from {robots} to {d['robots']}")
    marks = _episode_markers(bag, by_topic.get(rc.EPISODE_TOPIC, []), descs)
    mark_logs = np.array([m[0] for m in marks], dtype=np.int64)
    desc_logs = np.array([log for log, _ in descs], dtype=np.int64)
    rep = report if report is not None else LoadReport(str(bag))
    rep.truncated = reader.damage
    per_robot = []
    for name in robots:
        t = rc.robot_topics(name)
        required = list(t.ls) + [t.task_flag] + ([t.pose] if bag_task == "navigation" else [])
        for topic in required:
            if topic not in topics:
                raise _fail(bag, topic, f"missing (robot {name} of the description)")
        per_sensor = [by_topic[x] for x in t.ls]
        if not any(per_sensor):
            raise _fail(bag, t.ls[0], f"robot {name} has no light messages")
        stamps, raw, first_log, last_log, dropped = _light_steps(bag, name, per_sensor)
        if len(stamps) == 0:
            raise _fail(bag, t.ls[0], f"robot {name} has no step with all 8 light sensors")
        if bag_task == "navigation" and not by_topic[t.pose]:
            raise _fail(bag, t.pose, f"robot {name} has no pose messages (navigation needs them)")
        flags, missing = _flags(bag, t.task_flag, by_topic[t.task_flag], first_log, last_log)
        poses = _poses(bag, t.pose, by_topic.get(t.pose, []), stamps)
        rep.dropped_steps[name] = dropped
        rep.missing_flags[name] = missing
        per_robot.append((name, stamps, raw, first_log, last_log, flags, poses))
    # Episode of every step: the last episode started at or before its stamp (descriptions with
    # start stamps) or else the last marker logged at or before any of its light messages;
    # segment -1 holds steps before the first marker (a recording that began mid-episode).
    start_stamps = _start_stamps(marks, descs)
    seg_lists: dict[int, list] = {}
    for r, (name, stamps, raw, first_log, last_log, flags, poses) in enumerate(per_robot):
        if start_stamps is not None:
            seg = np.searchsorted(start_stamps, stamps, side="right") - 1
        else:
            seg = np.searchsorted(mark_logs, last_log, side="right") - 1
        for s in np.unique(seg):
            rows = np.nonzero(seg == s)[0]
            seg_lists.setdefault(int(s), []).append((r, name, rows, stamps, raw, flags, poses,
                                                     last_log))
    episode_desc = {int(d["episode"]): d for _, d in reversed(descs)}   # first description wins
    out: list[RobotEpisode] = []
    for number, s in enumerate(sorted(seg_lists)):
        for r, name, rows, stamps, raw, flags, poses, last_log in seg_lists[s]:
            desc = episode_desc.get(marks[s][1]) if s >= 0 else None
            if desc is None:
                k = int(np.searchsorted(desc_logs, int(last_log[rows[0]]), side="right")) - 1
                desc = descs[max(k, 0)][1]
            out.append(RobotEpisode(
                task=bag_task, bag=str(bag), robot_name=name, robot=r,
                episode=episode_offset + number, episode_index=marks[s][1] if s >= 0 else -1,
                stamps_ns=stamps[rows], raw_light=raw[rows], poses=poses[rows],
                flags=flags[rows], arena=Arena.from_description(desc), num_boxes=len(desc["boxes"]),
                complete=s >= 0 and len(rows) >= int(desc["episode_steps"]), description=desc))
    return out


def load_bags(paths: Iterable[str | Path], task: str | None = None, *,
              allow_truncated: bool = False, description: Mapping[str, Any] | None = None,
              reports: list[LoadReport] | None = None) -> TrajectorySet:
    """Load several bags of one task; episode numbers run on across bags."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise LoaderError("no bag given")
    episodes: list[RobotEpisode] = []
    offset = 0
    bag_task = task
    for p in paths:
        rep = LoadReport(str(p))
        eps = load_bag(p, bag_task, allow_truncated=allow_truncated, description=description,
                       episode_offset=offset, report=rep)
        if reports is not None:
            reports.append(rep)
        if eps:
            bag_task = eps[0].task
            offset = max(e.episode for e in eps) + 1
        episodes.extend(eps)
    return TrajectorySet(bag_task or "searching", tuple(episodes), tuple(str(p) for p in paths))
