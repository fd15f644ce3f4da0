"""Differential-drive command mapping shared by PPO, the ROS nodes and the simulator.

The actor emits (left, right) wheel commands in [-1, 1]; each is scaled to a wheel surface
speed, converted to a body twist (v, omega) and clipped to the paper's limits. Non-finite
inputs stop the robot instead of propagating NaN into the physics state.
"""
from __future__ import annotations

import numpy as np

from .constants import AXLE_LENGTH, OMEGA_MAX, V_MAX, WHEEL_SPEED_MAX


def clip_twist(v: np.ndarray | float, w: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Clip (v, omega) to v in [0, V_MAX] and |omega| <= OMEGA_MAX; NaN/inf in either -> (0, 0).

    Returns float64 arrays of the broadcast shape of the inputs.
    """
    v_arr = np.asarray(v, dtype=np.float64)
    w_arr = np.asarray(w, dtype=np.float64)
    if v_arr.shape != w_arr.shape:
        v_arr, w_arr = np.broadcast_arrays(v_arr, w_arr)
    ok = np.isfinite(v_arr) & np.isfinite(w_arr)
    if not ok.all():
        v_arr = np.where(ok, v_arr, 0.0)
        w_arr = np.where(ok, w_arr, 0.0)
    # minimum/maximum instead of np.clip: same result, a fraction of the call overhead
    return np.minimum(np.maximum(v_arr, 0.0), V_MAX), np.minimum(np.maximum(w_arr, -OMEGA_MAX), OMEGA_MAX)


def wheels_to_twist(actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map actor outputs (..., 2) = (left, right) in [-1, 1] to clipped (v, omega).

    Each output is clipped to [-1, 1] and scaled by WHEEL_SPEED_MAX to a wheel surface speed;
    v = (vl + vr) / 2 clipped to [0, V_MAX], omega = (vr - vl) / axle clipped to +-OMEGA_MAX.
    A row with any non-finite entry maps to (0, 0). Returns two float64 arrays of shape (...).
    """
    a = np.asarray(actions, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 2:
        raise ValueError(f"wheels_to_twist: actions must have a last axis of size 2 (got shape {a.shape})")
    finite = np.isfinite(a)
    if not finite.all():
        a = np.where(finite.all(axis=-1, keepdims=True), a, 0.0)
    a = np.minimum(np.maximum(a, -1.0), 1.0) * WHEEL_SPEED_MAX
    vl, vr = a[..., 0], a[..., 1]
    v = np.minimum(np.maximum(0.5 * (vl + vr), 0.0), V_MAX)
    w = np.minimum(np.maximum((vr - vl) / AXLE_LENGTH, -OMEGA_MAX), OMEGA_MAX)
    return v, w


def twist_to_wheels(v: np.ndarray | float, w: np.ndarray | float) -> np.ndarray:
    """Inverse of :func:`wheels_to_twist` before clipping: (v, omega) -> (..., 2) actor units.

    Useful for scripted controllers that think in twists but must speak the actor's language.
    The result is clipped to [-1, 1], so twists beyond the wheel limits saturate.
    """
    v_arr, w_arr = np.broadcast_arrays(np.asarray(v, dtype=np.float64), np.asarray(w, dtype=np.float64))
    vl = v_arr - 0.5 * w_arr * AXLE_LENGTH
    vr = v_arr + 0.5 * w_arr * AXLE_LENGTH
    return np.clip(np.stack([vl, vr], axis=-1) / WHEEL_SPEED_MAX, -1.0, 1.0)
