"""Safe reading of safetensors data from outside: size cap, header parse, names, shapes, dtype, finiteness.

Every failure raises ValueError naming the source and the problem, so a caller (a node that
receives weights at run time, a resume from a damaged checkpoint) can report it and keep its
previous state. Nothing is unpickled.
"""
from __future__ import annotations

import json
import struct
from typing import Mapping

import torch
from safetensors.torch import load as _st_load

DEFAULT_MAX_BYTES = 16 * 1024 * 1024


def read_header_metadata(data: bytes, source: str) -> dict[str, str]:
    """The `__metadata__` string map of a safetensors blob (checks the header is complete)."""
    if len(data) < 8:
        raise ValueError(f"{source}: truncated ({len(data)} bytes, no safetensors header)")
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


def capped_bytes(data: object, source: str, max_bytes: int) -> bytes:
    """data as bytes, or a ValueError naming source if it is not bytes or exceeds max_bytes."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"{source}: expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) > max_bytes:
        raise ValueError(f"{source}: {len(data)} bytes exceeds the cap of {max_bytes} bytes")
    return data


def load_tensors(data: bytes, source: str, max_bytes: int = DEFAULT_MAX_BYTES) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """Parse a safetensors blob into (tensors, metadata), rejecting oversize or damaged data."""
    data = capped_bytes(data, source, max_bytes)
    meta = read_header_metadata(data, source)
    try:
        tensors = _st_load(data)
    except Exception as exc:  # safetensors raises its own error type for damaged data
        raise ValueError(f"{source}: truncated or corrupt safetensors data ({exc})") from None
    return tensors, meta


def check_tensors(tensors: Mapping[str, torch.Tensor], expected: Mapping[str, tuple[int, ...]], source: str,
                  dtype: torch.dtype = torch.float32) -> None:
    """Require exactly the expected names, each with its shape and dtype and only finite values."""
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing:
        raise ValueError(f"{source}: missing tensor(s) {missing}")
    if extra:
        raise ValueError(f"{source}: unexpected tensor(s) {extra}")
    for name, shape in expected.items():
        t = tensors[name]
        if tuple(t.shape) != tuple(shape):
            raise ValueError(f"{source}: tensor '{name}' has shape {tuple(t.shape)}, expected {tuple(shape)}")
        if t.dtype != dtype:
            raise ValueError(f"{source}: tensor '{name}' has dtype {t.dtype}, expected {dtype}")
        if not bool(torch.isfinite(t).all()):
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
