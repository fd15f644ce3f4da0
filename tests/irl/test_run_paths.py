"""How metrics.json stores and finds paths (irl_trainer.algorithm.run_paths): relative to the
run directory inside it, absolute outside, and older files (paths as the run was given them,
absolute or relative to its working directory) still found and upgraded."""
from __future__ import annotations

from pathlib import Path

from irl_trainer.algorithm import run_paths as rp

CURRENT = {rp.FIELD: rp.RUN_DIRECTORY}


def _run(tmp_path: Path) -> Path:
    run = tmp_path / "results" / "irl" / "nav"
    (run / "bags" / "round0_learner").mkdir(parents=True)
    (run / "reward_round0.safetensors").write_bytes(b"r")
    (tmp_path / "demos" / "nav_expert").mkdir(parents=True)
    return run


def test_inside_relative_outside_absolute(tmp_path: Path, monkeypatch) -> None:
    run = _run(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert rp.store(Path("results/irl/nav/bags/round0_learner"), run) == "bags/round0_learner"
    assert rp.store("demos/nav_expert", run) == str((tmp_path / "demos" / "nav_expert").resolve())
    assert rp.in_run(run, "bags/round0_learner") == run / "bags" / "round0_learner"
    assert rp.resolve("reward_round0.safetensors", run, CURRENT) == run / "reward_round0.safetensors"


def test_a_current_relative_path_is_never_looked_up_from_the_working_directory(tmp_path, monkeypatch):
    run = _run(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert rp.candidates("demos/nav_expert", run, CURRENT) == [run / "demos" / "nav_expert"]
    assert not rp.resolve("demos/nav_expert", run, CURRENT).exists()
    assert rp.resolve("demos/nav_expert", run, {}) == Path("demos/nav_expert")    # older file


def test_an_older_metrics_json_is_upgraded_to_the_copy_s_files(tmp_path: Path, monkeypatch) -> None:
    """Paths relative to the working directory of the run (results/irl/nav/...) and absolute
    ones into a directory that no longer exists both become the run's own files."""
    run = _run(tmp_path)
    monkeypatch.chdir(tmp_path)
    legacy = {"expert": {"bags": ["demos/nav_expert"], "bag_sha256": {"demos/nav_expert": "ab"},
                         "accounts": [{"bag": "demos/nav_expert", "complete_episodes": 1}]},
              "rounds": [{"round": 0, "reward": "results/irl/nav/reward_round0.safetensors",
                          "bag": "/gone/elsewhere/nav/bags/round0_learner", "policy": "/gone/missing"}],
              "final": {"round": 0, "reward_path": "/gone/elsewhere/nav/reward_round0.safetensors"}}
    up = rp.upgrade(legacy, run)
    bag = str((tmp_path / "demos" / "nav_expert").resolve())
    assert up[rp.FIELD] == rp.RUN_DIRECTORY
    assert up["expert"]["bags"] == [bag] and up["expert"]["bag_sha256"] == {bag: "ab"}
    assert up["expert"]["accounts"] == [{"bag": bag, "complete_episodes": 1}]
    assert up["rounds"][0]["reward"] == "reward_round0.safetensors"
    assert up["rounds"][0]["bag"] == "bags/round0_learner"
    assert up["rounds"][0]["policy"] == "/gone/missing"          # nowhere: kept, the resume check names it
    assert up["final"]["reward_path"] == "reward_round0.safetensors"
    assert rp.upgrade(up, run) is up                              # current files are left alone
