"""Fast CDR (XCDR1, little endian) codecs for the fixed-layout contract messages.

rclpy's serialize_message / deserialize_message and its Python <-> C message conversion
cost 20-40 us per message here. That dominated writing and loading bags of long simulated
rollouts (11 messages per robot-step) and the per-step CPU of the lockstep graph's nodes,
which therefore publish pre-serialized bytes (``Publisher.publish(bytes)``) and take
``raw=True`` subscriptions decoded here. These struct-based codecs cover exactly the
contract's fixed types and produce or read the standard wire layout (tests check them
against rclpy and rosbags both ways), so standard tools and a real robot driver
interoperate. Padding bytes are written as zeros; readers ignore padding. Decoders accept
only little-endian plain CDR and raise :class:`CdrError` otherwise (a node then falls back
to rclpy's deserializer). No ROS import: the simulator package and the bag package
(``irl_trainer.bags.cdr`` re-exports this module) share it.
"""
from __future__ import annotations

import functools
import struct
from typing import TYPE_CHECKING, Any, Sequence

from .quaternion import quaternion_to_yaw, yaw_to_quaternion

if TYPE_CHECKING:
    import numpy as np

HEADER_LE = b"\x00\x01\x00\x00"      # CDR little endian, no options

__all__ = ["HEADER_LE", "CdrError", "encode_illuminance", "encode_pose_stamped",
           "encode_odometry", "encode_bool", "encode_twist", "encode_uint32", "encode_clock",
           "stamp_prefix", "frames_tail", "encode_float32", "encode_string", "decode_illuminance", "decode_illuminance_value", "decode_illuminance_values",
           "decode_pose_stamped", "decode_twist", "decode_float32", "decode_bool", "decode_uint32",
           "decode_string", "BOOL_TRUE", "BOOL_FALSE", "range_tail", "encode_range", "decode_range",
           "Transform", "encode_tf_message", "decode_tf_message"]

_TIME = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_F64X2 = struct.Struct("<2d")
_F64X7 = struct.Struct("<7d")
_F64X6 = struct.Struct("<6d")
_F32 = struct.Struct("<f")
_F32X2 = struct.Struct("<2f")
_F32X3 = struct.Struct("<3f")
_F32X5 = struct.Struct("<5f")
_F64 = struct.Struct("<d")
_TIME_LEN = struct.Struct("<iII")     # header.stamp and the frame id's length
_ZERO_COV = bytes(36 * 8)


class CdrError(ValueError):
    """Raised when bytes are not a valid CDR encoding of the expected type."""


def _pad(n: int, align: int) -> int:
    return (-n) % align


def _string(buf: bytearray, text: str) -> None:
    """Append a CDR string at the current end of buf (offsets relative to the body)."""
    data = text.encode() + b"\x00"
    buf += bytes(_pad(len(buf), 4))
    buf += _U32.pack(len(data))
    buf += data


def _align8(buf: bytearray) -> None:
    buf += bytes(_pad(len(buf), 8))


def _finish(body: bytearray) -> bytes:
    return HEADER_LE + bytes(body)


@functools.lru_cache(maxsize=4096)
def _frames_tail(*frames: str) -> bytes:
    """Bytes after a header's stamp: the frame strings, padded so that float64s follow."""
    body = bytearray(8)                # stand-in for the stamp, so offsets are right
    for f in frames:
        _string(body, f)
    _align8(body)
    return bytes(body[8:])


def encode_illuminance(stamp_ns: int, frame_id: str, value: float, variance: float = 0.0) -> bytes:
    """sensor_msgs/msg/Illuminance."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return HEADER_LE + _TIME.pack(sec, nsec) + _frames_tail(frame_id) + _F64X2.pack(value, variance)


def encode_pose_stamped(stamp_ns: int, frame_id: str, x: float, y: float, yaw: float) -> bytes:
    """geometry_msgs/msg/PoseStamped of a planar pose."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return (HEADER_LE + _TIME.pack(sec, nsec) + _frames_tail(frame_id)
            + _F64X7.pack(x, y, 0.0, *yaw_to_quaternion(yaw)))


