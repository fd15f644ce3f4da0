"""launch_graph.py as a user runs it: Ctrl-C (SIGINT) stops every node (exit 130), bad arguments
are one line (exit 2), a SIGKILLed policy node is restarted while the other robots keep their
command rate, and an incomplete lockstep recording (a SIGKILLed recorder) gives exit code 3."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import yaml

from ros_graph_helpers import REPO, Listener

LAUNCHER = str(REPO / "ros_ws" / "scripts" / "launch_graph.py")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_ctrl_c_stops_the_whole_graph_cleanly(tmp_path) -> None:
    cmd = [sys.executable, str(REPO / "ros_ws" / "scripts" / "launch_graph.py"), "--task", "navigation",
           "--num-robots", "2", "--mode", "realtime", "--log-dir", str(tmp_path / "logs"),
           "--actor", "", "--record", str(tmp_path / "bag")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    try:
        end = time.monotonic() + 90
        while not any("discovery complete" in x for x in lines):
            line = proc.stdout.readline()
            assert line or proc.poll() is None, "launcher exited early:\n" + "".join(lines)
            lines.append(line)
            assert time.monotonic() < end, "no discovery within 90 s:\n" + "".join(lines)
        pids = [int(m.group(1)) for x in lines for m in [re.search(r"started \S+ \(pid (\d+)\)", x)] if m]
        assert len(pids) == 4                                   # sim, 2 policies, recorder
        assert all(_alive(p) for p in pids)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=40)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = "".join(lines) + out
    assert proc.returncode == 130, text
    assert "stopped by SIGINT" in text and "needed SIG" not in text      # no escalation
    assert not any(_alive(p) for p in pids)
    assert (tmp_path / "bag" / "metadata.yaml").is_file()


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, LAUNCHER, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, bufsize=1)


def _read_until(proc: subprocess.Popen, lines: list[str], pattern: str, timeout: float) -> re.Match:
    """Read launcher output lines until one matches `pattern` (non-blocking wrt. the test's
    own ROS spinning is not needed: the launcher prints often enough)."""
    end = time.monotonic() + timeout
    while True:
        for x in lines:
            m = re.search(pattern, x)
            if m:
                return m
        line = proc.stdout.readline()
        assert line or proc.poll() is None, "launcher exited early:\n" + "".join(lines)
        lines.append(line)
        assert time.monotonic() < end, f"no {pattern!r} within {timeout} s:\n" + "".join(lines)


def test_bad_arguments_are_one_line(tmp_path) -> None:
    existing = tmp_path / "bag"
    existing.mkdir()
    for args, word in ((["--num-robots", "0"], "--num-robots"), (["--record", str(existing)], "--record")):
        proc = subprocess.run([sys.executable, LAUNCHER, *args], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr and word in proc.stderr.splitlines()[-1], proc.stderr
        # refused before anything started: no node, no word about a recording
        assert "started" not in proc.stdout + proc.stderr and "INCOMPLETE" not in proc.stderr, proc.stdout + proc.stderr
    assert list(existing.iterdir()) == []


def test_paths_are_checked_before_the_graph_starts(tmp_path) -> None:
    import pytest
    from launch_graph import Graph, GraphConfig
    for cfg, word in ((GraphConfig(num_robots=0), "num_robots"),
                      (GraphConfig(actor=str(tmp_path / "missing.safetensors")), "--actor"),
                      (GraphConfig(record=str(tmp_path / "file" / "bag")), "--record")):
        (tmp_path / "file").write_text("x")
        with pytest.raises(ValueError, match=word):
            Graph(cfg)


def test_killed_policy_node_is_restarted_while_the_others_keep_driving(tmp_path) -> None:
    """Realtime mode, 3 robots: SIGKILL robot 1's policy node. The launcher logs the restart,
    robot 1 answers again, and robots 0 and 2 keep their cmd_vel rate meanwhile. The steps
    robot 1 did not answer are in the bag's completeness summary and the launcher's report."""
    import rclpy  # noqa: F401 (the probe needs the venv's rclpy)
    from geometry_msgs.msg import Twist
    from graph_tools import GraphProbe
    bag = tmp_path / "bag"
    proc = _start(["--task", "navigation", "--num-robots", "3", "--mode", "realtime", "--actor", "",
                   "--log-dir", str(tmp_path / "logs"), "--record", str(bag)])
    lines: list[str] = []
    probe = GraphProbe("launcher_test_probe")
    try:
        listener = Listener(probe, {f"/epuck_{i}/cmd_vel": Twist for i in range(3)})
        _read_until(proc, lines, "discovery complete", 120)
        pid = int(_read_until(proc, lines, r"started policy_node_1 \(pid (\d+)\)", 1).group(1))
        end = time.monotonic() + 60
        while min(listener.count(f"/epuck_{i}/cmd_vel") for i in range(3)) < 30:
            assert time.monotonic() < end, "robots do not answer"
            probe.spin_for(0.1)
        t_before = time.monotonic()
        probe.spin_for(3.0)
        t_kill = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        probe.spin_for(3.0)
        t_after = time.monotonic()
        for i in (0, 2):
            topic = f"/epuck_{i}/cmd_vel"
            before = len(listener.since(topic, t_before)) - len(listener.since(topic, t_kill))
            after = len(listener.since(topic, t_kill)) - len(listener.since(topic, t_after))
            assert before > 0 and after >= 0.5 * before, (topic, before, after)
        # the restart is logged, and the new node answers
        lines_text = []
        end = time.monotonic() + 90
        while not any("restarted it as pid" in x for x in lines_text):
            line = proc.stdout.readline()
            assert line, "launcher exited:\n" + "".join(lines + lines_text)
            lines_text.append(line)
            assert time.monotonic() < end, "".join(lines + lines_text)
        restart = [x for x in lines_text if "restarted it as pid" in x][0]
        assert "policy_node_1" in restart and "exited with code -9" in restart and "1 of 3" in restart
        t_restart = time.monotonic()
        end = time.monotonic() + 90
        while not listener.since("/epuck_1/cmd_vel", t_restart):
            assert time.monotonic() < end, "the restarted policy node does not answer"
            probe.spin_for(0.1)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        probe.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, "".join(lines) + out
    # robot 1 was without a policy for > 1 s at 64 ms per step: those steps have no command
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    commands = json.loads(meta["custom_data"]["completeness"])["commands"]
    robot1 = commands["/epuck_1/cmd_vel"]
    assert robot1["steps"] - robot1["received"] >= 10, commands
    assert "steps have no cmd_vel in the recording" in out and "/epuck_1/cmd_vel" in out, out


def test_incomplete_lockstep_recording_exits_3(tmp_path) -> None:
    """SIGKILL the recorder mid-run: it is restarted into <bag>.1, and at the end the launcher
    names the bag without a summary and the short topics, and exits 3."""
    bag = tmp_path / "bag"
    proc = _start(["--task", "searching", "--num-robots", "2", "--episodes", "2", "--episode-steps", "400",
                   "--actor", "", "--record", str(bag), "--log-dir", str(tmp_path / "logs")])
    lines: list[str] = []
    try:
        pid = int(_read_until(proc, lines, r"started recorder_node \(pid (\d+)\)", 60).group(1))
        _read_until(proc, lines, "discovery complete", 120)
        time.sleep(1.0)
        os.kill(pid, signal.SIGKILL)
        out, _ = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = "".join(lines) + out
    assert proc.returncode == 3, text
    assert "recorder_node" in text and "restarted it as pid" in text, text
    assert f"{bag}: no completeness summary" in text, text
    assert "expected 802 messages on every sensor topic" in text and "INCOMPLETE" in text, text
    assert (tmp_path / "bag.1" / "metadata.yaml").is_file()


def test_respawned_recorder_measures_its_hole_from_stamps(tmp_path) -> None:
    """Realtime, SIGKILL the recorder: the respawned one logs when its first message came and
    the steps in neither bag, writes them into its bag (custom_data resumed), and the
    launcher's final report names the same count, measured from the two bags' stamps."""
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    proc = _start(["--task", "navigation", "--num-robots", "2", "--mode", "realtime", "--actor", "",
                   "--record", str(bag), "--log-dir", str(logs)])
    lines: list[str] = []
    try:
        pid = int(_read_until(proc, lines, r"started recorder_node \(pid (\d+)\)", 60).group(1))
        _read_until(proc, lines, "discovery complete", 120)
        time.sleep(2.0)
        os.kill(pid, signal.SIGKILL)
        _read_until(proc, lines, "restarted it as pid", 30)
        end = time.monotonic() + 60        # until the new recorder has measured its hole
        while "resumed after" not in (logs / "recorder_node.log").read_text():
            assert time.monotonic() < end, (logs / "recorder_node.log").read_text()
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = "".join(lines) + out
    assert proc.returncode == 3, text          # stopped by Ctrl-C, and the recording has a hole: incomplete
    m = re.search(r"bag\.1: the recorder was restarted: (\d+) steps \(([\d.]+) s of stamps", text)
    assert m, text
    steps, seconds = int(m.group(1)), float(m.group(2))
    meta = yaml.safe_load((tmp_path / "bag.1" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    resumed = json.loads(meta["custom_data"]["resumed"])
    assert resumed["previous_bag"] == str(bag) and resumed["missing_steps"] == steps, (resumed, text)
    assert abs(resumed["missing_s"] - seconds) < 1e-6 and resumed["period_ns"] == 64_000_000
    assert 0 < steps and seconds < 15.0, text      # loose: a loaded machine delays the respawn
    log = (logs / "recorder_node.log").read_text()
    assert re.search(r"resumed after .*: \d+ steps \([\d.]+ s of stamps\) are in neither bag", log), log
    assert len(re.findall(r"first stamped message [\d.]+ s after recording started", log)) == 2, log


def _running(pid: int) -> bool:
    """Alive and not a zombie (an orphan's exit is reaped by init only when init reaps)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_killed_launcher_takes_its_nodes_with_it(tmp_path) -> None:
    """SIGKILL the launcher itself (it cannot clean up): every node it started still gets a
    parent-death SIGTERM and exits, instead of driving on with nobody to stop it."""
    proc = _start(["--task", "navigation", "--num-robots", "2", "--mode", "realtime", "--actor", "",
                   "--log-dir", str(tmp_path / "logs"), "--record", str(tmp_path / "bag")])
    lines: list[str] = []
    pids: list[int] = []
    try:
        _read_until(proc, lines, r"discovery complete", 90)
        pids = [int(m.group(1)) for x in lines for m in [re.search(r"started \S+ \(pid (\d+)\)", x)] if m]
        assert len(pids) == 4 and all(_running(p) for p in pids)   # sim, 2 policies, recorder
        proc.kill()
        proc.wait()
        end = time.monotonic() + 30
        while any(_running(p) for p in pids) and time.monotonic() < end:
            time.sleep(0.2)
        alive = [p for p in pids if _running(p)]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p in pids:
            if _running(p):
                os.kill(p, signal.SIGKILL)
    assert not alive, f"nodes {alive} outlived their SIGKILLed launcher:\n" + "".join(lines)
