"""rosbag2 MCAP reader: any bag written by ``ros2 bag record -s mcap``, rosbags or BagWriter.

Reads the MCAP records in file order (bags/mcap_io.py; neither summary nor indexes needed), which
also makes a truncated file readable: with ``allow_truncated=True`` every complete chunk before
the damage is returned and :attr:`BagReader.damage` says where and why reading stopped.
Without it a truncated or corrupt file is an error naming the file and the recovery command.

The channel list comes from the summary when its statistics prove it holds every schema,
channel and metadata record (ros2 bag record, rosbags and BagWriter write such summaries);
otherwise, since MCAP lets a writer leave any of them out of the summary, the data section's
declarations are read at open too (one more pass over the file, logged). A channel id or
schema id declared twice with different contents, or messages on a channel whose schema is
nowhere in the file, are a BagError naming the file and id.
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import yaml
from epuck_sim.ros_contract import ContractError, message_class
from rclpy.serialization import deserialize_message

from . import metadata as md
from .mcap_io import ChannelRecord, McapFormatError, MetadataRecord, SchemaRecord, iter_records, read_summary
from .qos import QosError, parse_qos_yaml
from .writer import BagError

MCAP_MAGIC = b"\x89MCAP0\r\n"
log = logging.getLogger("irl_trainer.bags")


@dataclass(frozen=True)
class BagMessage:
    """One message: topic, type ("pkg/msg/Type"), log time, publish time, and the payload.

    `data` is the deserialised rclpy message, or the CDR bytes when read with ``raw=True``.
    """

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: Any


@dataclass(frozen=True)
class ChannelInfo:
    """A channel as the MCAP file declares it."""

    topic: str
    type: str
    encoding: str
    offered_qos_profiles: list
    type_hash: str


def _mcap_files(path: Path, info: md.BagInfo | None) -> list[Path]:
    if path.is_file():
        return [path]
    if info is not None:
        files = [path / Path(f).name for f in info.files]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise BagError(f"bag {path}: metadata.yaml lists missing files {missing}")
        return files
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"bag {path}: no metadata.yaml and no .mcap file")
    return files


def _has_footer(path: Path) -> bool:
    size = path.stat().st_size
    if size < 2 * len(MCAP_MAGIC):
        return False
    with open(path, "rb") as f:
        f.seek(size - len(MCAP_MAGIC))
        return f.read() == MCAP_MAGIC


class BagReader:
    """Reads a rosbag2 directory (metadata.yaml + .mcap files) or a single .mcap file."""

    def __init__(self, path: str | Path, allow_truncated: bool = False) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"bag {self.path} does not exist")
        self.info: md.BagInfo | None = None
        meta = self.path / md.METADATA_FILE
        if self.path.is_dir() and meta.is_file():
            try:
                self.info = md.parse(meta.read_text(), source=str(meta))
            except (ValueError, TypeError, KeyError, AttributeError) as exc:   # a damaged metadata.yaml
                raise BagError(f"bag {self.path}: {meta.name} is unusable ({type(exc).__name__}: {exc})") from None
        self.files = _mcap_files(self.path, self.info)
        self.allow_truncated = allow_truncated
        self.damage: str | None = None
        self.rosbag2_metadata: dict[str, str] = {}
        for f in self.files:
            if not _has_footer(f):
                self.damage = f"{f}: no MCAP footer (file truncated, e.g. the recorder was killed)"
                if not allow_truncated:
                    raise BagError(
                        f"bag {self.path}: {f.name} is truncated (no MCAP footer). Read what is "
                        f"complete with BagReader(..., allow_truncated=True), or repair it with "
                        f"`pymcap-cli recover {f} -o <fixed.mcap>`")
        self._channels: dict[str, ChannelInfo] = {}          # "<file>:<channel id>" -> channel
        self._declared: dict[str, ChannelRecord] = {}        # the record each channel came from
        self._schemas: dict[str, dict[int, SchemaRecord]] = {p.name: {} for p in self.files}
        self._scan_channels()

    # ------------------------------------------------------------------ records

    def _records(self, path: Path, messages: bool = True) -> Iterator[Any]:
        """MCAP records of one file in order; stops at damage if allowed, else raises."""
        with open(path, "rb") as f:
            try:
                yield from iter_records(f, messages)
            except Exception as exc:  # truncated or corrupt data: format, zstd, lz4 errors
                where = f"{path}: reading stopped at byte {f.tell()} ({type(exc).__name__}: {exc})"
                if not self.allow_truncated:
                    raise BagError(f"bag {self.path}: {where}. Repair it with "
                                   f"`pymcap-cli recover {path} -o <fixed.mcap>`") from exc
                self.damage = where

    def _declarations(self, path: Path) -> list[Any]:
        """Schema, Channel and Metadata records of one file: the summary's if it provably holds
        them all, else the data section's followed by whatever the summary adds."""
        with open(path, "rb") as f:
            try:
                summary = read_summary(f)
            except McapFormatError as exc:
                raise BagError(f"bag {self.path}: {path.name}: summary: {exc}") from None
        if summary is None:
            return list(self._records(path, messages=False))     # no summary, or truncated
        gaps = summary.gaps()
        if not gaps:
            return summary.records
        log.info("bag %s: %s: the summary may not declare everything (%s); reading the "
                 "declarations of the data section as well", self.path, path.name, "; ".join(gaps))
        return list(self._records(path, messages=False)) + summary.records

    def _scan_channels(self) -> None:
        for path in self.files:
            records = self._declarations(path)
            for record in records:                # schemas first: a channel may precede its schema
                if isinstance(record, SchemaRecord):
                    self._add_schema(path, record)
            for record in records:
                if isinstance(record, ChannelRecord):
                    self._add_channel(path, record)
                elif isinstance(record, MetadataRecord) and record.name == "rosbag2":
                    self.rosbag2_metadata = dict(record.metadata)

    def _add_schema(self, path: Path, schema: SchemaRecord) -> None:
        schemas = self._schemas[path.name]
        known = schemas.get(schema.id)
        if known == schema:
            return
        if schema.id == 0:
            raise BagError(f"bag {self.path}: {path.name} declares a schema ({schema.name}) "
                           "with the reserved id 0")
        if known is not None:
            raise BagError(f"bag {self.path}: {path.name} declares schema id {schema.id} twice "
                           f"with different contents ({known.name!r}, then {schema.name!r})")
        schemas[schema.id] = schema

    def _add_channel(self, path: Path, ch: ChannelRecord) -> ChannelInfo | None:
        """The channel of a Channel record; None (logged) while its schema is not declared:
        a message on it is then a BagError, and a channel without messages is left out (the
        mcap package's Writer can leave such a channel in the summary and its schema nowhere)."""
        key = f"{path.name}:{ch.id}"
        known = self._declared.get(key)
        if known is not None:
            if known != ch:
                raise BagError(f"bag {self.path}: {path.name} declares channel id {ch.id} twice "
                               f"with different contents ({known.topic}, then {ch.topic})")
            if key in self._channels:
                return self._channels[key]
        self._declared[key] = ch
        if ch.schema_id == 0:
            type_name = ""                        # MCAP: a channel without a schema
        else:
            schema = self._schemas[path.name].get(ch.schema_id)
            if schema is None:
                if known is None:
                    log.warning("bag %s: %s: channel %s (id %d) refers to schema %d, which the "
                                "file does not declare; the channel is left out unless that "
                                "schema comes by", self.path, path.name, ch.topic, ch.id, ch.schema_id)
                return None
            type_name = schema.name
        try:
            profiles = parse_qos_yaml(ch.metadata.get("offered_qos_profiles", ""))
        except QosError as exc:
            raise BagError(f"bag {self.path}: channel {ch.topic}: {exc}") from exc
        info = self._channels[key] = ChannelInfo(
            topic=ch.topic, type=type_name, encoding=ch.message_encoding,
            offered_qos_profiles=profiles, type_hash=ch.metadata.get("topic_type_hash", ""))
        return info

    def _channel_of(self, path: Path, channel_id: int) -> ChannelInfo:
        """The channel of a message whose channel record has not come by in the data section
        (declared in the summary only, or before its schema)."""
        key = f"{path.name}:{channel_id}"
        info = self._channels.get(key)
        if info is not None:
            return info
        record = self._declared.get(key)
        if record is None:
            raise BagError(f"bag {self.path}: message on unknown channel {channel_id} in {path.name}")
        info = self._add_channel(path, record)
        if info is None:
            raise BagError(f"bag {self.path}: channel {record.topic} in {path.name} has messages "
                           f"but refers to schema {record.schema_id}, which the file does not declare")
        return info

    # ------------------------------------------------------------------ public

    def topics(self) -> dict[str, str]:
        """{topic: "pkg/msg/Type"} of every channel in the bag (and metadata.yaml)."""
        out = {c.topic: c.type for c in self._channels.values()}
        if self.info is not None:
            for t in self.info.topics:
                out.setdefault(t.name, t.type)
        return out

    def channels(self) -> list[ChannelInfo]:
        """Channels as declared in the MCAP file(s)."""
        return list(self._channels.values())

    def message_counts(self) -> dict[str, int]:
        """Per-topic message counts from metadata.yaml (empty if the bag has none)."""
        return {t.name: t.message_count for t in self.info.topics} if self.info else {}

    @property
    def custom_data(self) -> dict[str, str]:
        """custom_data of metadata.yaml (or of the rosbag2 record in the MCAP file)."""
        if self.info is not None:
            return dict(self.info.custom_data)
        text = self.rosbag2_metadata.get("serialized_metadata")
        if text:
            try:
                return md.parse(text, source=f"{self.path} (rosbag2 record)").custom_data
            except md.MetadataError:
                return {}
        return {}

    def qos_mismatches(self) -> list[str]:
        """Topics whose channel QoS differs from metadata.yaml (standard readers skip those)."""
        if self.info is None:
            return []
        meta = {t.name: t.offered_qos_profiles for t in self.info.topics}
        return sorted({c.topic for c in self._channels.values()
                       if c.topic in meta and meta[c.topic] != c.offered_qos_profiles})

    def messages(self, topics: list[str] | set[str] | None = None,
                 raw: bool = False) -> Iterator[BagMessage]:
        """Messages in file order, optionally only of `topics`; deserialised unless `raw`."""
        wanted = None if topics is None else set(topics)
        classes: dict[str, type] = {}
        for path in self.files:
            channels: dict[int, ChannelInfo] = {}
            for record in self._records(path):
                if type(record) is tuple:
                    channel_id, log_time, publish_time, data = record
                    ch = channels.get(channel_id)
                    if ch is None:
                        ch = channels[channel_id] = self._channel_of(path, channel_id)
                    if wanted is not None and ch.topic not in wanted:
                        continue
                    yield BagMessage(ch.topic, ch.type, log_time, publish_time,
                                     data if raw else self._decode(ch, data, classes))
                elif isinstance(record, ChannelRecord):
                    info = self._add_channel(path, record)
                    if info is not None:
                        channels[record.id] = info
                elif isinstance(record, SchemaRecord):
                    self._add_schema(path, record)

    def raw_by_topic(self) -> dict[str, list[tuple[int, bytes]]]:
        """(log time, CDR bytes) of every message, per topic in file order: messages(raw=True)
        without a BagMessage per message (the loader's read of a whole bag)."""
        out: dict[str, list[tuple[int, bytes]]] = {t: [] for t in self.topics()}
        for path in self.files:
            lists: dict[int, list[tuple[int, bytes]]] = {}
            for record in self._records(path):
                if type(record) is tuple:
                    target = lists.get(record[0])
                    if target is None:
                        topic = self._channel_of(path, record[0]).topic
                        target = lists[record[0]] = out.setdefault(topic, [])
                    target.append((record[1], record[3]))
                elif isinstance(record, ChannelRecord):
                    info = self._add_channel(path, record)
                    if info is not None:
                        lists[record.id] = out.setdefault(info.topic, [])
                elif isinstance(record, SchemaRecord):
                    self._add_schema(path, record)
        return out

    def _decode(self, ch: ChannelInfo, data: bytes, classes: dict[str, type]) -> Any:
        if ch.encoding != "cdr":
            raise BagError(f"bag {self.path}: topic {ch.topic} has encoding {ch.encoding!r}, "
                           "only cdr is supported")
        cls = classes.get(ch.type)
        if cls is None:
            try:
                cls = classes[ch.type] = message_class(ch.type)
            except ContractError as exc:
                raise BagError(f"bag {self.path}: topic {ch.topic}: {exc}") from exc
        try:
            return deserialize_message(data, cls)
        except Exception as exc:
            raise BagError(f"bag {self.path}: topic {ch.topic}: cannot deserialise a "
                           f"{ch.type} message: {exc}") from exc


def is_bag(path: str | os.PathLike) -> bool:
    """True if `path` looks like a rosbag2 MCAP directory or an .mcap file."""
    p = Path(path)
    return (p.is_dir() and ((p / md.METADATA_FILE).is_file() or any(p.glob("*.mcap")))) or \
        (p.is_file() and p.suffix == ".mcap")


def read_metadata_yaml(path: str | Path) -> dict:
    """metadata.yaml of a bag directory as a plain dict (for inspection)."""
    return yaml.safe_load((Path(path) / md.METADATA_FILE).read_text())
