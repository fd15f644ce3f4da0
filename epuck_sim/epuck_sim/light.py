"""Light model of the boxes and the e-puck raw light encoding (DESIGN.md section 3).

Every lit box is a point light. The irradiance at a sensor is

    E = sum_boxes  I * max(0, n . l) / (r^2 + s^2)

with n the sensor's outward normal, l the unit vector from the sensor to the light, r their
distance, I = ``light_intensity`` and s = ``light_softening`` (keeps E finite at r = 0).
Sensor noise is multiplicative (log-normal with relative spread ``light_noise``), so darkness
stays exactly dark. The sensor saturates smoothly: brightness b = E / (1 + E), and the wire
value is the e-puck raw count raw = round(4095 * (1 - b)) = round(4095 / (1 + E)), where
4095 = dark. Observations use b = (4095 - raw) / 4095, i.e. exactly what a ROS subscriber
recovers from the published raw counts. Calibration numbers are in docs/simulator.md.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import RAW_DARK, RAW_MAX, SENSOR_HEADINGS, SENSOR_RADIUS

__all__ = ["RAW_DARK", "RAW_MAX", "LightModel", "raw_to_brightness", "brightness_to_raw",
           "irradiance_to_raw", "sensor_frames", "box_contributions"]

_SENSOR_COS = np.cos(SENSOR_HEADINGS)
_SENSOR_SIN = np.sin(SENSOR_HEADINGS)


def raw_to_brightness(raw: np.ndarray | float) -> np.ndarray:
    """Raw e-puck counts (0..4095, higher = darker) -> brightness in [0, 1] (float64).

    Values outside 0..4095 are clipped; NaN maps to 0 (dark) so bad readings cannot poison
    a reward or feature.
    """
    r = np.asarray(raw, dtype=np.float64)
    r = np.where(np.isnan(r), float(RAW_DARK), r)
    return (RAW_MAX - np.clip(r, 0.0, RAW_MAX)) / RAW_MAX


def brightness_to_raw(brightness: np.ndarray | float) -> np.ndarray:
    """Brightness in [0, 1] -> raw counts (int32, 4095 = dark); the inverse of
    :func:`raw_to_brightness` up to the rounding to whole counts."""
    b = np.asarray(brightness, dtype=np.float64)
    b = np.where(np.isnan(b), 0.0, b)
    return np.rint(RAW_MAX * (1.0 - np.clip(b, 0.0, 1.0))).astype(np.int32)


def irradiance_to_raw(irradiance: np.ndarray) -> np.ndarray:
    """Irradiance E >= 0 -> raw counts round(4095 / (1 + E)) as int32 (saturating sensor)."""
    e = np.maximum(np.asarray(irradiance, dtype=np.float64), 0.0)
    return np.rint(RAW_MAX / (1.0 + e)).astype(np.int32)


def sensor_frames(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sensor positions and outward normals for poses (..., 3) = (x, y, yaw).

    Returns (sx, sy, nx, ny), each of shape (..., 8), sensor order ls0..ls7.
    """
    x = poses[..., 0:1]
    y = poses[..., 1:2]
    yaw = poses[..., 2:3]
    c, s = np.cos(yaw), np.sin(yaw)
    # rotate the body-frame sensor directions by yaw
    nx = c * _SENSOR_COS - s * _SENSOR_SIN
    ny = s * _SENSOR_COS + c * _SENSOR_SIN
    return x + SENSOR_RADIUS * nx, y + SENSOR_RADIUS * ny, nx, ny


def box_contributions(poses: np.ndarray, boxes: np.ndarray, lit: np.ndarray,
                      intensity: float, softening: float) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free irradiance of each box at each sensor.

    poses (M, N, 3), boxes (M, B, 2), lit (M, B) bool -> (contrib (M, N, 8, B), dist2 (M, N, 8, B))
    where dist2 is the squared sensor-to-box distance (m^2).
    """
    sx, sy, nx, ny = sensor_frames(poses)
    bx = boxes[:, None, None, :, 0]
    by = boxes[:, None, None, :, 1]
    dx = bx - sx[..., None]
    dy = by - sy[..., None]
    d2 = dx * dx + dy * dy
    dot = dx * nx[..., None] + dy * ny[..., None]          # = r * cos(angle)
    np.maximum(dot, 0.0, out=dot)
    # I * cos / (r^2 + s^2) with cos = dot / r; r > 0 guarded by the tiny epsilon
    contrib = dot * (intensity * lit[:, None, None, :]) / (np.sqrt(d2 + 1e-18) * (d2 + softening * softening))
    return contrib, d2


@dataclass(frozen=True)
class LightModel:
    """The calibrated light model: intensity, softening and relative noise of SimConfig."""

    intensity: float
    softening: float
    noise: float

    def irradiance(self, contrib: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """Total irradiance per sensor (M, N, 8) from per-box contributions, with noise if rng."""
        e = contrib.sum(axis=-1)
        if rng is not None and self.noise > 0.0:
            e = e * np.exp(self.noise * rng.standard_normal(e.shape))
        return e

    def measure(self, poses: np.ndarray, boxes: np.ndarray, lit: np.ndarray,
                rng: np.random.Generator | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Raw counts (M, N, 8) int32, per-box contributions and squared distances."""
        contrib, d2 = box_contributions(poses, boxes, lit, self.intensity, self.softening)
        return irradiance_to_raw(self.irradiance(contrib, rng)), contrib, d2
