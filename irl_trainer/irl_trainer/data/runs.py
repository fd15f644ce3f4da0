"""Where a bag splits into runs: the lifetimes of the driver or simulator that published it.

A restarted simulator starts its stamps again, and its first step may be lost on some topics
(the recorder matches the new process's writers one by one), so one topic alone cannot tell
a restart from a bad stamp: on a topic that lost the restart step, the first stamp of the new
run lies inside the span the old run already covered. The split is therefore decided for the
whole bag at log times:

* **Candidates**: every message whose stamp is below the previous one on its topic, every
  description whose ``episode_start_stamp_ns`` is below the previous description's, and every
  restart the recorder marked (custom_data ``completeness``, ``restarts[].log_time_ns``).
* **Confirmed** when, for some robot, most of its stamped topics that have messages on both
  sides of the candidate (within the current run) go back there: the first stamp at or after
  it is below the largest stamp before it. A restart moves every topic back at once; a single
  bad stamp moves one.
* Every message logged at or after a confirmed restart belongs to the next run; within a run
  stamps must not go back (the loader refuses or drops a message that does).

A recorder mark that is not confirmed is kept in :attr:`RunSplit.ignored_marks` (and logged by
the loader) unless no sensor message lies between it and the restart already confirmed before
it (the same restart, seen by the recorder on a later message).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np


@dataclass
class _Stream:
    """One stamped topic in log order, and where its current run starts."""

    logs: np.ndarray
    stamps: np.ndarray
    start: int = 0
    run_max: np.ndarray = None      # type: ignore[assignment]  # running max from `start` on

    def restart_at(self, start: int) -> None:
        self.start = start
        tail = self.stamps[start:]
        self.run_max = np.maximum.accumulate(tail) if len(tail) else tail


@dataclass
class RunSplit:
    """The confirmed restarts of one bag and the recorder marks the stamps did not confirm."""

    boundaries: np.ndarray                          # log time at which run k + 1 begins
    restarts: list[dict[str, Any]] = field(default_factory=list)
    ignored_marks: list[dict[str, Any]] = field(default_factory=list)

    @property
    def num_runs(self) -> int:
        return len(self.boundaries) + 1

    def run_of(self, logs: np.ndarray) -> np.ndarray:
        """Run of each message by its log time."""
        return np.searchsorted(self.boundaries, logs, side="right").astype(np.int64)


def split_runs(robots: Mapping[str, Sequence[tuple[np.ndarray, np.ndarray]]],
               description_starts: Sequence[tuple[int, int]],
               recorder_marks: Sequence[Mapping[str, int]]) -> RunSplit:
    """Confirmed restarts of a bag (module doc).

    robots: robot -> its stamped topics as (log times, stamps), each sorted by log time;
    description_starts: (log time, episode_start_stamp_ns) of the descriptions that carry one;
    recorder_marks: the recorder's restarts ({"log_time_ns", "stamp_before_ns", ...}).
    """
    streams = {name: [_Stream(np.asarray(lg, dtype=np.int64), np.asarray(st, dtype=np.int64))
                      for lg, st in topics if len(lg)] for name, topics in robots.items()}
    for topics in streams.values():
        for s in topics:
            s.restart_at(0)
    candidates: dict[int, set[str]] = {}
    for topics in streams.values():
        for s in topics:
            for i in np.nonzero(s.stamps[1:] < s.stamps[:-1])[0] + 1:
                candidates.setdefault(int(s.logs[i]), set()).add("stamps")
    starts = sorted(description_starts, key=lambda x: x[0])
    for (_, a), (lg, b) in zip(starts, starts[1:]):
        if b < a:
            candidates.setdefault(int(lg), set()).add("description")
    marks = {int(m["log_time_ns"]): dict(m) for m in recorder_marks}
    for lg in marks:
        candidates.setdefault(lg, set()).add("recorder")

    boundaries: list[int] = []
    restarts: list[dict[str, Any]] = []
    ignored: list[dict[str, Any]] = []
    for lg in sorted(candidates):
        sources = candidates[lg]
        confirmed, any_before = False, False
        cut: list[tuple[_Stream, int]] = []
        for topics in streams.values():
            both = back = 0
            for s in topics:
                i = int(np.searchsorted(s.logs, lg, side="left"))   # first message at or after lg
                if i < len(s.logs):
                    cut.append((s, i))
                any_before |= i > s.start
                if i <= s.start or i >= len(s.logs):
                    continue
                both += 1
                back += int(s.stamps[i] < s.run_max[i - 1 - s.start])
            confirmed |= 2 * back > both
        if confirmed:
            before = max(int(s.run_max[i - 1 - s.start]) for s, i in cut if i > s.start)
            after = min(int(s.stamps[i]) for s, i in cut)
            boundaries.append(lg)
            restarts.append({"log_time_ns": lg, "stamp_before_ns": before, "stamp_after_ns": after,
                             "recorder_marked": "recorder" in sources})
            for topics in streams.values():
                for s in topics:
                    s.restart_at(int(np.searchsorted(s.logs, lg, side="left")))
        elif "recorder" in sources and (any_before or not boundaries):
            ignored.append(marks[lg])
        elif "recorder" in sources:
            restarts[-1]["recorder_marked"] = True     # the restart just confirmed, seen later
    return RunSplit(np.array(boundaries, dtype=np.int64), restarts, ignored)
