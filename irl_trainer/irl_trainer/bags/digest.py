"""Content hashes of files and bag directories: what a run records of its expert bags, so a
resume can tell that the bags changed under it."""
from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["sha256_file", "bag_sha256"]


def sha256_file(path: Path) -> str:
    """sha256 (hex) of one file's contents, read in 1 MiB pieces."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def bag_sha256(bag: Path) -> str:
    """One sha256 over a bag directory's files (names and contents, sorted)."""
    h = hashlib.sha256()
    for f in sorted(q for q in Path(bag).rglob("*") if q.is_file()):
        h.update(str(f.relative_to(bag)).encode())
        h.update(bytes.fromhex(sha256_file(f)))
    return h.hexdigest()
