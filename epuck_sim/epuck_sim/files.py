"""Writing files so that a reader, or a restart after a kill, sees the old file or the new one.

One way for the whole project: the bytes go to a temporary file in the same folder, are
flushed to disk (fsync), and replace the target in one rename; the temporary file is removed
if anything fails. JSON goes through :func:`jsonable` first, so numpy numbers, paths and
NaN/inf (written as null: JSON has no NaN) never make an unreadable or non-standard file.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_text", "jsonable", "json_round_trip", "write_json"]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically (temporary file, fsync, rename); creates the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")   # per process: two writers never share one
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(x: Any) -> Any:
    """x with numpy scalars and arrays as Python numbers and lists, paths as strings, tuples as
    lists, dict keys as strings and NaN/inf as None: what json.dumps writes as standard JSON."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        return jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


def json_round_trip(x: Any) -> Any:
    """x as it reads back from a JSON file (tuples become lists, NaN None, ...): what a saved
    config is compared with."""
    return json.loads(json.dumps(jsonable(x)))


def write_json(path: str | os.PathLike, data: Any, *, sort_keys: bool = False,
               default: Callable[[Any], Any] | None = None) -> Path:
    """`data` as indented, standard JSON (see :func:`jsonable`), written atomically; `default`
    as json.dumps takes it, for other objects."""
    text = json.dumps(jsonable(data), indent=2, sort_keys=sort_keys, allow_nan=False, default=default)
    return atomic_write_text(path, text + "\n")
