"""Training checkpoints: safetensors (actor, critic, Adam moments, sampler RNG, environment) + a JSON sidecar.

Files are `ckpt_<update:06d>.safetensors` then `ckpt_<update:06d>.json`, each written to a
temporary name and renamed, the JSON last: a checkpoint exists only once its JSON does, and the
JSON holds the SHA-256 of its tensor file. So a run killed at any instant (SIGKILL included)
leaves either the new checkpoint complete or the previous one intact, and `latest_checkpoint`
skips anything damaged. Loading validates every tensor before touching the live modules.

Exact resume also needs the environments where they were. A pymunk space in mid-episode
cannot be saved: its joints' accumulated impulses (which warm-start the next step) are opaque
to pymunk's Python API, and a space rebuilt from every body's position, angle and velocities,
or copied by pymunk itself, already differs after one step (bench/bench_resume.py). So the
env (`BatchedSwarmEnv(fresh_physics=True)`, as swarm-train builds it) starts every episode in a
fresh space, which makes an episode start a few numbers (seed, episode index per arena, the
noise generator's state: the JSON's "env_state"), and the checkpoint adds the actions stepped
since then (`env.actions`, float64, at most one episode) and the running episode returns
(`train.ep_return`); resuming rebuilds that start and replays the actions, bit for bit.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from safetensors.torch import save as _st_save

from epuck_sim.files import atomic_write_bytes

from ..actor import ACTOR_PREFIX, CHECKPOINT_FORMAT
from .networks import Actor, Critic
from .tensorfile import check_tensors, load_tensors

CRITIC_PREFIX = "critic."
OPTIM_PREFIX = "optim."
RNG_KEY = "rng.sampler"
ENV_ACTIONS_KEY = "env.actions"
EP_RETURN_KEY = "train.ep_return"
ENV_STATE = "env_state"
MAX_CHECKPOINT_BYTES = 256 * 1024 * 1024
_NAME = re.compile(r"^ckpt_(\d{6,})\.json$")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _flat_params(actor: Actor, critic: Critic) -> list[torch.nn.Parameter]:
    return [*actor.parameters(), *critic.parameters()]


def checkpoint_tensors(actor: Actor, critic: Critic, optimizer: torch.optim.Optimizer,
                       generator: torch.Generator) -> dict[str, torch.Tensor]:
    """The learner's state (networks, optimizer, sampler RNG) as named tensors."""
    tensors = {ACTOR_PREFIX + k: v.detach().clone() for k, v in actor.state_dict().items()}
    tensors.update({CRITIC_PREFIX + k: v.detach().clone() for k, v in critic.state_dict().items()})
    state = optimizer.state_dict()["state"]
    for i, st in state.items():
        tensors[f"{OPTIM_PREFIX}{i}.exp_avg"] = st["exp_avg"].detach().clone()
        tensors[f"{OPTIM_PREFIX}{i}.exp_avg_sq"] = st["exp_avg_sq"].detach().clone()
        tensors[f"{OPTIM_PREFIX}{i}.step"] = torch.as_tensor(st["step"], dtype=torch.float32).reshape(())
    tensors[RNG_KEY] = generator.get_state().clone()
    return tensors


def save_checkpoint(ckpt_dir: str | os.PathLike, update: int, actor: Actor, critic: Critic,
                    optimizer: torch.optim.Optimizer, generator: torch.Generator,
                    meta: dict[str, Any], header: dict[str, str], keep: int = 2,
                    env: EnvSnapshot | None = None) -> Path:
    """Write checkpoint `update` atomically; keep the newest `keep` checkpoints. Returns the JSON path.

    env (optional) is the environments' snapshot: its JSON state goes into the sidecar, its
    actions and episode returns into the tensor file."""
    ckpt_dir = Path(ckpt_dir)
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    tensors = checkpoint_tensors(actor, critic, optimizer, generator)
    if env is not None:
        tensors[ENV_ACTIONS_KEY] = torch.from_numpy(np.ascontiguousarray(env.actions, dtype=np.float64))
        tensors[EP_RETURN_KEY] = torch.from_numpy(np.ascontiguousarray(env.ep_return, dtype=np.float64))
        meta = {**meta, ENV_STATE: env.state}
    data = _st_save(tensors, metadata={**header, "format": CHECKPOINT_FORMAT})
    stem = f"ckpt_{update:06d}"
    atomic_write_bytes(ckpt_dir / f"{stem}.safetensors", data)
    record = {**meta, "format": CHECKPOINT_FORMAT, "update": update,
              "tensors": f"{stem}.safetensors", "sha256": _sha256(data)}
    json_path = ckpt_dir / f"{stem}.json"
    atomic_write_bytes(json_path, json.dumps(record, indent=2, sort_keys=True).encode())
    for old in list_checkpoints(ckpt_dir)[:-keep] if keep > 0 else []:
        old.unlink(missing_ok=True)
        old.with_suffix(".safetensors").unlink(missing_ok=True)
    return json_path


