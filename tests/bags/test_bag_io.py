"""BagWriter/BagReader: rosbag2 v9 layout, independent readers (rosbags, pymcap-cli), damage."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_typestore

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagError, BagReader, BagWriter, message_definition, type_hash
from irl_trainer.bags.qos import qos_to_dict

PYMCAP = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")  # a test requirement
STEP_NS = 64_000_000


def _write_demo(path: Path, steps: int = 20, flush_every: int = 0) -> dict:
    """A one-robot contract bag; returns what was written per topic."""
    topics = rc.recorded_topics(["epuck_0"])
    written: dict[str, list] = {t: [] for t in topics}
    with BagWriter(path, topics, qos={t: rc.topic_qos(t) for t in topics},
                   custom_data={"task": "searching", "seed": "3"}) as w:
        desc = rc.build_description("searching", ["epuck_0"], [[0.5, 0.5]], (1, 1), 0.25, 3,
                                    0, 0.064, 800, software={"epuck_sim": "0.1.0"})
        w.write(rc.DESCRIPTION_TOPIC, rc.description_message(desc), 0)
        written[rc.DESCRIPTION_TOPIC].append(rc.description_to_json(desc))
        w.write(rc.EPISODE_TOPIC, rc.episode_message(0), 0)
        written[rc.EPISODE_TOPIC].append(0)
        for k in range(steps):
            t = k * STEP_NS
            raw = (np.arange(8) * 100 + k).astype(float)
            pose = [0.01 * k, -0.02 * k, 0.1 * k]
            for topic, msg in rc.robot_step_messages("epuck_0", raw, pose, k % 3 == 0, t).items():
                w.write(topic, msg, t)
            w.write("/epuck_0/cmd_vel", rc.twist_message(0.1, -0.2 + 0.01 * k), t)
            for i in range(8):
                written[f"/epuck_0/ls{i}"].append(raw[i])
            written["/epuck_0/pose"].append(pose)
            written["/epuck_0/task_flag"].append(k % 3 == 0)
            if flush_every and (k + 1) % flush_every == 0:
                w.flush()
    return written


def test_layout_and_metadata_yaml(tmp_path):
    bag = tmp_path / "demo"
    _write_demo(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["demo_0.mcap", "metadata.yaml"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy" and info["relative_file_paths"] == ["demo_0.mcap"]
    assert info["custom_data"] == {"task": "searching", "seed": "3"}
    assert info["message_count"] == 2 + 20 * 12
    assert info["duration"]["nanoseconds"] == 19 * STEP_NS
    by_name = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    ls0 = by_name["/epuck_0/ls0"]
    assert ls0["message_count"] == 20
    assert ls0["topic_metadata"]["type_description_hash"] == type_hash("sensor_msgs/msg/Illuminance")
    assert ls0["topic_metadata"]["offered_qos_profiles"] == [qos_to_dict(rc.SENSOR_QOS)]
    assert by_name["/epuck_0/irl_reward"]["message_count"] == 0
    assert info["files"][0]["message_count"] == info["message_count"]


def test_schema_text_has_dependencies():
    text = message_definition("sensor_msgs/msg/Illuminance")
    assert text.startswith("# Single photometric illuminance")
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
    assert "\nMSG: builtin_interfaces/Time\n" in text
    assert type_hash("std_msgs/Bool").startswith("RIHS01_")


def test_own_reader_round_trip(tmp_path):
    bag = tmp_path / "demo"
    written = _write_demo(bag)
    r = BagReader(bag)
    assert r.topics()["/epuck_0/odom"] == "nav_msgs/msg/Odometry"
    assert r.qos_mismatches() == [] and r.damage is None
    ls3 = [m.data.illuminance for m in r.messages(["/epuck_0/ls3"])]
    assert ls3 == written["/epuck_0/ls3"]
    poses = [rc.pose_to_array(m.data) for m in r.messages(["/epuck_0/pose"])]
    np.testing.assert_allclose(poses, written["/epuck_0/pose"], atol=1e-12)
    raw = next(r.messages([rc.DESCRIPTION_TOPIC], raw=True))
    assert isinstance(raw.data, bytes)
    assert r.rosbag2_metadata["ROS_DISTRO"] == "jazzy"
    assert "rosbag2_bagfile_information" in r.rosbag2_metadata["serialized_metadata"]


def test_rosbags_reads_same_values(tmp_path):
    bag = tmp_path / "demo"
    written = _write_demo(bag)
    store = get_typestore(Stores.ROS2_JAZZY)
    got: dict[str, list] = {}
    with RosbagsReader(bag) as reader:
        assert reader.message_count == 2 + 20 * 12
        for conn, _t, data in reader.messages():
            got.setdefault(conn.topic, []).append(store.deserialize_cdr(data, conn.msgtype))
    assert [m.illuminance for m in got["/epuck_0/ls7"]] == written["/epuck_0/ls7"]
    assert [m.data for m in got["/epuck_0/task_flag"]] == written["/epuck_0/task_flag"]
    assert [m.header.frame_id for m in got["/epuck_0/ls7"]] == ["epuck_0/ls7"] * 20
    assert got["/epuck_0/odom"][0].child_frame_id == "epuck_0/base_link"
    assert json.loads(got[rc.DESCRIPTION_TOPIC][0].data) == json.loads(written[rc.DESCRIPTION_TOPIC][0])
    assert len(got) == 2 + 12   # every topic with messages comes through: QoS matched


def _doctor(path: Path) -> dict:
    out = subprocess.run([PYMCAP, "doctor", "--format", "jsonl", str(path)], capture_output=True,
                         text=True, timeout=60)
    lines = [json.loads(x) for x in out.stdout.splitlines() if x.startswith("{")]
    summary = [x for x in lines if x.get("type") == "summary"][0]
    summary["findings"] = [x for x in lines if x.get("type") == "finding"]
    summary["returncode"] = out.returncode
    return summary


def test_pymcap_doctor_passes(tmp_path):
    bag = tmp_path / "demo"
    _write_demo(bag, flush_every=5)
    s = _doctor(bag / "demo_0.mcap")
    assert s["returncode"] == 0 and s["errors"] == 0 and s["warnings"] == 0, s["findings"]
    assert s["messages"] == 2 + 20 * 12 and s["chunks"] >= 4


def test_refuses_overwrite_and_bad_writes(tmp_path):
    bag = tmp_path / "demo"
    _write_demo(bag, steps=2)
    before = (bag / "demo_0.mcap").read_bytes()
    with pytest.raises(BagError, match="already exists"):
        BagWriter(bag, {"/x": "std_msgs/msg/Bool"})
    assert (bag / "demo_0.mcap").read_bytes() == before
    with BagWriter(tmp_path / "b2", {"/x": "std_msgs/msg/Bool"}) as w:
        with pytest.raises(BagError, match="/y is not registered"):
            w.write("/y", b"\x00", 0)
        with pytest.raises(BagError, match="std_msgs/msg/Float32, expected std_msgs/msg/Bool"):
            w.write("/x", rc.reward_message(1.0), 0)
        with pytest.raises(BagError, match="already registered"):
            w.add_topic("/x", "std_msgs/msg/Bool")
    assert BagReader(tmp_path / "b2").topics() == {"/x": "std_msgs/msg/Bool"}


def test_write_serialized_refuses_like_write_and_counts_what_it_wrote(tmp_path):
    from irl_trainer.bags import cdr
    with BagWriter(tmp_path / "b3", {"/x": "std_msgs/msg/Bool"}) as w:
        with pytest.raises(BagError, match="/y is not registered"):
            w.write_serialized([("/x", cdr.encode_bool(True), 5), ("/y", cdr.encode_bool(True), 6)])
        with pytest.raises(BagError, match="negative"):
            w.write_serialized([("/x", cdr.encode_bool(False), -1)])
        w.write_serialized([("/x", cdr.encode_bool(False), 7)])
        assert w.message_count == 2
    msgs = list(BagReader(tmp_path / "b3").messages(raw=True))
    assert [m.log_time_ns for m in msgs] == [5, 7]
    assert BagReader(tmp_path / "b3").message_counts() == {"/x": 2}


def test_truncated_file_error_partial_read_and_recovery(tmp_path):
    bag = tmp_path / "demo"
    _write_demo(bag, steps=40, flush_every=10)   # 4 chunks
    mcap = bag / "demo_0.mcap"
    data = mcap.read_bytes()
    # Cut inside the last chunk: the three chunks before it stay readable.
    r_full = BagReader(bag)
    full = [m.log_time_ns for m in r_full.messages(["/epuck_0/ls0"])]
    assert len(full) == 40
    with open(mcap, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) == 4
    last = chunks[-1]
    mcap.write_bytes(data[:last.chunk_start_offset + last.chunk_length // 2])
    with pytest.raises(BagError, match=r"demo_0.mcap is truncated.*pymcap-cli recover"):
        BagReader(bag)
    r = BagReader(bag, allow_truncated=True)
    part = [m.log_time_ns for m in r.messages(["/epuck_0/ls0"])]
    assert r.damage is not None and part == full[:30]   # the three whole chunks
    fixed = tmp_path / "fixed.mcap"
    subprocess.run([PYMCAP, "recover", str(mcap), "-o", str(fixed)], capture_output=True,
                   timeout=60)
    rec = [m.log_time_ns for m in BagReader(fixed).messages(["/epuck_0/ls0"])]
    assert rec == part
    shutil.move(fixed, mcap)     # metadata.yaml + repaired file: standard readers work again
    with RosbagsReader(bag) as reader:
        n = sum(1 for c, _t, _d in reader.messages() if c.topic == "/epuck_0/ls0")
    assert n == len(part)


def test_qos_mismatch_is_reported(tmp_path):
    bag = tmp_path / "demo"
    _write_demo(bag, steps=2)
    meta = bag / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["topics_with_message_count"][0]["topic_metadata"][
        "offered_qos_profiles"][0]["depth"] = 7
    meta.write_text(yaml.safe_dump(doc))
    assert BagReader(bag).qos_mismatches() == [rc.DESCRIPTION_TOPIC]


def test_custom_data_set_at_close_reaches_yaml_mcap_and_other_readers(tmp_path):
    """The recorder writes its completeness summary at close: metadata.yaml and the MCAP's
    rosbag2 record both hold it, and pymcap-cli doctor and rosbags still accept the bag."""
    from irl_trainer.bags.completeness import CompletenessTracker, dumps, loads
    bag = tmp_path / "closing"
    tracker = CompletenessTracker(rc.recorded_topics(["epuck_0"]))
    for k in range(3):
        tracker.on_message("/epuck_0/ls0", k, stamp_ns=k * STEP_NS)
    text = dumps(tracker.summary())
    w = BagWriter(bag, {"/epuck_0/ls0": "sensor_msgs/msg/Illuminance"},
                  custom_data={"recorder": "test"})
    for k in range(3):
        w.write("/epuck_0/ls0", rc.light_messages("epuck_0", [7.0] * 8, k * STEP_NS)[0], k)
    w.close(custom_data={"completeness": text})
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"] == {"recorder": "test", "completeness": text}
    reader = BagReader(bag)
    record = yaml.safe_load(reader.rosbag2_metadata["serialized_metadata"])
    assert record["rosbag2_bagfile_information"]["custom_data"]["completeness"] == text
    assert loads(reader.custom_data["completeness"])["topics"]["/epuck_0/ls0"] == \
        {"received": 3, "expected": 3}
    s = _doctor(bag / "closing_0.mcap")
    assert s["returncode"] == 0 and s["errors"] == 0 and s["warnings"] == 0, s["findings"]
    with RosbagsReader(bag) as r:
        assert r.storage.metadata.custom["completeness"] == text
        assert sum(1 for _ in r.messages()) == 3


def test_writer_memory_does_not_grow_with_the_chunks(tmp_path):
    """A chunk per step (as the recorder's 0.5 s flushes make them): after 300 chunks, 3000 more
    leave the writer's Python memory flat (the chunk indexes wait in a temporary file), and
    the summary still indexes every chunk."""
    import tracemalloc
    bag = tmp_path / "many_chunks"
    topics = rc.recorded_topics(["epuck_0"])
    msg = rc.twist_message(0.1, 0.2)
    with BagWriter(bag, {"/epuck_0/cmd_vel": topics["/epuck_0/cmd_vel"]}) as w:
        tracemalloc.start()
        for k in range(3300):
            w.write("/epuck_0/cmd_vel", msg, k * STEP_NS)
            w.flush()
            if k == 299:
                base = tracemalloc.get_traced_memory()[0]
        grown = tracemalloc.get_traced_memory()[0] - base
        tracemalloc.stop()
    assert grown < 20_000, grown                   # ~390 kB when every chunk index stayed in memory
    with open(bag / "many_chunks_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert len(summary.chunk_indexes) == 3300 and summary.statistics.message_count == 3300
