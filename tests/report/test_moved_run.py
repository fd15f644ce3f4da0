"""A run directory copied elsewhere reads its own files. Its metrics.json stores them relative
to the run directory. The report, `transfer`'s reader and a resumed run read the copy once the
original is gone. An older metrics.json with absolute paths into the original still works
from a copy."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from irl_trainer.algorithm import run_paths
from irl_trainer.algorithm.transfer import read_run
from irl_trainer.algorithm.config import IRLConfig
from irl_trainer.algorithm.rounds import run_irl
from irl_trainer.report import build_report, load_run

from .tinyloop import TINY_BUDGET

SETTING = "navigation_continuous"


def _strings(x) -> list[str]:
    if isinstance(x, dict):
        return [s for v in x.values() for s in _strings(v)] + [k for k in x if isinstance(k, str)]
    if isinstance(x, list):
        return [s for v in x for s in _strings(v)]
    return [x] if isinstance(x, str) else []


def _moved(runs_root: Path, tmp_path: Path) -> tuple[Path, Path]:
    """(original, copy): the run copied to `original`, that copied to `copy`."""
    original, copy = tmp_path / "first" / SETTING, tmp_path / "elsewhere" / "deeper" / SETTING
    shutil.copytree(runs_root / SETTING, original)
    shutil.copytree(original, copy)
    return original, copy


def _metrics(run: Path) -> dict:
    return json.loads((run / "metrics.json").read_text())


def _write(run: Path, metrics: dict) -> None:
    (run / "metrics.json").write_text(json.dumps(metrics))


def test_metrics_json_names_the_run_files_relative_to_the_run(runs_root: Path) -> None:
    run = runs_root / SETTING
    m = _metrics(run)
    assert m[run_paths.FIELD] == run_paths.RUN_DIRECTORY
    inside = [s for s in _strings(m) if str(run.resolve()) in s or str(run) in s]
    assert inside == [], f"absolute paths into the run directory: {inside[:3]}"
    for rec in m["rounds"]:
        for key in ("reward", "policy", "bag"):
            assert not Path(rec[key]).is_absolute() and (run / rec[key]).exists(), (key, rec[key])
    assert (run / m["final"]["policy_path"]).is_file()
    assert all(Path(b).is_absolute() for b in m["expert"]["bags"])      # outside the run: absolute


def test_the_report_and_transfer_reader_use_the_copy(runs_root: Path, tmp_path: Path) -> None:
    original, copy = _moved(runs_root, tmp_path)
    shutil.rmtree(original)                  # a reader that still looked there would fail
    run = load_run(copy)
    k = run.final_round
    for p in (run.reward_path(k), run.learner_bag(k)):
        assert p.resolve().is_relative_to(copy.resolve()), p
    source = read_run(copy)
    assert source.reward_path.resolve().is_relative_to(copy.resolve())
    assert source.policy_path.resolve().is_relative_to(copy.resolve())
    report = build_report(copy, tmp_path / "report")
    assert report.is_file()


def test_a_copied_run_resumes_from_its_own_files(runs_root: Path, tmp_path: Path) -> None:
    """Cut back to round 0, the copy resumes at round 1 from the copy's round-0 bag and
    rewards (the original is gone); the rewritten metrics.json is relative again."""
    original, copy = _moved(runs_root, tmp_path)
    shutil.rmtree(original)
    m = _metrics(copy)
    _write(copy, {**m, "status": "interrupted after round 0", "rounds": m["rounds"][:1],
                  "rounds_finished": 1})
    for name in ("policy_round1", "bags/round1_learner"):
        shutil.rmtree(copy / name)
    cfg = IRLConfig(task="navigation", mode="continuous", reward_net="linear", **TINY_BUDGET)
    result = run_irl(cfg, [Path(b) for b in m["expert"]["bags"]], copy, progress=False)
    assert result["status"] == "finished" and len(result["rounds"]) == 2
    assert result["history"][-2]["event"] == "resumed at round 1"
    assert all(not Path(rec[key]).is_absolute() for rec in result["rounds"] for key in ("reward", "bag"))
    assert (copy / result["rounds"][1]["bag"]).is_dir()


def test_an_older_metrics_json_with_absolute_paths_reads_from_a_copy(runs_root: Path,
                                                                    tmp_path: Path) -> None:
    """Written before paths_relative_to: absolute paths into the original. The report's and
    transfer's readers use the copy's files, and resuming upgrades the paths to the copy's."""
    original, copy = _moved(runs_root, tmp_path)
    m = _metrics(copy)
    legacy = {k: v for k, v in m.items() if k != run_paths.FIELD}
    legacy["rounds"] = [{**rec, **{f: str(original / rec[f]) for f in run_paths.ROUND_FILES if f in rec}}
                        for rec in m["rounds"]]
    legacy["final"] = {**m["final"], **{f: str(original / m["final"][f]) for f in run_paths.SUMMARY_FILES}}
    _write(copy, legacy)
    shutil.rmtree(original)
    run = load_run(copy)
    for p in (run.reward_path(run.final_round), run.learner_bag(run.final_round)):
        assert p.resolve().is_relative_to(copy.resolve()), p
    assert read_run(copy).policy_path.resolve().is_relative_to(copy.resolve())
    upgraded = run_paths.upgrade(legacy, copy)
    assert upgraded["rounds"] == m["rounds"] and upgraded["final"] == m["final"]
    assert upgraded["expert"] == m["expert"] and upgraded[run_paths.FIELD] == run_paths.RUN_DIRECTORY
