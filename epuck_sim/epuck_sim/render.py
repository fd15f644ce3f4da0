"""Render arena states to scale, for people: a PNG of one state, an animated GIF of an episode.

The renderer draws from plain arrays (an `ArenaFrame`), not from the simulator, so the same
code renders a live `SwarmWorld` (via `frame_from_world`) and states read back from a bag.
Matplotlib runs on its Agg canvas directly (no pyplot, no GUI, no global backend switch).
Everything is in metres in the `arena` frame (REP-103: x right on the page, y up).
"""
from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

from .config import SimConfig
from .constants import ARENA_SIZE, ROBOT_RADIUS, SENSOR_HEADINGS_DEG
from .tasks import get_task

DEFAULT_SENSOR_HEADINGS_DEG: tuple[float, ...] = SENSOR_HEADINGS_DEG
DEFAULT_HALF_SIZE: float = ARENA_SIZE / 2
DEFAULT_ROBOT_RADIUS: float = ROBOT_RADIUS
DEFAULT_BOX_SIZE: float = SimConfig.box_size
"""Side (m) of a box when a frame does not say (the simulator's default)."""

# Rays drawn for the light sensors: length from the body edge = MIN + SPAN * brightness (m).
_RAY_MIN_M = 0.012
_RAY_SPAN_M = 0.10
_HALO_DIAMETER_M = 0.16
"""Diameter of the glow drawn round a lit box (m)."""


def _as_array(name: str, value: Any, shape_tail: tuple[int, ...], dtype: Any) -> np.ndarray:
    """Convert `value` to an array whose trailing dims are `shape_tail`, or raise naming `name`."""
    arr = np.asarray(value, dtype=dtype)
    ndim = 1 + len(shape_tail)
    if arr.size == 0 and arr.ndim <= ndim:
        arr = arr.reshape((0,) + shape_tail)
    if arr.ndim != ndim or tuple(arr.shape[1:]) != shape_tail:
        want = "(n, " + ", ".join(str(s) for s in shape_tail) + ")" if shape_tail else "(n,)"
        raise ValueError(f"ArenaFrame.{name}: expected shape {want}, got {arr.shape}")
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise ValueError(f"ArenaFrame.{name}: contains NaN or infinite values")
    return arr


