"""swarm-irl refuses a user-supplied bag directory of the wrong task or with missing topics
up front, before any training starts, with an error that says what is wrong."""
from pathlib import Path

from epuck_sim import ros_contract as rc
from irl_trainer import cli
from irl_trainer.bags import BagWriter, cdr

SHIPPED_SEARCHING = "recordings/demos/searching_expert/seed_0"


def _run_train(task: str, mode: str, expert, out) -> int:
    return cli.main(["train", "--task", task, "--mode", mode, "--expert", str(expert),
                     "--out", str(out), "--quiet"])


def test_bag_of_the_other_task_is_refused_up_front(tmp_path, capsys):
    bag = Path(__file__).resolve().parents[2] / SHIPPED_SEARCHING
    code = _run_train("navigation", "continuous", bag, tmp_path / "out")
    err = capsys.readouterr().err
    assert code == 2
    assert "seed_0" in err and "searching" in err and "navigation" in err
    assert not (tmp_path / "out" / "policy_round0").exists()   # refused before PPO


def test_bag_with_missing_topics_is_refused_up_front(tmp_path, capsys):
    names = rc.robot_names(2)
    topics = rc.recorded_topics(names)
    for k in range(8):                                  # robot epuck_1 has no light topics
        del topics[f"/epuck_1/ls{k}"]
    desc = rc.build_description("searching", names, [[0.2, -0.3]], (1.0, 1.0), 0.25, 0, 0,
                                0.064, 5, software={"test": "1"})
    with BagWriter(tmp_path / "user_bag", topics) as w:
        w.write(rc.DESCRIPTION_TOPIC, rc.description_message(desc), 0)
        for step in range(3):
            for i, m in enumerate(rc.light_messages("epuck_0", [4095] * 8, step * 64_000_000)):
                w.write(f"/epuck_0/ls{i}", m, 1 + step * 64_000_000)
    code = _run_train("searching", "segmented", tmp_path / "user_bag", tmp_path / "out")
    err = capsys.readouterr().err
    assert code == 2
    assert "user_bag" in err and "/epuck_1/ls" in err and "missing" in err
    assert not (tmp_path / "out" / "policy_round0").exists()


def _bag_with_a_bad_light_value(path) -> None:
    """One robot, 8 steps of a 5-step episode; ls3 of step 3 reads 5000 (outside [0, 4095])."""
    names = rc.robot_names(1)
    desc = rc.build_description("searching", names, [[0.2, -0.3]], (1.0, 1.0), 0.25, 0, 0,
                                0.064, 5, software={"test": "1"})
    with BagWriter(path, rc.recorded_topics(names)) as w:
        w.write(rc.DESCRIPTION_TOPIC, rc.description_message(desc), 0)
        for k in range(8):
            for topic, m in rc.robot_step_messages("epuck_0", [100 + k] * 8, (0, 0, 0), k == 0,
                                                   k * 64_000_000).items():
                if k == 3 and topic == "/epuck_0/ls3":
                    m = cdr.encode_illuminance(k * 64_000_000, rc.light_frame("epuck_0", 3), 5000.0)
                w.write(topic, m, 10 + k * 64_000_000)


def test_invalid_values_are_refused_unless_train_gets_invalid_drop(tmp_path, capsys, monkeypatch):
    """--invalid refuse (the default) names the value and the flag; --invalid drop trains on
    the rest, and the dropped step is in the expert account."""
    import irl_trainer.algorithm.rounds as rounds
    _bag_with_a_bad_light_value(tmp_path / "bag")
    assert _run_train("searching", "segmented", tmp_path / "bag", tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "/epuck_0/ls3: message 3: raw count 5000.0 is outside [0, 4095]" in err
    assert "swarm-irl train --invalid drop" in err
    seen = {}
    monkeypatch.setattr(rounds, "run", lambda cfg, expert, *a, **k: seen.setdefault(
        "final", {"found": expert.accounts[0].robots["epuck_0"].found,
                  "invalid": expert.accounts[0].invalid}) and {"final": seen["final"]})
    code = cli.main(["train", "--task", "searching", "--mode", "segmented", "--expert",
                     str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--quiet",
                     "--invalid", "drop"])
    assert code == 0 and seen["final"] == {"found": 7, "invalid": {"/epuck_0/ls3": 1}}
    assert cli.build_parser().parse_args(["train", "--task", "searching", "--mode", "segmented",
                                          "--expert", "x", "--out", "y"]).invalid == "refuse"


def test_a_folder_entry_that_is_not_a_bag_is_skipped_with_a_warning(tmp_path, caplog):
    import logging
    from irl_trainer.loop import expand_bags
    _bag_with_a_bad_light_value(tmp_path / "demos" / "seed_1")
    (tmp_path / "demos" / "notes").mkdir()
    (tmp_path / "demos" / "notes" / "todo.txt").write_text("x")
    (tmp_path / "demos" / "README.md").write_text("bags")
    with caplog.at_level(logging.WARNING, logger="swarm_irl.loop"):
        assert expand_bags([tmp_path / "demos"]) == [tmp_path / "demos" / "seed_1"]
    text = caplog.text
    assert f"skipping {tmp_path / 'demos' / 'notes'}: not a rosbag2 directory" in text
    assert "README" not in text
