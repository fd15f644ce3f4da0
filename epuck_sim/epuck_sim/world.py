"""`SwarmWorld`: M arenas x N robots stepped together; the core every other API wraps.

One step: sanitise (v, omega) -> physics (all arenas at once) -> poses -> light sensors ->
box finding (tasks with boxes) -> the task's hand-made reward and flag -> episode bookkeeping. All state
is exposed as numpy arrays with leading axes (M arenas, N robots). Randomness: layouts come
from a generator seeded by (seed, arena, episode index of that arena) and sensor noise from
a generator seeded by the world seed, so ``SwarmWorld(cfg, M, seed=s)`` replays bit for bit.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Callable

import numpy as np

from .config import PLACEMENT_CLEARANCE, SimConfig
from .constants import LS_FRONT_LEFT, LS_FRONT_RIGHT, RAW_MAX, ROBOT_RADIUS
from .kinematics import clip_twist
from .light import LightModel, raw_to_brightness
from .physics import SwarmPhysics
from .tasks import RewardParams, navigation_state, resolve_finds

_LAYOUT_STREAM = 0x1A70
_NOISE_STREAM = 0x2015E
_MAX_PLACEMENT_DRAWS = 20000
_PLACEMENT_CHUNK = 16


def sample_layout(cfg: SimConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random free initial layout: robot poses (N, 3) and box centres (B, 2), arena frame.

    Robots keep PLACEMENT_CLEARANCE from walls and each other (and, for a task that uses the
    goal area, start outside it); boxes keep clear of walls and other boxes, and keep at least
    find_radius of free space in front of every robot so nothing is found at step 0.
    Rejection sampling: candidates come from rng in chunks of 16; the checks are plain
    Python on a handful of objects, which is much cheaper than numpy calls at this size.
    """
    half = 0.5 * cfg.arena_size
    gap = PLACEMENT_CLEARANCE
    box_r = cfg.box_size / math.sqrt(2.0)
    gx, gy = cfg.goal_center
    nav_keepout2 = (cfg.goal_radius + ROBOT_RADIUS + gap) ** 2 if cfg.task_spec.uses_goal else -1.0

    def place(out: list[tuple[float, float]], count: int, margin: float, fits: Callable[[float, float], bool],
              what: str) -> None:
        """Append `count` accepted points to `out` (which `fits` checks against)."""
        lo, hi = -half + margin, half - margin
        for i in range(count):
            drawn = 0
            while True:
                cand = rng.uniform(lo, hi, size=(_PLACEMENT_CHUNK, 2)).tolist()
                hit = next(((x, y) for x, y in cand if fits(x, y)), None)
                if hit is not None:
                    out.append(hit)
                    break
                drawn += _PLACEMENT_CHUNK
                if drawn >= _MAX_PLACEMENT_DRAWS:
                    raise ValueError(f"SimConfig.num_robots/num_boxes: could not place {what} {i} in a "
                                     f"{cfg.arena_size} m arena after {drawn} random draws")

    robots: list[tuple[float, float]] = []
    rr2 = (2 * ROBOT_RADIUS + gap) ** 2

    def robot_fits(x: float, y: float) -> bool:
        if (x - gx) ** 2 + (y - gy) ** 2 < nav_keepout2:
            return False
        return all((x - px) ** 2 + (y - py) ** 2 >= rr2 for px, py in robots)

    place(robots, cfg.num_robots, ROBOT_RADIUS + gap, robot_fits, "robot")
    headings = rng.uniform(-np.pi, np.pi, size=cfg.num_robots)

    boxes: list[tuple[float, float]] = []
    rb2 = max(ROBOT_RADIUS + box_r + gap, ROBOT_RADIUS + cfg.find_radius) ** 2
    bb2 = (2 * box_r + gap) ** 2
    goal_keepout2 = (cfg.goal_radius + box_r + gap) ** 2 if cfg.task_spec.uses_goal else -1.0

    def box_fits(x: float, y: float) -> bool:
        if (x - gx) ** 2 + (y - gy) ** 2 < goal_keepout2:      # no box starts inside P
            return False
        return (all((x - px) ** 2 + (y - py) ** 2 >= rb2 for px, py in robots)
                and all((x - qx) ** 2 + (y - qy) ** 2 >= bb2 for qx, qy in boxes))

    place(boxes, cfg.effective_num_boxes, box_r + gap, box_fits, "box")
    poses = np.column_stack([np.asarray(robots, dtype=np.float64).reshape(-1, 2), headings])
    return poses, np.asarray(boxes, dtype=np.float64).reshape(-1, 2)


