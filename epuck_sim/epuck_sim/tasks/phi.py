"""phi (Eq. 6): the linear map of a raw sensor value onto [0, 1] that the IRL features use.

For the light sensors the raw e-puck count is *higher = darker*, so the value that should map
to 1 (brightest) is raw 0: Eq. 6 with Max_Value = 0 and Min_Value = 4095 gives
phi(raw) = (4095 - raw) / 4095, the brightness of DESIGN.md s.3. D uses [0, 3] m and theta
[-pi, pi] rad with the usual orientation. Values outside the range are clipped.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import NAV_DISTANCE_MAX, RAW_DARK

MAX_DISTANCE: float = NAV_DISTANCE_MAX
"""m, the range of D."""


def phi(s: np.ndarray, min_value: float, max_value: float,
        min_output: float = 0.0, max_output: float = 1.0) -> np.ndarray:
    """Eq. 6: linear map with max_value -> max_output, min_value -> min_output, clipped."""
    if max_value == min_value:
        raise ValueError("phi needs max_value != min_value")
    s = np.asarray(s, dtype=np.float64)
    out = (max_output - min_output) / (max_value - min_value) * (s - max_value) + max_output
    return np.clip(out, min_output, max_output)


def light_phi(raw: np.ndarray) -> np.ndarray:
    """Raw light count (0..4095, higher = darker) -> brightness in [0, 1] via Eq. 6."""
    return phi(raw, min_value=float(RAW_DARK), max_value=0.0)


def distance_phi(distance: np.ndarray) -> np.ndarray:
    """Distance to P in metres (0..3) -> [0, 1]."""
    return phi(distance, min_value=0.0, max_value=MAX_DISTANCE)


def angle_phi(theta: np.ndarray) -> np.ndarray:
    """Heading error in radians (-pi..pi) -> [0, 1]."""
    return phi(theta, min_value=-math.pi, max_value=math.pi)
