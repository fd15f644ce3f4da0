"""PPOConfig: Table 1 defaults, validation naming the field, every field a CLI flag."""
import argparse
import dataclasses

import pytest

from policy_node.ppo.config import PPOConfig, add_arguments, from_args


def test_table1_defaults():
    cfg = PPOConfig()
    assert cfg.total_robot_steps == 1_000_000
    assert cfg.epochs == 80 and cfg.clip == 0.2 and cfg.gamma == 0.99
    assert cfg.lr_actor == 3e-4 and cfg.lr_critic == 1e-3
    assert cfg.hidden == (128, 64, 32)
    assert cfg.robot_steps_per_update == 4 * 800


@pytest.mark.parametrize("field,value", [("epochs", 0), ("clip", -0.1), ("gamma", 1.5), ("noise", "pink"),
                                         ("hidden", ()), ("lr_actor", float("nan")), ("action_std_min", 0.9)])
def test_invalid_values_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PPOConfig(**{field: value})


def test_every_field_is_a_cli_flag():
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert from_args(parser.parse_args([])) == PPOConfig()
    cfg = from_args(parser.parse_args(["--epochs", "3", "--hidden", "16,8", "--no-normalize-advantages",
                                       "--noise", "learned", "--lr-critic", "0.01"]))
    assert (cfg.epochs, cfg.hidden, cfg.normalize_advantages, cfg.noise, cfg.lr_critic) == (3, (16, 8), False, "learned", 0.01)
    flags = {a.dest for a in parser._actions}
    assert {f.name for f in dataclasses.fields(PPOConfig)} <= flags


def test_dict_round_trip_and_unknown_keys():
    cfg = PPOConfig(epochs=5, hidden=(4, 4))
    assert PPOConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="bogus"):
        PPOConfig.from_dict({"bogus": 1})


def test_decay_schedule():
    cfg = PPOConfig(action_std_init=0.6, action_std_decay=0.05, action_std_min=0.1, action_std_decay_every=100)
    assert cfg.action_std(0) == 0.6 and cfg.action_std(99) == 0.6
    assert cfg.action_std(100) == pytest.approx(0.55)
    assert cfg.action_std(10_000) == 0.1
