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
    ({"goal": [1.4, 1.4]}, "goal_center"),
])
def test_bad_sim_parameters_are_named(params, message):
    with pytest.raises(ValueError, match=message):
        make_sim(**params)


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
    """The shipped navigation expert carries its task; a hand-built actor without one is known
    by its observation size."""
    from policy_node.actor import ActorPolicy
    from policy_node.policy_node import PolicyNode
    from policy_node.ppo.networks import Actor
    bare = ActorPolicy(Actor(8), action_std=0.1, task="").save(tmp_path / "bare.safetensors")
    repo = Path(__file__).resolve().parents[2]
    for path, task in ((repo / "recordings" / "experts" / "navigation", "navigation"), (bare, "searching")):
        node = PolicyNode(parameter_overrides=[Parameter("actor_path", value=str(path))])
        try:
            assert node.task == task and node.policy is not None and node.obs_dim == (2 if task == "navigation" else 8)
            assert node.get_parameter("task").value == ""
        finally:
            node.destroy_node()
