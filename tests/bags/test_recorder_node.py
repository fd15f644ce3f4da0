"""recorder_node in a real subprocess: counts, services, refusal to overwrite, SIGKILL."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import rclpy
from rosbags.rosbag2 import Reader as RosbagsReader
from std_srvs.srv import Trigger

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagError, BagReader
from irl_trainer.data import load_bag

HERE = Path(__file__).parent
PYMCAP = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")  # a test requirement


def _recorder(*params: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "irl_trainer.recorder_node", "--ros-args"]
    for p in params:
        cmd += ["-p", p]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _publisher(robots: int, steps: int, rate: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(HERE / "contract_publisher.py"), "--robots",
                             str(robots), "--steps", str(steps), "--rate", str(rate)],
                            stdout=subprocess.PIPE, text=True)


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
    finally:
        out = _stop(rec)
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
