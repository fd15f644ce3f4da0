"""A recording across a simulator restart trains, with real processes (docs/bags.md, "Restarts").

A lockstep searching graph (2 robots, 30-step episodes) records; the simulator is SIGKILLed
and started again under the running recorder. The restart step reaches the recorder on some
topics only when discovery of the new process races its first step, which a test cannot
arrange, so the bag is copied without the restart step's messages on 10 of epuck_1's topics
(its 8 lights, pose and flag), the recorder's counts adjusted to match. `swarm-irl train
--invalid drop` (in this process) then trains from that bag: only epuck_1's restart step is
lost.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

from geometry_msgs.msg import PoseStamped

from ros_graph_helpers import Listener, constant_actor, save, wait_until
from graph_tools import GraphProbe
from launch_graph import Graph, GraphConfig
from test_graph_field import restart_sim

from epuck_sim import ros_contract as rc
from irl_trainer import cli
from irl_trainer.bags import BagReader, BagWriter
from irl_trainer.bags import completeness as cm
from irl_trainer.data import load_demonstrations
from irl_trainer.recorder_node import header_stamp_ns

TINY = ["--rounds", "1", "--robot-steps-per-round", "200", "--ppo-epochs", "1", "--ppo-arenas", "1",
        "--collect-episodes", "1", "--eval-episodes", "1", "--coverage-per-source", "50",
        "--epic-samples", "8", "--ppo", "robot_steps_per_update=200", "--no-bags", "--quiet"]
T1 = rc.robot_topics("epuck_1")
VICTIMS = set(T1.ls) | {T1.pose, T1.task_flag}


def without_restart_step(src: Path, dst: Path) -> list[str]:
    """Copy bag `src` to `dst` without the restart step's message (stamp 0, or the first flag)
    after the recorder's restart mark on each of VICTIMS; returns the topics that lost one."""
    reader = BagReader(src)
    summary = json.loads(reader.custom_data[cm.CUSTOM_DATA_KEY])
    restart = summary["restarts"][0]["log_time_ns"]
    seen: set[str] = set()
    dropped: list[str] = []
    with BagWriter(dst, reader.topics()) as w:
        for m in reader.messages(raw=True):
            if m.topic in VICTIMS and m.topic not in seen and m.log_time_ns >= restart:
                seen.add(m.topic)
                if m.topic == T1.task_flag or header_stamp_ns(m.data) == 0:
                    dropped.append(m.topic)
                    summary["topics"][m.topic]["received"] -= 1
                    continue
            w.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        summary["complete"] = False
        w.close(custom_data={cm.CUSTOM_DATA_KEY: cm.dumps(summary)})
    return dropped


def test_a_recording_across_a_simulator_restart_trains(tmp_path: Path, caplog, capsys) -> None:
    actor = save(constant_actor("searching", 1.0, 0.6), tmp_path / "arc.safetensors")
    cfg = GraphConfig(task="searching", num_robots=2, mode="lockstep", seed=2, actor=actor,
                      episode_steps=30, record=str(tmp_path / "bag"), log_dir=str(tmp_path / "logs"))
    with GraphProbe("restart_bag") as probe, Graph(cfg) as g:
        listener = Listener(probe, {"/epuck_0/pose": PoseStamped})
        g.run(probe)
        wait_until(lambda: listener.count("/epuck_0/pose") >= 70, 60, probe.spin_for,
                   "two episodes before the kill")
        before = listener.count("/epuck_0/pose")
        restart_sim(g, probe, "sim_node_restarted")
        wait_until(lambda: listener.count("/epuck_0/pose") >= before + 70, 60, probe.spin_for,
                   "two episodes of the restarted simulator")
    summary = json.loads(BagReader(tmp_path / "bag").custom_data[cm.CUSTOM_DATA_KEY])
    assert len(summary["restarts"]) == 1, summary["restarts"]

    dropped = without_restart_step(tmp_path / "bag", tmp_path / "lossy")
    assert set(dropped) <= VICTIMS and T1.task_flag in dropped, dropped   # the rest: lost live
    demos = load_demonstrations([tmp_path / "lossy"])        # refuse mode: nothing invalid
    acc = demos.accounts[0]
    assert len(acc.restarts) == 1 and acc.restarts[0]["recorder_marked"], acc.restarts
    assert acc.restarts[0]["stamp_after_ns"] == 0 and acc.invalid == {}, acc.restarts
    assert acc.ignored_restart_marks == []
    not_loaded = [(d["run"], d["stamp_ns"]) for d in acc.robots["epuck_1"].dropped]
    assert (1, 0) in not_loaded, acc.robots["epuck_1"]
    assert acc.robots["epuck_0"].found >= 100 and acc.complete_episodes >= 2, acc.summary()

    out = tmp_path / "run"
    with caplog.at_level(logging.WARNING, logger="irl_trainer.data"):
        code = cli.main(["train", "--task", "searching", "--mode", "segmented", "--expert",
                         str(tmp_path / "lossy"), "--out", str(out), "--invalid", "drop", *TINY])
    assert code == 0, capsys.readouterr().err[-3000:]
    assert "robot epuck_1:" in caplog.text and "run 1 stamp 0 ns" in caplog.text, caplog.text[-3000:]
    account = json.loads((out / "metrics.json").read_text())["expert"]["accounts"][0]
    assert len(account["restarts"]) == 1, account["restarts"]
    assert any((d["run"], d["stamp_ns"]) == (1, 0) for d in account["robots"]["epuck_1"]["dropped"])
