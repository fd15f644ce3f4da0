"""Property tests of the bag layer: BagWriter -> BagReader gives back every message (topic, log
time, bytes, order) for any payloads, compression and chunk size; a contract bag written from
random steps loads back as the same steps; and a damaged bag (a flipped byte, a truncation) is
refused with BagError / LoaderError, or else loads as exactly the original data, never as
something else and never with another exception. Files from the mcap package's Writer read
back the same whatever its summary options, and a flipped byte in one is at worst a BagError."""
import atexit
import math
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st
from mcap.writer import CompressionType, IndexType, Writer

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagError, BagReader, BagWriter
from irl_trainer.data.loader import LoaderError, load_bag
from irl_trainer.data.rollout_bag import write_contract_bag

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
PERIOD = 64_000_000
TOPICS = {"/epuck_0/task_flag": "std_msgs/msg/Bool", "/arena/description": "std_msgs/msg/String",
          "/epuck_0/ls0": "sensor_msgs/msg/Illuminance"}


def _scratch() -> Path:
    return Path(tempfile.mkdtemp(prefix="bagprop_"))


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(sorted(TOPICS)), st.binary(max_size=300), st.integers(0, 2**62)),
                max_size=30),
       st.sampled_from(["zstd", "lz4", "none"]), st.integers(64, 4096),
       st.dictionaries(st.text("abcdefgh_", min_size=1, max_size=8), st.text(max_size=20), max_size=3))
def test_writer_reader_round_trip(messages, compression, chunk_size, custom):
    root = _scratch()
    try:
        with BagWriter(root / "bag", TOPICS, qos={t: rc.topic_qos(t) for t in TOPICS}, custom_data=custom,
                       compression=compression, chunk_size=chunk_size) as w:
            for topic, data, log_ns in messages:
                w.write(topic, data, log_ns)
        reader = BagReader(root / "bag")
        got = [(m.topic, m.data, m.log_time_ns) for m in reader.messages(raw=True)]
        assert got == [(t, d, n) for t, d, n in messages]
        counts = reader.message_counts()
        for topic in TOPICS:
            assert counts.get(topic, 0) == sum(1 for t, _, _ in messages if t == topic)
        assert reader.custom_data == custom and reader.topics() == TOPICS and reader.damage is None
    finally:
        shutil.rmtree(root)


def _steps(draw_task, data):
    task = data.draw(draw_task)
    n = data.draw(st.integers(1, 2))
    t_len = data.draw(st.integers(2, 6))
    raw = np.array(data.draw(st.lists(st.integers(0, 4095), min_size=t_len * n * 8, max_size=t_len * n * 8)),
                   np.float64).reshape(t_len, n, 8)
    coord = st.floats(-1.45, 1.45)
    poses = np.array(data.draw(st.lists(st.tuples(coord, coord, st.floats(-3.1, 3.1)), min_size=t_len * n,
                                        max_size=t_len * n)), np.float64).reshape(t_len, n, 3)
    flags = np.array(data.draw(st.lists(st.booleans(), min_size=t_len * n, max_size=t_len * n))).reshape(t_len, n)
    return task, n, t_len, raw, poses, flags


def _write(path, task, n, t_len, raw, poses, flags):
    desc = rc.build_description(task, rc.robot_names(n), [[0.5, 0.5]], (1.0, 1.0), 0.25, 7, 0, 0.064, t_len,
                                software={"epuck_sim": "0.1.0"}, **{rc.EPISODE_START_STAMP_KEY: 0})
    return write_contract_bag(path, [desc], np.arange(t_len, dtype=np.int64) * PERIOD, raw, poses, flags, [0])


@SETTINGS
@given(st.data())
def test_contract_bag_loads_back_as_the_written_steps(data):
    task, n, t_len, raw, poses, flags = _steps(st.sampled_from(["searching", "navigation"]), data)
    root = _scratch()
    try:
        episodes = load_bag(_write(root / "bag", task, n, t_len, raw, poses, flags), task)
        assert [(e.robot, e.episode) for e in episodes] == [(r, 0) for r in range(n)]
        for e in episodes:
            np.testing.assert_array_equal(e.stamps_ns, np.arange(t_len) * PERIOD)
            np.testing.assert_array_equal(e.raw_light, raw[:, e.robot])
            np.testing.assert_array_equal(e.flags, flags[:, e.robot])
            np.testing.assert_allclose(e.poses[:, :2], poses[:, e.robot, :2], rtol=0, atol=0)
            yaw_err = (e.poses[:, 2] - poses[:, e.robot, 2] + math.pi) % (2 * math.pi) - math.pi
            assert np.all(np.abs(yaw_err) < 1e-9)
            assert e.complete and e.task == task
    finally:
        shutil.rmtree(root)


@lru_cache(maxsize=1)
def _reference_bag() -> tuple[Path, list]:
    """One small navigation bag (2 robots x 12 steps) and what it loads as, made once."""
    rng = np.random.default_rng(5)
    t_len, n = 12, 2
    raw = rng.integers(0, 4096, (t_len, n, 8)).astype(np.float64)
    poses = np.concatenate([rng.uniform(-1.4, 1.4, (t_len, n, 2)), rng.uniform(-3, 3, (t_len, n, 1))], axis=2)
    flags = rng.random((t_len, n)) < 0.3
    root = _scratch()
    atexit.register(shutil.rmtree, root, True)              # made once per session, removed at exit
    path = _write(root / "reference", "navigation", n, t_len, raw, poses, flags)
    return path, _summary(load_bag(path, "navigation"))


