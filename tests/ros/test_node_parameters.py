"""sim_node (in-process) and policy_node (as a process) parameters: validation errors name the
parameter, and the fixed-box and goal parameters reach the world and the arena description."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter

from epuck_sim.sim_node import SimNode


@pytest.fixture(scope="module", autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def make_sim(**params) -> SimNode:
    return SimNode(parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def test_fixed_boxes_and_goal_reach_the_world_and_the_description():
    boxes = [0.5, 0.5, -0.7, 0.2, 1.0, -1.0]
    node = make_sim(task="searching", num_robots=3, boxes=boxes, seed=4)
    try:
        node._advance(np.zeros(3), np.zeros(3))      # begins episode 0 and publishes it
        desc = node.description()
        assert desc["boxes"] == [[0.5, 0.5], [-0.7, 0.2], [1.0, -1.0]]
        assert desc["robots"] == ["epuck_0", "epuck_1", "epuck_2"] and desc["seed"] == 4
        assert node.world.boxes.shape == (1, 3, 2) and node.published == 1
        assert node.world.raw_light.shape == (1, 3, 8)
    finally:
        node.destroy_node()
    nav = make_sim(task="navigation", num_robots=2, goal=[-0.5, 0.75], goal_radius=0.3)
    try:
        d = nav.description()
        assert d["goal"] == {"center": [-0.5, 0.75], "radius": 0.3} and d["boxes"] == []
    finally:
        nav.destroy_node()


@pytest.mark.parametrize("params, message", [
    ({"task": "juggling"}, "parameter 'task'"),
    ({"mode": "turbo"}, "parameter 'mode'"),
    ({"goal": [1.0]}, "parameter 'goal'"),
    ({"boxes": [0.1, 0.2, 0.3]}, "parameter 'boxes'"),
    ({"boxes": [0.1, 9.0]}, "parameter 'boxes'"),
    ({"task": "searching", "boxes": [1.0]}, "parameter 'boxes' must be finite pairs"),   # not num_boxes
    ({"goal": [1.4, 1.4]}, "goal_center"),
])
def test_bad_sim_parameters_are_named(params, message):
    with pytest.raises(ValueError, match=message):
        make_sim(**params)


def test_a_parameter_the_simulator_does_not_declare_is_refused_by_name_unless_allowed():
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['nmu_robots'\].*did you mean 'nmu_robots' -> 'num_robots'"):
        make_sim(task="navigation", nmu_robots=3)
    node = make_sim(task="navigation", nmu_robots=3, allow_unknown_parameters=True)
    node.destroy_node()


def test_the_trainer_refuses_a_removed_parameter_by_name():
    # ppo_overrides: a trainer parameter that was removed; a user's old command line must not
    # start a run on defaults (in-process: the trainer's process start costs ~10 s of imports)
    from irl_trainer.trainer_node import TrainerNode
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['ppo_overrides'\]"):
        TrainerNode(parameter_overrides=[Parameter("ppo_overrides", value="epochs=3")])


@pytest.mark.parametrize("executable", ["sim_node", "policy_node", "recorder_node"])
def test_every_node_refuses_an_unknown_parameter_with_exit_2(executable):
    exe = Path(sys.executable).parent / executable
    args = ["-p", "task:=navigation", "-p", "ppo_overrides:=epochs=3"]
    proc = subprocess.run([str(exe), "--ros-args", *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "unknown parameter(s) ['ppo_overrides']" in proc.stderr, \
        (proc.returncode, proc.stderr[-1500:])
    assert "Traceback" not in proc.stderr, proc.stderr[-1500:]


@pytest.mark.parametrize("args, message", [
    (["-p", "light_encoding:=volts"], "parameter 'light_encoding'"),
    (["-p", "goal:=[1.0, .nan]"], "parameter 'goal'"),
    (["-p", "actor_path:=/nonexistent/actor.safetensors"], "no such actor file"),
    (["-p", "task:=searching", "-p", "reward_path:=/nonexistent/reward.safetensors"], "reward weights not found"),
    (["-p", "task:=navigation", "-p", "seed:=notanumber"], "seed"),
    ([], "parameter 'task' is not set and there is no actor_path"),
    (["-p", "task:=searching", "-p", "sensor_qos:=sometimes"], "parameter 'sensor_qos'"),
])
def test_bad_policy_parameters_are_named(args, message):
    exe = Path(sys.executable).parent / "policy_node"
    proc = subprocess.run([str(exe), "--ros-args", *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and message in proc.stderr, proc.stderr[-1500:]


def test_policy_node_takes_its_task_from_the_actor_file(tmp_path):
    """The shipped navigation expert carries its task; an actor file without one is refused
    with what to set (the task is never guessed from the observation size), and runs once
    the task is given."""
    from policy_node.actor import ActorPolicy
    from policy_node.policy_node import PolicyNode
    from policy_node.ppo.networks import Actor
    bare = ActorPolicy(Actor(8), action_std=0.1, task="").save(tmp_path / "bare.safetensors")
    repo = Path(__file__).resolve().parents[2]
    node = PolicyNode(parameter_overrides=[Parameter("actor_path", value=str(repo / "recordings" / "experts" / "navigation"))])
    try:
        assert node.task == "navigation" and node.policy is not None and node.obs_dim == 2
        assert node.get_parameter("task").value == ""
    finally:
        node.destroy_node()
    with pytest.raises(ValueError, match="records no task; set -p task"):
        PolicyNode(parameter_overrides=[Parameter("actor_path", value=str(bare))])
    node = PolicyNode(parameter_overrides=[Parameter("actor_path", value=str(bare)), Parameter("task", value="searching")])
    try:
        assert node.task == "searching" and node.policy is not None and node.obs_dim == 8
    finally:
        node.destroy_node()


def test_policy_node_sensor_qos_follows_the_publishers():
    """auto: reliable while the publishers are reliable; a best-effort publisher appearing
    later (incompatible with a reliable reader) turns that subscription best effort."""
    import time
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import Illuminance
    from epuck_sim import ros_contract as rc
    from policy_node.policy_node import PolicyNode
    pub_node = rclpy.create_node("qos_publisher")
    reliable = [pub_node.create_publisher(Illuminance, f"/qos_bot/ls{i}", rc.SENSOR_QOS) for i in range(8)]
    flag = pub_node.create_publisher(rc.message_class(rc.KIND_TYPES["task_flag"]), "/qos_bot/task_flag", rc.SENSOR_QOS)
    node = PolicyNode(namespace="/qos_bot", parameter_overrides=[Parameter("task", value="searching")])
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(pub_node)

    def spin_until(cond, timeout=20.0):
        end = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < end, "timed out"
            ex.spin_once(timeout_sec=0.05)
    try:
        spin_until(lambda: len(node._sensor_subs) == 9)
        assert {r for _s, r in node._sensor_subs.values()} == {ReliabilityPolicy.RELIABLE}
        pub_node.create_publisher(Illuminance, "/qos_bot/ls3", qos_profile_sensor_data)
        spin_until(lambda: node._sensor_subs["ls3"][1] == ReliabilityPolicy.BEST_EFFORT)
        assert node._sensor_subs["ls0"][1] == ReliabilityPolicy.RELIABLE
    finally:
        ex.shutdown()
        node.destroy_node()
        pub_node.destroy_node()
    del reliable, flag


def test_ctrl_c_of_a_policy_node_started_by_hand_is_quiet():
    """A terminal's Ctrl-C reaches the whole process group: the node and its parameter child.
    Neither may print a traceback or an error; the node exits 130."""
    import os
    import signal
    import time
    exe = Path(sys.executable).parent / "policy_node"
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", "task:=navigation"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines = []
    try:
        for line in proc.stdout:          # the node logs "ready" once its parameter child runs
            lines.append(line)
            if "ready:" in line:
                break
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = "".join(lines) + out
    assert proc.returncode == 130, (proc.returncode, text[-2000:])
    assert "Traceback" not in text and "[ERROR]" not in text, text[-2000:]
