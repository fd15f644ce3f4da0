"""The peer benchmarks' environment is built and their code works (not a timing test).

bench/peers/ needs imitation and Stable-Baselines3 (gymnasium 0.29, numpy 1.26), which the
product does not depend on, so it has its own environment, bench/peers/.venv, built by
bench/peers/setup_peers_env.sh (about 2 minutes with a cold pip cache, a no-op once built).
This test builds it, runs bench/peers/tests with that environment's pytest (the VecEnv
against BatchedSwarmEnv, the demonstration conversion, the reward nets, PPO on the VecEnv),
and runs the two benchmark scripts at their smallest settings.
"""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PEERS = ROOT / "bench" / "peers"
PY = PEERS / ".venv" / "bin" / "python"


@pytest.fixture(scope="module")
def peers_env() -> Path:
    build = subprocess.run(["bash", str(PEERS / "setup_peers_env.sh")], capture_output=True, text=True,
                           timeout=1500)
    assert build.returncode == 0, build.stderr[-3000:]
    assert PY.exists()
    return PY


def _env(tmp_path: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env["SWARM_BENCH_RESULTS_DIR"] = str(tmp_path)
    env.setdefault("MPLBACKEND", "Agg")
    return env


def test_peers_unit_tests_pass_in_the_peers_env(peers_env, tmp_path):
    run = subprocess.run([str(PEERS / ".venv" / "bin" / "pytest"), "-q", "-p", "no:cacheprovider", "tests"],
                         cwd=PEERS, capture_output=True, text=True, timeout=1200, env=_env(tmp_path))
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert " passed" in run.stdout and "failed" not in run.stdout and "skipped" not in run.stdout


def test_bench_peers_smoke(peers_env, tmp_path):
    args = ["--tasks", "navigation", "--rounds", "1", "--robot-steps-per-round", "3200",
            "--eval-episodes", "1", "--report-every", "1"]
    run = subprocess.run([str(peers_env), "bench/bench_peers.py", *args], cwd=ROOT, capture_output=True,
                         text=True, timeout=1800, env=_env(tmp_path))
    assert run.returncode == 0, run.stderr[-4000:]
    (path,) = tmp_path.glob("peers-*.json")
    saved = json.loads(path.read_text())
    assert json.loads(run.stdout) == saved
    nav = saved["tasks"]["navigation"]
    assert set(nav["contenders"]) == {"swarm-irl", "airl", "gail"}
    for name, c in nav["contenders"].items():
        assert c["robot_steps"] == 3200, name
        assert c["wall_s"] > 0 and c["cpu_s"] > 0
        assert c["task_ratio"] is not None and 0.0 <= c["task_ratio"] <= 1.0
        assert 0.0 <= c["reward_recovery"]["epic"] <= 1.0
        assert c["scores"]["episodes"] == 1
    assert set(nav["targets"]) == {"airl", "gail"}
    assert "[peers] gail navigation: round 1/1" in run.stderr
    assert "bench_peers.py" in saved["run"]["command"]


def test_bench_sb3_ppo_smoke(peers_env, tmp_path):
    args = ["--robot-steps", "6400", "--eval-every", "3200", "--eval-episodes", "1",
            "--contenders", "sb3-table1", "swarm-train"]
    run = subprocess.run([str(peers_env), "bench/bench_sb3_ppo.py", *args], cwd=ROOT, capture_output=True,
                         text=True, timeout=1200, env=_env(tmp_path))
    assert run.returncode == 0, run.stderr[-4000:]
    (path,) = tmp_path.glob("sb3_ppo-*.json")
    saved = json.loads(path.read_text())
    for name in ("sb3-table1", "swarm-train"):
        c = saved["contenders"][name]
        assert c["robot_steps"] == 6400, name
        assert [p["robot_steps"] for p in c["curve"]] == [3200, 6400], name
        assert c["curve"][0]["train_wall_s"] <= c["curve"][1]["train_wall_s"]
        assert 0.0 <= c["final_metric"] <= 1.0
    assert "sb3-table1" in saved["speedup_of_swarm_train_to_success"]
    assert "[sb3-ppo] swarm-train: 6400 robot-steps" in run.stderr
