"""bench/bench_sim.py runs and prints the JSON the docs quote (not a timing test)."""
import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_sim.py"


def _run(*args):
    out = subprocess.run([sys.executable, str(BENCH), *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_bench_prints_results_and_breakdown():
    report = _run("--configs", "2x3", "--seconds", "0.05", "--repeats", "1")
    (row,) = report["results"]
    assert (row["num_arenas"], row["num_robots"]) == (2, 3)
    assert row["robot_steps_per_s_cpu"] > 0 and row["us_per_robot_step_cpu"] > 0
    assert set(row["breakdown_us_per_robot_step_cpu"]) >= {"physics", "light_sensors"}
    assert "target" not in report                       # (64, 5) was not run


def test_light_table_matches_the_documented_calibration():
    table = _run("--light-table")
    rows = {r["center_distance_m"]: r for r in table["rows"]}
    assert rows[0.12]["above_find_threshold"] and not rows[0.137]["above_find_threshold"]
    far = rows[1.5]
    assert 4095 - far["noisy_raw_mean"] > 20 * far["noisy_raw_std"]
    assert rows[0.1]["raw_ls0"] == 476 and rows[1.5]["raw_ls0"] == 4024     # the docs/simulator.md table
    bad = subprocess.run([sys.executable, str(BENCH), "--configs", "64by5"], capture_output=True, text=True)
    assert bad.returncode != 0 and "--configs" in bad.stderr