def encode_odometry(stamp_ns: int, frame_id: str, child_frame_id: str, x: float, y: float,
                    yaw: float, v: float, w: float) -> bytes:
    """nav_msgs/msg/Odometry of a planar pose and twist, zero covariances."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return (HEADER_LE + _TIME.pack(sec, nsec) + _frames_tail(frame_id, child_frame_id)
            + _F64X7.pack(x, y, 0.0, *yaw_to_quaternion(yaw)) + _ZERO_COV
            + _F64X6.pack(v, 0.0, 0.0, 0.0, 0.0, w) + _ZERO_COV)


def encode_bool(value: bool) -> bytes:
    """std_msgs/msg/Bool (padded to 4 bytes like the DDS serializer)."""
    return HEADER_LE + (b"\x01" if value else b"\x00") + b"\x00\x00\x00"


def encode_twist(v: float, w: float) -> bytes:
    """geometry_msgs/msg/Twist with linear.x = v, angular.z = w."""
    return HEADER_LE + _F64X6.pack(v, 0.0, 0.0, 0.0, 0.0, w)


def encode_uint32(value: int) -> bytes:
    """std_msgs/msg/UInt32."""
    return HEADER_LE + _U32.pack(int(value))


def encode_clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock (also builtin_interfaces/msg/Time)."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return HEADER_LE + _TIME.pack(sec, nsec)


def stamp_prefix(stamp_ns: int) -> bytes:
    """CDR header + header.stamp: the first 12 bytes of every stamped message of one step,
    to which ``frames_tail(frame)`` and the payload are appended (what encode_* do)."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return HEADER_LE + _TIME.pack(sec, nsec)


def frames_tail(*frames: str) -> bytes:
    """The frame-id strings after a header's stamp, padded so that float64s follow."""
    return _frames_tail(*frames)


@functools.lru_cache(maxsize=4096)
def range_tail(frame_id: str, radiation_type: int, field_of_view: float, min_range: float,
               max_range: float) -> bytes:
    """The constant middle of a sensor_msgs/msg/Range after its stamp: frame id,
    radiation type, padding, field of view, min and max range; ``range`` and ``variance``
    (``struct.pack("<2f", ...)``) follow."""
    body = bytearray(8)                # stand-in for the stamp, so offsets are right
    _string(body, frame_id)
    body += bytes([int(radiation_type) & 0xFF])
    body += bytes(_pad(len(body), 4))
    body += _F32X3.pack(field_of_view, min_range, max_range)
    return bytes(body[8:])


def encode_range(stamp_ns: int, frame_id: str, radiation_type: int, field_of_view: float,
                 min_range: float, max_range: float, value: float, variance: float = 0.0) -> bytes:
    """sensor_msgs/msg/Range (Jazzy: with ``variance``)."""
    return (stamp_prefix(stamp_ns) + range_tail(frame_id, radiation_type, field_of_view, min_range, max_range)
            + _F32X2.pack(value, variance))


Transform = tuple[int, str, str, tuple[float, float, float, float, float, float, float]]
"""A geometry_msgs/msg/TransformStamped as (stamp_ns, frame_id, child_frame_id,
(x, y, z, qx, qy, qz, qw))."""


@functools.lru_cache(maxsize=4096)
def _transform_frames(phase: int, frame_id: str, child_frame_id: str) -> bytes:
    """The two frame strings of a TransformStamped after its stamp, padded so that float64s
    follow, for a stamp that ends at body offset ``phase`` (mod 8)."""
    body = bytearray(phase)
    _string(body, frame_id)
    _string(body, child_frame_id)
    _align8(body)
    return bytes(body[phase:])


def encode_tf_message(transforms: "list[Transform] | tuple[Transform, ...]") -> bytes:
    """tf2_msgs/msg/TFMessage: a sequence of geometry_msgs/msg/TransformStamped."""
    body = bytearray(_U32.pack(len(transforms)))
    for stamp_ns, frame_id, child, xyzq in transforms:
        body += _TIME.pack(*divmod(int(stamp_ns), 1_000_000_000))
        body += _transform_frames(len(body) % 8, frame_id, child)
        body += _F64X7.pack(*xyzq)
    return _finish(body)


