"""The graph in the field, with real processes: restarts, absence, best-effort drivers, bad poses.

* A SIGKILLed simulator started again (its stamps start at 0 again) is answered by the policy
  nodes within 2 s, in realtime and in lockstep mode.
* A lockstep simulator whose robots all died keeps stepping them with zero commands and says
  so; a policy node started again is waited for again.
* The lockstep simulator alone publishes its description and logs what it waits for, with the
  remedy.
* A stand-in driver of our own that publishes best effort (SensorDataQoS) drives a policy node;
  its clock restart is followed within 2 s; a NaN / far-away pose is answered with a stop
  command and gives no reward.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from std_msgs.msg import String

from ros_graph_helpers import constant_actor, save, wait_until
from graph_tools import GraphProbe
from launch_graph import Child, Graph, GraphConfig, node_command, ros_args

from epuck_sim import ros_contract as rc

HERE = Path(__file__).resolve().parent
CIRCLE = (1.5, 0.5)
V_CIRCLE = 0.25 * (np.tanh(1.5) + np.tanh(0.5)) / 2


class Stamped:
    """Per topic: (arrival wall time, stamp ns or None, message)."""

    def __init__(self, probe: GraphProbe, topics: dict[str, type]) -> None:
        self.probe = probe
        self.got: dict[str, list[tuple[float, int | None, object]]] = {t: [] for t in topics}
        self.subs = [probe.node.create_subscription(cls, t, self._cb(t), rc.topic_qos(t))
                     for t, cls in topics.items()]

    def _cb(self, topic: str):
        def cb(msg) -> None:
            stamp = rc.stamp_to_ns(msg.header.stamp) if hasattr(msg, "header") else None
            self.got[topic].append((time.monotonic(), stamp, msg))
        return cb

    def since(self, topic: str, t: float) -> list[tuple[float, int | None, object]]:
        return [e for e in self.got[topic] if e[0] >= t]


def stop(child: Child) -> None:
    """SIGINT a node started by the test, wait for it, close its log."""
    child.signal(signal.SIGINT)
    child.proc.wait(timeout=20)
    child.close_log()


def restart_sim(g: Graph, probe: GraphProbe, name: str) -> Child:
    """SIGKILL the simulator and start it again with the same command (paused, then resumed)."""
    os.kill(g.sim.pid, signal.SIGKILL)
    g.sim.proc.wait(timeout=10)
    g.sim.close_log()
    g.sim = Child(name, g.sim_command(), g.cfg.log_dir)
    # The dead simulator's pause service stays in the graph until its lease expires, so a call
    # can go unanswered until the new one is matched: retry, on one client (a new client per try
    # has to be discovered again each time, which at load can take longer than the try).
    from std_srvs.srv import SetBool
    client = probe.node.create_client(SetBool, "/sim_node/pause")
    try:
        end = time.monotonic() + 60
        while True:
            future = client.call_async(SetBool.Request(data=False))
            probe.executor.spin_until_future_complete(future, timeout_sec=3.0)
            if future.done() and future.result().success:
                return g.sim
            if not future.done():
                client.remove_pending_request(future)
            assert g.sim.poll() is None, f"the restarted simulator exited with {g.sim.poll()}"
            assert time.monotonic() < end, "the restarted simulator's pause service did not answer within 60 s"
    finally:
        probe.node.destroy_client(client)


def restarts(entries: list) -> list[int]:
    """Indices of the entries whose stamp went back (a simulator that started again)."""
    stamps = [s for _t, s, _m in entries]
    return [k for k in range(1, len(stamps)) if stamps[k] < stamps[k - 1]]


def new_run(entries: list) -> list:
    """The entries of the restarted simulator: from the first stamp that went back on."""
    back = restarts(entries)
    assert len(back) == 1, f"expected one restart in the stamps, found {len(back)}"
    return entries[back[0]:]


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_policy_nodes_answer_a_restarted_simulator_within_2_s(tmp_path: Path, mode: str) -> None:
    actor = save(constant_actor("navigation", *CIRCLE), tmp_path / "circle.safetensors")
    # In lockstep the policy nodes also run on the simulated clock (use_sim_time), whose /clock
    # jumps back at the restart.
    cfg = GraphConfig(task="navigation", num_robots=2, mode=mode, seed=1, actor=actor, episode_steps=5000,
                      log_dir=str(tmp_path / "logs"), policy_sim_time=mode == "lockstep")
    with GraphProbe(f"restart_{mode}") as probe, Graph(cfg) as g:
        topics = {f"/epuck_{i}/{k}": (PoseStamped if k == "pose" else Twist)
                  for i in range(2) for k in ("pose", "cmd_vel")}
        seen = Stamped(probe, topics)
        g.run(probe)
        wait_until(lambda: all(len(seen.got[f"/epuck_{i}/cmd_vel"]) >= 40 for i in range(2)), 60,
                   probe.spin_for, "commands before the restart")
        killed = time.monotonic()
        restart_sim(g, probe, "sim_node_restarted")
        # The policy nodes' commands can reach the probe before its own subscriptions have matched
        # the new simulator's publishers (a new participant): wait for both.
        wait_until(lambda: all(len(seen.since(f"/epuck_{i}/cmd_vel", killed)) >= 10
                               and restarts(seen.got[f"/epuck_{i}/pose"]) and
                               len(seen.got[f"/epuck_{i}/pose"]) - restarts(seen.got[f"/epuck_{i}/pose"])[0] >= 10
                               for i in range(2)), 60,
                   probe.spin_for, "commands answering the restarted simulator, and its poses")
        for i in range(2):
            poses = new_run(seen.got[f"/epuck_{i}/pose"])
            first_obs = poses[0][0]
            first_cmd = seen.since(f"/epuck_{i}/cmd_vel", first_obs)[0][0]
            assert first_cmd - first_obs <= 2.0, f"epuck_{i} answered after {first_cmd - first_obs:.2f} s"
            assert abs(seen.since(f"/epuck_{i}/cmd_vel", killed)[-1][2].linear.x - V_CIRCLE) < 1e-6
        if mode == "lockstep":
            # the restarted simulator stepped on the answers: the second observation followed the
            # first within 2 s (its first-answer timeout is 15 s)
            stamps = [(t, s) for t, s, _m in new_run(seen.got["/epuck_0/pose"])]
            assert stamps[1][1] == stamps[0][1] + 64_000_000 and stamps[1][0] - stamps[0][0] <= 2.0
        probe.spin_for(0.5)
    logs = {p.name: p.read_text() for p in (tmp_path / "logs").iterdir()}
    for i in range(2):
        assert logs[f"policy_node_{i}.log"].count("time went back") == 1, logs[f"policy_node_{i}.log"][-2000:]
    assert "no command within" not in logs["sim_node_restarted.log"], logs["sim_node_restarted.log"][-2000:]


def test_lockstep_keeps_stepping_when_every_robot_is_absent(tmp_path: Path) -> None:
    actor = save(constant_actor("navigation", *CIRCLE), tmp_path / "circle.safetensors")
    cfg = GraphConfig(task="navigation", num_robots=2, mode="lockstep", seed=2, actor=actor, episode_steps=100000,
                      log_dir=str(tmp_path / "logs"))
    with GraphProbe("all_absent") as probe, Graph(cfg) as g:
        seen = Stamped(probe, {"/epuck_0/pose": PoseStamped, "/epuck_0/cmd_vel": Twist})
        g.run(probe)
        wait_until(lambda: len(seen.got["/epuck_0/cmd_vel"]) >= 30, 60, probe.spin_for, "lockstep steps")
        for child in g.policies.values():
            os.kill(child.pid, signal.SIGKILL)
            child.proc.wait(timeout=10)
        killed = time.monotonic()
        # after the wait timeout the simulator steps on with zero commands, about once a period
        wait_until(lambda: len(seen.since("/epuck_0/pose", killed)) >= 40, 60, probe.spin_for,
                   "steps with every robot absent")
        poses = seen.since("/epuck_0/pose", killed)[-30:]
        assert all(np.array_equal(rc.pose_to_array(a[2]), rc.pose_to_array(poses[-1][2])) for a in poses), \
            "absent robots must stand still"
        span = poses[-1][0] - poses[0][0]
        assert span >= 29 * 0.064 * 0.9, f"{len(poses)} steps in {span:.2f} s: faster than the control period"
        restarted = time.monotonic()
        g.start_policy(0)
        wait_until(lambda: len(seen.since("/epuck_0/cmd_vel", restarted)) >= 20, 60, probe.spin_for,
                   "the restarted policy node's answers")
    sim_log = (tmp_path / "logs" / "sim_node.log").read_text()
    assert "every robot is absent" in sim_log and "epuck_0 answers again" in sim_log, sim_log[-2000:]


def test_the_lockstep_simulator_alone_latches_its_description_and_says_what_it_waits_for(tmp_path: Path) -> None:
    log_dir = tmp_path / "logs"
    cmd = node_command("epuck_sim", "sim_node") + ros_args({"task": "navigation", "num_robots": 2})
    with GraphProbe("sim_alone") as probe:
        descriptions: list[str] = []
        probe.node.create_subscription(String, rc.DESCRIPTION_TOPIC, lambda m: descriptions.append(m.data),
                                       rc.DESCRIPTION_QOS)
        sim = Child("sim_node", cmd, str(log_dir))
        try:
            wait_until(lambda: bool(descriptions), 30, probe.spin_for, "the latched /arena/description")
            desc = json.loads(descriptions[0])
            assert desc["episode"] == 0 and desc["mode"] == "lockstep" and desc["robots"] == ["epuck_0", "epuck_1"]
            log = log_dir / "sim_node.log"
            wait_until(lambda: log.read_text().count("waiting") >= 2, 30, probe.spin_for,
                       "two 'waiting' log lines")
            text = log.read_text()
            assert "/epuck_0/cmd_vel" in text and "-p mode:=realtime" in text and "run_policy.sh" in text, text
            assert sim.poll() is None
        finally:
            stop(sim)
    assert sim.proc.returncode == 130          # stopped by SIGINT


def test_a_best_effort_driver_drives_a_policy_node_through_its_restart_and_sensor_faults(tmp_path: Path) -> None:
    # foraging: the task that observes the pose, the lights and the carrying state
    actor = save(constant_actor("foraging", *CIRCLE), tmp_path / "circle.safetensors")
    policy = Child("policy_node", node_command("policy_node", "policy_node") + ros_args(
        {"actor_path": actor, "follow_arena_description": False}, namespace="/epuck_0"), str(tmp_path))
    try:
        proc = subprocess.run([sys.executable, str(HERE / "besteffort_driver.py"), "--steps", "160",
                               "--restart-after", "100", "--bad-from", "40", "--bad-to", "60",
                               "--bad-light-from", "70", "--bad-light-to", "90", "--carrying"],
                              capture_output=True, text=True, timeout=120)
        out = json.loads(proc.stdout.strip().splitlines()[-1])
    finally:
        stop(policy)
    log = (tmp_path / "policy_node.log").read_text()
    assert "error" not in out, (out, log[-2000:])
    # answered (most steps within the period; a late answer counts for the next step)
    assert out["answered"] >= 0.8 * out["steps"], (out, log[-2000:])
    assert out["first_answer_after_restart_s"] is not None and out["first_answer_after_restart_s"] <= 2.0, out
    v = out["v"]
    assert all(x is not None and abs(x - V_CIRCLE) < 1e-6 for x in v[20:38] + v[110:158] if x is not None)
    # the bad poses (steps 40-59) and the faulty lights (70-89: NaN, +-inf, +-1e9) are answered
    # with a stop and give no reward. Answered, not silent: a node that dropped them would answer
    # none; at load a real-time driver's period is missed now and then (the answer counts for
    # the next step), so half the window is the bar.
    for lo, hi in ((43, 59), (73, 89)):
        assert all(x == 0.0 for x in v[lo:hi] if x is not None) and sum(x is not None for x in v[lo:hi]) >= 8, \
            (lo, v[lo - 3:hi + 3])
        assert sum(out["rewards"][lo:hi + 1]) == 0, (lo, out["rewards"])
    assert sum(out["rewards"][20:38]) >= 14, out["rewards"]
    assert "not finite or outside the arena" in log and "time went back" in log, log[-2000:]
    assert "light reading ls3 = nan is not finite" in log, log[-2000:]
    diag = {k: int(x) for k, x in out["diagnostics"].items()}
    assert diag["bad_pose_steps"] >= 8 and diag["bad_light_steps"] >= 8, diag
    assert diag["bad_pose_steps"] <= 20 and diag["bad_light_steps"] <= 20 and diag["restarts"] == 1, diag
    assert "subscribing best effort" not in log        # best effort from the start (auto QoS)


def test_the_realtime_simulator_says_when_it_clamps_a_command_and_when_it_stops_a_silent_robot(
        tmp_path: Path) -> None:
    log_dir = tmp_path / "logs"
    cmd = node_command("epuck_sim", "sim_node") + ros_args({"task": "navigation", "num_robots": 1,
                                                            "mode": "realtime", "seed": 4})
    with GraphProbe("sim_clamp") as probe:
        seen = Stamped(probe, {"/epuck_0/pose": PoseStamped})
        pub = probe.node.create_publisher(Twist, "/epuck_0/cmd_vel", rc.topic_qos("/epuck_0/cmd_vel"))
        sim = Child("sim_node", cmd, str(log_dir))
        try:
            wait_until(lambda: pub.get_subscription_count() >= 1 and len(seen.got["/epuck_0/pose"]) >= 5, 30,
                       probe.spin_for, "the simulator's cmd_vel reader and poses")
            fast = Twist()
            fast.linear.x = 1e9            # far beyond V_MAX: driven at V_MAX, and said so
            started = time.monotonic()
            while time.monotonic() - started < 1.0:
                pub.publish(fast)
                probe.spin_for(0.05)
            driven = seen.since("/epuck_0/pose", started + 0.2)
            stopped_at = time.monotonic()
            probe.spin_for(1.5)            # no commands: stale after cmd_timeout (0.5 s)
            log = log_dir / "sim_node.log"
            wait_until(lambda: "no cmd_vel for more than" in log.read_text(), 10, probe.spin_for,
                       "the stale-command log line")
            assert sim.poll() is None
        finally:
            stop(sim)
    text = (log_dir / "sim_node.log").read_text()
    assert "cmd_vel v=1e+09 m/s, w=0 rad/s outside the limits" in text and "clamped" in text, text[-2000:]
    assert "['epuck_0']: stopped until the next command" in text, text[-2000:]
    # the clamped command drove the robot at V_MAX at most (a wall may stop it sooner)
    (_t0, s0, m0), (_t1, s1, m1) = driven[0], driven[-1]
    dist = float(np.hypot(*(rc.pose_to_array(m1)[:2] - rc.pose_to_array(m0)[:2])))
    assert dist <= 0.25 * (s1 - s0) / 1e9 + 1e-6, (dist, (s1 - s0) / 1e9)
    # and it stands still once stale
    after = seen.since("/epuck_0/pose", stopped_at + 1.0)
    assert len(after) >= 2 and np.array_equal(rc.pose_to_array(after[0][2]), rc.pose_to_array(after[-1][2]))


def test_lockstep_waits_for_the_robots_controller_not_for_any_subscriber(tmp_path: Path) -> None:
    """A monitor subscribes the sensor topics first; the controller publishes cmd_vel at once
    but subscribes the sensors only 1.5 s later. The first observation must wait for it (it
    used to go out as soon as the monitor was there, and the swarm then waited 15 s)."""
    import rclpy
    log_dir = tmp_path / "logs"
    cmd = node_command("epuck_sim", "sim_node") + ros_args({"task": "navigation", "num_robots": 1, "seed": 5})
    sensors = {f"/epuck_0/ls{k}": rc.message_class(rc.KIND_TYPES["ls0"]) for k in range(8)}
    sensors.update({"/epuck_0/task_flag": rc.message_class(rc.KIND_TYPES["task_flag"]), "/epuck_0/pose": PoseStamped})
    with GraphProbe("start_race") as probe:
        monitor = rclpy.create_node("monitor", context=probe.context)
        controller = rclpy.create_node("controller", context=probe.context)
        probe.executor.add_node(monitor)
        probe.executor.add_node(controller)
        monitored = [monitor.create_subscription(cls, t, lambda _m: None, rc.topic_qos(t)) for t, cls in sensors.items()]
        cmd_pub = controller.create_publisher(Twist, "/epuck_0/cmd_vel", rc.topic_qos("/epuck_0/cmd_vel"))
        sim = Child("sim_node", cmd, str(log_dir))
        try:
            wait_until(lambda: cmd_pub.get_subscription_count() >= 1, 30, probe.spin_for, "the simulator's cmd_vel reader")
            probe.spin_for(1.5)
            stamps: list[int] = []
            lights = {t: 0 for t in sensors if "/ls" in t}

            def on_light(topic: str):
                def cb(msg) -> None:
                    lights[topic] += 1
                    if topic == "/epuck_0/ls7":          # the last of a step: answer it
                        stamps.append(rc.stamp_to_ns(msg.header.stamp))
                        cmd_pub.publish(Twist())
                return cb
            subs = [controller.create_subscription(cls, t, on_light(t) if t in lights else (lambda _m: None),
                                                   rc.topic_qos(t)) for t, cls in sensors.items()]
            wait_until(lambda: len(stamps) >= 20, 12, probe.spin_for, "20 lockstep steps answered by the controller")
            assert stamps[0] == 0, f"the controller missed the first observation (first stamp {stamps[0]} ns)"
            assert sim.poll() is None
        finally:
            stop(sim)
    text = (log_dir / "sim_node.log").read_text()
    assert "no command within" not in text, text[-2000:]
    assert monitored and subs
