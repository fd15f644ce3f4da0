"""swarm-irl CLI and loop configuration: clear errors (also from the real console script:
exit 2 with one line, Ctrl-C exit 130 with one line), presets, summary table."""
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from irl_trainer import cli
from irl_trainer.loop import IRLConfig, make_ppo_config, standardisation
from irl_trainer.reward_net import init_reward_net


def test_reproduce_names_missing_shipped_bags(tmp_path, capsys):
    code = cli.main(["reproduce", "--demos", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert str(tmp_path / "nowhere" / "searching_expert") in err
    assert str(tmp_path / "nowhere" / "navigation_expert") in err


def test_train_names_missing_expert_bag(tmp_path, capsys):
    code = cli.main(["train", "--task", "navigation", "--mode", "continuous", "--expert",
                     str(tmp_path / "missing_bag"), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    assert "missing_bag" in capsys.readouterr().err


def test_train_rejects_unknown_task():
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["train", "--task", "flocking", "--mode", "segmented",
                                       "--expert", "x", "--out", "y"])


@pytest.mark.parametrize("field,value,match", [("task", "flocking", "task"),
                                               ("mode", "binned", "mode"),
                                               ("rounds", 0, "rounds"),
                                               ("reward_std", -1.0, "reward_std"),
                                               ("learner_history", "some", "learner_history")])
def test_irl_config_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        IRLConfig(**{field: value})


def test_ppo_config_of_a_round_and_unknown_override():
    cfg = IRLConfig(robot_steps_per_round=50_000, ppo_epochs=7, ppo={"lr_actor": 1e-3}, seed=4)
    ppo = make_ppo_config(cfg, 2)
    assert (ppo.total_robot_steps, ppo.epochs, ppo.lr_actor, ppo.seed) == (50_000, 7, 1e-3, 2004)
    with pytest.raises(ValueError, match="no_such_field"):
        IRLConfig(ppo={"no_such_field": 1})


def test_budgets_and_recipes_are_valid_configs():
    from irl_trainer.algorithm.config import BUDGETS, RECIPES
    for task, mode in cli.all_settings():
        for budget in BUDGETS:
            for recipe in RECIPES:
                IRLConfig.make(task=task, mode=mode, budget=budget, recipe=recipe)
    assert (BUDGETS["paper"].rounds, BUDGETS["paper"].robot_steps_per_round) == (3, 250_000)
    quick = BUDGETS["quick"]
    assert (quick.rounds, quick.robot_steps_per_round, quick.ppo_epochs, quick.ppo,
            quick.collect_episodes, quick.eval_episodes) == (3, 100_000, 20, {"lr_actor": 1e-3}, 4, 4)


def test_standardisation_gives_target_std():
    import numpy as np
    rng = np.random.default_rng(0)
    e, t = rng.uniform(size=(500, 5)).astype(np.float32), rng.uniform(size=(800, 5)).astype(np.float32)
    net = init_reward_net(1)
    offset, scale = standardisation(net, e, t, 0.1)
    r = scale * (net.reward(np.concatenate([e, t[:500]])) - offset)
    assert abs(r.mean()) < 0.02 and r.std() == pytest.approx(0.1, rel=0.1)


def test_summary_table_lists_each_setting():
    rows = [{"task": "searching", "mode": "segmented", "task_metric": "boxes_collected",
             "expert": 9.5, "policy": 9.0, "omega0_policy": 0.0, "task_metric_ratio": 0.947,
             "true_return_ratio": None, "pearson": 0.5, "spearman": 0.4, "epic": 0.3,
             "discriminator_accuracy": 0.6, "wall_s": 12.0}]
    table = cli.summary_table(rows)
    assert "searching" in table and "0.947" in table and "EPIC" in table


# ---------------------------------------------------------------- the real console script

REPO = Path(__file__).resolve().parents[2]
NAV_BAG = REPO / "recordings" / "demos" / "navigation_expert" / "seed_0"
LOG_LINE = re.compile(r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d+ \S+ (DEBUG|INFO|WARNING): ")


def _console_script() -> str:
    path = Path(sys.executable).parent / "swarm-irl"
    assert path.exists(), f"the swarm-irl console script is not installed next to {sys.executable}"
    return str(path)


def _train_cmd(expert: Path, out: Path, *extra: str) -> list[str]:
    return [_console_script(), "train", "--task", "navigation", "--mode", "continuous",
            "--expert", str(expert), "--out", str(out), "--quiet", *extra]


def _messages(stderr: str) -> list[str]:
    """stderr without the log lines: what the program says to the user."""
    return [line for line in stderr.splitlines() if line.strip() and not LOG_LINE.match(line)]


@pytest.mark.parametrize("where", ["under_a_file", "is_a_file"])
def test_out_that_cannot_be_a_directory_is_one_line_exit_2(tmp_path, where):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file\n")
    out = blocker / "run" if where == "under_a_file" else blocker
    proc = subprocess.run(_train_cmd(NAV_BAG, out), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    expected = (f"swarm-irl: error: --out {out}: {blocker} is a file, not a directory"
                if where == "under_a_file" else f"swarm-irl: error: --out {out} is a file, not a directory")
    assert _messages(proc.stderr) == [expected]
    assert blocker.read_text() == "a file\n"


def test_unreadable_bag_is_one_line_exit_2(tmp_path):
    bag = tmp_path / "cut_bag"
    shutil.copytree(NAV_BAG, bag)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:3000])             # a recording cut short
    proc = subprocess.run(_train_cmd(bag, tmp_path / "out"), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2, proc.stderr
    messages = _messages(proc.stderr)
    assert len(messages) == 1 and messages[0].startswith("swarm-irl: error: "), proc.stderr
    assert str(bag) in messages[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "out" / "policy_round0").exists()


def test_ctrl_c_is_one_line_exit_130(tmp_path):
    out = tmp_path / "run"
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err:
        child = subprocess.Popen(_train_cmd(NAV_BAG, out, "--budget", "quick", "--rounds", "2"),
                                 stdout=subprocess.DEVNULL, stderr=err, text=True)
    try:
        deadline = time.monotonic() + 300
        while "PPO on R_omega_0" not in err_path.read_text():     # interrupted during PPO
            assert child.poll() is None, err_path.read_text()
            assert time.monotonic() < deadline, "round 0 did not start within 300 s"
            time.sleep(0.2)
        time.sleep(1.0)
        child.send_signal(signal.SIGINT)
        code = child.wait(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
    stderr = err_path.read_text()
    assert code == 130, stderr
    assert "Traceback" not in stderr
    assert _messages(stderr) == [f"swarm-irl: interrupted; the finished rounds are in {out}"]


def test_a_bad_flag_value_names_the_flag_and_creates_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["train", "--task", "navigation", "--mode", "continuous", "--expert", str(NAV_BAG),
                     "--out", str(out), "--quiet", "--reward-std", "0"])
    assert code == 2
    assert capsys.readouterr().err.strip() == ("swarm-irl: error: --reward-std: IRLConfig.reward_std "
                                               "must be > 0.0, got 0.0")
    assert not out.exists()
