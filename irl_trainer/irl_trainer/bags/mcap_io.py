"""Minimal, fast MCAP (v0) writer and sequential record reader for rosbag2 bags.

The reference Python ``mcap`` package spends 30-50 us of interpreter time per message here,
which made writing and loading long simulated rollouts slow. This module builds and parses
records with ``struct`` directly: only the record kinds a rosbag2 bag uses (header, schema,
channel, message, chunk, message index, metadata, data end, statistics, chunk index,
metadata index, summary offset, footer). Layout follows the MCAP specification; the
tests validate files with ``pymcap-cli doctor``, the ``mcap`` package's reader and rosbags.

Schemas and channels are written into the chunk that is open when they are added, and repeated
in the summary, so every complete chunk of a truncated file is readable on its own terms.

Reading takes any valid MCAP file, whatever its writer left out: chunks or bare records, any
of the three compressions, with or without indexes, statistics and summary offsets. A summary
need not repeat the schemas, channels or metadata of the data section (the MCAP writer options
repeat_schemas / repeat_channels / index_types), so :func:`read_summary` returns a
:class:`Summary` that says (:meth:`Summary.gaps`) whether its statistics prove it complete.

The writer's memory does not grow with the file: the chunk indexes (one per chunk, ~10 bytes
per channel: 20 MB an hour for a 20-robot recording flushed every 0.5 s) wait in an anonymous
temporary file until the summary copies them.
"""
from __future__ import annotations

import struct
import tempfile
import zlib
from dataclasses import dataclass
from typing import BinaryIO, Iterator, Union

import lz4.frame
import zstandard

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

_REC = struct.Struct("<BQ")
_MSG_HEAD = struct.Struct("<BQHIQQ")       # opcode, length, channel, sequence, log, publish
_MSG_BODY = struct.Struct("<HIQQ")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_QQ = struct.Struct("<QQ")


class McapFormatError(ValueError):
    """Raised when bytes are not a well-formed MCAP file (or end before its footer)."""


# --------------------------------------------------------------------------- encoding

def _s(text: str) -> bytes:
    b = text.encode()
    return _U32.pack(len(b)) + b


