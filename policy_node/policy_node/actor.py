"""ActorPolicy: the trained shared actor as a small, validated, numpy-in numpy-out object.

This is what leaves training: the ROS policy node, evaluation and IRL load it from an
`actor.safetensors` file or from bytes pushed at run time. The safetensors header metadata
makes the file self-describing (format, obs_dim, hidden sizes, noise scheme, std, task), and
`from_safetensors_bytes` validates size, names, shapes, dtype and finiteness before use.

Inference is numpy only (float32 weights, tanh MLP), for a batch (`act`) or one observation
(`act_one`, the policy node's one robot per step), and this module does not import torch: a
policy node on a robot loads, validates and runs weights without it (its memory and start-up
time are measured by bench/bench_policy_node.py). Training hands over its torch ``Actor``
(``ActorPolicy(actor)`` copies the weights); the ``actor`` property gives a torch module
back, importing torch only then.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from safetensors.numpy import save as _st_save_numpy

from epuck_sim.files import atomic_write_bytes

from .safe_weights import (ACTION_DIM, DEFAULT_MAX_BYTES, check_arrays, expected_actor_shapes, load_arrays,
                           meta_int, meta_int_tuple)

ACTOR_FORMAT = "swarm-irl-actor/1"
CHECKPOINT_FORMAT = "swarm-irl-ppo-checkpoint/1"
ACTOR_PREFIX = "actor."


class ActorWeights:
    """The actor MLP's float32 arrays under their state_dict names (``layers.<i>.weight|bias``,
    optional ``log_std``), with the sizes they imply."""

    def __init__(self, arrays: Mapping[str, np.ndarray], obs_dim: int, hidden: tuple[int, ...]) -> None:
        self.obs_dim = int(obs_dim)
        self.hidden = tuple(int(h) for h in hidden)
        self.arrays = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in arrays.items()}
        n = len(self.hidden) + 1
        self.layers = [(self.arrays[f"layers.{i}.weight"], self.arrays[f"layers.{i}.bias"]) for i in range(n)]
        self.log_std = self.arrays.get("log_std")

    @classmethod
    def from_torch(cls, actor: Any) -> "ActorWeights":
        """Copy a torch ``Actor``'s weights (duck-typed: obs_dim, hidden, state_dict())."""
        arrays = {k: v.detach().cpu().numpy().copy() for k, v in actor.state_dict().items()}
        return cls(arrays, actor.obs_dim, actor.hidden)


