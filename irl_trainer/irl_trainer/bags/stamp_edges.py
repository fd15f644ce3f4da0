"""The oldest and newest step stamps of a bag, read from its first and last chunks only.

A recorder that was killed leaves a bag without summary; the one the launcher starts in its
place records into the next bag. What neither bag holds is the hole between the newest stamp
of the first and the oldest stamp of the second (:func:`recording_gap`). Finding those stamps
must not cost a read of the whole bag (an hour of 20 robots is ~2 million MCAP records): the
newest stamp is in the last complete chunk, found by searching backwards from the end of the
file for a record that parses as a whole chunk (and the chunks before it, up to 30 s of log
time or 4 MB), and the oldest is in the chunks of the first 30 s.
Channel records (topic names) are read from the chunks at the start of the file until every
channel of the chunk in question is known.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import BinaryIO, Iterator

from epuck_sim import ros_contract as rc

from .mcap_io import MAGIC, OP_CHUNK, ChannelRecord, McapFormatError, _chunk_records

_STAMP_LE, _STAMP_BE = struct.Struct("<iI"), struct.Struct(">iI")
_REC = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQII")        # start, end, size, crc, compression length
_STAMPED = frozenset(rc.LIGHT_KINDS + ("odom", "pose"))
_TAIL_WINDOW = 4 << 20                      # a chunk is ~1 MB before compression
# How long after the first (before the last) stamped message the oldest (newest) stamp is
# looked for: a topic whose reliable reader waits for a repaired sample runs seconds behind.
EDGE_WINDOW_NS = 30 * 1_000_000_000


def header_stamp_ns(data: bytes) -> int | None:
    """header.stamp of a serialized message that starts with a std_msgs/Header (None if short)."""
    if len(data) < 12:
        return None
    sec, nsec = (_STAMP_LE if data[1] == 1 else _STAMP_BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def mcap_file(bag: str | Path) -> Path:
    """The MCAP file of a bag directory (its first, as this project writes one), or the file."""
    path = Path(bag)
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"{path}: no .mcap file")
    return files[0]


def _forward_chunks(f: BinaryIO) -> Iterator[list]:
    """The records of each chunk from the start of the file (stops at damage)."""
    size = f.seek(0, 2)
    f.seek(0)
    if f.read(len(MAGIC)) != MAGIC:
        raise McapFormatError(f"{getattr(f, 'name', 'file')}: not an MCAP file")
    while True:
        head = f.read(9)
        if len(head) < 9:
            return
        op, length = _REC.unpack(head)
        if f.tell() + length > size:
            return                        # a record cut off by the crash
        if op != OP_CHUNK:
            f.seek(length, 1)
            continue
        body = f.read(length)
        if len(body) < length:
            return
        try:
            yield list(_chunk_records(memoryview(body)))
        except Exception:  # noqa: BLE001 - a damaged chunk ends what is readable
            return


def _backward_chunks(f: BinaryIO) -> Iterator[list]:
    """The records of each complete chunk, the last one first, from the file's tail."""
    size = f.seek(0, 2)
    window = min(size, _TAIL_WINDOW)
    f.seek(size - window)
    tail = f.read(window)
    pos = len(tail)
    while True:
        p = tail.rfind(bytes([OP_CHUNK]), 0, pos)
        if p < 0:
            return
        pos = p
        if p + 9 + _CHUNK_HEAD.size > len(tail):
            continue
        _op, length = _REC.unpack_from(tail, p)
        body_end = p + 9 + length
        if body_end > len(tail) or length < _CHUNK_HEAD.size + 8:
            continue
        *_times, _usize, _crc, comp_len = _CHUNK_HEAD.unpack_from(tail, p + 9)
        comp_at = p + 9 + _CHUNK_HEAD.size
        if comp_len not in (0, 3, 4) or tail[comp_at:comp_at + comp_len] not in (b"", b"lz4", b"zstd"):
            continue
        (records_len,) = struct.unpack_from("<Q", tail, comp_at + comp_len)
        if _CHUNK_HEAD.size + comp_len + 8 + records_len != length:
            continue
        try:                              # size and CRC checked: a real chunk, not a lookalike
            yield list(_chunk_records(memoryview(tail)[p + 9:body_end]))
        except Exception:  # noqa: BLE001 - not a chunk after all (or a damaged one)
            continue


