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
    """Per-topic state: robot, stamps received (segment-keyed), count."""

    robot: str | None = None
    stamped: bool = False
    segment: int = 0
    last_stamp: int | None = None
    stamps: set[int] = field(default_factory=set)
    received: int = 0
    flag: bool = False
    command: bool = False
    final_lost: int = 0          # losses among the steps already compacted away


class CompletenessTracker:
    """Counts received messages per topic and infers how many were published (see module doc).

    Call :meth:`on_message` for every message written (with its stamp if the topic is
    stamped), :meth:`on_description` for every parsed
    ``/arena/description``, and :meth:`summary` for the numbers.
    """

    def __init__(self, topics: Iterable[str]) -> None:
        self._streams: dict[str, _Stream] = {}
        for topic in topics:
            self.add_topic(topic)
        self.restarts: list[Restart] = []
        self._desc_segment = 0
        self._desc_last_start: int | None = None
        self._episode_starts: dict[int, set[int]] = {}
        self.period_ns: int | None = None
        self.episode_steps: int | None = None
        self.lockstep = False
        self.robots: set[str] = set()
        self._cutoff: int | None = None               # segment-keyed; older steps are compacted
        self._final_steps: dict[str | None, int] = {}  # compacted expected steps per group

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
            if self._cutoff is not None and key < self._cutoff:
                s.final_lost = max(0, s.final_lost - 1)   # late: it was counted lost at compaction
            else:
                s.stamps.add(key)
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
            self._episode_starts.setdefault(self._desc_segment, set()).add(start)
        return restart

    def _pass_restart(self, s: _Stream, before: int, after: int, log_time_ns: int) -> Restart | None:
        """Move stream `s` past the next restart; create that restart if nobody saw it yet."""
        created = None
        if s.segment >= len(self.restarts):
            created = Restart(int(log_time_ns), int(before), int(after))
            self.restarts.append(created)
        s.segment += 1
        return created

    # ------------------------------------------------------------------ output

    def _grid(self, segment: int, lo: int, hi: int, observed: list[int]) -> set[int]:
        """Episode-grid stamps (segment-keyed) within [lo, hi] of one segment, for the episodes
        whose observed stamps (segment-keyed, `observed`) all lie on the grid."""
        out: set[int] = set()
        starts = sorted(self._episode_starts.get(segment, ()))
        period, steps = self.period_ns, self.episode_steps
        if not starts or not period or not steps:
            return out
        base = segment * _SEGMENT
        off_grid = set()
        for key in observed:
            t = key - base
            i = bisect.bisect_right(starts, t) - 1
            if i >= 0 and (t - starts[i]) % period:
                off_grid.add(i)
        for i, start in enumerate(starts):
            if i in off_grid:
                continue                 # stamps off the grid: not this simulator's clock
            end = start + steps * period
            if i + 1 < len(starts):
                end = min(end, starts[i + 1] - 2 * period)
            a, b = max(start, lo), min(end, hi)
            if a > b:
                continue
            k0 = -(-(a - start) // period)
            out.update(range(base + start + k0 * period, base + b + 1, period))
        return out

    def _group(self, s: _Stream) -> str | None:
        """Key of the step group of a stamped stream: None = every robot of a lockstep arena."""
        if self.lockstep and (not self.robots or s.robot in self.robots):
            return None
        return s.robot

    def _expected_steps(self) -> dict[str | None, set[int]]:
        """Segment-keyed step stamps per robot (key None for the lockstep robots together)."""
        unions: dict[str | None, set[int]] = {}
        for s in self._streams.values():
            if s.stamped:
                unions.setdefault(self._group(s), set()).update(s.stamps)
        out = {}
        for key, union in unions.items():
            expected = set(union)
            by_segment: dict[int, list[int]] = {}
            for k in union:
                by_segment.setdefault(k // _SEGMENT, []).append(k)
            for seg, keys in by_segment.items():
                lo, hi = min(keys) % _SEGMENT, max(keys) % _SEGMENT
                expected |= self._grid(seg, lo, hi, keys)
            out[key] = expected
        return out

    def compact(self, horizon_ns: int) -> int:
        """Settle the steps older than `horizon_ns` of stamp time behind the newest stamp (of
        the newest segment): their losses are counted and their stamps dropped, so memory and
        the cost of a check stay bounded on long recordings. Returns the stamps dropped.

        A message of a settled step that arrives later is taken off its topic's losses."""
        newest = max((max(s.stamps) for s in self._streams.values() if s.stamped and s.stamps),
                     default=None)
        if newest is None:
            return 0
        cutoff = newest - int(horizon_ns)
        if self._cutoff is not None and cutoff <= self._cutoff:
            return 0
        steps = self._expected_steps()
        dropped = 0
        for group, expected in steps.items():
            old = {k for k in expected if k < cutoff}
            self._final_steps[group] = self._final_steps.get(group, 0) + len(old)
            for s in self._streams.values():
                if not s.stamped or self._group(s) != group:
                    continue
                have = {k for k in s.stamps if k < cutoff}
                s.final_lost += len(old) - len(have & old)
                s.stamps -= have
                dropped += len(have)
        self._cutoff = cutoff
        return dropped

    def _step_count(self, s: _Stream, steps: Mapping[str | None, set[int]]) -> int:
        """Steps of the robot of stamp-less stream `s` (its group's, compacted ones included)."""
        group = self._group(s)
        return self._final_steps.get(group, 0) + len(steps.get(group, ()))

    def topic_counts(self, final: bool = True, steps: Mapping[str | None, set[int]] | None = None
                     ) -> dict[str, dict[str, int]]:
        """{topic: {"received": n, "expected": m}} (m >= n); `steps` is
        :meth:`_expected_steps` when the caller has it already.

        `final` = False gives a lower bound while recording: a topic is only blamed for the
        steps before its own newest stamp (a reliable subscription delivers each writer's
        samples in order, so a step it has passed will not come any more), since topics run
        up to seconds apart while DDS repairs a sample; task_flag is then not judged.
        """
        steps = self._expected_steps() if steps is None else steps
        flag_steps = self.period_ns is not None     # a description of this simulator is known
        out = {}
        for topic, s in self._streams.items():
            lost = 0
            if s.stamped:
                expected_steps = steps.get(self._group(s), set())
                if not final:
                    if s.last_stamp is None:
                        expected_steps = set()
                    else:
                        newest = s.last_stamp + s.segment * _SEGMENT
                        expected_steps = {k for k in expected_steps if k <= newest}
                lost = s.final_lost + len(expected_steps) - len(s.stamps & expected_steps)
            elif s.flag and flag_steps and final:
                lost = max(0, self._step_count(s, steps) - s.received)
            out[topic] = {"received": s.received, "expected": s.received + lost}
        return out

    def command_counts(self, steps: Mapping[str | None, set[int]] | None = None
                       ) -> dict[str, dict[str, int]]:
        """{cmd_vel topic: {"received": n, "steps": m}} for the robots with steps (see the
        module doc: a shortfall is a lost command or a step the policy did not answer)."""
        steps = self._expected_steps() if steps is None else steps
        out = {}
        for topic, s in self._streams.items():
            if s.command and s.robot is not None:
                n_steps = self._step_count(s, steps)
                if n_steps:
                    out[topic] = {"received": s.received, "steps": n_steps}
        return out

    def summary(self, final: bool = True) -> dict[str, Any]:
        """The completeness summary (format swarm-irl-completeness/1); `final` as in
        :meth:`topic_counts` (the bag gets the final one)."""
        steps = self._expected_steps()      # the costly part: once for both counts
        topics = self.topic_counts(final, steps)
        complete = all(c["received"] >= c["expected"] for t, c in topics.items()
                       if t not in SUPERSEDED_TOPICS)
        doc = {"format": FORMAT, "topics": topics,
               "restarts": [r.to_dict() for r in self.restarts], "complete": complete}
        if final:
            doc["commands"] = self.command_counts(steps)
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
