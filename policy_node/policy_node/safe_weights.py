"""Safe reading of safetensors weights from outside into numpy, without torch.

What a robot-side process needs to take weights it did not write: a size cap, the header
parsed and checked before the body, exact tensor names, shapes, float32 dtype and finite
values, and the actor MLP's tensor layout. Every failure is a ValueError naming the source
and the problem, so the caller (a node receiving weights at run time) reports it and keeps
its previous state. Nothing is unpickled: safetensors only, read by ``safetensors.numpy``.
The torch side (``policy_node.ppo.tensorfile``, training and checkpoints) reuses the header
and metadata helpers from here.
"""
from __future__ import annotations

import json
import struct
from typing import Any, Callable, Mapping

import numpy as np
from safetensors.numpy import load as _st_load_numpy

DEFAULT_MAX_BYTES = 16 * 1024 * 1024
ACTION_DIM = 2
"""Actor outputs: left and right wheel commands."""


def read_header_metadata(data: bytes, source: str) -> dict[str, str]:
    """The `__metadata__` string map of a safetensors blob (checks the header is complete)."""
    if len(data) < 8:
        raise ValueError(f"{source}: truncated ({len(data)} bytes, no safetensors header)")
    kind = _other_format(data)
    if kind:
        raise ValueError(f"{source}: not a safetensors file ({kind}; weights are only read as safetensors)")
    (header_len,) = struct.unpack("<Q", data[:8])
    if header_len > len(data) - 8:
        raise ValueError(f"{source}: truncated (header claims {header_len} bytes, {len(data) - 8} present)")
    try:
        header = json.loads(data[8:8 + header_len])
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{source}: not a safetensors file (header is not JSON: {exc})") from None
    if not isinstance(header, dict):
        raise ValueError(f"{source}: not a safetensors file (header is not a JSON object)")
    meta = header.get("__metadata__") or {}
    if not isinstance(meta, dict):
        raise ValueError(f"{source}: __metadata__ is not a string map")
    return {str(k): str(v) for k, v in meta.items()}


def _other_format(data: bytes) -> str:
    """What `data` looks like when it cannot be safetensors (whose JSON header starts at byte
    8 with '{'), or '' when it may be. Named so a pushed pickle is not called "truncated"."""
    if data[:2] in (b"\x80\x02", b"\x80\x03", b"\x80\x04", b"\x80\x05"):
        return "it is a Python pickle, e.g. of torch.save's legacy format, which is never unpickled"
    if data[:4] == b"PK\x03\x04":
        return "it is a zip archive, e.g. of torch.save, which holds a pickle and is never unpickled"
    if len(data) > 8 and data[8:9] != b"{":
        return "no JSON header after the 8-byte length"
    return ""


def capped_bytes(data: object, source: str, max_bytes: int) -> bytes:
    """data as bytes, or a ValueError naming source if it is not bytes or exceeds max_bytes."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"{source}: expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) > max_bytes:
        raise ValueError(f"{source}: {len(data)} bytes exceeds the cap of {max_bytes} bytes")
    return data


def parse_safetensors(data: bytes, source: str, max_bytes: int, loader: Callable[[bytes], dict[str, Any]]
                      ) -> tuple[dict[str, Any], dict[str, str]]:
    """Cap, read the header's metadata, then `loader(data)` (safetensors' numpy or torch load);
    every failure is a ValueError naming `source`."""
    data = capped_bytes(data, source, max_bytes)
    meta = read_header_metadata(data, source)
    try:
        values = loader(data)
    except Exception as exc:  # safetensors raises its own error type for damaged data
        raise ValueError(f"{source}: truncated or corrupt safetensors data ({exc})") from None
    return values, meta


def load_arrays(data: bytes, source: str, max_bytes: int = DEFAULT_MAX_BYTES
                ) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Parse a safetensors blob into (numpy arrays, metadata), rejecting oversize or damaged data."""
    return parse_safetensors(data, source, max_bytes, _st_load_numpy)


def check_arrays(arrays: Mapping[str, np.ndarray], expected: Mapping[str, tuple[int, ...]], source: str) -> None:
    """Require exactly the expected names, each with its shape, dtype float32 and only finite values."""
    missing = sorted(set(expected) - set(arrays))
    extra = sorted(set(arrays) - set(expected))
    if missing:
        raise ValueError(f"{source}: missing tensor(s) {missing}")
    if extra:
        raise ValueError(f"{source}: unexpected tensor(s) {extra}")
    for name, shape in expected.items():
        a = arrays[name]
        if tuple(a.shape) != tuple(shape):
            raise ValueError(f"{source}: tensor '{name}' has shape {tuple(a.shape)}, expected {tuple(shape)}")
        if a.dtype != np.float32:
            raise ValueError(f"{source}: tensor '{name}' has dtype {a.dtype}, expected float32")
        if not bool(np.isfinite(a).all()):
            raise ValueError(f"{source}: tensor '{name}' holds non-finite values (NaN or inf)")


def meta_int(meta: Mapping[str, str], key: str, source: str) -> int:
    """An integer metadata field, or a ValueError naming it."""
    try:
        return int(meta[key])
    except KeyError:
        raise ValueError(f"{source}: metadata field '{key}' is missing") from None
    except ValueError:
        raise ValueError(f"{source}: metadata field '{key}' is not an integer: {meta[key]!r}") from None


def meta_int_tuple(meta: Mapping[str, str], key: str, source: str) -> tuple[int, ...]:
    """A comma-separated positive-int metadata field such as hidden sizes."""
    if key not in meta:
        raise ValueError(f"{source}: metadata field '{key}' is missing")
    try:
        values = tuple(int(p) for p in meta[key].split(","))
    except ValueError:
        raise ValueError(f"{source}: metadata field '{key}' is not a list of ints: {meta[key]!r}") from None
    if not values or any(v <= 0 or v > 4096 for v in values):
        raise ValueError(f"{source}: metadata field '{key}' has sizes outside 1..4096: {values}")
    return values


def expected_actor_shapes(obs_dim: int, hidden: tuple[int, ...], learned_std: bool) -> dict[str, tuple[int, ...]]:
    """Tensor name -> shape of the actor MLP (``layers.<i>.weight|bias``, ``log_std``), the
    names torch's ``Actor.state_dict()`` uses, for validating outside weights."""
    sizes = [obs_dim, *hidden, ACTION_DIM]
    shapes: dict[str, tuple[int, ...]] = {}
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        shapes[f"layers.{i}.weight"] = (b, a)
        shapes[f"layers.{i}.bias"] = (b,)
    if learned_std:
        shapes["log_std"] = (ACTION_DIM,)
    return shapes
