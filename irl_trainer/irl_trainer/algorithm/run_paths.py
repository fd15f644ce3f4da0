"""Paths in a run's metrics.json, stored so that a copied or moved run directory still names
its own files.

A file inside the run directory (the rounds' rewards, policies and bags, a live round's set-aside
recordings) is stored relative to the run directory, with ``/`` separators. A file outside it
(the expert bags) is stored as an absolute path. The top-level field
``"paths_relative_to": "run_directory"`` says a metrics.json follows this rule.

Files written before that field existed hold each path as the run was given it: absolute, or
relative to the working directory the run was started in. :func:`candidates` still finds
those. :func:`legacy_run_file` turns one of them into the new form when such a run is resumed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

METRICS_FILE = "metrics.json"      # a run's record, in its run directory
RUN_FORMAT = "swarm-irl-run/2"      # its "format" field
FIELD = "paths_relative_to"
RUN_DIRECTORY = "run_directory"
#: path fields of a round's record: files inside the run directory by construction
ROUND_FILES = ("reward", "policy", "bag", "next_reward")
#: path fields of metrics.json's "final" and "last_round" summaries
SUMMARY_FILES = ("policy_path", "reward_path")


def store(path: str | Path, run_dir: str | Path) -> str:
    """How metrics.json stores `path`: relative to run_dir if inside it, else absolute."""
    p = Path(path).resolve()
    try:
        return p.relative_to(Path(run_dir).resolve()).as_posix()
    except ValueError:
        return str(p)


def relative_to_run(metrics: Mapping[str, Any]) -> bool:
    """True if metrics.json stores its relative paths against the run directory."""
    return metrics.get(FIELD) == RUN_DIRECTORY


def candidates(stored: str, run_dir: Path, metrics: Mapping[str, Any]) -> list[Path]:
    """Where a stored path may be, in order. An absolute path is taken as it is. A relative
    path of a current file is relative to the run directory. One of an older file is relative to
    the working directory the run was started in. That is this one, or (the reader runs
    elsewhere) an ancestor of the run directory, such as the repository root."""
    p = Path(stored)
    if p.is_absolute():
        return [p]
    if relative_to_run(metrics):
        return [run_dir / p]
    return [p, run_dir / p] + [a / p for a in Path(run_dir).resolve().parents]


def resolve(stored: str, run_dir: str | Path, metrics: Mapping[str, Any]) -> Path:
    """The first of :func:`candidates` that exists, else the first one, so the caller's error
    names where the file should be."""
    found = candidates(stored, Path(run_dir), metrics)
    return next((c for c in found if c.exists()), found[0])


def legacy_run_file(stored: str, run_dir: str | Path) -> str:
    """The new form of a path an older metrics.json gives for a file of the run itself. The
    run directory's own copy comes first, found by the longest tail of the stored path that
    exists in it, so a moved run keeps its own files. Otherwise the path as stored, if it exists."""
    run_dir = Path(run_dir)
    parts = Path(stored).parts
    for i in range(1 if Path(stored).is_absolute() else 0, len(parts)):
        tail = Path(*parts[i:])
        if (run_dir / tail).exists():
            return tail.as_posix()
    return store(stored, run_dir) if Path(stored).exists() else stored


def in_run(run_dir: str | Path, stored: str) -> Path:
    """A path as the current form stores it: absolute as it is, relative under run_dir."""
    p = Path(stored)
    return p if p.is_absolute() else Path(run_dir) / p


def expert_entry(summary: dict[str, Any], run_dir: str | Path) -> dict[str, Any]:
    """metrics.json's "expert" entry with its bag paths stored by :func:`store` (the list,
    the keys of bag_sha256 and each account's bag)."""
    out = dict(summary)
    out["bags"] = [store(b, run_dir) for b in summary.get("bags") or []]
    out["bag_sha256"] = {store(b, run_dir): h for b, h in (summary.get("bag_sha256") or {}).items()}
    out["accounts"] = [{**a, "bag": store(a["bag"], run_dir)} if isinstance(a, dict) and a.get("bag") else a
                       for a in summary.get("accounts") or []]
    return out


def upgrade(metrics: dict[str, Any], run_dir: str | Path) -> dict[str, Any]:
    """An older metrics.json (paths as the run was given them) in the current form, for
    resuming it. The rounds' files are the run directory's own copies (legacy_run_file). The
    expert bags are found as :func:`resolve` finds them, then stored absolute."""
    if relative_to_run(metrics):
        return metrics
    run_dir = Path(run_dir)
    out = dict(metrics)
    if isinstance(metrics.get("expert"), dict):
        expert = dict(metrics["expert"])
        for key in ("bags", "bag_sha256", "accounts"):
            if key in expert:
                expert[key] = _found(expert[key], run_dir, metrics)
        out["expert"] = expert_entry(expert, run_dir)
    out["rounds"] = [_upgrade_round(r, run_dir) if isinstance(r, dict) else r
                     for r in metrics.get("rounds") or []]
    for key in ("final", "last_round"):
        if isinstance(metrics.get(key), dict):
            out[key] = {**metrics[key], **{f: legacy_run_file(str(metrics[key][f]), run_dir)
                                          for f in SUMMARY_FILES if metrics[key].get(f)}}
    out[FIELD] = RUN_DIRECTORY
    return out


def _found(value: Any, run_dir: Path, metrics: Mapping[str, Any]) -> Any:
    """Expert bag paths (a list, the keys of a dict, or accounts' "bag") as resolve finds them."""
    if isinstance(value, list):
        return [str(resolve(v, run_dir, metrics)) if isinstance(v, str) else
                ({**v, "bag": str(resolve(v["bag"], run_dir, metrics))}
                 if isinstance(v, dict) and isinstance(v.get("bag"), str) else v) for v in value]
    if isinstance(value, dict):
        return {str(resolve(k, run_dir, metrics)): v for k, v in value.items()}
    return value


def _upgrade_round(rec: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    out = {**rec, **{f: legacy_run_file(str(rec[f]), run_dir) for f in ROUND_FILES if rec.get(f)}}
    collection = rec.get("collection")
    if isinstance(collection, dict) and isinstance(collection.get("attempts"), list):
        out["collection"] = {**collection, "attempts": [
            {**a, **{f: legacy_run_file(str(a[f]), run_dir) for f in ("bag", "moved_to") if a.get(f)}}
            if isinstance(a, dict) else a for a in collection["attempts"]]}
    return out
