"""BagReader reads every valid MCAP file whatever its writer put in the summary: files from the
reference `mcap` package's Writer under every combination of its options (chunking,
compression, indexes, statistics, summary offsets, repeated channels and schemas; CRCs on or off along), a
contract bag rewritten that way loads like the original, and malformed files are BagErrors
that name the problem (never a KeyError)."""
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer

import mcap_variants as mv
from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagError, BagReader
from irl_trainer.bags import mcap_io as mio
from irl_trainer.data.loader import load_bag
from irl_trainer.data.rollout_bag import write_contract_bag

MODES = [("unchunked", None)] + [(f"chunked-{c.name.lower()}", c) for c in CompressionType]


def _mode_options(mode: str, repeat_channels: bool, repeat_schemas: bool) -> list[mv.Options]:
    return [o for o in mv.all_options(chunked=mode != "unchunked")
            if (mode == "unchunked" or f"chunked-{o.compression.name.lower()}" == mode)
            and o.repeat_channels == repeat_channels and o.repeat_schemas == repeat_schemas]


def _read(path: Path) -> tuple[dict, list, dict, list]:
    r = BagReader(path)
    raw = [(m.topic, m.log_time_ns, m.data) for m in r.messages(raw=True)]
    flags = [m.data.data for m in r.messages(topics=["/epuck_0/task_flag"])]
    return r.topics(), raw, r.custom_data, flags


def test_the_combinations_are_all_there():
    options = mv.all_options()
    assert len(set(options)) == len(options) == 3 * 16 * 16 + 4 * 16
    assert {o.enable_crcs for o in options} == {True, False}
    assert sum(len(_mode_options(m, rc_, rs)) for m, _ in MODES
               for rc_ in (True, False) for rs in (True, False)) == len(options)


@pytest.mark.parametrize("repeat_schemas", [True, False], ids=["schemas", "no-schemas"])
@pytest.mark.parametrize("repeat_channels", [True, False], ids=["channels", "no-channels"])
@pytest.mark.parametrize("mode", [m for m, _ in MODES])
def test_reads_every_writer_option_combination(tmp_path, mode, repeat_channels, repeat_schemas):
    """Each case covers the 64 (unchunked: 16) combinations of the other options (indexes,
    statistics, summary offsets); a failure lists the combinations that failed."""
    failures = []
    for options in _mode_options(mode, repeat_channels, repeat_schemas):
        path = tmp_path / "bag.mcap"
        want = mv.write(path, options)
        try:
            topics, raw, custom, flags = _read(path)
        except Exception as exc:          # noqa: BLE001 - any exception is a failure to report
            failures.append(f"{options}: {type(exc).__name__}: {exc}")
            continue
        if (topics, raw, custom, flags) != (want.topics, want.messages, want.custom_data,
                                            [False, True, False, True]):
            failures.append(f"{options}: read {len(raw)} messages on {sorted(topics)}, "
                            f"custom_data {custom}; wrote {len(want.messages)} on {sorted(want.topics)}")
    assert not failures, f"{len(failures)} combinations failed:\n" + "\n".join(failures[:10])


# --------------------------------------------------------------------------- the loader

def _contract_bag(path: Path) -> Path:
    t_len, n = 6, 2
    rng = np.random.default_rng(3)
    desc = rc.build_description("navigation", rc.robot_names(n), [[0.5, 0.5]], (1.0, 1.0), 0.25, 7, 0,
                                0.064, t_len, software={"epuck_sim": "0.1.0"},
                                **{rc.EPISODE_START_STAMP_KEY: 0})
    raw = rng.integers(0, 4096, (t_len, n, 8)).astype(np.float64)
    poses = np.concatenate([rng.uniform(-1, 1, (t_len, n, 2)), rng.uniform(-3, 3, (t_len, n, 1))], axis=2)
    return write_contract_bag(path, [desc], np.arange(t_len, dtype=np.int64) * 64_000_000, raw, poses,
                              rng.random((t_len, n)) < 0.5, [0])


