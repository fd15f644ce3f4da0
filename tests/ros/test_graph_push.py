"""Weight pushes never stall control, and a request is all or nothing (real processes).

One realtime graph (navigation, 1 robot driving a circle). A 100 MB actor_weights push, sent
by a separate client process, is refused for its size while the robot's commands keep their
period: the largest gap between consecutive cmd_vel (their DDS source timestamps, i.e. when
the policy node published them) stays <= 0.2 s. A request holding a valid actor and bad
reward weights is refused whole through set_parameters and set_parameters_atomically (the
robot keeps its actor); the same actor with good reward weights is accepted whole.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from std_msgs.msg import Float32

from ros_graph_helpers import constant_actor, save, wait_until
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

from epuck_sim import ros_contract as rc

HERE = Path(__file__).resolve().parent
CIRCLE = (1.5, 0.5)
V_CIRCLE = 0.25 * (np.tanh(1.5) + np.tanh(0.5)) / 2
SLOW = (0.2, 0.2)
V_SLOW = 0.25 * np.tanh(0.2)


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory):
    work = tmp_path_factory.mktemp("push")
    actor = save(constant_actor("navigation", *CIRCLE), work / "circle.safetensors")
    cfg = GraphConfig(task="navigation", num_robots=1, mode="realtime", seed=5, actor=actor,
                      log_dir=str(work / "logs"))
    probe = GraphProbe("push_test")
    cmds: list[tuple[float, int, float]] = []      # (arrival, source stamp ns, v)
    irl: list[float] = []

    def on_cmd(msg: Twist, info) -> None:
        cmds.append((time.monotonic(), info["source_timestamp"], msg.linear.x))

    probe.node.create_subscription(Twist, "/epuck_0/cmd_vel", on_cmd, rc.topic_qos("/epuck_0/cmd_vel"))
    probe.node.create_subscription(Float32, "/epuck_0/irl_reward", lambda m: irl.append(time.monotonic()),
                                   rc.topic_qos("/epuck_0/irl_reward"))
    g = Graph(cfg)
    try:
        g.run(probe)
        wait_until(lambda: len(cmds) >= 20, 60, probe.spin_for, "commands")
        yield {"graph": g, "probe": probe, "cmds": cmds, "irl": irl, "work": work}
    finally:
        g.stop()
        probe.close()


def run_push(ctx: dict, *args: str) -> dict:
    """Run push_client.py while spinning the probe; returns its JSON line."""
    proc = subprocess.Popen([sys.executable, "-O", str(HERE / "push_client.py"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while proc.poll() is None:
        ctx["probe"].spin_for(0.05)
    out, err = proc.communicate()
    assert proc.returncode == 0 and out.strip(), err[-2000:]
    result = json.loads(out.strip().splitlines()[-1])
    assert "error" not in result, result
    return result


def reward_file(work: Path, name: str, task: str) -> Path:
    from irl_trainer.reward_net import init_reward_net, save_reward_net
    return save_reward_net(init_reward_net(1), work / f"{name}.safetensors", task, "continuous", {})


def test_a_100_mb_push_is_refused_without_stalling_control(graph: dict) -> None:
    cmds = graph["cmds"]
    result = run_push(graph, "--mb", "100")
    assert result["successful"] == [False] and "exceed the cap" in result["reasons"][0], result
    graph["probe"].spin_for(0.5)
    start_ns, end_ns = int((result["sent_wall"] - 0.2) * 1e9), int((result["answered_wall"] + 0.3) * 1e9)
    window = [src for _t, src, _v in cmds if start_ns <= src <= end_ns]
    gaps = np.diff(window) / 1e9
    assert len(window) >= 3 and gaps.max() <= 0.2, (
        f"largest cmd_vel gap {gaps.max():.3f} s over the push ({result['call_s']:.2f} s, {len(window)} commands)")
    assert all(abs(v - V_CIRCLE) < 1e-6 for _t, _s, v in cmds[-5:])       # the old actor drives on
    assert graph["graph"].policies[0].poll() is None


@pytest.mark.parametrize("service", ["set_parameters", "set_parameters_atomically"])
def test_a_valid_actor_with_bad_reward_weights_is_refused_whole(graph: dict, service: str) -> None:
    work = graph["work"]
    slow = save(constant_actor("navigation", *SLOW), work / "slow.safetensors")
    bad_reward = reward_file(work, "searching_reward", "searching")          # wrong task for this robot
    result = run_push(graph, "--kind", "mixed", "--actor", slow, "--reward", str(bad_reward),
                      "--service", service)
    assert not any(result["successful"]), result
    assert all("searching" in r for r in result["reasons"]), result
    graph["probe"].spin_for(0.5)
    assert all(abs(v - V_CIRCLE) < 1e-6 for _t, _s, v in graph["cmds"][-5:]), "the actor was swapped"
    assert not graph["irl"], "the reward network was swapped"


def test_the_same_actor_with_good_reward_weights_is_accepted_whole(graph: dict) -> None:
    work = graph["work"]
    slow = save(constant_actor("navigation", *SLOW), work / "slow.safetensors")
    good = reward_file(work, "navigation_reward", "navigation")
    result = run_push(graph, "--kind", "mixed", "--actor", slow, "--reward", str(good),
                      "--service", "set_parameters_atomically")
    assert result["successful"] == [True], result
    wait_until(lambda: abs(graph["cmds"][-1][2] - V_SLOW) < 1e-6 and len(graph["irl"]) >= 3, 10,
               graph["probe"].spin_for, "the new actor's commands and irl_reward")
