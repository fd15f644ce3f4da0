"""live_loop without ROS: rounds, artefacts, the state file and resuming, on a simulated graph.

The stand-in graph does what the live graph does for the loop, on the embedded simulator:
it keeps the pushed weights and "records" complete episodes of the pushed actor as a
contract bag, which the loop reads back with the standard loader.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from irl_trainer import live_loop as L
from irl_trainer.irl import adapters
from irl_trainer.irl.controllers import expert_controller
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.loop import IRLConfig, sim_config
from policy_node.actor import ActorPolicy

TASK = "navigation"


class SimGraph:
    def __init__(self, cfg: IRLConfig, fail_on_record: int | None = None) -> None:
        self.cfg = cfg
        self.pushes: list[int] = []
        self.records: list[Path] = []
        self.fail_on_record = fail_on_record
        self.actor: ActorPolicy | None = None
        self.reward: bytes | None = None

    def prepare(self) -> None:
        pass

    def push(self, k: int, actor_bytes: bytes, reward_bytes: bytes | None, deterministic: bool) -> None:
        self.actor = ActorPolicy.from_safetensors_bytes(actor_bytes)
        self.reward = reward_bytes
        self.pushes.append(k)

    def record(self, bag: Path, episodes: int) -> dict[str, Any]:
        if self.fail_on_record is not None and len(self.records) == self.fail_on_record:
            bag.mkdir(parents=True)                      # a half-written bag, then the "kill"
            (bag / "partial_0.mcap").write_bytes(b"\x89MCAP0\r\n")
            raise KeyboardInterrupt
        sim_cfg = sim_config(self.cfg)
        world = adapters.make_world(sim_cfg, episodes, seed=len(self.records))
        _, eps = collect_episodes(world, lambda o: self.actor.act(o, deterministic=True), seed=1)
        adapters.write_states_bag(bag, self.cfg.task, eps, sim_cfg, seed=1)
        self.records.append(bag)
        return {"episodes": episodes}


@pytest.fixture(scope="module")
def expert_bag(tmp_path_factory: pytest.TempPathFactory) -> str:
    cfg = IRLConfig(task=TASK, arena_overrides={"num_robots": 2, "episode_steps": 60})
    sim_cfg = sim_config(cfg)
    world = adapters.make_world(sim_cfg, 2, seed=3)
    _, eps = collect_episodes(world, expert_controller(TASK, sim_cfg.goal_radius, seed=3), seed=3)
    path = tmp_path_factory.mktemp("expert") / "bag"
    return str(adapters.write_states_bag(path, TASK, eps, sim_cfg, seed=3))


def tiny(expert_bag: str, rounds: int = 2, task: str = TASK) -> L.LiveConfig:
    irl = IRLConfig(task=task, mode="continuous" if task == "navigation" else "segmented", rounds=rounds,
                    robot_steps_per_round=480,
                    arena_overrides={"num_robots": 2, "episode_steps": 60}, ppo_arenas=2, ppo_epochs=2,
                    ppo={"robot_steps_per_update": 240})
    return L.LiveConfig(irl=irl, expert_bags=L.resolve_expert_bags([expert_bag]), episodes_per_round=1)


def test_rounds_write_their_artefacts_and_the_state(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag)
    graph = SimGraph(cfg.irl)
    state = L.run_live(cfg, graph, tmp_path, log=lambda s: None)
    assert graph.pushes == [0, 1] and graph.reward is not None
    assert state["status"] == "finished" and [r["round"] for r in state["rounds"]] == [0, 1]
    on_disk = json.loads((tmp_path / L.STATE_FILE).read_text())
    assert on_disk["rounds"][0]["next_reward"].endswith("reward_round1.safetensors")
    for k in (0, 1):
        assert (tmp_path / f"reward_round{k}.safetensors").is_file()
        assert (tmp_path / f"policy_round{k}" / "actor.safetensors").is_file()
        assert (tmp_path / "bags" / f"round{k}_live" / "metadata.yaml").is_file()
    assert "next_reward" not in on_disk["rounds"][1]          # no omega after the last round
    # a finished run is not redone
    again = SimGraph(cfg.irl)
    L.run_live(cfg, again, tmp_path, log=lambda s: None)
    assert again.pushes == []


def test_searching_runs_with_trimming_absorbing_states_and_round_selection(tmp_path: Path) -> None:
    cfg0 = IRLConfig(task="searching", arena_overrides={"num_robots": 2, "episode_steps": 60})
    sim_cfg = sim_config(cfg0)
    world = adapters.make_world(sim_cfg, 2, seed=4)
    _, eps = collect_episodes(world, expert_controller("searching", sim_cfg.goal_radius, seed=4), seed=4)
    bag = adapters.write_states_bag(tmp_path / "expert", "searching", eps, sim_cfg, seed=4)
    cfg = tiny(str(bag), task="searching")
    state = L.run_live(cfg, SimGraph(cfg.irl), tmp_path / "run", log=lambda s: None)
    assert state["status"] == "finished"
    assert state["rounds"][0]["ppo_reward"]["absorb"] is True
    assert state["final"]["select_round"] == "state_match"
    assert state["final"]["round"] == state["selection"]["selected"]


def test_a_run_cut_short_resumes_after_its_last_finished_round(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag)
    graph = SimGraph(cfg.irl, fail_on_record=1)
    with pytest.raises(KeyboardInterrupt):
        L.run_live(cfg, graph, tmp_path, log=lambda s: None)
    state = json.loads((tmp_path / L.STATE_FILE).read_text())
    assert len(state["rounds"]) == 1 and state["current"]["round"] == 1
    assert state["status"] == "stopped" and "KeyboardInterrupt" in state["history"][-1]["event"]
    round0 = (tmp_path / "policy_round0" / "actor.safetensors").stat().st_mtime_ns
    policy1 = (tmp_path / "policy_round1" / "actor.safetensors").stat().st_mtime_ns
    lines: list[str] = []
    resumed = SimGraph(cfg.irl)
    final = L.run_live(cfg, resumed, tmp_path, log=lines.append)
    assert resumed.pushes == [1]                               # round 0 not redone
    assert (tmp_path / "policy_round0" / "actor.safetensors").stat().st_mtime_ns == round0
    assert (tmp_path / "policy_round1" / "actor.safetensors").stat().st_mtime_ns == policy1   # PPO reused
    assert (tmp_path / "bags" / "aborted" / "round1_live_0" / "partial_0.mcap").is_file()
    assert any("resuming" in x and "continuing at round 1" in x for x in lines)
    assert [r["round"] for r in final["rounds"]] == [0, 1] and final["status"] == "finished"


def test_a_different_configuration_is_refused(tmp_path: Path, expert_bag: str) -> None:
    L.RunState(tmp_path / L.STATE_FILE, {"format": L.STATE_FORMAT, "config": tiny(expert_bag).fingerprint(),
                                          "rounds": [], "current": None}).save()
    with pytest.raises(L.ResumeError, match=r"different configuration \(irl.budget.rounds: 2 in the state file, 3 now"):
        L.run_live(tiny(expert_bag, rounds=3), SimGraph(tiny(expert_bag).irl), tmp_path, log=lambda s: None)


def test_bad_expert_paths_are_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope"):
        L.resolve_expert_bags([str(tmp_path / "nope")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="empty: neither a rosbag2 directory"):
        L.resolve_expert_bags([str(tmp_path / "empty")])
    with pytest.raises(ValueError, match="no expert bags"):
        L.resolve_expert_bags([""])
