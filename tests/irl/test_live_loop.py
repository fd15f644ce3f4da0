"""live_loop without ROS: rounds, artefacts, the state file and resuming, on a simulated graph.

The stand-in graph does what the live graph does for the loop, on the embedded simulator:
it keeps the pushed weights and "records" complete episodes of the pushed actor as a
contract bag, which the loop reads back with the standard loader.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from irl_trainer import live_loop as L
from irl_trainer.algorithm.collectors import IncompleteRecording
from irl_trainer.irl import adapters
from irl_trainer.irl.rollouts import collect_episodes
from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.loop import IRLConfig
from policy_node.actor import ActorPolicy

TASK = "navigation"


def arena(task: str = TASK) -> SimConfig:
    """The arena of the tests' expert bags and of the stand-in live graph."""
    return SimConfig(task=task, num_robots=2, episode_steps=60)


class SimGraph:
    """The live graph's part for the loop, on the embedded simulator.

    incomplete: attempt numbers (0-based, over the whole run) whose recording comes back
    incomplete: the last episode's last 10 steps are missing from the bag, as when the
    recorder drops messages, and record() raises IncompleteRecording as trainer_node does.
    unloadable: attempt numbers whose bag is closed (metadata.yaml written, record() returns
    normally) but its data file is truncated, so the loader refuses it."""

    def __init__(self, cfg: IRLConfig, fail_on_record: int | None = None,
                 incomplete: tuple[int, ...] = (), unloadable: tuple[int, ...] = ()) -> None:
        self.cfg = cfg
        self.pushes: list[int] = []
        self.records: list[Path] = []
        self.fail_on_record = fail_on_record
        self.incomplete = set(incomplete)
        self.unloadable = set(unloadable)
        self.actor: ActorPolicy | None = None
        self.reward: bytes | None = None

    def prepare(self) -> None:
        pass

    def push(self, k: int, actor_bytes: bytes, reward_bytes: bytes | None, deterministic: bool) -> None:
        self.actor = ActorPolicy.from_safetensors_bytes(actor_bytes)
        self.reward = reward_bytes
        self.pushes.append(k)

    def record(self, bag: Path, episodes: int) -> dict[str, Any]:
        attempt = len(self.records)
        if self.fail_on_record is not None and attempt == self.fail_on_record:
            bag.mkdir(parents=True)                      # a half-written bag, then the "kill"
            (bag / "partial_0.mcap").write_bytes(b"\x89MCAP0\r\n")
            raise KeyboardInterrupt
        sim_cfg = arena(self.cfg.task)
        world = adapters.make_world(sim_cfg, episodes, seed=attempt)
        _, eps = collect_episodes(world, lambda o: self.actor.act(o, deterministic=True), seed=1)
        if attempt in self.incomplete:
            last = eps[-1]
            short = dataclasses.replace(last, poses=last.poses[:-10], raw_light=last.raw_light[:-10],
                                        obs=last.obs[:-10], flags=last.flags[:-10],
                                        actions=last.actions[:-10], twists=last.twists[:-10])
            eps = eps[:-1] + [short]
        adapters.write_states_bag(bag, self.cfg.task, eps, sim_cfg, seed=1)
        self.records.append(bag)
        if attempt in self.unloadable:           # a closed bag whose data file is cut short
            for f in bag.glob("*.mcap"):
                f.write_bytes(f.read_bytes()[:200])
        if attempt in self.incomplete:
            raise IncompleteRecording(f"recorder wrote too few messages into {bag}",
                                      {"/epuck_1/ls0": (50, 61)})
        return {"episodes": episodes}


@pytest.fixture(scope="module")
def expert_bag(tmp_path_factory: pytest.TempPathFactory) -> str:
    sim_cfg = arena()
    world = adapters.make_world(sim_cfg, 2, seed=3)
    _, eps = collect_episodes(world, get_task(TASK).scripted_controller(sim_cfg.goal_radius, seed=3), seed=3)
    path = tmp_path_factory.mktemp("expert") / "bag"
    return str(adapters.write_states_bag(path, TASK, eps, sim_cfg, seed=3))


def tiny(expert_bag: str, rounds: int = 2, task: str = TASK, retries: int = 2,
         episodes: int = 1) -> L.LiveConfig:
    irl = IRLConfig(task=task, mode="continuous" if task == "navigation" else "segmented", rounds=rounds,
                    robot_steps_per_round=480,
                    ppo_arenas=2, ppo_epochs=2,
                    collect_episodes=2, eval_episodes=2, coverage_per_source=200, epic_samples=16,
                    ppo={"robot_steps_per_update": 240})
    return L.LiveConfig(irl=irl, expert_bags=L.resolve_expert_bags([expert_bag]), episodes_per_round=episodes,
                        record_retries=retries)


