"""Feature extractor of the paper's Table 2: phi (Eq. 6), the per-robot shift, bins.

Pure numpy, no ROS. It lives in policy_node, the lower of the two packages that use it
(epuck_sim <- policy_node <- irl_trainer), so a policy node evaluates the learned reward on a
robot with exactly the functions the offline IRL trains on; the trainer imports it from here
directly. The reward network's file format is its neighbour, :mod:`policy_node.reward_model`.

Per step t of one robot in one episode the extractor emits 5 values
[a_{t-1}, a_t, b_{t-1}, b_t, flag_t], where (a, b) is the task's normalised pair (its
`Task.raw_pair` passed through its `Task.phi`, Eq. 6; epuck_sim.tasks):

* searching:  a, b = brightness of LS0, LS7
* navigation: a, b = D, theta (normalised to [0, 1])

The t-1 value comes from a shift *within* one (robot, episode) sequence: the first state of
every sequence has no predecessor and yields no feature row, so a shift never crosses an
episode boundary or mixes two robots. A sequence of T states gives T - 1 rows, exactly the
T - 1 transitions the simulator produced (and rewarded) after its reset.

Segmented mode replaces each normalised value (not the flag) by the centre of its bin among
five equal ranges [0, .2), [.2, .4), [.4, .6), [.6, .8), [.8, 1.0]; the last range is
closed, so exactly 1.0 falls in bin 4. Centres (0.1, 0.3, 0.5, 0.7, 0.9) keep each
segmented value inside its own range and the features in [0, 1].
"""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from epuck_sim.constants import RAW_DARK as RAW_DARK_COUNT
from epuck_sim.tasks import check_task, get_task
from epuck_sim.tasks.phi import MAX_DISTANCE, angle_phi, distance_phi, light_phi, phi

__all__ = [
    "MODES", "NUM_FEATURES", "NUM_BINS", "RAW_DARK", "MAX_DISTANCE", "BIN_CENTRES",
    "feature_names", "check_task", "check_mode", "phi", "light_phi", "distance_phi", "angle_phi",
    "segment", "normalise_raw", "normalise_obs", "assemble", "shift_features",
    "features_from_sequences", "features_from_obs", "denormalise", "segment_features",
    "apply_mode",
]

MODES = ("segmented", "continuous")
NUM_FEATURES = 5
NUM_BINS = 5
RAW_DARK = float(RAW_DARK_COUNT)   # e-puck light count of total darkness (DESIGN.md s.3)
BIN_CENTRES = (np.arange(NUM_BINS, dtype=np.float64) + 0.5) / NUM_BINS



def feature_names(task: str) -> tuple[str, ...]:
    """The 5 feature names of a task (a_prev, a, b_prev, b, flag)."""
    return get_task(task).feature_names


def check_mode(mode: str) -> str:
    """Return mode if it is known, else raise a ValueError naming it."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    return mode


def segment(x: np.ndarray) -> np.ndarray:
    """Replace each value in [0, 1] by the centre of its bin among five equal ranges."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    bins = np.minimum((x * NUM_BINS).astype(np.int64), NUM_BINS - 1)
    return BIN_CENTRES[bins]


def normalise_raw(task: str, raw: np.ndarray) -> np.ndarray:
    """Table 2 input -> normalised pair per step.

    raw: (T, 2), the task's raw pair (searching: LS0, LS7 raw counts; navigation: D in m,
    theta in rad). Returns (T, 2) in [0, 1].
    """
    return get_task(task).phi(_as_2col(raw, "raw"))


def normalise_obs(task: str, obs: np.ndarray) -> np.ndarray:
    """Simulator observation -> normalised pair per step.

    Searching observations are already brightness (phi of the raw counts) for the 8
    sensors; LS0 and LS7 are columns 0 and 7. Navigation observations are (D, theta).
    """
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim != 2:
        raise ValueError(f"obs must be 2-D (batch, obs_dim), got shape {obs.shape}")
    return get_task(task).pair_from_obs(obs)


