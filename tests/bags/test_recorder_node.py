"""recorder_node in a real subprocess: counts, services, refusal to overwrite, SIGKILL."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile
from rosbags.rosbag2 import Reader as RosbagsReader
from std_srvs.srv import Trigger

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagError, BagReader
from irl_trainer.bags import completeness as cm
from irl_trainer.data import load_bag

HERE = Path(__file__).parent
PYMCAP = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")  # a test requirement


def _recorder(*params: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "irl_trainer.recorder_node", "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _publisher(robots: int, steps: int, rate: float, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(HERE / "contract_publisher.py"), "--robots",
                             str(robots), "--steps", str(steps), "--rate", str(rate), *extra],
                            stdout=subprocess.PIPE, text=True)


def _summary(bag: Path) -> dict:
    return cm.loads(BagReader(bag).custom_data[cm.CUSTOM_DATA_KEY])


def _wait_count(bag: Path, count: int, timeout: float = 30.0) -> None:
    """Wait until metadata.yaml counts `count` messages (the recorder lags the publisher)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if f"message_count: {count}\n" in (bag / "metadata.yaml").read_text():
            return
        time.sleep(0.1)


def _stop(proc: subprocess.Popen, sig: int = signal.SIGINT) -> str:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f"process did not stop on signal {sig}: {out}")
    return out or ""


@pytest.fixture()
def ros_node():
    rclpy.init()
    node = rclpy.create_node("recorder_test_client")
    yield node
    node.destroy_node()
    rclpy.shutdown()


def _call(node, name: str) -> Trigger.Response:
    client = node.create_client(Trigger, name)
    assert client.wait_for_service(timeout_sec=20), f"service {name} not available"
    fut = client.call_async(Trigger.Request())
    rclpy.spin_until_future_complete(node, fut, timeout_sec=20)
    assert fut.done(), f"service {name} did not answer"
    node.destroy_client(client)
    return fut.result()


def test_records_expected_counts_over_services(tmp_path, ros_node):
    bag = tmp_path / "rec"
    rec = _recorder(f"output_path:={bag}", "num_robots:=2", "metadata_interval:=0.3")
    try:
        first = _call(ros_node, "/recorder_node/start")
        assert first.success, first.message
        again = _call(ros_node, "/recorder_node/start")
        assert not again.success and "already recording" in again.message
        pub = _publisher(2, 60, 300.0)
        pub_out, _ = pub.communicate(timeout=60)
        assert pub.returncode == 0, pub_out
        # The publisher has finished; wait for the last step to arrive, not a fixed time.
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            meta = (bag / "metadata.yaml").read_text()
            if "message_count: 1322" in meta:
                break
            time.sleep(0.1)
        done = _call(ros_node, "/recorder_node/stop")
        assert done.success and "wrote 1322 messages" in done.message, done.message
        assert "no messages lost" in done.message
    finally:
        out = _stop(rec)
    summary = _summary(bag)
    assert summary["complete"] and summary["restarts"] == []
    assert summary["topics"]["/epuck_1/ls4"] == {"received": 60, "expected": 60}
    assert summary["topics"]["/epuck_0/task_flag"] == {"received": 60, "expected": 60}
    counts = Counter(m.topic for m in BagReader(bag).messages(raw=True))
    for name in rc.robot_names(2):
        for topic in rc.robot_topics(name).sensors():
            assert counts[topic] == 60, (topic, out)
    assert counts[rc.DESCRIPTION_TOPIC] == 1 and counts[rc.EPISODE_TOPIC] == 1
    # Topics that had no publisher are still listed, with zero messages.
    assert BagReader(bag).message_counts()["/epuck_1/cmd_vel"] == 0
    with RosbagsReader(bag) as reader:   # channel QoS (as offered) equals metadata.yaml's
        assert sum(1 for _ in reader.messages()) == 1322
    # The loader aligns the live recording into one episode of 60 steps per robot.
    eps = load_bag(bag, task="searching")
    assert [(e.robot_name, len(e), e.episode_index, e.complete) for e in eps] == \
        [("epuck_0", 60, 0, True), ("epuck_1", 60, 0, True)]
    assert eps[1].raw_light[:, 4].tolist() == list(range(60))
    assert eps[0].flags.tolist() == [k % 2 == 1 for k in range(60)]


