"""Provenance written next to every checkpoint and exported actor: versions and git revision."""
from __future__ import annotations

import importlib.metadata
import subprocess
from pathlib import Path

PACKAGES = ("policy_node", "epuck_sim", "torch", "numpy", "pymunk", "safetensors")


def package_versions() -> dict[str, str]:
    """Installed versions of the packages a trained actor depends on."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_revision(start: Path | None = None) -> str:
    """`git describe`-like revision of the source tree ("<sha>[-dirty]"), or "unknown"."""
    cwd = start or Path(__file__).resolve().parent
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True,
                             timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return sha + ("-dirty" if dirty else "")
