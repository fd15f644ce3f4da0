"""QoS profiles in the form rosbag2 (metadata version 9, Jazzy) stores them.

metadata.yaml holds each topic's ``offered_qos_profiles`` as a YAML list of mappings with
lower-case policy names; the MCAP channel holds the same list serialised as a YAML string in
its ``offered_qos_profiles`` metadata. Readers (rosbag2, rosbags) match a channel to its
metadata.yaml entry by comparing the two, and silently skip the channel's messages if they
differ, so both are always produced here from one list.
"""
from __future__ import annotations

import ast
import functools
from typing import Any, Iterable, Mapping, Sequence, Union

import yaml
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

QosDict = dict[str, Any]
QosLike = Union[QoSProfile, Mapping[str, Any]]

_POLICIES = {
    "history": HistoryPolicy,
    "reliability": ReliabilityPolicy,
    "durability": DurabilityPolicy,
    "liveliness": LivelinessPolicy,
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
         "liveliness_lease_duration", "avoid_ros_namespace_conventions")


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


class QosError(ValueError):
    """Raised when a QoS profile cannot be represented in rosbag2 form."""


def _duration(value: Any, key: str) -> dict[str, int]:
    if isinstance(value, Duration):
        ns = value.nanoseconds
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
    if isinstance(value, Mapping) and set(value) == {"sec", "nsec"}:
        return {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
    raise QosError(f"QoS field {key!r} must be a Duration or {{sec, nsec}}, got {value!r}")


def qos_to_dict(qos: QosLike) -> QosDict:
    """rosbag2 v9 mapping of one QoS profile (rclpy QoSProfile or an existing mapping)."""
    if isinstance(qos, QoSProfile):
        return {
            "history": qos.history.name.lower(),
            "depth": int(qos.depth),
            "reliability": qos.reliability.name.lower(),
            "durability": qos.durability.name.lower(),
            "deadline": _duration(qos.deadline, "deadline"),
            "lifespan": _duration(qos.lifespan, "lifespan"),
            "liveliness": qos.liveliness.name.lower(),
            "liveliness_lease_duration": _duration(qos.liveliness_lease_duration,
                                                   "liveliness_lease_duration"),
            "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
        }
    if isinstance(qos, Mapping):
        missing = [k for k in _KEYS if k not in qos]
        if missing:
            raise QosError(f"QoS mapping lacks {missing}")
        out: QosDict = {}
        for key in _KEYS:
            value = qos[key]
            if key in _POLICIES:
                enum = _POLICIES[key]
                name = enum(value).name if isinstance(value, int) else str(value).upper()
                if name not in enum.__members__:
                    raise QosError(f"QoS field {key!r} has unknown value {value!r}")
                out[key] = name.lower()
            elif key in _DURATIONS:
                out[key] = _duration(value, key)
            elif key == "depth":
                out[key] = int(value)
            else:
                out[key] = bool(value)
        return out
    raise QosError(f"not a QoS profile: {qos!r}")


def qos_list(profiles: QosLike | Sequence[QosLike] | None) -> list[QosDict]:
    """Normalise one profile, a sequence of profiles or None into a list of rosbag2 mappings."""
    if profiles is None:
        return []
    if isinstance(profiles, (QoSProfile, Mapping)):
        return [qos_to_dict(profiles)]
    return [qos_to_dict(p) for p in profiles]


def qos_yaml(profiles: Iterable[QosDict]) -> str:
    """YAML text of a profile list, as stored in the MCAP channel metadata."""
    items = list(profiles)
    if not items:
        return ""
    return _qos_yaml_cached(repr(items))


@functools.lru_cache(maxsize=256)
def _qos_yaml_cached(key: str) -> str:
    items = ast.literal_eval(key)       # repr of plain dicts/lists of str, int, bool
    return yaml.dump(items, Dumper=_DUMPER, default_flow_style=False, sort_keys=False).strip()


def parse_qos_yaml(text: str) -> list[QosDict]:
    """Inverse of :func:`qos_yaml` (also accepts the integer enums of older rosbag2 versions)."""
    if not text.strip():
        return []
    try:
        items = yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as exc:
        raise QosError(f"offered_qos_profiles is not valid YAML: {exc}") from exc
    if not isinstance(items, list):
        raise QosError(f"offered_qos_profiles must be a list, got {type(items).__name__}")
    return [qos_to_dict(i) for i in items]


def qos_from_dict(d: Mapping[str, Any]) -> QoSProfile:
    """rclpy QoSProfile from a rosbag2 mapping (unknown history -> keep-last with depth >= 1)."""
    d = qos_to_dict(d)
    history = HistoryPolicy[d["history"].upper()]
    if history == HistoryPolicy.UNKNOWN:
        history = HistoryPolicy.KEEP_LAST
    reliability = ReliabilityPolicy[d["reliability"].upper()]
    durability = DurabilityPolicy[d["durability"].upper()]
    if reliability == ReliabilityPolicy.UNKNOWN:
        reliability = ReliabilityPolicy.RELIABLE
    if durability == DurabilityPolicy.UNKNOWN:
        durability = DurabilityPolicy.VOLATILE
    return QoSProfile(history=history, depth=max(1, d["depth"]), reliability=reliability,
                      durability=durability)
