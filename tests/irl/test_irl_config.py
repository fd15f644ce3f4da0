"""IRLConfig = Budget + Recipe: presets defined once, validation naming the field, JSON round
trip, and exactly one swarm-irl flag and one trainer_node parameter per field."""
import argparse
import dataclasses
import json

import pytest

from irl_trainer import cli
from irl_trainer.algorithm.config import (BUDGETS, RECIPES, REMOVED_FIELDS, Budget, IRLConfig,
                                          Recipe, option_fields, parse_assignment)

FIELDS = [f.name for f in dataclasses.fields(IRLConfig)]


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _flags_by_dest(p: argparse.ArgumentParser) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for action in p._actions:
        out.setdefault(action.dest, []).extend(s for s in action.option_strings
                                               if not s.startswith("--no-"))
    return out


def test_irlconfig_is_budget_plus_recipe_plus_setting():
    budget, recipe = [f.name for f in dataclasses.fields(Budget)], [f.name for f in dataclasses.fields(Recipe)]
    assert sorted(FIELDS) == sorted(budget + recipe + ["task", "mode", "arena_overrides"])
    cfg = IRLConfig.make(budget="quick", recipe="paper", task="navigation", mode="continuous")
    assert cfg.budget == BUDGETS["quick"] and cfg.recipe == RECIPES["paper"]
    assert IRLConfig.paper(task="searching").recipe == RECIPES["paper"]
    assert IRLConfig().recipe == RECIPES["default"] and IRLConfig().budget == BUDGETS["paper"]


def test_the_paper_recipe_is_the_literal_loop_and_default_differs_in_each_switch():
    paper, default = RECIPES["paper"], RECIPES["default"]
    assert (paper.omega0, paper.learner_history, paper.random_negatives, paper.warm_start,
            paper.trim_at_completion, paper.absorb_at_completion, paper.potential_reward,
            paper.select_round) == ("random", "last", False, False, False, False, False, "last")
    differing = {f.name for f in dataclasses.fields(Recipe)
                 if getattr(paper, f.name) != getattr(default, f.name)}
    assert differing == {"omega0", "learner_history", "random_negatives", "warm_start",
                         "trim_at_completion", "absorb_at_completion", "potential_reward",
                         "select_round"}
    assert IRLConfig.make(recipe="paper", warm_start=True).recipe_name() == "paper + warm_start=True"


def test_the_paper_preset_is_written_once():
    """cli.py has no copy of a recipe or budget: its flags start from these tables."""
    import inspect
    source = inspect.getsource(cli)
    for needle in ('"learner_history": "last"', "learner_history=\"last\"", "250_000", "100_000"):
        assert needle not in source


def test_one_gamma_ppos():
    cfg = IRLConfig(ppo={"gamma": 0.95})
    assert cfg.gamma == 0.95
    import inspect
    from irl_trainer.loop import PPOReward, make_ppo_config, sim_config
    # PPOReward.of(cfg[, learner's simulator]): the shaping's gamma is PPO's
    extra = [sim_config(cfg)] if len(inspect.signature(PPOReward.of).parameters) > 1 else []
    assert make_ppo_config(cfg, 0).gamma == 0.95 and PPOReward.of(cfg, *extra).gamma == 0.95
    assert IRLConfig().gamma == make_ppo_config(IRLConfig(), 0).gamma == 0.99
    with pytest.raises(TypeError):
        IRLConfig(gamma=0.9)          # no second gamma


@pytest.mark.parametrize("kwargs,match", [
    ({"rounds": 0}, r"IRLConfig\.rounds must be >= 1"),
    ({"rounds": 2.5}, r"IRLConfig\.rounds must be an integer"),
    ({"rounds": True}, r"IRLConfig\.rounds must be a number"),
    ({"seed": -1}, r"IRLConfig\.seed must be >= 0"),
    ({"reward_std": 0.0}, r"IRLConfig\.reward_std must be > 0"),
    ({"potential_weight": float("nan")}, r"IRLConfig\.potential_weight must be finite"),
    ({"warm_start": "best"}, r"IRLConfig\.warm_start must be true or false"),
    ({"omega0": "zeros"}, r"IRLConfig\.omega0 must be one of"),
    ({"select_round": "first"}, r"IRLConfig\.select_round must be one of"),
    ({"reward_net": "transformer"}, r"IRLConfig\.reward_net must be one of \('paper_mlp', "),
    ({"task": "flocking"}, r"IRLConfig\.task must be one of"),
    ({"mode": "binned"}, r"IRLConfig\.mode must be one of"),
    ({"ppo": {"epochs": 3}}, r"IRLConfig\.ppo: \['epochs'\] cannot be set here \(epochs: use ppo_epochs\)"),
    ({"ppo": {"lr_actr": 1e-3}}, r"IRLConfig\.ppo: unknown PPOConfig field\(s\) \['lr_actr'\]"),
    ({"ppo": {"gamma": 1.5}}, r"IRLConfig\.ppo: PPOConfig\.gamma must be in \[0, 1\]"),
    ({"ppo": {"lr_actor": "fast"}}, r"IRLConfig\.ppo\['lr_actor'\] must be of type float"),
    ({"arena_overrides": {"goal": 1}}, r"IRLConfig\.arena_overrides: unknown SimConfig field\(s\) \['goal'\]"),
    ({"arena_overrides": {"task": "navigation"}}, r"IRLConfig\.arena_overrides: \['task'\] cannot be set"),
    ({"arena_overrides": {"episode_steps": 5.5}}, r"arena_overrides\['episode_steps'\] must be of type int"),
    ({"reward_train": {"lr": 1}}, r"IRLConfig\.reward_train must be a RewardTrainConfig"),
])
def test_validation_names_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IRLConfig(**kwargs)


