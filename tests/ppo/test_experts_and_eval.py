"""The shipped experts load, meet their targets on unseen layouts, and evaluation writes JSON and GIFs."""
import json
from pathlib import Path

import pytest

from epuck_sim.config import SimConfig
from policy_node.actor import load_actor
from policy_node.evaluate import evaluate, main as eval_main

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
