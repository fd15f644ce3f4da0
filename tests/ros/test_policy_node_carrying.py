"""A foraging policy node driven by hand-published messages: it subscribes carrying, answers a
complete step (lights + flag + pose + carrying) with exactly one cmd_vel, holds a step whose
carrying has not arrived, and publishes foraging's hand-made reward of the step."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Illuminance
from std_msgs.msg import Bool, Float32

from ros_graph_helpers import constant_actor, save

from epuck_sim import ros_contract as rc
from epuck_sim.tasks import RewardParams, get_task, navigation_state

NS = "/forage_bot"
GOAL = (1.0, 1.0)
PERIOD_NS = 64_000_000


@pytest.fixture(scope="module", autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_a_foraging_policy_node_answers_complete_steps_and_rewards_them(tmp_path: Path) -> None:
    from policy_node.policy_node import PolicyNode
    actor = save(constant_actor("foraging", 0.5, 0.3), tmp_path / "forager.safetensors")
    peer = rclpy.create_node("forage_peer")
    q = rc.SENSOR_QOS
    ls = [peer.create_publisher(Illuminance, f"{NS}/ls{i}", q) for i in range(8)]
    flag = peer.create_publisher(Bool, f"{NS}/task_flag", q)
    carrying = peer.create_publisher(Bool, f"{NS}/carrying", q)
    pose_pub = peer.create_publisher(rc.message_class(rc.KIND_TYPES["pose"]), f"{NS}/pose", q)
    cmds: list[Twist] = []
    rewards: list[float] = []
    peer.create_subscription(Twist, f"{NS}/cmd_vel", cmds.append, rc.COMMAND_QOS)
    peer.create_subscription(Float32, f"{NS}/reward", lambda m: rewards.append(m.data), rc.REWARD_QOS)
    node = PolicyNode(namespace=NS, parameter_overrides=[
        Parameter("task", value="foraging"), Parameter("actor_path", value=actor),
        Parameter("follow_arena_description", value=False), Parameter("goal", value=list(GOAL)),
        Parameter("parameter_process", value=False), Parameter("cmd_subscribers", value=1),
        Parameter("reward_subscribers", value=1)])
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(peer)

    def spin_until(cond, timeout=15.0):
        end = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < end, "timed out"
            ex.spin_once(timeout_sec=0.02)

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)

    def publish(k, raw, pose, carried, found=False, with_carrying=True):
        stamp = rc.ns_to_stamp(k * PERIOD_NS)
        flag.publish(rc.flag_message(found))
        pose_pub.publish(rc.pose_message(pose, stamp))
        for pub, msg in zip(ls, rc.light_messages("forage_bot", raw, stamp)):
            pub.publish(msg)
        if with_carrying:
            carrying.publish(rc.carrying_message(carried))

    try:
        assert node.needs_carrying and node.task_spec.obs_dim == 11
        spin_until(lambda: len(node._sensor_subs) == 11 and node._links_ready
                   and all(p.get_subscription_count() >= 1 for p in ls + [flag, carrying, pose_pub]))
        assert set(node._sensor_subs) == set(rc.policy_sensor_kinds("foraging"))
        steps = [(np.full(8, 3000.0), (-0.5, -0.4, 0.2), False),
                 (np.linspace(500.0, 4000.0, 8), (-0.3, -0.2, 0.4), True),
                 (np.linspace(4000.0, 900.0, 8), (0.2, 0.1, 0.6), True)]
        publish(0, *steps[0])
        spin_until(lambda: len(cmds) == 1)
        publish(1, *steps[1])
        spin_until(lambda: len(cmds) == 2 and len(rewards) == 1)
        # a step without its carrying message is not answered until it arrives
        publish(2, *steps[2], with_carrying=False)
        spin_for(0.4)
        assert len(cmds) == 2 and node.assembler.dropped == 0
        carrying.publish(rc.carrying_message(steps[2][2]))
        spin_until(lambda: len(cmds) == 3 and len(rewards) == 2)
        spin_for(0.2)
        assert len(cmds) == 3 and len(rewards) == 2            # exactly one answer per step
        assert cmds[0].linear.x > 0 and all(c.linear.x == cmds[0].linear.x for c in cmds)

        task, params = get_task("foraging"), RewardParams(goal_radius=0.25)

        def state(raw, pose, carried):
            d, theta = navigation_state(np.array(pose), GOAL)
            return task.reward_state({"light": (4095.0 - raw) / 4095.0, "goal": np.array([float(d), float(theta)]),
                                      "carrying": np.array([1.0 if carried else 0.0])})

        want = [float(task.reward(state(*steps[k]), state(*steps[k + 1]), False, params)) for k in range(2)]
        np.testing.assert_allclose(rewards, np.float32(want), rtol=1e-6)
        assert want[0] == pytest.approx(params.r_box)          # the pick-up step: carrying 0 -> 1
    finally:
        ex.shutdown()
        node.destroy_node()
        peer.destroy_node()
