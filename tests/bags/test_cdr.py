"""Fast CDR codecs agree with rclpy serialization (both directions) and with rosbags."""
import math
import struct

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore

from epuck_sim import ros_contract as rc
from irl_trainer.bags import cdr

STORE = get_typestore(Stores.ROS2_JAZZY)
FRAMES = ["", "a", "epuck_0/ls3", "epuck_12/ls7", "robot_name_long/odom"]


@pytest.mark.parametrize("frame", FRAMES)
def test_illuminance(frame):
    for stamp, value in [(0, 0.0), (1_500_000_123, 4095.0), (10**18, 17.25)]:
        data = cdr.encode_illuminance(stamp, frame, value)
        m = deserialize_message(data, rc.message_class("sensor_msgs/msg/Illuminance"))
        assert (rc.stamp_to_ns(m.header.stamp), m.header.frame_id, m.illuminance) == \
            (stamp, frame, value)
        assert cdr.decode_illuminance(serialize_message(m)) == (stamp, frame, value)
        r = STORE.deserialize_cdr(data, "sensor_msgs/msg/Illuminance")
        assert (r.header.frame_id, r.illuminance) == (frame, value)


@pytest.mark.parametrize("frame", FRAMES)
def test_pose_and_odometry(frame):
    for yaw in (-3.0, 0.0, 1.0, math.pi - 1e-6):
        data = cdr.encode_pose_stamped(64_000_000, frame, 1.25, -0.5, yaw)
        m = deserialize_message(data, rc.message_class("geometry_msgs/msg/PoseStamped"))
        assert m.header.frame_id == frame
        assert rc.pose_to_array(m) == pytest.approx([1.25, -0.5, yaw], abs=1e-12)
        stamp, f, x, y, yaw2 = cdr.decode_pose_stamped(serialize_message(m))
        assert (stamp, f, x, y) == (64_000_000, frame, 1.25, -0.5) and yaw2 == pytest.approx(yaw)
        STORE.deserialize_cdr(data, "geometry_msgs/msg/PoseStamped")
        od = cdr.encode_odometry(5, frame, frame + "/base_link", 1.0, 2.0, yaw, 0.1, -0.3)
        o = deserialize_message(od, rc.message_class("nav_msgs/msg/Odometry"))
        pose, twist = rc.odom_to_arrays(o)
        assert o.child_frame_id == frame + "/base_link"
        assert list(pose) == pytest.approx([1.0, 2.0, yaw]) and list(twist) == pytest.approx([0.1, -0.3])
        assert len(od) == len(serialize_message(o))
        STORE.deserialize_cdr(od, "nav_msgs/msg/Odometry")


def test_small_types():
    Bool, UInt32, String = (rc.message_class(f"std_msgs/msg/{t}") for t in ("Bool", "UInt32", "String"))
    for v in (True, False):
        assert deserialize_message(cdr.encode_bool(v), Bool).data is v
        assert cdr.decode_bool(serialize_message(Bool(data=v))) is v
    assert deserialize_message(cdr.encode_uint32(2**32 - 1), UInt32).data == 2**32 - 1
    assert cdr.decode_uint32(serialize_message(UInt32(data=7))) == 7
    for text in ("", "abc", "abcd", '{"task": "h\u00e9"}'):
        assert deserialize_message(cdr.encode_string(text), String).data == text
        assert cdr.decode_string(serialize_message(String(data=text))) == text
    tw = deserialize_message(cdr.encode_twist(0.2, -1.5), rc.message_class("geometry_msgs/msg/Twist"))
    assert list(rc.twist_to_array(tw)) == [0.2, -1.5]
    f = deserialize_message(cdr.encode_float32(0.5), rc.message_class("std_msgs/msg/Float32"))
    assert f.data == 0.5


def test_decode_rejects_garbage():
    with pytest.raises(cdr.CdrError, match="too short"):
        cdr.decode_illuminance(b"\x00\x01\x00\x00\x01")
    with pytest.raises(cdr.CdrError, match="little-endian"):
        cdr.decode_bool(b"\x00\x00\x00\x00\x01")
    bad = bytearray(cdr.encode_illuminance(0, "abc", 1.0))
    bad[12:16] = (1000).to_bytes(4, "little")      # string length past the end
    with pytest.raises(cdr.CdrError, match="string length"):
        cdr.decode_illuminance(bytes(bad))


def test_node_codecs_match_rclpy():
    """What the nodes publish and decode on the hot path (epuck_sim.cdr) reads back in rclpy."""
    from builtin_interfaces.msg import Time
    from epuck_sim import cdr as fast
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Illuminance
    from std_msgs.msg import Bool, Float32
    assert deserialize_message(fast.encode_clock(5_000_000_123), Clock).clock == Time(sec=5, nanosec=123)
    for frame in ("", "a", "epuck_0/ls3", "epuck_12/ls7", "abcdefgh"):
        m = Illuminance()
        m.header.stamp = Time(sec=3, nanosec=64_000_000)
        m.header.frame_id = frame
        m.illuminance = 1234.5
        data = serialize_message(m)
        built = fast.stamp_prefix(3_064_000_000) + fast.frames_tail(frame) + struct.pack("<2d", 1234.5, 0.0)
        assert built == fast.encode_illuminance(3_064_000_000, frame, 1234.5)
        back = deserialize_message(built, Illuminance)      # padding bytes may differ, values not
        assert (back.header.stamp, back.header.frame_id, back.illuminance) == (m.header.stamp, frame, 1234.5)
        assert fast.decode_illuminance_value(data) == (3_064_000_000, 1234.5)
    tw = rc.message_class("geometry_msgs/msg/Twist")()
    tw.linear.x, tw.angular.z = 0.125, -2.5
    assert fast.decode_twist(serialize_message(tw)) == (0.125, -2.5)
    assert fast.decode_float32(serialize_message(Float32(data=0.5))) == 0.5
    assert deserialize_message(fast.BOOL_TRUE, Bool).data is True
    assert deserialize_message(fast.BOOL_FALSE, Bool).data is False
    with pytest.raises(fast.CdrError):
        fast.decode_twist(b"\x01\x00\x00\x00" + bytes(48))          # big-endian header
    with pytest.raises(fast.CdrError):
        fast.decode_illuminance_value(b"\x00\x01\x00\x00\x01")


def test_batched_light_decoding_matches_one_by_one():
    """decode_illuminance_values (the loader's) gives what decode_illuminance_value gives, for
    messages of several lengths and frame ids in one batch, and raises the same error."""
    from epuck_sim import cdr as fast
    frames = ["", "a", "epuck_0/ls3", "epuck_12/ls7", "abcdefgh", "epuck_3/ls0"]
    msgs = [fast.encode_illuminance(1_000_000_000 * k + 64_000_000 * k, frames[k % len(frames)],
                                    float(k) * 3.5) for k in range(40)]
    stamps, values = fast.decode_illuminance_values(msgs)
    assert [(int(s), float(v)) for s, v in zip(stamps, values)] == [fast.decode_illuminance_value(m) for m in msgs]
    assert fast.decode_illuminance_values([])[0].shape == (0,)
    bad = bytearray(msgs[7])
    bad[12:16] = (1000).to_bytes(4, "little")          # string length past the end
    with pytest.raises(fast.CdrError, match="string length"):
        fast.decode_illuminance_values(msgs[:7] + [bytes(bad)] + msgs[8:])
    with pytest.raises(fast.CdrError, match="little-endian"):
        fast.decode_illuminance_values(msgs[:3] + [b"\x01\x00" + msgs[3][2:]])