def test_arena_overrides_are_typed_like_simconfig():
    cfg = IRLConfig(arena_overrides={"goal_center": [-0.8, 0], "episode_steps": 500})
    assert cfg.arena_overrides == {"goal_center": (-0.8, 0.0), "episode_steps": 500}
    from irl_trainer.loop import sim_config
    sim = sim_config(IRLConfig(task="navigation", mode="continuous", arena_overrides=cfg.arena_overrides))
    assert (sim.goal_center, sim.episode_steps) == ((-0.8, 0.0), 500)


def test_to_dict_from_dict_round_trip_through_json():
    cfg = IRLConfig.make(budget="quick", recipe="paper", task="navigation", mode="continuous",
                         warm_start=True, ppo={"gamma": 0.97, "hidden": (32, 16)},
                         reward_train={"max_steps": 500},
                         arena_overrides={"goal_center": (-0.8, 0.3), "episode_steps": 500})
    data = json.loads(json.dumps(cfg.to_dict()))
    assert set(data) == {"task", "mode", "budget", "recipe", "arena_overrides"}
    back = IRLConfig.from_dict(data)
    assert back == cfg
    assert back.ppo["lr_actor"] == 1e-3 and back.reward_train.max_steps == 500


@pytest.mark.parametrize("data,match", [
    ({"budget": {"rounds": 3, "gamma": 0.9}}, r"IRLConfig\.budget: unknown key\(s\) \['gamma'\].*PPO's"),
    ({"recipe": {"reward_form": "logit"}}, r"unknown key\(s\) \['reward_form'\].*comparison"),
    ({"num_robots": 5}, r"IRLConfig: unknown key\(s\) \['num_robots'\].*arena_overrides"),
    ({"recipe": {"reward_train": {"epochz": 1}}}, r"IRLConfig\.reward_train: unknown key\(s\) \['epochz'\]"),
    ({"budget": []}, r"'budget' must be a mapping"),
])
def test_from_dict_refuses_unknown_keys(data, match):
    with pytest.raises(ValueError, match=match):
        IRLConfig.from_dict(data)


def test_removed_fields_are_not_fields():
    assert not set(REMOVED_FIELDS) & set(FIELDS)


def test_every_field_has_exactly_one_cli_flag():
    for command, setting in (("train", True), ("reproduce", False)):
        flags = _flags_by_dest(_subparser(command))
        expected = FIELDS if setting else [n for n in FIELDS if n not in ("task", "mode")]
        for name in expected:
            assert flags.get(name) == ["--" + name.replace("_", "-")], (command, name, flags.get(name))
        # no second spelling of an option: every other flag is a run option
        others = {d for d in flags if d not in FIELDS and flags[d]}
        assert others <= {"help", "expert", "out", "budget", "recipe", "no_bags", "quiet", "fresh",
                          "all_modes", "tasks", "demos", "no_report", "jobs", "invalid"}, others


def _parse_train(*extra: str) -> argparse.Namespace:
    return cli.build_parser().parse_args(["train", "--task", "searching", "--mode", "segmented",
                                          "--expert", "x", "--out", "y", *extra])


def test_flags_override_the_named_presets():
    cfg = cli.config_from_args(_parse_train())
    assert cfg == IRLConfig.make(budget="paper", recipe="default", task="searching", mode="segmented")
    cfg = cli.config_from_args(_parse_train("--budget", "quick", "--recipe", "paper", "--warm-start",
                                            "--rounds", "2", "--ppo", "gamma=0.9",
                                            "--reward-train", "max_steps=100",
                                            "--arena-overrides", "goal_center=-0.8,0.3",
                                            "--arena-overrides", "episode_steps=500"))
    assert (cfg.rounds, cfg.robot_steps_per_round, cfg.warm_start, cfg.learner_history) == (2, 100_000, True, "last")
    assert cfg.ppo == {"lr_actor": 1e-3, "gamma": 0.9}           # merged over the quick budget's
    assert cfg.reward_train.max_steps == 100 and cfg.reward_train.epochs == 30
    assert cfg.arena_overrides == {"goal_center": (-0.8, 0.3), "episode_steps": 500}
    assert cli.config_from_args(_parse_train("--no-potential-reward")).potential_reward is False
    assert cfg.reward_net == "paper_mlp"                      # the default: the paper's 5-15-1
    assert cli.config_from_args(_parse_train("--reward-net", "linear")).reward_net == "linear"


