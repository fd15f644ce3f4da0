"""Arrays the figures plot, computed from recorded episodes and a reward network.

Everything here is plain numpy in physical units (seconds, metres, radians, brightness in
[0, 1]); the figure functions take these arrays and nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from epuck_sim.tasks import get_task, navigation_state

from policy_node.irl_features import apply_mode, assemble, denormalise
from ..metrics import pearson, true_reward
from .episodes import Episode, RobotTrack
from .runs import ReportError

RewardFn = Callable[[np.ndarray], np.ndarray]


def learned_reward_fn(net, mode: str) -> RewardFn:
    """R_omega on continuous feature rows (a segmented network bins the rows first)."""
    return lambda rows: np.asarray(net.reward(apply_mode(rows, mode)), dtype=np.float64)


def true_reward_fn(task: str, goal_radius: float) -> RewardFn:
    """The hand-made reward (Eqs. 1-4) on continuous feature rows."""
    return lambda rows: true_reward(task, rows, goal_radius)


def track_rows(task: str, track: RobotTrack, description: dict) -> tuple[np.ndarray, np.ndarray]:
    """Continuous feature rows (T-1, 5) of one track and the arrival time of each (s)."""
    spec = get_task(task)
    if spec.sees_light and track.raw_light is None:
        raise ReportError(f"robot {track.name}: {task} track without light readings")
    parts: dict[str, np.ndarray] = {}
    if "light" in spec.uses:
        parts["light"] = np.asarray(track.raw_light, dtype=np.float64)
    if "goal" in spec.uses:
        d, theta = navigation_state(track.poses, tuple(description["goal"]["center"]))
        parts["goal"] = np.stack([d, theta], axis=1)
    if "carrying" in spec.uses:
        if track.carrying is None:
            raise ReportError(f"robot {track.name}: {task} track without its carrying state")
        parts["carrying"] = np.asarray(track.carrying, dtype=np.float64)[:, None]
    norm = spec.phi(spec.raw_pair(parts))
    if len(norm) < 2:
        return np.empty((0, 5), np.float32), np.empty(0)
    return assemble(norm[:-1], norm[1:], track.flags[1:], "continuous"), track.times_s[1:]


def episode_rows(task: str, episodes: Sequence[Episode]) -> np.ndarray:
    """Continuous feature rows of every robot of every episode (no shift across sequences)."""
    rows = [track_rows(task, t, e.description)[0] for e in episodes for t in e.tracks]
    rows = [r for r in rows if len(r)]
    return np.concatenate(rows) if rows else np.empty((0, 5), np.float32)


def minmax(x: np.ndarray) -> np.ndarray:
    """Min-max normalise to [0, 1]; a constant series maps to 0."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return x
    lo, hi = float(np.min(x)), float(np.max(x))
    return np.zeros_like(x) if hi == lo else (x - lo) / (hi - lo)


@dataclass(frozen=True)
class RewardTrace:
    """True and learned reward of one robot over consecutive episodes (Fig. 4 / 7)."""

    robot: str
    episodes: list[int]
    times_s: np.ndarray        # time since the first shown episode began (s)
    true: np.ndarray
    learned: np.ndarray
    boundaries_s: list[float]  # where a new episode starts


def reward_trace(task: str, episodes: Sequence[Episode], true_fn: RewardFn, learned_fn: RewardFn,
                 robot: int = 0, count: int = 3) -> RewardTrace:
    """Per-step rewards of robot `robot` (index into the robot list) over `count` episodes."""
    if not episodes:
        raise ReportError("reward trace: no episodes")
    names = episodes[0].description["robots"]
    if not 0 <= robot < len(names):
        raise ReportError(f"reward trace: robot index {robot} out of range ({len(names)} robots)")
    name = names[robot]
    chosen = [e for e in episodes if any(t.name == name for t in e.tracks)][:count]
    if not chosen:
        raise ReportError(f"reward trace: no episode holds robot {name}")
    times, true, learned, bounds = [], [], [], []
    offset = 0.0
    for e in chosen:
        track = next(t for t in e.tracks if t.name == name)
        rows, t = track_rows(task, track, e.description)
        if offset > 0:
            bounds.append(offset)
        times.append(t + offset)
        true.append(true_fn(rows) if len(rows) else np.empty(0))
        learned.append(learned_fn(rows) if len(rows) else np.empty(0))
        offset += max(e.duration_s, float(track.times_s[-1]) if len(track.times_s) else 0.0)
    return RewardTrace(name, [e.index for e in chosen], np.concatenate(times),
                       np.concatenate(true), np.concatenate(learned), bounds)


