"""Planar rotations as ROS quaternions: the one conversion between yaw and (x, y, z, w).

The arena is 2D, so every orientation the project writes or reads (poses, odometry, /tf) is
a rotation about z. Kept in one leaf module so the message builders (ros_contract), the
serializer (cdr) and the simulator node agree to the last bit.
"""
from __future__ import annotations

import math

__all__ = ["yaw_to_quaternion", "quaternion_to_yaw"]


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by `yaw` (rad) about z."""
    half = 0.5 * yaw
    return 0.0, 0.0, math.sin(half), math.cos(half)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z, in [-pi, pi]) of a quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
