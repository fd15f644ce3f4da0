"""Where and when a benchmark ran, saved next to what it measured.

Every bench script creates a `BenchRun` when it starts and passes its report to `finish` at
the end. `finish` adds a "run" block (the command line, the git commit and whether the tree had
uncommitted changes, UTC start and end, CPU count, load average at start and at end) and
writes the JSON to `bench/results/<bench>-<UTC date and time>.json`, so that every figure
quoted in the docs can name the file it came from. The report is still printed on stdout.
SWARM_BENCH_RESULTS_DIR redirects the files (the smoke tests use a temporary folder).
"""
from __future__ import annotations

import datetime as dt
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
RESULTS_DIR = Path(__file__).resolve().parent / "results"
ENV_DIR = "SWARM_BENCH_RESULTS_DIR"


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def _now() -> dt.datetime:
    return dt.datetime.now(dt.timezone.utc)


class BenchRun:
    """One benchmark run: created at the start (records the load then), finished with the report."""

    def __init__(self, bench: str, argv: list[str] | None = None) -> None:
        if not bench or any(c in bench for c in "/\\ "):
            raise ValueError(f"bench name must be a plain word, got {bench!r}")
        self.bench = bench
        self.argv = list(sys.argv if argv is None else argv)
        self.started = _now()
        self.load_start = _load()

    def info(self) -> dict[str, Any]:
        """The "run" block: command, commit, dates, CPU count, load average at start and end."""
        status = _git("status", "--porcelain", "--untracked-files=no")
        return {
            "bench": self.bench,
            "command": " ".join(["python", *self.argv]),
            "git_commit": _git("rev-parse", "HEAD"),
            "git_dirty": None if status is None else bool(status),
            "date_start_utc": self.started.isoformat(timespec="seconds"),
            "date_end_utc": _now().isoformat(timespec="seconds"),
            "cpu_count": os.cpu_count(),
            "load_average_start": self.load_start,     # 1, 5, 15 min
            "load_average_end": _load(),
            "python": platform.python_version(),
            "host_platform": platform.platform(),
        }

    def finish(self, report: dict[str, Any], indent: int | None = 2, stream=None) -> Path:
        """Add the run block to `report`, write the results file, print the JSON; returns the file."""
        report = {**report, "run": self.info()}
        folder = Path(os.environ.get(ENV_DIR) or RESULTS_DIR)
        folder.mkdir(parents=True, exist_ok=True)
        stamp = self.started.strftime("%Y%m%dT%H%M%SZ")
        path = folder / f"{self.bench}-{stamp}.json"
        n = 1
        while path.exists():
            n += 1
            path = folder / f"{self.bench}-{stamp}-{n}.json"
        text = json.dumps(report, indent=indent, default=str)
        path.write_text(text + "\n")
        print(text, file=stream or sys.stdout)
        print(f"[bench] results written to {path}", file=sys.stderr)
        return path
