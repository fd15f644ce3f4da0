"""Where a result came from: package versions and the source revision, one way everywhere.

Written next to every trained actor and checkpoint (swarm-train), into every run's
metrics.json and transfer.json (swarm-irl), and into every bag's description (the simulator
and the recorder), so a figure can be traced to the code that made it.
"""
from __future__ import annotations

import importlib.metadata
import subprocess
from pathlib import Path

__all__ = ["PROJECT_PACKAGES", "RESULT_PACKAGES", "package_versions", "git_revision"]

PROJECT_PACKAGES = ("epuck_sim", "policy_node", "irl_trainer")
#: the packages whose versions shape a training or IRL result
RESULT_PACKAGES = PROJECT_PACKAGES + ("torch", "numpy", "pymunk", "safetensors")
NOT_INSTALLED = "not installed"


def package_versions(names: tuple[str, ...] = RESULT_PACKAGES) -> dict[str, str]:
    """{name: installed version, or "not installed"} for each package name."""
    out = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = NOT_INSTALLED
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
