"""The shipped experts load, meet their targets on unseen layouts, and evaluation writes JSON and GIFs."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from epuck_sim.config import SimConfig
from policy_node.actor import load_actor
from policy_node.evaluate import ControllerPolicy, evaluate, main as eval_main

EXPERTS = Path(__file__).resolve().parents[2] / "recordings" / "experts"


@pytest.mark.parametrize("task,key,target", [("navigation", "fraction_in_goal_at_end", 0.95),
                                             ("searching", "boxes_collected", 8.0)])
def test_shipped_expert_meets_target(task, key, target):
    policy = load_actor(EXPERTS / task)
    assert policy.task == task and policy.noise == "decay"
    summary = evaluate(policy, SimConfig(task=task), episodes=2, seed=777)["summary"]
    assert summary[key] >= target
    meta = json.loads((EXPERTS / task / "metadata.json").read_text())
    assert meta["robot_steps"] >= 1_000_000 and meta["seed"] == 0
    assert json.loads((EXPERTS / task / "eval.json").read_text())["summary"][key] >= target


def test_eval_cli_writes_json_and_gif(tmp_path, capsys):
    out, gif = tmp_path / "eval.json", tmp_path / "ep.gif"
    code = eval_main([str(EXPERTS / "navigation"), "--episodes", "2", "--episode-steps", "24", "--num-robots", "2",
                      "--out", str(out), "--render", str(gif)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["episodes"] == 2 and len(data["per_episode"]) == 2 and data["deterministic"] is True
    assert gif.stat().st_size > 0


def test_eval_cli_rejects_a_bad_actor_file(tmp_path, capsys):
    bad = tmp_path / "actor.safetensors"
    bad.write_bytes(b"\x00" * 5)
    assert eval_main([str(bad), "--task", "navigation"]) == 2
    assert "truncated" in capsys.readouterr().err


def test_evaluate_rejects_a_task_mismatch():
    with pytest.raises(ValueError, match="obs_dim"):
        evaluate(load_actor(EXPERTS / "navigation"), SimConfig(task="searching"), episodes=1, seed=0)


# --- baselines and the real swarm-eval console script ----------------------------------------

SWARM_EVAL = str(Path(sys.executable).with_name("swarm-eval"))


def swarm_eval(*args, timeout=180):
    return subprocess.run([SWARM_EVAL, *args], capture_output=True, text=True, timeout=timeout)


def test_eval_cli_random_and_scripted_baselines(tmp_path):
    small = ["--episodes", "2", "--episode-steps", "200", "--seed", "3"]
    runs = {}
    for policy in ("random", "scripted"):
        out = tmp_path / f"{policy}.json"
        run = swarm_eval("--policy", policy, "--task", "navigation", *small, "--out", str(out))
        assert run.returncode == 0, run.stderr
        runs[policy] = json.loads(out.read_text())
        assert runs[policy]["actor"] is None and runs[policy]["policy"].startswith(policy)
        assert json.loads(run.stdout)["summary"] == runs[policy]["summary"]
    assert "NavigationController" in runs["scripted"]["policy"]
    # the goal-seeking controller parks most robots inside P, random driving almost none
    assert runs["scripted"]["summary"]["fraction_in_goal_at_end"] >= 0.6
    assert runs["random"]["summary"]["fraction_in_goal_at_end"] <= 0.3
    again = swarm_eval("--policy", "random", "--task", "navigation", *small)
    assert json.loads(again.stdout)["summary"] == runs["random"]["summary"]      # seeded: repeats


def test_scripted_searching_beats_random_through_evaluate():
    cfg = SimConfig(task="searching", num_robots=5, episode_steps=300)
    scores = {name: evaluate(ControllerPolicy(name, cfg, seed=1), cfg, episodes=2, seed=4)["summary"]
              for name in ("random", "scripted")}
    assert scores["scripted"]["boxes_collected"] > scores["random"]["boxes_collected"]


def test_eval_cli_baseline_usage_errors_are_one_line():
    for args, words in ((["--policy", "random"], "needs --task"),
                        (["--policy", "scripted", "--task", "searching", str(EXPERTS / "searching")], "takes no actor"),
                        ([], "give an actor file")):
        run = swarm_eval(*args)
        assert run.returncode == 2 and "Traceback" not in run.stderr and words in run.stderr, run.stderr
        assert len(run.stderr.strip().splitlines()) == 1


def test_eval_cli_out_under_a_file_fails_before_running(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for flag in ("--out", "--render"):
        run = swarm_eval(str(EXPERTS / "navigation"), "--episodes", "1", flag, str(blocker / "sub" / "x.json"))
        assert run.returncode == 2 and "Traceback" not in run.stderr
        assert run.stderr.strip() == f"swarm-eval: {flag} {blocker / 'sub' / 'x.json'}: {blocker} is a file, not a directory"


def test_eval_cli_ctrl_c_is_one_line_exit_130(tmp_path):
    gif = tmp_path / "first.gif"
    proc = subprocess.Popen([SWARM_EVAL, "--policy", "random", "--task", "navigation", "--episodes", "100000",
                             "--episode-steps", "20", "--render", str(gif), "--out", str(tmp_path / "e.json")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not gif.exists():     # the GIF exists: episodes are running
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and err.strip() == "swarm-eval: interrupted; nothing written"
    assert not (tmp_path / "e.json").exists()
