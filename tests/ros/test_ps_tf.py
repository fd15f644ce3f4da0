"""The simulator's proximity topics /<ns>/ps0..ps7 (sensor_msgs/Range) and its /tf, /tf_static
(tf2_msgs/TFMessage) on the live graph.

The wire bytes are checked against rclpy's own serializer; a real sim_node process is driven
into the walls and every Range it publishes is compared with epuck_sim.proximity evaluated on
the poses it published for the same stamp (the geometry itself is checked against pymunk in
tests/sim/test_proximity.py); its /tf is compared with its odom and its arena poses, its
/tf_static frames with the rays the ranges are measured along. tf2_msgs comes from
scripts/build_tf2_msgs.py (no wheel exists): without it the tf tests fail.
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

from ros_graph_helpers import stop_process  # also puts the launcher's folder on sys.path
from graph_tools import GraphProbe

from epuck_sim import cdr
from epuck_sim import ros_contract as rc
from epuck_sim.constants import SENSOR_RADIUS
from epuck_sim.proximity import (NO_ECHO_RANGE, PS_FIELD_OF_VIEW, PS_MAX_RANGE, PS_MIN_RANGE, proximity_ranges,
                                 sensor_rays)
from epuck_sim.sim_node import TF_QOS, TF_STATIC_QOS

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
        err = stop_process(proc)
    assert "Traceback" not in err, err


def test_proximity_false_publishes_no_ranges(probe: GraphProbe) -> None:
    """proximity:=false and tf:=false: no ps topics, no /tf, /tf_static publishers."""
    seen: list[PoseStamped] = []
    probe.node.create_subscription(PoseStamped, "/epuck_0/pose", seen.append, rc.SENSOR_QOS)
    proc = _sim(["-p", "proximity:=false", "-p", "tf:=false"])
    try:
        end = time.monotonic() + 60.0
        while time.monotonic() < end and len(seen) < 5:
            probe.spin_for(0.1)
        assert len(seen) >= 5, "no poses from the simulator within 60 s"
        assert probe.node.count_publishers("/epuck_0/pose") == 1
        assert probe.node.count_publishers("/epuck_0/ps0") == 0
        assert probe.node.count_publishers("/tf") == 0 and probe.node.count_publishers("/tf_static") == 0
    finally:
        stop_process(proc)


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
        stop_process(proc)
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


# ------------------------------------------------------------------------------------ tf

def _transform_stamped(stamp: int, parent: str, child: str, xyzq: tuple[float, ...]):
    from geometry_msgs.msg import TransformStamped

    m = TransformStamped(child_frame_id=child)
    m.header.frame_id = parent
    m.header.stamp = rc.ns_to_stamp(stamp)
    tr, r = m.transform.translation, m.transform.rotation
    tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w = xyzq
    return m


def _xyyaw(t) -> np.ndarray:
    tr, r = t.transform.translation, t.transform.rotation
    return np.array([tr.x, tr.y, rc.quaternion_to_yaw(r.x, r.y, r.z, r.w)])


def test_tf_bytes_equal_rclpy_serialization_and_rosbags() -> None:
    """encode_tf_message writes rclpy's layout (frame strings of several lengths, so every
    padding case): the same bytes but for padding (ours zeros, rclpy's whatever was in its
    buffer), both decoders agree, and rosbags reads ours as tf2_msgs/msg/TFMessage."""
    from rosbags.typesys import Stores, get_typestore
    from tf2_msgs.msg import TFMessage

    store = get_typestore(Stores.ROS2_JAZZY)
    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 5):
        tfs = [(int(rng.integers(0, 10 ** 12)), f"epuck_{i}/odom" + "x" * i, f"epuck_{i}/base_link" + "y" * (n - i),
                tuple(float(v) for v in rng.normal(size=7))) for i in range(n)]
        ours = cdr.encode_tf_message(tfs)
        theirs = serialize_message(TFMessage(transforms=[_transform_stamped(*t) for t in tfs]))
        assert len(ours) == len(theirs), n
        differ = [k for k in range(len(ours)) if ours[k] != theirs[k]]
        assert all(ours[k] == 0 for k in differ), (n, differ)       # only padding may differ
        assert deserialize_message(ours, TFMessage) == deserialize_message(theirs, TFMessage)
        assert cdr.decode_tf_message(theirs) == tfs == cdr.decode_tf_message(ours)
        back = store.deserialize_cdr(ours, "tf2_msgs/msg/TFMessage")
        assert [(t.header.frame_id, t.child_frame_id, t.transform.translation.x) for t in back.transforms] == \
            [(t[1], t[2], t[3][0]) for t in tfs]
    with pytest.raises(cdr.CdrError):
        cdr.decode_tf_message(ours[:-8])
    with pytest.raises(cdr.CdrError):
        cdr.decode_tf_message(cdr.HEADER_LE + b"\xff\xff\x00\x00")


def test_tf_follows_odom_and_the_published_poses(probe: GraphProbe) -> None:
    """/tf holds every robot's odom -> base_link at each step's stamp, equal to its odom pose,
    and moves as the arena pose does (odom is the episode start's frame); a late subscriber
    gets /tf_static: base_link -> ps<i> at the rays' origins, -> ls<i> at the light sensors'."""
    from nav_msgs.msg import Odometry
    from tf2_msgs.msg import TFMessage

    tf: dict[int, dict[int, object]] = defaultdict(dict)
    odom: dict[int, dict[int, Odometry]] = defaultdict(dict)
    poses: dict[int, dict[int, np.ndarray]] = defaultdict(dict)
    node = probe.node
    q = rc.SENSOR_QOS
    names = [rc.robot_name(i) for i in range(ROBOTS)]

    def on_tf(m) -> None:
        for t in m.transforms:
            i = names.index(t.header.frame_id.split("/")[0])
            assert (t.header.frame_id, t.child_frame_id) == (rc.odom_frame(names[i]), rc.base_frame(names[i]))
            tf[rc.stamp_to_ns(t.header.stamp)][i] = t

    node.create_subscription(TFMessage, "/tf", on_tf, TF_QOS)
    wire: list[bytes] = []                       # the same messages as received bytes
    node.create_subscription(TFMessage, "/tf", wire.append, TF_QOS, raw=True)
    for i, name in enumerate(names):
        t = rc.robot_topics(name)
        node.create_subscription(Odometry, t.odom, lambda m, i=i: odom[rc.stamp_to_ns(m.header.stamp)]
                                 .__setitem__(i, m), q)
        node.create_subscription(PoseStamped, t.pose, lambda m, i=i: poses[rc.stamp_to_ns(m.header.stamp)]
                                 .__setitem__(i, rc.pose_to_array(m)), q)
    cmd = [node.create_publisher(Twist, rc.robot_topics(n).cmd_vel, rc.COMMAND_QOS) for n in names]
    proc = _sim([])
    try:
        end = time.monotonic() + 90.0
        while time.monotonic() < end and len(tf) < 40:
            for k, pub in enumerate(cmd):
                pub.publish(rc.twist_message(0.08, 0.5 * (k - 1.5)))      # turning arcs, different per robot
            probe.spin_for(0.1)
            assert proc.poll() is None, f"sim_node exited: {proc.stderr.read()}"
        complete = sorted(s for s in tf if len(tf[s]) == ROBOTS and len(odom.get(s, {})) == ROBOTS
                          and len(poses.get(s, {})) == ROBOTS)
        assert len(complete) >= 20, f"only {len(complete)} complete steps of /tf, odom and pose received"
        first = complete[0]
        moved = 0.0
        for s in complete:
            for i in range(ROBOTS):
                t, o = tf[s][i], odom[s][i].pose.pose
                assert (t.transform.translation.x, t.transform.translation.y, t.transform.rotation.z,
                        t.transform.rotation.w) == (o.position.x, o.position.y, o.orientation.z, o.orientation.w)
                # the motion since `first`, in the odom frame and in the arena frame, is one motion
                a0, a1 = _xyyaw(tf[first][i]), _xyyaw(t)
                p0, p1 = poses[first][i], poses[s][i]
                assert np.linalg.norm(a1[:2] - a0[:2]) == pytest.approx(np.linalg.norm(p1[:2] - p0[:2]), abs=1e-9)
                dyaw_odom, dyaw_arena = a1[2] - a0[2], p1[2] - p0[2]
                assert math.cos(dyaw_odom - dyaw_arena) == pytest.approx(1.0, abs=1e-9)
                moved = max(moved, float(np.linalg.norm(p1[:2] - p0[:2])))
        assert moved > 0.02, f"the robots hardly moved ({moved:.3f} m): the comparison proved nothing"
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.ROS2_JAZZY)
        # what a bag of /tf would hold, read by rosbags (messages the typed subscription also got)
        checked = [d for d in wire if cdr.decode_tf_message(d)[0][0] in complete][-5:]
        assert len(checked) == 5, f"only {len(checked)} of {len(wire)} raw /tf messages match complete steps"
        for data in checked:
            ours = cdr.decode_tf_message(data)
            theirs = store.deserialize_cdr(data, "tf2_msgs/msg/TFMessage").transforms
            assert len(ours) == len(theirs) == ROBOTS
            for (stamp, parent, child, xyzq), t in zip(ours, theirs):
                assert (stamp, parent, child) == (t.header.stamp.sec * 10 ** 9 + t.header.stamp.nanosec,
                                                  t.header.frame_id, t.child_frame_id)
                assert xyzq[0] == t.transform.translation.x and xyzq[6] == t.transform.rotation.w
                assert tf[stamp][names.index(parent.split("/")[0])].child_frame_id == child

        static: list = []
        late = probe.node.create_subscription(TFMessage, "/tf_static", static.append, TF_STATIC_QOS)
        end = time.monotonic() + 30.0
        while time.monotonic() < end and not static:
            probe.spin_for(0.1)
        assert static, "no latched /tf_static within 30 s of subscribing"
        probe.node.destroy_subscription(late)
        frames = {t.child_frame_id: t for t in static[0].transforms}
        assert len(frames) == len(static[0].transforms) == 16 * ROBOTS
        xy = np.array([poses[first][i] for i in range(ROBOTS)])
        for radius, frame in ((None, rc.proximity_frame), (SENSOR_RADIUS, rc.light_frame)):
            origins, dirs = sensor_rays(xy) if radius is None else sensor_rays(xy, radius=radius)
            for i, name in enumerate(names):
                for k in range(8):
                    t = frames[frame(name, k)]
                    assert t.header.frame_id == rc.base_frame(name)
                    sx, sy, syaw = _xyyaw(t)
                    x, y, yaw = xy[i]
                    c, s_ = math.cos(yaw), math.sin(yaw)
                    # base_link pose (arena) composed with the static transform = the ray's origin and heading
                    np.testing.assert_allclose([x + c * sx - s_ * sy, y + s_ * sx + c * sy], origins[i, k], atol=1e-12)
                    np.testing.assert_allclose([math.cos(yaw + syaw), math.sin(yaw + syaw)], dirs[i, k], atol=1e-12)
    finally:
        err = stop_process(proc)
    assert "Traceback" not in err, err
