"""trainer_node against a live lockstep graph: real sim_node, policy_node, recorder_node processes.

One graph (navigation, 2 robots standing still at first, 100-step episodes, an idle recorder)
serves every test. The main run is 3 tiny rounds (a few thousand offline PPO robot-steps, one
live episode each) on a shipped expert bag; the trainer is SIGKILLed while it records round 1
and started again with the same parameters: it closes the recording the dead trainer left
open, moves the half-written bag aside, resumes at round 1 and finishes without redoing
round 0. The tests then check the artefacts: loadable bags, reward nets and actors, the
run's metrics.json (which the report renders), robots that drive with the pushed weights, and irl_reward once reward weights are pushed.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.srv import ListParameters

from ros_graph_helpers import REPO, constant_actor, save
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

from epuck_sim import ros_contract as rc
from irl_trainer.data import load_bags

ROBOTS = 2
STEPS = 100
ROUNDS = 3
EXPERT = REPO / "recordings" / "demos" / "navigation_expert" / "seed_0"
TRAIN = {"rounds": ROUNDS, "robot_steps_per_round": 3200, "ppo_epochs": 2, "ppo_arenas": 1,
         "episodes_per_round": 1, "service_timeout": 30.0, "eval_episodes": 1,
         "coverage_per_source": 300, "epic_samples": 16}


def wait_exit(child, timeout: float) -> int:
    end = time.monotonic() + timeout
    while child.poll() is None:
        assert time.monotonic() < end, f"{child.name} did not exit within {timeout} s"
        time.sleep(0.05)
    child.close_log()
    return child.poll()


def log_text(work: Path, name: str) -> str:
    return (work / "logs" / f"{name}.log").read_text(errors="replace")


def test_the_launcher_starts_the_graph_with_the_trainer_and_ends_with_it(tmp_path: Path) -> None:
    """launch_graph.py --train as a user runs it (first in this file: the module graph below is
    not up yet, so the two graphs do not meet on one ROS domain). Foraging here (the module
    graph below is navigation): the third task's carrying topic goes through the trainer's
    recording, its loader and a round like the paper's two."""
    expert = REPO / "recordings" / "demos" / "foraging_expert" / "seed_0"
    cmd = [sys.executable, str(REPO / "ros_ws" / "scripts" / "launch_graph.py"), "--task", "foraging",
           "--num-robots", str(ROBOTS), "--episode-steps", "60", "--actor", "", "--log-dir", str(tmp_path / "logs"),
           "--train", "--expert", str(expert), "--train-out", str(tmp_path / "out")]
    for k, v in {**TRAIN, "rounds": 1}.items():
        cmd += ["--trainer-param", f"{k}:={v}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:] + (tmp_path / "logs" / "trainer_node.log").read_text()[-3000:]
    assert "started trainer_node" in text and "trainer_node finished (code 0)" in text
    assert "needed SIG" not in text
    state = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert state["status"] == "finished" and len(state["rounds"]) == 1
    assert state["rounds"][0]["learner_rows"]["collected"] == ROBOTS * 60
    # the live arena (2 robots, 60 steps) differs from the bags' (5 robots, 800 steps): the
    # learner trains in the live one, recorded as explicit overrides beside the bags' arena
    assert state["arena"]["overrides"] == {"num_robots": ROBOTS, "episode_steps": 60}
    assert state["arena"]["bags"]["episode_steps"] == 800
    assert state["arena"]["evaluation_episode_steps"] == 800
    assert "differs from the expert bags'" in (tmp_path / "logs" / "trainer_node.log").read_text()
    live = load_bags([tmp_path / "out" / state["rounds"][0]["bag"]], task="foraging")  # the round's own recording
    assert live.task == "foraging" and live.episodes
    assert all(e.carrying is not None and len(e.carrying) == len(e.flags) for e in live.episodes)


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory):
    work = tmp_path_factory.mktemp("trainer")
    still = save(constant_actor("navigation", -3.0, -3.0), work / "still.safetensors")
    cfg = GraphConfig(task="navigation", num_robots=ROBOTS, mode="lockstep", seed=5, episode_steps=STEPS,
                      actor=still, idle_recorder=True, log_dir=str(work / "logs"))
    probe = GraphProbe("trainer_test")
    g = Graph(cfg)
    try:
        g.start()
        g.wait_ready(probe)
        names = probe.call(ListParameters, "/epuck_0/policy_node/list_parameters",
                           ListParameters.Request(), timeout=30.0).result.names
        # our policy node always has it: its absence is a regression, not a reason to skip
        assert "reward_weights" in names, f"policy_node parameters: {names}"
        yield {"graph": g, "work": work, "reward_weights": True}
    finally:
        g.stop()
        probe.close()


