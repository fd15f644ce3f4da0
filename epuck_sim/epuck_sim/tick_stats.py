"""The simulator node's timing statistics in constant memory (no ROS, unit-tested).

A realtime simulator runs for hours: keeping every tick's lateness and work time in lists
grew its memory by ~8 MB an hour (bench/results/graph_soak-20261222T121559Z.json). Durations
now go into a fixed log-spaced histogram, whose percentiles are within one bin (2.3 %) of
the exact ones; the count and the maximum are exact.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["DurationHistogram", "TickStats"]


class DurationHistogram:
    """Durations (s) in BINS_PER_DECADE log-spaced bins per factor 10 from LOW to LOW * 10**DECADES;
    bin 0 holds everything below LOW (zero included), the last bin everything above."""

    LOW = 1e-6
    DECADES = 9
    BINS_PER_DECADE = 100

    def __init__(self) -> None:
        self.counts = np.zeros(self.DECADES * self.BINS_PER_DECADE + 2, dtype=np.int64)
        self.n = 0
        self.max = 0.0

    def add(self, seconds: float) -> None:
        """Record one duration (negative values count as 0)."""
        x = max(0.0, float(seconds))
        self.n += 1
        self.max = max(self.max, x)
        if x < self.LOW:
            i = 0
        else:
            i = min(len(self.counts) - 1, 1 + int(math.log10(x / self.LOW) * self.BINS_PER_DECADE))
        self.counts[i] += 1

    def __len__(self) -> int:
        return self.n

    def percentile(self, q: float) -> float:
        """The q-th percentile (0..100): the geometric centre of its bin, at most the maximum; 0
        when empty."""
        if self.n == 0:
            return 0.0
        rank = min(self.n, max(1, math.ceil(q / 100.0 * self.n)))
        i = int(np.searchsorted(np.cumsum(self.counts), rank))
        if i == 0:
            return 0.0
        centre = self.LOW * 10.0 ** ((i - 0.5) / self.BINS_PER_DECADE)
        return min(centre, self.max)


class TickStats:
    """Wall-clock timing of realtime ticks against the timer's own schedule.

    At each tick the timer has already moved its next call one period (or, after an overrun,
    several) ahead, so lateness = period - time until the next call, and a jump of the next
    call by more than one period counts the periods that were skipped.
    """

    def __init__(self, period: float) -> None:
        self.period = period
        self.last_next: float | None = None
        self.lateness = DurationHistogram()
        self.work = DurationHistogram()
        self.missed = 0

    def tick(self, now: float, until_next: float) -> None:
        next_call = now + until_next
        if self.last_next is not None:
            slots = int(round((next_call - self.last_next) / self.period))
            self.missed += max(0, slots - 1)
        self.last_next = next_call
        self.lateness.add(self.period - until_next)

    def summary(self) -> dict[str, Any]:
        lat, work = self.lateness, self.work
        return {"ticks": len(lat), "missed_periods": self.missed,
                "jitter_p50_ms": lat.percentile(50) * 1e3,
                "jitter_p99_ms": lat.percentile(99) * 1e3,
                "jitter_max_ms": lat.max * 1e3,
                "work_p50_ms": work.percentile(50) * 1e3,
                "work_p99_ms": work.percentile(99) * 1e3}
