"""Data types of demonstrations: the arena they ran in and one robot's trajectory.

An :class:`Arena` is what the bags' /arena/description says about the world (task, robots,
goal, box count, arena size, episode length, control period, light model): everything
the learner's simulator must share with the expert, and nothing that changes from episode
to episode (box layout, seed). A :class:`Trajectory` is one robot's states and task flags
over one episode, aligned into steps, exactly as recorded or simulated. IRL learns from
states only (DESIGN.md section 6): commands, when present, ride along for baselines.
A :class:`TrajectorySet` is an ordered collection of trajectories.
"""
from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping, Sequence, TypeVar

import numpy as np
from epuck_sim import ros_contract as rc
from epuck_sim.config import MAX_SUBSTEP, SimConfig, light_preset_for_description
from epuck_sim.light import raw_to_brightness
from epuck_sim.tasks import get_task, navigation_state, task_names
from policy_node.irl_features import normalise_obs, normalise_raw

#: Arena fields compared between bags (``defaulted`` is bookkeeping, not part of the world).
ARENA_FIELDS = ("task", "robots", "num_boxes", "goal_center", "goal_radius", "arena_size",
                "episode_steps", "control_period", "light")
_SIM_DEFAULTS = SimConfig()


def _frozen(a: Any, dtype: Any) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


def _default_light() -> dict[str, float]:
    return rc.light_description(_SIM_DEFAULTS)