@pytest.mark.parametrize("flags,match", [
    (["--ppo", "lr_actr=1"], "unknown key 'lr_actr'"),
    (["--ppo", "epochs=3"], "use ppo_epochs"),
    (["--arena-overrides", "episode_steps"], "expected KEY=VALUE"),
    (["--arena-overrides", "episode_steps=many"], "episode_steps='many'"),
    (["--warm-start", "best"], "unrecognized arguments"),
    (["--select-round", "first"], "invalid choice"),
])
def test_bad_flags_are_usage_errors(flags, match, capsys):
    with pytest.raises(SystemExit) as info:
        _parse_train(*flags)
    assert info.value.code == 2 and match in capsys.readouterr().err


def test_parse_assignment_types_values_as_the_target_dataclass():
    fields = {f.name: f for f in option_fields()}
    assert parse_assignment(fields["ppo"], "normalize_advantages=false") == ("normalize_advantages", False)
    assert parse_assignment(fields["ppo"], "hidden=64,32") == ("hidden", (64, 32))
    assert parse_assignment(fields["reward_train"], "lr=3e-4") == ("lr", 3e-4)
    assert parse_assignment(fields["arena_overrides"], "num_robots=4") == ("num_robots", 4)


def test_every_field_has_exactly_one_trainer_node_parameter():
    import rclpy
    from rclpy.node import Node
    from irl_trainer.trainer_node import TrainerNode

    class Probe(TrainerNode):
        def __init__(self, **kwargs):
            Node.__init__(self, "probe_trainer", **kwargs)
            self._declare_parameters()

    from rclpy.parameter import Parameter
    rclpy.init()
    try:
        node = Probe()
        declared = set(node._parameters) - {"use_sim_time", "start_type_description_service"}
        # the node's own parameters (graph, run), not IRLConfig fields
        graph_only = {"expert_bags", "out_dir", "episodes_per_round", "push_reward_weights",
                      "record_retries", "fresh", "num_robots", "robot_prefix", "sim_node",
                      "recorder_node", "policy_node", "service_timeout", "description_timeout",
                      "episode_timeout", "budget", "recipe"}
        assert declared - graph_only == set(FIELDS)
        # no old spelling (num_robots stays: the robots the node drives, checked against the graph)
        assert not declared & (set(REMOVED_FIELDS) - {"num_robots"} | {"ppo_overrides"})
        node.task, node.mode = "searching", "segmented"
        node.config_options = node._config_options()
        assert node._config({}) == IRLConfig.make(task="searching", mode="segmented")
        node.destroy_node()

        node = Probe(parameter_overrides=[
            Parameter("budget", value="quick"), Parameter("recipe", value="paper"),
            Parameter("warm_start", value=True), Parameter("ppo", value=["gamma=0.9"]),
            Parameter("arena_overrides", value=["episode_steps=500"])])
        node.task, node.mode = "navigation", "continuous"
        node.config_options = node._config_options()
        cfg = node._config(node.config_options["arena_overrides"])
        assert (cfg.robot_steps_per_round, cfg.learner_history, cfg.warm_start) == (100_000, "last", True)
        assert cfg.ppo == {"lr_actor": 1e-3, "gamma": 0.9}
        assert cfg.arena_overrides == {"episode_steps": 500}
        node.destroy_node()

        node = Probe(parameter_overrides=[Parameter("rounds", value=0)])
        node.task, node.mode = "navigation", "continuous"
        node.config_options = node._config_options()
        with pytest.raises(ValueError, match=r"IRLConfig\.rounds must be >= 1"):
            node._config({})
        node.destroy_node()
        node = Probe(parameter_overrides=[Parameter("ppo", value=["lr_actr=1"])])
        with pytest.raises(ValueError, match=r"parameter 'ppo': ppo: unknown key 'lr_actr'"):
            node._config_options()
        node.destroy_node()
    finally:
        rclpy.shutdown()


@pytest.mark.parametrize("changes,match", [
    ({"lr": -1.0}, r"IRLConfig\.reward_train: RewardTrainConfig\.lr must be > 0"),
    ({"lr": "fast"}, r"IRLConfig\.reward_train\['lr'\] must be of type float"),
    ({"epochs": 2.5}, r"IRLConfig\.reward_train\['epochs'\] must be of type int"),
])
def test_reward_train_changes_are_checked(changes, match):
    with pytest.raises(ValueError, match=match):
        IRLConfig.make(reward_train=changes)
    with pytest.raises(ValueError, match=match):
        IRLConfig.from_dict({"recipe": {"reward_train": changes}})
