"""Assembling one robot's observation from its sensor topics (no ROS objects, unit-testable).

The simulator (or a robot driver) publishes ls0..ls7 and the pose of one control step as
separate messages that share one ``header.stamp``. :class:`ObservationAssembler` collects them
per stamp and hands out a :class:`StepReading` once the step is complete: all 8 light values,
plus the pose when the task needs it, plus the carrying state when the task observes it. A
newer stamp discards an incomplete older step (counted in ``dropped``); messages older than the
step being assembled are ignored (``stale``).

``carrying`` (std_msgs/Bool) has no stamp. The simulator publishes it once per step, after the
robot's ls0..ls7, so it belongs to the step being assembled when it arrives, if that step has
none yet; one that arrives while no step is being assembled (overtaking its lights) or while
the step has one already belongs to the next stamp, which takes it when it begins. A step that
has everything but carrying when a newer stamp begins is dropped like any incomplete step, so
a lost carrying message costs one step and never shifts the later ones.

Time going back on one topic means a restart: one publisher's stamps only grow (DDS keeps a
writer's order), so a stamp below the previous one *of the same topic* comes from a restarted
simulator or driver whose clock started again. The assembler then forgets everything (counted
in ``restarts``, the stamps in ``last_restart``) and assembles the new run from that message
on, instead of discarding it as stale until the old time is passed again.

The light encoding turns the wire values into brightness in [0, 1]:
``epuck_raw`` (default) is the e-puck raw count, 0..4095, higher = darker, b = (4095 - raw) / 4095;
``lux`` is an irradiance E >= 0 from a driver that reports light physically,
b = E / (E + lux_half), the saturating response the simulator's sensor model uses (lux_half is
the irradiance at which b = 0.5; 1.0 matches the simulator's units).

A live reading outside its encoding's range (not finite, a raw count outside 0..4095, a
negative irradiance) is a sensor fault, not a value to clamp: :func:`light_fault` names it, and
the policy node answers such a step with a stop and publishes no reward for it. The brightness
functions below still read NaN as dark, for callers that have checked or that want that rule.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from epuck_sim.constants import RAW_MAX as _RAW_MAX_COUNT

NUM_LIGHTS = 8
RAW_MAX = float(_RAW_MAX_COUNT)
LIGHT_ENCODINGS: tuple[str, ...] = ("epuck_raw", "lux")


def to_brightness(values: np.ndarray, encoding: str, lux_half: float = 1.0) -> np.ndarray:
    """Wire light values (8,) -> brightness (8,) in [0, 1]; NaN reads as dark."""
    v = np.asarray(values, dtype=np.float64)
    v = np.where(np.isfinite(v), v, np.nan)
    if encoding == "epuck_raw":
        b = (RAW_MAX - np.clip(np.nan_to_num(v, nan=RAW_MAX), 0.0, RAW_MAX)) / RAW_MAX
    elif encoding == "lux":
        if not (lux_half > 0 and math.isfinite(lux_half)):
            raise ValueError(f"lux_half must be a positive number (got {lux_half})")
        e = np.maximum(np.nan_to_num(v, nan=0.0, posinf=0.0), 0.0)
        b = e / (e + lux_half)
    else:
        raise ValueError(f"light encoding {encoding!r} is not one of {LIGHT_ENCODINGS}")
    return b


def light_fault(values: list[float], encoding: str) -> str | None:
    """Why one step's 8 wire light values are a sensor fault, or None when all are in range:
    finite, and 0..4095 (``epuck_raw``) or >= 0 (``lux``). Names the first bad sensor."""
    for i, v in enumerate(values):
        if not math.isfinite(v):
            return f"ls{i} = {v} is not finite"
        if encoding == "epuck_raw" and not 0.0 <= v <= RAW_MAX:
            return f"ls{i} = {v:g} is outside the raw count range 0..{RAW_MAX:g}"
        if encoding == "lux" and v < 0.0:
            return f"ls{i} = {v:g} is a negative irradiance"
    return None


def raw_to_brightness_list(values: list[float]) -> list[float]:
    """``to_brightness(values, "epuck_raw")`` for a short list of Python floats, value for
    value the same float64 arithmetic without numpy's per-call overhead (the policy node
    converts 8 values per step)."""
    out = []
    for v in values:
        if v != v or v in (math.inf, -math.inf):     # NaN or inf reads as dark
            v = RAW_MAX
        out.append((RAW_MAX - min(max(v, 0.0), RAW_MAX)) / RAW_MAX)
    return out


@dataclass(frozen=True)
class StepReading:
    """Everything one control step delivered for one robot."""

    stamp_ns: int
    light: np.ndarray          # (8,) wire values in sensor order ls0..ls7
    pose: np.ndarray | None    # (3,) x, y, yaw in frame `arena`, if received for this stamp
    carrying: bool | None = None   # the carrying state, if the task observes it


class ObservationAssembler:
    """Collects the light (and pose, and carrying) messages of one stamp into a complete step."""

    def __init__(self, need_pose: bool, need_carrying: bool = False) -> None:
        self.need_pose = need_pose
        self.need_carrying = need_carrying
        self.dropped = 0
        self.stale = 0
        self._stamp = -1
        self._done_stamp = -1
        # Plain lists, not numpy: a handful of scalar updates per message are cheaper so.
        self._light = [0.0] * NUM_LIGHTS
        self._have = [False] * NUM_LIGHTS
        self._count = 0                    # sensors received for the current stamp
        self._pose: np.ndarray | None = None
        self._carrying: bool | None = None        # of the step being assembled
        self._next_carrying: bool | None = None   # arrived before any message of its stamp
        # Newest stamp per topic (lights 0..7, pose 8): where time going back is seen.
        self._last = [-1] * (NUM_LIGHTS + 1)
        self.restarts = 0
        self.last_restart: tuple[int, int] = (-1, -1)   # (old stamp, new stamp) in ns

    def _restart(self, old_ns: int, new_ns: int) -> None:
        self.restarts += 1
        self.last_restart = (old_ns, new_ns)
        self._stamp = -1
        self._done_stamp = -1
        self._last = [-1] * (NUM_LIGHTS + 1)
        self._clear()

    def _begin(self, stamp_ns: int, topic: int) -> bool:
        """Make `stamp_ns` the step being assembled; False if the message is stale."""
        last = self._last[topic]
        if stamp_ns < last:
            self._restart(last, stamp_ns)
        elif stamp_ns == last:            # a duplicate of this topic's newest message
            self.stale += 1
            return False
        self._last[topic] = stamp_ns
        if stamp_ns <= self._done_stamp or stamp_ns < self._stamp:
            self.stale += 1
            return False
        if stamp_ns > self._stamp:
            if self._count or self._pose is not None:
                self.dropped += 1
            self._stamp = stamp_ns
            self._clear()
            self._carrying, self._next_carrying = self._next_carrying, None
        return True

    def _clear(self) -> None:
        self._have = [False] * NUM_LIGHTS
        self._count = 0
        self._pose = None
        self._carrying = None

    def _emit(self) -> StepReading | None:
        if (self._count < NUM_LIGHTS or (self.need_pose and self._pose is None)
                or (self.need_carrying and self._carrying is None)):
            return None
        reading = StepReading(self._stamp, np.array(self._light, dtype=np.float64), self._pose,
                              self._carrying)
        self._done_stamp = self._stamp
        self._clear()
        return reading

    def add_light(self, index: int, stamp_ns: int, value: float) -> StepReading | None:
        """Add sensor `index`'s value for `stamp_ns`; returns the step when it became complete."""
        if not 0 <= index < NUM_LIGHTS:
            raise ValueError(f"light sensor index must be in 0..7 (got {index})")
        if not self._begin(stamp_ns, index):
            return None
        self._light[index] = value
        if not self._have[index]:
            self._have[index] = True
            self._count += 1
        return self._emit()

    def add_pose(self, stamp_ns: int, pose: np.ndarray) -> StepReading | None:
        """Add the pose (x, y, yaw) for `stamp_ns`; returns the step when it became complete."""
        if not self._begin(stamp_ns, NUM_LIGHTS):
            return None
        self._pose = np.asarray(pose, dtype=np.float64).copy()
        return self._emit()

    def add_carrying(self, carrying: bool) -> StepReading | None:
        """Add the (stamp-less) carrying state; returns the step when it became complete."""
        if self._stamp > self._done_stamp and self._carrying is None:
            self._carrying = bool(carrying)
            return self._emit()
        self._next_carrying = bool(carrying)      # the next stamp's
        return None