class ActorPolicy:
    """A shared actor for B robots at once: obs (B, obs_dim) -> wheel commands (B, 2) in [-1, 1].

    ``actor`` is an :class:`ActorWeights` or a torch ``policy_node.ppo.networks.Actor`` (its
    weights are copied; later training of that module does not change this policy)."""

    def __init__(self, actor: Any, action_std: float | None = None, task: str = "",
                 seed: int | None = None) -> None:
        if isinstance(actor, ActorWeights):
            self.weights, self._torch_actor = actor, None
        else:
            self.weights, self._torch_actor = ActorWeights.from_torch(actor), actor.eval()
        self.action_std = action_std
        self.task = task
        self.reseed(0 if seed is None else seed)
        self._std = (np.exp(self.weights.log_std.astype(np.float64))
                     if self.weights.log_std is not None else None)

    def reseed(self, seed: int) -> None:
        """Restart the action-noise generator, so that stochastic runs repeat."""
        self._rng = np.random.default_rng(int(seed))

    @property
    def obs_dim(self) -> int:
        return self.weights.obs_dim

    @property
    def noise(self) -> str:
        return "learned" if self.weights.log_std is not None else "decay"

    @property
    def actor(self) -> Any:
        """The weights as a torch ``Actor`` in eval mode (training resumes from it); imports torch."""
        if self._torch_actor is None:
            import torch
            from .ppo.networks import Actor
            actor = Actor(self.obs_dim, self.weights.hidden, learned_std=self.weights.log_std is not None)
            actor.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in self.weights.arrays.items()})
            self._torch_actor = actor.eval()
        return self._torch_actor

    def _noise_std(self, where: str) -> Any:
        std = self._std if self._std is not None else self.action_std
        if std is None:
            raise ValueError(f"ActorPolicy.{where}: stochastic actions need an action_std")
        return std

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Wheel commands (B, 2) for a batch of observations; sampled from the policy if not deterministic."""
        x = np.asarray(obs, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(f"ActorPolicy.act: obs must have shape (B, {self.obs_dim}), got {x.shape}")
        for w, b in self.weights.layers:
            x = np.tanh(x @ w.T + b)
        if not deterministic:
            std = self._noise_std("act")
            x = (x + std * self._rng.standard_normal(x.shape)).astype(np.float32)
        return np.clip(x, -1.0, 1.0)

    def act_one(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Wheel commands (2,) for one observation (obs_dim,).

        Equal to ``act(obs[None])[0]`` up to float32 rounding; stochastic actions draw their
        noise from the same generator as `act`, in the same order.
        """
        x = np.asarray(obs, dtype=np.float32)
        if x.shape != (self.obs_dim,):
            raise ValueError(f"ActorPolicy.act_one: obs must have shape ({self.obs_dim},), got {x.shape}")
        for w, b in self.weights.layers:
            x = np.tanh(w @ x + b)
        if not deterministic:
            std = self._noise_std("act_one")
            x = x + std * self._rng.standard_normal(x.shape)
        return np.minimum(np.maximum(x, -1.0), 1.0)

    def metadata(self) -> dict[str, str]:
        """Header metadata written with the weights."""
        return {
            "format": ACTOR_FORMAT,
            "obs_dim": str(self.obs_dim),
            "action_dim": str(ACTION_DIM),
            "hidden": ",".join(str(h) for h in self.weights.hidden),
            "noise": self.noise,
            "action_std": "" if self.action_std is None else repr(float(self.action_std)),
            "task": self.task,
        }

    def to_safetensors_bytes(self) -> bytes:
        """The actor as safetensors bytes (what `from_safetensors_bytes` accepts)."""
        return _st_save_numpy(dict(self.weights.arrays), metadata=self.metadata())

    def save(self, path: str | os.PathLike) -> Path:
        """Write actor.safetensors atomically (temp file + rename)."""
        return atomic_write_bytes(path, self.to_safetensors_bytes())

    @classmethod
    def from_safetensors_bytes(cls, data: bytes, max_bytes: int = DEFAULT_MAX_BYTES,
                               expected_obs_dim: int | None = None, source: str = "actor weights") -> "ActorPolicy":
        """Build a policy from untrusted bytes; ValueError names what is wrong (nothing is changed)."""
        arrays, meta = load_arrays(data, source, max_bytes)
        if meta.get("format") == CHECKPOINT_FORMAT:
            arrays = {k[len(ACTOR_PREFIX):]: v for k, v in arrays.items() if k.startswith(ACTOR_PREFIX)}
        elif meta.get("format") != ACTOR_FORMAT:
            raise ValueError(f"{source}: metadata 'format' is {meta.get('format')!r}, expected {ACTOR_FORMAT!r}")
        obs_dim = meta_int(meta, "obs_dim", source)
        if not 0 < obs_dim <= 4096:
            raise ValueError(f"{source}: metadata obs_dim={obs_dim} is outside 1..4096")
        if expected_obs_dim is not None and obs_dim != expected_obs_dim:
            raise ValueError(f"{source}: obs_dim is {obs_dim}, this robot needs {expected_obs_dim}")
        hidden = meta_int_tuple(meta, "hidden", source)
        noise = meta.get("noise", "decay")
        if noise not in ("decay", "learned"):
            raise ValueError(f"{source}: metadata 'noise' is {noise!r}, expected 'decay' or 'learned'")
        check_arrays(arrays, expected_actor_shapes(obs_dim, hidden, noise == "learned"), source)
        action_std = _parse_std(meta.get("action_std", ""), source)
        return cls(ActorWeights(arrays, obs_dim, hidden), action_std=action_std, task=meta.get("task", ""))


def _parse_std(text: str, source: str) -> float | None:
    if text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{source}: metadata 'action_std' is not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{source}: metadata 'action_std' must be finite and > 0, got {value}")
    return value


def load_actor(path: str | os.PathLike, max_bytes: int = DEFAULT_MAX_BYTES,
               expected_obs_dim: int | None = None) -> ActorPolicy:
    """Load an actor from an actor.safetensors file, a training checkpoint, or a directory holding actor.safetensors."""
    path = Path(path)
    if path.is_dir():
        path = path / "actor.safetensors"
    if not path.is_file():
        raise ValueError(f"{path}: no such actor file")
    size = path.stat().st_size
    if size > max_bytes:
        raise ValueError(f"{path}: {size} bytes exceeds the cap of {max_bytes} bytes")
    return ActorPolicy.from_safetensors_bytes(path.read_bytes(), max_bytes, expected_obs_dim, source=str(path))

