"""Completeness of a live recording: what the recorder got per topic against what was published.

Nothing in the graph announces what it published (a real driver does not either), so the
expected counts are inferred from what did arrive:

* **Steps (stamped topics).** Every sensor message of one step carries the same
  ``header.stamp`` (docs/ARCHITECTURE.md). The steps of a robot are the union of the stamps on
  all its stamped topics (``ls0..7``, ``odom``, ``pose``); in lockstep (a description with
  ``mode: lockstep``) the union across all robots the description lists, since every robot is
  stepped each time. With a description that gives ``control_period``, ``episode_steps`` and
  ``episode_start_stamp_ns``, the stamps of each episode are also filled in on that grid
  (start + k period, up to ``episode_steps`` or up to two periods before the next episode's
  start: the simulator skips one period at each episode start), so a step lost on *every*
  topic at once is counted too. Only steps between the first and the last stamp the
  recording saw are expected: a recorder that starts late has missed nothing. A stamped
  topic's ``expected`` is the number of those steps.
* **task_flag** and **carrying** (Bools, no stamp; carrying only for tasks that observe it)
  are published by the simulator once per step, so once a description is known their
  ``expected`` is the robot's step count too.
* The other stamp-less topics (``cmd_vel``, ``reward``, ``irl_reward``, ``/arena/episode``,
  the description, ``/arena``) have no reference: ``expected`` = ``received``.
* **Commands.** A policy answers each step with one ``cmd_vel``, but a step without a command
  is either a lost message or a policy that did not answer (absent, restarting, too slow), and
  a Twist has no stamp to tell which. So commands do not make a recording incomplete; the
  summary's ``commands`` section gives, per ``cmd_vel`` topic of a robot with steps, the
  commands received against the robot's steps, and :func:`describe_commands` names the robots
  that are short by more than one per segment (the last step's command can arrive after the
  recording stopped).

**Restarts.** A stamp that goes back on a topic (or an episode start stamp that goes back in
the description) means the simulator or driver restarted. It is recorded once in
``restarts`` (the first topic that shows it), later topics that go back join it, and stamps
after it are counted in a new segment, so the same stamp before and after a restart are two
different steps.

Not detected: messages lost on every topic at once at the very end of the recording (no later
message reveals them), steps lost on every stamped topic without a description grid, losses on
the stamp-less topics other than task_flag and carrying, and duplicates (counted as received).

The summary is stored as JSON text under the bag's ``custom_data`` key ``completeness``
(format ``swarm-irl-completeness/1``); docs/bags.md describes it.
"""
from __future__ import annotations

import bisect
import json
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from epuck_sim import ros_contract as rc

from .stamp_runs import StampRuns

FORMAT = "swarm-irl-completeness/1"
CUSTOM_DATA_KEY = "completeness"
# Kinds whose message starts with a std_msgs/Header: their stamp identifies the step.
STAMPED_KINDS = frozenset(rc.LIGHT_KINDS + ("odom", "pose"))
# Topics whose samples supersede each other (state, not a stream): counted, but a loss there
# does not make the recording incomplete (the simulator publishes /arena on a depth-1 latched
# writer every 0.2 s; a newer marker array replaces the one missed).
SUPERSEDED_TOPICS = frozenset({rc.ARENA_TOPIC})
# Offset separating the stamps of consecutive segments (restarts) in one integer key.
_SEGMENT = 10 ** 19
_LOWEST, _HIGHEST = -(1 << 127), 1 << 127     # bounds of every key


@dataclass
class Restart:
    """A point where stamps went back: a restarted simulator or driver."""

    log_time_ns: int
    stamp_before_ns: int
    stamp_after_ns: int

    def to_dict(self) -> dict[str, int]:
        return {"log_time_ns": int(self.log_time_ns), "stamp_before_ns": int(self.stamp_before_ns),
                "stamp_after_ns": int(self.stamp_after_ns)}


@dataclass
class _Stream:
    """Per-topic state: robot, kind, segment, newest stamp and key, counts. O(1) per topic: the
    steps a stamped topic missed are its robot's steps minus the distinct stamps it had."""

    robot: str | None = None
    stamped: bool = False
    segment: int = 0
    last_stamp: int | None = None
    last_key: int | None = None      # segment-keyed; keys only grow on one topic
    distinct: int = 0                # distinct stamps (keys) received
    received: int = 0
    flag: bool = False
    command: bool = False


