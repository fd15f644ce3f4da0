"""rosbag2 ``metadata.yaml`` (version 9, as ROS 2 Jazzy writes it): build, write atomically, parse."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from epuck_sim.files import atomic_write_text

from .qos import QosDict, QosError, qos_to_dict

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE_ID = "mcap"


_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class MetadataError(ValueError):
    """Raised when metadata.yaml is missing a field or has an unusable value."""


@dataclass
class TopicInfo:
    """One topic of a bag: name, type, serialization, offered QoS, type hash and count."""

    name: str
    type: str
    offered_qos_profiles: list[QosDict]
    type_description_hash: str
    serialization_format: str = "cdr"
    message_count: int = 0


@dataclass
class BagInfo:
    """The content of metadata.yaml."""

    files: list[str]
    topics: list[TopicInfo]
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO
    storage_identifier: str = STORAGE_ID
    version: int = METADATA_VERSION
    file_counts: list[int] | None = None


def to_dict(info: BagInfo) -> dict[str, Any]:
    """The YAML document (key order as rosbag2 writes it)."""
    counts = info.file_counts or [info.message_count] + [0] * (len(info.files) - 1)
    return {"rosbag2_bagfile_information": {
        "version": info.version,
        "storage_identifier": info.storage_identifier,
        "duration": {"nanoseconds": int(info.duration_ns)},
        "starting_time": {"nanoseconds_since_epoch": int(info.starting_time_ns)},
        "message_count": int(info.message_count),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type,
                                "serialization_format": t.serialization_format,
                                "offered_qos_profiles": t.offered_qos_profiles,
                                "type_description_hash": t.type_description_hash},
             "message_count": int(t.message_count)}
            for t in info.topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(info.files),
        "files": [{"path": f,
                   "starting_time": {"nanoseconds_since_epoch": int(info.starting_time_ns)},
                   "duration": {"nanoseconds": int(info.duration_ns)},
                   "message_count": int(c)}
                  for f, c in zip(info.files, counts)],
        "custom_data": dict(info.custom_data) if info.custom_data else None,
        "ros_distro": info.ros_distro,
    }}


def dump(info: BagInfo) -> str:
    """metadata.yaml text (libyaml's emitter when available: ~4x faster)."""
    return yaml.dump(to_dict(info), Dumper=_DUMPER, default_flow_style=False, sort_keys=False)


def write_atomic(directory: Path, info: BagInfo) -> None:
    """Write metadata.yaml via a temporary file and rename, so a kill never leaves half a file."""
    atomic_write_text(Path(directory) / METADATA_FILE, dump(info))


def _get(d: Mapping[str, Any], key: str, where: str) -> Any:
    if not isinstance(d, Mapping) or key not in d:
        raise MetadataError(f"{where}: missing field {key!r}")
    return d[key]


def parse(text: str, source: str = METADATA_FILE) -> BagInfo:
    """Parse metadata.yaml text; errors name the source and the field."""
    try:
        doc = yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as exc:
        raise MetadataError(f"{source}: not valid YAML: {exc}") from exc
    info = _get(doc, "rosbag2_bagfile_information", source)
    version = _get(info, "version", source)
    if not isinstance(version, int) or version > METADATA_VERSION:
        raise MetadataError(f"{source}: unsupported metadata version {version!r}")
    storage = _get(info, "storage_identifier", source)
    if storage != STORAGE_ID:
        raise MetadataError(f"{source}: storage_identifier is {storage!r}, only 'mcap' is read")
    topics = []
    for i, entry in enumerate(_get(info, "topics_with_message_count", source) or []):
        where = f"{source}: topics_with_message_count[{i}]"
        tm = _get(entry, "topic_metadata", where)
        raw_qos = tm.get("offered_qos_profiles", [])
        try:
            if isinstance(raw_qos, str):
                profiles = yaml.load(raw_qos, Loader=_LOADER) or []
            else:
                profiles = raw_qos or []
            qos = [qos_to_dict(q) for q in profiles]
        except (QosError, yaml.YAMLError) as exc:
            raise MetadataError(f"{where}: offered_qos_profiles: {exc}") from exc
        topics.append(TopicInfo(name=_get(tm, "name", where), type=_get(tm, "type", where),
                                serialization_format=_get(tm, "serialization_format", where),
                                offered_qos_profiles=qos,
                                type_description_hash=tm.get("type_description_hash", ""),
                                message_count=int(_get(entry, "message_count", where))))
    custom = info.get("custom_data") or {}
    if not isinstance(custom, Mapping):
        raise MetadataError(f"{source}: custom_data must be a mapping, got {type(custom).__name__}")
    return BagInfo(files=list(_get(info, "relative_file_paths", source)), topics=topics,
                   starting_time_ns=int(_get(_get(info, "starting_time", source),
                                             "nanoseconds_since_epoch", source)),
                   duration_ns=int(_get(_get(info, "duration", source), "nanoseconds", source)),
                   message_count=int(_get(info, "message_count", source)),
                   custom_data={str(k): str(v) for k, v in custom.items()},
                   ros_distro=str(info.get("ros_distro", "")),
                   storage_identifier=storage, version=version)
