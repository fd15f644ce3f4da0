"""Task completion from recorded flags and the arena description, and trimming at it.

A box task is complete on the step at which the finds of all of an episode's robots add up
to the number of boxes the arena description lists (each box is found once, the flag is
true on the finding step). Nothing here reads a reward: only flags and the box count.
Arenas without boxes (navigation) never complete, so trimming leaves them unchanged.

Used for expert and learner data alike (IRLConfig.trim_at_completion): a demonstration whose
task is done has nothing left to demonstrate, and the rest of its episode (in the shipped
searching bags 73 % of the rows, all in darkness) otherwise dominates what the
discriminator learns.
"""
from __future__ import annotations

import dataclasses
from collections import defaultdict
from typing import Sequence

import numpy as np

from ..data.types import Trajectory


def completion_step(flag_rows: np.ndarray, num_boxes: int) -> int | None:
    """First step index at which the cumulative finds reach num_boxes, else None.

    flag_rows: (T,) finds per step summed over the episode's robots, or (R, T) per robot.
    """
    if num_boxes <= 0:
        return None
    f = np.asarray(flag_rows, dtype=np.int64)
    if f.ndim == 2:
        f = f.sum(axis=0)
    hits = np.flatnonzero(np.cumsum(f) >= num_boxes)
    return int(hits[0]) if len(hits) else None


def episode_completion_steps(sequences: Sequence[Trajectory]) -> dict[int, int | None]:
    """Completion step of each episode key (None: not completed or no boxes)."""
    groups: dict[int, list[Trajectory]] = defaultdict(list)
    for s in sequences:
        groups[s.episode].append(s)
    out: dict[int, int | None] = {}
    for ep, seqs in groups.items():
        n = max(len(s.flags) for s in seqs)
        finds = np.zeros(n, dtype=np.int64)
        for s in seqs:
            finds[:len(s.flags)] += np.asarray(s.flags[:n], dtype=np.int64)
        finds[0] = 0                    # the reset state belongs to no step
        out[ep] = completion_step(finds, max(s.num_boxes for s in seqs))
    return out


def trim_at_completion(sequences: Sequence[Trajectory]) -> list[Trajectory]:
    """Cut every sequence of a completed episode after the state of its completing step.

    The completing step's arriving state (with its flag) is kept, so the last find stays a
    feature row; later states are dropped. Uncompleted episodes and box-less arenas are
    returned whole. `complete` is kept as it was (it says the episode was recorded to its
    end, which task scores need; scores are computed on untrimmed data).
    """
    steps = episode_completion_steps(sequences)
    out = []
    for s in sequences:
        t = steps.get(s.episode)
        if t is None or t + 1 >= len(s):
            out.append(s)
        else:
            out.append(head(s, t + 1))
    return out


def trimmed_fraction(before: Sequence[Trajectory], after: Sequence[Trajectory]) -> float:
    """Fraction of transitions removed by trimming."""
    n0 = sum(max(len(s) - 1, 0) for s in before)
    n1 = sum(max(len(s) - 1, 0) for s in after)
    return float(1.0 - n1 / n0) if n0 else 0.0


def head(t: Trajectory, n: int) -> Trajectory:
    """The first n steps of a trajectory (every per-step array cut alike)."""
    cut = {name: getattr(t, name)[:n] for name in ("stamps_ns", "raw_light", "poses", "flags")}
    for name in ("cmd", "obs", "carrying"):
        if getattr(t, name) is not None:
            cut[name] = getattr(t, name)[:n]
    return dataclasses.replace(t, **cut)
