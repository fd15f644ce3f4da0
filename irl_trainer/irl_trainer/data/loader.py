"""Demonstration loader: rosbag2 MCAP bags that follow the topic contract -> Trajectories.

Works on bags from this project's recorder, from write_rollout_bag, or from any recorder of
real robots that publish the contract topics. IRL reads states and flags; commands are kept
on the trajectories for baselines. The rules (docs/bags.md, "Demonstration loader"):

* The contract is checked per value: raw light counts finite and in [0, 4095]; poses finite
  and inside the arena plus POSE_MARGIN; header stamps non-decreasing per topic. A bad value
  is refused (LoaderError naming bag, topic, message index and value), or with
  ``invalid="drop"`` the steps it touches are dropped and counted.
* Restarts (data/runs.py): the bag splits into runs at the log times where the driver or
  simulator restarted: a stamp going back on a topic, a description's start stamp going
  back, or a restart the recorder marked, confirmed when most of some robot's sensor topics
  go back there (a restart step lost on some topics does not matter). Stamped messages
  logged from there on belong to the new run, and a run never shares an episode with the
  one before it (with or without /arena/episode and ``episode_start_stamp_ns``). A stamp
  that goes back where the other topics do not is an invalid value, not a restart.
  Unstamped messages (flags, markers, descriptions) belong to the run in progress when they
  were logged; a run begins at the first marker logged after the previous run's last
  stamped message, at the latest half way to its own first.
* A step of a robot is one header stamp shared by all 8 of its /<ns>/ls<i> messages within a
  run; stamps at which some sensor is missing are dropped (counted), and in a lockstep arena
  so are stamps the other robots have and this one has no light message of (``absent``).
  Each robot's dropped steps are logged (reason, run, stamp) and kept in its account.
* Episodes are split, within a run, at /arena/episode messages and at descriptions whose
  ``episode`` no such message marks. If every marked episode's description carries
  ``episode_start_stamp_ns``, a step belongs to the episode with the latest start stamp at
  or before its own stamp (exact however late DDS delivered it); otherwise to the latest
  marker logged at or before its light messages. Steps before the first marker of a
  recording are a partial episode; a restart starts a new episode.
* Flags (std_msgs/Bool has no stamp): if a robot has exactly one flag per step of a run,
  the n-th flag belongs to the n-th step; otherwise each flag goes to the step whose light
  messages were logged nearest to it, and a step without a flag gets False (counted).
* Carrying (tasks that observe it, e.g. foraging; std_msgs/Bool, no stamp): a required topic
  of those tasks, matched to the steps exactly as the flags are; a step without one gets
  False (counted as lost on the topic). Other tasks' bags need none and any is ignored.
* Poses: the PoseStamped of the run with the latest stamp at or before the step's stamp
  (the run's first pose if none precedes it); NaN if the robot has no pose (searching).
* Commands: each Twist goes to the latest step of the run logged at or before it.
"""
from __future__ import annotations

import json
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from epuck_sim.tasks import get_task
from epuck_sim import ros_contract as rc

from ..bags import BagError, BagReader
from ..bags import cdr
from .runs import split_runs
from .types import Arena, Trajectory, TrajectorySet, complete_episodes

log = logging.getLogger("irl_trainer.data")

POSE_MARGIN = 0.1
"""Metres a pose may lie beyond a wall (motion-capture noise, a robot pressed on the wall)."""
COMPLETENESS_KEY = "completeness"
COMPLETENESS_FORMAT = "swarm-irl-completeness/1"
INVALID_MODES = ("refuse", "drop")
LOGGED_PER_TOPIC = 5
"""Invalid values logged one by one per topic; the rest are counted (the account has them all)."""
_INT64_MIN = np.iinfo(np.int64).min


class LoaderError(ValueError):
    """A bag cannot be turned into demonstrations; the message names the bag and the topic."""


# --------------------------------------------------------------------------- accounts

@dataclass
class RobotAccount:
    """One robot's steps in one bag: what the descriptions promise and what was found."""

    described: int = 0        # sum of episode_steps over the episodes the bag starts
    found: int = 0            # steps loaded (all 8 sensors, valid values)
    partial: int = 0          # of those, steps before the first marker (recording began mid-episode)
    incomplete: int = 0       # stamps dropped because some light sensor had no message
    invalid: int = 0          # steps dropped for an invalid value (invalid="drop")
    missing_flags: int = 0    # steps without a task flag (given False)
    absent: int = 0           # lockstep steps the other robots have and this one lost entirely
    dropped: list[dict[str, Any]] = field(default_factory=list)
    """The first few steps not loaded per reason: {"why": incomplete|absent|invalid, "run",
    "stamp_ns", "missing": light topics without a message}."""


