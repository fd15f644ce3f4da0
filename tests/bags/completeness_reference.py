"""The completeness tracker as it was before it became O(topics): every stamp of every topic
in a set. Kept as the reference the new tracker's counts are compared with
(test_completeness.py); not used by the project's code."""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from epuck_sim import ros_contract as rc
from irl_trainer.bags.completeness import FORMAT, STAMPED_KINDS, SUPERSEDED_TOPICS, Restart

_SEGMENT = 10 ** 19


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


class SetCompletenessTracker:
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
