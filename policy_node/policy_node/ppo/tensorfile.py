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
from ..safe_weights import DEFAULT_MAX_BYTES, check_arrays, parse_safetensors


def load_tensors(data: bytes, source: str, max_bytes: int = DEFAULT_MAX_BYTES) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    """Parse a safetensors blob into (tensors, metadata), rejecting oversize or damaged data."""
    return parse_safetensors(data, source, max_bytes, _st_load)


def check_tensors(tensors: Mapping[str, torch.Tensor], expected: Mapping[str, tuple[int, ...]], source: str) -> None:
    """Require exactly the expected names, each with its shape, dtype float32 and only finite
    values: `safe_weights.check_arrays` on the tensors' numpy views (no copy for CPU tensors)."""
    arrays = {}
    for name, t in tensors.items():
        try:
            arrays[name] = t.detach().cpu().numpy()
        except TypeError:                # a dtype numpy has no view of (e.g. bfloat16): not float32
            raise ValueError(f"{source}: tensor '{name}' has dtype {t.dtype}, expected float32") from None
    check_arrays(arrays, expected, source)