@dataclass
class BagAccount:
    """What one bag held, and what the loader dropped, repaired or found missing."""

    bag: str
    robots: dict[str, RobotAccount] = field(default_factory=dict)
    lost: dict[str, int] = field(default_factory=dict)        # topic -> messages missing
    invalid: dict[str, int] = field(default_factory=dict)     # topic -> invalid values dropped
    restarts: list[dict[str, Any]] = field(default_factory=list)
    ignored_restart_marks: list[dict[str, int]] = field(default_factory=list)
    recorder: dict[str, Any] | None = None                    # the recorder's completeness summary
    episodes: int = 0
    complete_episodes: int = 0
    truncated: str | None = None

    @property
    def dropped_steps(self) -> dict[str, int]:
        """robot -> steps dropped because a light sensor was missing."""
        return {r: a.incomplete for r, a in self.robots.items()}

    @property
    def missing_flags(self) -> dict[str, int]:
        """robot -> steps that had no flag."""
        return {r: a.missing_flags for r, a in self.robots.items()}

    def summary(self) -> str:
        """One log line: episodes, steps found/described, losses, drops, restarts."""
        found = sum(a.found for a in self.robots.values())
        described = sum(a.described for a in self.robots.values())
        parts = [f"bag {self.bag}: {self.complete_episodes}/{self.episodes} episodes complete",
                 f"{found} robot-steps found of {described} described"]
        lost = sum(self.lost.values())
        if lost:
            worst = max(self.lost, key=self.lost.get)
            parts.append(f"{lost} messages lost on {sum(1 for v in self.lost.values() if v)} "
                         f"topics (most on {worst}: {self.lost[worst]})")
        incomplete = sum(a.incomplete for a in self.robots.values())
        if incomplete:
            parts.append(f"{incomplete} steps without all 8 light sensors dropped")
        absent = sum(a.absent for a in self.robots.values())
        if absent:
            parts.append(f"{absent} steps lost on all 8 light sensors of a robot")
        invalid = sum(a.invalid for a in self.robots.values())
        if invalid:
            parts.append(f"{invalid} steps with invalid values dropped")
        flags = sum(a.missing_flags for a in self.robots.values())
        if flags:
            parts.append(f"{flags} steps without a flag")
        if self.restarts:
            parts.append(f"{len(self.restarts)} restart(s)")
        if self.recorder is not None:
            parts.append("recorder: " + ("complete" if self.recorder.get("complete") else
                                         f"incomplete ({_recorder_lost(self.recorder)} lost)"))
        if self.truncated:
            parts.append(f"truncated: {self.truncated}")
        return "; ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view (for metrics.json)."""
        d = asdict(self)
        d["robots"] = {r: asdict(a) for r, a in self.robots.items()}
        return d


def _recorder_lost(rec: Mapping[str, Any]) -> int:
    return sum(max(0, t["expected"] - t["received"]) for t in rec.get("topics", {}).values())


