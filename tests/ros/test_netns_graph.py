"""The graph split over network namespaces (ros_ws/scripts/netns_graph.py), as over hosts: the
simulator on a "robot host", the policy nodes on a second, recorder and launcher on a
"workstation", joined by veth pairs and a bridge. With multicast discovery and with a Fast DDS
discovery server (the bridge then forwards no multicast), the run records a complete bag whose
data crossed the links (their byte counters), and `swarm-irl train` trains from it. Ctrl-C,
SIGTERM and SIGKILL of the script leave no node and, after the next run's sweep, no namespace.

These machines let root make namespaces. Where they cannot be made the tests fail and say why
(they are the feature; a skip would pass silently)."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from ros_graph_helpers import REPO

SCRIPT = REPO / "ros_ws" / "scripts" / "netns_graph.py"
ROBOTS, STEPS, EPISODES = 2, 120, 1


def _namespaces_of(pid: int) -> list[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.startswith(f"swirl{pid}-")]


def _bridge_exists(pid: int) -> bool:
    return subprocess.run(["ip", "link", "show", f"sw{pid}br"], capture_output=True).returncode == 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _require_namespaces() -> None:
    """Fail (not skip) with the reason when this machine cannot make namespaces."""
    sys.path.insert(0, str(SCRIPT.parent))
    from netns_graph import NetnsError, Topology
    try:
        Topology.preflight()
    except NetnsError as exc:
        pytest.fail(f"network namespaces cannot be made here, so the multi-host graph cannot run: {exc}")


def _start(args: list[str], out: Path) -> subprocess.Popen:
    with open(out, "w") as f:
        return subprocess.Popen([sys.executable, str(SCRIPT), *args], stdout=f, stderr=subprocess.STDOUT, text=True)


def _wait_for(path: Path, pattern: str, proc: subprocess.Popen, timeout: float) -> str:
    end = time.monotonic() + timeout
    while True:
        text = path.read_text()
        if re.search(pattern, text):
            return text
        assert proc.poll() is None, f"netns_graph exited ({proc.returncode}) before {pattern!r}:\n{text}"
        assert time.monotonic() < end, f"no {pattern!r} within {timeout} s:\n{text}"
        time.sleep(0.2)


def _counters(text: str) -> dict[str, dict[str, int]]:
    m = re.search(r"\[netns_graph\] link counters (\{.*\})", text)
    assert m, "no link counters printed:\n" + text
    return json.loads(m.group(1))


@pytest.mark.parametrize("discovery", ["multicast", "server"])
def test_graph_across_hosts_records_a_complete_bag_and_trains_from_it(tmp_path, discovery) -> None:
    _require_namespaces()
    bag, logs, out = tmp_path / "bag", tmp_path / "logs", tmp_path / "out.txt"
    proc = _start(["--discovery", discovery, "--", "--task", "navigation", "--num-robots", str(ROBOTS),
                   "--episodes", str(EPISODES), "--episode-steps", str(STEPS), "--record", str(bag),
                   "--log-dir", str(logs), "--discovery-timeout", "180"], out)
    try:
        code = proc.wait(timeout=900)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=120)
    text = out.read_text()
    assert code == 0, text
    hosts = re.search(r"\[netns_graph\] hosts: (.*)", text)
    assert hosts and "robot" in hosts.group(1) and "policy" in hosts.group(1) and "ws" in hosts.group(1), text
    assert f"recording {bag}:" in text and "no messages lost" in text, text

    pid = proc.pid
    assert "discovery complete" in text
    if discovery == "server":
        assert "Server is running" in (logs / "discovery_server.log").read_text()
        assert "forwards no multicast" in text

    # The recorder's completeness summary: complete, every sensor topic with every step.
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    summary = json.loads(meta["custom_data"]["completeness"])
    assert summary["complete"] is True, summary
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    want = EPISODES * (STEPS + 1)
    for i in range(ROBOTS):
        for kind in [f"ls{k}" for k in range(8)] + ["pose", "odom", "task_flag", "cmd_vel"]:
            assert counts[f"/epuck_{i}/{kind}"] == want, (kind, counts)
        assert summary["commands"][f"/epuck_{i}/cmd_vel"] == {"received": want, "steps": want}

    # The data crossed the links: the robot host sent at least the sensor messages (>= 40 bytes
    # of CDR each plus headers), the workstation received the recorded ones, and the policy
    # host received the sensor data and sent the commands.
    c = _counters(text)
    sensor_msgs = ROBOTS * want * 11
    assert c["robot"]["sent_bytes"] >= 40 * sensor_msgs, c
    assert c["ws"]["received_bytes"] >= 40 * meta["message_count"], c
    assert c["policy"]["received_bytes"] >= 40 * sensor_msgs, c
    assert c["policy"]["sent_bytes"] >= 40 * ROBOTS * want, c
    # Nothing is left behind.
    assert not _namespaces_of(pid) and not _bridge_exists(pid)

    # The bag trains: swarm-irl train, tiny budget.
    irl = tmp_path / "irl"
    train = subprocess.run([str(Path(sys.executable).parent / "swarm-irl"), "train", "--task", "navigation",
                            "--mode", "continuous", "--expert", str(bag), "--out", str(irl), "--budget", "quick",
                            "--rounds", "1", "--robot-steps-per-round", "3200", "--ppo-epochs", "2",
                            "--ppo-arenas", "1", "--quiet"], capture_output=True, text=True, timeout=900)
    assert train.returncode == 0, train.stderr[-3000:]
    metrics = json.loads((irl / "metrics.json").read_text())
    assert metrics["status"] == "finished", metrics["status"]
    assert metrics["expert"]["bags"] == [str(Path(bag).resolve())]      # outside the run: absolute
    accounts = metrics["expert"]["accounts"][0]["robots"]
    assert sorted(accounts) == [f"epuck_{i}" for i in range(ROBOTS)]
    assert all(a["found"] == STEPS + 1 and a["incomplete"] == 0 for a in accounts.values()), accounts
    assert metrics["expert"]["transitions"] == ROBOTS * STEPS
    assert (irl / "reward_round0.safetensors").is_file()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_every_node_and_removes_the_hosts(tmp_path, sig) -> None:
    _require_namespaces()
    out = tmp_path / "out.txt"
    proc = _start(["--own-host", "1", "--", "--task", "searching", "--num-robots", "2", "--mode", "realtime",
                   "--record", str(tmp_path / "bag"), "--log-dir", str(tmp_path / "logs"),
                   "--discovery-timeout", "180"], out)
    try:
        text = _wait_for(out, "discovery complete", proc, 300)
        assert len(_namespaces_of(proc.pid)) == 4, text        # ws, robot, policy, k1
        node_pids = [int(p) for p in re.findall(r"started \S+ \(pid (\d+)\)", text)]
        assert len(node_pids) == 4, text
        time.sleep(1.0)
        proc.send_signal(sig)
        code = proc.wait(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = out.read_text()
    assert code == 128 + sig, text
    assert not any(_alive(p) for p in node_pids), text
    assert not _namespaces_of(proc.pid) and not _bridge_exists(proc.pid), text
    assert "needed SIGKILL" not in text, text
    # The recorder closed the bag with its summary (stopped last, in order).
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert "completeness" in meta["custom_data"]


def test_sigkilled_script_takes_its_nodes_and_the_next_run_sweeps_its_hosts(tmp_path) -> None:
    _require_namespaces()
    out = tmp_path / "out.txt"
    proc = _start(["--", "--task", "searching", "--num-robots", "1", "--mode", "realtime",
                   "--discovery-timeout", "180"], out)
    try:
        text = _wait_for(out, "discovery complete", proc, 300)
        node_pids = [int(p) for p in re.findall(r"started \S+ \(pid (\d+)\)", text)]
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    end = time.monotonic() + 60
    while any(_alive(p) for p in node_pids) and time.monotonic() < end:
        time.sleep(0.2)
    assert not any(_alive(p) for p in node_pids), "nodes outlived their SIGKILLed script"
    assert _namespaces_of(proc.pid), "the namespaces were expected to outlive a SIGKILL"
    sys.path.insert(0, str(SCRIPT.parent))
    from netns_graph import Topology
    removed = Topology.sweep_stale()        # what the next run does first
    assert f"swirl{proc.pid}-ws" in removed and f"sw{proc.pid}br" in removed, removed
    assert not _namespaces_of(proc.pid) and not _bridge_exists(proc.pid)


def test_without_the_server_a_bridge_without_multicast_discovers_nothing(tmp_path) -> None:
    """The control case of the server run: its bridge forwards no multicast, so there the
    graph is found through the discovery server or not at all."""
    _require_namespaces()
    from netns_graph import NetnsRun
    out = tmp_path / "out.txt"
    with NetnsRun("multicast", bridge_multicast=False) as run:
        run.setup()
        with open(out, "w") as f:
            launcher = run.start_launcher(["--task", "searching", "--num-robots", "2", "--episodes", "1",
                                           "--episode-steps", "20", "--discovery-timeout", "20"],
                                          stdout=f, stderr=subprocess.STDOUT)
        code = launcher.wait(timeout=300)
    text = out.read_text()
    assert code == 1, text
    assert "discovery incomplete after 20.0 s" in text and "/epuck_0/ls0: 0/1 publishers" in text, text


def test_no_namespaces_is_a_clear_error_with_exit_2(tmp_path) -> None:
    """Root without capabilities (as in an unprivileged container): ip is refused, exit 2."""
    proc = subprocess.Popen(["setpriv", "--bounding-set=-all", "--inh-caps=-all", "--", sys.executable, str(SCRIPT),
                             "--", "--task", "searching"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2, stdout + stderr
    lines = [x for x in stderr.splitlines() if x.strip()]
    assert lines and lines[-1].startswith("netns_graph: cannot make the hosts: "), stderr
    assert "Operation not permitted" in lines[-1] and "Traceback" not in stderr
    assert not _namespaces_of(proc.pid) and not _bridge_exists(proc.pid)
