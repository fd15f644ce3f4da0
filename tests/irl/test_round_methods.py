"""The round methods of the Recipe (grad_penalty, reward_average) in a run:
validated as config fields, generated as flags, applied to omega_1 .. only, the averaged reward
is what PPO sees and what the round's reward file holds, and a resumed run rebuilds it."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.algorithm.collectors import SimCollector
from irl_trainer.algorithm.config import IRLConfig
from irl_trainer.algorithm.rounds import run
from irl_trainer.irl import adapters
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.loop import load_expert
from irl_trainer.reward_net import load_reward_net


@pytest.mark.parametrize("kwargs,match", [
    ({"grad_penalty": -1.0}, r"IRLConfig\.grad_penalty must be >= 0"),
    ({"reward_average": 0}, r"IRLConfig\.reward_average must be >= 1"),
    ({"reward_average": 1.5}, r"IRLConfig\.reward_average must be an integer"),
])
def test_the_round_methods_are_validated_config_fields(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IRLConfig(**kwargs)


def test_the_removed_accuracy_cap_is_refused_naming_where_it_went():
    with pytest.raises(ValueError, match=r"disc_max_accuracy: removed: the discriminator accuracy cap"):
        IRLConfig.from_dict({"recipe": {"disc_max_accuracy": 0.8}})


def test_the_round_methods_are_off_in_both_recipes_and_have_flags():
    from irl_trainer import cli
    for name in ("default", "paper"):
        cfg = IRLConfig.make(recipe=name)
        assert (cfg.grad_penalty, cfg.reward_average) == (0.0, 1)
    args = cli.build_parser().parse_args(
        ["train", "--task", "searching", "--mode", "segmented", "--expert", "x", "--out", "y",
         "--grad-penalty", "10", "--reward-average", "2"])
    cfg = cli.config_from_args(args)
    assert (cfg.grad_penalty, cfg.reward_average) == (10.0, 2)


@pytest.fixture(scope="module")
def expert_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sim = SimConfig(task="navigation", num_robots=2, episode_steps=60)
    world = adapters.make_world(sim, 2, 3)
    _, eps = collect_episodes(world, get_task("navigation").scripted_controller(sim.goal_radius, seed=3), seed=3)
    return adapters.write_states_bag(tmp_path_factory.mktemp("demos") / "nav", "navigation", eps,
                                     sim, seed=3)


def tiny(**kwargs) -> IRLConfig:
    return IRLConfig(task="navigation", mode="continuous", rounds=3, robot_steps_per_round=480,
                     ppo_arenas=1, ppo_epochs=2, collect_episodes=1, eval_episodes=1,
                     coverage_per_source=200, epic_samples=16, ppo={"robot_steps_per_update": 240},
                     **kwargs)


class InterruptAt(SimCollector):
    """The SimCollector, raising KeyboardInterrupt once when round `at` collects."""

    def __init__(self, at: int) -> None:
        super().__init__()
        self.at = at

    def collect(self, k, run_ctx, actor_path, reward_path):
        if k == self.at:
            self.at = -1
            raise KeyboardInterrupt
        return super().collect(k, run_ctx, actor_path, reward_path)


def params(path: str | Path) -> dict[str, torch.Tensor]:
    return load_reward_net(path)[0].state_dict()


def test_reward_average_is_what_ppo_sees_and_survives_a_resume(expert_bag: Path, tmp_path: Path):
    cfg = tiny(reward_average=2, grad_penalty=1.0)
    expert = load_expert([expert_bag], cfg.task, cfg.mode)
    whole = run(cfg, expert, tmp_path / "whole", SimCollector(), log=lambda s: None)
    recs = whole["rounds"]
    assert "averaged_omegas" not in recs[0]["ppo_reward"]
    assert recs[1]["ppo_reward"]["averaged_omegas"] == [0, 1]
    assert recs[2]["ppo_reward"]["averaged_omegas"] == [1, 2]
    w = tmp_path / "whole"                        # metrics.json's paths are relative to the run
    omega = [params(w / recs[0]["reward"]), params(w / recs[0]["next_reward"]),
             params(w / recs[1]["next_reward"])]
    for k, (a, b) in ((1, (0, 1)), (2, (1, 2))):
        got = params(w / recs[k]["reward"])
        for name, value in got.items():
            assert torch.allclose(value, (omega[a][name] + omega[b][name]) / 2, atol=1e-6), (k, name)
        assert not torch.allclose(got["fc1.weight"], omega[k]["fc1.weight"])
    # the discriminator methods ran on omega_1 and omega_2 (not on omega_0)
    for rec in recs[:2]:
        assert "r1_penalty" in rec["reward_training"]
    assert "r1_penalty" not in (recs[0].get("omega0_training") or {})

    # interrupted in round 2, resumed: omega_1 is rebuilt from its file, round 2 ends the same
    out = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        run(cfg, expert, out, InterruptAt(2), log=lambda s: None)
    resumed = run(cfg, expert, out, SimCollector(), log=lambda s: None)
    assert resumed["status"] == "finished"
    for name, value in params(out / resumed["rounds"][2]["reward"]).items():
        assert torch.equal(value, params(w / recs[2]["reward"])[name]), name
    assert resumed["rounds"][2]["policy_scores"] == recs[2]["policy_scores"]


def test_the_background_bag_changes_the_order_of_work_not_the_run(expert_bag: Path, tmp_path: Path):
    """SimCollector(background=True) writes and reads pi_k's bag in a worker process while the
    round scores pi_k; the rounds train on the same loaded states as the inline collector."""
    cfg = tiny()
    expert = load_expert([expert_bag], cfg.task, cfg.mode)
    inline = run(cfg, expert, tmp_path / "inline", SimCollector(background=False), log=lambda s: None)
    worker = run(cfg, expert, tmp_path / "worker", SimCollector(background=True), log=lambda s: None)
    for a, b in zip(inline["rounds"], worker["rounds"]):
        for key in ("policy_scores", "collected_scores", "learner_rows", "reward_recovery",
                    "discriminator_accuracy", "reward_training"):
            assert a.get(key) == b.get(key), (a["round"], key)
        assert b["timing_s"]["collection_wait"] >= 0.0
    assert (tmp_path / "worker" / "bags" / "round2_learner" / "metadata.yaml").is_file()


def test_a_script_without_a_main_guard_can_run_the_loop(expert_bag: Path, tmp_path: Path):
    """run_irl from a plain script (no `if __name__ == "__main__"`): the background bag
    worker must not import the script again (a spawned worker did, and the pool broke)."""
    import subprocess
    import sys
    script = tmp_path / "plain.py"
    script.write_text(
        "from pathlib import Path\n"
        "from irl_trainer.algorithm.config import IRLConfig\n"
        "from irl_trainer.algorithm.rounds import run_irl\n"
        "cfg = IRLConfig(task='navigation', mode='continuous', rounds=2, robot_steps_per_round=480,\n"
        "                ppo_arenas=1, ppo_epochs=2, collect_episodes=1, eval_episodes=1,\n"
        "                coverage_per_source=200, epic_samples=16, ppo={'robot_steps_per_update': 240})\n"
        f"result = run_irl(cfg, [Path({str(expert_bag)!r})], Path({str(tmp_path / 'out')!r}), progress=False)\n"
        "print('status', result['status'])\n")
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "status finished" in run.stdout
