"""The learned reward network R_omega: its file format and numpy inference.

The format, in one place for its writer and its readers: safetensors with the float32
tensors ``fc1.weight``, ``fc1.bias``, ... ``fcN.weight``, ``fcN.bias`` of a stack of fully
connected layers (torch's nn.Linear layout, weight (out, in)), tanh between them, and string
metadata ``format`` (``swarm-irl-reward-net/1``), ``task``, ``mode`` (segmented or
continuous), ``architecture`` (a name of ``policy_node.reward_arch.ARCHITECTURES``),
``layer_sizes`` (e.g. ``5,15,1``) and ``extra`` (a JSON object; the IRL loop stores the
round and PPO's standardisation ``ppo_offset``/``ppo_scale`` there). The default, the
paper's network, is fc1 (15, 5), fc2 (1, 15):
R_omega(x) = fc2.weight @ tanh(fc1.weight @ x + fc1.bias) + fc2.bias. A file without
``architecture`` and ``layer_sizes`` (written before they were recorded) is that network.

``reward_weights_bytes``/``write_reward_file`` write it (the IRL trainer's
``irl_trainer.reward_net.save_reward_net`` calls them with its torch weights);
``parse_reward_weights`` is the one validator: a policy node uses it for weights pushed at run
time, and ``irl_trainer.reward_net.load_reward_net`` for files. Every failure is a ValueError
naming the source and the problem; nothing is unpickled (safetensors only). No ROS import:
the policy node and the trainer import this module directly.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from safetensors.numpy import load as _st_load_numpy
from safetensors.numpy import save as _st_save_numpy

from epuck_sim.files import atomic_write_bytes
from epuck_sim.tasks import task_names

from .irl_features import MODES, NUM_FEATURES, assemble
from .reward_arch import DEFAULT_ARCH, RewardArch, arch_from_metadata, forward, get_arch, layers_of
from .safe_weights import check_arrays, parse_safetensors

FORMAT = "swarm-irl-reward-net/1"
#: the registered networks are 0.3-6 KB of safetensors; anything far larger is not one
DEFAULT_MAX_BYTES = 1024 * 1024


def parse_reward_weights(data: bytes, source: str = "reward weights", max_bytes: int = DEFAULT_MAX_BYTES,
                         expected_task: str | None = None) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Validate safetensors bytes of a reward network; return (float32 arrays, metadata).

    Checks, in order: type and size cap, a readable safetensors header and body, the
    ``format`` metadata, the architecture (``architecture`` and ``layer_sizes``, or neither:
    the paper's network), the tensor names, each tensor's shape, dtype (float32) and finite
    values, then ``task`` (one of the tasks, equal to ``expected_task`` if given) and ``mode``.
    """
    if isinstance(data, (bytes, bytearray, memoryview)) and not len(data):
        raise ValueError(f"{source}: empty")
    tensors, meta = parse_safetensors(data, source, max_bytes, _st_load_numpy)
    if meta.get("format") != FORMAT:
        raise ValueError(f"{source}: metadata format is {meta.get('format')!r}, expected {FORMAT!r}")
    check_arrays(tensors, arch_from_metadata(meta, source).tensor_shapes(), source)
    task = meta.get("task")
    if task not in task_names():
        raise ValueError(f"{source}: metadata task is {task!r}, expected one of {task_names()}")
    if expected_task is not None and task != expected_task:
        raise ValueError(f"{source}: reward network of task {task!r}, this robot runs {expected_task!r}")
    if meta.get("mode") not in MODES:
        raise ValueError(f"{source}: metadata mode is {meta.get('mode')!r}, expected one of {MODES}")
    _extra(meta, source)
    return {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in tensors.items()}, meta


def reward_weights_bytes(tensors: Mapping[str, np.ndarray], task: str, mode: str,
                         extra: Mapping[str, Any] | None = None, arch: str = DEFAULT_ARCH) -> bytes:
    """Serialise a network's float32 arrays (of the registered architecture ``arch``) and
    metadata in the format above.

    The result is checked with :func:`parse_reward_weights` before it is returned, so a
    writer cannot produce a file the readers refuse (e.g. NaN weights, a wrong shape).
    """
    if task not in task_names():
        raise ValueError(f"reward weights: task must be one of {task_names()}, got {task!r}")
    if mode not in MODES:
        raise ValueError(f"reward weights: mode must be one of {MODES}, got {mode!r}")
    spec = get_arch(arch, "reward weights")
    arrays = {k: np.ascontiguousarray(np.asarray(v), dtype=np.float32) for k, v in tensors.items()}
    check_arrays(arrays, spec.tensor_shapes(), "reward weights")
    try:
        extra_text = json.dumps(dict(extra or {}), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"reward weights: extra is not a JSON object of finite values ({exc})") from None
    meta = {"format": FORMAT, "task": task, "mode": mode, **spec.metadata(), "extra": extra_text}
    data = _st_save_numpy(arrays, metadata=meta)
    parse_reward_weights(data, "reward weights being written", max_bytes=max(DEFAULT_MAX_BYTES, len(data)))
    return data


