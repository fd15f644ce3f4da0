"""swarm-irl CLI and loop configuration: clear errors, presets, summary table."""
import pytest

from irl_trainer import cli
from irl_trainer.loop import IRLConfig, make_ppo_config, standardisation
from irl_trainer.reward_net import init_reward_net


def test_reproduce_names_missing_shipped_bags(tmp_path, capsys):
    code = cli.main(["reproduce", "--demos", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert str(tmp_path / "nowhere" / "searching_expert") in err
    assert str(tmp_path / "nowhere" / "navigation_expert") in err


def test_train_names_missing_expert_bag(tmp_path, capsys):
    code = cli.main(["train", "--task", "navigation", "--mode", "continuous", "--expert",
                     str(tmp_path / "missing_bag"), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 2
    assert "missing_bag" in capsys.readouterr().err


def test_train_rejects_unknown_task():
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["train", "--task", "foraging", "--mode", "segmented",
                                       "--expert", "x", "--out", "y"])


@pytest.mark.parametrize("field,value,match", [("task", "foraging", "task"),
                                               ("mode", "binned", "mode"),
                                               ("rounds", 0, "rounds"),
                                               ("reward_std", -1.0, "reward_std"),
                                               ("learner_history", "some", "learner_history")])
def test_irl_config_validation(field, value, match):
    with pytest.raises(ValueError, match=match):
        IRLConfig(**{field: value})


def test_ppo_config_of_a_round_and_unknown_override():
    cfg = IRLConfig(robot_steps_per_round=50_000, ppo_epochs=7, ppo={"lr_actor": 1e-3}, seed=4)
    ppo = make_ppo_config(cfg, 2)
    assert (ppo.total_robot_steps, ppo.epochs, ppo.lr_actor, ppo.seed) == (50_000, 7, 1e-3, 2004)
    with pytest.raises(ValueError, match="no_such_field"):
        IRLConfig(ppo={"no_such_field": 1})


def test_budgets_and_recipes_are_valid_configs():
    from irl_trainer.algorithm.config import BUDGETS, RECIPES
    for task, mode in cli.ALL_SETTINGS:
        for budget in BUDGETS:
            for recipe in RECIPES:
                IRLConfig.make(task=task, mode=mode, budget=budget, recipe=recipe)
    assert (BUDGETS["paper"].rounds, BUDGETS["paper"].robot_steps_per_round) == (3, 250_000)
    quick = BUDGETS["quick"]
    assert (quick.rounds, quick.robot_steps_per_round, quick.ppo_epochs, quick.ppo,
            quick.collect_episodes, quick.eval_episodes) == (3, 100_000, 20, {"lr_actor": 1e-3}, 4, 4)


def test_standardisation_gives_target_std():
    import numpy as np
    rng = np.random.default_rng(0)
    e, t = rng.uniform(size=(500, 5)).astype(np.float32), rng.uniform(size=(800, 5)).astype(np.float32)
    net = init_reward_net(1)
    offset, scale = standardisation(net, e, t, 0.1)
    r = scale * (net.reward(np.concatenate([e, t[:500]])) - offset)
    assert abs(r.mean()) < 0.02 and r.std() == pytest.approx(0.1, rel=0.1)


def test_summary_table_lists_each_setting():
    rows = [{"task": "searching", "mode": "segmented", "task_metric": "boxes_collected",
             "expert": 9.5, "policy": 9.0, "omega0_policy": 0.0, "task_metric_ratio": 0.947,
             "true_return_ratio": None, "pearson": 0.5, "spearman": 0.4, "epic": 0.3,
             "discriminator_accuracy": 0.6, "wall_s": 12.0}]
    table = cli.summary_table(rows)
    assert "searching" in table and "0.947" in table and "EPIC" in table
