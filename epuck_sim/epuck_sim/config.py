"""`SimConfig`: every simulator parameter in one frozen, validated dataclass.

Validation happens at construction so that a bad configuration fails early with a
ValueError naming the offending field, instead of producing a silently broken world.
"""
from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

from . import constants as C
from .tasks import get_task, task_names

# Fraction of the arena area that robot and box footprints (with their clearance) may
# cover. Random sequential placement of discs jams near 55 % coverage; 35 % keeps
# rejection sampling fast and reliable.
MAX_PACKING_FRACTION: float = 0.35
MAX_SUBSTEP: float = 0.05
"""Longest physics substep (s): at 0.25 m/s a robot moves 12.5 mm, a third of its radius."""
PLACEMENT_CLEARANCE: float = 0.02
"""Minimum free gap (m) between robots, boxes and walls in an initial layout."""
_LOG = logging.getLogger(__name__)

if TYPE_CHECKING:
    from .tasks import Task


def require_known_fields(cls: type, data: Mapping[str, Any]) -> None:
    """ValueError naming the keys of `data` that are not fields of dataclass `cls`."""
    unknown = sorted(set(data) - {f.name for f in dataclasses.fields(cls)})
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown field(s) {unknown}")


@dataclass(frozen=True)
class LightPreset:
    """One named calibration of the light model and the find rule (docs/simulator.md)."""

    light_intensity: float
    light_softening: float
    light_noise: float
    find_threshold: float
    find_radius: float
    light_ambient: float = 0.0
    light_noise_raw: float = 0.0
    light_range: float = 0.0

    @staticmethod
    def field_names() -> tuple[str, ...]:
        """SimConfig fields a preset sets."""
        return tuple(f.name for f in dataclasses.fields(LightPreset))

    def values(self) -> dict[str, float]:
        """{SimConfig field: value}."""
        return dataclasses.asdict(self)


DEFAULT_LIGHT_PRESET = "paper"
LIGHT_PRESETS: dict[str, LightPreset] = {
    # The calibration the shipped experts and demonstrations use: light readable across the
    # whole arena, multiplicative noise only, darkness exactly dark.
    "paper": LightPreset(light_intensity=0.04, light_softening=0.01, light_noise=0.02,
                         find_threshold=0.8, find_radius=0.15),
    # Modelled on the e-puck's ambient-light readings in a lit room: a baseline of ambient
    # light, additive noise of the raw counts and a limited range, so a box is seen only nearby.
    "epuck_ambient": LightPreset(light_intensity=0.04, light_softening=0.01, light_noise=0.02,
                                 find_threshold=0.9, find_radius=0.15, light_ambient=0.078,
                                 light_noise_raw=20.0, light_range=0.3),
}
"""Named light calibrations (SimConfig.light_preset); values and sources in docs/simulator.md."""
PRESET_FIXED_FIELDS: tuple[str, ...] = ("light_ambient", "light_noise_raw", "light_range")
"""Preset fields arena descriptions do not carry: the preset name alone determines them."""


def get_light_preset(name: str) -> LightPreset:
    """The preset called `name`; ValueError naming the known ones otherwise."""
    if not isinstance(name, str) or name not in LIGHT_PRESETS:
        raise ValueError(f"SimConfig.light_preset must be one of {sorted(LIGHT_PRESETS)} (got {name!r})")
    return LIGHT_PRESETS[name]


def light_preset_for_description(name: Any) -> str:
    """The SimConfig.light_preset to rebuild a description's ``light.preset`` with.

    None (no name) means the default preset. A name this simulator does not know (another
    driver's label) also gives the default preset, with a warning: the description's own
    light values are still used, only the fields it cannot carry come from the default."""
    if name is None:
        return DEFAULT_LIGHT_PRESET
    if name not in LIGHT_PRESETS:
        _LOG.warning("light preset %r is not one of %s: its described light values are used, the "
                     "undescribed ones (%s) come from preset %r", name, sorted(LIGHT_PRESETS),
                     ", ".join(PRESET_FIXED_FIELDS), DEFAULT_LIGHT_PRESET)
        return DEFAULT_LIGHT_PRESET
    return str(name)


