"""Markdown rows of the IRL table from bench_irl_table results files (for docs/irl.md and README).

    python bench/irl_table_rows.py bench/results/irl_table_paper_default_hard-*.json
    python bench/irl_table_rows.py --summary bench/results/irl_table_paper_*.json

Per run (default): calibration / task (variant), seed, task score per round, expert, ratio per round,
the returned round, turned, R_omega's own EPIC per round, the PPO-form EPIC per round, wall
time and load. With --summary, one row per file and setting: returned ratio per seed, seeds
>= 0.9, seeds turned, the ranges of the returned rounds' EPICs, and the variant (--set
overrides). The numbers are the file's, rounded as printed; nothing is computed beyond
counts, ranges and the rounding, so the tables stay traceable to the files.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Iterable

from epuck_sim.tasks import get_task

CALIBRATION = {"epuck_ambient": "hard", "paper": "paper"}


def _f(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _join(xs: Iterable[float | None], digits: int = 2) -> str:
    return ", ".join(_f(x, digits) for x in xs)


def _range(xs: list[float | None], digits: int = 2) -> str:
    vals = [x for x in xs if x is not None]
    if not vals:
        return "-"
    lo, hi = _f(min(vals), digits), _f(max(vals), digits)
    return lo if lo == hi else f"{lo}-{hi}"


def _seeds(seeds: list[int]) -> str:
    """'0-4' for a contiguous list, else '0, 2, 3'."""
    if len(seeds) > 1 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(str(x) for x in seeds)


def _variant(doc: dict[str, Any]) -> str:
    sets = doc.get("overrides") or {}
    return ", ".join(f"{k}={v}" for k, v in sorted(sets.items())) or "default"


def _setting_name(setting: dict[str, Any], runs: list[dict[str, Any]]) -> str:
    preset = next((r.get("light_preset") for r in runs if r.get("light_preset")), None)
    return f"{CALIBRATION.get(preset, preset)} / {setting['task']} {setting['mode']}"


def run_rows(doc: dict[str, Any]) -> list[str]:
    """One row per run of every setting in a results file."""
    rows = []
    for setting in doc["settings"].values():
        runs = setting["runs"]
        name = f"{_setting_name(setting, runs)} ({_variant(doc)})"
        box = get_task(setting["task"]).uses_boxes
        for run in runs:
            rounds = run["rounds"]
            sel = run["returned"]
            returned = (f"pi_{run['returned_round']}: **{_f(sel['ratio'])}**" if sel
                        else f"({run['status']})")
            wall = (f"{run['wall_s']:.0f} s" if not run.get("rounds_read_back")
                    else f"{run['phases_sum_s']:.0f} s (phases)")
            load = "-".join(f"{x:.1f}" for x in run["load_avg_1m"])
            rows.append(" | ".join([
                "", name, str(run["seed"]), _join(x["score"] for x in rounds),
                _f(run["expert"]), _join(x["ratio"] for x in rounds), returned,
                "**yes**" if run["turned"] else "no", _join(x["epic"] for x in rounds),
                _join((x["ppo_form_epic"] for x in rounds), 3) if box else "-, -, -",
                wall, load, ""]).strip())
    return rows


def summary_rows(doc: dict[str, Any]) -> list[str]:
    """One row per setting of a results file: the issue's targets over its seeds."""
    rows = []
    for setting in doc["settings"].values():
        runs, s = setting["runs"], setting["summary"]
        expert = next((r["expert"] for r in runs if r["expert"] is not None), None)
        seeds = _seeds(s.get("finished_seeds", s["seeds"]))
        rows.append(" | ".join([
            "", _setting_name(setting, runs), doc["budget"], _variant(doc), seeds, _f(expert),
            _join(s["returned_ratio"]), str(s["runs_returned_ge_0.9"]), str(s["runs_turned"]),
            _range(s["returned_epic"]), _range(s["returned_ppo_form_epic"], 3), ""]).strip())
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="+", type=Path)
    p.add_argument("--summary", action="store_true", help="one row per file and setting")
    args = p.parse_args()
    for path in args.files:
        doc = json.loads(path.read_text())
        if doc.get("benchmark") != "bench_irl_table":
            raise SystemExit(f"{path}: not a bench_irl_table results file")
        for row in (summary_rows if args.summary else run_rows)(doc):
            print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
