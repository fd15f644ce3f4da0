"""E-puck and arena constants shared by the simulator, the ROS nodes and the learners.

Units follow REP-103: metres, radians, seconds; x forward, y left, z up. The values are the
defaults of DESIGN.md sections 2-3; anything a user may want to change is also a field of
:class:`epuck_sim.config.SimConfig`.
"""
from __future__ import annotations

import math

import numpy as np

# --- arena ---------------------------------------------------------------------------------
ARENA_SIZE: float = 3.0
"""Side of the square arena (m); walls at x, y = +-ARENA_SIZE / 2."""

# --- E-puck geometry -----------------------------------------------------------------------
ROBOT_RADIUS: float = 0.037
"""Body radius (m)."""
WHEEL_RADIUS: float = 0.0205
"""Wheel radius (m)."""
AXLE_LENGTH: float = 0.052
"""Distance between the wheels (m)."""
ROBOT_MASS: float = 0.16
"""Body mass (kg), close to a real E-puck."""
SENSOR_RADIUS: float = 0.034
"""Distance of the light/IR sensors from the robot centre (m), just inside the shell."""

# --- command limits (paper, Section 3) -----------------------------------------------------
V_MAX: float = 0.25
"""Maximum forward speed (m/s); reverse driving is not allowed (v >= 0)."""
OMEGA_MAX: float = 3.14
"""Maximum yaw rate magnitude (rad/s)."""
WHEEL_SPEED_MAX: float = 0.25
"""Wheel surface speed (m/s) that an actor output of 1.0 stands for."""

# --- timing --------------------------------------------------------------------------------
CONTROL_PERIOD: float = 0.064
"""Control period (s): the epuck_ros2 driver's loop period."""
EPISODE_STEPS: int = 800
"""Steps per episode (800 x 64 ms = 51.2 s)."""

# --- light sensors -------------------------------------------------------------------------
NUM_LIGHT_SENSORS: int = 8
SENSOR_HEADINGS_DEG: tuple[float, ...] = (-17.0, -46.0, -90.0, -152.0, 151.0, 90.0, 46.0, 17.0)
"""Sensor directions from the forward axis, counter-clockwise positive: ls0 is front-right,
ls7 front-left."""
SENSOR_HEADINGS: np.ndarray = np.deg2rad(np.asarray(SENSOR_HEADINGS_DEG, dtype=np.float64))
SENSOR_HEADINGS.setflags(write=False)
LS_FRONT_RIGHT: int = 0
LS_FRONT_LEFT: int = 7

RAW_MAX: int = 4095
"""Largest raw light count."""
RAW_DARK: int = 4095
"""Raw light count in the dark: the e-puck reports higher counts for less light."""

# --- tasks (each task's own constants live in its module, epuck_sim.tasks) --------------------
ACTION_DIM: int = 2
NAV_DISTANCE_MAX: float = 3.0
"""Upper end of the raw range of D used by the IRL feature map (m)."""
TWO_PI: float = 2.0 * math.pi