@dataclass(frozen=True)
class SimConfig:
    """Parameters of one arena; defaults are DESIGN.md sections 2-4 and the calibration of
    docs/simulator.md."""

    task: str = "searching"
    num_robots: int = 5
    num_boxes: int = 10
    goal_center: tuple[float, float] = (1.0, 1.0)
    goal_radius: float = 0.25
    control_period: float = C.CONTROL_PERIOD
    episode_steps: int = C.EPISODE_STEPS
    arena_size: float = C.ARENA_SIZE
    # physics
    physics_substeps: int = 3
    collision_slop: float = 0.001
    box_size: float = 0.05
    # light model (docs/simulator.md, "Light calibration"): a named preset (LIGHT_PRESETS)
    # fills every light field left at None; the described fields (intensity, softening,
    # noise, find_threshold, find_radius) may be overridden, the others are fixed by the preset
    light_preset: str = DEFAULT_LIGHT_PRESET
    light_intensity: float = None  # type: ignore[assignment]
    light_softening: float = None  # type: ignore[assignment]
    light_noise: float = None  # type: ignore[assignment]
    find_threshold: float = None  # type: ignore[assignment]
    find_radius: float = None  # type: ignore[assignment]
    light_ambient: float = None  # type: ignore[assignment]
    light_noise_raw: float = None  # type: ignore[assignment]
    light_range: float = None  # type: ignore[assignment]
    # hand-made rewards (Eqs. 1-4)
    r_box: float = 1.1
    r_goal: float = 0.1
    heading_weight: float = 1.0e-3

    def __post_init__(self) -> None:
        # Normalise goal_center to a tuple of floats so JSON lists are accepted.
        gc = self.goal_center
        try:
            gc_t = (float(gc[0]), float(gc[1]))
            if len(gc) != 2:
                raise TypeError
        except (TypeError, IndexError, ValueError):
            raise ValueError(f"SimConfig.goal_center must be a pair (x, y) of numbers (got {gc!r})") from None
        object.__setattr__(self, "goal_center", gc_t)
        self._resolve_light_preset()
        self._validate()

    def _resolve_light_preset(self) -> None:
        """Fill the light fields left at None from the named preset; the fields a description
        does not carry must equal the preset's (else the preset name would not rebuild them)."""
        preset = get_light_preset(self.light_preset)
        for name, value in preset.values().items():
            given = getattr(self, name)
            if given is None:
                object.__setattr__(self, name, value)
            elif name in PRESET_FIXED_FIELDS and given != value:
                raise ValueError(
                    f"SimConfig.{name}={given!r} differs from light preset {self.light_preset!r} ({value!r}): "
                    f"{name} is not carried by arena descriptions, so it is fixed by the preset name; "
                    f"add a preset to epuck_sim.config.LIGHT_PRESETS instead")

    # -- validation ------------------------------------------------------------------------
    def _validate(self) -> None:
        if self.task not in task_names():
            raise ValueError(f"SimConfig.task must be one of {task_names()} (got {self.task!r})")
        for name in ("num_robots", "num_boxes", "episode_steps", "physics_substeps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"SimConfig.{name} must be an int (got {value!r})")
        floats = ("goal_radius", "control_period", "arena_size", "collision_slop", "box_size",
                  "light_intensity", "light_softening", "light_noise", "find_threshold",
                  "find_radius", "light_ambient", "light_noise_raw", "light_range",
                  "r_box", "r_goal", "heading_weight")
        for name in floats:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"SimConfig.{name} must be a finite number (got {value!r})")
        if not all(math.isfinite(c) for c in self.goal_center):
            raise ValueError(f"SimConfig.goal_center must be finite (got {self.goal_center!r})")
        self._require(self.num_robots >= 1, "num_robots", ">= 1", self.num_robots)
        self._require(self.num_boxes >= 0, "num_boxes", ">= 0", self.num_boxes)
        self._require(self.episode_steps >= 1, "episode_steps", ">= 1", self.episode_steps)
        self._require(1 <= self.physics_substeps <= 64, "physics_substeps", "in [1, 64]", self.physics_substeps)
        self._require(self.control_period > 0, "control_period", "> 0 s", self.control_period)
        self._require(self.control_period <= 1.0, "control_period", "<= 1 s", self.control_period)
        substep = self.control_period / self.physics_substeps
        if substep > MAX_SUBSTEP:
            raise ValueError(
                f"SimConfig.physics_substeps={self.physics_substeps} is too few for control_period="
                f"{self.control_period} s: substeps of {substep:.3f} s exceed {MAX_SUBSTEP} s, which lets a robot "
                f"at full speed move more than {C.V_MAX * MAX_SUBSTEP * 1000:.1f} mm between contact checks")
        self._require(self.arena_size > 4 * C.ROBOT_RADIUS, "arena_size", f"> {4 * C.ROBOT_RADIUS} m",
                      self.arena_size)
        self._require(0 < self.collision_slop <= 0.01, "collision_slop", "in (0, 0.01] m", self.collision_slop)
        self._require(0.005 <= self.box_size <= 0.5, "box_size", "in [0.005, 0.5] m", self.box_size)
        self._require(self.light_intensity > 0, "light_intensity", "> 0", self.light_intensity)
        self._require(self.light_softening >= 0, "light_softening", ">= 0 m", self.light_softening)
        self._require(self.light_noise >= 0, "light_noise", ">= 0", self.light_noise)
        self._require(0 < self.find_threshold < 1, "find_threshold", "in (0, 1) (brightness)", self.find_threshold)
        self._require(self.find_radius > 0, "find_radius", "> 0 m", self.find_radius)
        self._require(self.light_ambient >= 0, "light_ambient", ">= 0", self.light_ambient)
        self._require(self.light_noise_raw >= 0, "light_noise_raw", ">= 0 counts", self.light_noise_raw)
        self._require(self.light_range >= 0, "light_range", ">= 0 m (0 = unlimited)", self.light_range)
        self._require(self.goal_radius > 0, "goal_radius", "> 0 m", self.goal_radius)
        half = 0.5 * self.arena_size
        gx, gy = self.goal_center
        if abs(gx) + self.goal_radius > half or abs(gy) + self.goal_radius > half:
            raise ValueError(
                f"SimConfig.goal_center {self.goal_center} with goal_radius {self.goal_radius} m puts the "
                f"goal area outside the arena (walls at +-{half} m)")
        if self.task_spec.uses_goal and math.pi * (self.goal_radius + C.ROBOT_RADIUS) ** 2 > 0.5 * self.arena_size ** 2:
            raise ValueError(f"SimConfig.goal_radius {self.goal_radius} m leaves too little room outside the "
                             "goal area to place robots")
        self.task_spec.validate_config(self)
        used = self.num_robots * self.robot_footprint() + self.effective_num_boxes * self.box_footprint()
        capacity = MAX_PACKING_FRACTION * self.arena_size ** 2
        if used > capacity:
            raise ValueError(
                f"SimConfig.num_robots={self.num_robots} and num_boxes={self.effective_num_boxes} do not fit in a "
                f"{self.arena_size} m arena (footprints {used:.3f} m^2 > {capacity:.3f} m^2 allowed)")

    @staticmethod
    def _require(ok: bool, name: str, rule: str, value: Any) -> None:
        if not ok:
            raise ValueError(f"SimConfig.{name} must be {rule} (got {value!r})")

    # -- derived quantities ----------------------------------------------------------------
    @property
    def task_spec(self) -> "Task":
        """The registered task (epuck_sim.tasks) this arena runs."""
        return get_task(self.task)

    @property
    def obs_dim(self) -> int:
        """Observation size per robot (the task's observation parts)."""
        return self.task_spec.obs_dim

    @property
    def effective_num_boxes(self) -> int:
        """Boxes present in the arena: num_boxes if the task uses boxes, else none."""
        return self.num_boxes if self.task_spec.uses_boxes else 0

    def robot_footprint(self) -> float:
        """Area (m^2) a robot reserves in a layout: its disc plus half the clearance."""
        return math.pi * (C.ROBOT_RADIUS + PLACEMENT_CLEARANCE) ** 2

    def box_footprint(self) -> float:
        """Area (m^2) a box reserves in a layout: its circumscribed disc plus clearance."""
        return math.pi * (self.box_size / math.sqrt(2.0) + PLACEMENT_CLEARANCE) ** 2

    # -- (de)serialisation -----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict of all fields (goal_center as a list)."""
        d = dataclasses.asdict(self)
        d["goal_center"] = list(self.goal_center)
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "SimConfig":
        """Build from a dict such as :meth:`to_dict` gives; unknown keys are an error."""
        require_known_fields(cls, data)
        return cls(**data)

    def replace(self, **changes: Any) -> "SimConfig":
        """A copy with some fields changed (validated again). Changing light_preset resets
        every light field not named in `changes` to the new preset's value."""
        if "light_preset" in changes and changes["light_preset"] != self.light_preset:
            for name in LightPreset.field_names():
                changes.setdefault(name, None)
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_light_preset(cls, preset: str, **fields: Any) -> "SimConfig":
        """A SimConfig with the named light preset (``SimConfig(light_preset=preset, ...)``)."""
        return cls(light_preset=preset, **fields)

    @property
    def described_light_preset(self) -> str | None:
        """The preset name an arena description carries: None for the default preset (a
        description without a name means it), else the name."""
        return None if self.light_preset == DEFAULT_LIGHT_PRESET else self.light_preset
