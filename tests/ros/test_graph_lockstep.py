"""The lockstep graph end to end: real sim_node, policy_node and recorder_node processes.

One graph (navigation, 3 robots, a goal-seeking actor, 2 short episodes, recorder on) runs
to completion; the tests then check the bag it left: robots drove toward P, every topic has
exactly the expected message count, an independent rosbag2 reader (rosbags) and an MCAP
validator (pymcap-cli doctor) accept it, and its values equal what the simulator computed
(the world is re-simulated offline from the recorded commands, bit for bit).
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ros_graph_helpers import goal_seeking_actor, save
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

from epuck_sim import ros_contract as rc
from epuck_sim.config import SimConfig
from epuck_sim.world import SwarmWorld

ROBOTS = 3
EPISODES = 2
STEPS = 120
SEED = 7
GOAL = (0.5, 0.5)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    work = tmp_path_factory.mktemp("lockstep")
    actor = save(goal_seeking_actor(), work / "actor.safetensors")
    cfg = GraphConfig(task="navigation", num_robots=ROBOTS, mode="lockstep", seed=SEED, episodes=EPISODES,
                      episode_steps=STEPS, actor=actor, record=str(work / "bag"), log_dir=str(work / "logs"),
                      sim_params={"goal": list(GOAL), "stats_path": str(work / "stats.json")})
    with GraphProbe("lockstep_test") as probe, Graph(cfg) as graph:
        graph.run(probe)
        end = time.monotonic() + 120
        while graph.sim.poll() is None:
            assert time.monotonic() < end, "the simulation did not finish in 120 s"
            time.sleep(0.05)
        assert graph.sim.poll() == 0, (work / "logs" / "sim_node.log").read_text()[-2000:]
    # leaving the context stopped the policy nodes, then the recorder (which closed the bag)
    from irl_trainer.bags import BagReader
    reader = BagReader(work / "bag")
    msgs: dict[str, list] = {}
    for m in reader.messages():
        msgs.setdefault(m.topic, []).append(m)
    return {"work": work, "bag": work / "bag", "msgs": msgs,
            "stats": json.loads((work / "stats.json").read_text())}


def test_lockstep_run_finished_without_timeouts(run: dict) -> None:
    s = run["stats"]
    assert s["observations"] == EPISODES * (STEPS + 1) and s["episodes"] == EPISODES
    assert s["command_timeouts"] == 0


def test_robots_drive_toward_the_goal_area(run: dict) -> None:
    for i in range(ROBOTS):
        poses = np.array([rc.pose_to_array(m.data) for m in run["msgs"][f"/epuck_{i}/pose"]])
        for e in range(EPISODES):
            ep = poses[e * (STEPS + 1):(e + 1) * (STEPS + 1)]
            d = np.hypot(ep[:, 0] - GOAL[0], ep[:, 1] - GOAL[1])
            assert d[-1] < d[0] - 0.3 or d[-1] < 0.25, f"epuck_{i} episode {e}: D {d[0]:.2f} -> {d[-1]:.2f} m"


def test_every_topic_has_the_expected_message_count(run: dict) -> None:
    msgs = run["msgs"]
    per_obs = EPISODES * (STEPS + 1)
    for i in range(ROBOTS):
        for kind in rc.LIGHT_KINDS + ("odom", "pose", "task_flag", "cmd_vel"):
            assert len(msgs[f"/epuck_{i}/{kind}"]) == per_obs, kind
        assert len(msgs[f"/epuck_{i}/reward"]) == EPISODES * STEPS     # none for an episode's first step
    assert [m.data.data for m in msgs[rc.EPISODE_TOPIC]] == list(range(EPISODES))
    descs = [rc.parse_description(m.data.data) for m in msgs[rc.DESCRIPTION_TOPIC]]
    assert [d["episode"] for d in descs] == list(range(EPISODES))
    assert descs[0]["task"] == "navigation" and descs[0]["seed"] == SEED
    assert descs[0]["robots"] == [f"epuck_{i}" for i in range(ROBOTS)]
    assert descs[0]["goal"]["center"] == list(GOAL)
    assert len(msgs[rc.ARENA_TOPIC]) >= 1


def test_an_independent_reader_and_an_mcap_validator_accept_the_bag(run: dict) -> None:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    got: dict[str, list] = {}
    with Reader(run["bag"]) as reader:
        for conn, _t, data in reader.messages():
            got.setdefault(conn.topic, []).append(store.deserialize_cdr(data, conn.msgtype))
    ours = run["msgs"]
    assert {t: len(v) for t, v in got.items()} == {t: len(v) for t, v in ours.items()}
    assert [m.illuminance for m in got["/epuck_1/ls7"]] == [m.data.illuminance for m in ours["/epuck_1/ls7"]]
    assert [m.linear.x for m in got["/epuck_2/cmd_vel"]] == [m.data.linear.x for m in ours["/epuck_2/cmd_vel"]]
    pymcap = shutil.which("pymcap-cli") or str(Path(sys.executable).parent / "pymcap-cli")
    mcap = next(run["bag"].glob("*.mcap"))
    out = subprocess.run([pymcap, "doctor", str(mcap)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]


def test_recorded_values_equal_what_the_simulator_computed(run: dict) -> None:
    """Re-simulate from the recorded commands: lights, poses and flags must match exactly, and
    the rewards the policy nodes published must be the simulator's own rewards."""
    msgs = run["msgs"]
    cfg = SimConfig(task="navigation", num_robots=ROBOTS, goal_center=GOAL, episode_steps=STEPS)
    world = SwarmWorld(cfg, num_arenas=1, seed=SEED)
    cmds = np.array([[rc.twist_to_array(m.data) for m in msgs[f"/epuck_{i}/cmd_vel"]] for i in range(ROBOTS)])
    lights = np.array([[[m.data.illuminance for m in msgs[f"/epuck_{i}/ls{k}"]] for k in range(8)]
                       for i in range(ROBOTS)])                         # (N, 8, T)
    poses = np.array([[rc.pose_to_array(m.data) for m in msgs[f"/epuck_{i}/pose"]] for i in range(ROBOTS)])
    flags = np.array([[m.data.data for m in msgs[f"/epuck_{i}/task_flag"]] for i in range(ROBOTS)])
    rewards = np.array([[m.data.data for m in msgs[f"/epuck_{i}/reward"]] for i in range(ROBOTS)])
    sim_rewards = []
    stamps = [rc.stamp_to_ns(m.data.header.stamp) for m in msgs["/epuck_0/ls0"]]
    # one stamp per period, plus one skipped period at each episode start
    assert stamps == [(e * (STEPS + 2) + k) * 64_000_000 for e in range(EPISODES) for k in range(STEPS + 1)]
    t = 0
    for e in range(EPISODES):
        if e:
            world.reset()
        for k in range(STEPS + 1):
            if k:
                world.step(cmds[:, t - 1, 0][None], cmds[:, t - 1, 1][None])
                sim_rewards.append(world.rewards[0].copy())
            np.testing.assert_array_equal(lights[:, :, t], world.raw_light[0], err_msg=f"lights at {t}")
            np.testing.assert_allclose(poses[:, t, :2], world.poses[0, :, :2], rtol=0, atol=1e-12)
            yaw_err = (poses[:, t, 2] - world.poses[0, :, 2] + np.pi) % (2 * np.pi) - np.pi
            assert np.all(np.abs(yaw_err) < 1e-9), f"yaw at {t}"
            np.testing.assert_array_equal(flags[:, t], world.flags[0])
            t += 1
    # the policy nodes' hand-made rewards (float32 on the wire) are the simulator's rewards
    np.testing.assert_allclose(rewards, np.array(sim_rewards).T, rtol=1e-5, atol=1e-6)