def list_checkpoints(ckpt_dir: str | os.PathLike) -> list[Path]:
    """JSON sidecars of the checkpoints in a directory, oldest first."""
    ckpt_dir = Path(ckpt_dir)
    if not ckpt_dir.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in ckpt_dir.iterdir() if (m := _NAME.match(p.name))]
    return [p for _, p in sorted(found)]


def read_checkpoint(json_path: str | os.PathLike, actor: Actor, critic: Critic
                    ) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """Read and validate a checkpoint against the given module shapes; ValueError names the problem."""
    json_path = Path(json_path)
    try:
        record = json.loads(json_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{json_path}: unreadable checkpoint metadata ({exc})") from None
    if not isinstance(record, dict) or record.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{json_path}: not a {CHECKPOINT_FORMAT} metadata file")
    tensor_path = json_path.with_name(str(record.get("tensors", "")))
    try:
        data = tensor_path.read_bytes()
    except OSError as exc:
        raise ValueError(f"{tensor_path}: cannot read checkpoint tensors ({exc})") from None
    if _sha256(data) != record.get("sha256"):
        raise ValueError(f"{tensor_path}: SHA-256 differs from {json_path.name} (truncated or modified)")
    tensors, _ = load_tensors(data, str(tensor_path), MAX_CHECKPOINT_BYTES)
    validate_checkpoint_tensors(tensors, actor, critic, str(tensor_path))
    return record, tensors


def validate_checkpoint_tensors(tensors: dict[str, torch.Tensor], actor: Actor, critic: Critic, source: str) -> None:
    """Names, shapes, dtypes and finiteness of every tensor a checkpoint must hold."""
    expected = {ACTOR_PREFIX + k: tuple(v.shape) for k, v in actor.state_dict().items()}
    expected.update({CRITIC_PREFIX + k: tuple(v.shape) for k, v in critic.state_dict().items()})
    params = _flat_params(actor, critic)
    if any(k.startswith(OPTIM_PREFIX) for k in tensors):
        for i, p in enumerate(params):
            expected[f"{OPTIM_PREFIX}{i}.exp_avg"] = tuple(p.shape)
            expected[f"{OPTIM_PREFIX}{i}.exp_avg_sq"] = tuple(p.shape)
            expected[f"{OPTIM_PREFIX}{i}.step"] = ()
    if RNG_KEY not in tensors:
        raise ValueError(f"{source}: missing tensor(s) ['{RNG_KEY}']")
    rng = tensors[RNG_KEY]
    if rng.dtype != torch.uint8 or rng.ndim != 1:
        raise ValueError(f"{source}: tensor '{RNG_KEY}' must be a 1-D uint8 RNG state")
    _check_env_tensors(tensors, source)
    check_tensors({k: v for k, v in tensors.items() if k not in (RNG_KEY, *_ENV_KEYS)}, expected, source)


_ENV_KEYS = (ENV_ACTIONS_KEY, EP_RETURN_KEY)


def _check_env_tensors(tensors: dict[str, torch.Tensor], source: str) -> None:
    """The environment tensors: both or neither, float64, actions (T, B, 2), returns (B,) finite."""
    present = [k for k in _ENV_KEYS if k in tensors]
    if not present:
        return
    if len(present) != len(_ENV_KEYS):
        raise ValueError(f"{source}: tensor '{present[0]}' without {sorted(set(_ENV_KEYS) - set(present))}")
    actions, ep_return = tensors[ENV_ACTIONS_KEY], tensors[EP_RETURN_KEY]
    for name, t in ((ENV_ACTIONS_KEY, actions), (EP_RETURN_KEY, ep_return)):
        if t.dtype != torch.float64:
            raise ValueError(f"{source}: tensor '{name}' has dtype {t.dtype}, expected float64")
    if ep_return.ndim != 1 or not bool(torch.isfinite(ep_return).all()):
        raise ValueError(f"{source}: tensor '{EP_RETURN_KEY}' must be 1-D and finite (got shape {tuple(ep_return.shape)})")
    if actions.ndim != 3 or actions.shape[1:] != (ep_return.shape[0], 2):
        raise ValueError(f"{source}: tensor '{ENV_ACTIONS_KEY}' must have shape (T, {ep_return.shape[0]}, 2) "
                         f"(got {tuple(actions.shape)})")


@dataclass(frozen=True)
class EnvSnapshot:
    """What a checkpoint holds of the environments: env.snapshot()'s JSON state and actions,
    and the trainer's running episode return per row."""

    state: dict[str, Any]
    actions: np.ndarray
    ep_return: np.ndarray


def env_snapshot(record: dict[str, Any], tensors: dict[str, torch.Tensor]) -> EnvSnapshot | None:
    """The environment part of a validated checkpoint; None when it has none (an older
    checkpoint, or an env without snapshot())."""
    state = record.get(ENV_STATE)
    if not isinstance(state, dict) or ENV_ACTIONS_KEY not in tensors:
        return None
    return EnvSnapshot(state, tensors[ENV_ACTIONS_KEY].numpy().copy(), tensors[EP_RETURN_KEY].numpy().copy())


def apply_checkpoint(tensors: dict[str, torch.Tensor], actor: Actor, critic: Critic,
                     optimizer: torch.optim.Optimizer, generator: torch.Generator) -> None:
    """Load validated tensors into the live modules, optimizer and sampler RNG."""
    actor.load_state_dict({k[len(ACTOR_PREFIX):]: v for k, v in tensors.items() if k.startswith(ACTOR_PREFIX)})
    critic.load_state_dict({k[len(CRITIC_PREFIX):]: v for k, v in tensors.items() if k.startswith(CRITIC_PREFIX)})
    sd = optimizer.state_dict()
    state = {}
    for i in range(len(_flat_params(actor, critic))):
        if f"{OPTIM_PREFIX}{i}.step" in tensors:
            state[i] = {"step": tensors[f"{OPTIM_PREFIX}{i}.step"].clone(),
                        "exp_avg": tensors[f"{OPTIM_PREFIX}{i}.exp_avg"].clone(),
                        "exp_avg_sq": tensors[f"{OPTIM_PREFIX}{i}.exp_avg_sq"].clone()}
    optimizer.load_state_dict({"state": state, "param_groups": sd["param_groups"]})
    generator.set_state(tensors[RNG_KEY].clone())


class ResumeError(ValueError):
    """A run directory cannot be continued (its PPO checkpoints all damaged or of another
    config, or an IRL run of another configuration); the message says why and what to do."""


def latest_checkpoint(ckpt_dir: str | os.PathLike, actor: Actor, critic: Critic, log: Callable[[str], None] | None = None
                      ) -> tuple[dict[str, Any], dict[str, torch.Tensor]] | None:
    """The newest checkpoint that validates; None if the directory holds none.

    A damaged checkpoint is skipped with a log line naming it (`log`, default stderr), and an
    older one is used. When checkpoints exist but none loads, ResumeError lists every failure:
    the caller must not start over silently (that would discard the run), nor delete them.
    """
    log = log or (lambda line: print(line, file=sys.stderr, flush=True))
    failures = []
    for json_path in reversed(list_checkpoints(ckpt_dir)):
        try:
            found = read_checkpoint(json_path, actor, critic)
        except ValueError as exc:
            failures.append(str(exc))
            log(f"[swarm-train] skipping damaged checkpoint {json_path.name}: {exc}")
            continue
        if failures:
            log(f"[swarm-train] using the older checkpoint {json_path.name} instead "
                f"({len(failures)} newer one(s) skipped)")
        return found
    if failures:
        raise ResumeError(f"{ckpt_dir}: none of the {len(failures)} checkpoint(s) loads ({'; '.join(failures)}); "
                          "nothing was deleted: repair or move them away, or pass --no-resume to start over")
    return None
