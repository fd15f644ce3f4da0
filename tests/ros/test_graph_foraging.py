"""A small lockstep foraging graph with the recorder (real sim_node, policy_node and
recorder_node processes): the simulator publishes carrying, the policy nodes wait for it, the
recorder records it completely, and the bag loads as foraging trajectories whose carrying
state is the simulator's (the world re-simulated offline from the recorded commands)."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from ros_graph_helpers import constant_actor, save
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

from epuck_sim.config import SimConfig
from epuck_sim.world import SwarmWorld

ROBOTS = 2
EPISODES = 2
STEPS = 60
SEED = 4
BOXES = 40


def test_a_lockstep_foraging_graph_records_carrying_and_loads_as_foraging(tmp_path: Path) -> None:
    actor = save(constant_actor("foraging", 1.2, 0.9), tmp_path / "forager.safetensors")
    cfg = GraphConfig(task="foraging", num_robots=ROBOTS, mode="lockstep", seed=SEED, episodes=EPISODES,
                      episode_steps=STEPS, actor=actor, record=str(tmp_path / "bag"), log_dir=str(tmp_path / "logs"),
                      sim_params={"num_boxes": BOXES, "stats_path": str(tmp_path / "stats.json")})
    exp = Graph(cfg).expectation()
    assert all(exp.subscribers[f"/epuck_{i}/carrying"] == 2 and exp.publishers[f"/epuck_{i}/carrying"] == 1
               for i in range(ROBOTS))                         # a policy node and the recorder
    with GraphProbe("foraging_graph_test") as probe, Graph(cfg) as graph:
        graph.run(probe)
        end = time.monotonic() + 30
        while graph.sim.poll() is None:
            assert time.monotonic() < end, "the simulation did not finish in 30 s"
            time.sleep(0.05)
        assert graph.sim.poll() == 0, (tmp_path / "logs" / "sim_node.log").read_text()[-2000:]
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["observations"] == EPISODES * (STEPS + 1) and stats["command_timeouts"] == 0

    from irl_trainer.bags import BagReader
    from irl_trainer.bags import completeness as cm
    from irl_trainer.data import load_demonstrations
    reader = BagReader(tmp_path / "bag")
    summary = cm.loads(reader.custom_data[cm.CUSTOM_DATA_KEY])
    assert summary["complete"], cm.describe_loss(summary)
    for i in range(ROBOTS):
        assert summary["topics"][f"/epuck_{i}/carrying"] == {"received": EPISODES * (STEPS + 1),
                                                             "expected": EPISODES * (STEPS + 1)}
    demos = load_demonstrations([tmp_path / "bag"], "foraging")
    trajs = sorted(demos.trajectories, key=lambda t: (t.episode, t.robot))
    assert demos.task == "foraging" and len(trajs) == EPISODES * ROBOTS and all(t.complete for t in trajs)
    assert all(t.carrying is not None and t.observations.shape == (STEPS + 1, 11) for t in trajs)

    # re-simulate from the recorded commands: the loaded carrying state is the world's
    world = SwarmWorld(SimConfig(task="foraging", num_robots=ROBOTS, num_boxes=BOXES, episode_steps=STEPS),
                       num_arenas=1, seed=SEED)
    carried = []
    for e in range(EPISODES):
        if e:
            world.reset()
        cmd = np.stack([trajs[e * ROBOTS + i].cmd for i in range(ROBOTS)])    # (N, T, 2)
        rows = [world.carrying[0].copy()]
        for k in range(STEPS):
            world.step(cmd[:, k, 0][None], cmd[:, k, 1][None])
            rows.append(world.carrying[0].copy())
        rows = np.array(rows)
        carried.append(rows.any())
        for i in range(ROBOTS):
            t = trajs[e * ROBOTS + i]
            np.testing.assert_array_equal(t.carrying, rows[:, i], err_msg=f"episode {e} robot {i}")
            assert np.all(np.isfinite(t.norm))
    if not any(carried):
        pytest.fail("no robot picked a box up: the test does not exercise carrying = true")
