"""rosbag2 MCAP writer: a bag directory as ``ros2 bag record -s mcap`` (Jazzy) writes it.

Layout: ``<dir>/metadata.yaml`` + ``<dir>/<name>_0.mcap`` (name = the directory's base name).
MCAP profile ``ros2``; one ``ros2msg`` schema per type; one ``cdr`` channel per topic with
metadata ``offered_qos_profiles`` and ``topic_type_hash``; zstd chunks; a ``rosbag2`` metadata
record with ``serialized_metadata`` at close; no attachment index (an empty attachment index,
as the reference Python mcap writer emits it, trips validators). MCAP records are built by
bags/mcap_io.py (several times faster than the reference writer).

Crash safety: the open chunk is closed and written to the file at least every
``flush_interval`` seconds of wall time (on :meth:`write`, and whenever the owner calls
:meth:`maybe_flush` from a timer). metadata.yaml is rewritten atomically whenever a topic is
added (at the next flush) and at least every ``metadata_interval`` seconds (its counts may lag
by that much; the topic list never does). A process killed with SIGKILL therefore loses only
the open chunk (at most about one flush interval of data) and leaves: a metadata.yaml listing
every topic, and an MCAP file without summary/footer that
:class:`~irl_trainer.bags.reader.BagReader` reads up to the damage, and that
``pymcap-cli recover`` turns into a complete file.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from rclpy.serialization import serialize_message

from epuck_sim import ros_contract as rc

from . import metadata as md
from .mcap_io import McapWriter
from .qos import QosLike, qos_list, qos_yaml
from .schemas import full_type_name, message_definition, type_hash

LIBRARY = "swarm-irl irl_trainer.bags"


class BagError(RuntimeError):
    """Raised for bag-level misuse or damage (existing output, unknown topic, bad file)."""


class BagWriter:
    """Writes one rosbag2 MCAP bag. Not thread-safe: call it from one thread."""

    def __init__(self, path: str | Path, topics: Mapping[str, str] | None = None,
                 qos: Mapping[str, QosLike | Sequence[QosLike]] | None = None,
                 custom_data: Mapping[str, str] | None = None, compression: str = "zstd",
                 chunk_size: int = 1 << 20, flush_interval: float = 0.5,
                 metadata_interval: float = 5.0) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"bag output {self.path} already exists; refusing to overwrite it")
        if not flush_interval > 0:
            raise ValueError(f"flush_interval must be > 0 s, got {flush_interval}")
        if not metadata_interval > 0:
            raise ValueError(f"metadata_interval must be > 0 s, got {metadata_interval}")
        comp = {"zstd": "zstd", "lz4": "lz4", "none": ""}.get(compression)
        if comp is None:
            raise ValueError(f"compression must be zstd, lz4 or none, got {compression!r}")
        self.custom_data = self._check_custom(custom_data or {})
        self.flush_interval = float(flush_interval)
        self.metadata_interval = float(metadata_interval)
        self.path.mkdir(parents=True)
        self.file_name = f"{self.path.name}_0.mcap"
        self._stream = open(self.path / self.file_name, "wb")
        self._mcap = McapWriter(self._stream, compression=comp, chunk_size=chunk_size,
                                profile="ros2", library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, md.TopicInfo] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._count = 0
        self._dirty = True
        self._topics_changed = False
        self._last_flush = self._last_metadata = time.monotonic()
        self._closed = False
        for name, type_name in (topics or {}).items():
            self.add_topic(name, type_name, (qos or {}).get(name))
        self._write_metadata_yaml()
        self._topics_changed = False

    @staticmethod
    def _check_custom(custom: Mapping[str, str]) -> dict[str, str]:
        for k, v in custom.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ValueError(f"custom_data must map str to str; {k!r}: {v!r} is not")
        return dict(custom)

    # ------------------------------------------------------------------ topics

    def add_topic(self, topic: str, type_name: str,
                  qos: QosLike | Sequence[QosLike] | None = None) -> None:
        """Register a topic (channel). `qos`: the offered profile(s) recorded in the bag."""
        self._check_open()
        if topic in self._topics:
            raise BagError(f"topic {topic} is already registered in bag {self.path}")
        full = full_type_name(type_name)
        profiles = qos_list(qos)
        if full not in self._schemas:
            self._schemas[full] = self._mcap.add_schema(full, "ros2msg",
                                                        message_definition(full).encode())
        digest = type_hash(full)
        self._channels[topic] = self._mcap.add_channel(
            topic, "cdr", self._schemas[full],
            {"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": digest})
        self._topics[topic] = md.TopicInfo(name=topic, type=full, offered_qos_profiles=profiles,
                                           type_description_hash=digest)
        self._dirty = True
        self._topics_changed = True

    def topics(self) -> dict[str, str]:
        """Registered topics and their types."""
        return {t: i.type for t, i in self._topics.items()}

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._count

    # ------------------------------------------------------------------ data

    def write(self, topic: str, data: bytes | bytearray | memoryview | Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one message: serialized CDR bytes or an rclpy message of the topic's type."""
        self._check_open()
        info = self._topics.get(topic)
        if info is None:
            raise BagError(f"topic {topic} is not registered in bag {self.path}")
        if not isinstance(data, (bytes, bytearray, memoryview)):
            if rc.type_name_of(data) != info.type:
                raise BagError(f"message for {topic} is {rc.type_name_of(data)}, expected {info.type}")
            data = serialize_message(data)
        t = int(log_time_ns)
        if t < 0:
            raise BagError(f"log time of a message on {topic} is negative: {t}")
        self._mcap.add_message(self._channels[topic], t,
                               t if publish_time_ns is None else int(publish_time_ns),
                               bytes(data), info.message_count)
        info.message_count += 1
        self._count += 1
        self._start_ns = t if self._start_ns is None else min(self._start_ns, t)
        self._end_ns = max(self._end_ns, t)
        self._dirty = True
        self.maybe_flush()

    def write_serialized(self, messages: Sequence[tuple[str, bytes, int]]) -> None:
        """write() of many serialized messages, each (topic, CDR bytes, log time), publish
        time = log time: the same records with write()'s checks, in one call (write_rollout_bag
        writes a whole simulated step at a time)."""
        self._check_open()
        topics, channels, add = self._topics, self._channels, self._mcap.add_message
        done = 0
        try:
            for topic, data, t in messages:
                info = topics.get(topic)
                if info is None:
                    raise BagError(f"topic {topic} is not registered in bag {self.path}")
                if t < 0:
                    raise BagError(f"log time of a message on {topic} is negative: {t}")
                add(channels[topic], t, t, data, info.message_count)
                info.message_count += 1
                done += 1
        finally:                     # the counts cover what was written, even when one was refused
            if done:
                times = [t for _, _, t in messages[:done]]
                low = min(times)
                self._start_ns = low if self._start_ns is None else min(self._start_ns, low)
                self._end_ns = max(self._end_ns, max(times))
                self._count += done
                self._dirty = True
        self.maybe_flush()

    def maybe_flush(self) -> bool:
        """Flush if the last flush is older than ``flush_interval``; True if it flushed."""
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Close the open chunk and push it to the OS; refresh metadata.yaml when due.

        No fsync: data handed to the OS survives the death of this process (SIGKILL), only a
        power cut could lose it.
        """
        self._check_open()
        now = self._last_flush = time.monotonic()
        if not self._dirty:
            return
        self._mcap.flush()
        self._dirty = False
        if self._topics_changed or now - self._last_metadata >= self.metadata_interval:
            self._write_metadata_yaml()
            self._topics_changed = False
            self._last_metadata = now

    # ------------------------------------------------------------------ finish

    def info(self) -> md.BagInfo:
        """The bag's metadata as it stands."""
        start = self._start_ns or 0
        return md.BagInfo(files=[self.file_name], topics=list(self._topics.values()),
                          starting_time_ns=start,
                          duration_ns=(self._end_ns - start) if self._count else 0,
                          message_count=self._count, custom_data=self.custom_data)

    def _write_metadata_yaml(self) -> None:
        md.write_atomic(self.path, self.info())

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one custom_data entry; it reaches metadata.yaml at the next refresh and the
        MCAP's rosbag2 metadata record at close (the recorder's `resumed` hole uses it)."""
        self._check_open()
        self.custom_data.update(self._check_custom({key: value}))
        self._topics_changed = True

    def close(self, custom_data: Mapping[str, str] | None = None) -> None:
        """Finish the MCAP file (summary, footer) and write the final metadata.yaml.

        `custom_data` entries are added first, so they are in both the MCAP's rosbag2
        metadata record and metadata.yaml (rosbag2's custom_data: str -> str).
        """
        if self._closed:
            return
        if custom_data:
            self.custom_data.update(self._check_custom(custom_data))
        text = md.dump(self.info())
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": text,
                                            "ROS_DISTRO": md.ROS_DISTRO})
        self._mcap.finish()
        self._stream.close()
        self._write_metadata_yaml()
        self._closed = True

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.path} is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
