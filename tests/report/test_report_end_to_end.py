"""The report from the tiny real run root (conftest.py): every figure, the per-round tables,
config, versions, each compared with what run_irl wrote."""
from __future__ import annotations

import json
import re
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from irl_trainer.report import document as doc
from irl_trainer.report.__main__ import main

from .tinyloop import SETTINGS

EXPECTED_FIGURES = [
    "searching_segmented_fig4_reward_trace.png", "searching_segmented_fig5_heatmap.png",
    "searching_segmented_fig6_boxes.png", "searching_segmented_rounds.png",
    "navigation_continuous_fig7_reward_trace.png", "navigation_continuous_fig8_heatmap.png",
    "navigation_continuous_fig9_paths.png", "navigation_continuous_goal_over_time.png",
    "navigation_continuous_rounds.png",
    "foraging_continuous_reward_trace.png", "foraging_continuous_heatmap.png",
    "foraging_continuous_boxes.png", "foraging_continuous_paths.png", "foraging_continuous_rounds.png",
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
    ratios = []
    for setting in ("searching_segmented", "navigation_continuous"):
        metrics = json.loads((runs_root / setting / "metrics.json").read_text())
        for rec in metrics["rounds"]:
            metric = rec["task_metric"]
            rr = rec["reward_recovery"]
            ratios.append(rec["task_metric_ratio"])
            cells = [str(rec["round"]), doc.fmt(rec["expert_scores"][metric]),
                     doc.fmt(rec["policy_scores"][metric]), doc.fmt(rec["task_metric_ratio"]),
                     doc.fmt(rr["pearson"]), doc.fmt(rr["spearman"]), doc.fmt(rr["epic"]),
                     doc.fmt(rec["discriminator_accuracy"])]
            row = next((line for line in md.splitlines()
                        if line.startswith(f"| {rec['round']} | {cells[1]} | {cells[2]} | {cells[3]} |")), None)
            assert row is not None, f"{setting} round {rec['round']} row missing"
            for c in cells[4:]:
                assert f" {c} " in row
    assert any(r is not None for r in ratios), "the tiny runs' experts scored 0: no ratio was tested"
    assert "round k" in md and "EPIC" in md and "disc. accuracy" in md


def test_configuration_and_versions_are_reported(runs_root: Path, report_dir: Path) -> None:
    md = (report_dir / "report.md").read_text()
    assert "## Software versions" in md
    runs = [json.loads((runs_root / s / "metrics.json").read_text())
            for s in ("searching_segmented", "navigation_continuous")]
    for name in ("torch", "epuck_sim"):
        assert f"| {name} | {runs[0]['versions'][name]} | {runs[1]['versions'][name]} |" in md
    cfg = runs[0]["config"]
    assert f"| budget.robot_steps_per_round | {cfg['budget']['robot_steps_per_round']} |" in md
    assert f"| recipe.reward_train.lr | {doc.fmt(cfg['recipe']['reward_train']['lr'])} |" in md
    assert md.count("### Configuration") == len(SETTINGS)
    assert "How to read" in md


def test_the_reward_network_is_named_and_a_linear_one_read_out(runs_root: Path, report_dir: Path) -> None:
    from irl_trainer.reward_net import load_reward_net
    md = (report_dir / "report.md").read_text()
    assert md.count("### Reward network") == len(SETTINGS)
    assert "paper_mlp (5-15-1, tanh MLP)" in md and "linear (5-1, linear in the features)" in md
    run = runs_root / "navigation_continuous"
    k = json.loads((run / "metrics.json").read_text())["final"]["round"]
    weights = load_reward_net(run / f"reward_round{k}.safetensors")[0].feature_weights("navigation")
    for name in ("D_prev", "D", "theta_prev", "theta", "flag", "bias"):
        assert f"| {name} | {doc.fmt(weights[name])} |" in md


def test_module_entry_point(runs_root: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "rep"
    assert main([str(runs_root / "navigation_continuous"), "--out", str(out),
                 "--heat-bins", "8", "--trace-episodes", "2"]) == 0
    assert (out / "report.md").is_file() and (out / "navigation_continuous_fig9_paths.png").is_file()
    assert "2 episode(s)" in (out / "report.md").read_text()
    assert "report:" in capsys.readouterr().out