@dataclass(frozen=True)
class Arena:
    """The world a set of demonstrations ran in, as their /arena/description says.

    light holds the light-model parameters under the description's keys (``intensity``,
    ``softening``, ``noise``, ``find_threshold``, ``find_radius``, and ``preset`` when the
    description names one). defaulted names the fields the description did not carry and
    that were filled in from SimConfig's defaults (``arena_size``, ``light.noise``, ...).
    """

    task: str
    robots: tuple[str, ...]
    num_boxes: int
    goal_center: tuple[float, float]
    goal_radius: float
    arena_size: float
    episode_steps: int
    control_period: float
    light: Mapping[str, Any]
    defaulted: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.task not in task_names():
            raise ValueError(f"Arena.task must be one of {task_names()}, got {self.task!r}")
        object.__setattr__(self, "robots", tuple(str(r) for r in self.robots))
        object.__setattr__(self, "goal_center", (float(self.goal_center[0]), float(self.goal_center[1])))
        object.__setattr__(self, "light", types.MappingProxyType(dict(self.light)))
        object.__setattr__(self, "defaulted", tuple(self.defaulted))
        if not self.robots:
            raise ValueError("Arena.robots is empty")
        if not (self.arena_size > 0 and math.isfinite(self.arena_size)):
            raise ValueError(f"Arena.arena_size must be a finite number > 0, got {self.arena_size!r}")

    def __hash__(self) -> int:
        return hash(tuple(self._key(f) for f in ARENA_FIELDS))

    def _key(self, name: str) -> Any:
        value = getattr(self, name)
        return tuple(sorted(value.items())) if name == "light" else value

    @property
    def num_robots(self) -> int:
        """Robots in the swarm."""
        return len(self.robots)

    @property
    def half_size(self) -> float:
        """Distance (m) from the centre to a wall."""
        return 0.5 * self.arena_size

    @classmethod
    def from_description(cls, desc: Mapping[str, Any]) -> "Arena":
        """The Arena of one /arena/description dict (validated against the contract first).

        arena_size and light come from the description's own fields, else from the
        ``sim_config`` this project's simulator also publishes, else SimConfig's defaults
        (recorded in ``defaulted``). A searching description without boxes gets the default
        box count (a driver that does not know the layout), recorded the same way.
        """
        d = rc.validate_description(desc)
        sim = d.get("sim_config") if isinstance(d.get("sim_config"), Mapping) else {}
        defaulted: list[str] = []
        if rc.ARENA_SIZE_KEY in d:
            size = float(d[rc.ARENA_SIZE_KEY])
        elif _finite(sim.get("arena_size")):
            size = float(sim["arena_size"])
        else:
            size = float(_SIM_DEFAULTS.arena_size)
            defaulted.append("arena_size")
        given = dict(d.get(rc.LIGHT_KEY) or {})
        light: dict[str, Any] = {}
        for key, sim_field in rc.LIGHT_PARAMS.items():
            if key in given:
                light[key] = float(given[key])
            elif _finite(sim.get(sim_field)):
                light[key] = float(sim[sim_field])
            else:
                light[key] = float(getattr(_SIM_DEFAULTS, sim_field))
                defaulted.append(f"light.{key}")
        if rc.LIGHT_PRESET_KEY in given:
            light[rc.LIGHT_PRESET_KEY] = str(given[rc.LIGHT_PRESET_KEY])
        num_boxes = len(d["boxes"])
        if get_task(d["task"]).uses_boxes and num_boxes == 0:
            num_boxes = int(_SIM_DEFAULTS.num_boxes)
            defaulted.append("num_boxes")
        return cls(task=d["task"], robots=tuple(d["robots"]), num_boxes=num_boxes,
                   goal_center=tuple(d["goal"]["center"]), goal_radius=float(d["goal"]["radius"]),
                   arena_size=size, episode_steps=int(d["episode_steps"]),
                   control_period=float(d["control_period"]), light=light,
                   defaulted=tuple(defaulted))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickled (to a worker process) through to_dict: the light mapping is read-only."""
        return (Arena.from_dict, (self.to_dict(),))

    def differences(self, other: "Arena") -> list[str]:
        """Names of the fields (ARENA_FIELDS) whose values differ between the two arenas."""
        out = []
        for name in ARENA_FIELDS:
            a, b = self._key(name), other._key(name)
            if isinstance(a, float) and isinstance(b, float):
                same = math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
            else:
                same = a == b
            if not same:
                out.append(name)
        return out

    def sim_config(self, **overrides: Any) -> SimConfig:
        """The learner's simulator for this arena; overrides are SimConfig fields.

        Physics substeps grow with the control period so SimConfig's substep limit holds
        (a driver with a slow loop still gets a valid simulator). Unknown override names
        raise a ValueError naming them; invalid values raise SimConfig's own ValueError.
        """
        known = {f.name for f in dataclasses.fields(SimConfig)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"Arena.sim_config: unknown SimConfig field(s) {unknown}")
        period = float(overrides.get("control_period", self.control_period))
        fields: dict[str, Any] = dict(
            task=self.task, num_robots=self.num_robots, num_boxes=self.num_boxes,
            goal_center=self.goal_center, goal_radius=self.goal_radius,
            control_period=self.control_period, episode_steps=self.episode_steps,
            arena_size=self.arena_size,
            physics_substeps=max(_SIM_DEFAULTS.physics_substeps, math.ceil(period / MAX_SUBSTEP - 1e-9)),
            light_preset=light_preset_for_description(self.light.get(rc.LIGHT_PRESET_KEY)),
            **{sim_field: self.light[key] for key, sim_field in rc.LIGHT_PARAMS.items()})
        fields.update(overrides)
        return SimConfig(**fields)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view (lists for tuples); :meth:`from_dict` inverts it."""
        return {"task": self.task, "robots": list(self.robots), "num_boxes": self.num_boxes,
                "goal_center": list(self.goal_center), "goal_radius": self.goal_radius,
                "arena_size": self.arena_size, "episode_steps": self.episode_steps,
                "control_period": self.control_period, "light": dict(self.light),
                "defaulted": list(self.defaulted)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Arena":
        """Inverse of :meth:`to_dict` (e.g. the arena recorded in metrics.json)."""
        unknown = sorted(set(data) - set(ARENA_FIELDS) - {"defaulted"})
        if unknown:
            raise ValueError(f"Arena.from_dict: unknown field(s) {unknown}")
        missing = sorted(set(ARENA_FIELDS) - set(data))
        if missing:
            raise ValueError(f"Arena.from_dict: missing field(s) {missing}")
        return cls(**{k: data[k] for k in ARENA_FIELDS}, defaulted=tuple(data.get("defaulted", ())))

    @classmethod
    def from_sim_config(cls, cfg: SimConfig, robots: Sequence[str] | None = None) -> "Arena":
        """The Arena a SimConfig simulates (robots default to epuck_0..)."""
        names = tuple(robots) if robots is not None else tuple(rc.robot_names(cfg.num_robots))
        return cls(task=cfg.task, robots=names, num_boxes=cfg.effective_num_boxes,
                   goal_center=cfg.goal_center, goal_radius=cfg.goal_radius,
                   arena_size=cfg.arena_size, episode_steps=cfg.episode_steps,
                   control_period=cfg.control_period,
                   light=rc.light_description(cfg, preset=cfg.described_light_preset))


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One robot in one episode: T aligned steps of raw light, pose and flag.

    episode: index unique within one load (bags in the order given, episodes in bag order);
    episode_index: the number the bag itself gave the episode (/arena/episode or the
    description's ``episode``; -1 for steps recorded before the first marker). poses are
    NaN where the bag has no pose for the robot (searching), raw_light NaN for simulated
    navigation observations (they carry no light). cmd (T, 2) holds (v, omega) per step
    when commands were recorded (NaN rows where none was issued), else None. carrying (T,)
    bool is the carrying state of tasks that observe it (foraging; from the carrying topic or
    the observations), else None. obs, when set, is what the simulator observed (the task's
    parts: searching brightness x8, navigation (D, theta), foraging both and carrying) and
    takes precedence over the values derived from raw_light / poses / carrying. complete: the
    episode ran to its end (at least episode_steps steps, after its first marker).
    """

    task: str
    bag: str
    robot_name: str
    robot: int
    episode: int
    episode_index: int
    stamps_ns: np.ndarray          # (T,) int64 header stamps of the light messages
    raw_light: np.ndarray          # (T, 8) raw counts 0..4095, higher = darker
    poses: np.ndarray              # (T, 3) x, y, yaw in frame arena
    flags: np.ndarray              # (T,) bool task flag
    complete: bool
    arena: Arena | None = None
    description: Mapping[str, Any] = field(default_factory=dict)
    cmd: np.ndarray | None = None  # (T, 2) v, omega or None
    obs: np.ndarray | None = None  # (T, obs_dim) simulator observations or None
    num_boxes: int = 0             # boxes in the episode's layout (0: none / unknown)
    carrying: np.ndarray | None = None   # (T,) bool carrying state, for tasks that observe it

    def __post_init__(self) -> None:
        if self.task not in task_names():
            raise ValueError(f"Trajectory.task must be one of {task_names()}, got {self.task!r}")
        t = len(self.stamps_ns)
        object.__setattr__(self, "stamps_ns", _frozen(self.stamps_ns, np.int64))
        object.__setattr__(self, "raw_light", _frozen(self.raw_light, np.float64))
        object.__setattr__(self, "poses", _frozen(self.poses, np.float64))
        object.__setattr__(self, "flags", _frozen(self.flags, bool))
        shapes = [("raw_light", (t, 8)), ("poses", (t, 3)), ("flags", (t,))]
        if self.cmd is not None:
            object.__setattr__(self, "cmd", _frozen(self.cmd, np.float64))
            shapes.append(("cmd", (t, 2)))
        if self.obs is not None:
            object.__setattr__(self, "obs", _frozen(self.obs, np.float64))
            shapes.append(("obs", (t, get_task(self.task).obs_dim)))
        if self.carrying is not None:
            object.__setattr__(self, "carrying", _frozen(self.carrying, bool))
            shapes.append(("carrying", (t,)))
        for name, shape in shapes:
            if getattr(self, name).shape != shape:
                raise ValueError(f"Trajectory.{name} has shape {getattr(self, name).shape}, "
                                 f"expected {shape} for {t} steps")

    @classmethod
    def from_observations(cls, task: str, obs: np.ndarray, flags: np.ndarray, *,
                          robot: int = 0, episode: int = 0, complete: bool = True,
                          arena: Arena | None = None, num_boxes: int | None = None,
                          robot_name: str | None = None, bag: str = "",
                          episode_index: int | None = None, stamps_ns: np.ndarray | None = None,
                          poses: np.ndarray | None = None, cmd: np.ndarray | None = None,
                          ) -> "Trajectory":
        """A trajectory from simulator observations (the task's parts: searching brightness
        x8, navigation (D, theta), foraging both and carrying), so simulated and recorded data
        share one type.

        raw_light is the observed brightness turned back into counts, or NaN if the task
        does not see the lights (navigation); carrying the observed carrying column (tasks
        that observe it); poses NaN unless given; stamps one control period apart (the
        arena's, else 64 ms) unless given. num_boxes defaults to the arena's box count.
        """
        obs = np.asarray(obs, dtype=np.float64)
        t = len(obs)
        carry = get_task(task).part_slice("carrying")
        carrying = None if carry is None else obs[:, carry][:, 0] > 0.5
        light = get_task(task).part_slice("light")
        if light is not None:
            raw = rc.RAW_MAX * (1.0 - np.clip(obs[:, light], 0.0, 1.0))
        else:
            raw = np.full((t, 8), np.nan)
        if stamps_ns is None:
            period = arena.control_period if arena is not None else _SIM_DEFAULTS.control_period
            stamps_ns = np.arange(t, dtype=np.int64) * int(round(period * 1e9))
        if num_boxes is None:
            num_boxes = arena.num_boxes if arena is not None else 0
        return cls(task=task, bag=bag, robot_name=robot_name or rc.robot_name(int(robot)),
                   robot=int(robot), episode=int(episode),
                   episode_index=int(episode if episode_index is None else episode_index),
                   stamps_ns=stamps_ns, raw_light=raw,
                   poses=np.full((t, 3), np.nan) if poses is None else poses,
                   flags=np.asarray(flags, dtype=bool), complete=bool(complete), arena=arena,
                   cmd=cmd, obs=obs, num_boxes=int(num_boxes), carrying=carrying)

    def __len__(self) -> int:
        return len(self.stamps_ns)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickled (to or from a worker process) through the constructor, which checks the
        shapes and makes the arrays read-only again."""
        return (_trajectory_from_fields, ({f.name: getattr(self, f.name)
                                           for f in dataclasses.fields(self)},))

    @property
    def goal_center(self) -> tuple[float, float]:
        """Goal centre of the episode (its description's, else the arena's)."""
        goal = (self.description or {}).get("goal")
        if goal is not None:
            return (float(goal["center"][0]), float(goal["center"][1]))
        if self.arena is not None:
            return self.arena.goal_center
        return tuple(_SIM_DEFAULTS.goal_center)  # type: ignore[return-value]

    @property
    def goal_radius(self) -> float:
        """Goal radius of the episode (its description's, else the arena's)."""
        goal = (self.description or {}).get("goal")
        if goal is not None:
            return float(goal["radius"])
        return self.arena.goal_radius if self.arena is not None else _SIM_DEFAULTS.goal_radius

    @property
    def brightness(self) -> np.ndarray:
        """(T, 8) brightness in [0, 1] (DESIGN.md section 3)."""
        light = get_task(self.task).part_slice("light")
        if self.obs is not None and light is not None:
            return np.array(self.obs[:, light])
        return raw_to_brightness(self.raw_light)

    @property
    def goal_part(self) -> np.ndarray:
        """(T, 2) D (m) and theta (rad) from the poses and the episode's goal."""
        goal = get_task(self.task).part_slice("goal")
        if self.obs is not None and goal is not None:
            return np.array(self.obs[:, goal])
        d, theta = navigation_state(self.poses, np.asarray(self.goal_center))
        return np.stack([d, theta], axis=-1)

    @property
    def carrying_part(self) -> np.ndarray:
        """(T, 1) the carrying state as 1.0 / 0.0 (the observations' column when set);
        ValueError if the trajectory has none."""
        carry = get_task(self.task).part_slice("carrying")
        if self.obs is not None and carry is not None:
            return np.array(self.obs[:, carry])
        if self.carrying is None:
            raise ValueError(f"{self.task} trajectory of {self.robot_name} (episode {self.episode}) "
                             "has no carrying state")
        return self.carrying.astype(np.float64)[:, None]

    def parts(self, raw: bool = False) -> dict[str, np.ndarray]:
        """The observation parts the task uses (tasks.Parts): "light" brightness (T, 8), or
        raw counts with `raw`; "goal" (D, theta) (T, 2); "carrying" (T, 1)."""
        uses = get_task(self.task).uses
        out: dict[str, np.ndarray] = {}
        if "light" in uses:
            out["light"] = np.asarray(self.raw_light) if raw else self.brightness
        if "goal" in uses:
            out["goal"] = self.goal_part
        if "carrying" in uses:
            out["carrying"] = self.carrying_part
        return out

    @property
    def observations(self) -> np.ndarray:
        """What the simulator observes: the task's parts (brightness, (D, theta), carrying) composed."""
        return get_task(self.task).compose(self.parts(), dtype=np.float64)

    @property
    def norm(self) -> np.ndarray:
        """(T, 2) Table 2 values normalised by phi (Eq. 6), from the task's raw pair of the
        parts (raw light counts, (D, theta), carrying); the observations' pair when set."""
        if self.obs is not None:
            return normalise_obs(self.task, self.obs)
        return normalise_raw(self.task, get_task(self.task).raw_pair(self.parts(raw=True)))


def _trajectory_from_fields(fields: dict[str, Any]) -> Trajectory:
    return Trajectory(**fields)


T = TypeVar("T")


def complete_episodes(trajectories: Iterable[T]) -> list[T]:
    """The robot-episodes IRL learns from: run to their end, with at least one step (two states).

    The one filter for demonstrations, learner collections, scores and resumes (objects with
    ``complete`` and ``flags``, e.g. :class:`Trajectory`)."""
    return [t for t in trajectories if t.complete and len(t.flags) > 1]


@dataclass(frozen=True)
class TrajectorySet:
    """Trajectories from one or more bags, in bag order then episode then robot."""

    task: str
    episodes: tuple[Trajectory, ...]
    bags: tuple[str, ...]

    def __iter__(self) -> Iterator[Trajectory]:
        return iter(self.episodes)

    def __len__(self) -> int:
        return len(self.episodes)

    def __getitem__(self, i: int) -> Trajectory:
        return self.episodes[i]

    @property
    def trajectories(self) -> tuple[Trajectory, ...]:
        """The trajectories (same as ``episodes``)."""
        return self.episodes

    @property
    def num_steps(self) -> int:
        """Total robot-steps."""
        return sum(len(e) for e in self.episodes)

    def by_episode(self) -> dict[int, list[Trajectory]]:
        """{episode: its robots' trajectories}."""
        out: dict[int, list[Trajectory]] = {}
        for e in self.episodes:
            out.setdefault(e.episode, []).append(e)
        return out