def _map(d: dict[str, str]) -> bytes:
    body = b"".join(_s(k) + _s(v) for k, v in d.items())
    return _U32.pack(len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return _REC.pack(op, len(body)) + body


def _schema(sid: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(OP_SCHEMA, _U16.pack(sid) + _s(name) + _s(encoding) + _U32.pack(len(data)) + data)


def _channel(cid: int, sid: int, topic: str, encoding: str, meta: dict[str, str]) -> bytes:
    return _record(OP_CHANNEL, _U16.pack(cid) + _U16.pack(sid) + _s(topic) + _s(encoding) + _map(meta))


class McapWriter:
    """Writes a chunked MCAP file: zstd, lz4 or uncompressed chunks, full summary and indexes.

    Not thread-safe. `flush()` closes the open chunk and flushes the stream, so everything
    added so far is in the file (readable up to there if the process dies).
    """

    def __init__(self, stream: BinaryIO, compression: str = "zstd", chunk_size: int = 1 << 20,
                 profile: str = "ros2", library: str = "") -> None:
        if compression not in ("zstd", "lz4", ""):
            raise ValueError(f"compression must be 'zstd', 'lz4' or '', got {compression!r}")
        self._out = stream
        self._compression = compression
        self._zstd = zstandard.ZstdCompressor() if compression == "zstd" else None
        self._chunk_size = int(chunk_size)
        self._pos = 0
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_index_spool = tempfile.TemporaryFile(prefix="mcap_chunk_index_")
        self._chunk_index_count = 0
        self._metadata_indexes: list[bytes] = []
        self._channel_counts: dict[int, int] = {}
        self._count = 0
        self._start = self._end = 0
        self._metadata_count = 0
        self._reset_chunk()
        self._emit(MAGIC + _record(OP_HEADER, _s(profile) + _s(library)))

    def _emit(self, data: bytes) -> None:
        self._out.write(data)
        self._pos += len(data)

    def _reset_chunk(self) -> None:
        self._buf = bytearray()
        self._index: dict[int, bytearray] = {}
        self._c_start: int | None = None
        self._c_end = 0
        self._c_messages = 0

    # ------------------------------------------------------------------ content

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; returns its id (1, 2, ...)."""
        sid = len(self._schemas) + 1
        rec = _schema(sid, name, encoding, data)
        self._schemas.append(rec)
        self._buf += rec
        return sid

    def add_channel(self, topic: str, message_encoding: str, schema_id: int,
                    metadata: dict[str, str]) -> int:
        """Register a channel; returns its id (1, 2, ...)."""
        cid = len(self._channels) + 1
        rec = _channel(cid, schema_id, topic, message_encoding, dict(metadata))
        self._channels.append(rec)
        self._channel_counts[cid] = 0
        self._buf += rec
        return cid

    def add_message(self, channel_id: int, log_time: int, publish_time: int, data: bytes,
                    sequence: int = 0) -> None:
        """Append one message to the open chunk (closing it when it reaches chunk_size)."""
        buf = self._buf
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = bytearray()
        idx += _QQ.pack(log_time, len(buf))
        buf += _MSG_HEAD.pack(OP_MESSAGE, 22 + len(data), channel_id, sequence & 0xFFFFFFFF,
                              log_time, publish_time)
        buf += data
        if self._c_start is None or log_time < self._c_start:
            self._c_start = log_time
        if log_time > self._c_end:
            self._c_end = log_time
        self._c_messages += 1
        self._channel_counts[channel_id] += 1
        if self._count == 0 or log_time < self._start:
            self._start = log_time
        if log_time > self._end:
            self._end = log_time
        self._count += 1
        if len(buf) >= self._chunk_size:
            self._close_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (outside chunks) and index it."""
        self._close_chunk()
        rec = _record(OP_METADATA, _s(name) + _map(data))
        offset = self._pos
        self._emit(rec)
        self._metadata_indexes.append(_record(OP_METADATA_INDEX, _QQ.pack(offset, len(rec)) + _s(name)))
        self._metadata_count += 1

    # ------------------------------------------------------------------ chunks

    def _close_chunk(self) -> None:
        if self._c_messages == 0:
            return                     # schema/channel records wait for the first message
        raw = bytes(self._buf)
        if self._compression == "zstd":
            packed = self._zstd.compress(raw)
        elif self._compression == "lz4":
            packed = lz4.frame.compress(raw)
        else:
            packed = raw
        body = (struct.pack("<QQQI", self._c_start, self._c_end, len(raw), zlib.crc32(raw))
                + _s(self._compression) + _U64.pack(len(packed)) + packed)
        chunk_start = self._pos
        self._emit(_record(OP_CHUNK, body))
        chunk_length = self._pos - chunk_start
        offsets = bytearray()
        index_start = self._pos
        for cid in sorted(self._index):
            entries = self._index[cid]
            offsets += _U16.pack(cid) + _U64.pack(self._pos)
            self._emit(_record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(len(entries)) + entries))
        self._chunk_index_count += 1
        self._chunk_index_spool.write(_record(OP_CHUNK_INDEX, struct.pack(
            "<QQQQ", self._c_start, self._c_end, chunk_start, chunk_length)
            + _U32.pack(len(offsets)) + bytes(offsets) + _U64.pack(self._pos - index_start)
            + _s(self._compression) + _QQ.pack(len(packed), len(raw))))
        self._reset_chunk()

    def flush(self) -> None:
        """Close the open chunk and flush the stream."""
        self._close_chunk()
        self._out.flush()

    def finish(self) -> None:
        """Write the data end, the summary (schemas, channels, statistics, indexes) and footer."""
        self._close_chunk()
        if self._buf:                  # schemas/channels added after the last message
            self._emit(bytes(self._buf))
            self._buf = bytearray()
        self._emit(_record(OP_DATA_END, _U32.pack(0)))
        crc = 0

        def put(data: bytes) -> None:   # summary bytes: written as they come, CRC kept running
            nonlocal crc
            self._emit(data)
            crc = zlib.crc32(data, crc)

        summary_start = self._pos
        groups = []
        counts = b"".join(_U16.pack(c) + _U64.pack(n)
                          for c, n in sorted(self._channel_counts.items()) if n)
        stats = _record(OP_STATISTICS, _U64.pack(self._count) + _U16.pack(len(self._schemas))
                        + struct.pack("<IIII", len(self._channels), 0, self._metadata_count,
                                      self._chunk_index_count)
                        + _QQ.pack(self._start, self._end) + _U32.pack(len(counts)) + counts)
        spool = self._chunk_index_spool
        for op, records in ((OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels),
                            (OP_STATISTICS, [stats]), (OP_CHUNK_INDEX, None),
                            (OP_METADATA_INDEX, self._metadata_indexes)):
            start = self._pos
            if records is None:          # the spooled chunk indexes, a block at a time
                spool.seek(0)
                for block in iter(lambda: spool.read(1 << 20), b""):
                    put(block)
            else:
                for rec in records:
                    put(rec)
            if self._pos > start:
                groups.append((op, start, self._pos - start))
        spool.close()
        offsets_start = self._pos
        for op, start, length in groups:
            put(_record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length)))
        footer_head = struct.pack("<BQQQ", OP_FOOTER, 20, summary_start, offsets_start)
        self._emit(footer_head + _U32.pack(zlib.crc32(footer_head, crc)) + MAGIC)
        self._out.flush()