@dataclass(frozen=True, eq=False)
class ArenaFrame:
    """One arena state as plain arrays: everything the renderer needs, nothing simulator-specific.

    poses: (N, 3) x, y, yaw (m, rad); boxes: (B, 2); box_collected: (B,) bool;
    brightness: optional (N, 8) in [0, 1]; flags: optional (N,) bool (box found / inside P);
    trails: optional (N, T, 2) past positions, drawn as paths (Fig. 9 of the paper).
    """

    task: str
    poses: np.ndarray
    step: int = 0
    time_s: float = 0.0
    names: tuple[str, ...] = ()
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    box_collected: np.ndarray = field(default_factory=lambda: np.zeros((0,), dtype=bool))
    goal_center: tuple[float, float] | None = None
    goal_radius: float = 0.0
    brightness: np.ndarray | None = None
    flags: np.ndarray | None = None
    trails: np.ndarray | None = None
    half_size: float = DEFAULT_HALF_SIZE
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    box_size: float = DEFAULT_BOX_SIZE
    episode_steps: int | None = None
    sensor_headings_deg: tuple[float, ...] = DEFAULT_SENSOR_HEADINGS_DEG

    def __post_init__(self) -> None:
        poses = _as_array("poses", self.poses, (3,), np.float64)
        n = poses.shape[0]
        object.__setattr__(self, "poses", poses)
        names = tuple(self.names) if self.names else tuple(f"epuck_{i}" for i in range(n))
        if len(names) != n:
            raise ValueError(f"ArenaFrame.names: {len(names)} names for {n} robots")
        object.__setattr__(self, "names", names)
        boxes = _as_array("boxes", self.boxes, (2,), np.float64)
        object.__setattr__(self, "boxes", boxes)
        collected = np.asarray(self.box_collected, dtype=bool).reshape(-1)
        if collected.shape[0] != boxes.shape[0]:
            raise ValueError(
                f"ArenaFrame.box_collected: {collected.shape[0]} entries for {boxes.shape[0]} boxes")
        object.__setattr__(self, "box_collected", collected)
        k = len(self.sensor_headings_deg)
        if self.brightness is not None:
            b = _as_array("brightness", self.brightness, (k,), np.float64)
            if b.shape[0] != n:
                raise ValueError(f"ArenaFrame.brightness: {b.shape[0]} rows for {n} robots")
            object.__setattr__(self, "brightness", np.clip(b, 0.0, 1.0))
        if self.flags is not None:
            f = np.asarray(self.flags, dtype=bool).reshape(-1)
            if f.shape[0] != n:
                raise ValueError(f"ArenaFrame.flags: {f.shape[0]} entries for {n} robots")
            object.__setattr__(self, "flags", f)
        if self.trails is not None:
            t = np.asarray(self.trails, dtype=np.float64)
            if t.ndim != 3 or t.shape[0] != n or t.shape[2] != 2:
                raise ValueError(f"ArenaFrame.trails: expected shape ({n}, T, 2), got {t.shape}")
            object.__setattr__(self, "trails", t)
        if self.goal_center is not None:
            gx, gy = (float(v) for v in self.goal_center)
            object.__setattr__(self, "goal_center", (gx, gy))
        for name in ("half_size", "robot_radius", "box_size"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ArenaFrame.{name}: must be a positive finite number, got {value}")


def frame_from_world(world: Any, arena: int = 0, trails: np.ndarray | None = None) -> ArenaFrame:
    """Snapshot arena `arena` of a `SwarmWorld` as an `ArenaFrame` (arrays are copied)."""
    return ArenaFrame(**world_snapshot(world, arena), trails=trails)


def world_snapshot(world: Any, arena: int = 0) -> dict[str, Any]:
    """ArenaFrame keyword arguments for arena `arena` of a `SwarmWorld`: copies, not validated.

    A few microseconds: what `EpisodeRecorder` stores per step (validation waits for rendering).
    """
    m = world.num_arenas
    if not 0 <= arena < m:
        raise IndexError(f"arena index {arena} out of range: the world has {m} arena(s)")
    cfg = world.cfg
    step = int(world.arena_steps[arena])
    task = cfg.task_spec
    return dict(
        task=cfg.task,
        poses=world.poses[arena].copy(),
        step=step,
        time_s=step * cfg.control_period,
        names=robot_names(world.num_robots),
        boxes=world.boxes[arena].copy(),
        box_collected=world.box_collected[arena].copy(),
        goal_center=cfg.goal_center if task.uses_goal else None,
        goal_radius=cfg.goal_radius if task.uses_goal else 0.0,
        # A task that does not see the lights (navigation) has none: its sensors read dark
        # everywhere, so they are not drawn.
        brightness=world.brightness[arena].copy() if task.sees_light else None,
        flags=world.flags[arena].copy(),
        half_size=cfg.arena_size / 2,
        robot_radius=ROBOT_RADIUS,
        box_size=cfg.box_size,
        episode_steps=cfg.episode_steps,
    )


def frame_from_description(description: dict[str, Any], poses: np.ndarray, step: int = 0,
                           raw_light: np.ndarray | None = None, flags: np.ndarray | None = None,
                           box_collected: np.ndarray | None = None,
                           trails: np.ndarray | None = None) -> ArenaFrame:
    """Build a frame from recorded data: the `/arena/description` dict plus per-step arrays.

    poses (N, 3) from the robots' `pose` topics; raw_light (N, 8) raw e-puck counts
    (4095 = dark) as published on `ls0..ls7`; flags (N,) from `task_flag`; box_collected
    (B,) if known (default: every box lit). Optional `arena_size` / `box_size` keys of the
    description are honoured. Missing fields raise KeyError naming them.
    """
    from .light import raw_to_brightness

    for key in ("task", "robots", "boxes", "goal", "control_period", "episode_steps"):
        if key not in description:
            raise KeyError(f"arena description has no field {key!r}")
    task = str(description["task"])
    spec = get_task(task)
    boxes = np.asarray(description["boxes"], dtype=np.float64).reshape(-1, 2)
    goal = description["goal"]
    brightness = None
    if raw_light is not None and spec.sees_light:
        brightness = raw_to_brightness(raw_light)
    return ArenaFrame(
        task=task,
        poses=poses,
        step=int(step),
        time_s=int(step) * float(description["control_period"]),
        names=tuple(description["robots"]),
        boxes=boxes,
        box_collected=np.zeros(len(boxes), bool) if box_collected is None else box_collected,
        goal_center=tuple(goal["center"]) if spec.uses_goal else None,
        goal_radius=float(goal["radius"]) if spec.uses_goal else 0.0,
        brightness=brightness,
        flags=flags,
        trails=trails,
        half_size=float(description.get("arena_size", ARENA_SIZE)) / 2,
        box_size=float(description.get("box_size", DEFAULT_BOX_SIZE)),
        episode_steps=int(description["episode_steps"]),
    )


def robot_names(num_robots: int) -> tuple[str, ...]:
    """Robot names as on the ROS graph: epuck_0 .. epuck_{N-1}."""
    return tuple(f"epuck_{i}" for i in range(num_robots))


class ArenaRenderer:
    """Draws `ArenaFrame`s into RGB arrays with one reusable Agg figure (fast for GIFs).

    The static layer (axes, walls, goal area, legend, colour bar) is built once per arena
    layout; each frame only replaces the moving artists (boxes, paths, rays, robots, title).
    """

    def __init__(self, width_px: int = 800, show_sensors: bool = True, show_names: bool = True,
                 show_trails: bool = True) -> None:
        if width_px < 200:
            raise ValueError(f"width_px must be at least 200, got {width_px}")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.show_sensors = show_sensors
        self.show_names = show_names
        self.show_trails = show_trails
        # A fixed 8-inch layout whose dpi sets the pixel size: every width looks the same, scaled.
        width_in = 8.0
        aspect = 1.04  # figure height / width: room for the title above and the legend below
        self._fig = Figure(figsize=(width_in, width_in * aspect), dpi=width_px / width_in)
        self._canvas = FigureCanvasAgg(self._fig)
        ax_w = 0.74
        ax_h = ax_w / aspect  # a square axes box, so aspect="equal" leaves no gaps
        self._ax = self._fig.add_axes((0.10, 0.16, ax_w, ax_h))
        self._cax = self._fig.add_axes((0.87, 0.16, 0.022, ax_h))
        self._cmap = _brightness_cmap()
        self._title = self._fig.text(0.47, 0.94, "", ha="center", va="top", fontsize=11, animated=True)
        self._layout_key: tuple | None = None
        self._dynamic: list[Any] = []
        self._background: Any = None
        self._pt_per_m = 1.0

    @property
    def size(self) -> tuple[int, int]:
        """(height, width) in pixels of the images `draw` returns."""
        w, h = self._canvas.get_width_height()
        return h, w

    def draw(self, frame: ArenaFrame) -> np.ndarray:
        """Render `frame` and return an (H, W, 3) uint8 RGB image."""
        sensors = self.show_sensors and frame.brightness is not None
        key = (frame.task, frame.half_size, frame.goal_center, frame.goal_radius, sensors,
               frame.boxes.shape[0] > 0)
        if key != self._layout_key:
            self._setup(frame, sensors)
            self._layout_key = key
        for artist in self._dynamic:
            artist.remove()
        self._dynamic = []
        ax = self._ax
        self._draw_boxes(ax, frame)
        if self.show_trails and frame.trails is not None:
            self._draw_trails(ax, frame)
        if sensors:
            self._draw_sensors(ax, frame)
        self._draw_robots(ax, frame)
        steps = f"{frame.step}/{frame.episode_steps}" if frame.episode_steps else f"{frame.step}"
        self._title.set_text(f"{frame.task}  |  step {steps}  |  t = {frame.time_s:.2f} s\n"
                             f"{_task_summary(frame)}")
        # Blit: paste the cached static layer, then draw only the moving artists on top.
        self._canvas.restore_region(self._background)
        for artist in sorted(self._dynamic, key=lambda a: a.get_zorder()):
            ax.draw_artist(artist)
        self._fig.draw_artist(self._title)
        rgba = np.asarray(self._canvas.buffer_rgba())
        return np.array(rgba[..., :3])

    def close(self) -> None:
        """Release the figure; the renderer cannot draw afterwards."""
        self._fig.clear()
        self._dynamic = []
        self._layout_key = None

    # -- static layer -----------------------------------------------------------------------
    def _setup(self, frame: ArenaFrame, sensors: bool) -> None:
        from matplotlib.patches import Circle, Rectangle

        ax = self._ax
        ax.cla()
        self._dynamic = []
        h = frame.half_size
        pad = 0.06 * h
        ax.set_xlim(-h - pad, h + pad)
        ax.set_ylim(-h - pad, h + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, color="#d8d8d8", lw=0.5, zorder=0)
        ax.set_axisbelow(True)
        # Floor below the grid, walls above it.
        ax.add_patch(Rectangle((-h, -h), 2 * h, 2 * h, facecolor="#f4f4f0", edgecolor="none", zorder=-1))
        ax.add_patch(Rectangle((-h, -h), 2 * h, 2 * h, facecolor="none", edgecolor="#303030",
                               linewidth=4, zorder=1.5))
        if frame.goal_center is not None:
            gx, gy = frame.goal_center
            ax.add_patch(Circle((gx, gy), frame.goal_radius, facecolor="#ffe14d", edgecolor="#b59a00",
                                alpha=0.8, linewidth=1.5, zorder=1))
            ax.text(gx, gy, "P", ha="center", va="center", fontsize=16, fontweight="bold",
                    color="#6b5a00", zorder=2)
        ax.legend(handles=self._legend_handles(frame), loc="upper center", bbox_to_anchor=(0.5, -0.08),
                  ncol=3, fontsize=8, frameon=False)
        self._cax.cla()
        if sensors:
            from matplotlib.cm import ScalarMappable
            from matplotlib.colors import Normalize

            self._cax.set_visible(True)
            cb = self._fig.colorbar(ScalarMappable(Normalize(0, 1), self._cmap), cax=self._cax)
            cb.set_label("light sensor brightness (0 dark, 1 bright)", fontsize=8)
            cb.ax.tick_params(labelsize=7)
        else:
            self._cax.set_visible(False)
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(self._fig.bbox)
        # Points per metre on screen, to size scatter markers in metres.
        self._pt_per_m = ax.get_window_extent().width * 72.0 / self._fig.dpi / (2 * (h + pad))

    def _legend_handles(self, frame: ArenaFrame) -> list[Any]:
        """Proxy artists for every kind of thing the frames of this layout can show."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles: list[Any] = [Patch(facecolor="none", edgecolor="#303030", linewidth=3, label="walls")]
        if frame.boxes.shape[0] > 0:
            handles.append(Patch(facecolor="#ff9f1c", edgecolor="#8a4b00", label="box (lit)"))
            handles.append(Patch(facecolor="none", edgecolor="#9a9a9a", linestyle="--", label="box (collected)"))
        if frame.goal_center is not None:
            handles.append(Patch(facecolor="#ffe14d", edgecolor="#b59a00", label="goal area P"))
        handles.append(Line2D([], [], marker="o", ls="none", mfc="#4c72b0", mec="black", ms=8,
                              label="robot (arrow = heading)"))
        flag_meaning = get_task(frame.task).flag_meaning
        handles.append(Line2D([], [], marker="o", ls="none", mfc="white", mec="#00c853", mew=2.5, ms=8,
                              label=f"task flag ({flag_meaning})"))
        if self.show_trails:
            handles.append(Line2D([], [], color="#4c72b0", lw=1.2, alpha=0.6, marker="o", mfc="white",
                                  markevery=[0], ms=4, label="path (o = start)"))
        return handles

    # -- moving layer -----------------------------------------------------------------------
    def _keep(self, artist: Any) -> Any:
        artist.set_animated(True)  # drawn by blitting only, never into the cached background
        self._dynamic.append(artist)
        return artist

    def _draw_boxes(self, ax: Any, frame: ArenaFrame) -> None:
        if frame.boxes.shape[0] == 0:
            return
        from matplotlib.collections import LineCollection, PatchCollection
        from matplotlib.patches import Rectangle

        s = frame.box_size
        lit = ~frame.box_collected
        squares = [Rectangle((x - s / 2, y - s / 2), s, s) for x, y in frame.boxes]
        if lit.any():
            pts = frame.boxes[lit]
            # Soft halo: the box is a point light.
            halo_pt = _HALO_DIAMETER_M * self._pt_per_m
            self._keep(ax.scatter(pts[:, 0], pts[:, 1], s=halo_pt ** 2, color="#ffd23f", alpha=0.35,
                                  linewidths=0, zorder=2))
            self._keep(ax.add_collection(PatchCollection(
                [sq for sq, on in zip(squares, lit) if on], facecolor="#ff9f1c", edgecolor="#8a4b00",
                linewidth=1.2, zorder=3)))
        if (~lit).any():
            done = frame.boxes[~lit]
            self._keep(ax.add_collection(PatchCollection(
                [sq for sq, on in zip(squares, lit) if not on], facecolor="none", edgecolor="#9a9a9a",
                linestyle="--", linewidth=1.0, zorder=2)))
            crosses = np.stack([done - s / 2, done + s / 2], axis=1)  # (K, 2, 2) diagonal strokes
            self._keep(ax.add_collection(LineCollection(crosses, colors="#9a9a9a", linewidths=0.8, zorder=2)))

    def _draw_trails(self, ax: Any, frame: ArenaFrame) -> None:
        from matplotlib.collections import LineCollection

        trails = [t for t in frame.trails if t.shape[0] > 1]
        if trails:
            colors = [_robot_color(i) for i, t in enumerate(frame.trails) if t.shape[0] > 1]
            self._keep(ax.add_collection(LineCollection(trails, colors=colors, linewidths=1.2, alpha=0.6,
                                                        zorder=3)))
            starts = np.array([t[0] for t in trails])
            self._keep(ax.scatter(starts[:, 0], starts[:, 1], s=18, facecolors="white", edgecolors=colors,
                                  linewidths=1.2, zorder=3.5))

    def _draw_sensors(self, ax: Any, frame: ArenaFrame) -> None:
        from matplotlib.collections import LineCollection

        r = frame.robot_radius
        headings = np.deg2rad(np.asarray(frame.sensor_headings_deg))
        ang = frame.poses[:, 2:3] + headings[None, :]  # (N, 8)
        unit = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        start = frame.poses[:, None, :2] + r * unit
        end = start + (_RAY_MIN_M + _RAY_SPAN_M * frame.brightness)[..., None] * unit
        lc = LineCollection(np.stack([start, end], axis=2).reshape(-1, 2, 2), cmap=self._cmap,
                            linewidths=1.8, zorder=4)
        lc.set_array(frame.brightness.reshape(-1))
        lc.set_clim(0.0, 1.0)
        self._keep(ax.add_collection(lc))

    def _draw_robots(self, ax: Any, frame: ArenaFrame) -> None:
        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Circle

        n = frame.poses.shape[0]
        r = frame.robot_radius
        flags = frame.flags if frame.flags is not None else np.zeros(n, bool)
        bodies = PatchCollection([Circle((x, y), r) for x, y in frame.poses[:, :2]],
                                 facecolor=[_robot_color(i) for i in range(n)],
                                 edgecolor=["#00c853" if f else "black" for f in flags],
                                 linewidth=[2.5 if f else 1.0 for f in flags], zorder=5)
        self._keep(ax.add_collection(bodies))
        tip = 3.0 * r
        yaw = frame.poses[:, 2]
        self._keep(ax.quiver(frame.poses[:, 0], frame.poses[:, 1], tip * np.cos(yaw), tip * np.sin(yaw),
                             angles="xy", scale_units="xy", scale=1.0, width=0.005, headwidth=3.5,
                             headlength=4.0, headaxislength=3.5, color="black", zorder=6))
        if self.show_names:
            for (x, y, _), name in zip(frame.poses, frame.names):
                self._keep(ax.annotate(name, (x, y), xytext=(0, 9), textcoords="offset points",
                                       ha="center", va="bottom", fontsize=7, zorder=7,
                                       bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7)))


def _task_summary(frame: ArenaFrame) -> str:
    """One line of task progress for the title."""
    return get_task(frame.task).summary(frame)


def _robot_color(i: int) -> str:
    palette = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3",
               "#937860", "#da8bc3", "#8c8c8c", "#ccb974", "#64b5cd")
    return palette[i % len(palette)]


def _brightness_cmap() -> Any:
    from matplotlib import colormaps

    return colormaps["plasma"]


# -- public helpers ------------------------------------------------------------------------

def render_frame(frame: ArenaFrame, path: str | os.PathLike | None = None, show_sensors: bool = True,
                 width_px: int = 800) -> np.ndarray:
    """Render one `ArenaFrame` to an RGB array; also write a PNG when `path` is given."""
    if path is not None and Path(path).suffix.lower() != ".png":
        raise ValueError(f"PNG path must end in .png: {path}")
    renderer = ArenaRenderer(width_px=width_px, show_sensors=show_sensors)
    try:
        image = renderer.draw(frame)
    finally:
        renderer.close()
    if path is not None:
        _write_png(image, path)
    return image


def render_state(world: Any, arena: int = 0, path: str | os.PathLike | None = None,
                 show_sensors: bool = True, trails: np.ndarray | None = None,
                 width_px: int = 800) -> np.ndarray:
    """Render arena `arena` of a `SwarmWorld` to an (H, W, 3) uint8 image; PNG written if `path`."""
    return render_frame(frame_from_world(world, arena, trails=trails), path=path,
                        show_sensors=show_sensors, width_px=width_px)


def _write_png(image: np.ndarray, path: str | os.PathLike) -> None:
    import imageio.v3 as iio

    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ValueError(f"PNG path must end in .png: {p}")
    p.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(p, image)


def episode_starts(frames: Sequence[ArenaFrame]) -> list[int]:
    """Index of the first frame of the episode each frame belongs to.

    An episode boundary is where the step counter goes back (a reset between recorded frames)
    or the number of robots changes.
    """
    starts: list[int] = []
    start = 0
    for i, frame in enumerate(frames):
        if i > 0 and (frame.step < frames[i - 1].step or frame.poses.shape != frames[i - 1].poses.shape):
            start = i
        starts.append(start)
    return starts


class _TrailIndex:
    """Robot positions of a frame sequence, stacked once per episode so a trail is a cheap slice."""

    def __init__(self, frames: Sequence[ArenaFrame]) -> None:
        self.starts = episode_starts(frames)
        self._xy: dict[int, np.ndarray] = {}  # episode start -> (N, T, 2)
        bounds = sorted(set(self.starts)) + [len(frames)]
        for a, b in zip(bounds[:-1], bounds[1:]):
            self._xy[a] = np.stack([f.poses[:, :2] for f in frames[a:b]], axis=1)

    def trail(self, i: int) -> np.ndarray:
        """(N, T, 2) path of every robot from its episode's first frame up to frame i."""
        start = self.starts[i]
        return self._xy[start][:, : i - start + 1]


def with_trails(frames: Sequence[ArenaFrame]) -> list[ArenaFrame]:
    """Copy of `frames` where each frame carries the path of every robot since its episode began."""
    index = _TrailIndex(frames)
    return [replace(frame, trails=index.trail(i)) for i, frame in enumerate(frames)]


def gif_frame_indices(num_frames: int, every: int) -> list[int]:
    """Indices that get rendered: every `every`-th frame plus the last one."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    idx = list(range(0, num_frames, every))
    if num_frames and idx[-1] != num_frames - 1:
        idx.append(num_frames - 1)
    return idx


def iter_rendered(frames: Sequence[ArenaFrame], every: int = 1, show_sensors: bool = True,
                  trails: bool = True, width_px: int = 640, progress: bool = False) -> Iterator[np.ndarray]:
    """Yield RGB images of frames `gif_frame_indices(len(frames), every)`, reusing one figure."""
    if len(frames) == 0:
        raise ValueError("no frames to render")
    indices = gif_frame_indices(len(frames), every)
    trail_index = _TrailIndex(frames) if trails else None
    renderer = ArenaRenderer(width_px=width_px, show_sensors=show_sensors, show_trails=trails)
    iterator: Iterable[int] = indices
    if progress:
        from tqdm import tqdm

        iterator = tqdm(indices, desc="rendering", unit="frame", disable=None)   # terminal only
    try:
        for i in iterator:
            frame = frames[i] if trail_index is None else replace(frames[i], trails=trail_index.trail(i))
            yield renderer.draw(frame)
    finally:
        renderer.close()


def write_gif(images: Iterable[np.ndarray], path: str | os.PathLike, fps: float,
              palette_from: Sequence[np.ndarray] = ()) -> int:
    """Write RGB images as a looping GIF with one shared 256-colour palette; returns frames written.

    The palette comes from `palette_from` (or the first image): one median-cut quantisation
    instead of one per frame, several times faster. Images are consumed one at a time, so a
    generator keeps memory at one RGB frame plus the 1-byte-per-pixel GIF frames.
    Note: the encoder merges identical consecutive images (their display times add up).
    """
    from PIL import Image

    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    p = Path(path)
    if p.suffix.lower() != ".gif":
        raise ValueError(f"GIF path must end in .gif: {p}")
    frames: list[Any] = []
    palette: Any = None
    for image in images:
        rgb = np.ascontiguousarray(np.asarray(image, dtype=np.uint8)[..., :3])
        if palette is None:
            sources = [np.asarray(s, dtype=np.uint8)[..., :3] for s in palette_from] or [rgb]
            palette = Image.fromarray(np.concatenate(sources, axis=0)).quantize(
                colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
        frames.append(Image.fromarray(rgb).quantize(palette=palette, dither=Image.Dither.NONE))
    if not frames:
        raise ValueError("no frames to write")
    p.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(p, save_all=True, append_images=frames[1:], duration=1000.0 / fps, loop=0)
    return len(frames)


def render_episode_gif(frames: Sequence[ArenaFrame] | Sequence[np.ndarray], path: str | os.PathLike,
                       fps: float = 10.0, every: int = 1, show_sensors: bool = True, trails: bool = True,
                       width_px: int = 640, progress: bool = False) -> int:
    """Write an animated GIF from `ArenaFrame`s (rendered here) or ready RGB images.

    Renders frames `gif_frame_indices(len(frames), every)` and returns how many were written.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    if Path(path).suffix.lower() != ".gif":
        raise ValueError(f"GIF path must end in .gif: {path}")
    if len(frames) == 0:
        raise ValueError("no frames to write")
    indices = gif_frame_indices(len(frames), every)
    if isinstance(frames[0], ArenaFrame):
        # Palette from the first and last frames: between them they show every kind of object.
        ends = [frames[0], frames[-1]]
        if trails:
            ends = [replace(f, trails=f.poses[:, None, :2]) for f in ends]
        probe = ArenaRenderer(width_px=width_px, show_sensors=show_sensors, show_trails=trails)
        try:
            palette_from = [probe.draw(f) for f in ends]
        finally:
            probe.close()
        images: Iterable[np.ndarray] = iter_rendered(frames, every=every, show_sensors=show_sensors,
                                                     trails=trails, width_px=width_px, progress=progress)
        return write_gif(images, path, fps, palette_from)
    sample = sorted({indices[int(round(k))] for k in np.linspace(0, len(indices) - 1, min(4, len(indices)))})
    return write_gif((np.asarray(frames[i]) for i in indices), path, fps,
                     palette_from=[np.asarray(frames[i]) for i in sample])


class EpisodeRecorder:
    """Captures arena states step by step for rendering later.

    `capture` only copies a few small arrays (world_snapshot); the `ArenaFrame`s are built
    and validated when `frames` is read, so recording costs little next to a world step.
    """

    def __init__(self, arena: int = 0, max_frames: int | None = None) -> None:
        if max_frames is not None and max_frames < 1:
            raise ValueError(f"max_frames must be >= 1 or None, got {max_frames}")
        self.arena = arena
        self.max_frames = max_frames
        self._snapshots: deque[dict[str, Any]] = deque(maxlen=max_frames)
        self._frames: list[ArenaFrame] | None = None

    def capture(self, world: Any) -> None:
        """Append a snapshot of the world's arena; drops the oldest beyond `max_frames`."""
        self._snapshots.append(world_snapshot(world, self.arena))
        self._frames = None

    @property
    def frames(self) -> list[ArenaFrame]:
        """The captured states as validated frames, oldest first."""
        if self._frames is None:
            self._frames = [ArenaFrame(**snap) for snap in self._snapshots]
        return self._frames

    def clear(self) -> None:
        """Forget all captured states."""
        self._snapshots.clear()
        self._frames = None

    def __len__(self) -> int:
        return len(self._snapshots)

    def save_gif(self, path: str | os.PathLike, fps: float = 10.0, every: int = 1, **kwargs: Any) -> int:
        """Render the captured frames to an animated GIF; returns the frame count written."""
        return render_episode_gif(self.frames, path, fps=fps, every=every, **kwargs)


class WorldView:
    """Arena 0 of a live world as RGB images with the robots' paths: what env wrappers'
    ``render()`` returns. The matplotlib figure is made on the first draw, so a wrapper that
    never renders never pays for it."""

    def __init__(self, width_px: int = 640) -> None:
        self.width_px = width_px
        self._trail: list[np.ndarray] = []
        self._renderer: ArenaRenderer | None = None

    def restart(self, world: Any) -> None:
        """Start the paths at the world's current (reset) poses."""
        self._trail = [world.poses[0, :, :2].copy()]

    def record(self, world: Any) -> None:
        """Extend the paths by the world's current poses."""
        self._trail.append(world.poses[0, :, :2].copy())

    def draw(self, world: Any) -> np.ndarray:
        """RGB image of arena 0 with sensor rays and paths."""
        if self._renderer is None:
            self._renderer = ArenaRenderer(width_px=self.width_px)
        trails = np.stack(self._trail, axis=1) if self._trail else None
        return self._renderer.draw(frame_from_world(world, 0, trails=trails))

    def close(self) -> None:
        """Release the figure (safe to call twice)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