def encode_float32(value: float) -> bytes:
    """std_msgs/msg/Float32."""
    return HEADER_LE + _F32.pack(value)


def encode_string(text: str) -> bytes:
    """std_msgs/msg/String."""
    body = bytearray()
    _string(body, text)
    return _finish(body)


# --------------------------------------------------------------------------- decoding

def _check(data: bytes, minimum: int, what: str) -> memoryview:
    if len(data) < 4 + minimum:
        raise CdrError(f"{what}: {len(data)} bytes is too short")
    if data[:2] != b"\x00\x01":
        raise CdrError(f"{what}: not little-endian CDR (header {bytes(data[:4]).hex()})")
    return memoryview(data)[4:]


def _read_string(body: memoryview, off: int, what: str) -> tuple[str, int]:
    off += _pad(off, 4)
    if off + 4 > len(body):
        raise CdrError(f"{what}: truncated string length")
    (n,) = _U32.unpack_from(body, off)
    off += 4
    if n < 1 or off + n > len(body):
        raise CdrError(f"{what}: bad string length {n}")
    return bytes(body[off:off + n - 1]).decode(errors="replace"), off + n


def _read_header(body: memoryview, what: str) -> tuple[int, str, int]:
    sec, nsec = _TIME.unpack_from(body, 0)
    frame, off = _read_string(body, 8, what)
    return sec * 1_000_000_000 + nsec, frame, off


def decode_illuminance(data: bytes) -> tuple[int, str, float]:
    """(stamp_ns, frame_id, illuminance) of a sensor_msgs/msg/Illuminance."""
    body = _check(data, 13, "Illuminance")
    stamp, frame, off = _read_header(body, "Illuminance")
    off += _pad(off, 8)
    if off + 16 > len(body):
        raise CdrError("Illuminance: truncated")
    return stamp, frame, _F64X2.unpack_from(body, off)[0]


def decode_illuminance_value(data: bytes) -> tuple[int, float]:
    """(stamp_ns, illuminance) of a sensor_msgs/msg/Illuminance, skipping the frame id."""
    if len(data) < 4 + 13 or data[:2] != b"\x00\x01":
        return decode_illuminance(data)[::2]          # raises the precise CdrError
    sec, nsec, n = _TIME_LEN.unpack_from(data, 4)
    off = 16 + n                                       # offsets in data; the body starts at 4
    off += (-(off - 4)) % 8
    if n < 1 or off + 16 > len(data):
        raise CdrError(f"Illuminance: bad string length {n} or truncated")
    return sec * 1_000_000_000 + nsec, _F64.unpack_from(data, off)[0]


def decode_illuminance_values(messages: Sequence[bytes]) -> tuple["np.ndarray", "np.ndarray"]:
    """decode_illuminance_value of many messages at once: (stamps_ns int64, values float64).

    Messages of one length and one frame-id length share their layout, so each such group is
    read with a few numpy views instead of one struct call per message (a bag's light topics
    are about 90 % of its messages). A message that does not fit its group's layout (not
    little-endian, a bad string length, too short) goes through decode_illuminance_value,
    which raises the precise CdrError."""
    import numpy as np
    count = len(messages)
    stamps = np.empty(count, dtype=np.int64)
    values = np.empty(count, dtype=np.float64)
    lengths = np.fromiter(map(len, messages), dtype=np.int64, count=count)
    for length in np.unique(lengths):
        idx = np.nonzero(lengths == length)[0]
        if length < 4 + 13 + 16:
            _decode_each(messages, idx, stamps, values)
            continue
        buf = np.frombuffer(b"".join([messages[i] for i in idx]), dtype=np.uint8).reshape(len(idx), length)
        little = (buf[:, 0] == 0) & (buf[:, 1] == 1)
        name_len = np.ascontiguousarray(buf[:, 12:16]).view("<u4")[:, 0]
        _decode_each(messages, idx[~little], stamps, values)
        for n in np.unique(name_len[little]):
            rows = np.nonzero(little & (name_len == n))[0]
            off = 16 + int(n)
            off += (-(off - 4)) % 8
            if n < 1 or off + 16 > length:
                _decode_each(messages, idx[rows], stamps, values)
                continue
            block = buf[rows]
            sec = np.ascontiguousarray(block[:, 4:8]).view("<i4")[:, 0].astype(np.int64)
            nsec = np.ascontiguousarray(block[:, 8:12]).view("<u4")[:, 0].astype(np.int64)
            stamps[idx[rows]] = sec * 1_000_000_000 + nsec
            values[idx[rows]] = np.ascontiguousarray(block[:, off:off + 8]).view("<f8")[:, 0]
    return stamps, values


