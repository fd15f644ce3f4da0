"""Light model of the boxes and the e-puck raw light encoding (DESIGN.md section 3).

Every lit box is a point light. The irradiance at a sensor is

    E = E_amb + sum_boxes  I * max(0, n . l) / (r^2 + s^2) * g(r),   g(r) = exp(-(r / L)^2)

with n the sensor's outward normal, l the unit vector from the sensor to the light, r their
distance, I = ``light_intensity``, s = ``light_softening`` (keeps E finite at r = 0),
E_amb = ``light_ambient`` (room light, the same at every sensor) and L = ``light_range``
(g = 1 when L = 0: unlimited range). Noise is multiplicative (log-normal with relative
spread ``light_noise``) on E and, when ``light_noise_raw`` > 0, additive Gaussian on the raw
count (the ADC and power-supply noise of the real sensor, in counts). The sensor saturates
smoothly: brightness b = E / (1 + E), and the wire value is the e-puck raw count
raw = round(4095 / (1 + E) + noise_raw), clipped to 0..4095, where 4095 = dark. With the
default ("paper") preset E_amb = 0, L = 0 and noise_raw = 0, so darkness stays exactly dark.
Observations use b = (4095 - raw) / 4095, i.e. exactly what a ROS subscriber recovers from
the published raw counts. Calibration numbers and presets are in docs/simulator.md.

The batched kernel works in float32 on arrays laid out (sensor, box, robot) so that every
numpy operation runs over long contiguous rows; :func:`box_contributions` is the plain
float64 reference of the same formula (used by tests and single-robot tools).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .constants import NUM_LIGHT_SENSORS, RAW_DARK, RAW_MAX, SENSOR_HEADINGS, SENSOR_RADIUS

__all__ = ["RAW_DARK", "RAW_MAX", "LightModel", "LightReading", "raw_to_brightness", "brightness_to_raw",
           "irradiance_to_raw", "irradiance_to_brightness", "sensor_frames", "box_contributions"]

_F32 = np.float32
_COS = np.cos(SENSOR_HEADINGS)
_SIN = np.sin(SENSOR_HEADINGS)
_COS32 = _COS.astype(_F32)[:, None, None]
_SIN32 = _SIN.astype(_F32)[:, None, None]
_RS32 = _F32(SENSOR_RADIUS)
_FRONT = [0, NUM_LIGHT_SENSORS - 1]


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
    :func:`raw_to_brightness` up to the rounding to whole counts. NaN maps to dark."""
    b = np.asarray(brightness, dtype=np.float64)
    b = np.where(np.isnan(b), 0.0, b)
    return np.rint(RAW_MAX * (1.0 - np.clip(b, 0.0, 1.0))).astype(np.int32)


def irradiance_to_brightness(irradiance: np.ndarray | float) -> np.ndarray:
    """The sensor's saturation curve b = E / (1 + E) (before rounding to counts)."""
    e = np.maximum(np.asarray(irradiance, dtype=np.float64), 0.0)
    return e / (1.0 + e)


def irradiance_to_raw(irradiance: np.ndarray | float) -> np.ndarray:
    """Irradiance E >= 0 -> raw counts round(4095 / (1 + E)) as int32 (saturating sensor)."""
    e = np.maximum(np.asarray(irradiance, dtype=np.float64), 0.0)
    return np.rint(RAW_MAX / (1.0 + e)).astype(np.int32)


