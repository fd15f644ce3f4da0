"""Shared tiny runs: one searching/segmented and one navigation/continuous run directory."""
from __future__ import annotations

from pathlib import Path

import pytest

from .tinyrun import make_run


@pytest.fixture(scope="session")
def runs_root(tmp_path_factory) -> Path:
    """A `reproduce`-style root with two settings (bags, reward nets, metrics.json)."""
    root = tmp_path_factory.mktemp("irl_runs")
    make_run(root / "runs" / "searching_segmented", "searching", "segmented", rounds=2, seed=0)
    make_run(root / "runs" / "navigation_continuous", "navigation", "continuous", rounds=2, seed=1)
    return root / "runs"


@pytest.fixture(scope="session")
def report_dir(runs_root: Path, tmp_path_factory) -> Path:
    """The report built once from runs_root."""
    from irl_trainer.report import build_report
    out = tmp_path_factory.mktemp("report")
    build_report(runs_root, out)
    return out