def metrics(out: Path) -> dict:
    return json.loads((out / L.METRICS_FILE).read_text())


def test_rounds_write_their_artefacts_and_the_run_state(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag)
    graph = SimGraph(cfg.irl)
    state = L.run_live(cfg, graph, tmp_path, log=lambda s: None)
    assert graph.pushes == [0, 1] and graph.reward is not None
    assert state["status"] == "finished" and [r["round"] for r in state["rounds"]] == [0, 1]
    on_disk = metrics(tmp_path)
    assert on_disk["collector"] == {"kind": "live", "episodes_per_round": 1}
    assert on_disk["rounds"][0]["next_reward"].endswith("omega1.safetensors")
    for k in (0, 1):
        assert (tmp_path / f"reward_round{k}.safetensors").is_file()
        assert (tmp_path / f"policy_round{k}" / "actor.safetensors").is_file()
        assert (tmp_path / "bags" / f"round{k}_live" / "metadata.yaml").is_file()
        rec = on_disk["rounds"][k]
        assert rec["collection"]["decision"] == "complete"
        assert f"bags/round{k}_live/metadata.yaml" in rec["artefacts"]
    assert "next_reward" not in on_disk["rounds"][1]          # no omega after the last round
    # a finished run is not redone
    again = SimGraph(cfg.irl)
    L.run_live(cfg, again, tmp_path, log=lambda s: None)
    assert again.pushes == []


def test_live_and_offline_records_have_the_same_keys(tmp_path: Path, expert_bag: str) -> None:
    from irl_trainer.algorithm.rounds import run_irl
    cfg = tiny(expert_bag, rounds=1)
    live = L.run_live(cfg, SimGraph(cfg.irl), tmp_path / "live", log=lambda s: None)
    offline = run_irl(cfg.irl, [Path(expert_bag)], tmp_path / "offline", progress=False,
                      log=lambda s: None)
    assert set(live) == set(offline)
    assert set(live["rounds"][0]) == set(offline["rounds"][0])
    assert set(live["final"]) == set(offline["final"])
    for key in ("ppo_reward", "reward_recovery", "state_match", "policy_scores", "collected_scores"):
        assert set(live["rounds"][0][key]) == set(offline["rounds"][0][key]), key
    # the deterministic evaluation in the learner's simulator is the same for both
    assert live["rounds"][0]["policy_scores"] == offline["rounds"][0]["policy_scores"]
    assert offline["collector"]["kind"] == "sim" and live["collector"]["kind"] == "live"


def test_an_incomplete_recording_is_recorded_again(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag, rounds=1)
    lines: list[str] = []
    graph = SimGraph(cfg.irl, incomplete=(0,))
    state = L.run_live(cfg, graph, tmp_path, log=lines.append)
    col = state["rounds"][0]["collection"]
    assert col["decision"] == "re-recorded (1 retries)" and len(col["attempts"]) == 2
    assert col["attempts"][0]["incomplete"]["short_topics"] == {"/epuck_1/ls0": [50, 61]}
    assert (tmp_path / "bags" / "aborted" / "round0_live_0" / "metadata.yaml").is_file()
    assert any("re-recording the round's episodes" in x for x in lines)


def test_a_bag_the_loader_refuses_is_recorded_again(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag, rounds=1, retries=2)
    lines: list[str] = []
    graph = SimGraph(cfg.irl, unloadable=(0, 1))
    state = L.run_live(cfg, graph, tmp_path, log=lines.append)
    col = state["rounds"][0]["collection"]
    assert col["decision"] == "re-recorded (2 retries)" and len(col["attempts"]) == 3
    for attempt in col["attempts"][:2]:
        assert attempt["complete_robot_episodes"] == 0
        assert "round0_live" in attempt["incomplete"]["unreadable"]
    assert "incomplete" not in col["attempts"][2]
    for n in (0, 1):
        assert (tmp_path / "bags" / "aborted" / f"round0_live_{n}" / "metadata.yaml").is_file()
    assert sum("WARNING the live bag" in x and "cannot be loaded" in x for x in lines) == 2
    assert sum("re-recording the round's episodes" in x for x in lines) == 2
    assert state["status"] == "finished"


def test_a_bag_the_loader_refuses_every_time_stops_the_round_naming_it(tmp_path: Path,
                                                                      expert_bag: str) -> None:
    from irl_trainer.algorithm.collectors import CollectionError
    cfg = tiny(expert_bag, rounds=1, retries=1)
    with pytest.raises(CollectionError, match=r"round0_live: no complete episode after 2 "
                                               r"recording\(s\); last problem: bag cannot be loaded"):
        L.run_live(cfg, SimGraph(cfg.irl, unloadable=(0, 1)), tmp_path, log=lambda s: None)
    assert metrics(tmp_path)["status"].startswith("failed")


