"""Safe reading of safetensors data from outside: size cap, header parse, names, shapes, dtype, finiteness.

Every failure raises ValueError naming the source and the problem, so a caller (a node that
receives weights at run time, a resume from a damaged checkpoint) can report it and keep its
previous state. Nothing is unpickled.
"""
from __future__ import annotations

from typing import Mapping

import torch
from safetensors.torch import load as _st_load

# The torch-free parts live in policy_node.safe_weights (the policy node reads weights without torch).
from ..safe_weights import DEFAULT_MAX_BYTES, capped_bytes, read_header_metadata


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