@pytest.fixture(scope="module")
def run(graph: dict) -> dict:
    g, work = graph["graph"], graph["work"]
    out = work / "out"
    params = {**TRAIN, "expert_bags": [str(EXPERT)], "out_dir": str(out),
              "push_reward_weights": graph["reward_weights"]}
    state_path = out / "metrics.json"
    first = g.start_trainer(params, name="trainer_first")
    # Kill it while it records round 1 (round 0 finished, its bag directory being written).
    end = time.monotonic() + 120
    while True:
        assert first.poll() is None, log_text(work, "trainer_first")[-3000:]
        assert time.monotonic() < end, "round 0 did not finish within 120 s"
        if (out / "bags" / "round1_live").exists() and state_path.exists():
            break
        time.sleep(0.01)
    os.kill(first.pid, signal.SIGKILL)
    wait_exit(first, 10)
    killed_state = json.loads(state_path.read_text())
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "reward_round0.safetensors",
                                                out / "policy_round0" / "actor.safetensors",
                                                out / "omega1.safetensors")}
    second = g.start_trainer(params, name="trainer_second")
    code = wait_exit(second, 150)
    return {"out": out, "killed_state": killed_state, "mtimes": mtimes, "code": code,
            "log": log_text(work, "trainer_second"), "first_log": log_text(work, "trainer_first"),
            "state": json.loads(state_path.read_text()), "reward_weights": graph["reward_weights"]}


def test_the_restarted_trainer_resumes_at_round_1(run: dict) -> None:
    assert run["code"] == 0, run["log"][-3000:]
    assert [r["round"] for r in run["killed_state"]["rounds"]] == [0], "killed too late"
    log = run["log"]
    assert "resuming" in log and "continuing at round 1" in log
    assert "PPO on R_omega_0" not in log and "round 0:" not in log           # round 0 not redone
    assert "closed a recording left open" in log
    assert "moved the bag of an earlier attempt" in log
    for path, mtime in run["mtimes"].items():
        assert path.stat().st_mtime_ns == mtime, f"{path} was rewritten"
    aborted = list((run["out"] / "bags" / "aborted").iterdir())
    assert [p.name for p in aborted] == ["round1_live_0"]
    assert (aborted[0] / "metadata.yaml").is_file()        # the recorder closed it before the move
    state = run["state"]
    assert state["status"] == "finished" and [r["round"] for r in state["rounds"]] == list(range(ROUNDS))
    assert any("resumed at round 1" in e["event"] for e in state["history"])
    assert "round 0: fraction_in_goal_at_end=" in run["first_log"]
    assert run["killed_state"]["status"] == "running"            # SIGKILL: nothing could be written


def test_every_round_left_a_loadable_bag_reward_net_and_actor(run: dict) -> None:
    from irl_trainer.irl.adapters import read_states_bags
    from irl_trainer.reward_net import load_reward_net
    from policy_node.actor import load_actor
    out, state = run["out"], run["state"]
    for k, rec in enumerate(state["rounds"]):
        assert rec["bag"] == f"bags/round{k}_live"                   # relative to the run directory
        assert load_bags([out / rec["bag"]], task="navigation")      # the standard loader reads it
        seqs = [s for s in read_states_bags([out / rec["bag"]], "navigation") if s.complete]
        assert len(seqs) == ROBOTS                    # one complete live episode per robot
        assert all(len(s) == STEPS + 1 for s in seqs)
        assert rec["learner_rows"]["robot_episodes"] == ROBOTS
        load_reward_net(out / rec["reward"])
        assert load_actor(out / rec["policy"]).obs_dim == 2
        assert rec["learner_rows"]["collected"] == ROBOTS * STEPS
        assert rec["collection"]["kind"] == "live" and rec["collection"]["attempts"][-1]["live"]["episodes"]
        assert set(rec["timing_s"]) >= {"ppo", "collection", "round"}
        assert ("next_reward" in rec) == (k < ROUNDS - 1)
    final = state["final"]
    assert final["policy_path"] == state["rounds"][final["round"]]["policy"]
    assert len(state["round_selection"]["distances"]) == ROUNDS


def test_the_report_renders_the_live_run(run: dict, tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "irl_trainer.report", str(run["out"]),
                           "--out", str(tmp_path / "report")], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (tmp_path / "report" / "report.md").is_file()
    assert list((tmp_path / "report").rglob("*.png"))


