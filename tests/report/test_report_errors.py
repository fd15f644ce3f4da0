"""Bad input fails with an error that names the file and the field."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from irl_trainer.report import ReportError, build_report
from irl_trainer.report.__main__ import main
from irl_trainer.reward_net import init_reward_net, save_reward_net


def _copy(runs_root: Path, setting: str, tmp_path: Path) -> Path:
    """A copy of a run (its metrics.json's paths are relative to the run directory, so they
    point into the copy)."""
    dst = tmp_path / setting
    shutil.copytree(runs_root / setting, dst)
    return dst


def _edit(run: Path, change) -> None:
    path = run / "metrics.json"
    m = json.loads(path.read_text())
    change(m)
    path.write_text(json.dumps(m))


def test_missing_metrics_json(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(ReportError, match=r"no metrics\.json"):
        build_report(tmp_path / "empty", tmp_path / "out")


def test_cli_reports_missing_metrics_with_exit_2(tmp_path: Path, capsys) -> None:
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2
    assert "no metrics.json" in capsys.readouterr().err


def test_unreadable_metrics_json(tmp_path: Path) -> None:
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "metrics.json").write_text("{not json")
    with pytest.raises(ReportError, match=r"metrics\.json: not readable JSON"):
        build_report(tmp_path / "run", tmp_path / "out")


@pytest.mark.parametrize("change, field", [
    (lambda m: m["rounds"][1]["reward_recovery"].pop("epic"), r"rounds\[1\]\.reward_recovery\.epic"),
    (lambda m: m.update(task="flying"), r"field 'task' is 'flying'"),
    (lambda m: m.update(rounds=[]), r"field 'rounds' is empty"),
    (lambda m: m["rounds"][0].pop("discriminator_accuracy"), r"rounds\[0\] has no field 'discriminator_accuracy'"),
])
def test_bad_metrics_field_is_named(runs_root: Path, tmp_path: Path, change, field) -> None:
    run = _copy(runs_root, "searching_segmented", tmp_path)
    _edit(run, change)
    with pytest.raises(ReportError, match=field):
        build_report(run, tmp_path / "out")


def test_expert_bag_of_the_other_task(runs_root: Path, tmp_path: Path) -> None:
    run = _copy(runs_root, "searching_segmented", tmp_path)
    nav_bag = json.loads((runs_root / "navigation_continuous" / "metrics.json").read_text())[
        "expert"]["bags"][0]
    _edit(run, lambda m: m["expert"].update(bags=[nav_bag]))
    with pytest.raises(ReportError, match=r"is a navigation bag, expected searching"):
        build_report(run, tmp_path / "out")


def _selected(run: Path) -> int:
    """The round the report shows (the loop's round_selection), whose files it reads."""
    from irl_trainer.report import load_run
    return load_run(run).final_round


def test_missing_learner_bag_names_the_field(runs_root: Path, tmp_path: Path) -> None:
    run = _copy(runs_root, "navigation_continuous", tmp_path)
    k = _selected(run)
    shutil.rmtree(run / "bags" / f"round{k}_learner")
    with pytest.raises(ReportError, match=rf"rounds\[{k}\]\.bag points to a missing path"):
        build_report(run, tmp_path / "out")


def test_reward_net_of_another_mode(runs_root: Path, tmp_path: Path) -> None:
    run = _copy(runs_root, "navigation_continuous", tmp_path)
    k = _selected(run)
    save_reward_net(init_reward_net(0), run / f"reward_round{k}.safetensors", "navigation", "segmented")
    with pytest.raises(ReportError, match=rf"reward_round{k}\.safetensors: reward network mode is 'segmented'"):
        build_report(run, tmp_path / "out")


def test_reward_net_of_another_architecture(runs_root: Path, tmp_path: Path) -> None:
    run = _copy(runs_root, "navigation_continuous", tmp_path)          # a linear-reward run
    k = _selected(run)
    save_reward_net(init_reward_net(0), run / f"reward_round{k}.safetensors", "navigation", "continuous")
    with pytest.raises(ReportError, match=rf"reward_round{k}\.safetensors: reward network architecture "
                                          r"is 'paper_mlp', but .*metrics\.json says 'linear'"):
        build_report(run, tmp_path / "out")


def test_not_a_bag(runs_root: Path, tmp_path: Path) -> None:
    run = _copy(runs_root, "navigation_continuous", tmp_path)
    k = _selected(run)
    bag = run / "bags" / f"round{k}_learner"
    for f in bag.iterdir():
        f.unlink()
    (bag / "notes.txt").write_text("nothing here")
    with pytest.raises(ReportError, match=rf"round{k}_learner: cannot read it"):
        build_report(run, tmp_path / "out")


def test_relative_expert_path_found_from_an_ancestor(runs_root: Path, tmp_path: Path,
                                                     monkeypatch) -> None:
    """In an older metrics.json (no paths_relative_to), a path stored relative to the folder
    the run was started in still resolves elsewhere; in a current one a relative path is
    relative to the run directory only."""
    from irl_trainer.report import load_run
    project = tmp_path / "project"
    run = _copy(runs_root, "navigation_continuous", project / "results")
    bag = Path(json.loads((run / "metrics.json").read_text())["expert"]["bags"][0])
    shutil.copytree(bag, project / "demos" / "nav_expert")
    _edit(run, lambda m: m["expert"].update(bags=["demos/nav_expert"]))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ReportError, match=r"expert\.bags points to a missing path"):
        load_run(run).expert_bags()                  # not under the run directory
    _edit(run, lambda m: m["expert"].update(bags=["../../demos/nav_expert"]))
    assert load_run(run).expert_bags()[0].resolve() == (project / "demos" / "nav_expert").resolve()
    _edit(run, lambda m: (m.pop("paths_relative_to"), m["expert"].update(bags=["demos/nav_expert"])))
    assert load_run(run).expert_bags() == [(project / "demos" / "nav_expert").resolve()]
    _edit(run, lambda m: m["expert"].update(bags=["demos/missing"]))
    with pytest.raises(ReportError, match=r"expert\.bags points to a missing path"):
        load_run(run).expert_bags()


def test_selected_round_is_the_reported_one(runs_root: Path, tmp_path: Path) -> None:
    from irl_trainer.report import load_run
    src = next(p.parent for p in sorted(runs_root.rglob("metrics.json")))
    run_dir = tmp_path / src.name
    shutil.copytree(src, run_dir)
    path = run_dir / "metrics.json"
    data = json.loads(path.read_text())
    assert data["round_selection"]["method"] == "state_match"           # what the loop wrote
    assert load_run(run_dir).final_round == data["round_selection"]["selected"]
    path.write_text(json.dumps({k: v for k, v in data.items() if k != "round_selection"}))
    assert load_run(run_dir).final_round == len(data["rounds"]) - 1    # no selection: the last
    data["round_selection"] = {"method": "state_match", "selected": 0,
                               "distances": [0.1] + [0.5] * (len(data["rounds"]) - 1)}
    path.write_text(json.dumps(data))
    run = load_run(run_dir)
    assert run.final_round == 0 and run.final_record == run.rounds[0]
    md = build_report(run_dir, tmp_path / "report").read_text()
    assert "pi_0, trained on R_omega_0 (selected: smallest state-match distance" in md