def write_reward_file(path: str | os.PathLike, tensors: Mapping[str, np.ndarray], task: str,
                      mode: str, extra: Mapping[str, Any] | None = None, arch: str = DEFAULT_ARCH) -> Path:
    """Write a reward-weights file atomically (temporary file, then rename): a reader never
    sees half a file, even if the writer is killed."""
    return atomic_write_bytes(path, reward_weights_bytes(tensors, task, mode, extra, arch))


def _extra(meta: Mapping[str, str], source: str) -> dict[str, Any]:
    text = meta.get("extra", "")
    if not text:
        return {}
    try:
        extra = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{source}: metadata extra is not JSON ({exc})") from None
    if not isinstance(extra, dict):
        raise ValueError(f"{source}: metadata extra is not a JSON object")
    return extra


class RewardModel:
    """R_omega of one task and feature mode, numpy in, numpy out (no torch): the recorded
    architecture's layers, fc1 first, tanh between them (tensors as parse_reward_weights
    returns them)."""

    def __init__(self, tensors: Mapping[str, np.ndarray], meta: Mapping[str, str],
                 source: str = "reward weights") -> None:
        self.arch: RewardArch = arch_from_metadata(meta, source)
        self.layers = layers_of(tensors, self.arch)
        self.meta = dict(meta)
        self.task: str = self.meta["task"]
        self.mode: str = self.meta["mode"]
        self.extra: dict[str, Any] = _extra(self.meta, source)
        self.source = source

    @classmethod
    def from_bytes(cls, data: bytes, source: str = "reward weights", max_bytes: int = DEFAULT_MAX_BYTES,
                   expected_task: str | None = None) -> "RewardModel":
        """Build from untrusted safetensors bytes; ValueError names what is wrong."""
        tensors, meta = parse_reward_weights(data, source, max_bytes, expected_task)
        return cls(tensors, meta, source)

    @property
    def ppo_offset(self) -> float | None:
        """The offset PPO subtracted from R_omega in the IRL loop (``extra``), if recorded."""
        return _finite_or_none(self.extra.get("ppo_offset"))

    @property
    def ppo_scale(self) -> float | None:
        """The scale PPO multiplied R_omega - offset by in the IRL loop (``extra``), if recorded."""
        return _finite_or_none(self.extra.get("ppo_scale"))

    def reward(self, features: np.ndarray) -> np.ndarray:
        """(B, 5) feature rows (already in this model's mode) -> (B,) float32 R_omega."""
        x = np.asarray(features, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != NUM_FEATURES:
            raise ValueError(f"RewardModel.reward: features must have shape (B, {NUM_FEATURES}), got {x.shape}")
        return forward(self.layers, x).astype(np.float32)

    def step_reward(self, prev: np.ndarray, cur: np.ndarray, flag: bool) -> float:
        """R_omega of one step from the normalised (2,) pairs at t-1 and t and the flag at t.

        The pairs are Table 2's normalised values (b0, b7) or (D, theta) in [0, 1]; this
        assembles them (binned in segmented mode) exactly as the offline features are.
        """
        row = assemble(np.asarray(prev, dtype=np.float64).reshape(1, 2),
                       np.asarray(cur, dtype=np.float64).reshape(1, 2),
                       np.array([1.0 if flag else 0.0]), self.mode)
        return float(self.reward(row)[0])



def _finite_or_none(value: Any) -> float | None:
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def load_reward_model(path: str | os.PathLike, expected_task: str | None = None,
                      max_bytes: int = DEFAULT_MAX_BYTES) -> RewardModel:
    """A RewardModel from a file written by ``save_reward_net``."""
    data = read_reward_file(path, max_bytes)
    return RewardModel.from_bytes(data, str(path), max_bytes, expected_task)


def read_reward_file(path: str | os.PathLike, max_bytes: int = DEFAULT_MAX_BYTES) -> bytes:
    """The bytes of a reward-weights file, after the existence and size checks."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"reward weights not found: {path}")
    size = path.stat().st_size
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes exceeds the cap of {max_bytes} bytes")
    return path.read_bytes()