def _decode_each(messages: Sequence[bytes], idx: Any, stamps: Any, values: Any) -> None:
    for i in idx:
        stamps[i], values[i] = decode_illuminance_value(messages[i])


def decode_pose_stamped(data: bytes) -> tuple[int, str, float, float, float]:
    """(stamp_ns, frame_id, x, y, yaw) of a geometry_msgs/msg/PoseStamped."""
    body = _check(data, 13, "PoseStamped")
    stamp, frame, off = _read_header(body, "PoseStamped")
    off += _pad(off, 8)
    if off + 56 > len(body):
        raise CdrError("PoseStamped: truncated")
    x, y, _z, qx, qy, qz, qw = _F64X7.unpack_from(body, off)
    yaw = quaternion_to_yaw(qx, qy, qz, qw)
    return stamp, frame, x, y, yaw


def decode_range(data: bytes) -> tuple[int, str, int, float, float, float, float, float]:
    """(stamp_ns, frame_id, radiation_type, field_of_view, min_range, max_range, range,
    variance) of a sensor_msgs/msg/Range."""
    body = _check(data, 13, "Range")
    stamp, frame, off = _read_header(body, "Range")
    if off + 1 > len(body):
        raise CdrError("Range: truncated")
    radiation = body[off]
    off += 1
    off += _pad(off, 4)
    if off + 20 > len(body):
        raise CdrError("Range: truncated")
    return (stamp, frame, radiation, *_F32X5.unpack_from(body, off))


def decode_tf_message(data: bytes) -> list[Transform]:
    """The transforms of a tf2_msgs/msg/TFMessage."""
    body = _check(data, 4, "TFMessage")
    (count,) = _U32.unpack_from(body, 0)
    if count > len(body) // 72:                  # a transform takes at least 72 bytes
        raise CdrError(f"TFMessage: {count} transforms cannot fit in {len(body)} bytes")
    out: list[Transform] = []
    off = 4
    for _ in range(count):
        if off + 8 > len(body):
            raise CdrError("TFMessage: truncated stamp")
        sec, nsec = _TIME.unpack_from(body, off)
        frame, off = _read_string(body, off + 8, "TFMessage")
        child, off = _read_string(body, off, "TFMessage")
        off += _pad(off, 8)
        if off + 56 > len(body):
            raise CdrError("TFMessage: truncated transform")
        out.append((sec * 1_000_000_000 + nsec, frame, child, _F64X7.unpack_from(body, off)))
        off += 56
    return out


def decode_twist(data: bytes) -> tuple[float, float]:
    """(linear.x, angular.z) of a geometry_msgs/msg/Twist."""
    _check(data, 48, "Twist")
    v, _, _, _, _, w = _F64X6.unpack_from(data, 4)
    return v, w


def decode_float32(data: bytes) -> float:
    """Value of a std_msgs/msg/Float32."""
    _check(data, 4, "Float32")
    return _F32.unpack_from(data, 4)[0]


def decode_bool(data: bytes) -> bool:
    """Value of a std_msgs/msg/Bool."""
    body = _check(data, 1, "Bool")
    return body[0] != 0


def decode_uint32(data: bytes) -> int:
    """Value of a std_msgs/msg/UInt32."""
    body = _check(data, 4, "UInt32")
    return _U32.unpack_from(body, 0)[0]


def decode_string(data: bytes) -> str:
    """Value of a std_msgs/msg/String."""
    body = _check(data, 5, "String")
    return _read_string(body, 0, "String")[0]


BOOL_TRUE = encode_bool(True)
BOOL_FALSE = encode_bool(False)
