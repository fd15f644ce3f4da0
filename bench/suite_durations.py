"""The test suite's time: where it goes, as JSON (the slowest tests, setup steps, totals).

    python bench/suite_durations.py                          # runs `bash scripts/test.sh` here
    python bench/suite_durations.py --log suite.log --label before --commit e04f766

It runs the test command (or reads the saved output of one: --log) and parses what pytest
and scripts/test.sh print: the `slowest N durations` list (pytest --durations), the final
`N passed ... in S s` line and test.sh's `[test] ...` setup lines (also where a background
step's line lands inside pytest's progress dots). The wall time is this
script's own when it ran the command. Written to bench/results/suite[_label]-<date>.json.
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from _results import REPO, BenchRun  # bench/_results.py: the results file with command, commit, load

DURATION = re.compile(r"^(?P<s>\d+(?:\.\d+)?)s (?P<when>setup|call|teardown)\s+(?P<test>\S+)")
SUMMARY = re.compile(r"=* ?(?P<text>(?:\d+ \w+(?:, )?)+) in (?P<s>\d+(?:\.\d+)?)s")
SETUP = re.compile(r"\[test\] .*")


def parse(text: str) -> dict[str, Any]:
    """Durations, outcome counts, pytest's own seconds and test.sh's setup lines of a log."""
    durations = [{"seconds": float(m["s"]), "phase": m["when"], "test": m["test"]}
                 for m in map(DURATION.match, text.splitlines()) if m]
    counts: dict[str, int] = {}
    pytest_s = None
    for line in text.splitlines():
        m = SUMMARY.search(line)
        if m and ("passed" in line or "failed" in line):
            pytest_s = float(m["s"])
            counts = {word: int(n) for n, word in re.findall(r"(\d+) (\w+)", m["text"])}
    return {"pytest_s": pytest_s, "outcomes": counts, "slowest": durations,
            "slowest_sum_s": round(sum(d["seconds"] for d in durations), 2),
            "setup_lines": [m.group(0) for m in map(SETUP.search, text.splitlines()) if m]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--log", type=Path, default=None, help="parse this saved output instead of running")
    p.add_argument("--commit", default=None, help="with --log: the commit the log was made at")
    p.add_argument("--label", default="", help="a word for the results file name (e.g. before)")
    p.add_argument("command", nargs="*", help="the test command (default: bash scripts/test.sh)")
    args = p.parse_args()
    run = BenchRun("suite" + (f"_{args.label}" if args.label else ""))
    if args.log is not None:
        report = {"source": {"log": str(args.log), "commit": args.commit}, **parse(args.log.read_text())}
    else:
        cmd = args.command or ["bash", "scripts/test.sh"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wall = time.perf_counter() - t0
        sys.stderr.write(proc.stdout[-5000:])
        report = {"source": {"command": " ".join(cmd), "exit_code": proc.returncode},
                  "wall_s": round(wall, 1), **parse(proc.stdout)}
    run.finish(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
