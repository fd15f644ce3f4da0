"""A set of integer stamps kept as sorted runs of arithmetic progressions.

The recorder's completeness counting needs, per robot, the set of step stamps any of its
topics delivered. On a control-period grid those stamps are one progression per episode
(start, start + period, ...), so a run ``(first, last, stride)`` holds a whole episode in three
integers: memory grows with the number of irregularities (episode boundaries, steps lost on
every topic at once, clocks off the grid), not with the number of steps. Runs never overlap
and never cross a multiple of `boundary` (the completeness tracker's segment offset), so a
run stays inside one segment.
"""
from __future__ import annotations

import bisect
from typing import Iterator


class StampRuns:
    """Sorted, disjoint runs ``first, first + stride, ..., last`` (stride 0: one element)."""

    __slots__ = ("firsts", "lasts", "strides", "size", "boundary")

    def __init__(self, boundary: int = 0) -> None:
        self.firsts: list[int] = []
        self.lasts: list[int] = []
        self.strides: list[int] = []
        self.size = 0                     # number of elements
        self.boundary = boundary          # runs never cross a multiple of it (0: no limit)

    def __len__(self) -> int:
        return self.size

    def __iter__(self) -> Iterator[int]:
        for f, l, s in zip(self.firsts, self.lasts, self.strides):
            yield from (range(f, l + 1, s) if s else (f,))

    @property
    def runs(self) -> int:
        """Number of runs (what the memory grows with)."""
        return len(self.firsts)

    def _same_block(self, a: int, b: int) -> bool:
        return not self.boundary or a // self.boundary == b // self.boundary

    def add(self, t: int) -> bool:
        """Insert `t`; True if it was not there yet."""
        firsts, lasts, strides = self.firsts, self.lasts, self.strides
        n = len(firsts)
        if n and t >= firsts[-1]:         # the common case: at or past the newest run's start
            i = n - 1
        else:
            i = bisect.bisect_right(firsts, t) - 1
        if i >= 0 and t <= lasts[i]:
            f, s = firsts[i], strides[i]
            if t == f or (t - f) % s == 0:
                return False
            self._split(i, t)
            self.size += 1
            return True
        j = i + 1
        # can t extend run i (after its last) or run j (before its first)?
        app = i >= 0 and self._same_block(lasts[i], t) and (strides[i] == 0 or t - lasts[i] == strides[i])
        pre = j < n and self._same_block(t, firsts[j]) and (strides[j] == 0 or firsts[j] - t == strides[j])
        if app and pre and t - lasts[i] == firsts[j] - t:
            step = t - lasts[i]
            if strides[i] in (0, step) and strides[j] in (0, step):   # t joins the two runs
                lasts[i] = lasts[j]
                strides[i] = step
                del firsts[j], lasts[j], strides[j]
                self.size += 1
                return True
        if app and (strides[i] or not (pre and strides[j])):
            strides[i] = t - lasts[i]
            lasts[i] = t
        elif pre:
            strides[j] = firsts[j] - t
            firsts[j] = t
        else:
            firsts.insert(j, t)
            lasts.insert(j, t)
            strides.insert(j, 0)
        self.size += 1
        return True

    def _split(self, i: int, t: int) -> None:
        """Run i holds f < t < l but not t: make it [f .. below t], {t}, [above t .. l]."""
        f, l, s = self.firsts[i], self.lasts[i], self.strides[i]
        below = f + ((t - f) // s) * s
        above = below + s
        pieces = [(f, below), (t, t), (above, l)]
        self.firsts[i:i + 1] = [a for a, _ in pieces]
        self.lasts[i:i + 1] = [b for _, b in pieces]
        self.strides[i:i + 1] = [s if b > a else 0 for a, b in pieces]

    def count(self, lo: int, hi: int) -> int:
        """Elements in [lo, hi]."""
        total = 0
        for f, a, b, s in self._within(lo, hi):
            if not s:
                total += 1
                continue
            k0, k1 = -(-(a - f) // s), (b - f) // s
            if k1 >= k0:
                total += k1 - k0 + 1
        return total

    def off_grid(self, lo: int, hi: int, origin: int, period: int) -> bool:
        """True if an element in [lo, hi] is not origin + k * period."""
        for f, a, b, s in self._within(lo, hi):
            if not s:
                if (f - origin) % period:
                    return True
                continue
            k0, k1 = -(-(a - f) // s), (b - f) // s
            if k1 < k0:
                continue
            if (f + k0 * s - origin) % period or (k1 > k0 and s % period):
                return True
        return False

    def _within(self, lo: int, hi: int):
        """(first, a, b, stride) of every run that overlaps [lo, hi], [a, b] its overlap."""
        if lo > hi or not self.firsts:
            return
        start = max(0, bisect.bisect_right(self.firsts, lo) - 1)
        for i in range(start, len(self.firsts)):
            f = self.firsts[i]
            if f > hi:
                break
            a, b = max(lo, f), min(hi, self.lasts[i])
            if a <= b:
                yield f, a, b, self.strides[i]

    def drop_below(self, cut: int) -> int:
        """Remove the elements < cut; returns how many."""
        firsts, lasts, strides = self.firsts, self.lasts, self.strides
        k = bisect.bisect_left(lasts, cut)        # runs 0..k-1 end below cut
        dropped = sum(((l - f) // s + 1) if s else 1
                      for f, l, s in zip(firsts[:k], lasts[:k], strides[:k]))
        del firsts[:k], lasts[:k], strides[:k]
        if firsts and firsts[0] < cut:            # the first run straddles cut
            f, l, s = firsts[0], lasts[0], strides[0]
            new = f + (-(-(cut - f) // s)) * s
            dropped += (new - f) // s
            firsts[0] = new
            if new == l:
                strides[0] = 0
        self.size -= dropped
        return dropped
