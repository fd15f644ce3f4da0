"""The real pipeline on a tiny budget: demos -> run_irl (both paper settings) -> report."""
from __future__ import annotations

import json
import re
from pathlib import Path

import irl_trainer.data  # noqa: F401  (our own module: a failed import must fail, not skip)


def _tiny_run(root: Path, task: str, mode: str) -> Path:
    from epuck_sim.config import SimConfig
    from irl_trainer.irl import adapters
    from irl_trainer.irl.controllers import expert_controller
    from irl_trainer.irl.rollouts import collect_episodes
    from irl_trainer.loop import IRLConfig, run_irl

    sim = SimConfig(task=task, num_robots=3, episode_steps=30)
    world = adapters.make_world(sim, 2, 5)
    _, eps = collect_episodes(world, expert_controller(task, sim.goal_radius, seed=5), seed=5)
    bag = adapters.write_states_bag(root / f"{task}_expert", task, eps, sim, seed=5)
    cfg = IRLConfig(task=task, mode=mode, rounds=2, robot_steps_per_round=180,
                    ppo_arenas=1, collect_episodes=2, eval_episodes=2,
                    ppo_epochs=2, coverage_per_source=150, epic_samples=8)
    out = root / "irl" / f"{task}_{mode}"
    run_irl(cfg, [bag], out, progress=False)
    return out


def test_loop_output_gives_every_figure_and_the_round_tables(tmp_path: Path) -> None:
    from irl_trainer.report import build_report

    for task, mode in (("searching", "segmented"), ("navigation", "continuous")):
        _tiny_run(tmp_path, task, mode)
    md_path = build_report(tmp_path / "irl", tmp_path / "report")
    md = md_path.read_text()
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert {f.split("_fig")[-1] for f in figures if "_fig" in f} == {
        "4_reward_trace.png", "5_heatmap.png", "6_boxes.png",
        "7_reward_trace.png", "8_heatmap.png", "9_paths.png"}
    for f in figures:
        assert (md_path.parent / f).stat().st_size > 10_000, f
    assert md.index("## searching / segmented") < md.index("## navigation / continuous")
    for setting in ("searching_segmented", "navigation_continuous"):
        metrics = json.loads((tmp_path / "irl" / setting / "metrics.json").read_text())
        for rec in metrics["rounds"]:
            epic = f"{rec['reward_recovery']['epic']:.3f}"
            assert any(line.startswith(f"| {rec['round']} |") and f" {epic} " in line
                       for line in md.splitlines()), (setting, rec["round"])
    assert (md_path.parent / "report.html").is_file()
