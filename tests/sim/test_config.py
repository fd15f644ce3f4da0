"""SimConfig validation: bad configurations fail at construction, naming the field."""
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.world import SwarmWorld


def test_defaults_are_the_design_values():
    cfg = SimConfig()
    assert (cfg.task, cfg.num_robots, cfg.num_boxes) == ("searching", 5, 10)
    assert cfg.goal_center == (1.0, 1.0) and cfg.goal_radius == 0.25
    assert cfg.control_period == 0.064 and cfg.episode_steps == 800
    assert cfg.obs_dim == 8 and SimConfig(task="navigation").obs_dim == 2
    assert SimConfig(task="navigation").effective_num_boxes == 0


@pytest.mark.parametrize("changes, field", [
    ({"num_robots": 0}, "num_robots"),
    ({"num_robots": -3}, "num_robots"),
    ({"num_robots": 2.5}, "num_robots"),
    ({"num_robots": True}, "num_robots"),
    ({"num_boxes": 0}, "num_boxes"),
    ({"num_robots": 400, "num_boxes": 400}, "num_robots"),
    ({"num_boxes": 2000}, "num_boxes"),
    ({"goal_center": (1.4, 0.0)}, "goal_center"),
    ({"goal_center": (0.0, -5.0)}, "goal_center"),
    ({"goal_center": (1.0,)}, "goal_center"),
    ({"goal_center": "far"}, "goal_center"),
    ({"goal_radius": -0.1}, "goal_radius"),
    ({"control_period": -0.064}, "control_period"),
    ({"control_period": 0.0}, "control_period"),
    ({"control_period": float("nan")}, "control_period"),
    ({"episode_steps": 0}, "episode_steps"),
    ({"physics_substeps": 0}, "physics_substeps"),
    ({"physics_substeps": 1, "control_period": 0.2}, "physics_substeps"),
    ({"collision_slop": 0.1}, "collision_slop"),
    ({"task": "flocking"}, "task"),
    ({"find_threshold": 1.5}, "find_threshold"),
    ({"light_intensity": 0.0}, "light_intensity"),
    ({"light_noise": -0.01}, "light_noise"),
    ({"box_size": 0.0}, "box_size"),
])
def test_bad_config_names_the_field(changes, field):
    with pytest.raises(ValueError, match=field):
        SimConfig(**changes)


def test_message_states_the_rule_and_value():
    with pytest.raises(ValueError, match=r"SimConfig\.num_robots must be >= 1 \(got 0\)"):
        SimConfig(num_robots=0)


def test_dict_round_trip_and_unknown_keys():
    cfg = SimConfig(task="navigation", goal_center=[0.5, -0.5], num_robots=3)
    assert cfg.goal_center == (0.5, -0.5)
    assert SimConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown field"):
        SimConfig.from_dict({"num_robot": 3})
    with pytest.raises(ValueError, match="num_robots"):
        cfg.replace(num_robots=0)


def test_world_rejects_bad_arguments():
    with pytest.raises(ValueError, match="num_arenas"):
        SwarmWorld(SimConfig(), num_arenas=0)
    with pytest.raises(ValueError, match="seed"):
        SwarmWorld(SimConfig(), num_arenas=1, seed=-1)
    with pytest.raises(TypeError, match="cfg"):
        SwarmWorld({"task": "searching"}, num_arenas=1)


def test_dense_but_valid_layout_is_placed():
    cfg = SimConfig(num_robots=60, num_boxes=60)
    world = SwarmWorld(cfg, num_arenas=1, seed=3)
    assert world.poses.shape == (1, 60, 3) and world.boxes.shape == (1, 60, 2)
