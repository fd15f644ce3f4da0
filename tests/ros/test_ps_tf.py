"""The simulator's proximity topics /<ns>/ps0..ps7 (sensor_msgs/Range) on the live graph.

The wire bytes are checked against rclpy's own serializer; a real sim_node process is driven
into the walls and every Range it publishes is compared with epuck_sim.proximity evaluated on
the poses it published for the same stamp (the geometry itself is checked against pymunk in
tests/sim/test_proximity.py).
"""
from __future__ import annotations

import math
import subprocess
import sys
import time
from collections import defaultdict

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Range

import ros_graph_helpers  # noqa: F401  (puts the launcher's folder on sys.path)
from graph_tools import GraphProbe

from epuck_sim import cdr
from epuck_sim import ros_contract as rc
from epuck_sim.proximity import NO_ECHO_RANGE, PS_FIELD_OF_VIEW, PS_MAX_RANGE, PS_MIN_RANGE, proximity_ranges

ROBOTS = 4


def test_range_bytes_equal_rclpy_serialization() -> None:
    for name, k, value, stamp in [("epuck_0", 0, 0.0123, 64_000_000), ("epuck_13", 7, NO_ECHO_RANGE, 3_999_999_999),
                                  ("robot_a", 5, 0.0, 0)]:
        msg = rc.range_messages(name, [value] * 8, stamp)[k]
        ours = cdr.encode_range(stamp, rc.proximity_frame(name, k), Range.INFRARED, PS_FIELD_OF_VIEW,
                                PS_MIN_RANGE, PS_MAX_RANGE, value)
        theirs = serialize_message(msg)
        # the same layout; padding (3 bytes after radiation_type) is ours zeroed, theirs not
        pad = slice(4 + 8 + 4 + len(f"{name}/ps{k}") + 1 + 1, None)
        assert len(ours) == len(theirs)
        assert ours[:pad.start] == theirs[:pad.start] and ours[-20:] == theirs[-20:]
        back = deserialize_message(ours, Range)
        assert back == deserialize_message(theirs, Range)
        assert back.header.frame_id == f"{name}/ps{k}" and back.radiation_type == Range.INFRARED
        assert cdr.decode_range(ours)[0] == stamp and cdr.decode_range(ours)[6] == pytest.approx(value)
    with pytest.raises(cdr.CdrError):
        cdr.decode_range(ours[:20])


def test_contract_names_and_opt_in_recording() -> None:
    t = rc.robot_topics("epuck_2")
    assert t.ps == tuple(f"/epuck_2/ps{i}" for i in range(8))
    assert rc.topic_type("/epuck_2/ps3") == "sensor_msgs/msg/Range"
    assert rc.parse_robot_topic("/epuck_2/ps7") == ("epuck_2", "ps7")
    assert "/epuck_2/ps0" not in rc.recorded_topics(["epuck_2"])
    assert "/epuck_2/ps0" in rc.recorded_topics(["epuck_2"], proximity=True)