def test_still_incomplete_after_the_retries_trains_on_the_complete_episodes(tmp_path: Path,
                                                                          expert_bag: str) -> None:
    cfg = tiny(expert_bag, rounds=1, retries=1, episodes=2)
    lines: list[str] = []
    state = L.run_live(cfg, SimGraph(cfg.irl, incomplete=(0, 1)), tmp_path, log=lines.append)
    rec = state["rounds"][0]
    col = rec["collection"]
    assert col["decision"] == "trained on complete episodes" and len(col["attempts"]) == 2
    assert col["dropped"]["robot_episodes"] == 2
    assert [(p["robot"], p["steps"]) for p in col["dropped"]["partial"]] == [(0, 51), (1, 51)]
    assert rec["learner_rows"]["robot_episodes"] == 2
    assert any("training on the 2 complete robot-episodes" in x for x in lines)


def test_searching_runs_with_trimming_absorbing_states_and_round_selection(tmp_path: Path) -> None:
    sim_cfg = arena("searching")
    world = adapters.make_world(sim_cfg, 2, seed=4)
    _, eps = collect_episodes(world, get_task("searching").scripted_controller(sim_cfg.goal_radius, seed=4), seed=4)
    bag = adapters.write_states_bag(tmp_path / "expert", "searching", eps, sim_cfg, seed=4)
    cfg = tiny(str(bag), task="searching")
    state = L.run_live(cfg, SimGraph(cfg.irl), tmp_path / "run", log=lambda s: None)
    assert state["status"] == "finished"
    assert state["rounds"][0]["ppo_reward"]["absorb"] is True
    assert state["round_selection"]["method"] == "state_match"
    assert state["final"]["round"] == state["round_selection"]["selected"]


def test_a_run_cut_short_resumes_after_its_last_finished_round(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag)
    graph = SimGraph(cfg.irl, fail_on_record=1)
    with pytest.raises(KeyboardInterrupt):
        L.run_live(cfg, graph, tmp_path, log=lambda s: None)
    state = metrics(tmp_path)
    assert len(state["rounds"]) == 1 and state["status"] == "interrupted after round 0"
    assert "final" not in state and "KeyboardInterrupt" in state["history"][-1]["event"]
    round0 = (tmp_path / "policy_round0" / "actor.safetensors").stat().st_mtime_ns
    lines: list[str] = []
    resumed = SimGraph(cfg.irl)
    final = L.run_live(cfg, resumed, tmp_path, log=lines.append)
    assert resumed.pushes == [1]                               # round 0 not redone
    assert (tmp_path / "policy_round0" / "actor.safetensors").stat().st_mtime_ns == round0
    assert (tmp_path / "bags" / "aborted" / "round1_live_0" / "partial_0.mcap").is_file()
    assert any("resuming" in x and "continuing at round 1" in x for x in lines)
    assert [r["round"] for r in final["rounds"]] == [0, 1] and final["status"] == "finished"


def test_a_different_configuration_is_refused(tmp_path: Path, expert_bag: str) -> None:
    cfg = tiny(expert_bag, rounds=1)
    L.run_live(cfg, SimGraph(cfg.irl), tmp_path, log=lambda s: None)
    with pytest.raises(L.ResumeError, match=r"different configuration \(config.budget.rounds: 1 then, 3 now"):
        L.run_live(tiny(expert_bag, rounds=3), SimGraph(cfg.irl), tmp_path, log=lambda s: None)


def test_the_report_renders_a_live_run(tmp_path: Path, expert_bag: str) -> None:
    from irl_trainer.report import build_report
    cfg = tiny(expert_bag)
    L.run_live(cfg, SimGraph(cfg.irl), tmp_path / "live", log=lambda s: None)
    md = build_report(tmp_path / "live", tmp_path / "report")
    text = Path(md).read_text()
    assert "navigation" in text and "round" in text
    assert "kind=live, episodes_per_round=1" in text and "| status | finished |" in text
    figures = sorted((tmp_path / "report").rglob("*.png"))
    assert figures, "no figure rendered"
    for fig in figures:
        assert fig.name in text or str(fig.relative_to(tmp_path / "report")) in text


def test_bad_expert_paths_are_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope"):
        L.resolve_expert_bags([str(tmp_path / "nope")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="empty: neither a rosbag2 directory"):
        L.resolve_expert_bags([str(tmp_path / "empty")])
    with pytest.raises(ValueError, match="no expert bags"):
        L.resolve_expert_bags([""])