@dataclass(frozen=True)
class Demonstrations:
    """Expert data ready for IRL: trajectories, the one arena they ran in, one account per bag."""

    trajectories: TrajectorySet
    arena: Arena
    accounts: tuple[BagAccount, ...]

    @property
    def task(self) -> str:
        """The task of every trajectory."""
        return self.arena.task

    def summary(self) -> str:
        """One line per bag (for logs)."""
        return "\n".join(a.summary() for a in self.accounts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view for metrics.json: the arena and the accounts (not the arrays)."""
        return {"arena": self.arena.to_dict(), "bags": [a.to_dict() for a in self.accounts],
                "trajectories": len(self.trajectories),
                "complete_trajectories": len(complete_episodes(self.trajectories)),
                "robot_steps": self.trajectories.num_steps}


# --------------------------------------------------------------------------- helpers

def _fail(bag: Path, topic: str, problem: str) -> LoaderError:
    return LoaderError(f"bag {bag}: topic {topic}: {problem}")


def _decode(bag: Path, topic: str, fn: Any, data: bytes, index: int | None = None) -> Any:
    try:
        return fn(data)
    except (cdr.CdrError, ValueError, IndexError) as exc:
        where = "" if index is None else f"message {index}: "
        raise _fail(bag, topic, f"{where}malformed message: {exc}") from exc


def _descriptions(bag: Path, msgs: list[tuple[int, bytes]], override: Mapping | None
                  ) -> list[tuple[int, dict]]:
    out = []
    for i, (log_ns, data) in enumerate(msgs):
        text = _decode(bag, rc.DESCRIPTION_TOPIC, cdr.decode_string, data, i)
        try:
            out.append((log_ns, rc.parse_description(text)))
        except rc.ContractError as exc:
            raise _fail(bag, rc.DESCRIPTION_TOPIC, str(exc)) from exc
    if not out:
        if override is None:
            raise _fail(bag, rc.DESCRIPTION_TOPIC, "no message: the bag does not describe its "
                        "arena (pass description= for bags of other recorders)")
        try:
            out = [(_INT64_MIN, rc.validate_description(override))]
        except rc.ContractError as exc:
            raise LoaderError(f"bag {bag}: description argument: {exc}") from exc
    out.sort(key=lambda x: x[0])
    return out


def _bag_arena(bag: Path, descs: list[tuple[int, dict]]) -> Arena:
    """The one arena every description of the bag describes (layouts and seeds may differ)."""
    first_desc = descs[0][1]
    arena = Arena.from_description(first_desc)
    for _, d in descs[1:]:
        other = Arena.from_description(d)
        diff = arena.differences(other)
        if diff:
            name = diff[0]
            raise _fail(bag, rc.DESCRIPTION_TOPIC,
                        f"episode {d['episode']} describes a different arena than episode "
                        f"{first_desc['episode']}: {name} is {_show(getattr(other, name))}, "
                        f"was {_show(getattr(arena, name))} (differing: {diff})")
    return arena


def _show(value: Any) -> str:
    return json.dumps(dict(value) if isinstance(value, Mapping) else value)


def _check_types(bag: Path, reader: BagReader) -> None:
    for topic, type_name in reader.topics().items():
        try:
            expected = rc.topic_type(topic)
        except rc.ContractError:
            continue        # topics outside the contract are ignored
        if type_name != expected:
            raise _fail(bag, topic, f"has message type {type_name}, the contract says {expected}")


def _recorder_summary(bag: Path, custom: Mapping[str, str]) -> dict[str, Any] | None:
    """The recorder's completeness summary from metadata.yaml custom_data, checked."""
    text = custom.get(COMPLETENESS_KEY)
    if text is None:
        return None
    where = f"bag {bag}: metadata custom_data {COMPLETENESS_KEY!r}"
    try:
        data = json.loads(text)
    except (TypeError, json.JSONDecodeError) as exc:
        raise LoaderError(f"{where} is not JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != COMPLETENESS_FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise LoaderError(f"{where} has format {got!r}, expected {COMPLETENESS_FORMAT!r}")
    topics = data.get("topics")
    if not isinstance(topics, dict) or not all(
            isinstance(v, dict) and _is_count(v.get("received")) and _is_count(v.get("expected"))
            for v in topics.values()):
        raise LoaderError(f"{where}: 'topics' must map each topic to integer 'received' and "
                          f"'expected' counts, got {topics!r}")
    restarts = data.get("restarts", [])
    keys = ("log_time_ns", "stamp_before_ns", "stamp_after_ns")
    if not isinstance(restarts, list) or not all(
            isinstance(r, dict) and all(_is_count(r.get(k)) for k in keys) for r in restarts):
        raise LoaderError(f"{where}: 'restarts' must be a list of {list(keys)} integers, "
                          f"got {restarts!r}")
    if not isinstance(data.get("complete"), bool):
        raise LoaderError(f"{where}: 'complete' must be true or false, got {data.get('complete')!r}")
    return {"format": COMPLETENESS_FORMAT, "complete": data["complete"],
            "topics": {str(t): {"received": v["received"], "expected": v["expected"]}
                       for t, v in topics.items()},
            "restarts": [{k: r[k] for k in keys} for r in restarts]}


def _is_count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


class _Checker:
    """Applies the per-value contract: refuses, or marks values dropped and counts them."""

    def __init__(self, bag: Path, invalid: str, account: BagAccount) -> None:
        if invalid not in INVALID_MODES:
            raise ValueError(f"invalid must be one of {INVALID_MODES}, got {invalid!r}")
        self.bag, self.drop, self.account = bag, invalid == "drop", account

    def bad(self, topic: str, index: int, problem: str) -> None:
        """One invalid value: a LoaderError, or (drop) a count and a log line."""
        if not self.drop:
            raise _fail(self.bag, topic, f"message {index}: {problem} (load with "
                        f"invalid='drop', `swarm-irl train --invalid drop`, to drop the "
                        f"affected steps instead)")
        count = self.account.invalid[topic] = self.account.invalid.get(topic, 0) + 1
        if count <= LOGGED_PER_TOPIC:
            more = (f" (further invalid values on {topic} are counted, not logged)"
                    if count == LOGGED_PER_TOPIC else "")
            log.warning("bag %s: topic %s: message %d: %s; dropped%s", self.bag, topic, index,
                        problem, more)


def _check_stamps(checker: _Checker, topic: str, t: _Topic, run: np.ndarray) -> np.ndarray:
    """Messages to keep of a stamped topic (in log order) whose runs are known: within a run a
    stamp below the last kept one is an invalid value (refused, or dropped and counted)."""
    n = len(t.stamps)
    keep = np.ones(n, dtype=bool)
    same_run = run[1:] == run[:-1]
    if n < 2 or not np.any(same_run & (t.stamps[1:] < t.stamps[:-1])):
        return keep
    last = int(t.stamps[0])
    for i in range(1, n):
        s = int(t.stamps[i])
        if run[i] != run[i - 1]:
            last = s
        elif s < last:
            checker.bad(topic, int(t.index[i]),
                        f"stamp {s} ns goes back from {last} ns within the run (no restart: the "
                        f"robot's other sensor topics do not go back there)")
            keep[i] = False
        else:
            last = s
    return keep


@dataclass
class _Topic:
    """Decoded messages of one stamped topic, in log order."""

    logs: np.ndarray
    stamps: np.ndarray
    values: np.ndarray              # (n,) light or (n, 3) pose
    index: np.ndarray               # message index on the topic
    run: np.ndarray = None          # type: ignore[assignment]
    keep: np.ndarray = None         # type: ignore[assignment]


def _by_log(msgs: list[tuple[int, bytes]]) -> list[tuple[int, int, bytes]]:
    """(message index, log, data) sorted by log time (stable: file order breaks ties)."""
    return sorted(((i, lg, d) for i, (lg, d) in enumerate(msgs)), key=lambda x: x[1])


def _light_topic(bag: Path, topic: str, msgs: list[tuple[int, bytes]]) -> _Topic:
    rows = _by_log(msgs)
    logs = np.array([lg for _, lg, _ in rows], dtype=np.int64)
    try:
        stamps, values = cdr.decode_illuminance_values([d for _, _, d in rows])
    except (cdr.CdrError, ValueError, IndexError) as exc:
        for i, _, d in rows:                  # find the first bad message and name it
            _decode(bag, topic, cdr.decode_illuminance, d, i)
        raise _fail(bag, topic, f"malformed message: {exc}") from exc
    return _Topic(logs, stamps, values, np.array([i for i, _, _ in rows], dtype=np.int64))


def _pose_topic(bag: Path, topic: str, msgs: list[tuple[int, bytes]]) -> _Topic:
    rows = _by_log(msgs)
    logs = np.array([lg for _, lg, _ in rows], dtype=np.int64)
    stamps = np.empty(len(rows), dtype=np.int64)
    values = np.empty((len(rows), 3), dtype=np.float64)
    for k, (i, _, d) in enumerate(rows):
        s, _frame, x, y, yaw = _decode(bag, topic, cdr.decode_pose_stamped, d, i)
        stamps[k], values[k] = s, (x, y, yaw)
    return _Topic(logs, stamps, values, np.array([i for i, _, _ in rows], dtype=np.int64))


def _check_light(check: _Checker, topic: str, t: _Topic) -> np.ndarray:
    """Mask of light values that break the contract (each refused or counted)."""
    v = t.values
    bad = ~np.isfinite(v) | (v < rc.RAW_MIN) | (v > rc.RAW_MAX)
    bad &= t.keep
    for k in np.nonzero(bad)[0]:
        check.bad(topic, int(t.index[k]), f"raw count {float(v[k])!r} is outside [0, 4095] or not finite")
    return bad


def _check_pose(check: _Checker, topic: str, t: _Topic, half: float) -> np.ndarray:
    v = t.values
    finite = np.all(np.isfinite(v), axis=1)
    with np.errstate(invalid="ignore"):
        outside = np.any(np.abs(v[:, :2]) > half + POSE_MARGIN, axis=1)
    bad = (~finite | outside) & t.keep
    for k in np.nonzero(bad)[0]:
        x, y, yaw = (float(c) for c in v[k])
        why = ("is not finite" if not finite[k] else
               f"is outside the arena (walls at +-{half:g} m, margin {POSE_MARGIN:g} m)")
        check.bad(topic, int(t.index[k]), f"pose (x={x!r}, y={y!r}, yaw={yaw!r}) {why}")
    return bad


def _run_of_log(boundaries: np.ndarray, logs: np.ndarray) -> np.ndarray:
    """Run of unstamped messages: how many runs began at or before their log time."""
    return np.searchsorted(boundaries, logs, side="right").astype(np.int64)


def _flags(msgs: list[tuple[int, int, bool]], first_log: np.ndarray, last_log: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Flag per step of one run (msgs: (index, log, value) in log order) and which steps got one."""
    n = len(first_log)
    values = [v for _, _, v in msgs]
    if len(values) == n:
        return np.array(values, dtype=bool), np.ones(n, dtype=bool)
    # Counts differ: give each flag to the step whose light messages were logged nearest to it
    # (a publisher may send the flag just before or just after the step's light messages).
    flags = np.zeros(n, dtype=bool)
    seen = np.zeros(n, dtype=bool)
    order = np.argsort(first_log, kind="stable")
    lo, hi = first_log[order], last_log[order]
    for _, log_ns, value in msgs:
        k = int(np.searchsorted(lo, log_ns, side="right"))
        best, best_gap = -1, None
        for c in (k - 1, k):
            if 0 <= c < n:
                gap = max(lo[c] - log_ns, log_ns - hi[c], 0)
                if best_gap is None or gap < best_gap:
                    best, best_gap = c, gap
        if best >= 0:
            flags[order[best]] = value
            seen[order[best]] = True
    return flags, seen


@dataclass
class _Marker:
    log: int
    index: int
    desc: dict
    start: int | None          # episode_start_stamp_ns of its description
    starts_episode: bool = True


def _markers(run_descs: list[tuple[int, dict]], run_eps: list[tuple[int, int]],
             fallback: dict, restart_log: int | None) -> list[_Marker]:
    """Episode starts of one run, in log order.

    /arena/episode messages mark starts (repeats of the index in a row are one start); a
    description whose ``episode`` none of them marks (the latched description a recorder
    gets when it joins) marks one too. A run after a restart starts with an episode.
    """
    marks: list[tuple[int, int]] = []
    for log_ns, index in run_eps:
        if not marks or marks[-1][1] != index:
            marks.append((log_ns, index))
    on_topic = {i for _, i in marks}
    previous = None
    for log_ns, d in run_descs:
        index = int(d["episode"])
        if index not in on_topic and index != previous:
            marks.append((log_ns, index))
        previous = index
    marks.sort(key=lambda m: m[0])
    out = []
    for log_ns, index in marks:
        same = [(abs(lg - log_ns), lg, d) for lg, d in run_descs if int(d["episode"]) == index]
        if same:
            desc = min(same, key=lambda x: (x[0], x[1]))[2]
        else:
            before = [d for lg, d in run_descs if lg <= log_ns]
            desc = before[-1] if before else fallback
        start = desc.get(rc.EPISODE_START_STAMP_KEY)
        ok = isinstance(start, int) and not isinstance(start, bool) and start >= 0
        out.append(_Marker(log_ns, index, desc, int(start) if ok else None))
    if restart_log is not None and (not out or out[0].log > restart_log):
        # the restart itself starts an episode; its start stamp precedes every stamp of the run
        out.insert(0, _Marker(restart_log, int(fallback["episode"]), fallback, _INT64_MIN))
    return out


# --------------------------------------------------------------------------- one bag

@dataclass
class _Robot:
    name: str
    stamps: np.ndarray
    run: np.ndarray
    raw: np.ndarray
    first_log: np.ndarray
    last_log: np.ndarray
    poses: np.ndarray
    flags: np.ndarray
    cmd: np.ndarray | None
    carrying: np.ndarray | None = None


def _load(path: str | Path, task: str | None, *, allow_truncated: bool,
          description: Mapping[str, Any] | None, episode_offset: int, invalid: str,
          account: BagAccount | None) -> tuple[list[Trajectory], BagAccount, Arena]:
    bag = Path(path)
    acc = account if account is not None else BagAccount(str(bag))
    check = _Checker(bag, invalid, acc)
    try:
        reader = BagReader(bag, allow_truncated=allow_truncated)
    except BagError as exc:
        raise LoaderError(str(exc)) from exc
    _check_types(bag, reader)
    acc.recorder = _recorder_summary(bag, reader.custom_data)
    topics = reader.topics()
    try:
        by_topic = reader.raw_by_topic()
    except BagError as exc:
        raise LoaderError(str(exc)) from exc
    acc.truncated = reader.damage
    for t, count in reader.message_counts().items():
        unread = count - len(by_topic.get(t, []))
        if unread > 0 and reader.damage:
            acc.lost[t] = acc.lost.get(t, 0) + unread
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
    arena = _bag_arena(bag, descs)

    # Stamped topics: decode; split the bag into runs (data/runs.py); check stamps per run.
    lights: dict[str, list[_Topic]] = {}
    poses: dict[str, _Topic | None] = {}
    stamped_of: dict[str, list[tuple[str, _Topic]]] = {}
    for name in robots:
        t = rc.robot_topics(name)
        needs_pose = get_task(bag_task).needs_pose
        own = list(t.task_sensors(bag_task))         # carrying, for tasks that observe it
        required = list(t.ls) + [t.task_flag] + ([t.pose] if needs_pose else []) + own
        for topic in required:
            if topic not in topics:
                raise _fail(bag, topic, f"missing (robot {name} of the description; {bag_task} needs it)"
                            if topic in own else f"missing (robot {name} of the description)")
        if not any(by_topic[x] for x in t.ls):
            raise _fail(bag, t.ls[0], f"robot {name} has no light messages")
        if needs_pose and not by_topic[t.pose]:
            raise _fail(bag, t.pose, f"robot {name} has no pose messages ({bag_task} needs them)")
        for topic in own:
            if not by_topic[topic]:
                raise _fail(bag, topic, f"robot {name} has no {topic.rsplit('/', 1)[-1]} messages "
                            f"({bag_task} needs them)")
        stamped = [(x, _light_topic(bag, x, by_topic[x])) for x in t.ls]
        pose = _pose_topic(bag, t.pose, by_topic[t.pose]) if by_topic.get(t.pose) else None
        if pose is not None:
            stamped.append((t.pose, pose))
        stamped_of[name] = stamped
        lights[name] = [tp for _, tp in stamped[:8]]
        poses[name] = pose
    split = split_runs({name: [(tp.logs, tp.stamps) for _, tp in stamped]
                        for name, stamped in stamped_of.items()},
                       _description_starts(descs),
                       acc.recorder["restarts"] if acc.recorder is not None else [])
    num_runs = split.num_runs
    last_log_of_run: dict[int, int] = {}
    first_log_of_run: dict[int, int] = {}
    for stamped in stamped_of.values():
        for topic, tp in stamped:
            tp.run = split.run_of(tp.logs)
            tp.keep = _check_stamps(check, topic, tp, tp.run)
            for r in np.unique(tp.run):
                logs_r = tp.logs[tp.run == r]
                last, first = int(logs_r.max()), int(logs_r.min())
                last_log_of_run[int(r)] = max(last_log_of_run.get(int(r), last), last)
                first_log_of_run[int(r)] = min(first_log_of_run.get(int(r), first), first)
    acc.restarts = split.restarts
    for r in acc.restarts:
        log.warning("bag %s: stamps go back from %d ns to %d ns at log time %d ns%s: the driver "
                    "or simulator restarted; the steps after it form a new run and start a new "
                    "episode", bag, r["stamp_before_ns"], r["stamp_after_ns"], r["log_time_ns"],
                    " (the recorder marked it too)" if r["recorder_marked"] else "")
    acc.ignored_restart_marks = split.ignored_marks
    for m in split.ignored_marks:
        log.warning("bag %s: the recorder marked a restart at log time %d ns (stamps %d ns -> %d "
                    "ns) that the sensor stamps do not show (on no robot do most sensor topics "
                    "go back there): not split there", bag, m["log_time_ns"],
                    m["stamp_before_ns"], m["stamp_after_ns"])
    reference = _lockstep_steps(lights) if _is_lockstep(descs) else None
    ep_msgs = [(lg, int(_decode(bag, rc.EPISODE_TOPIC, cdr.decode_uint32, d, i)))
               for i, lg, d in _by_log(by_topic.get(rc.EPISODE_TOPIC, []))]
    boundaries = _run_boundaries(num_runs, first_log_of_run, last_log_of_run,
                                 [lg for lg, _ in descs] + [lg for lg, _ in ep_msgs])
    per_robot = [_robot(bag, name, lights[name], poses[name], by_topic, check, arena, acc,
                        boundaries, bag_task, reference) for name in robots]
    out = _episodes(bag, bag_task, per_robot, descs, ep_msgs, boundaries, num_runs,
                    episode_offset, acc)
    return out, acc, arena


def _description_starts(descs: list[tuple[int, dict]]) -> list[tuple[int, int]]:
    """(log time, episode_start_stamp_ns) of the descriptions that carry a valid one."""
    out = []
    for lg, d in descs:
        start = d.get(rc.EPISODE_START_STAMP_KEY)
        if isinstance(start, int) and not isinstance(start, bool) and start >= 0:
            out.append((lg, int(start)))
    return out


def _is_lockstep(descs: list[tuple[int, dict]]) -> bool:
    """Every description says mode lockstep: every robot is stepped at every stamp."""
    return all(d.get("mode") == "lockstep" for _, d in descs)


def _lockstep_steps(lights: Mapping[str, list[_Topic]]) -> dict[int, np.ndarray]:
    """run -> the sorted stamps at which any robot has a kept light message (lockstep: the
    steps every robot was stepped at)."""
    runs: dict[int, list[np.ndarray]] = {}
    for topics in lights.values():
        for tp in topics:
            for r in np.unique(tp.run):
                runs.setdefault(int(r), []).append(tp.stamps[tp.keep & (tp.run == r)])
    return {r: np.unique(np.concatenate(parts)) for r, parts in runs.items()}


def _run_boundaries(num_runs: int, first_log: Mapping[int, int], last_log: Mapping[int, int],
                    marker_logs: list[int]) -> np.ndarray:
    """Log time at which each run after the first begins, for unstamped messages.

    Between the last stamped message of run k - 1 and the first of run k, run k begins at
    the first description or episode marker (the restarted process announces itself), and
    at the latest half way (a driver without markers: the old process's last flags are
    logged just after its last step, the new one's first flags just before its first step).
    """
    marker_logs = sorted(marker_logs)
    bounds = []
    for k in range(1, num_runs):
        end, begin = last_log[k - 1], first_log[k]
        mid = end + max(0, begin - end) // 2 + 1
        announced = [lg for lg in marker_logs if end < lg <= begin]
        bounds.append(min([mid] + announced[:1]))
    return np.array(bounds, dtype=np.int64)


def _episodes(bag: Path, task: str, per_robot: list[_Robot], descs: list[tuple[int, dict]],
              ep_msgs: list[tuple[int, int]], boundaries: np.ndarray, num_runs: int,
              episode_offset: int, acc: BagAccount) -> list[Trajectory]:
    """Split every run's steps into episodes (module docstring) and build the Trajectories."""
    desc_runs = _run_of_log(boundaries, np.array([lg for lg, _ in descs], dtype=np.int64))
    ep_runs = _run_of_log(boundaries, np.array([lg for lg, _ in ep_msgs], dtype=np.int64))
    out: list[Trajectory] = []
    number = episode_offset
    arenas: dict[int, Arena] = {}
    for run in range(num_runs):
        run_descs = [x for x, r in zip(descs, desc_runs) if r == run]
        earlier = [d for (_, d), r in zip(descs, desc_runs) if r < run]
        # the run's first description, else the last one before it (a driver that
        # describes its arena once), else the bag's first
        fallback = run_descs[0][1] if run_descs else (earlier or [descs[0][1]])[-1]
        marks = _markers(run_descs, [x for x, r in zip(ep_msgs, ep_runs) if r == run], fallback,
                         None if run == 0 else int(boundaries[run - 1]))
        starts = [m.start for m in marks]
        use_stamps = bool(marks) and all(s is not None for s in starts) and \
            all(b > a for a, b in zip(starts, starts[1:]))
        segments: dict[int, list[tuple[int, np.ndarray]]] = {}
        for j, rob in enumerate(per_robot):
            rows = np.nonzero(rob.run == run)[0]
            if len(rows) == 0:
                continue
            if use_stamps:
                edges, at = np.array(starts, dtype=np.int64), rob.stamps[rows]
            else:
                edges, at = np.array([m.log for m in marks], dtype=np.int64), rob.last_log[rows]
            seg = np.searchsorted(edges, at, side="right") - 1
            for s in np.unique(seg):
                segments.setdefault(int(s), []).append((j, rows[seg == s]))
        for s in sorted(segments):
            mark = marks[s] if s >= 0 else None       # None: before the recording's first marker
            desc = mark.desc if mark is not None else fallback
            if id(desc) not in arenas:
                arenas[id(desc)] = Arena.from_description(desc)
            complete_any = False
            for j, rows in segments[s]:
                rob = per_robot[j]
                if mark is None:
                    acc.robots[rob.name].partial += len(rows)
                complete = mark is not None and len(rows) >= int(desc["episode_steps"])
                complete_any |= complete
                out.append(Trajectory(
                    task=task, bag=str(bag), robot_name=rob.name, robot=j, episode=number,
                    episode_index=mark.index if mark is not None else -1,
                    stamps_ns=rob.stamps[rows], raw_light=rob.raw[rows], poses=rob.poses[rows],
                    flags=rob.flags[rows], complete=complete, arena=arenas[id(desc)],
                    description=desc, cmd=None if rob.cmd is None else rob.cmd[rows],
                    num_boxes=len(desc["boxes"]),
                    carrying=None if rob.carrying is None else rob.carrying[rows]))
            if mark is not None:
                for rob in per_robot:
                    acc.robots[rob.name].described += int(desc["episode_steps"])
            acc.episodes += 1
            acc.complete_episodes += int(complete_any)
            number += 1
    return out


_WHY = {"incomplete": "without all 8 light sensors",
        "absent": "lost on all 8 light topics (lockstep: the other robots have them)",
        "invalid": "with an invalid value"}


def _log_dropped(bag: Path, name: str, ra: RobotAccount,
                 dropped: list[tuple[tuple[int, int], str, list[str]]]) -> None:
    """One log line for the steps of a robot that are not loaded, by reason, with the first
    few (run, stamp) of each; those are also kept in RobotAccount.dropped."""
    if not dropped:
        return
    parts = []
    for why, text in _WHY.items():
        mine = [(k, topics) for k, w, topics in dropped if w == why]
        if not mine:
            continue
        shown = []
        for (run, stamp), topics in mine[:LOGGED_PER_TOPIC]:
            ra.dropped.append({"why": why, "run": run, "stamp_ns": stamp, "missing": topics})
            miss = (f": {', '.join(x.rsplit('/', 1)[-1] for x in topics)} missing"
                    if why == "incomplete" else "")
            shown.append(f"run {run} stamp {stamp} ns{miss}")
        more = f", ... ({len(mine)} in all)" if len(mine) > LOGGED_PER_TOPIC else ""
        parts.append(f"{len(mine)} {text} ({'; '.join(shown)}{more})")
    log.warning("bag %s: robot %s: %d step(s) not loaded: %s", bag, name, len(dropped),
                ", ".join(parts))


def _robot(bag: Path, name: str, lights: list[_Topic], pose: _Topic | None,
           by_topic: Mapping[str, list[tuple[int, bytes]]], check: _Checker, arena: Arena,
           acc: BagAccount, boundaries: np.ndarray, task: str,
           reference: Mapping[int, np.ndarray] | None = None) -> _Robot:
    """Steps of one robot: (run, stamp) keys with all 8 valid light values, poses, flags,
    carrying (tasks that observe it), cmds. reference (lockstep): run -> the stamps every
    robot was stepped at; those this robot has no light message of are counted absent."""
    t = rc.robot_topics(name)
    ra = acc.robots.setdefault(name, RobotAccount())
    cells: dict[tuple[int, int], list] = {}
    bad_keys: set[tuple[int, int]] = set()
    for i, tp in enumerate(lights):
        bad = _check_light(check, t.ls[i], tp)
        for k in range(len(tp.stamps)):
            if not tp.keep[k]:
                continue
            key = (int(tp.run[k]), int(tp.stamps[k]))
            if bad[k]:
                bad_keys.add(key)
            row = cells.get(key)
            if row is None:
                row = cells[key] = [None] * 8 + [int(tp.logs[k]), int(tp.logs[k])]
            row[i] = tp.values[k]
            row[8] = min(row[8], int(tp.logs[k]))
            row[9] = max(row[9], int(tp.logs[k]))
    if pose is not None:
        bad = _check_pose(check, t.pose, pose, arena.half_size)
        for k in np.nonzero(bad)[0]:
            bad_keys.add((int(pose.run[k]), int(pose.stamps[k])))
        pose.keep &= ~bad
    # Messages lost: a light topic missing a stamp some other sensor of the robot has.
    for i, tp in enumerate(lights):
        lost = len(cells) - int(tp.keep.sum())
        if lost > 0:
            acc.lost[t.ls[i]] = acc.lost.get(t.ls[i], 0) + lost
    # Steps lost on all 8 light topics: only a lockstep arena shows them (the other robots'
    # stamps); typical at a restart, whose first step reaches the recorder on some topics only.
    absent: list[tuple[int, int]] = []
    if reference is not None:
        mine: dict[int, list[int]] = {}
        for r, stamp in cells:
            mine.setdefault(r, []).append(stamp)
        for r, ref in sorted(reference.items()):
            missing = np.setdiff1d(ref, np.array(mine.get(r, []), dtype=np.int64))
            absent.extend((r, int(x)) for x in missing)
        ra.absent += len(absent)
        if absent:
            for topic in t.ls:
                acc.lost[topic] = acc.lost.get(topic, 0) + len(absent)
    # Flags are matched against every stamp the robot published (before steps are dropped),
    # so a dropped step cannot shift the flags of the steps after it.
    all_keys = sorted(cells)
    all_runs = np.array([k[0] for k in all_keys], dtype=np.int64)
    all_first = np.array([cells[k][8] for k in all_keys], dtype=np.int64)
    all_last = np.array([cells[k][9] for k in all_keys], dtype=np.int64)
    def per_step_bools(topic: str) -> tuple[np.ndarray, np.ndarray]:
        """A stamp-less Bool published once per step (task_flag, carrying): its value per
        stamp, and which stamps got one."""
        msgs = [(i, lg, bool(_decode(bag, topic, cdr.decode_bool, d, i)))
                for i, lg, d in _by_log(by_topic.get(topic, []))]
        runs_of = _run_of_log(boundaries, np.array([lg for _, lg, _ in msgs], dtype=np.int64))
        values = np.zeros(len(all_keys), dtype=bool)
        seen = np.ones(len(all_keys), dtype=bool)
        for r in np.unique(all_runs):
            rows = np.nonzero(all_runs == r)[0]
            values[rows], seen[rows] = _flags([m for m, mr in zip(msgs, runs_of) if mr == r],
                                              all_first[rows], all_last[rows])
        return values, seen

    all_flags, has_flag = per_step_bools(t.task_flag)
    own = {topic: per_step_bools(topic) for topic in t.task_sensors(task)}
    complete = np.array([None not in cells[k][:8] for k in all_keys], dtype=bool)
    valid = np.array([k not in bad_keys for k in all_keys], dtype=bool)
    ra.incomplete += int((~complete).sum())
    ra.invalid += int((complete & ~valid).sum())
    _log_dropped(bag, name, ra, [(k, "incomplete", [t.ls[i] for i in range(8) if cells[k][i] is None])
                                 for k, ok in zip(all_keys, complete) if not ok]
                 + [(k, "absent", list(t.ls)) for k in absent]
                 + [(k, "invalid", []) for k, ok, v in zip(all_keys, complete, valid) if ok and not v])
    sel = np.nonzero(complete & valid)[0]
    keys = [all_keys[i] for i in sel]
    if not keys:
        raise _fail(bag, t.ls[0], f"robot {name} has no step with all 8 valid light sensors")
    flags = all_flags[sel]
    missing = int((~has_flag[sel]).sum())
    ra.missing_flags += missing
    if missing:
        acc.lost[t.task_flag] = acc.lost.get(t.task_flag, 0) + missing
    carrying = None
    for topic, (values, seen) in own.items():
        short = int((~seen[sel]).sum())
        if short:
            acc.lost[topic] = acc.lost.get(topic, 0) + short
        if topic == t.carrying:
            carrying = values[sel]
    runs = all_runs[sel]
    stamps = np.array([k[1] for k in keys], dtype=np.int64)
    raw = np.array([cells[k][:8] for k in keys], dtype=np.float64)
    first_log, last_log = all_first[sel], all_last[sel]
    ra.found += len(keys)
    # Poses: latest of the run at or before the step's stamp (else the run's first).
    xyz = np.full((len(keys), 3), np.nan)
    if pose is not None:
        for r in np.unique(runs):
            sel = pose.keep & (pose.run == r)
            if not sel.any():
                continue
            order = np.argsort(pose.stamps[sel], kind="stable")
            ps, pv = pose.stamps[sel][order], pose.values[sel][order]
            rows = np.nonzero(runs == r)[0]
            idx = np.clip(np.searchsorted(ps, stamps[rows], side="right") - 1, 0, len(ps) - 1)
            xyz[rows] = pv[idx]
        if len(keys) and pose.keep.sum() < len(keys):
            acc.lost[t.pose] = acc.lost.get(t.pose, 0) + int(len(keys) - pose.keep.sum())
    # Commands: unstamped. With exactly one per stamp the robot published in a run (a policy
    # answers every step it observed) the n-th command belongs to the n-th stamp, as for
    # flags: log times of different topics are not ordered reliably (a recorder under load
    # logged commands up to 34 ms before their own step's light messages). Otherwise by log
    # time within the run. Matched before steps are dropped, like the flags.
    cmd = None
    cmd_msgs = by_topic.get(t.cmd_vel, [])
    if cmd_msgs:
        cmd_all = np.full((len(all_keys), 2), np.nan)
        rows_by_log = _by_log(cmd_msgs)
        cmd_runs = _run_of_log(boundaries, np.array([lg for _, lg, _ in rows_by_log], dtype=np.int64))
        for r in np.unique(all_runs):
            rows = np.nonzero(all_runs == r)[0]
            mine = [m for m, cr in zip(rows_by_log, cmd_runs) if cr == r]
            if len(mine) == len(rows):
                targets = list(rows)
            else:
                at = np.searchsorted(all_first[rows], [lg for _, lg, _ in mine], side="right") - 1
                targets = [rows[k] if k >= 0 else -1 for k in at]
            for (i, _lg, d), row in zip(mine, targets):
                if row >= 0:
                    cmd_all[row] = _decode(bag, t.cmd_vel, cdr.decode_twist, d, i)
        cmd = cmd_all[complete & valid]          # the kept steps
    return _Robot(name, stamps, runs, raw, first_log, last_log, xyz, flags, cmd, carrying)


# --------------------------------------------------------------------------- public

def load_bag(path: str | Path, task: str | None = None, *, allow_truncated: bool = False,
             description: Mapping[str, Any] | None = None, episode_offset: int = 0,
             report: BagAccount | None = None, invalid: str = "refuse") -> list[Trajectory]:
    """Trajectories of one bag (episodes in order, robots in description order).

    report, if given, is filled with the bag's account. Incomplete episodes are kept
    (flagged ``complete=False``); load_demonstrations refuses bags without a complete one.
    """
    trajectories, _acc, _arena = _load(path, task, allow_truncated=allow_truncated,
                                       description=description, episode_offset=episode_offset,
                                       invalid=invalid, account=report)
    return trajectories


def load_bags(paths: Iterable[str | Path], task: str | None = None, *,
              allow_truncated: bool = False, description: Mapping[str, Any] | None = None,
              reports: list[BagAccount] | None = None, invalid: str = "refuse") -> TrajectorySet:
    """Load several bags of one task; episode numbers run on across bags."""
    paths = [Path(p) for p in paths]
    if not paths:
        raise LoaderError("no bag given")
    episodes: list[Trajectory] = []
    offset = 0
    bag_task = task
    for p in paths:
        eps, acc, arena = _load(p, bag_task, allow_truncated=allow_truncated,
                                description=description, episode_offset=offset,
                                invalid=invalid, account=None)
        if reports is not None:
            reports.append(acc)
        bag_task = arena.task                 # every later bag must be of the first one's task
        if eps:
            offset = max(e.episode for e in eps) + 1
        episodes.extend(eps)
    return TrajectorySet(bag_task, tuple(episodes), tuple(str(p) for p in paths))


def load_demonstrations(paths: Sequence[str | Path] | str | Path, task: str | None = None, *,
                        invalid: str = "refuse", allow_truncated: bool = False,
                        description: Mapping[str, Any] | None = None) -> Demonstrations:
    """Expert demonstrations from bags of one arena, with one account per bag.

    Refuses (LoaderError) bags of another task, bags that describe a different arena than
    the first bag (naming both and the field), invalid values unless ``invalid="drop"``,
    and a bag without a complete episode. Each bag's account is logged as one line.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise LoaderError("no bag given")
    if invalid not in INVALID_MODES:
        raise ValueError(f"invalid must be one of {INVALID_MODES}, got {invalid!r}")
    trajectories: list[Trajectory] = []
    accounts: list[BagAccount] = []
    arena: Arena | None = None
    offset = 0
    for p in paths:
        eps, acc, bag_arena = _load(p, task, allow_truncated=allow_truncated,
                                    description=description, episode_offset=offset,
                                    invalid=invalid, account=None)
        if arena is None:
            arena, first = bag_arena, p
            task = bag_arena.task
        else:
            diff = arena.differences(bag_arena)
            if diff:
                name = diff[0]
                raise LoaderError(
                    f"bags {first} and {p} describe different arenas: {name} is "
                    f"{_show(getattr(arena, name))} in {first} and {_show(getattr(bag_arena, name))} "
                    f"in {p} (differing: {diff}); train on bags of one arena")
        if acc.complete_episodes == 0:
            raise LoaderError(f"bag {p}: no complete episode ({acc.summary()}); a demonstration "
                              f"needs at least one episode recorded from its start to its "
                              f"episode_steps")
        log.info("%s", acc.summary())
        accounts.append(acc)
        trajectories.extend(eps)
        offset = max(e.episode for e in eps) + 1
    assert arena is not None
    if arena.defaulted:
        log.info("the bags' description does not carry %s: SimConfig defaults used",
                 ", ".join(arena.defaulted))
    return Demonstrations(TrajectorySet(arena.task, tuple(trajectories), tuple(map(str, paths))),
                          arena, tuple(accounts))