def _summary(episodes) -> list:
    return [(e.robot_name, e.episode, e.complete, e.stamps_ns.tolist(), e.raw_light.tolist(),
             np.round(e.poses, 12).tolist(), e.flags.tolist(), e.goal_center, e.goal_radius) for e in episodes]


def _load_damaged(mutate) -> None:
    reference, expected = _reference_bag()
    root = _scratch()
    try:
        bag = root / "bag"
        shutil.copytree(reference, bag)
        mutate(bag)
        try:
            got = load_bag(bag, "navigation")
        except (BagError, LoaderError):
            return                                   # refused with a message: fine
        assert _summary(got) == expected, "a damaged bag loaded as different data, silently"
    finally:
        shutil.rmtree(root)


def _mcap(bag: Path) -> Path:
    (path,) = bag.glob("*.mcap")
    return path


@settings(max_examples=50, deadline=None)
@given(st.floats(0, 1, exclude_max=True), st.integers(1, 255))
def test_a_flipped_byte_in_the_mcap_is_refused_or_harmless(where, mask):
    def flip(bag):
        f = _mcap(bag)
        data = bytearray(f.read_bytes())
        data[int(where * len(data))] ^= mask
        f.write_bytes(bytes(data))
    _load_damaged(flip)


@settings(max_examples=40, deadline=None)
@given(st.floats(0, 1, exclude_max=True))
def test_a_truncated_mcap_is_refused(keep):
    def cut(bag):
        f = _mcap(bag)
        data = f.read_bytes()
        f.write_bytes(data[:int(keep * len(data))])
    _load_damaged(cut)


@settings(max_examples=40, deadline=None)
@given(st.floats(0, 1, exclude_max=True), st.integers(1, 255))
def test_a_flipped_byte_in_metadata_yaml_is_refused_or_harmless(where, mask):
    def flip(bag):
        f = bag / "metadata.yaml"
        data = bytearray(f.read_bytes())
        data[int(where * len(data))] ^= mask
        f.write_bytes(bytes(data))
    _load_damaged(flip)


# --------------------------------------------------------------------------- other writers' files

WRITER_OPTIONS = st.fixed_dictionaries({
    "use_chunking": st.booleans(), "compression": st.sampled_from(list(CompressionType)),
    "index_types": st.sampled_from([IndexType.ALL, IndexType.NONE, IndexType.CHUNK | IndexType.MESSAGE,
                                    IndexType.METADATA, IndexType.ATTACHMENT]),
    "use_statistics": st.booleans(), "use_summary_offsets": st.booleans(),
    "repeat_channels": st.booleans(), "repeat_schemas": st.booleans(), "enable_crcs": st.booleans(),
    "chunk_size": st.integers(32, 1024)})
# (topic index or None for "register the next topic here", payload)
PLAN = st.lists(st.one_of(st.none(), st.tuples(st.integers(0, 2), st.binary(max_size=40))), max_size=25)


def _write_mcap_package_file(path: Path, options: dict, plan: list) -> list:
    """A file from the mcap package's Writer: topics registered where the plan says (the first
    before any message), messages on the registered ones; returns (topic, log time, bytes)."""
    names, sent = sorted(TOPICS), []
    with open(path, "wb") as f:
        w = Writer(f, **options)
        w.start("ros2", "property test")
        ids: list[int] = []
        for step in [None] + plan:
            if step is None:
                if len(ids) < len(names):
                    t = names[len(ids)]
                    ids.append(w.register_channel(t, "cdr", w.register_schema(TOPICS[t], "ros2msg", b""), {}))
                continue
            which, data = step
            channel = ids[which % len(ids)]
            w.add_message(channel, len(sent), data, len(sent))
            sent.append((names[channel - 1], len(sent), data))
        w.add_metadata("rosbag2", {"serialized_metadata": ""})
        w.finish()
    return sent


@SETTINGS
@given(WRITER_OPTIONS, PLAN)
def test_mcap_package_files_read_back_whatever_the_summary_holds(options, plan):
    root = _scratch()
    try:
        sent = _write_mcap_package_file(root / "f.mcap", options, plan)
        reader = BagReader(root / "f.mcap")
        assert [(m.topic, m.log_time_ns, m.data) for m in reader.messages(raw=True)] == sent
        assert set(reader.topics()) >= {t for t, _, _ in sent}
    finally:
        shutil.rmtree(root)


@settings(max_examples=60, deadline=None)
@given(WRITER_OPTIONS, PLAN, st.floats(0, 1, exclude_max=True), st.integers(1, 255))
def test_a_flipped_byte_in_an_mcap_package_file_is_a_bag_error_or_reads(options, plan, where, mask):
    """Without CRCs a flip can change a payload unnoticed, so only the kind of failure is
    checked: a BagError, never another exception."""
    root = _scratch()
    try:
        path = root / "f.mcap"
        _write_mcap_package_file(path, options, plan)
        data = bytearray(path.read_bytes())
        data[int(where * len(data))] ^= mask
        path.write_bytes(bytes(data))
        try:
            reader = BagReader(path)
            list(reader.messages(raw=True))
            reader.topics(), reader.custom_data
        except BagError:
            pass
    finally:
        shutil.rmtree(root)
