"""The report's figures: each a function of plain arrays that writes one PNG.

Matplotlib draws on its Agg canvas directly (no pyplot, no GUI backend, no global state).
Units are on every axis (s, m, rad, brightness in [0, 1]); titles name the task, the mode,
the round and which swarm (expert or IRL) is shown.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

EXPERT_COLOR = "#c0392b"       # red, as the paper's expert curves
IRL_COLOR = "#1f5fa8"          # blue, as the paper's IRL curves
DPI = 110


def _figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"figure path must end in .png: {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def reward_trace_figure(path: str | Path, times_s: np.ndarray, true_norm: np.ndarray,
                        learned_norm: np.ndarray, boundaries_s: Sequence[float],
                        title: str) -> Path:
    """Fig. 4 / 7: min-max normalised true and learned reward against time, episodes marked."""
    times_s, true_norm, learned_norm = map(np.asarray, (times_s, true_norm, learned_norm))
    if not (len(times_s) == len(true_norm) == len(learned_norm)):
        raise ValueError("reward trace: times, true and learned lengths differ")
    fig = _figure(10, 4.6)
    ax = fig.add_axes((0.07, 0.12, 0.9, 0.66))
    def note(x: np.ndarray) -> str:
        # a min-max normalised series reaches 1 unless it was constant
        return " - constant here" if len(x) and float(np.max(x)) < 1.0 else ""

    ax.plot(times_s, true_norm, color=EXPERT_COLOR, lw=1.1,
            label="true reward (hand-made, Eqs. 1-4)" + note(true_norm))
    ax.plot(times_s, learned_norm, color=IRL_COLOR, lw=1.1, alpha=0.85,
            label="IRL reward $R_\\omega$ (recovered)" + note(learned_norm))
    for i, b in enumerate(boundaries_s):
        ax.axvline(b, color="#555555", ls="--", lw=1, label="episode boundary" if i == 0 else None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("normalised reward [0-1]")
    ax.set_ylim(-0.05, 1.05)
    if len(times_s):
        ax.set_xlim(0, float(times_s.max()))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=9, frameon=False)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def heatmap_figure(path: str | Path, x_edges: np.ndarray, y_edges: np.ndarray,
                   learned: np.ndarray, true: np.ndarray, x_label: str, y_label: str,
                   title: str, angle_y: bool = False) -> Path:
    """Fig. 5 / 8: recovered (left) and true (right) mean reward per cell, own colour bars."""
    from matplotlib import colormaps

    cmap = colormaps["RdYlBu_r"].with_extremes(bad="#d9d9d9")
    fig = _figure(11, 4.8)
    panels = (("recovered reward $R_\\omega$ (IRL)", learned), ("true reward (hand-made)", true))
    for i, (name, grid) in enumerate(panels):
        ax = fig.add_axes((0.06 + 0.5 * i, 0.13, 0.34, 0.7))
        cax = fig.add_axes((0.41 + 0.5 * i, 0.13, 0.015, 0.7))
        grid = np.ma.masked_invalid(np.asarray(grid, dtype=np.float64))
        mesh = ax.pcolormesh(x_edges, y_edges, grid, cmap=cmap, shading="flat")
        cb = fig.colorbar(mesh, cax=cax)
        cb.set_label("mean reward per transition", fontsize=8)
        cb.ax.tick_params(labelsize=8)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        if angle_y:
            ax.set_yticks(np.linspace(-np.pi, np.pi, 5))
            ax.set_yticklabels(["$-\\pi$", "$-\\pi/2$", "0", "$\\pi/2$", "$\\pi$"])
    fig.text(0.5, 0.015, "grey: no recorded transition in the cell", ha="center", fontsize=8,
             color="#555555")
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def boxes_figure(path: str | Path, expert_times: Sequence[np.ndarray],
                 irl_times: Sequence[np.ndarray], duration_s: float, num_boxes: int,
                 title: str) -> Path:
    """Fig. 6: boxes collected over time (left) and mean time to the k-th box (right)."""
    from .series import kth_box_times, mean_cumulative

    grid = np.linspace(0.0, duration_s, 400)
    fig = _figure(11, 4.4)
    ax = fig.add_axes((0.06, 0.14, 0.42, 0.7))
    for times, color, who in ((expert_times, EXPERT_COLOR, "expert"), (irl_times, IRL_COLOR, "IRL")):
        for t in times:
            ax.step(np.concatenate([[0.0], np.sort(t), [duration_s]]),
                    np.concatenate([[0], np.arange(1, len(t) + 1), [len(t)]]),
                    where="post", color=color, alpha=0.45, lw=1.0)
        ax.plot(grid, mean_cumulative(times, grid), color=color, lw=2.2,
                label=f"{who} swarm, mean of {len(times)} episodes")
    ax.set_xlabel("time since episode start [s]")
    ax.set_ylabel("boxes collected")
    ax.set_xlim(0, duration_s)
    ax.set_ylim(-0.2, max(1, num_boxes) + 0.5)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center right", fontsize=8, framealpha=0.9)
    ax.set_title("cumulative (thin: single episodes)", fontsize=10)

    bx = fig.add_axes((0.56, 0.14, 0.42, 0.7))
    k = np.arange(1, max(1, num_boxes) + 1)
    width = 0.4
    for off, times, color, who in ((-width / 2, expert_times, EXPERT_COLOR, "expert"),
                                   (width / 2, irl_times, IRL_COLOR, "IRL")):
        mean, reached = kth_box_times(times, len(k))
        bx.bar(k + off, np.nan_to_num(mean), width, color=color, alpha=0.85,
               label=f"{who} swarm")
        for kk, m, r in zip(k, mean, reached):
            if r:
                bx.text(kk + off, m, f"{r}", ha="center", va="bottom", fontsize=6, color=color)
    bx.set_xticks(k)
    bx.set_xlabel("k-th box collected")
    bx.set_ylabel("mean time to collect it [s]")
    bx.set_ylim(0, duration_s * 1.08)
    bx.grid(True, axis="y", alpha=0.3)
    bx.legend(loc="upper left", fontsize=8)
    bx.set_title("time to the k-th box (number on bar: episodes that got it)", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def goal_figure(path: str | Path, grid_s: np.ndarray, expert: Sequence[np.ndarray],
                irl: Sequence[np.ndarray], title: str) -> Path:
    """Navigation companion of Fig. 6: fraction of robots inside P against time."""
    fig = _figure(10, 4.2)
    ax = fig.add_axes((0.08, 0.14, 0.88, 0.7))
    for series_, color, who in ((expert, EXPERT_COLOR, "expert"), (irl, IRL_COLOR, "IRL")):
        for f in series_:
            ax.plot(grid_s, f, color=color, alpha=0.3, lw=0.9)
        if len(series_):
            ax.plot(grid_s, np.mean(series_, axis=0), color=color, lw=2.2,
                    label=f"{who} swarm, mean of {len(series_)} episodes")
    ax.set_xlabel("time since episode start [s]")
    ax.set_ylabel("fraction of robots inside P")
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlim(float(grid_s[0]), float(grid_s[-1]))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="center right", fontsize=9, framealpha=0.9)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def paths_figure(path: str | Path, expert_image: np.ndarray, irl_image: np.ndarray,
                 expert_label: str, irl_label: str, title: str) -> Path:
    """Fig. 9: two rendered arenas with robot paths, expert (left) and IRL swarm (right)."""
    images = [np.asarray(expert_image), np.asarray(irl_image)]
    for img in images:
        if img.ndim != 3 or img.shape[2] not in (3, 4):
            raise ValueError(f"paths figure: images must be (H, W, 3|4), got {img.shape}")
    h, w = images[0].shape[:2]
    # one image pixel per figure pixel: each panel is 49 % of the width, 92 % of the height
    fig = _figure(w / (0.49 * DPI), h / (0.92 * DPI))
    for i, (img, label) in enumerate(zip(images, (expert_label, irl_label))):
        ax = fig.add_axes((0.005 + 0.5 * i, 0.0, 0.49, 0.92))
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(label, fontsize=11, color=(EXPERT_COLOR, IRL_COLOR)[i])
    fig.suptitle(title, fontsize=12)
    return _save(fig, path)


def rounds_figure(path: str | Path, rounds: Sequence[int], metric_ratio: Sequence[float],
                  return_ratio: Sequence[float], pearson: Sequence[float],
                  epic: Sequence[float], title: str, returned: int | None = None) -> Path:
    """Progress over IRL rounds: policy quality relative to the expert and reward recovery;
    `returned` (a round number) is ringed: the policy the run returns."""
    r = np.asarray(rounds)
    fig = _figure(10, 3.8)
    ax = fig.add_axes((0.07, 0.15, 0.38, 0.68))
    ratio = np.asarray(metric_ratio, dtype=float)
    ax.plot(r, ratio, "o-", color=IRL_COLOR, label="task metric ratio")
    ax.plot(r, np.asarray(return_ratio, dtype=float), "s--", color="#7f7f7f", label="true-return ratio")
    if returned is not None and returned in list(r):
        i = list(r).index(returned)
        ax.plot([r[i]], [ratio[i]], "o", ms=14, mfc="none", mec="black", mew=1.5,
                label=f"returned policy ($\\pi_{{{returned}}}$)")
    ax.axhline(1.0, color=EXPERT_COLOR, lw=1, ls=":", label="expert level")
    ax.set_xlabel("round k (policy $\\pi_k$)")
    ax.set_ylabel("IRL / expert")
    ax.set_xticks(r)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("policy vs expert", fontsize=10)
    bx = fig.add_axes((0.58, 0.15, 0.38, 0.68))
    bx.plot(r, np.asarray(pearson, dtype=float), "o-", color=IRL_COLOR, label="Pearson r")
    bx.plot(r, np.asarray(epic, dtype=float), "s--", color="#e67e22", label="EPIC distance")
    bx.set_xlabel("round k (reward $R_{\\omega_k}$)")
    bx.set_ylabel("value (Pearson in [-1, 1], EPIC in [0, 1])")
    bx.set_xticks(r)
    bx.set_ylim(-1.05, 1.05)
    bx.grid(True, alpha=0.3)
    bx.legend(fontsize=8)
    bx.set_title("recovered vs true reward", fontsize=10)
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)
