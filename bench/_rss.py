"""Resident memory of processes over time, and its growth as a least-squares slope.

A soak benchmark samples the RSS of every node it started (`rss_mb`) and reports growth as
the slope of a straight line fitted to the samples after a warm-up (`growth_mb_per_hour`),
not as last minus first: one sample taken during a garbage collection or a queue burst
would otherwise decide the figure.
"""
from __future__ import annotations

from pathlib import Path


def rss_mb(pid: int) -> float | None:
    """VmRSS of a running process in MB (10^6 bytes), or None if it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024 / 1e6
    except (OSError, ValueError, IndexError):
        return None
    return None


def growth_mb_per_hour(samples: list[tuple[float, float]], after_s: float) -> float | None:
    """Least-squares slope (MB per hour) of (seconds, MB) samples taken at or after `after_s`;
    None with fewer than 3 such samples."""
    pts = [(t, m) for t, m in samples if t >= after_s]
    if len(pts) < 3:
        return None
    n = len(pts)
    mt = sum(t for t, _ in pts) / n
    mm = sum(m for _, m in pts) / n
    var = sum((t - mt) ** 2 for t, _ in pts)
    if var == 0:
        return None
    return sum((t - mt) * (m - mm) for t, m in pts) / var * 3600.0