class SwarmWorld:
    """M arenas x N robots of one task, stepped together. See docs/ARCHITECTURE.md."""

    def __init__(self, cfg: SimConfig, num_arenas: int = 1, seed: int | None = None) -> None:
        if not isinstance(cfg, SimConfig):
            raise TypeError(f"SwarmWorld: cfg must be a SimConfig (got {type(cfg).__name__})")
        if isinstance(num_arenas, bool) or not isinstance(num_arenas, (int, np.integer)) or num_arenas < 1:
            raise ValueError(f"SwarmWorld: num_arenas must be an int >= 1 (got {num_arenas!r})")
        self.cfg = cfg
        self.task = cfg.task_spec
        self.reward_params = RewardParams.of(cfg)
        self.num_arenas = int(num_arenas)
        self.num_robots = cfg.num_robots
        self.num_boxes = cfg.effective_num_boxes
        self.light = LightModel.from_config(cfg)
        self.physics = SwarmPhysics(cfg, self.num_arenas)
        self.seed = self._check_seed(seed)
        self.reset(self.seed)

    @staticmethod
    def _check_seed(seed: int | None) -> int:
        if seed is None:
            return int(np.random.SeedSequence().generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"SwarmWorld: seed must be a non-negative int or None (got {seed!r})")
        return int(seed)

    # -- reset -----------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Start a new episode in every arena.

        With a seed, the world restarts that seed's sequence (episode 0 of every arena, fresh
        physics space, noise generator reseeded): the result equals a new
        ``SwarmWorld(cfg, M, seed)``. Without, every arena moves on to its next episode.
        """
        first = not hasattr(self, "arena_episode")
        if seed is not None or first:
            self.seed = self._check_seed(seed if seed is not None else self.seed)
            self.arena_episode = np.zeros(self.num_arenas, dtype=np.int64)
            self._noise_rng = np.random.default_rng([self.seed, _NOISE_STREAM])
        else:
            self.arena_episode += 1
        self._start_all(rebuild=not first)   # the constructor's space is still fresh

    def episode_start(self) -> dict[str, Any]:
        """The last full reset as JSON-able data: seed, episode index of every arena and the
        sensor-noise generator's state before that reset drew from it.

        A full reset builds a fresh physics space and lays every arena out from (seed, arena,
        episode), so this data alone determines the world at that instant; with the commands
        since then it determines the world now (what resumable training checkpoints, see
        `BatchedSwarmEnv.snapshot`). A mid-episode pymunk space cannot be saved instead: its
        joints' accumulated impulses are opaque to pymunk's Python API.
        """
        return copy.deepcopy(self._episode_start)

    def restore_episode_start(self, start: dict[str, Any]) -> None:
        """Redo the full reset that `episode_start()` described (same seed, episodes, noise
        state; fresh space), bit for bit. ValueError names what does not fit this world."""
        if not isinstance(start, dict) or not {"seed", "arena_episode", "noise_rng"} <= start.keys():
            raise ValueError("SwarmWorld.restore_episode_start: expected a dict with seed, arena_episode and "
                             f"noise_rng (got {type(start).__name__} {sorted(start) if isinstance(start, dict) else ''})")
        seed = self._check_seed(start["seed"])
        episodes = start["arena_episode"]
        if (not isinstance(episodes, list) or len(episodes) != self.num_arenas
                or not all(isinstance(e, int) and not isinstance(e, bool) and e >= 0 for e in episodes)):
            raise ValueError(f"SwarmWorld.restore_episode_start: arena_episode must be {self.num_arenas} "
                             f"non-negative ints, one per arena (got {episodes!r})")
        rng = np.random.default_rng([seed, _NOISE_STREAM])
        try:
            rng.bit_generator.state = copy.deepcopy(start["noise_rng"])
        except (TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"SwarmWorld.restore_episode_start: noise_rng is not a "
                             f"{type(rng.bit_generator).__name__} state ({exc})") from None
        self.seed = seed
        self.arena_episode = np.asarray(episodes, dtype=np.int64)
        self._noise_rng = rng
        self._start_all(rebuild=True)

    def _start_all(self, rebuild: bool) -> None:
        """Every arena at step 0 of episode arena_episode: fresh space, layouts, sensors."""
        self._episode_start = {"seed": self.seed, "arena_episode": [int(e) for e in self.arena_episode],
                               "noise_rng": self._noise_rng.bit_generator.state}
        if rebuild:
            self.physics.rebuild()
        shape = (self.num_arenas, self.num_robots)
        self.poses = np.zeros((*shape, 3))
        self.boxes = np.zeros((self.num_arenas, self.num_boxes, 2))
        self.box_collected = np.zeros((self.num_arenas, self.num_boxes), dtype=bool)
        self.box_collect_step = np.full((self.num_arenas, self.num_boxes), -1, dtype=np.int64)
        self.rewards = np.zeros(shape)
        self.flags = np.zeros(shape, dtype=bool)
        self.arena_steps = np.zeros(self.num_arenas, dtype=np.int64)
        self.episode_returns = np.zeros(shape)
        self.path_length = np.zeros(shape)
        self.first_reach_step = np.full(shape, -1, dtype=np.int64)
        self.carrying = np.zeros(shape, dtype=bool)
        self.delivered = np.zeros(shape, dtype=bool)
        self.deliveries = np.zeros(shape, dtype=np.int64)
        self.delivery_steps: list[list[int]] = [[] for _ in range(self.num_arenas)]
        self.raw_light = np.full((*shape, 8), 4095, dtype=np.int32)
        self.brightness = np.zeros((*shape, 8))
        self.nav_distance = np.zeros(shape)
        self.nav_theta = np.zeros(shape)
        self.step_count = 0
        self._layout_arenas(np.arange(self.num_arenas))
        self._sense(np.ones(self.num_arenas, dtype=bool))

    def reset_arenas(self, arenas: np.ndarray | list[int]) -> None:
        """Start the next episode in the given arenas only (vec_env auto-reset); the others
        are untouched. Sensor noise for the new first observation is drawn for those arenas."""
        idx = np.unique(np.asarray(arenas, dtype=np.int64).reshape(-1))
        if idx.size == 0:
            return
        if idx.min() < 0 or idx.max() >= self.num_arenas:
            raise ValueError(f"SwarmWorld.reset_arenas: arena index out of range 0..{self.num_arenas - 1} (got {idx})")
        self.arena_episode[idx] += 1
        for m in idx:
            self.box_collected[m] = False
            self.box_collect_step[m] = -1
            self.rewards[m] = 0.0
            self.flags[m] = False
            self.arena_steps[m] = 0
            self.episode_returns[m] = 0.0
            self.path_length[m] = 0.0
            self.first_reach_step[m] = -1
            self.carrying[m] = False
            self.delivered[m] = False
            self.deliveries[m] = 0
            self.delivery_steps[m] = []
        self._layout_arenas(idx)
        mask = np.zeros(self.num_arenas, dtype=bool)
        mask[idx] = True
        self._sense(mask)
        if bool((self.arena_steps == 0).all()):
            self.step_count = 0

    def place(self, robot_poses: np.ndarray | None = None, boxes: np.ndarray | None = None) -> None:
        """Put robots (M, N, 3) and/or boxes (M, B, 2) of every arena at given arena-frame
        positions; see :meth:`set_robot_poses` and :meth:`set_boxes`."""
        for m in range(self.num_arenas):
            if robot_poses is not None:
                self._check_arena_array(robot_poses, (self.num_arenas, self.num_robots, 3), "robot_poses")
                self._place_robots(m, np.asarray(robot_poses, dtype=np.float64)[m])
            if boxes is not None:
                self._check_arena_array(boxes, (self.num_arenas, self.num_boxes, 2), "boxes")
                self._place_boxes(m, np.asarray(boxes, dtype=np.float64)[m])
        self._sense(np.ones(self.num_arenas, dtype=bool))

    def set_robot_poses(self, arena: int, poses: np.ndarray) -> None:
        """Teleport arena `arena`'s robots to poses (N, 3) (arena frame) and stop them.

        For scripted scenarios and tests: sensors and navigation state are recomputed as a
        reset state (the next reward's t-1 values are those of the new placement); step
        counters and episode statistics are unchanged. Poses must lie inside the arena.
        """
        m = self._check_arena_index(arena)
        self._check_arena_array(poses, (self.num_robots, 3), "poses")
        self._place_robots(m, np.asarray(poses, dtype=np.float64))
        self._sense(self._mask(m))

    def set_boxes(self, arena: int, boxes: np.ndarray) -> None:
        """Replace arena `arena`'s boxes by boxes (B, 2) (arena frame; B = num_boxes), all lit
        and uncollected; sensors are recomputed as a reset state."""
        m = self._check_arena_index(arena)
        self._check_arena_array(boxes, (self.num_boxes, 2), "boxes")
        self._place_boxes(m, np.asarray(boxes, dtype=np.float64))
        self._sense(self._mask(m))

    def _mask(self, m: int) -> np.ndarray:
        mask = np.zeros(self.num_arenas, dtype=bool)
        mask[m] = True
        return mask

    def _check_arena_index(self, arena: int) -> int:
        if isinstance(arena, bool) or not isinstance(arena, (int, np.integer)) or not 0 <= arena < self.num_arenas:
            raise ValueError(f"SwarmWorld: arena must be an int in 0..{self.num_arenas - 1} (got {arena!r})")
        return int(arena)

    def _check_arena_array(self, value: Any, shape: tuple[int, ...], name: str) -> None:
        a = np.asarray(value, dtype=np.float64)
        if a.shape != shape or not np.isfinite(a).all():
            raise ValueError(f"SwarmWorld: {name} must be finite with shape {shape} (got shape {a.shape})")
        half = 0.5 * self.cfg.arena_size
        if a.size and (np.abs(a[..., :2]) >= half).any():
            raise ValueError(f"SwarmWorld: {name} must lie inside the arena (|x|, |y| < {half} m)")

    def _place_robots(self, m: int, poses: np.ndarray) -> None:
        self.physics.place_robots(m, poses)
        self.poses[m] = poses
        self.poses[m, :, 2] = (poses[:, 2] + np.pi) % (2 * np.pi) - np.pi

    def _place_boxes(self, m: int, boxes: np.ndarray) -> None:
        self.physics.set_boxes(m, boxes)
        self.boxes[m] = boxes
        self.box_collected[m] = False
        self.box_collect_step[m] = -1

    def _layout_arenas(self, arenas: np.ndarray) -> None:
        """Fresh random layouts for the given arenas, robots teleported in one batched write."""
        poses = np.empty((len(arenas), self.num_robots, 3))
        for k, m in enumerate(arenas):
            rng = np.random.default_rng([self.seed, _LAYOUT_STREAM, int(m), int(self.arena_episode[m])])
            poses[k], boxes = sample_layout(self.cfg, rng)
            self._place_boxes(int(m), boxes)
        self.physics.place_robots_many(np.asarray(arenas), poses)
        self.poses[arenas] = poses
        self.poses[arenas, :, 2] = (poses[..., 2] + np.pi) % (2 * np.pi) - np.pi

    def _sense(self, mask: np.ndarray) -> None:
        """Recompute sensors and navigation state for arenas in mask, as a reset state: the
        t-1 values of the first reward equal these."""
        raw = self.light.measure(self.poses, self.boxes, ~self.box_collected, self._noise_rng).raw
        self.raw_light[mask] = raw[mask]
        self.brightness[mask] = raw_to_brightness(raw[mask])
        d, th = navigation_state(self.poses, self.cfg.goal_center)
        self.nav_distance[mask] = d[mask]
        self.nav_theta[mask] = th[mask]
        self.task.reset_flags(self, mask)

    # -- step ------------------------------------------------------------------------------
    def _as_command(self, value: Any, name: str) -> np.ndarray:
        arr = np.asarray(value, dtype=np.float64)
        shape = (self.num_arenas, self.num_robots)
        if arr.shape == shape:
            return arr
        try:
            return np.broadcast_to(arr, shape)
        except ValueError:
            raise ValueError(f"SwarmWorld.step: {name} must broadcast to (num_arenas, num_robots) = {shape} "
                             f"(got shape {arr.shape})") from None

    def step(self, v: Any, w: Any) -> None:
        """Advance every arena by one control period with twists v (m/s), w (rad/s), (M, N).

        Commands are clipped to the limits; a robot whose v or w is not finite stops.
        """
        v, w = clip_twist(self._as_command(v, "v"), self._as_command(w, "w"))
        cfg = self.cfg
        prev_poses = self.poses
        self.poses = self.physics.step(v, w)
        self.path_length += np.hypot(self.poses[..., 0] - prev_poses[..., 0], self.poses[..., 1] - prev_poses[..., 1])
        self.step_count += 1
        self.arena_steps += 1
        lit = ~self.box_collected
        reading = self.light.measure(self.poses, self.boxes, lit, self._noise_rng)
        task = self.task
        prev_state = task.reward_state(self.parts())
        self.raw_light = reading.raw
        self.brightness = (RAW_MAX - reading.raw) / RAW_MAX      # = raw_to_brightness, bit for bit
        self.nav_distance, self.nav_theta = navigation_state(self.poses, cfg.goal_center)
        found = np.zeros((self.num_arenas, self.num_robots), dtype=bool)
        if task.uses_boxes:
            front = self.brightness[..., [LS_FRONT_RIGHT, LS_FRONT_LEFT]]
            if task.carries_boxes:                     # a robot carrying a box picks up no other
                front = np.where(self.carrying[..., None], 0.0, front)
            if (front > cfg.find_threshold).any():     # rare: only then resolve which box
                contrib, d2 = reading.front()
                found, collected = resolve_finds(front, contrib, d2, lit, cfg.find_threshold, cfg.find_radius)
                if collected.any():
                    self.box_collected |= collected
                    self.box_collect_step[collected] = np.broadcast_to(
                        self.arena_steps[:, None], collected.shape)[collected]
                    self.physics.remove_boxes(collected)
        if task.carries_boxes:
            self._carry(found)
        self.flags = task.step_flags(self, found)
        self.rewards = task.reward(prev_state, task.reward_state(self.parts()), self.flags, self.reward_params)
        task.after_step(self)
        self.episode_returns += self.rewards

    # -- views -----------------------------------------------------------------------------
    def _carry(self, picked: np.ndarray) -> None:
        """Carried boxes: a robot that carried one at the start of the step and is now inside P
        delivers it; a robot that found a box this step carries it from now on."""
        self.delivered = self.carrying & (self.nav_distance < self.cfg.goal_radius)
        self.carrying = (self.carrying & ~self.delivered) | picked
        if self.delivered.any():
            self.deliveries += self.delivered
            for m in np.nonzero(self.delivered.any(axis=1))[0]:
                self.delivery_steps[m] += [int(self.arena_steps[m])] * int(self.delivered[m].sum())

    def parts(self) -> dict[str, np.ndarray]:
        """The observation parts the task uses, (M, N, size) each: brightness, (D, theta), carrying."""
        uses = self.task.uses
        out: dict[str, np.ndarray] = {}
        if "light" in uses:
            out["light"] = self.brightness
        if "goal" in uses:
            out["goal"] = np.stack([self.nav_distance, self.nav_theta], axis=-1)
        if "carrying" in uses:
            out["carrying"] = self.carrying[..., None].astype(np.float64)
        return out

    @property
    def observations(self) -> np.ndarray:
        """(M, N, obs_dim) float32: the task's observation parts (brightness, (D, theta), ...)."""
        return self.task.compose(self.parts())

    @property
    def arena_done(self) -> np.ndarray:
        """(M,) bool: the arena's episode reached cfg.episode_steps."""
        return self.arena_steps >= self.cfg.episode_steps

    @property
    def done(self) -> bool:
        """True when every arena's episode reached cfg.episode_steps."""
        return bool(self.arena_done.all())

    @property
    def sim_time(self) -> float:
        """Simulated seconds since the last full reset."""
        return self.step_count * self.cfg.control_period

    def episode_metrics(self) -> list[dict[str, Any]]:
        """Task metrics of each arena's current episode so far (one dict per arena)."""
        cfg = self.cfg
        dt = cfg.control_period
        out: list[dict[str, Any]] = []
        for m in range(self.num_arenas):
            steps = int(self.arena_steps[m])
            returns = [float(r) for r in self.episode_returns[m]]
            d: dict[str, Any] = {
                "task": cfg.task, "arena": m, "episode": int(self.arena_episode[m]), "seed": self.seed,
                "steps": steps, "duration_s": steps * dt,
                "episode_return": returns, "episode_return_mean": float(np.mean(returns)),
                "path_length_m": [float(p) for p in self.path_length[m]],
            }
            d.update(self.task.episode_metrics(self, m))
            out.append(d)
        return out
