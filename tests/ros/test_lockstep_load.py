"""Lockstep beside CPU burners: healthy robots are never marked absent.

Three busy-loop processes run beside a lockstep graph (searching, 4 robots and their policy
nodes, 2 episodes of 400 steps), on top of whatever else loads the machine. The wait timeout
follows the measured answer latency, so every robot answers every step: no command timeout,
every observation stepped. The simulator's statistics report the latency quantiles and the
timeout it ended with.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import ros_graph_helpers  # noqa: F401  (puts the launcher's folder on sys.path)
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig

BURNERS = 3
ROBOTS, EPISODES, STEPS = 4, 2, 400


def test_lockstep_beside_cpu_burners_marks_no_healthy_robot_absent(tmp_path: Path) -> None:
    burners = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(BURNERS)]
    try:
        cfg = GraphConfig(task="searching", num_robots=ROBOTS, mode="lockstep", seed=3, episodes=EPISODES,
                          episode_steps=STEPS, log_dir=str(tmp_path / "logs"),
                          sim_params={"stats_path": str(tmp_path / "stats.json")})
        load = [os.getloadavg()[0]]
        with GraphProbe("lockstep_load") as probe, Graph(cfg) as g:
            g.run(probe)
            end = time.monotonic() + 600
            while g.sim.poll() is None:
                assert time.monotonic() < end, "the lockstep run did not finish in 600 s"
                time.sleep(0.2)
            load.append(os.getloadavg()[0])
            assert g.sim.poll() == 0, (tmp_path / "logs" / "sim_node.log").read_text()[-2000:]
    finally:
        for b in burners:
            b.kill()
            b.wait()
    stats = json.loads((tmp_path / "stats.json").read_text())
    print(json.dumps({"load_avg_1min": load, **stats}))
    assert stats["observations"] == EPISODES * (STEPS + 1)
    assert stats["command_timeouts"] == 0, (stats, (tmp_path / "logs" / "sim_node.log").read_text()[-3000:])
    assert stats["wait_timeout_s"] >= 1.0 and stats["answer_latency_max_ms"] < 1000 * stats["wait_timeout_s"]
