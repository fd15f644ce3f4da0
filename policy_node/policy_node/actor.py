"""ActorPolicy: the trained shared actor as a small, validated, numpy-in numpy-out object.

This is what leaves training: the ROS policy node, evaluation and IRL load it from an
`actor.safetensors` file or from bytes pushed at run time. The safetensors header metadata
makes the file self-describing (format, obs_dim, hidden sizes, noise scheme, std, task), and
`from_safetensors_bytes` validates size, names, shapes, dtype and finiteness before use.

`act` runs a batch through torch (training, evaluation); `act_one` runs one observation
through the same weights in numpy, for the policy node's one robot per step, where torch's
per-call dispatch cost ~10x the arithmetic (measured in the lockstep graph).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
import numpy as np
import torch
from safetensors.torch import save as _st_save

from .ppo.networks import ACTION_DIM, Actor, expected_actor_shapes
from .ppo.tensorfile import DEFAULT_MAX_BYTES, check_tensors, load_tensors, meta_int, meta_int_tuple

ACTOR_FORMAT = "swarm-irl-actor/1"
CHECKPOINT_FORMAT = "swarm-irl-ppo-checkpoint/1"
ACTOR_PREFIX = "actor."


class ActorPolicy:
    """A shared actor for B robots at once: obs (B, obs_dim) -> wheel commands (B, 2) in [-1, 1]."""

    def __init__(self, actor: Actor, action_std: float | None = None, task: str = "",
                 seed: int | None = None) -> None:
        self.actor = actor.eval()
        self.action_std = action_std
        self.task = task
        self.reseed(0 if seed is None else seed)
        # float32 copies of the weights for act_one (the actor is not trained in place here)
        self._np_layers = [(layer.weight.detach().numpy().copy(), layer.bias.detach().numpy().copy())
                           for layer in actor.layers]
        self._np_std = (np.exp(actor.log_std.detach().numpy().astype(np.float64))
                        if actor.log_std is not None else None)

    def reseed(self, seed: int) -> None:
        """Restart the action-noise generator, so that stochastic runs repeat."""
        self._gen = torch.Generator().manual_seed(int(seed))

    @property
    def obs_dim(self) -> int:
        return self.actor.obs_dim

    @property
    def noise(self) -> str:
        return "learned" if self.actor.log_std is not None else "decay"

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Wheel commands for a batch of observations; sampled from the policy if not deterministic."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"ActorPolicy.act: obs must have shape (B, {self.obs_dim}), got {obs.shape}")
        with torch.no_grad():
            mean = self.actor(torch.from_numpy(obs))
            if not deterministic:
                std = torch.exp(self.actor.log_std) if self.actor.log_std is not None else self.action_std
                if std is None:
                    raise ValueError("ActorPolicy.act: stochastic actions need an action_std")
                mean = mean + std * torch.randn(mean.shape, generator=self._gen)
        return mean.clamp_(-1.0, 1.0).numpy()

    def act_one(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Wheel commands (2,) for one observation (obs_dim,), computed in numpy (float32).

        Equal to ``act(obs[None])[0]`` up to float32 rounding; stochastic actions draw their
        noise from the same generator as `act`.
        """
        x = np.asarray(obs, dtype=np.float32)
        if x.shape != (self.obs_dim,):
            raise ValueError(f"ActorPolicy.act_one: obs must have shape ({self.obs_dim},), got {x.shape}")
        for w, b in self._np_layers:
            x = np.tanh(w @ x + b)
        if not deterministic:
            std = self._np_std if self._np_std is not None else self.action_std
            if std is None:
                raise ValueError("ActorPolicy.act_one: stochastic actions need an action_std")
            x = x + std * torch.randn(x.shape, generator=self._gen).numpy()
        return np.minimum(np.maximum(x, -1.0), 1.0)

    def metadata(self) -> dict[str, str]:
        """Header metadata written with the weights."""
        return {
            "format": ACTOR_FORMAT,
            "obs_dim": str(self.obs_dim),
            "action_dim": str(ACTION_DIM),
            "hidden": ",".join(str(h) for h in self.actor.hidden),
            "noise": self.noise,
            "action_std": "" if self.action_std is None else repr(float(self.action_std)),
            "task": self.task,
        }

    def to_safetensors_bytes(self) -> bytes:
        """The actor as safetensors bytes (what `from_safetensors_bytes` accepts)."""
        tensors = {k: v.detach().contiguous().clone() for k, v in self.actor.state_dict().items()}
        return _st_save(tensors, metadata=self.metadata())

    def save(self, path: str | os.PathLike) -> Path:
        """Write actor.safetensors atomically (temp file + rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_bytes(self.to_safetensors_bytes())
        os.replace(tmp, path)
        return path

    @classmethod
    def from_safetensors_bytes(cls, data: bytes, max_bytes: int = DEFAULT_MAX_BYTES,
                               expected_obs_dim: int | None = None, source: str = "actor weights") -> "ActorPolicy":
        """Build a policy from untrusted bytes; ValueError names what is wrong (nothing is changed)."""
        tensors, meta = load_tensors(data, source, max_bytes)
        if meta.get("format") == CHECKPOINT_FORMAT:
            tensors = {k[len(ACTOR_PREFIX):]: v for k, v in tensors.items() if k.startswith(ACTOR_PREFIX)}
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
        check_tensors(tensors, expected_actor_shapes(obs_dim, hidden, noise == "learned"), source)
        action_std = _parse_std(meta.get("action_std", ""), source)
        actor = Actor(obs_dim, hidden, learned_std=noise == "learned")
        actor.load_state_dict(tensors)
        return cls(actor, action_std=action_std, task=meta.get("task", ""))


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

