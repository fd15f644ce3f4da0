"""swarm-irl refuses a user-supplied bag directory of the wrong task or with missing topics
up front, before any training starts, with an error that says what is wrong."""
from pathlib import Path

from epuck_sim import ros_contract as rc
from irl_trainer import cli
from irl_trainer.bags import BagWriter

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