def _rewrite(src: Path, dst: Path, **writer_options) -> None:
    """The records of `src` (in file order) written again by the mcap package's Writer."""
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        w = Writer(f_out, chunk_size=2048, **writer_options)
        w.start("ros2", "mcap-python rewrite")
        for rec in mio.iter_records(f_in):
            if isinstance(rec, mio.SchemaRecord):
                assert w.register_schema(rec.name, rec.encoding, rec.data) == rec.id
            elif isinstance(rec, mio.ChannelRecord):
                assert w.register_channel(rec.topic, rec.message_encoding, rec.schema_id,
                                          rec.metadata) == rec.id
            elif isinstance(rec, mio.MetadataRecord):
                w.add_metadata(rec.name, rec.metadata)
            else:
                channel, log_time, publish_time, data = rec
                w.add_message(channel, log_time, data, publish_time)
        w.finish()


def _summary(episodes) -> list:
    return [(e.robot_name, e.episode, e.complete, e.stamps_ns.tolist(), e.raw_light.tolist(),
             e.poses.tolist(), e.flags.tolist()) for e in episodes]


SPARSE = {"repeat_channels": False, "repeat_schemas": False, "use_statistics": False,
          "use_summary_offsets": False, "index_types": IndexType.NONE}


@pytest.mark.parametrize("options", [
    dict(SPARSE, compression=CompressionType.NONE),
    dict(SPARSE, use_chunking=False),
    {"repeat_channels": False, "compression": CompressionType.LZ4},   # statistics say what is missing
], ids=["nothing-in-summary", "unchunked", "no-channels-lz4"])
def test_loader_reads_a_contract_bag_whatever_the_summary(tmp_path, options):
    bag = _contract_bag(tmp_path / "orig")
    (mcap,) = bag.glob("*.mcap")
    want = _summary(load_bag(bag, "navigation"))
    _rewrite(mcap, tmp_path / "rewritten.mcap", **options)
    (tmp_path / "rewritten.mcap").replace(mcap)            # metadata.yaml still lists it
    assert _summary(load_bag(bag, "navigation")) == want
    bare = tmp_path / "bare.mcap"                          # no metadata.yaml: the rosbag2 record only
    mcap.replace(bare)
    assert _summary(load_bag(bare, "navigation")) == want


# --------------------------------------------------------------------------- malformed files

def _file(data: bytes, summary: bytes = b"") -> bytes:
    """A structurally complete MCAP file around data-section records (and a summary), no CRC."""
    body = mio.MAGIC + mio._record(mio.OP_HEADER, mio._s("ros2") + mio._s("test")) + data \
        + mio._record(mio.OP_DATA_END, mio._U32.pack(0))
    footer = mio._record(mio.OP_FOOTER, struct.pack("<QQI", len(body) if summary else 0, 0, 0))
    return body + summary + footer + mio.MAGIC


BOOL = mio._schema(1, "std_msgs/msg/Bool", "ros2msg", b"bool data")
CHANNEL = mio._channel(1, 1, "/a", "cdr", {})
MESSAGE = mio._record(mio.OP_MESSAGE, struct.pack("<HIQQ", 1, 0, 5, 5) + b"\x00\x01\x00\x00\x01")


def _mcap_writer_file(path: Path, patch=None, **options) -> None:
    with open(path, "wb") as f:
        w = Writer(f, enable_crcs=False, **options)
        w.start("ros2", "test")
        w.add_message(w.register_channel("/a", "cdr", w.register_schema("std_msgs/msg/Bool", "ros2msg",
                                                                         b"bool data"), {}), 5, b"\x00\x01\x00\x00\x01", 5)
        w.finish()
    if patch:                                      # in the summary only
        data = path.read_bytes()
        start = struct.unpack_from("<Q", data, len(data) - len(mio.MAGIC) - 20)[0]
        assert patch[0] in data[start:]
        path.write_bytes(data[:start] + data[start:].replace(*patch))