def test_policy_nodes_drove_with_the_pushed_weights(run: dict) -> None:
    """The graph's initial actor stands still; every live bag shows moving robots."""
    from irl_trainer.bags import BagReader
    for rec in run["state"]["rounds"]:
        msgs: dict[str, list] = {}
        for m in BagReader(run["out"] / rec["bag"]).messages():
            msgs.setdefault(m.topic, []).append(m)
        for i in range(ROBOTS):
            cmds = np.array([rc.twist_to_array(m.data) for m in msgs[f"/epuck_{i}/cmd_vel"]])
            assert np.abs(cmds).max() > 0.01, f"round {rec['round']}: epuck_{i} never moved"
            poses = np.array([rc.pose_to_array(m.data) for m in msgs[f"/epuck_{i}/pose"]])
            assert np.hypot(*(poses[-1, :2] - poses[0, :2])) > 0.0 or np.ptp(poses[:, 2]) > 0.0


def test_policy_nodes_publish_irl_reward_once_reward_weights_are_pushed(run: dict) -> None:
    from irl_trainer.bags import BagReader
    for rec in run["state"]["rounds"]:
        counts: dict[str, int] = {}
        values: list[float] = []
        for m in BagReader(run["out"] / rec["bag"]).messages():
            counts[m.topic] = counts.get(m.topic, 0) + 1
            if m.topic == "/epuck_0/irl_reward":
                values.append(float(m.data.data))
        for i in range(ROBOTS):
            assert counts.get(f"/epuck_{i}/irl_reward", 0) >= STEPS, f"round {rec['round']}"
        assert np.all(np.isfinite(values)) and np.ptp(values) > 0


def test_a_bad_expert_bag_is_named_and_the_node_exits_with_2(graph: dict, tmp_path: Path) -> None:
    missing = tmp_path / "no_such_bag"
    child = graph["graph"].start_trainer({"expert_bags": [str(missing)], "out_dir": str(tmp_path / "o")},
                                         name="trainer_bad_bag")
    assert wait_exit(child, 60) == 2
    text = log_text(graph["work"], "trainer_bad_bag")
    assert f"expert bag not found: {missing}" in text


def test_another_configuration_in_the_same_out_dir_is_refused(graph: dict, run: dict) -> None:
    params = {**TRAIN, "rounds": ROUNDS + 1, "expert_bags": [str(EXPERT)], "out_dir": str(run["out"]),
              "push_reward_weights": run["reward_weights"]}
    child = graph["graph"].start_trainer(params, name="trainer_other_config")
    assert wait_exit(child, 90) == 2
    text = log_text(graph["work"], "trainer_other_config")
    assert "different configuration" in text and f"config.budget.rounds: {ROUNDS} then, {ROUNDS + 1} now" in text
    assert json.loads((run["out"] / "metrics.json").read_text())["status"] == "finished"


def test_a_missing_service_is_named_after_its_timeout(graph: dict, tmp_path: Path) -> None:
    params = {**TRAIN, "expert_bags": [str(EXPERT)], "out_dir": str(tmp_path / "o"),
              "sim_node": "no_sim", "service_timeout": 2.0}
    child = graph["graph"].start_trainer(params, name="trainer_no_sim")
    assert wait_exit(child, 90) == 1
    assert "service /no_sim/get_parameters is not available after 2.0 s" in log_text(graph["work"], "trainer_no_sim")


def test_sigterm_stops_the_trainer_cleanly_during_ppo(graph: dict, tmp_path: Path) -> None:
    params = {**TRAIN, "robot_steps_per_round": 10_000_000, "expert_bags": [str(EXPERT)],
              "out_dir": str(tmp_path / "o")}
    child = graph["graph"].start_trainer(params, name="trainer_sigterm")
    log = graph["work"] / "logs" / "trainer_sigterm.log"
    end = time.monotonic() + 90
    while "PPO on R_omega_0" not in (log.read_text() if log.exists() else ""):
        assert child.poll() is None, log.read_text()[-2000:]
        assert time.monotonic() < end, "PPO did not start within 90 s"
        time.sleep(0.05)
    t0 = time.monotonic()
    child.signal(signal.SIGTERM)
    assert wait_exit(child, 30) == 143                # the shell's 128 + SIGTERM
    assert time.monotonic() - t0 < 30
    assert "stopped by SIGTERM" in log.read_text()
    state = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert state["rounds"] == [] and state["status"] == "interrupted before round 0 finished"
    assert "final" not in state
    assert "Interrupted: SIGTERM" in state["history"][-1]["event"]