def _sim(extra: list[str]) -> subprocess.Popen:
    params = {"task": "navigation", "num_robots": ROBOTS, "mode": "realtime", "seed": 11,
              "cmd_timeout": 5.0}
    args = [a for k, v in params.items() for a in ("-p", f"{k}:={v}")]
    return subprocess.Popen([sys.executable, "-m", "epuck_sim.sim_node", "--ros-args", *args, *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


@pytest.fixture()
def probe():
    p = GraphProbe("ps_probe")
    yield p
    p.close()


def _stop(proc: subprocess.Popen) -> str:
    proc.terminate()
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err


def test_ranges_on_the_wire_follow_the_published_poses(probe: GraphProbe) -> None:
    ranges: dict[int, dict[tuple[int, int], Range]] = defaultdict(dict)
    poses: dict[int, dict[int, np.ndarray]] = defaultdict(dict)
    node = probe.node
    q = rc.SENSOR_QOS
    for i in range(ROBOTS):
        t = rc.robot_topics(rc.robot_name(i))
        for k, topic in enumerate(t.ps):
            node.create_subscription(Range, topic, lambda m, i=i, k=k: ranges[rc.stamp_to_ns(m.header.stamp)]
                                     .__setitem__((i, k), m), q)
        node.create_subscription(PoseStamped, t.pose, lambda m, i=i: poses[rc.stamp_to_ns(m.header.stamp)]
                                 .__setitem__(i, rc.pose_to_array(m)), q)
    cmd = [node.create_publisher(Twist, rc.robot_topics(rc.robot_name(i)).cmd_vel, rc.COMMAND_QOS)
           for i in range(ROBOTS)]
    proc = _sim([])
    try:
        end = time.monotonic() + 90.0
        touching: set[int] = set()
        while time.monotonic() < end and len(touching) < ROBOTS:
            for pub in cmd:
                pub.publish(rc.twist_message(0.25, 0.0))        # straight ahead, into a wall
            probe.spin_for(0.1)
            assert proc.poll() is None, f"sim_node exited: {proc.stderr.read()}"
            for stamp in list(ranges)[-3:]:
                for (i, k), m in ranges[stamp].items():
                    if k in (0, 7) and m.range < PS_MAX_RANGE:
                        touching.add(i)
        assert len(touching) == ROBOTS, f"only robots {sorted(touching)} reached an obstacle in 90 s"
        complete = [s for s in ranges if len(ranges[s]) == 8 * ROBOTS and len(poses.get(s, {})) == ROBOTS]
        assert len(complete) >= 20, f"only {len(complete)} complete steps received"
        hits = 0
        for s in complete:
            xy = np.array([poses[s][i] for i in range(ROBOTS)])
            expected = proximity_ranges(xy, None, None, 3.0, 0.05)
            got = np.array([[ranges[s][(i, k)].range for k in range(8)] for i in range(ROBOTS)])
            np.testing.assert_allclose(got, expected, atol=1e-6, err_msg=f"stamp {s}")
            hits += int((got < PS_MAX_RANGE).sum())
            for (i, k), m in ranges[s].items():
                assert m.header.frame_id == rc.proximity_frame(rc.robot_name(i), k)
                assert m.radiation_type == Range.INFRARED
                assert (m.min_range, m.max_range) == (np.float32(PS_MIN_RANGE), np.float32(PS_MAX_RANGE))
                assert m.field_of_view == pytest.approx(math.radians(15.0))
        assert hits >= ROBOTS
    finally:
        err = _stop(proc)
    assert "Traceback" not in err, err


def test_proximity_false_publishes_no_ranges(probe: GraphProbe) -> None:
    seen: list[PoseStamped] = []
    probe.node.create_subscription(PoseStamped, "/epuck_0/pose", seen.append, rc.SENSOR_QOS)
    proc = _sim(["-p", "proximity:=false"])
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and len(seen) < 5:
            probe.spin_for(0.1)
        assert len(seen) >= 5, "no poses from the simulator within 60 s"
        assert probe.node.count_publishers("/epuck_0/pose") == 1
        assert probe.node.count_publishers("/epuck_0/ps0") == 0
    finally:
        _stop(proc)


def test_the_recorder_records_ranges_when_asked(tmp_path, probe: GraphProbe) -> None:
    """-p proximity:=true adds ps0..ps7 to the recorder's default set; an independent reader
    (rosbags) decodes them as sensor_msgs/Range; without it they stay out of the bag."""
    import signal

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bags = {"with": tmp_path / "with_ps", "without": tmp_path / "without_ps"}
    recorders = [subprocess.Popen([sys.executable, "-m", "irl_trainer.recorder_node", "--ros-args",
                                   "-r", f"__node:=recorder_{name}", "-p", f"output_path:={bag}",
                                   "-p", f"num_robots:={ROBOTS}", "-p", "autostart:=true",
                                   "-p", f"proximity:={'true' if name == 'with' else 'false'}"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                 for name, bag in bags.items()]
    proc = _sim([])
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and probe.node.count_subscribers("/epuck_0/ps7") < 1:
            probe.spin_for(0.1)
        assert probe.node.count_subscribers("/epuck_0/ps7") == 1, "the recorder did not subscribe ps7"
        probe.spin_for(3.0)                         # a few dozen steps
    finally:
        _stop(proc)
        for r in recorders:
            r.send_signal(signal.SIGINT)
        for r in recorders:
            try:
                r.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                r.kill()
                r.communicate()
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bags["with"]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert all(f"/epuck_{i}/ps{k}" in conns for i in range(ROBOTS) for k in range(8))
        assert conns["/epuck_1/ps3"].msgtype == "sensor_msgs/msg/Range"
        ranges = [store.deserialize_cdr(data, c.msgtype) for c, _t, data in
                  reader.messages(connections=[conns["/epuck_1/ps3"]])]
    assert len(ranges) >= 10
    assert all(r.header.frame_id == "epuck_1/ps3" and 0.0 <= r.range <= NO_ECHO_RANGE + 1e-6 for r in ranges)
    with Reader(bags["without"]) as reader:
        assert not [c for c in reader.connections if "/ps" in c.topic]
        assert any(c.topic == "/epuck_1/ls3" for c in reader.connections)
