"""The loop's own output, as the report reads it: run_irl's metrics.json (format
swarm-irl-run/2) for both paper settings (the session's tiny runs, conftest.py) -> report."""
from __future__ import annotations

import json
import re
from pathlib import Path

from irl_trainer.algorithm.rounds import METRICS_FILE, RUN_FORMAT


def test_the_runs_are_the_loops_output(runs_root: Path) -> None:
    for setting in ("searching_segmented", "navigation_continuous", "foraging_continuous"):
        metrics = json.loads((runs_root / setting / METRICS_FILE).read_text())
        assert metrics["format"] == RUN_FORMAT and "final" in metrics
        assert [rec["round"] for rec in metrics["rounds"]] == [0, 1]
        assert metrics["config"]["budget"]["robot_steps_per_round"] == 180


def test_loop_output_gives_every_figure_and_the_round_tables(runs_root: Path, report_dir: Path) -> None:
    md_path = report_dir / "report.md"
    md = md_path.read_text()
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert {f.split("_fig")[-1] for f in figures if "_fig" in f} == {
        "4_reward_trace.png", "5_heatmap.png", "6_boxes.png",
        "7_reward_trace.png", "8_heatmap.png", "9_paths.png"}
    for f in figures:
        assert (md_path.parent / f).stat().st_size > 10_000, f
    assert md.index("## searching / segmented") < md.index("## navigation / continuous") < \
        md.index("## foraging / continuous")
    foraging = md[md.index("## foraging / continuous"):]
    assert "boxes delivered into P per episode (boxes_delivered)" in foraging
    assert "Boxes over time" in foraging and "Paths" in foraging and "Fig. 4" not in foraging
    for setting in ("searching_segmented", "navigation_continuous"):
        metrics = json.loads((runs_root / setting / METRICS_FILE).read_text())
        for rec in metrics["rounds"]:
            epic = f"{rec['reward_recovery']['epic']:.3f}"
            assert any(line.startswith(f"| {rec['round']} |") and f" {epic} " in line
                       for line in md.splitlines()), (setting, rec["round"])
    assert (md_path.parent / "report.html").is_file()
