"""Small MCAP files written by the reference `mcap` package's Writer under any of its options,
and what a reader must get back from them (tests/bags/test_mcap_writer_options.py).

The content is a small ros2 recording: three cdr channels with a schema each, the third
declared only after messages were written (so it sits in a later chunk), an attachment, and two
metadata records, one of them rosbag2's (its serialized_metadata carries custom_data)."""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, IndexType, Writer
from rclpy.serialization import serialize_message
from std_msgs.msg import Bool, String

from epuck_sim import ros_contract as rc
from irl_trainer.bags import message_definition, qos_list, qos_yaml, type_hash
from irl_trainer.bags import metadata as md

CUSTOM = {"recorder": "mcap package writer", "note": "summary options vary"}
INDEX_FLAGS = (IndexType.ATTACHMENT, IndexType.CHUNK, IndexType.MESSAGE, IndexType.METADATA)
_FLAGS = ("use_statistics", "use_summary_offsets", "repeat_channels", "repeat_schemas")


@dataclass(frozen=True)
class Options:
    """One choice of every Writer option (compression and the chunk and message indexes
    only matter when chunking). The CRC options are not about the summary's content: they
    alternate with the parity of the other choices, so each value of every option is met
    with and without CRCs."""

    use_chunking: bool
    compression: CompressionType
    index_types: IndexType
    use_statistics: bool
    use_summary_offsets: bool
    repeat_channels: bool
    repeat_schemas: bool
    enable_crcs: bool

    def writer_kwargs(self) -> dict:
        kwargs = {name: getattr(self, name) for name in self.__dataclass_fields__}
        return dict(kwargs, enable_data_crcs=self.enable_crcs)

    def __str__(self) -> str:
        idx = "+".join(f.name.lower() for f in INDEX_FLAGS if f in self.index_types) or "none"
        flags = ",".join(f"{n}={int(getattr(self, n))}" for n in _FLAGS + ("enable_crcs",))
        chunks = f"chunked-{self.compression.name.lower()}" if self.use_chunking else "unchunked"
        return f"{chunks},index={idx},{flags}"


def _index_sets(chunked: bool) -> list[IndexType]:
    flags = INDEX_FLAGS if chunked else (IndexType.ATTACHMENT, IndexType.METADATA)
    out = []
    for r in range(len(flags) + 1):
        for combo in itertools.combinations(flags, r):
            value = IndexType.NONE
            for f in combo:
                value |= f
            out.append(value)
    return out


def all_options(chunked: bool | None = None) -> list[Options]:
    """Every distinct combination of the Writer's options (`chunked` picks one half)."""
    out = []
    for use_chunking in ((True, False) if chunked is None else (chunked,)):
        comps = list(CompressionType) if use_chunking else [CompressionType.NONE]
        for comp, idx, flags in itertools.product(comps, _index_sets(use_chunking),
                                                  itertools.product((True, False), repeat=len(_FLAGS))):
            parity = (sum(flags) + bin(idx.value).count("1") + comp.value) % 2
            out.append(Options(use_chunking, comp, idx, **dict(zip(_FLAGS, flags)),
                               enable_crcs=bool(parity)))
    return out


@dataclass(frozen=True)
class Expected:
    """What BagReader must read from the file."""

    topics: dict[str, str]
    messages: list[tuple[str, int, bytes]]        # (topic, log time, CDR bytes) in file order
    custom_data: dict[str, str]


@functools.lru_cache(maxsize=None)
def _metadata(topic: str, type_name: str) -> tuple[bytes, dict[str, str]]:
    """Schema text and channel metadata as rosbag2 writes them (QoS on the description only:
    parsing QoS YAML is most of a tiny file's read time, and the bag tests cover it)."""
    meta = {"topic_type_hash": type_hash(type_name)}
    if topic == rc.DESCRIPTION_TOPIC:
        meta["offered_qos_profiles"] = qos_yaml(qos_list(rc.topic_qos(topic)))
    return message_definition(type_name).encode(), meta


@functools.lru_cache(maxsize=None)
def _rosbag2_text(name: str) -> str:
    return md.dump(md.BagInfo(files=[name], topics=[], custom_data=dict(CUSTOM)))


def _register(w: Writer, topic: str, type_name: str) -> int:
    text, meta = _metadata(topic, type_name)
    return w.register_channel(topic, "cdr", w.register_schema(type_name, "ros2msg", text), dict(meta))


def write(path: Path, options: Options, chunk_size: int = 96) -> Expected:
    """One small file (several chunks when chunking) under `options`."""
    flag, desc, ls0 = "/epuck_0/task_flag", rc.DESCRIPTION_TOPIC, "/epuck_0/ls0"
    topics = {flag: "std_msgs/msg/Bool", desc: "std_msgs/msg/String"}
    sent: list[tuple[str, int, bytes]] = []
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, **options.writer_kwargs())
        w.start("ros2", "mcap-python test writer")
        ids = {t: _register(w, t, ty) for t, ty in topics.items()}
        for i in range(4):
            for topic, payload in ((flag, serialize_message(Bool(data=bool(i % 2)))),
                                   (desc, serialize_message(String(data=f"episode {i}")))):
                log_time = 1000 * i + len(sent)
                w.add_message(ids[topic], log_time, payload, 1000 * i)
                sent.append((topic, log_time, payload))
            if i == 1:                               # a topic that appears mid-recording
                topics[ls0] = "sensor_msgs/msg/Illuminance"
                ids[ls0] = _register(w, ls0, topics[ls0])
            if i >= 1:
                payload = bytes(range(i, i + 20))    # raw bytes: the reader need not decode them
                w.add_message(ids[ls0], 1000 * i + 500, payload, 1000 * i + 500)
                sent.append((ls0, 1000 * i + 500, payload))
        w.add_attachment(1, 2, "calibration.txt", "text/plain", b"gain 1.0")
        w.add_metadata("site", {"lab": "arena 1"})
        w.add_metadata("rosbag2", {"serialized_metadata": _rosbag2_text(path.name),
                                   "ROS_DISTRO": md.ROS_DISTRO})
        w.finish()
    return Expected(dict(topics), sent, dict(CUSTOM))
