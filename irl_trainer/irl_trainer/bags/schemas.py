"""Message definitions (schema encoding ``ros2msg``) and type hashes from the installed interfaces.

rosbag2 stores, per message type, the .msg text followed by every nested type as a line of 80
``=``, ``MSG: pkg/Type`` and that type's .msg text; and, per topic, the type's RIHS01 hash.
Both come from the interface packages' share/<pkg>/msg/ directory (the .msg and the .json
type description that rosidl generates), so they are exactly what a ROS 2 build ships.
"""
from __future__ import annotations

import functools
import json
import os
import sys
from pathlib import Path

SEPARATOR = "=" * 80


class SchemaError(LookupError):
    """Raised when a message type's .msg or type description cannot be found or parsed."""


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg" and parts[0] and parts[2]:
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise SchemaError(f"message type {type_name!r} is not of the form pkg/msg/Type")


def share_roots() -> list[Path]:
    """Install prefixes searched for share/<pkg>/msg (AMENT_PREFIX_PATH, then this Python's prefix)."""
    roots = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for p in (sys.prefix, sys.base_prefix):
        if Path(p) not in roots:
            roots.append(Path(p))
    return roots


@functools.lru_cache(maxsize=None)
def _interface_file(type_name: str, suffix: str) -> Path:
    pkg, name = _split(type_name)
    for root in share_roots():
        candidate = root / "share" / pkg / "msg" / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    raise SchemaError(f"no share/{pkg}/msg/{name}{suffix} under {[str(r) for r in share_roots()]} "
                      f"for message type {type_name!r}")


@functools.lru_cache(maxsize=None)
def _type_description(type_name: str) -> dict:
    path = _interface_file(type_name, ".json")
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise SchemaError(f"cannot read type description {path}: {exc}") from exc


def full_type_name(type_name: str) -> str:
    """Normalise "pkg/Type" or "pkg/msg/Type" to "pkg/msg/Type"."""
    pkg, name = _split(type_name)
    return f"{pkg}/msg/{name}"


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01 type hash of a message type, as rosbag2 stores it in ``type_description_hash``."""
    full = full_type_name(type_name)
    desc = _type_description(full)
    for entry in desc.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry["hash_string"])
    raise SchemaError(f"type description of {full} has no hash for itself")


def _nested_types(type_name: str) -> list[str]:
    """Nested field types of one message, in field order (from its type description)."""
    desc = _type_description(type_name)["type_description_msg"]
    records = {d["type_name"]: d for d in desc.get("referenced_type_descriptions", [])}
    records[desc["type_description"]["type_name"]] = desc["type_description"]
    record = records.get(full_type_name(type_name))
    if record is None:
        raise SchemaError(f"type description of {type_name} does not describe it")
    return [f["type"]["nested_type_name"] for f in record["fields"] if f["type"]["nested_type_name"]]


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of a type: its .msg text and all dependencies, depth first."""
    full = full_type_name(type_name)
    parts = [_interface_file(full, ".msg").read_text()]
    seen = {full}
    stack = list(reversed(_nested_types(full)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        pkg, name = _split(dep)
        text = _interface_file(dep, ".msg").read_text()
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{name}\n{text}")
        stack.extend(reversed(_nested_types(dep)))
    return "\n".join(p.rstrip("\n") for p in parts) + "\n"
