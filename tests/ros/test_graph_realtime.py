"""The realtime graph with real processes: weights pushed over the parameter service, bad
weights rejected, a killed policy node, a recorder killed with SIGKILL.

One graph runs for the whole module (navigation, 3 robots, realtime 64 ms, recorder on). All
robots start with an actor that stands still; tests push a circling actor and check what the
robots do, in file order.
"""
from __future__ import annotations

import os
import random
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from safetensors.torch import save as st_save

from ros_graph_helpers import Listener, constant_actor, save, wait_until
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

from epuck_sim import ros_contract as rc

ROBOTS = 3
MAX_BYTES = 128 * 1024
CIRCLE = (1.5, 0.5)           # pre-tanh wheel biases: forward while turning right
V_CIRCLE = 0.25 * (np.tanh(1.5) + np.tanh(0.5)) / 2


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory):
    work = tmp_path_factory.mktemp("realtime")
    still = save(constant_actor("navigation", -3.0, -3.0), work / "still.safetensors")
    cfg = GraphConfig(task="navigation", num_robots=ROBOTS, mode="realtime", seed=3, actor=still,
                      record=str(work / "bag"), log_dir=str(work / "logs"),
                      policy_params={"max_weights_bytes": MAX_BYTES},
                      sim_params={"cmd_timeout": 0.5})
    probe = GraphProbe("realtime_test")
    topics = {f"/epuck_{i}/cmd_vel": Twist for i in range(ROBOTS)}
    topics.update({f"/epuck_{i}/pose": PoseStamped for i in range(ROBOTS)})
    listener = Listener(probe, topics)
    g = Graph(cfg)
    try:
        g.run(probe)
        wait_until(lambda: all(listener.count(f"/epuck_{i}/cmd_vel") >= 5 for i in range(ROBOTS)), 30,
                   probe.spin_for, "commands from every robot")
        yield {"graph": g, "probe": probe, "listener": listener, "work": work}
    finally:
        g.stop()
        probe.close()


def push(probe: GraphProbe, robot: int, data: bytes):
    value = ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY, byte_array_value=[bytes([b]) for b in data])
    req = SetParameters.Request(parameters=[Parameter(name="actor_weights", value=value)])
    resp = probe.call(SetParameters, f"/epuck_{robot}/policy_node/set_parameters", req, timeout=30.0)
    return resp.results[0]


def recent_commands(ctx: dict, robot: int, seconds: float = 0.5) -> list[Twist]:
    ctx["probe"].spin_for(seconds)
    return ctx["listener"].since(f"/epuck_{robot}/cmd_vel", time.monotonic() - seconds)


def circling_bytes() -> bytes:
    return constant_actor("navigation", *CIRCLE).to_safetensors_bytes()


def test_robots_stand_still_with_the_initial_actor(graph: dict) -> None:
    cmds = recent_commands(graph, 0)
    assert cmds and all(c.linear.x == 0.0 and c.angular.z == 0.0 for c in cmds)


def test_pushing_weights_over_the_parameter_service_changes_behaviour(graph: dict) -> None:
    for robot in (0, 2):
        result = push(graph["probe"], robot, circling_bytes())
        assert result.successful, result.reason
    wait_until(lambda: abs(graph["listener"].last("/epuck_0/cmd_vel").linear.x - V_CIRCLE) < 1e-6, 5,
               graph["probe"].spin_for, "robot 0 to drive with the pushed weights")
    cmds = recent_commands(graph, 2)
    assert cmds and all(abs(c.linear.x - V_CIRCLE) < 1e-6 and c.angular.z < -1.0 for c in cmds)
    assert all(c.linear.x == 0.0 for c in recent_commands(graph, 1))      # robot 1 kept its weights
    poses = graph["listener"].since("/epuck_0/pose", time.monotonic() - 0.5)
    assert len(poses) >= 3 and rc.pose_to_array(poses[0]).tolist() != rc.pose_to_array(poses[-1]).tolist()


