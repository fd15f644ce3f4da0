"""bench_irl_table.py and bench_irl_rounds.py at their smallest: the table's run is the rounds'
input, so both smoke tests share it (not a timing test)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--set", "rounds=2", "--set", "robot_steps_per_round=960", "--set", "ppo_epochs=1",
        "--set", "eval_episodes=1", "--set", "collect_episodes=1", "--set", "coverage_per_source=200",
        "--set", "epic_samples=16"]


def _bench(script: str, args: list[str], results: Path) -> dict:
    run = subprocess.run([sys.executable, str(ROOT / "bench" / script), *args], cwd=ROOT, capture_output=True,
                         text=True, timeout=900, env={**os.environ, "SWARM_BENCH_RESULTS_DIR": str(results)})
    assert run.returncode == 0, run.stderr[-3000:]
    (path,) = results.glob(f"{script[len('bench_'):-len('.py')]}-*.json")
    saved = json.loads(path.read_text())
    assert json.loads(run.stdout) == saved and script in saved["run"]["command"]
    return saved


@pytest.fixture(scope="module")
def table(tmp_path_factory) -> tuple[dict, Path]:
    root = tmp_path_factory.mktemp("irl_table")
    saved = _bench("bench_irl_table.py", ["--budget", "quick", "--settings", "navigation", "--seeds", "0",
                                          *TINY, "--out", str(root / "runs")], root / "results")
    return saved, root / "runs"


def test_bench_irl_table_smoke(table):
    saved, runs = table
    assert (runs / "navigation_continuous_s0" / "metrics.json").is_file()
    text = json.dumps(saved)
    assert "navigation" in text and '"round": 1' in text      # both rounds reported


def test_bench_irl_rounds_smoke(table, tmp_path):
    _, runs = table
    saved = _bench("bench_irl_rounds.py", [str(runs / "navigation_continuous_s0"), "--coverage-per-source", "100",
                                           "--variant", "avg2=reward_average=2"], tmp_path)
    (per_run,) = saved["runs"].values()
    assert set(per_run) == {"run", "avg2"} and [r["round"] for r in per_run["avg2"]] == [0, 1]
    assert all(0.0 <= r["epic"] <= 1.0 for r in per_run["avg2"])


def test_irl_table_rows_prints_the_files_numbers(table, tmp_path):
    """irl_table_rows.py: one markdown row per run (and per setting with --summary), the
    numbers as the results file holds them."""
    saved, _ = table
    path = tmp_path / "table.json"
    path.write_text(json.dumps(saved))
    run = saved["settings"]["navigation_continuous"]["runs"][0]
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "irl_table_rows.py"), str(path)],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    assert len(out) == 1 and out[0].startswith("| paper / navigation continuous (collect_episodes=1, ")
    assert "rounds=2) | 0 | " in out[0]
    cells = [c.strip() for c in out[0].strip("|").split("|")]
    assert cells[4] == ", ".join(f"{r['ratio']:.2f}" for r in run["rounds"])
    assert cells[5] == f"pi_{run['returned_round']}: **{run['returned']['ratio']:.2f}**"
    summary = subprocess.run([sys.executable, str(ROOT / "bench" / "irl_table_rows.py"), "--summary",
                              str(path)], capture_output=True, text=True, check=True).stdout
    assert summary.startswith("| paper / navigation continuous | quick | collect_episodes=1, ")
    assert "rounds=2 | 0 |" in summary
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps({"benchmark": "bench_sim"}))
    refused = subprocess.run([sys.executable, str(ROOT / "bench" / "irl_table_rows.py"), str(bad)],
                             capture_output=True, text=True)
    assert refused.returncode != 0 and "not a bench_irl_table results file" in refused.stderr
