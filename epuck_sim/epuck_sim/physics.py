"""pymunk physics of M arenas x N E-pucks in ONE pymunk Space.

Arenas sit side by side, far enough apart that nothing crosses between them, so a single
``space.step`` advances all of them. Each robot is a dynamic disc driven through its own
kinematic control body by a pivot joint and a gear joint, both velocity-only
(``max_bias = 0``) and force-limited (pymunk's "tank" pattern): the contact solver keeps the
last word, so commands never push robots through walls, boxes or each other. Reading poses
and writing control velocities goes through ``pymunk.batch`` in one call each, so the step
has no per-robot Python loop. Boxes are static squares on the space's static body; a
collected box's shape is removed. ``collision_slop`` is in metres (pymunk's 0.1 default
assumes pixels).
"""
from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb

from .config import SimConfig
from .constants import ROBOT_MASS, ROBOT_RADIUS

WALL_THICKNESS: float = 0.10
"""Walls are segments of radius WALL_THICKNESS / 2 whose inner face is the arena edge."""
ARENA_GAP: float = 1.0
"""Free space (m) between neighbouring arenas in the shared space."""
PIVOT_MAX_FORCE: float = 2.0
"""N; accelerates the 0.16 kg robot to full speed in about 20 ms (a third of a step)."""
GEAR_MAX_TORQUE: float = 0.02
"""N m; full yaw rate within about one control step (moment of inertia 1.1e-4 kg m^2)."""
ROBOT_FRICTION: float = 0.3
STATIC_FRICTION: float = 0.5
SOLVER_ITERATIONS: int = 10

_DISABLED = pymunk.ShapeFilter(categories=0, mask=0)
_ENABLED = pymunk.ShapeFilter()
_READ_FIELDS = pb.BodyFields.ANGLE | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_WRITE_FIELDS = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_PLACE_FIELDS = _READ_FIELDS