def assemble(prev: np.ndarray, cur: np.ndarray, flag: np.ndarray, mode: str) -> np.ndarray:
    """Build (B, 5) feature rows from normalised t-1 and t pairs (B, 2) and flags (B,)."""
    check_mode(mode)
    prev = _as_2col(prev, "prev")
    cur = _as_2col(cur, "cur")
    flag = np.asarray(flag, dtype=np.float64).reshape(-1)
    if not (len(prev) == len(cur) == len(flag)):
        raise ValueError(f"prev, cur, flag lengths differ: {len(prev)}, {len(cur)}, {len(flag)}")
    if mode == "segmented":
        prev, cur = segment(prev), segment(cur)
    out = np.empty((len(cur), NUM_FEATURES), dtype=np.float32)
    out[:, 0], out[:, 1] = prev[:, 0], cur[:, 0]
    out[:, 2], out[:, 3] = prev[:, 1], cur[:, 1]
    out[:, 4] = (flag > 0.5).astype(np.float32)
    return out


def shift_features(norm: np.ndarray, flags: np.ndarray, sequence_ids: np.ndarray,
                   mode: str) -> np.ndarray:
    """Features from a flat table of normalised pairs ordered in time within each sequence.

    sequence_ids (T,) labels the (robot, episode) sequence of each row; rows of one sequence
    must be contiguous. The first row of each sequence has no t-1 and is dropped, so the
    result has T - (number of sequences) rows and no row pairs states of two sequences.
    """
    norm = _as_2col(norm, "norm")
    flags = np.asarray(flags).reshape(-1)
    ids = np.asarray(sequence_ids).reshape(-1)
    if not (len(norm) == len(flags) == len(ids)):
        raise ValueError(f"norm, flags, sequence_ids lengths differ: "
                         f"{len(norm)}, {len(flags)}, {len(ids)}")
    if len(ids) == 0:
        return np.empty((0, NUM_FEATURES), dtype=np.float32)
    starts = np.concatenate([[True], ids[1:] != ids[:-1]])
    if len(np.unique(ids)) != int(starts.sum()):
        raise ValueError("sequence_ids: rows of one (robot, episode) sequence must be contiguous")
    keep = ~starts                       # row t keeps its predecessor t-1 in the same sequence
    idx = np.nonzero(keep)[0]
    return assemble(norm[idx - 1], norm[idx], flags[idx], mode)


def features_from_sequences(task: str, sequences: Iterable[tuple[np.ndarray, np.ndarray]],
                            mode: str) -> np.ndarray:
    """Feature rows of many (robot, episode) sequences, each a pair (raw (T, 2), flags (T,))
    of Table 2 input (trajectories give it as ``states[:, [0, 7]]`` or ``states``)."""
    spec = get_task(task)
    check_mode(mode)
    rows = []
    for i, seq in enumerate(sequences):
        raw, flags = seq
        raw = _as_2col(raw, f"sequence {i} raw")
        flags = np.asarray(flags).reshape(-1)
        if len(flags) != len(raw):
            raise ValueError(f"sequence {i}: {len(raw)} states but {len(flags)} flags")
        if len(raw) < 2:
            continue
        norm = spec.phi(raw)
        rows.append(assemble(norm[:-1], norm[1:], flags[1:], mode))
    if not rows:
        return np.empty((0, NUM_FEATURES), dtype=np.float32)
    return np.concatenate(rows, axis=0)


def features_from_obs(task: str, prev_obs: np.ndarray, obs: np.ndarray, flags: np.ndarray,
                      mode: str) -> np.ndarray:
    """Feature rows of one batched env step: observations before and after, and flags."""
    return assemble(normalise_obs(task, prev_obs), normalise_obs(task, obs), flags, mode)


def denormalise(task: str, features: np.ndarray) -> dict[str, np.ndarray]:
    """Continuous feature rows (B, 5) back to physical quantities (brightness, m, rad)."""
    spec = get_task(task)
    f = np.asarray(features, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != NUM_FEATURES:
        raise ValueError(f"features must have shape (B, {NUM_FEATURES}), got {f.shape}")
    return spec.denormalise(f)


def _as_2col(a: np.ndarray | Sequence[Sequence[float]], name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"{name} must have shape (T, 2), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf")
    return a


def segment_features(features: np.ndarray) -> np.ndarray:
    """Segment the four normalised columns of continuous feature rows; the flag stays."""
    f = np.asarray(features, dtype=np.float64)
    if f.ndim != 2 or f.shape[1] != NUM_FEATURES:
        raise ValueError(f"features must have shape (B, {NUM_FEATURES}), got {f.shape}")
    out = f.copy()
    out[:, :4] = segment(f[:, :4])
    return out.astype(np.float32)


def apply_mode(features: np.ndarray, mode: str) -> np.ndarray:
    """Continuous feature rows -> rows of the given mode."""
    check_mode(mode)
    if mode == "segmented":
        return segment_features(features)
    return np.asarray(features, dtype=np.float32)