def _bad_weights() -> dict[str, tuple[bytes, str]]:
    good = constant_actor("navigation", *CIRCLE)
    tensors = {k: v.clone() for k, v in good.actor.state_dict().items()}
    nan = dict(tensors)
    nan["layers.1.weight"] = nan["layers.1.weight"].clone()
    nan["layers.1.weight"][3, 4] = float("nan")
    shaped = dict(tensors)
    shaped["layers.0.weight"] = shaped["layers.0.weight"][:, :1].clone().contiguous()
    big = constant_actor("navigation", 0.0, 0.0)
    big_tensors = {k: v.clone() for k, v in big.actor.state_dict().items()}
    big_tensors["padding"] = __import__("torch").zeros(MAX_BYTES // 4 + 100)
    meta = good.metadata()
    return {
        "nan": (st_save(nan, metadata=meta), "non-finite"),
        "mis-shaped": (st_save(shaped, metadata=meta), "shape"),
        "wrong task": (constant_actor("searching", *CIRCLE).to_safetensors_bytes(), "needs 2"),
        "oversized": (st_save(big_tensors, metadata=meta), "exceeds? the cap"),
        "garbage": (random.Random(0).randbytes(3000), "truncated|not a safetensors"),
        "garbage header": (b"\x10\x00\x00\x00\x00\x00\x00\x00" + b"{not json" + bytes(3000), "not a safetensors"),
        "empty": (b"", "empty"),
    }


@pytest.mark.parametrize("case", list(_bad_weights()))
def test_bad_weights_are_rejected_with_a_reason_and_the_old_ones_keep_driving(graph: dict, case: str) -> None:
    data, reason = _bad_weights()[case]
    result = push(graph["probe"], 0, data)
    assert not result.successful
    assert re.search(reason, result.reason), result.reason
    assert graph["graph"].policies[0].poll() is None
    cmds = recent_commands(graph, 0, 0.4)
    assert len(cmds) >= 3 and all(abs(c.linear.x - V_CIRCLE) < 1e-6 for c in cmds)


def test_killing_one_policy_node_stops_its_robot_within_the_timeout(graph: dict) -> None:
    g, listener, probe = graph["graph"], graph["listener"], graph["probe"]
    victim = g.policies[2]
    os.kill(victim.pid, signal.SIGKILL)
    killed = time.monotonic()
    victim.proc.wait(timeout=10)
    probe.spin_for(1.5)
    timeout = 0.5 + 2 * 0.064       # cmd_timeout plus a tick either side
    still = [rc.pose_to_array(m) for m in listener.since("/epuck_2/pose", killed + timeout)]
    assert len(still) >= 8
    assert np.abs(np.diff(np.array(still), axis=0)).max() == 0.0, "robot 2 kept moving after its policy died"
    moving = [rc.pose_to_array(m) for m in listener.since("/epuck_0/pose", killed + timeout)]
    assert np.abs(np.diff(np.array(moving)[:, 2])).min() > 0.05, "robot 0 stopped too"
    assert g.sim.poll() is None and g.policies[0].poll() is None and g.policies[1].poll() is None


def test_a_recorder_killed_with_sigkill_leaves_a_readable_bag(graph: dict) -> None:
    from irl_trainer.bags import BagReader
    g = graph["graph"]
    graph["probe"].spin_for(1.0)
    os.kill(g.recorder.pid, signal.SIGKILL)
    killed_ns = time.time_ns()
    g.recorder.proc.wait(timeout=10)
    bag = Path(g.cfg.record)
    reader = BagReader(bag, allow_truncated=True)
    ls0 = [m for m in reader.messages(topics={"/epuck_1/ls0"})]
    assert len(ls0) > 20
    stamps = np.array([rc.stamp_to_ns(m.data.header.stamp) for m in ls0])
    assert np.all(np.diff(stamps) == 64_000_000), "the readable part of the bag has gaps"
    lost_s = (killed_ns - ls0[-1].log_time_ns) / 1e9
    assert lost_s < 1.5, f"{lost_s:.2f} s of data before the kill are missing"