class SwarmPhysics:
    """All arenas of a :class:`~epuck_sim.world.SwarmWorld` in one pymunk Space."""

    def __init__(self, cfg: SimConfig, num_arenas: int) -> None:
        if num_arenas < 1:
            raise ValueError(f"SwarmPhysics: num_arenas must be >= 1 (got {num_arenas})")
        self.cfg = cfg
        self.num_arenas = num_arenas
        self.num_robots = cfg.num_robots
        self.dt = cfg.control_period / cfg.physics_substeps
        pitch = cfg.arena_size + 2 * WALL_THICKNESS + ARENA_GAP
        cols = int(math.ceil(math.sqrt(num_arenas)))
        idx = np.arange(num_arenas)
        self.offsets = np.stack([(idx % cols) * pitch, (idx // cols) * pitch], axis=-1).astype(np.float64)
        self._build()

    # -- construction ----------------------------------------------------------------------
    def _build(self) -> None:
        cfg = self.cfg
        space = pymunk.Space()
        space.iterations = SOLVER_ITERATIONS
        space.collision_slop = cfg.collision_slop
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        self.space = space
        for m in range(self.num_arenas):
            self._add_walls(m)
        moment = pymunk.moment_for_circle(ROBOT_MASS, 0.0, ROBOT_RADIUS)
        self.robot_bodies: list[pymunk.Body] = []
        self.control_bodies: list[pymunk.Body] = []
        for m in range(self.num_arenas):
            for n in range(self.num_robots):
                body = pymunk.Body(ROBOT_MASS, moment)
                body.position = (float(self.offsets[m, 0]), float(self.offsets[m, 1]))
                shape = pymunk.Circle(body, ROBOT_RADIUS)
                shape.friction = ROBOT_FRICTION
                shape.elasticity = 0.0
                control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                control.position = body.position
                pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
                pivot.max_bias = 0.0
                pivot.max_force = PIVOT_MAX_FORCE
                gear = pymunk.GearJoint(control, body, 0.0, 1.0)
                gear.max_bias = 0.0
                gear.max_force = GEAR_MAX_TORQUE
                space.add(body, shape, control, pivot, gear)
                self.robot_bodies.append(body)
                self.control_bodies.append(control)
        self.box_shapes: list[list[pymunk.Poly]] = [self._add_box_slots(m) for m in range(self.num_arenas)]
        self._index_rows()

    def _add_walls(self, m: int) -> None:
        h = 0.5 * self.cfg.arena_size
        r = 0.5 * WALL_THICKNESS
        e = h + WALL_THICKNESS
        ox, oy = self.offsets[m]
        sb = self.space.static_body
        segs = [((h + r, -e), (h + r, e)), ((-h - r, -e), (-h - r, e)),
                ((-e, h + r), (e, h + r)), ((-e, -h - r), (e, -h - r))]
        for (ax, ay), (bx, by) in segs:
            wall = pymunk.Segment(sb, (ox + ax, oy + ay), (ox + bx, oy + by), r)
            wall.friction = STATIC_FRICTION
            wall.elasticity = 0.0
            self.space.add(wall)

    def _add_box_slots(self, m: int) -> list[pymunk.Poly]:
        """Create arena m's box shapes once, disabled; layouts move and enable them."""
        slots = []
        half = 0.5 * self.cfg.box_size
        ox, oy = self.offsets[m]
        for _ in range(self.cfg.effective_num_boxes):
            verts = [(ox - half, oy - half), (ox + half, oy - half), (ox + half, oy + half), (ox - half, oy + half)]
            shape = pymunk.Poly(self.space.static_body, verts, radius=0.0)
            shape.friction = STATIC_FRICTION
            shape.elasticity = 0.0
            shape.filter = _DISABLED
            self.space.add(shape)
            slots.append(shape)
        return slots

    def _index_rows(self) -> None:
        """Find each robot's and control body's row in pymunk.batch's native body order."""
        buf = pb.Buffer()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).copy()
        row_of = {int(i): r for r, i in enumerate(ids)}
        self._rows_robot = np.array([row_of[b.id] for b in self.robot_bodies], dtype=np.intp)
        self._rows_control = np.array([row_of[b.id] for b in self.control_bodies], dtype=np.intp)
        self._num_rows = len(ids)
        rl = pb.get_body_layout(_READ_FIELDS)
        wl = pb.get_body_layout(_WRITE_FIELDS)
        self._rstride = rl.float_stride
        self._ri_angle = rl[pb.BodyFields.ANGLE][0]
        self._ri_pos = rl[pb.BodyFields.POSITION][0]
        self._ri_vel = rl[pb.BodyFields.VELOCITY][0]
        self._ri_avel = rl[pb.BodyFields.ANGULAR_VELOCITY][0]
        self._wstride = wl.float_stride
        self._wi_vel = wl[pb.BodyFields.VELOCITY][0]
        self._wi_avel = wl[pb.BodyFields.ANGULAR_VELOCITY][0]
        self._read_buf = pb.Buffer()
        self._write_buf = pb.Buffer()
        self._write = np.zeros((self._num_rows, self._wstride), dtype=np.float64)
        self._rows = np.zeros((self._num_rows, self._rstride), dtype=np.float64)
        self._rows_fresh = False
        # robots and their control bodies were added alternately, so their rows are usually
        # a regular stride: use basic slicing (views) instead of fancy indexing then
        self._robot_sel = _as_slice(self._rows_robot)
        self._control_sel = _as_slice(self._rows_control)

    def rebuild(self) -> None:
        """Throw the space away and build a fresh one (used on every full reset, so that no
        contact cache or spatial-index history leaks from earlier episodes)."""
        self._build()

    # -- state access ----------------------------------------------------------------------
    def _read_rows(self) -> np.ndarray:
        """All bodies' (angle, x, y, vx, vy, w) rows, copied out of pymunk (cached until the
        space changes)."""
        if not self._rows_fresh:
            buf = self._read_buf
            buf.clear()
            pb.get_space_bodies(self.space, _READ_FIELDS, buf)
            src = np.frombuffer(buf.float_buf(), dtype=np.float64)
            self._rows[...] = src.reshape(self._num_rows, self._rstride)
            self._rows_fresh = True
        return self._rows

    def velocities(self) -> np.ndarray:
        """Robot velocities (M, N, 3) = (vx, vy, yaw rate) in m/s, rad/s (arena axes)."""
        rows = self._read_rows()[self._robot_sel]
        out = np.empty((self.num_arenas, self.num_robots, 3), dtype=np.float64)
        out[..., 0:2] = rows[:, self._ri_vel:self._ri_vel + 2].reshape(self.num_arenas, self.num_robots, 2)
        out[..., 2] = rows[:, self._ri_avel].reshape(self.num_arenas, self.num_robots)
        return out

    def poses(self) -> np.ndarray:
        """Robot poses (M, N, 3) in each arena's own frame, yaw wrapped to [-pi, pi)."""
        return self._rows_to_poses(self._read_rows()[self._robot_sel])

    def _rows_to_poses(self, rows: np.ndarray) -> np.ndarray:
        mn = (self.num_arenas, self.num_robots)
        out = np.empty((*mn, 3), dtype=np.float64)
        out[..., 0:2] = rows[:, self._ri_pos:self._ri_pos + 2].reshape(*mn, 2) - self.offsets[:, None, :]
        yaw = rows[:, self._ri_angle].reshape(mn)
        out[..., 2] = (yaw + np.pi) % (2.0 * np.pi) - np.pi
        return out

    # -- stepping --------------------------------------------------------------------------
    def step(self, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Advance one control period with commands v, w (M, N) (already clipped and finite).

        The control body moves along the robot's mid-step heading (yaw + w dt / 2), which is
        the chord direction of the commanded arc, and turns at w. Returns the new poses.
        """
        rows = self._read_rows()
        yaw = rows[self._robot_sel, self._ri_angle]
        vf = v.reshape(-1)
        wf = w.reshape(-1)
        heading = yaw + 0.5 * wf * self.cfg.control_period
        write = self._write
        # untouched rows keep their current velocities (the solver's state)
        write[:, self._wi_vel:self._wi_vel + 2] = rows[:, self._ri_vel:self._ri_vel + 2]
        write[:, self._wi_avel] = rows[:, self._ri_avel]
        rc = self._control_sel
        write[rc, self._wi_vel] = vf * np.cos(heading)
        write[rc, self._wi_vel + 1] = vf * np.sin(heading)
        write[rc, self._wi_avel] = wf
        self._write_buf.set_float_buf(write.reshape(-1))
        pb.set_space_bodies(self.space, _WRITE_FIELDS, self._write_buf)
        self._rows_fresh = False
        step = self.space.step
        dt = self.dt
        for _ in range(self.cfg.physics_substeps):
            step(dt)
        return self.poses()

    # -- layout ----------------------------------------------------------------------------
    def place_robots(self, m: int, poses: np.ndarray) -> None:
        """Teleport arena m's robots to poses (N, 3) (arena frame) and stop them."""
        self.place_robots_many(np.array([m]), np.asarray(poses, dtype=np.float64)[None])

    def place_robots_many(self, arenas: np.ndarray, poses: np.ndarray) -> None:
        """Teleport the robots of several arenas at once: poses (len(arenas), N, 3), arena
        frame. Robots and their control bodies are put on the pose and stopped, in one
        batched write (every other body is rewritten with its own current values)."""
        rows = self._read_rows().copy()
        n = self.num_robots
        idx = (np.asarray(arenas, dtype=np.intp)[:, None] * n + np.arange(n)[None, :]).reshape(-1)
        world_xy = (poses[..., :2] + self.offsets[np.asarray(arenas)][:, None, :]).reshape(-1, 2)
        yaw = poses[..., 2].reshape(-1)
        for sel in (self._rows_robot[idx], self._rows_control[idx]):
            rows[sel, self._ri_pos:self._ri_pos + 2] = world_xy
            rows[sel, self._ri_angle] = yaw
            rows[sel, self._ri_vel:self._ri_vel + 2] = 0.0
            rows[sel, self._ri_avel] = 0.0
        self._place_rows = rows                     # keep the memory alive while pymunk reads it
        self._place_buf = pb.Buffer()
        self._place_buf.set_float_buf(rows.reshape(-1))
        pb.set_space_bodies(self.space, _PLACE_FIELDS, self._place_buf)
        self._rows_fresh = False

    def set_boxes(self, m: int, boxes: np.ndarray) -> None:
        """Move arena m's boxes to squares centred at boxes (B, 2) (arena frame) and enable
        them; B must be cfg.effective_num_boxes."""
        slots = self.box_shapes[m]
        if len(boxes) != len(slots):
            raise ValueError(f"SwarmPhysics.set_boxes: expected {len(slots)} boxes (got {len(boxes)})")
        half = 0.5 * self.cfg.box_size
        ox, oy = self.offsets[m]
        for shape, (bx, by) in zip(slots, boxes):
            cx, cy = float(bx + ox), float(by + oy)
            shape.unsafe_set_vertices([(cx - half, cy - half), (cx + half, cy - half),
                                       (cx + half, cy + half), (cx - half, cy + half)])
            shape.filter = _ENABLED
            self.space.reindex_shape(shape)

    def remove_boxes(self, collected: np.ndarray) -> None:
        """Take the boxes flagged in collected (M, B) bool out of the collision pipeline."""
        for m, b in zip(*np.nonzero(collected)):
            self.box_shapes[m][b].filter = _DISABLED

    def box_enabled(self) -> np.ndarray:
        """(M, B) bool: which box shapes currently collide (for tests)."""
        return np.array([[s.filter.mask != 0 for s in slots] for slots in self.box_shapes], dtype=bool).reshape(
            self.num_arenas, self.cfg.effective_num_boxes)


def _as_slice(rows: np.ndarray) -> slice | np.ndarray:
    """A slice equal to the index array rows when it is an arithmetic progression."""
    if len(rows) >= 2:
        step = int(rows[1] - rows[0])
        if step > 0 and np.array_equal(rows, np.arange(rows[0], rows[0] + step * len(rows), step)):
            return slice(int(rows[0]), int(rows[0]) + step * len(rows), step)
    elif len(rows) == 1:
        return slice(int(rows[0]), int(rows[0]) + 1)
    return rows


def penetrations(cfg: SimConfig, poses: np.ndarray, boxes: np.ndarray, present: np.ndarray
                 ) -> dict[str, np.ndarray]:
    """Overlap depths (m, >= 0) of a state, for tests and benchmarks.

    poses (M, N, 3), boxes (M, B, 2), present (M, B) bool -> {"wall": (M, N) how far each
    robot's disc reaches past the nearest wall, "robot": (M, N, N) pairwise disc overlap,
    "box": (M, N, B) disc-into-square overlap (0 for absent boxes)}.
    """
    half = 0.5 * cfg.arena_size
    xy = poses[..., :2]
    wall = np.maximum(np.abs(xy).max(axis=-1) + ROBOT_RADIUS - half, 0.0)
    d = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    robot = np.maximum(2 * ROBOT_RADIUS - d, 0.0)
    n = poses.shape[1]
    robot[:, np.arange(n), np.arange(n)] = 0.0
    rel = np.abs(xy[:, :, None, :] - boxes[:, None, :, :]) - 0.5 * cfg.box_size      # (M, N, B, 2)
    outside = np.linalg.norm(np.maximum(rel, 0.0), axis=-1)
    inside = np.minimum(rel.max(axis=-1), 0.0)        # negative depth of a centre inside the square
    box = np.maximum(ROBOT_RADIUS - outside - inside, 0.0) * present[:, None, :]
    return {"wall": wall, "robot": robot, "box": box}
