"""swarm-irl transfer: a finished run's learned reward retrained on in unseen settings.

One tiny IRL run (scripted navigation demonstrations with their cmd_vel, 1 round, a few
thousand robot-steps) is transferred at a tiny budget; the test checks what is written and
that every arm ran in the setting it names, not that PPO learns (the budget is far too
small for that; bench/bench_transfer.py measures it).
"""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.algorithm import transfer as T
from irl_trainer.cli import main
from irl_trainer.irl import adapters
from irl_trainer.irl.reward_env import LearnedRewardEnv, ppo_reward
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.algorithm.config import IRLConfig
from irl_trainer.algorithm.rounds import run_irl
from policy_node.actor import load_actor
from policy_node.irl_features import features_from_obs

STEPS = 120
TINY = ["--robot-steps", "960", "--ppo-epochs", "1", "--eval-episodes", "1", "--bc-epochs", "2",
        "--quiet"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A finished 1-round navigation run on scripted demonstrations (3 robots, 120 steps)."""
    root = tmp_path_factory.mktemp("transfer")
    cfg = SimConfig(task="navigation", num_robots=3, episode_steps=STEPS)
    world = adapters.make_world(cfg, num_arenas=2, seed=5)
    _, episodes = collect_episodes(world, get_task("navigation").scripted_controller(cfg.goal_radius), seed=5)
    bag = adapters.write_states_bag(root / "demos" / "nav", "navigation", episodes, cfg, seed=5)
    irl = IRLConfig(task="navigation", mode="continuous", rounds=1, robot_steps_per_round=960,
                    ppo_epochs=1, ppo_arenas=2, collect_episodes=1, eval_episodes=1,
                    coverage_per_source=200, epic_samples=16, seed=0)
    out = root / "run"
    run_irl(irl, [bag], out, progress=False)
    return out


def _copy(run_dir: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(run_dir, dst)
    metrics = json.loads((dst / "metrics.json").read_text())
    metrics["expert"]["bags"] = [str(Path(b).resolve()) for b in metrics["expert"]["bags"]]
    (dst / "metrics.json").write_text(json.dumps(metrics))
    return dst


def test_transfer_writes_every_arm_of_every_setting(run_dir, tmp_path, capsys, caplog):
    caplog.set_level("INFO", logger="swarm_irl.transfer")
    run = _copy(run_dir, tmp_path)
    rc = main(["transfer", str(run), "--settings", "robots_2", "goal_moved", "--seeds", "0", "1",
               *TINY])
    out = capsys.readouterr()
    assert rc == 0, out.err
    data = json.loads((run / "transfer.json").read_text())
    assert data["format"] == "swarm-irl-transfer/1" and data["status"] == "finished"
    assert data["budget"]["robot_steps"] == 960 and data["budget"]["seeds"] == [0, 1]
    assert [e["name"] for e in data["settings"]] == ["robots_2", "goal_moved"]
    two, moved = data["settings"]
    # each setting is the run's arena (3 robots, 120 steps, from the bags) with one change
    assert two["sim_config"]["num_robots"] == 2 and two["sim_config"]["episode_steps"] == STEPS
    assert moved["sim_config"]["num_robots"] == 3
    assert moved["sim_config"]["goal_center"] == [-1.0, 0.5]
    for e in data["settings"]:
        assert e["metric"] == "fraction_in_goal_at_end"
        for arm in ("irl_reward_ppo", "true_reward_ppo"):
            assert len(e[arm]["per_seed"]) == 2
            assert all(0.0 <= v <= 1.0 for v in e[arm]["per_seed"])
            assert e[arm]["mean"] == pytest.approx(np.mean(e[arm]["per_seed"]))
            for path in e[arm]["actors"]:
                assert load_actor(path).obs_dim == 2
        for arm in ("bc", "irl_policy"):
            assert 0.0 <= e[arm]["mean"] <= 1.0
            assert e[arm]["summary"]["episodes"] == 1
        ratio = T._ratio(e["irl_reward_ppo"]["mean"], e["true_reward_ppo"]["mean"])
        assert e["ratio"] == ratio
        assert e["meets_target"] == (None if ratio is None else ratio >= 0.9)
    # BC was trained on the run's demonstrations: 3 robots x 2 episodes x 120 commands (none
    # after the last state of an episode)
    assert data["bc"]["pairs"] == 3 * 2 * STEPS
    assert data["bc"]["steps_without_command"] == 3 * 2
    assert load_actor(data["bc"]["actor"]).task == "navigation"
    # the table on stdout: one row per setting
    assert "robots_2 (2 robots)" in out.out and "goal_moved" in out.out
    assert "ratio IRL/true" in out.out
    # a progress line per trained policy
    assert "transfer robots_2: PPO on the learned reward, seed 1" in caplog.text
    assert "transfer goal_moved: true_reward_ppo seed 1" in caplog.text


def test_the_learned_arm_trains_on_the_runs_reward_as_ppo_saw_it(run_dir, tmp_path):
    run = T.read_run(_copy(run_dir, tmp_path))
    net, spec = T.learned_reward(run)
    meta = json.loads(json.dumps(run.metrics["rounds"][run.round]["ppo_reward"]))
    assert spec["scale"] == pytest.approx(meta["scale"]) and spec["offset"] == pytest.approx(meta["offset"])
    sim_cfg = run.learner_sim_config(T.SETTINGS["robots_10"])
    env = T._learned_env(run, net, spec, sim_cfg, seed=3)
    assert isinstance(env, LearnedRewardEnv) and env.num_robots == 10
    obs = env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, size=(len(obs), 2))
    nxt, rewards, flags, _dones, info = env.step(actions)
    expected = ppo_reward(net, features_from_obs("navigation", obs, nxt, flags, "continuous"),
                          spec["scale"], spec["offset"])
    np.testing.assert_allclose(rewards, expected, rtol=1e-5, atol=1e-6)
    assert not np.allclose(rewards, info["true_reward"])


def test_settings_are_the_runs_arena_with_one_change(run_dir, tmp_path):
    run = T.read_run(_copy(run_dir, tmp_path))
    base = run.learner_sim_config(T.SETTINGS["trained"]).to_dict()
    for name in T.default_settings("navigation"):
        cfg = run.learner_sim_config(T.SETTINGS[name]).to_dict()
        changed = {k for k in cfg if cfg[k] != base[k]}
        assert changed == set(T.SETTINGS[name].overrides), (name, changed)
    assert T.default_settings("searching") == ["robots_1", "robots_2", "robots_10", "robots_20",
                                               "boxes_5", "boxes_20", "arena_5m"]
    assert T.default_settings("navigation") == ["robots_1", "robots_2", "robots_10", "robots_20",
                                                "arena_5m", "goal_moved"]


def _error(argv, capsys) -> str:
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith("swarm-irl: error: "), err
    return err[0]


def test_bad_run_directories_are_one_line_exit_2(run_dir, tmp_path, capsys):
    assert "does not exist" in _error(["transfer", str(tmp_path / "nope")], capsys)
    (tmp_path / "file").write_text("x")
    assert "is a file" in _error(["transfer", str(tmp_path / "file")], capsys)
    (tmp_path / "empty").mkdir()
    assert "no metrics.json" in _error(["transfer", str(tmp_path / "empty")], capsys)
    run = _copy(run_dir, tmp_path)
    metrics_path = run / "metrics.json"
    good = json.loads(metrics_path.read_text())
    metrics_path.write_text("{not json")
    assert "unreadable" in _error(["transfer", str(run)], capsys)
    metrics_path.write_text(json.dumps({**good, "format": "swarm-irl-run/1"}))
    assert "format is 'swarm-irl-run/1'" in _error(["transfer", str(run)], capsys)
    metrics_path.write_text(json.dumps({**good, "status": "interrupted after round 0"}))
    assert "not finished" in _error(["transfer", str(run)], capsys)
    metrics_path.write_text(json.dumps({**good, "expert": {**good["expert"], "bags": ["/no/bag"]}}))
    assert "expert.bags" in _error(["transfer", str(run)], capsys)
    metrics_path.write_text(json.dumps(good))
    (run / f"reward_round{good['final']['round']}.safetensors").unlink()
    msg = _error(["transfer", str(run)], capsys)
    assert "reward file is missing" in msg and "reward_round" in msg
    assert not (run / "transfer.json").exists()


def test_bad_options_are_one_line_exit_2(run_dir, tmp_path, capsys):
    run = _copy(run_dir, tmp_path)
    assert "unknown setting 'robots_3'" in _error(["transfer", str(run), "--settings", "robots_3"], capsys)
    assert "does not apply to task 'navigation'" in _error(
        ["transfer", str(run), "--settings", "boxes_5"], capsys)
    assert "--robot-steps must be >= 1" in _error(["transfer", str(run), "--robot-steps", "0"], capsys)
    assert "repeated seed" in _error(["transfer", str(run), "--seeds", "1", "1"], capsys)
    assert not (run / "transfer.json").exists()


def test_an_interrupted_transfer_keeps_the_finished_settings(run_dir, tmp_path, monkeypatch, capsys):
    run = _copy(run_dir, tmp_path)
    real = T.run_setting

    def second_interrupts(r, setting, *args, **kwargs):
        if setting.name == "arena_5m":
            raise KeyboardInterrupt
        return real(r, setting, *args, **kwargs)

    monkeypatch.setattr(T, "run_setting", second_interrupts)
    rc = main(["transfer", str(run), "--settings", "robots_1", "arena_5m", *TINY])
    assert rc == 130
    data = json.loads((run / "transfer.json").read_text())
    assert data["status"].startswith("interrupted after 1 of 2")
    assert [e["name"] for e in data["settings"]] == ["robots_1"]


def test_report_renders_the_transfer_section_only_with_transfer_json(run_dir, tmp_path):
    from irl_trainer.report import build_report
    from irl_trainer.report.transfer import transfer_blocks
    from irl_trainer.report import document as doc
    run = _copy(run_dir, tmp_path)
    assert transfer_blocks(run) == []
    report = build_report(run, tmp_path / "report_before").read_text()
    assert "### Transfer" not in report
    data = {"format": "swarm-irl-transfer/1", "status": "finished", "target_ratio": 0.9,
            "run": {"round": 0}, "budget": {"robot_steps": 100, "ppo_epochs": 1, "seeds": [0, 1]},
            "bc": {"pairs": 10},
            "settings": [{"name": "robots_2", "what": "2 robots", "metric": "fraction_in_goal_at_end",
                          "irl_reward_ppo": {"mean": 0.5, "per_seed": [0.4, 0.6]},
                          "true_reward_ppo": {"mean": 0.8, "per_seed": [0.8, 0.8]},
                          "bc": {"mean": 0.25}, "irl_policy": {"mean": 1.0},
                          "ratio": 0.625, "meets_target": False}],
            "summary": {"settings": 1, "met": 0, "missed": ["robots_2"]}}
    (run / "transfer.json").write_text(json.dumps(data))
    blocks = transfer_blocks(run)
    table = next(b for b in blocks if isinstance(b, doc.Table))
    assert table.rows == [["robots_2 (2 robots)", "fraction_in_goal_at_end", "0.500 (0.400, 0.600)",
                           "0.800 (0.800, 0.800)", "0.250", "1.000", "0.625", ">= 0.9: MISSED"]]
    report = build_report(run, tmp_path / "report_after").read_text()
    assert "### Transfer" in report and "missed: robots_2" in report
    del data["settings"][0]["bc"]
    (run / "transfer.json").write_text(json.dumps(data))
    from irl_trainer.report.runs import ReportError
    with pytest.raises(ReportError, match=r"transfer.json: field settings\[0\].bc is missing"):
        transfer_blocks(run)


def test_a_later_transfer_of_other_settings_adds_to_the_file(run_dir, tmp_path, capsys):
    run = _copy(run_dir, tmp_path)
    assert main(["transfer", str(run), "--settings", "arena_5m", *TINY]) == 0
    first = json.loads((run / "transfer.json").read_text())["settings"][0]
    assert main(["transfer", str(run), "--settings", "robots_1", *TINY]) == 0
    data = json.loads((run / "transfer.json").read_text())
    # kept from the first run, in the catalogue's order, and counted in the summary
    assert [e["name"] for e in data["settings"]] == ["robots_1", "arena_5m"]
    assert data["settings"][1] == first and data["settings_kept"] == ["arena_5m"]
    assert data["summary"]["settings"] == 2
    # another budget does not mix: the earlier file is moved aside
    assert main(["transfer", str(run), "--settings", "robots_1", *TINY[:-1], "--seeds", "3",
                 "--quiet"]) == 0
    data = json.loads((run / "transfer.json").read_text())
    assert [e["name"] for e in data["settings"]] == ["robots_1"]
    aside = json.loads((run / "transfer_superseded_0.json").read_text())
    assert [e["name"] for e in aside["settings"]] == ["robots_1", "arena_5m"]


def test_bench_transfer_smoke(run_dir, tmp_path):
    """bench/bench_transfer.py on the tiny run: its table and results file (the bench smoke test
    lives here because it needs a finished IRL run)."""
    run = _copy(run_dir, tmp_path)
    root = Path(__file__).resolve().parents[2]
    args = ["--runs", str(run), "--settings", "robots_1", *TINY[:-1]]
    proc = subprocess.run([sys.executable, str(root / "bench" / "bench_transfer.py"), *args], cwd=root,
                          capture_output=True, text=True, timeout=900,
                          env={**os.environ, "SWARM_BENCH_RESULTS_DIR": str(tmp_path / "results")})
    assert proc.returncode == 0, proc.stderr[-3000:]
    (path,) = (tmp_path / "results").glob("transfer-*.json")
    saved = json.loads(path.read_text())
    assert json.loads(proc.stdout) == saved and saved["run"]["bench"] == "transfer"
    (result,) = saved["runs"]
    assert [e["name"] for e in result["settings"]] == ["robots_1"] and result["budget"]["robot_steps"] == 960
    assert saved["settings"] == 1 and (run / "transfer.json").is_file()