def _stamps(records: list, channels: dict[int, str], f: BinaryIO) -> list[int]:
    """Header stamps of the stamped-topic messages among `records` (channel names looked up
    in the file's first chunks when `channels` lacks them)."""
    wanted = {r[0] for r in records if isinstance(r, tuple)} - set(channels)
    if wanted:
        here = f.tell()
        for chunk in _forward_chunks(f):
            for r in chunk:
                if isinstance(r, ChannelRecord):
                    channels[r.id] = r.topic
            if wanted <= set(channels):
                break
        f.seek(here)
    out = []
    for r in records:
        if isinstance(r, ChannelRecord):
            channels[r.id] = r.topic
        elif isinstance(r, tuple):
            parsed = rc.parse_robot_topic(channels.get(r[0], ""))
            if parsed is not None and parsed[1] in _STAMPED:
                stamp = header_stamp_ns(r[3])
                if stamp is not None:
                    out.append(stamp)
    return out


def newest_stamp(bag: str | Path, window_ns: int = EDGE_WINDOW_NS) -> int | None:
    """The newest step stamp (ns) among the complete chunks of the file's last 4 MB whose
    messages were received within `window_ns` of log time before its last stamped one, or None."""
    newest = last_log = None
    with open(mcap_file(bag), "rb") as f:
        channels: dict[int, str] = {}
        for records in _backward_chunks(f):
            logs = [r[1] for r in records if isinstance(r, tuple)]
            if last_log is not None and logs and max(logs) < last_log - window_ns:
                break
            stamps = _stamps(records, channels, f)
            if stamps:
                newest = max(stamps) if newest is None else max(newest, *stamps)
                if last_log is None:
                    last_log = max(logs)
    return newest


def oldest_stamp(bag: str | Path, window_ns: int = EDGE_WINDOW_NS) -> int | None:
    """The oldest step stamp (ns) among the messages received within `window_ns` of log time
    after the bag's first stamped one (a topic running behind delivers its oldest steps late),
    or None."""
    oldest = first_log = None
    with open(mcap_file(bag), "rb") as f:
        channels: dict[int, str] = {}
        for records in _forward_chunks(f):
            logs = [r[1] for r in records if isinstance(r, tuple)]
            if first_log is not None and logs and min(logs) > first_log + window_ns:
                break
            here = f.tell()
            stamps = _stamps(records, channels, f)
            f.seek(here)
            if stamps:
                oldest = min(stamps) if oldest is None else min(oldest, *stamps)
                if first_log is None:
                    first_log = min(logs)
    return oldest


#: custom_data key under which a replacing recorder writes recording_gap's result
RESUMED_KEY = "resumed"


def recording_gap(newest_before_ns: int, oldest_after_ns: int, period_ns: int) -> dict:
    """The hole between two recordings: steps with a stamp after the first's newest and
    before the second's oldest (an episode boundary inside counts its skipped period as a
    step), and their duration in seconds of stamp time. A second recording whose stamps went
    back (a restarted simulator) has ``stamps_went_back`` and no step count."""
    delta = oldest_after_ns - newest_before_ns
    out = {"newest_before_ns": int(newest_before_ns), "oldest_after_ns": int(oldest_after_ns),
           "period_ns": int(period_ns)}
    if delta < 0:
        return {**out, "stamps_went_back": True, "missing_steps": None, "missing_s": None}
    steps = max(0, round(delta / period_ns) - 1)
    return {**out, "stamps_went_back": False, "missing_steps": int(steps),
            "missing_s": round(steps * period_ns / 1e9, 3)}