def test_refuses_to_overwrite(tmp_path, ros_node):
    bag = tmp_path / "existing"
    bag.mkdir()
    (bag / "keep.txt").write_text("precious")
    rec = _recorder(f"output_path:={bag}", "num_robots:=1")
    try:
        resp = _call(ros_node, "/recorder_node/start")
        assert not resp.success and "already exists" in resp.message
        stop = _call(ros_node, "/recorder_node/stop")
        assert not stop.success and "not recording" in stop.message
    finally:
        _stop(rec)
    assert sorted(os.listdir(bag)) == ["keep.txt"] and (bag / "keep.txt").read_text() == "precious"
    auto = _recorder(f"output_path:={bag}", "autostart:=true")
    out, _ = auto.communicate(timeout=30)
    assert auto.returncode != 0 and "already exists" in out


def test_bad_parameter_is_rejected(tmp_path):
    proc = _recorder(f"output_path:={tmp_path / 'x'}", "topics:=[/not/a/contract_topic]",
                     "autostart:=true")
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode != 0 and "/not/a/contract_topic" in out


def test_sigkill_loses_at_most_about_one_second(tmp_path):
    bag = tmp_path / "killed"
    rate = 50.0                      # steps per second, 2 robots x 11 sensor topics each
    rec = _recorder(f"output_path:={bag}", "num_robots:=2", "autostart:=true",
                    "flush_interval:=0.5")
    pub = _publisher(2, 400, rate)
    try:
        start = json.loads(pub.stdout.readline())
        assert "t0_wall" in start, start
        kill_after = 3.0
        time.sleep(max(0.0, start["t0_wall"] + kill_after - time.time()))
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
        killed_at = time.time()
    finally:
        pub.kill()
        pub.communicate()
        _stop(rec)
    published = min(400, int((killed_at - start["t0_wall"]) * rate) + 1)
    with pytest.raises(BagError, match="truncated"):
        BagReader(bag)
    reader = BagReader(bag, allow_truncated=True)
    steps = [m.data.illuminance for m in reader.messages(["/epuck_1/ls4"])]
    assert steps == list(range(len(steps))), "recorded steps are not a gap-free prefix"
    lost_seconds = (published - len(steps)) / rate
    assert lost_seconds <= 1.5, (published, len(steps))
    assert reader.info is not None and "/epuck_1/ls4" in reader.topics()
    mcap = bag / "killed_0.mcap"
    fixed = tmp_path / "fixed.mcap"
    subprocess.run([PYMCAP, "recover", str(mcap), "-o", str(fixed)], capture_output=True,
                   timeout=60)
    shutil.move(fixed, mcap)
    with RosbagsReader(bag) as r:
        n = sum(1 for c, _t, _d in r.messages() if c.topic == "/epuck_1/ls4")
    assert n == len(steps)