MALFORMED = {
    "schema declared nowhere": (_file(mio._channel(1, 7, "/a", "cdr", {}) + MESSAGE), "schema 7"),
    "message on a channel declared nowhere": (_file(BOOL + MESSAGE), "unknown channel 1"),
    "reserved schema id 0": (_file(mio._schema(0, "std_msgs/msg/Bool", "ros2msg", b"") + MESSAGE),
                             "reserved id 0"),
    "schema id declared twice": (_file(BOOL + mio._schema(1, "std_msgs/msg/String", "ros2msg", b"")
                                       + CHANNEL + MESSAGE), "schema id 1 twice"),
    "channel id declared twice": (_file(BOOL + CHANNEL + mio._channel(1, 1, "/b", "cdr", {}) + MESSAGE),
                                  "channel id 1 twice"),
    "channel record cut short": (_file(BOOL + mio._record(mio.OP_CHANNEL, b"\x01\x00\x01")), "channel record"),
    "topic not UTF-8": (_file(BOOL + mio._channel(1, 1, "/\xe9", "cdr", {}).replace(b"\xc3\xa9", b"\xff\xfe")),
                        "channel record"),
    "summary record crosses the footer": (_file(BOOL + CHANNEL + MESSAGE, BOOL[:-3]), "summary"),
    "statistics cut short": (_file(BOOL + CHANNEL + MESSAGE, BOOL + CHANNEL
                                                    + mio._record(mio.OP_STATISTICS, bytes(10))), "statistics"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_a_malformed_file_is_a_bag_error_naming_the_problem(tmp_path, name):
    data, words = MALFORMED[name]
    path = tmp_path / "bad.mcap"
    path.write_bytes(data)
    with pytest.raises(BagError, match=words):
        list(BagReader(path).messages(raw=True))


@pytest.mark.parametrize("statistics", [True, False], ids=["summary-trusted", "summary-unverified"])
def test_a_summary_that_contradicts_the_data_section_is_refused(tmp_path, statistics):
    """The summary renames channel 1 (CRCs off, so nothing else notices): with statistics the
    summary is trusted at open and the contradiction shows when the data section is read."""
    path = tmp_path / "bad.mcap"
    _mcap_writer_file(path, patch=(b"\x02\x00\x00\x00/a", b"\x02\x00\x00\x00/b"), use_statistics=statistics)
    with pytest.raises(BagError, match="channel id 1 twice"):
        list(BagReader(path).messages(raw=True))


def test_a_consistent_file_from_the_same_writer_reads(tmp_path):
    """The control for the test above: unpatched, the same file reads."""
    path = tmp_path / "good.mcap"
    _mcap_writer_file(path)
    assert [(m.topic, m.data.data) for m in BagReader(path).messages()] == [("/a", True)]


def test_a_channel_without_messages_whose_schema_is_nowhere_is_left_out_with_a_warning(tmp_path, caplog):
    """The mcap package's Writer drops a chunk without messages, so with repeat_schemas=False
    a channel registered after the last message is in the summary and its schema nowhere."""
    path = tmp_path / "late.mcap"
    with open(path, "wb") as f:
        w = Writer(f, repeat_schemas=False, chunk_size=1)     # each message closes its chunk
        w.start("ros2", "test")
        sid = w.register_schema("std_msgs/msg/Bool", "ros2msg", b"bool data")
        w.add_message(w.register_channel("/a", "cdr", sid, {}), 5, b"\x00\x01\x00\x00\x01", 5)
        w.register_channel("/late", "cdr", w.register_schema("std_msgs/msg/String", "ros2msg", b""), {})
        w.finish()
    with caplog.at_level("WARNING", logger="irl_trainer.bags"):
        reader = BagReader(path)
    assert reader.topics() == {"/a": "std_msgs/msg/Bool"}
    assert [m.topic for m in reader.messages(raw=True)] == ["/a"]
    assert "/late (id 2) refers to schema 2, which the file does not declare" in caplog.text