# --------------------------------------------------------------------------- reading

@dataclass(frozen=True)
class SchemaRecord:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelRecord:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict


@dataclass(frozen=True)
class MetadataRecord:
    name: str
    metadata: dict


Record = Union[SchemaRecord, ChannelRecord, MetadataRecord, tuple]


class _Cursor:
    """Reads MCAP primitives from a bytes-like body."""

    def __init__(self, data: memoryview) -> None:
        self.d, self.o = data, 0

    def take(self, n: int) -> memoryview:
        if self.o + n > len(self.d):
            raise McapFormatError("record body ends early")
        v = self.d[self.o:self.o + n]
        self.o += n
        return v

    def u16(self) -> int:
        return _U16.unpack(self.take(2))[0]

    def u32(self) -> int:
        return _U32.unpack(self.take(4))[0]

    def u64(self) -> int:
        return _U64.unpack(self.take(8))[0]

    def s(self) -> str:
        return bytes(self.take(self.u32())).decode()

    def smap(self) -> dict:
        end = self.u32() + self.o
        out = {}
        while self.o < end:
            k = self.s()
            out[k] = self.s()
        return out


_NAMES = {OP_SCHEMA: "schema", OP_CHANNEL: "channel", OP_METADATA: "metadata"}


def _parse(op: int, body: memoryview) -> Record | None:
    """A Schema, Channel or Metadata record from its body (None for other opcodes); a body
    that ends early or holds text that is not UTF-8 is a McapFormatError."""
    c = _Cursor(body)
    try:
        if op == OP_SCHEMA:
            sid, name, enc = c.u16(), c.s(), c.s()
            return SchemaRecord(sid, name, enc, bytes(c.take(c.u32())))
        if op == OP_CHANNEL:
            cid, sid, topic, enc = c.u16(), c.u16(), c.s(), c.s()
            return ChannelRecord(cid, sid, topic, enc, c.smap())
        if op == OP_METADATA:
            return MetadataRecord(c.s(), c.smap())
    except (UnicodeDecodeError, struct.error) as exc:
        raise McapFormatError(f"{_NAMES[op]} record is corrupt ({exc})") from None
    except McapFormatError as exc:
        raise McapFormatError(f"{_NAMES[op]} record is corrupt ({exc})") from None
    return None


def _chunk_records(body: memoryview, messages: bool = True) -> Iterator[Record]:
    c = _Cursor(body)
    c.take(16)                                     # message start / end time
    size, crc = c.u64(), c.u32()
    compression = c.s()
    packed = c.take(c.u64())
    if compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(bytes(packed), max_output_size=size)
    elif compression == "lz4":
        data = lz4.frame.decompress(bytes(packed))
    elif compression == "":
        data = bytes(packed)
    else:
        raise McapFormatError(f"unsupported chunk compression {compression!r}")
    if len(data) != size or (crc and zlib.crc32(data) != crc):
        raise McapFormatError("chunk size or CRC does not match (corrupt chunk)")
    view = memoryview(data)
    off, end = 0, len(data)
    unpack_rec, unpack_msg = _REC.unpack_from, _MSG_BODY.unpack_from
    while off < end:
        if off + 9 > end:
            raise McapFormatError("record header crosses the end of a chunk")
        op, length = unpack_rec(view, off)
        start = off + 9
        off = start + length
        if off > end:
            raise McapFormatError("record crosses the end of a chunk")
        if op == OP_MESSAGE:
            if messages:
                ch, _seq, log, pub = unpack_msg(view, start)
                yield (ch, log, pub, data[start + 22:off])
        else:
            rec = _parse(op, view[start:off])
            if rec is not None:
                yield rec


def iter_records(stream: BinaryIO, messages: bool = True) -> Iterator[Record]:
    """Schema/Channel/Metadata records and messages as (channel_id, log, publish, data), in
    file order; stops after the footer. Raises McapFormatError at the first damage, after
    everything before it has been yielded. ``messages=False`` leaves the messages out (a
    scan for the declarations only)."""
    if stream.read(8) != MAGIC:
        raise McapFormatError("not an MCAP file (bad magic)")
    size = stream.seek(0, 2)
    stream.seek(8)
    while True:
        head = stream.read(9)
        if len(head) < 9:
            raise McapFormatError("file ends before the footer (truncated)")
        op, length = _REC.unpack(head)
        if op == OP_FOOTER:
            return
        if length > size - stream.tell():            # a damaged length would be read whole
            raise McapFormatError("file ends inside a record (truncated)")
        body = stream.read(length)
        if len(body) < length:
            raise McapFormatError("file ends inside a record (truncated)")
        view = memoryview(body)
        if op == OP_CHUNK:
            yield from _chunk_records(view, messages)
        elif op == OP_MESSAGE:
            if messages:
                ch, _seq, log, pub = _MSG_BODY.unpack_from(view, 0)
                yield (ch, log, pub, body[22:])
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_METADATA):
            yield _parse(op, view)
        elif op == OP_DATA_END:
            return                      # the summary repeats what the data section held


