"""Shared run root for the report tests: what the real offline IRL loop writes (tinyloop.py).

`runs_root` runs irl_trainer.algorithm.rounds.run_irl at a tiny budget for the paper's two settings, once
per session; `report_dir` is the report built from it.
"""
from __future__ import annotations

import time
from pathlib import Path

import pytest

from .tinyloop import run_tiny_loop


@pytest.fixture(scope="session")
def runs_root(tmp_path_factory) -> Path:
    """root/runs/searching_segmented and root/runs/navigation_continuous, from run_irl."""
    t0 = time.perf_counter()
    runs = run_tiny_loop(tmp_path_factory.mktemp("irl_runs"))
    print(f"[report tests] tiny IRL runs: {time.perf_counter() - t0:.1f} s")
    return runs


@pytest.fixture(scope="session")
def report_dir(runs_root: Path, tmp_path_factory) -> Path:
    """The report built once from runs_root."""
    from irl_trainer.report import build_report
    out = tmp_path_factory.mktemp("report")
    build_report(runs_root, out)
    return out