def test_losses_and_a_restart_are_counted_logged_published_and_stored(tmp_path, ros_node):
    """Two messages of one topic and one whole step are left out, then the publisher is
    restarted (stamps from 0 again): the bag's summary counts exactly those, the loss is logged
    while recording, the restart once, and ~/completeness carries the final counts."""
    from std_msgs.msg import String
    bag = tmp_path / "lossy"
    payloads = []
    ros_node.create_subscription(String, "/recorder_node/completeness",
                                 lambda m: payloads.append(json.loads(m.data)),
                                 QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    rec = _recorder(f"output_path:={bag}", "num_robots:=2", "autostart:=true",
                    "metadata_interval:=0.2", "loss_log_interval:=0.3")
    try:
        first = _publisher(2, 60, 200.0, "--mode", "lockstep", "--drop", "/epuck_0/ls3:10",
                           "--drop", "/epuck_0/ls3:11", "--skip-step", "20")
        out1, _ = first.communicate(timeout=60)
        assert first.returncode == 0, out1
        _wait_count(bag, 2 + 59 * 22 - 2)        # 1298: 22 sensor messages per step
        deadline = time.monotonic() + 10       # a loss check runs every 0.3 s
        while not any(p["message_count"] == 1298 for p in payloads) and time.monotonic() < deadline:
            rclpy.spin_once(ros_node, timeout_sec=0.1)
        # while recording only stamped topics are judged (2 + the 20 of the skipped step)
        assert any(p["lost"] == 2 + 20 and not p["final"] for p in payloads
                   if p["message_count"] == 1298), ([(p["message_count"], p["lost"]) for p in payloads],
                                                    payloads[-1]["completeness"]["topics"])
        second = _publisher(2, 30, 200.0, "--mode", "lockstep")
        out2, _ = second.communicate(timeout=60)
        assert second.returncode == 0, out2
        _wait_count(bag, 1298 + 2 + 30 * 22)
        done = _call(ros_node, "/recorder_node/stop")
        assert done.success and "24 messages lost on robots epuck_0, epuck_1" in done.message
        assert "1 restart(s)" in done.message, done.message
        deadline = time.monotonic() + 10
        while not (payloads and payloads[-1]["final"]) and time.monotonic() < deadline:
            rclpy.spin_once(ros_node, timeout_sec=0.1)
    finally:
        out = _stop(rec)
    s = _summary(bag)
    assert not s["complete"]
    assert s["topics"]["/epuck_0/ls3"] == {"received": 87, "expected": 90}
    assert s["topics"]["/epuck_1/ls0"] == {"received": 89, "expected": 90}
    assert s["topics"]["/epuck_1/task_flag"] == {"received": 89, "expected": 90}
    assert [(r["stamp_before_ns"], r["stamp_after_ns"]) for r in s["restarts"]] == [(59 * 64_000_000, 0)]
    assert payloads[-1]["final"] and payloads[-1]["completeness"] == s
    assert payloads[-1]["output_path"] == str(bag) and payloads[-1]["lost"] == 24
    assert "since the last check" in out and out.count("stamps went back") == 1, out
    with RosbagsReader(bag) as reader:            # the summary does not disturb other readers
        assert reader.message_count == 1298 + 2 + 30 * 22


def test_best_effort_publisher_is_recorded(tmp_path):
    """A driver publishing SensorDataQoS (best effort) is recorded best effort, as rosbag2
    does; a reliable subscription would match none of its writers."""
    bag = tmp_path / "best_effort"
    rec = _recorder(f"output_path:={bag}", "num_robots:=1", "autostart:=true",
                    "metadata_interval:=0.2")
    try:
        pub = _publisher(1, 40, 50.0, "--best-effort")
        out_pub, _ = pub.communicate(timeout=60)
        assert pub.returncode == 0, out_pub
        _wait_count(bag, 2 + 40 * 11)
    finally:
        out = _stop(rec)
    counts = BagReader(bag).message_counts()
    assert counts["/epuck_0/ls0"] == 40 and counts["/epuck_0/pose"] == 40, (counts, out)
    qos = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topic = [t for t in qos["topics_with_message_count"] if t["topic_metadata"]["name"] == "/epuck_0/ls0"][0]
    assert [q["reliability"] for q in topic["topic_metadata"]["offered_qos_profiles"]] == ["best_effort"]
    assert "/epuck_0/ls0: a publisher offers best effort" in out
    assert _summary(bag)["complete"]


@pytest.mark.parametrize("param, name", [("num_robots:=abc", "num_robots"),
                                         ("flush_interval:=fast", "flush_interval"),
                                         ("num_robots:=0", "num_robots")])
def test_wrong_parameter_type_is_one_line(tmp_path, param, name):
    proc = _recorder(f"output_path:={tmp_path / 'x'}", param)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2, out
    assert "Traceback" not in out and name in out and len(out.strip().splitlines()) == 1, out


def test_adapted_qos_follows_the_rosbag2_rule():
    from rclpy.qos import ReliabilityPolicy, qos_profile_sensor_data
    from irl_trainer.recorder_node import adapted_qos
    latched, sensor = rc.LATCHED_QOS, rc.SENSOR_QOS
    q = adapted_qos([latched, latched])
    assert q.reliability == ReliabilityPolicy.RELIABLE and q.durability == DurabilityPolicy.TRANSIENT_LOCAL
    q = adapted_qos([latched, sensor])          # one volatile writer: a latched reader would miss it
    assert q.durability == DurabilityPolicy.VOLATILE
    q = adapted_qos([sensor, qos_profile_sensor_data])   # one best-effort writer
    assert q.reliability == ReliabilityPolicy.BEST_EFFORT and q.depth == 5000


def test_previous_bag_hole_is_logged_and_written_and_a_bad_one_named(tmp_path):
    """With previous_bag (a respawn), the steps between that bag's newest stamp (9) and this
    recording's oldest (30) are logged and written into the bag; an unreadable previous_bag is
    named in a warning and the recording goes on."""
    import json as _json
    import numpy as np
    from irl_trainer.bags import BagWriter
    prev = tmp_path / "prev"
    with BagWriter(prev, {"/epuck_0/ls0": rc.topic_type("/epuck_0/ls0")}) as w:
        for k in range(10):
            msg = rc.robot_step_messages("epuck_0", np.arange(8.0), [0.0, 0.0, 0.0], False,
                                         k * 64_000_000)["/epuck_0/ls0"]
            w.write("/epuck_0/ls0", msg, k)
    bag = tmp_path / "next"
    rec = _recorder(f"output_path:={bag}", "num_robots:=1", "autostart:=true",
                    f"previous_bag:={prev}", "loss_log_interval:=0.5")
    bad = _recorder(f"output_path:={tmp_path / 'other'}", "num_robots:=1", "autostart:=true",
                    f"previous_bag:={tmp_path / 'nope'}")
    try:
        # both recorders subscribe these topics: wait for both, or the other one's match could
        # start the steps before this recorder's
        pub = _publisher(1, 30, 50.0, "--first-step", "30", "--subscribers", "2")
        out_pub, _ = pub.communicate(timeout=60)
        assert pub.returncode == 0, out_pub
        _wait_count(bag, 2 + 30 * 11)
        time.sleep(1.0)                           # a loss check after the first messages
    finally:
        out, out_bad = _stop(rec), _stop(bad)
    # The publisher starts at step 30 (1.920 s); at load the recorder may match a step or two
    # late: the hole is then that much longer, and must say so consistently.
    m = re.search(rf"resumed after {re.escape(str(prev))}: it ends at stamp 0\.576 s, this recording starts at "
                  r"([\d.]+) s: (\d+) steps \(([\d.]+) s of stamps\) are in neither bag", out)
    assert m, out
    first_step = round(float(m.group(1)) / 0.064)
    assert 30 <= first_step <= 33 and int(m.group(2)) == first_step - 10, m.group(0)
    assert abs(float(m.group(3)) - (first_step - 10) * 0.064) < 1e-3, m.group(0)
    assert BagReader(bag).message_counts()["/epuck_0/ls0"] == 60 - first_step, out
    resumed = _json.loads(BagReader(bag).custom_data["resumed"])
    assert resumed["missing_steps"] == first_step - 10 and resumed["previous_bag"] == str(prev)
    assert f"previous_bag {tmp_path / 'nope'}: unreadable" in out_bad, out_bad
    assert "resumed" not in BagReader(tmp_path / "other").custom_data
