"""The report from a tiny run root: every figure, the per-round tables, config, versions."""
from __future__ import annotations

import json
import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from irl_trainer.report.__main__ import main

EXPECTED_FIGURES = [
    "searching_segmented_fig4_reward_trace.png", "searching_segmented_fig5_heatmap.png",
    "searching_segmented_fig6_boxes.png", "searching_segmented_rounds.png",
    "navigation_continuous_fig7_reward_trace.png", "navigation_continuous_fig8_heatmap.png",
    "navigation_continuous_fig9_paths.png", "navigation_continuous_goal_over_time.png",
    "navigation_continuous_rounds.png",
]


def test_every_figure_is_a_nonblank_png(report_dir: Path) -> None:
    for name in EXPECTED_FIGURES:
        img = iio.imread(report_dir / name)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 600, name
        assert np.std(img[..., :3]) > 5, f"{name} looks blank"


def test_markdown_links_every_figure_and_only_existing_files(report_dir: Path) -> None:
    md = (report_dir / "report.md").read_text()
    linked = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert sorted(linked) == sorted(EXPECTED_FIGURES)
    html = (report_dir / "report.html").read_text()
    for name in EXPECTED_FIGURES:
        assert f'src="{name}"' in html
    md_tables = sum(1 for line in md.splitlines() if line.startswith("| --- |"))
    assert md_tables >= 7 and html.count("<table>") == md_tables


def test_metrics_table_has_one_row_per_round_with_the_json_values(runs_root: Path,
                                                                  report_dir: Path) -> None:
    md = (report_dir / "report.md").read_text()
    for setting in ("searching_segmented", "navigation_continuous"):
        metrics = json.loads((runs_root / setting / "metrics.json").read_text())
        for rec in metrics["rounds"]:
            metric = rec["task_metric"]
            rr = rec["reward_recovery"]
            cells = [str(rec["round"]), f"{rec['expert_scores'][metric]:.3f}",
                     f"{rec['policy_scores'][metric]:.3f}", f"{rec['task_metric_ratio']:.3f}",
                     f"{rr['pearson']:.3f}", f"{rr['spearman']:.3f}", f"{rr['epic']:.3f}",
                     f"{rec['discriminator_accuracy']:.3f}"]
            row = next((line for line in md.splitlines()
                        if line.startswith(f"| {rec['round']} | {cells[1]} | {cells[2]} |")), None)
            assert row is not None, f"{setting} round {rec['round']} row missing"
            for c in cells[3:]:
                assert f" {c} " in row
    assert "round k" in md and "EPIC" in md and "disc. accuracy" in md


def test_configuration_and_versions_are_reported(report_dir: Path) -> None:
    md = (report_dir / "report.md").read_text()
    assert "## Software versions" in md
    assert "| torch | 2.13.0 | 2.13.0 |" in md
    assert "| reward_train.lr | 0.001 |" in md
    assert md.count("### Configuration") == 2
    assert "How to read" in md


def test_module_entry_point(runs_root: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "rep"
    assert main([str(runs_root / "navigation_continuous"), "--out", str(out),
                 "--heat-bins", "8", "--trace-episodes", "2"]) == 0
    assert (out / "report.md").is_file() and (out / "navigation_continuous_fig9_paths.png").is_file()
    assert "2 episode(s)" in (out / "report.md").read_text()
    assert "report:" in capsys.readouterr().out