def sensor_frames(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sensor positions and outward normals for poses (..., 3) = (x, y, yaw).

    Returns (sx, sy, nx, ny), each of shape (..., 8), sensor order ls0..ls7.
    """
    poses = np.asarray(poses, dtype=np.float64)
    x, y, yaw = poses[..., 0:1], poses[..., 1:2], poses[..., 2:3]
    c, s = np.cos(yaw), np.sin(yaw)
    nx = c * _COS - s * _SIN
    ny = s * _COS + c * _SIN
    return x + SENSOR_RADIUS * nx, y + SENSOR_RADIUS * ny, nx, ny


def box_contributions(poses: np.ndarray, boxes: np.ndarray, lit: np.ndarray,
                      intensity: float, softening: float,
                      light_range: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Reference (float64) irradiance of each box at each sensor, noise-free, without ambient.

    poses (M, N, 3), boxes (M, B, 2), lit (M, B) bool -> (contrib (M, N, 8, B), dist2 (M, N, 8, B))
    where dist2 is the squared sensor-to-box distance (m^2); light_range > 0 applies the
    range factor exp(-dist2 / light_range^2).
    """
    sx, sy, nx, ny = sensor_frames(poses)
    dx = boxes[:, None, None, :, 0] - sx[..., None]
    dy = boxes[:, None, None, :, 1] - sy[..., None]
    d2 = dx * dx + dy * dy
    dot = np.maximum(dx * nx[..., None] + dy * ny[..., None], 0.0)      # = r cos(angle)
    contrib = dot * (intensity * lit[:, None, None, :]) / (np.sqrt(d2 + 1e-18) * (d2 + softening * softening))
    if light_range > 0.0:
        contrib = contrib * np.exp(-d2 / (light_range * light_range))
    return contrib, d2


@dataclass
class LightReading:
    """One batched light measurement.

    raw (M, N, 8) int32 counts; irradiance (M, N, 8) noisy E (ambient included, before the
    additive raw-count noise); front_contrib and front_dist2 (M, N, 2, B): noise-free per-box
    irradiance (range factor included) at and squared distance to LS0 and LS7 (what the find
    rule needs), computed only when asked for.
    """

    raw: np.ndarray
    irradiance: np.ndarray
    _q: np.ndarray
    _d2: np.ndarray
    _shape: tuple[int, int]
    _intensity: float

    def front(self) -> tuple[np.ndarray, np.ndarray]:
        """(front_contrib, front_dist2), each (M, N, 2, B), for sensors LS0 and LS7."""
        m, n = self._shape
        b = self._q.shape[1]
        q = self._q[_FRONT].astype(np.float64) * self._intensity            # (2, B, R)
        d2 = self._d2[_FRONT].astype(np.float64)
        to_mn = lambda a: a.reshape(2, b, m, n).transpose(2, 3, 0, 1)       # noqa: E731
        return to_mn(q), to_mn(d2)


@dataclass(frozen=True)
class LightModel:
    """The calibrated light model (SimConfig's light fields): intensity, softening, relative
    noise, and the ambient light, additive raw-count noise and range of the other presets."""

    intensity: float
    softening: float
    noise: float
    ambient: float = 0.0
    noise_raw: float = 0.0
    range: float = 0.0

    @classmethod
    def from_config(cls, cfg: Any) -> "LightModel":
        """The model of a SimConfig (its light preset already resolved into fields)."""
        return cls(cfg.light_intensity, cfg.light_softening, cfg.light_noise,
                   cfg.light_ambient, cfg.light_noise_raw, cfg.light_range)

    def _to_raw(self, e: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        if rng is None or self.noise_raw <= 0.0:
            return irradiance_to_raw(e)
        counts = RAW_MAX / (1.0 + np.maximum(e, 0.0)) + self.noise_raw * rng.standard_normal(e.shape)
        return np.rint(np.clip(counts, 0.0, RAW_MAX)).astype(np.int32)

    def measure(self, poses: np.ndarray, boxes: np.ndarray, lit: np.ndarray,
                rng: np.random.Generator | None) -> LightReading:
        """Batched measurement for poses (M, N, 3), boxes (M, B, 2), lit (M, B); noise from
        rng (None = noise-free)."""
        m, n, _ = poses.shape
        b = boxes.shape[1]
        r = m * n
        if b == 0:
            e = np.full((m, n, NUM_LIGHT_SENSORS), self.ambient, dtype=np.float64)
            if rng is not None and self.noise > 0.0 and self.ambient > 0.0:
                e *= np.exp(self.noise * rng.standard_normal(e.shape))
            empty = np.zeros((NUM_LIGHT_SENSORS, 0, r), dtype=_F32)
            return LightReading(self._to_raw(e, rng), e, empty, empty, (m, n), self.intensity)
        px = poses[..., 0].reshape(1, r)
        py = poses[..., 1].reshape(1, r)
        c = np.cos(poses[..., 2]).reshape(1, r)
        s = np.sin(poses[..., 2]).reshape(1, r)
        lit_r = np.repeat(lit.T, n, axis=1)                                  # (B, R)
        # collected boxes are moved onto the robot centre: then n . l < 0 for every sensor,
        # so they contribute exactly zero without a mask multiply on the big arrays
        relx = np.where(lit_r, np.repeat(boxes[..., 0].T, n, axis=1) - px, 0.0)
        rely = np.where(lit_r, np.repeat(boxes[..., 1].T, n, axis=1) - py, 0.0)
        u = (relx * c + rely * s).astype(_F32)                               # forward, robot frame
        w = (rely * c - relx * s).astype(_F32)                               # left
        rel2 = u * u
        rel2 += w * w
        rel2 += _RS32 * _RS32
        q = _COS32 * u                                                       # (8, B, R): rel . n
        q += _SIN32 * w
        d2 = q * _F32(-2.0 * SENSOR_RADIUS)
        d2 += rel2                                                           # |box - sensor|^2
        q -= _RS32                                                           # (box - sensor) . n
        np.maximum(q, _F32(0.0), out=q)
        den = np.sqrt(d2)
        den *= d2 + _F32(self.softening * self.softening)
        q /= den                                                             # cos / (r^2 + s^2)
        if self.range > 0.0:                                                 # limited range
            q *= np.exp(d2 * _F32(-1.0 / (self.range * self.range)))
        e = q.sum(axis=1).astype(np.float64)                                 # (8, R)
        e *= self.intensity
        if self.ambient > 0.0:
            e += self.ambient
        if rng is not None and self.noise > 0.0:
            e *= np.exp(self.noise * rng.standard_normal(e.shape))
        e = np.ascontiguousarray(e.T).reshape(m, n, NUM_LIGHT_SENSORS)
        return LightReading(self._to_raw(e, rng), e, q, d2, (m, n), self.intensity)