@dataclass
class _Steps:
    """The step stamps (segment-keyed) one robot's topics delivered, or the lockstep robots'
    together: their union as progressions, what was settled, and each segment's extent."""

    runs: StampRuns = field(default_factory=lambda: StampRuns(_SEGMENT))
    lo: dict[int, int] = field(default_factory=dict)     # segment -> smallest key seen
    hi: dict[int, int] = field(default_factory=dict)     # segment -> largest key seen
    cut: int | None = None           # keys below it are settled
    settled: int = 0                 # expected steps below cut
    off_grid: set[tuple[int, int]] = field(default_factory=set)   # (segment, episode start)
    last: int | None = None          # the key added last (the robot's other topics repeat it)

    def add(self, key: int) -> None:
        if key == self.last:
            return
        self.last = key
        if self.cut is not None and key < self.cut:
            return                   # a late stamp of a settled step: counted in settled already
        seg = key // _SEGMENT
        self.runs.add(key)
        if key < self.lo.get(seg, key + 1):
            self.lo[seg] = key
        if key > self.hi.get(seg, key - 1):
            self.hi[seg] = key


class CompletenessTracker:
    """Counts received messages per topic and infers how many were published (see module doc).

    Call :meth:`on_message` for every message written (with its stamp if the topic is
    stamped), :meth:`on_description` for every parsed
    ``/arena/description``, and :meth:`summary` for the numbers.

    Memory is O(topics): per topic a few counters, per robot (or lockstep arena) the union of
    its step stamps as runs on the period grid (:class:`StampRuns`, one run per episode when
    nothing is lost on every topic at once) and the current episodes' start stamps;
    :meth:`compact` settles what is older than a horizon so irregular clocks stay bounded too.
    """

    def __init__(self, topics: Iterable[str]) -> None:
        self._streams: dict[str, _Stream] = {}
        for topic in topics:
            self.add_topic(topic)
        self.restarts: list[Restart] = []
        self._desc_segment = 0
        self._desc_last_start: int | None = None
        self._episode_starts: dict[int, list[int]] = {}   # segment -> sorted start stamps
        self.period_ns: int | None = None
        self.episode_steps: int | None = None
        self.lockstep = False
        self.robots: set[str] = set()
        self._cutoff: int | None = None          # segment-keyed; older steps are settled
        self._robot_steps: dict[str, _Steps] = {}
        self._lockstep_steps: _Steps | None = None   # union of the lockstep group's robots
        self._lockstep_members: frozenset[str] | None = None

    def add_topic(self, topic: str) -> None:
        """Track `topic` (idempotent)."""
        if topic in self._streams:
            return
        parsed = rc.parse_robot_topic(topic)
        s = _Stream()
        if parsed is not None:
            s.robot = parsed[0]
            s.stamped = parsed[1] in STAMPED_KINDS
            s.flag = parsed[1] in rc.PER_STEP_UNSTAMPED_KINDS     # task_flag, carrying
            s.command = parsed[1] in rc.COMMAND_KINDS
        self._streams[topic] = s

    def is_stamped(self, topic: str) -> bool:
        s = self._streams.get(topic)
        return bool(s and s.stamped)

    # ------------------------------------------------------------------ input

    def on_message(self, topic: str, log_time_ns: int,
                   stamp_ns: int | None = None) -> Restart | None:
        """Count one message; returns a new Restart when this message revealed one."""
        s = self._streams[topic]
        s.received += 1
        restart = None
        if stamp_ns is not None and s.stamped:
            if s.last_stamp is not None and stamp_ns < s.last_stamp:
                restart = self._pass_restart(s, s.last_stamp, stamp_ns, log_time_ns)
            elif s.last_stamp is None and self.restarts and \
                    stamp_ns < self.restarts[-1].stamp_before_ns:
                s.segment = len(self.restarts)     # a topic first heard after a restart
            s.last_stamp = stamp_ns
            key = stamp_ns + s.segment * _SEGMENT
            if key != s.last_key:                  # equal: a duplicate
                s.last_key = key
                s.distinct += 1
                steps = self._robot_steps.get(s.robot)
                if steps is None:
                    steps = self._robot_steps[s.robot] = _Steps(cut=self._cutoff)
                steps.add(key)
                if self._lockstep_steps is not None and s.robot in self._lockstep_members:
                    self._lockstep_steps.add(key)
        return restart

    def on_description(self, description: Mapping[str, Any], log_time_ns: int) -> Restart | None:
        """Use a parsed /arena/description: episode grid, period, lockstep; may reveal a restart."""
        restart = None
        try:
            period = float(description["control_period"])
            steps = int(description["episode_steps"])
            if period > 0 and steps > 0:
                self.period_ns = int(round(period * 1e9))
                self.episode_steps = steps
        except (KeyError, TypeError, ValueError):
            pass
        self.lockstep = description.get("mode") == "lockstep"
        robots = description.get("robots")
        if isinstance(robots, list):
            self.robots = {str(r) for r in robots}
        start = description.get(rc.EPISODE_START_STAMP_KEY)
        if isinstance(start, int) and not isinstance(start, bool) and start >= 0:
            if self._desc_last_start is not None and start < self._desc_last_start:
                holder = _Stream(segment=self._desc_segment)
                restart = self._pass_restart(holder, self._desc_last_start, start, log_time_ns)
                self._desc_segment = holder.segment
            self._desc_last_start = start
            starts = self._episode_starts.setdefault(self._desc_segment, [])
            i = bisect.bisect_left(starts, start)
            if i == len(starts) or starts[i] != start:
                starts.insert(i, start)
        return restart

    def _pass_restart(self, s: _Stream, before: int, after: int, log_time_ns: int) -> Restart | None:
        """Move stream `s` past the next restart; create that restart if nobody saw it yet."""
        created = None
        if s.segment >= len(self.restarts):
            created = Restart(int(log_time_ns), int(before), int(after))
            self.restarts.append(created)
        s.segment += 1
        return created

    # ------------------------------------------------------------------ step groups

    def _in_lockstep_group(self, robot: str | None) -> bool:
        return self.lockstep and (not self.robots or robot in self.robots)

    def _group(self, s: _Stream) -> str | None:
        """Key of the step group of a stamped stream: None = every robot of a lockstep arena."""
        return None if self._in_lockstep_group(s.robot) else s.robot

    def _groups(self) -> dict[str | None, _Steps]:
        """The step groups as the latest description defines them (the lockstep union is
        rebuilt from the robots' unions when its members change)."""
        members = frozenset(r for r in self._robot_steps if self._in_lockstep_group(r))
        if not self.lockstep:
            self._lockstep_steps, self._lockstep_members = None, None
        elif members != self._lockstep_members:
            union = _Steps(cut=self._cutoff)
            parts = [self._robot_steps[r] for r in members]
            union.settled = max((p.settled for p in parts), default=0)
            for p in parts:
                union.off_grid |= p.off_grid
                for key in p.runs:
                    union.add(key)
                for seg, v in p.lo.items():
                    union.lo[seg] = min(v, union.lo.get(seg, v))
                for seg, v in p.hi.items():
                    union.hi[seg] = max(v, union.hi.get(seg, v))
            self._lockstep_steps, self._lockstep_members = union, members
        out: dict[str | None, _Steps] = {r: st for r, st in self._robot_steps.items()
                                         if self._lockstep_members is None
                                         or r not in self._lockstep_members}
        if self._lockstep_steps is not None and self._lockstep_members:
            out[None] = self._lockstep_steps
        return out

    def _count(self, g: _Steps, lo: int, hi: int) -> int:
        """Expected steps of group `g` with keys in [lo, hi]: its stamps, plus the episode-grid
        stamps within its first..last stamp of a segment, for the episodes whose stamps all lie
        on the grid."""
        total = g.runs.count(lo, hi)
        period, n_steps = self.period_ns, self.episode_steps
        if not period or not n_steps:
            return total
        for seg, seg_hi in g.hi.items():
            base = seg * _SEGMENT
            starts = self._episode_starts.get(seg)
            if not starts or base + _SEGMENT <= lo or base > hi:
                continue
            first, last = g.lo[seg] - base, seg_hi - base
            for i, start in enumerate(starts):
                region_end = starts[i + 1] - 1 if i + 1 < len(starts) else _SEGMENT - 1
                if (seg, start) in g.off_grid or g.runs.off_grid(
                        base + start, base + region_end, base + start, period):
                    continue             # stamps off the grid: not this simulator's clock
                end = start + n_steps * period
                if i + 1 < len(starts):
                    end = min(end, starts[i + 1] - 2 * period)
                a = max(start, first, lo - base)
                b = min(end, last, hi - base)
                if a > b:
                    continue
                k0, k1 = -(-(a - start) // period), (b - start) // period
                if k1 < k0:
                    continue
                total += (k1 - k0 + 1) - g.runs.count(base + start + k0 * period,
                                                      base + start + k1 * period)
        return total

    def _total(self, g: _Steps) -> int:
        """Expected steps of group `g` (settled ones included)."""
        return g.settled + self._count(g, -1 if g.cut is None else g.cut, 1 << 127)

    def compact(self, horizon_ns: int) -> int:
        """Settle the steps older than `horizon_ns` of stamp time behind the newest stamp (of
        the newest segment): their count is kept and their stamps dropped, so memory and the
        cost of a check stay bounded on long recordings even with an irregular clock (on the
        period grid a robot's stamps are a few runs anyway). Returns the stamps dropped.

        A message of a settled step that arrives later still counts as received on its topic.
        A robot whose topics are all silent for longer than the horizon gets no grid steps for
        that silence (as before the compaction)."""
        newest = max((s.last_key for s in self._streams.values()
                      if s.stamped and s.last_key is not None), default=None)
        if newest is None:
            return 0
        cutoff = newest - int(horizon_ns)
        if self._cutoff is not None and cutoff <= self._cutoff:
            return 0
        groups = self._groups()
        dropped = sum(self._settle(g, cutoff) for g in groups.values())
        shadows = [st for r, st in self._robot_steps.items()      # kept for a regrouping
                   if self._lockstep_members is not None and r in self._lockstep_members]
        for st in shadows:
            self._settle(st, cutoff)
        self._cutoff = cutoff
        for seg, starts in self._episode_starts.items():   # keep the episode holding cutoff
            i = bisect.bisect_right(starts, cutoff - seg * _SEGMENT) - 1
            if i > 0:
                del starts[:i]
        for g in list(groups.values()) + shadows:
            g.off_grid = {(seg, st) for seg, st in g.off_grid
                          if st in self._episode_starts.get(seg, ())}
        return dropped

    def _settle(self, g: _Steps, cutoff: int) -> int:
        """Count group `g`'s expected steps below min(cutoff, its newest + 1) into
        g.settled and drop those stamps; returns how many stamps were dropped."""
        if not g.hi:
            g.cut = cutoff if g.cut is None else max(g.cut, cutoff)
            return 0
        cut = min(cutoff, max(g.hi.values()) + 1)
        low = _LOWEST if g.cut is None else g.cut
        if cut <= low:
            return 0
        g.settled += self._count(g, low, cut - 1)
        if self.period_ns:               # remember the episodes found off the grid
            for seg, starts in self._episode_starts.items():
                base = seg * _SEGMENT
                for i, start in enumerate(starts):
                    if base + start >= cut or (seg, start) in g.off_grid:
                        continue
                    end = base + (starts[i + 1] - 1 if i + 1 < len(starts) else _SEGMENT - 1)
                    if g.runs.off_grid(base + start, min(end, cut - 1), base + start, self.period_ns):
                        g.off_grid.add((seg, start))
        g.cut = cut
        return g.runs.drop_below(cut)

    # ------------------------------------------------------------------ output

    def _totals(self, groups: Mapping[str | None, _Steps]) -> dict[str | None, int]:
        """Expected steps per group, settled ones included."""
        return {key: g.settled + self._count(g, _LOWEST if g.cut is None else g.cut, _HIGHEST)
                for key, g in groups.items()}

    def topic_counts(self, final: bool = True, totals: Mapping[str | None, int] | None = None
                     ) -> dict[str, dict[str, int]]:
        """{topic: {"received": n, "expected": m}} (m >= n); `totals` is :meth:`_totals`
        when the caller has it already.

        `final` = False gives a lower bound while recording: a topic is only blamed for the
        steps before its own newest stamp (a reliable subscription delivers each writer's
        samples in order, so a step it has passed will not come any more), since topics run
        up to seconds apart while DDS repairs a sample; task_flag is then not judged.
        """
        groups = self._groups()
        totals = self._totals(groups) if totals is None else totals
        flag_steps = self.period_ns is not None     # a description of this simulator is known
        upto: dict[tuple[int, int], int] = {}       # (group id, newest key) -> expected steps
        out = {}
        for topic, s in self._streams.items():
            lost = 0
            if s.stamped:
                key = self._group(s)
                g = groups.get(key)
                if g is not None and s.last_key is not None:
                    if final:
                        expected = totals[key]
                    else:
                        memo = (id(g), s.last_key)
                        if memo not in upto:
                            upto[memo] = g.settled + self._count(
                                g, _LOWEST if g.cut is None else g.cut, s.last_key)
                        expected = upto[memo]
                    lost = max(0, expected - s.distinct)
            elif s.flag and flag_steps and final:
                lost = max(0, totals.get(self._group(s), 0) - s.received)
            out[topic] = {"received": s.received, "expected": s.received + lost}
        return out

    def command_counts(self, totals: Mapping[str | None, int] | None = None
                       ) -> dict[str, dict[str, int]]:
        """{cmd_vel topic: {"received": n, "steps": m}} for the robots with steps (see the
        module doc: a shortfall is a lost command or a step the policy did not answer)."""
        totals = self._totals(self._groups()) if totals is None else totals
        out = {}
        for topic, s in self._streams.items():
            if s.command and s.robot is not None:
                n_steps = totals.get(self._group(s), 0)
                if n_steps:
                    out[topic] = {"received": s.received, "steps": n_steps}
        return out

    def memory_items(self) -> int:
        """Integers the step counting holds beyond a fixed amount per topic (runs, episode
        starts, off-grid marks): what grows with a recording's irregularities, not its length."""
        steps = list(self._robot_steps.values()) + (
            [self._lockstep_steps] if self._lockstep_steps is not None else [])
        return (sum(3 * g.runs.runs + 2 * len(g.lo) + 2 * len(g.hi) + len(g.off_grid) for g in steps)
                + sum(len(v) for v in self._episode_starts.values()))

    def summary(self, final: bool = True) -> dict[str, Any]:
        """The completeness summary (format swarm-irl-completeness/1); `final` as in
        :meth:`topic_counts` (the bag gets the final one)."""
        totals = self._totals(self._groups())
        topics = self.topic_counts(final, totals)
        complete = all(c["received"] >= c["expected"] for t, c in topics.items()
                       if t not in SUPERSEDED_TOPICS)
        doc = {"format": FORMAT, "topics": topics,
               "restarts": [r.to_dict() for r in self.restarts], "complete": complete}
        if final:
            doc["commands"] = self.command_counts(totals)
        return doc


def lost_by_topic(summary: Mapping[str, Any], include_superseded: bool = False) -> dict[str, int]:
    """{topic: expected - received} for the topics that lost messages."""
    out = {}
    for topic, c in summary.get("topics", {}).items():
        if topic in SUPERSEDED_TOPICS and not include_superseded:
            continue
        lost = int(c["expected"]) - int(c["received"])
        if lost > 0:
            out[topic] = lost
    return out


def describe_loss(summary: Mapping[str, Any], limit: int = 8) -> str:
    """One line naming the robots/topics that lost messages, e.g. for a log or an exit message."""
    lost = lost_by_topic(summary)
    if not lost:
        return "no messages lost"
    total = sum(lost.values())
    worst = sorted(lost.items(), key=lambda kv: (-kv[1], kv[0]))
    shown = ", ".join(f"{t} {n}" for t, n in worst[:limit])
    more = f", ... ({len(lost)} topics)" if len(lost) > limit else ""
    robots = sorted({p[0] for t in lost for p in [rc.parse_robot_topic(t)] if p})
    who = f" on robots {', '.join(robots)}" if robots else ""
    return f"{total} messages lost{who}: {shown}{more}"


def unanswered_steps(summary: Mapping[str, Any]) -> dict[str, int]:
    """{cmd_vel topic: steps without a command} where that is more than one per segment of
    the recording (restarts + 1); a summary written before the section existed gives {}."""
    slack = 1 + len(summary.get("restarts", ()))
    out = {}
    for topic, c in (summary.get("commands") or {}).items():
        short = int(c["steps"]) - int(c["received"])
        if short > slack:
            out[topic] = short
    return out


def describe_commands(summary: Mapping[str, Any], limit: int = 8) -> str | None:
    """One line naming the robots with steps that have no command in the bag, or None."""
    short = unanswered_steps(summary)
    if not short:
        return None
    commands = summary["commands"]
    worst = sorted(short.items(), key=lambda kv: (-kv[1], kv[0]))
    shown = ", ".join(f"{t} {n} of {commands[t]['steps']}" for t, n in worst[:limit])
    more = f", ... ({len(short)} topics)" if len(short) > limit else ""
    return (f"{sum(short.values())} steps have no cmd_vel in the recording: {shown}{more} (lost "
            "on the way, or the policy did not answer; a Twist has no stamp to tell which)")


def dumps(summary: Mapping[str, Any]) -> str:
    """The custom_data text of a summary."""
    return json.dumps(summary, sort_keys=True, separators=(",", ":"))


def loads(text: str, source: str = "custom_data completeness") -> dict[str, Any]:
    """Parse and check a completeness summary; ValueError names the problem."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{source}: not JSON: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{source}: format must be {FORMAT!r}")
    for key, kind in (("topics", dict), ("restarts", list), ("complete", bool)):
        if not isinstance(doc.get(key), kind):
            raise ValueError(f"{source}: field {key!r} must be a {kind.__name__}")
    commands = doc.get("commands", {})      # optional: summaries before it lack the section
    if not isinstance(commands, dict) or not all(
            isinstance(c, dict) and all(isinstance(c.get(k), int) for k in ("received", "steps"))
            for c in commands.values()):
        raise ValueError(f"{source}: field 'commands' must map topics to "
                         "{'received': int, 'steps': int}")
    return doc