@dataclass(frozen=True)
class HeatGrid:
    """Mean rewards on a grid of the t values (Fig. 5 / 8); NaN where no transition fell."""

    x_edges: np.ndarray
    y_edges: np.ndarray
    true: np.ndarray           # (ny, nx)
    learned: np.ndarray        # (ny, nx)
    counts: np.ndarray         # (ny, nx) transitions per cell
    cell_pearson: float        # Pearson of the two means over the non-empty cells
    transitions: int


def grid_axes(task: str, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell edges in physical units over the task's heat axes (e.g. brightness LS0 x LS7)."""
    (_, x0, x1), (_, y0, y1) = get_task(task).heat_axes
    return np.linspace(x0, x1, bins + 1), np.linspace(y0, y1, bins + 1)


def physical_t_values(task: str, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) arriving values of continuous rows in physical units (e.g. D_t m, theta_t rad)."""
    spec = get_task(task)
    q = denormalise(task, np.asarray(rows, dtype=np.float64))
    return np.asarray(q[spec.feature_names[1]], np.float64), np.asarray(q[spec.feature_names[3]], np.float64)


def heat_grid(task: str, rows: np.ndarray, true_fn: RewardFn, learned_fn: RewardFn,
              bins: int = 20) -> HeatGrid:
    """Bin transitions by their t values and average both rewards per cell."""
    if len(rows) == 0:
        raise ReportError("heat map: no transitions to bin")
    xe, ye = grid_axes(task, bins)
    x, y = physical_t_values(task, rows)
    ix = np.clip(np.searchsorted(xe, x, side="right") - 1, 0, bins - 1)
    iy = np.clip(np.searchsorted(ye, y, side="right") - 1, 0, bins - 1)
    cell = iy * bins + ix
    counts = np.bincount(cell, minlength=bins * bins).astype(np.float64)
    means = []
    for fn in (true_fn, learned_fn):
        sums = np.bincount(cell, weights=fn(rows), minlength=bins * bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            means.append(np.where(counts > 0, sums / counts, np.nan).reshape(bins, bins))
    full = counts.reshape(bins, bins) > 0
    r = pearson(means[0][full], means[1][full]) if full.sum() > 1 else float("nan")
    return HeatGrid(xe, ye, means[0], means[1], counts.reshape(bins, bins), r, int(len(rows)))


def box_times(episodes: Sequence[Episode]) -> list[np.ndarray]:
    """Per episode, the sorted times (s) at which a robot found a box (flag true)."""
    out = []
    for e in episodes:
        t = [tr.times_s[1:][tr.flags[1:]] for tr in e.tracks]
        out.append(np.sort(np.concatenate(t)) if t else np.empty(0))
    return out


def inside_fraction(episodes: Sequence[Episode], grid: np.ndarray) -> list[np.ndarray]:
    """Per episode, the fraction of robots whose task flag (inside P) is set at each grid time.

    Each robot's flag is held from its step until its next step (a zero-order hold).
    """
    out = []
    for e in episodes:
        per_robot = []
        for tr in e.tracks:
            idx = np.searchsorted(tr.times_s, grid, side="right") - 1
            per_robot.append(np.where(idx >= 0, tr.flags[np.clip(idx, 0, None)], False))
        out.append(np.mean(per_robot, axis=0) if per_robot else np.zeros_like(grid))
    return out


@dataclass(frozen=True)
class Paths:
    """Robot paths of one episode (Fig. 9): trails (N, T, 2) in metres, final poses (N, 3)."""

    episode: Episode
    trails: np.ndarray
    final_poses: np.ndarray
    final_flags: np.ndarray
    last_step: int


def episode_paths(episode: Episode) -> Paths:
    """Trails of every robot, cut to the common number of steps."""
    tracks = episode.tracks
    t = min(len(tr.poses) for tr in tracks)
    trails = np.stack([tr.poses[:t, :2] for tr in tracks])
    final = np.stack([tr.poses[t - 1] for tr in tracks])
    flags = np.array([tr.flags[t - 1] for tr in tracks], dtype=bool)
    return Paths(episode, trails, final, flags, t - 1)


def mean_cumulative(times: Sequence[np.ndarray], grid: np.ndarray) -> np.ndarray:
    """Mean over episodes of the number of boxes collected by each time of `grid`."""
    if not times:
        return np.zeros_like(grid)
    return np.mean([np.searchsorted(np.sort(t), grid, side="right") for t in times], axis=0)


def kth_box_times(times: Sequence[np.ndarray], max_k: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean time (s) to the k-th box over episodes that reached it, and how many did."""
    mean = np.full(max_k, np.nan)
    reached = np.zeros(max_k, dtype=int)
    for k in range(max_k):
        vals = [t[k] for t in times if len(t) > k]
        reached[k] = len(vals)
        if vals:
            mean[k] = float(np.mean(vals))
    return mean, reached
