"""visualization_msgs/MarkerArray of the arena for RViz and Foxglove (topic /arena).

Every array starts with a DELETEALL marker and then draws the whole scene (walls, lit boxes,
the goal area, robots with a heading arrow), so the latched (transient-local) last message is
complete on its own for a viewer that connects late.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

WALL_THICKNESS = 0.02
WALL_HEIGHT = 0.05
ROBOT_HEIGHT = 0.05


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def _marker(ns: str, mid: int, mtype: int, frame: str, stamp: Time) -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.header.stamp = stamp
    m.ns = ns
    m.id = mid
    m.type = mtype
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.lifetime = Duration(sec=0, nanosec=0)
    return m


def arena_markers(frame: str, stamp: Time, arena_size: float, boxes: np.ndarray, box_lit: np.ndarray,
                  box_size: float, goal_center: Sequence[float] | None, goal_radius: float,
                  poses: np.ndarray, robot_names: Sequence[str], robot_radius: float) -> MarkerArray:
    """The full scene: boxes (B, 2) with lit mask (B,), goal (or None), robot poses (N, 3)."""
    out = MarkerArray()
    clear = Marker()
    clear.header.frame_id = frame
    clear.header.stamp = stamp
    clear.action = Marker.DELETEALL
    out.markers.append(clear)

    half = 0.5 * arena_size
    for i, (cx, cy, sx, sy) in enumerate([(half, 0.0, WALL_THICKNESS, arena_size),
                                          (-half, 0.0, WALL_THICKNESS, arena_size),
                                          (0.0, half, arena_size, WALL_THICKNESS),
                                          (0.0, -half, arena_size, WALL_THICKNESS)]):
        m = _marker("walls", i, Marker.CUBE, frame, stamp)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(cx), float(cy), WALL_HEIGHT / 2
        m.scale.x, m.scale.y, m.scale.z = float(sx), float(sy), WALL_HEIGHT
        m.color = _color(0.5, 0.5, 0.5)
        out.markers.append(m)

    for i, (b, lit) in enumerate(zip(np.asarray(boxes).reshape(-1, 2), np.asarray(box_lit).reshape(-1))):
        if not lit:
            continue
        m = _marker("boxes", i, Marker.CUBE, frame, stamp)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(b[0]), float(b[1]), box_size / 2
        m.scale.x = m.scale.y = m.scale.z = float(box_size)
        m.color = _color(1.0, 0.85, 0.1)
        out.markers.append(m)

    if goal_center is not None:
        m = _marker("goal", 0, Marker.CYLINDER, frame, stamp)
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(goal_center[0]), float(goal_center[1]), 0.002
        m.scale.x = m.scale.y = 2.0 * float(goal_radius)
        m.scale.z = 0.004
        m.color = _color(0.1, 0.8, 0.2, 0.4)
        out.markers.append(m)

    for i, (pose, name) in enumerate(zip(np.asarray(poses).reshape(-1, 3), robot_names)):
        x, y, yaw = (float(v) for v in pose)
        body = _marker("robots", i, Marker.CYLINDER, frame, stamp)
        body.pose.position.x, body.pose.position.y, body.pose.position.z = x, y, ROBOT_HEIGHT / 2
        body.scale.x = body.scale.y = 2.0 * robot_radius
        body.scale.z = ROBOT_HEIGHT
        body.color = _color(0.2, 0.4, 1.0)
        body.text = name
        out.markers.append(body)
        arrow = _marker("headings", i, Marker.ARROW, frame, stamp)
        arrow.points = [Point(x=x, y=y, z=ROBOT_HEIGHT),
                        Point(x=x + 2.0 * robot_radius * math.cos(yaw),
                              y=y + 2.0 * robot_radius * math.sin(yaw), z=ROBOT_HEIGHT)]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.01, 0.02, 0.02
        arrow.color = _color(1.0, 0.2, 0.2)
        out.markers.append(arrow)
        label = _marker("names", i, Marker.TEXT_VIEW_FACING, frame, stamp)
        label.pose.position.x, label.pose.position.y, label.pose.position.z = x, y, ROBOT_HEIGHT + 0.05
        label.scale.z = 0.06
        label.color = _color(1.0, 1.0, 1.0)
        label.text = name
        out.markers.append(label)
    return out
