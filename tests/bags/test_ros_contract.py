"""Tests of the topic contract module: names, types, QoS, builders and their inverses."""
import json
import math

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from epuck_sim import ros_contract as rc


def _desc(**over):
    d = rc.build_description("searching", rc.robot_names(3), [[0.1, 0.2], [-1.0, 1.0]],
                             (1.0, 1.0), 0.25, 7, 0, 0.064, 800, software={"x": "1"})
    d.update(over)
    return d


def test_names_and_topics():
    assert rc.robot_names(2) == ["epuck_0", "epuck_1"]
    t = rc.robot_topics("/epuck_3")
    assert t.ns == "/epuck_3" and t.ls[0] == "/epuck_3/ls0" and t.ls[7] == "/epuck_3/ls7"
    assert t.cmd_vel == "/epuck_3/cmd_vel" and t.task_flag == "/epuck_3/task_flag"
    assert len(t.all()) == 14
    assert rc.parse_robot_topic("/epuck_3/ls5") == ("epuck_3", "ls5")
    assert rc.parse_robot_topic("/arena/episode") is None
    assert rc.topic_type("/epuck_1/odom") == "nav_msgs/msg/Odometry"
    assert rc.topic_type(rc.ARENA_TOPIC) == "visualization_msgs/msg/MarkerArray"
    with pytest.raises(rc.ContractError, match="/foo/bar"):
        rc.topic_type("/foo/bar")
    with pytest.raises(rc.ContractError, match="robot name"):
        rc.robot_topics("3bad")


def test_recorded_topics_default_set():
    topics = rc.recorded_topics(rc.robot_names(5))
    assert len(topics) == 3 + 5 * 14
    assert rc.DESCRIPTION_TOPIC in topics and rc.CLOCK_TOPIC not in topics
    for name, typ in topics.items():
        assert rc.message_class(typ).__name__ == typ.split("/")[-1], name


def test_qos():
    assert rc.topic_qos("/epuck_0/ls0").reliability == ReliabilityPolicy.RELIABLE
    assert rc.topic_qos(rc.DESCRIPTION_TOPIC).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert rc.topic_qos(rc.ARENA_TOPIC).depth == 1


def test_light_round_trip_and_frames():
    raw = np.arange(8) * 500.0
    msgs = rc.light_messages("epuck_2", raw, 1_500_000_123)
    assert [m.header.frame_id for m in msgs] == [f"epuck_2/ls{i}" for i in range(8)]
    assert {rc.stamp_to_ns(m.header.stamp) for m in msgs} == {1_500_000_123}
    back = [deserialize_message(serialize_message(m), type(m)) for m in msgs]
    np.testing.assert_array_equal(rc.light_raw(back), raw)
    assert [rc.light_index(m) for m in back] == list(range(8))
    with pytest.raises(rc.ContractError, match="4095"):
        rc.light_messages("epuck_2", raw + 4000, 0)
    with pytest.raises(rc.ContractError, match="8 values"):
        rc.light_messages("epuck_2", raw[:7], 0)
    msgs[3].header.stamp = rc.ns_to_stamp(5)
    with pytest.raises(rc.ContractError, match="share one stamp"):
        rc.light_raw(msgs)


def test_pose_odom_twist_round_trip():
    for yaw in (-3.0, -0.5, 0.0, 1.2, math.pi - 1e-9):
        p = rc.pose_message([0.3, -0.4, yaw], 64_000_000)
        assert p.header.frame_id == "arena"
        np.testing.assert_allclose(rc.pose_to_array(p), [0.3, -0.4, yaw], atol=1e-9)
    o = rc.odom_message("epuck_0", [1.0, 2.0, 0.7], [0.1, -0.3], 0)
    assert (o.header.frame_id, o.child_frame_id) == ("epuck_0/odom", "epuck_0/base_link")
    pose, twist = rc.odom_to_arrays(o)
    np.testing.assert_allclose(pose, [1.0, 2.0, 0.7])
    np.testing.assert_allclose(twist, [0.1, -0.3])
    np.testing.assert_allclose(rc.twist_to_array(rc.twist_message(0.2, 1.0)), [0.2, 1.0])
    with pytest.raises(rc.ContractError, match="finite"):
        rc.twist_message(float("nan"), 0.0)


def test_robot_step_messages_keys():
    msgs = rc.robot_step_messages("epuck_1", np.zeros(8), [0, 0, 0], True, 10)
    assert set(msgs) == set(rc.robot_topics("epuck_1").sensors())
    assert msgs["/epuck_1/task_flag"].data is True


def test_description_round_trip_and_errors():
    d = _desc()
    assert rc.parse_description(rc.description_message(d).data) == rc.validate_description(d)
    for field in ("task", "robots", "goal", "seed", "episode_steps", "light_encoding"):
        bad = dict(d)
        del bad[field]
        with pytest.raises(rc.ContractError, match=field):
            rc.validate_description(bad)
    with pytest.raises(rc.ContractError, match="'task'"):
        rc.validate_description(_desc(task="dancing"))
    with pytest.raises(rc.ContractError, match="num_robots"):
        rc.validate_description(_desc(num_robots=4))
    with pytest.raises(rc.ContractError, match=r"boxes\[0\]"):
        rc.validate_description(_desc(boxes=[[0.0]]))
    with pytest.raises(rc.ContractError, match="goal.radius"):
        rc.validate_description(_desc(goal={"center": [0, 0], "radius": -1}))
    with pytest.raises(rc.ContractError, match="not valid JSON"):
        rc.parse_description("{not json")
    assert json.loads(rc.description_to_json(d))["light_encoding"] == "epuck_raw"
