"""Every bench script, at its smallest settings, prints its JSON and writes the same JSON with
the run block (command, commit, dates, CPU count, load at start and end) to its results file.
Not a timing test: the figures are not checked, only that they are produced and recorded."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench"

SMOKE = {
    "sim": ["bench_sim.py", "--configs", "2x3", "--seconds", "0.05", "--repeats", "1"],
    "sim_light_table": ["bench_sim.py", "--light-table"],
    "sim_api": ["bench_sim_api.py", "--steps", "10", "--robots", "2", "--frames", "3", "--width", "200"],
    "ppo": ["bench_ppo.py", "--robot-steps", "3200", "--repeats", "1", "--num-arenas", "1"],
    "irl": ["bench_irl.py", "--budget", "quick", "--tasks", "navigation", "--rounds", "1",
            "--robot-steps-per-round", "3200"],
    "graph": ["bench_graph.py", "--robots", "2", "--steps", "30"],
    "graph_realtime": ["bench_graph_realtime.py", "--robots", "2", "--duration", "2"],
    "graph_soak": ["bench_graph_realtime.py", "--robots", "2", "--soak", "--duration", "4", "--warmup", "1",
                   "--rss-interval", "0.5"],
    "graph_respawn": ["bench_graph_realtime.py", "--robots", "2", "--respawns", "1", "--duration", "12"],
    "netns": ["bench_netns.py", "--robots", "2", "--runs", "lockstep_multicast", "drop_realtime", "--steps", "30",
              "--drop-at", "2", "--drop", "2", "--drop-duration", "6"],
    "policy_node": ["bench_policy_node.py", "--runs", "1", "--steps", "5", "--configs", "robot"],
    "recorder": ["bench_recorder.py", "--rates", "200", "--seconds", "0.5", "--robots", "1", "--io-steps", "10"],
    "graph_load": ["bench_graph_load.py", "--runs", "1", "--burners", "0", "--num-robots", "2", "--episodes", "1",
                   "--episode-steps", "20"],
    "push": ["bench_push.py", "--sizes", "0.01"],
    "main_job": ["bench_main_job.py", "--", "--rounds", "1", "--robot-steps-per-round", "800",
                 "--ppo-epochs", "1", "--collect-episodes", "1", "--eval-episodes", "1",
                 "--coverage-per-source", "200", "--epic-samples", "8", "--no-report"],
    "calibration": ["bench_calibration.py", "--episodes", "1", "--episode-steps", "20", "--num-robots", "2",
                    "--num-boxes", "2", "--policies", "random", "seeker"],
}


#: bench scripts smoke-tested elsewhere: (test file, test) -- the peers' need their own
#: environment, the transfer and round-replay benches a finished IRL run
SMOKED_ELSEWHERE = {"bench_peers.py": ("bench/test_peers.py", "test_bench_peers_smoke"),
                    "bench_sb3_ppo.py": ("bench/test_peers.py", "test_bench_sb3_ppo_smoke"),
                    "bench_transfer.py": ("irl/test_transfer.py", "test_bench_transfer_smoke"),
                    "bench_irl_table.py": ("bench/test_bench_irl_table.py", "test_bench_irl_table_smoke"),
                    "bench_irl_rounds.py": ("bench/test_bench_irl_table.py", "test_bench_irl_rounds_smoke"),
                    "bench_resume.py": ("bench/test_bench_resume.py", "test_bench_resume_physics_and_cost")}


def test_every_bench_script_has_a_smoke_test() -> None:
    scripts = {p.name for p in BENCH.glob("bench_*.py")}
    assert scripts == {argv[0] for argv in SMOKE.values()} | set(SMOKED_ELSEWHERE)
    tests = Path(__file__).resolve().parents[1]
    for script, (file, test) in SMOKED_ELSEWHERE.items():
        text = (tests / file).read_text()
        assert f"def {test}(" in text and script in text, (script, file, test)


@pytest.mark.parametrize("bench", sorted(SMOKE))
def test_bench_writes_its_results_file(bench, tmp_path):
    script, *args = SMOKE[bench]
    run = subprocess.run([sys.executable, str(BENCH / script), *args], cwd=ROOT, capture_output=True, text=True,
                         timeout=900, env={**os.environ, "SWARM_BENCH_RESULTS_DIR": str(tmp_path)})
    assert run.returncode == 0, run.stderr[-3000:]
    (path,) = tmp_path.glob(f"{bench}-*.json")
    assert f"results written to {path}" in run.stderr
    saved = json.loads(path.read_text())
    assert json.loads(run.stdout) == saved
    info = saved["run"]
    assert info["bench"] == bench and script in info["command"] and all(a in info["command"] for a in args)
    assert len(info["git_commit"]) == 40 and isinstance(info["git_dirty"], bool)
    assert info["cpu_count"] == os.cpu_count()
    assert len(info["load_average_start"]) == 3 and len(info["load_average_end"]) == 3
    assert info["date_start_utc"] <= info["date_end_utc"]
    assert path.name.startswith(f"{bench}-{info['date_start_utc'][:10].replace('-', '')}T")
    assert set(saved) - {"run"}, "the benchmark's own figures are missing"