@dataclass(frozen=True)
class Statistics:
    """The counts of a Statistics record that say whether a summary is complete."""

    schema_count: int
    channel_count: int
    metadata_count: int


@dataclass(frozen=True)
class Summary:
    """The Schema, Channel and (indexed) Metadata records of a file's summary section, and its
    Statistics record if it has one."""

    records: list[Record]
    statistics: Statistics | None

    def gaps(self) -> list[str]:
        """Why the records may not be all the file declares (empty: its statistics prove they
        are). MCAP lets a writer leave schemas, channels or the metadata index out of the
        summary; they are then only in the data section."""
        if self.statistics is None:
            return ["no statistics record"]
        schemas = {r.id for r in self.records if isinstance(r, SchemaRecord)}
        channels = {r.id: r.schema_id for r in self.records if isinstance(r, ChannelRecord)}
        metadata = sum(isinstance(r, MetadataRecord) for r in self.records)
        st = self.statistics
        out = [f"{have} of {want} {what}" for what, have, want in (
            ("schemas", len(schemas), st.schema_count), ("channels", len(channels), st.channel_count),
            ("indexed metadata records", metadata, st.metadata_count)) if have != want]
        unknown = sorted({sid for sid in channels.values() if sid and sid not in schemas})
        if unknown:
            out.append(f"channels refer to schemas {unknown} it does not hold")
        return out


def _statistics(body: memoryview) -> Statistics:
    try:
        _messages, schemas, channels, _attachments, metadata = struct.unpack_from("<QHIII", body, 0)
    except struct.error:
        raise McapFormatError("statistics record is corrupt (ends early)") from None
    return Statistics(schemas, channels, metadata)


def read_summary(stream: BinaryIO) -> Summary | None:
    """Schema, Channel and Metadata records and the statistics from a complete file's summary
    (None if it has no summary or the footer is damaged), without reading the data section.
    A summary whose CRC holds but whose records do not parse is a McapFormatError."""
    stream.seek(0, 2)
    size = stream.tell()
    tail = 9 + 20 + len(MAGIC)
    if size < len(MAGIC) + tail:
        return None
    stream.seek(size - tail)
    footer = stream.read(tail)
    op, length = _REC.unpack_from(footer, 0)
    if op != OP_FOOTER or length != 20 or footer[-8:] != MAGIC:
        return None
    summary_start, _offsets, crc = struct.unpack_from("<QQI", footer, 9)
    if summary_start == 0 or summary_start >= size - tail:
        return None
    stream.seek(summary_start)
    summary = stream.read(size - tail - summary_start)
    if crc and zlib.crc32(footer[:25], zlib.crc32(summary)) != crc:
        return None
    out: list[Record] = []
    statistics: Statistics | None = None
    view, off = memoryview(summary), 0
    while off < len(summary):
        if off + 9 > len(summary):
            raise McapFormatError(f"summary record header at byte {summary_start + off} is cut short")
        op, length = _REC.unpack_from(view, off)
        if off + 9 + length > len(summary):
            raise McapFormatError(f"summary record at byte {summary_start + off} crosses the footer")
        body = view[off + 9:off + 9 + length]
        off += 9 + length
        if op in (OP_SCHEMA, OP_CHANNEL):
            out.append(_parse(op, body))
        elif op == OP_STATISTICS:
            statistics = _statistics(body)
        elif op == OP_METADATA_INDEX:
            if length < 16:
                raise McapFormatError(f"metadata index at byte {summary_start + off - 9 - length} is corrupt")
            offset, rec_len = _QQ.unpack_from(body, 0)
            if offset + rec_len > summary_start:
                raise McapFormatError(f"metadata index points at bytes {offset}..{offset + rec_len}, "
                                      f"past the data section (which ends at byte {summary_start})")
            stream.seek(offset)
            rec = stream.read(rec_len)
            if len(rec) == rec_len and rec_len >= 9 and rec[0] == OP_METADATA:
                # the record sits in the data section, outside the summary's CRC
                try:
                    out.append(_parse(OP_METADATA, memoryview(rec)[9:]))
                except McapFormatError as exc:
                    raise McapFormatError(f"{exc} (at byte {offset})") from None
    return Summary(out, statistics)
