"""Arena (the world a description describes), the optional description fields, Trajectory."""
import json

import numpy as np
import pytest

from epuck_sim import ros_contract as rc
from epuck_sim.config import SimConfig
from irl_trainer.data import Arena, Trajectory

LIGHT = {"intensity": 0.05, "softening": 0.02, "noise": 0.01, "find_threshold": 0.7,
         "find_radius": 0.12, "preset": "bright"}


def _desc(task="navigation", n=4, steps=500, goal=(-0.8, 0.3), boxes=(), **extra):
    return rc.build_description(task, rc.robot_names(n), [list(b) for b in boxes], goal, 0.2, 3, 0,
                                0.064, steps, software={"t": "1"}, **extra)


def test_arena_from_a_full_description_builds_that_simulator():
    arena = Arena.from_description(_desc(arena_size=2.5, light=LIGHT))
    assert arena.task == "navigation" and arena.robots == tuple(rc.robot_names(4))
    assert arena.goal_center == (-0.8, 0.3) and arena.goal_radius == 0.2
    assert arena.episode_steps == 500 and arena.num_boxes == 0 and arena.arena_size == 2.5
    assert dict(arena.light) == LIGHT and arena.defaulted == ()
    cfg = arena.sim_config()
    assert isinstance(cfg, SimConfig)
    assert (cfg.task, cfg.num_robots, cfg.goal_center, cfg.goal_radius, cfg.episode_steps,
            cfg.arena_size) == ("navigation", 4, (-0.8, 0.3), 0.2, 500, 2.5)
    assert (cfg.light_intensity, cfg.light_softening, cfg.light_noise, cfg.find_threshold,
            cfg.find_radius) == (0.05, 0.02, 0.01, 0.7, 0.12)
    assert arena.sim_config(episode_steps=100, physics_substeps=4).episode_steps == 100
    with pytest.raises(ValueError, match=r"unknown SimConfig field\(s\) \['episode_len'\]"):
        arena.sim_config(episode_len=3)
    assert Arena.from_dict(json.loads(json.dumps(arena.to_dict()))) == arena


def test_missing_optional_fields_default_and_are_named():
    arena = Arena.from_description(_desc(task="searching", boxes=[(0.1, 0.2)] * 3))
    assert arena.num_boxes == 3
    default = SimConfig()
    assert arena.arena_size == default.arena_size and arena.light["noise"] == default.light_noise
    assert "preset" not in arena.light
    assert arena.defaulted == ("arena_size", "light.intensity", "light.softening", "light.noise",
                               "light.find_threshold", "light.find_radius")
    # our simulator's sim_config extra is read before the defaults
    cfg = SimConfig(light_noise=0.05, arena_size=2.8).to_dict()
    arena2 = Arena.from_description(_desc(task="searching", boxes=[(0.1, 0.2)], sim_config=cfg))
    assert arena2.light["noise"] == 0.05 and arena2.arena_size == 2.8 and arena2.defaulted == ()
    # a searching driver that does not describe its boxes gets the default count, named
    arena3 = Arena.from_description(_desc(task="searching"))
    assert arena3.num_boxes == default.num_boxes and "num_boxes" in arena3.defaulted


def test_differences_name_fields_not_layouts():
    a = Arena.from_description(_desc(boxes=()))
    assert a.differences(Arena.from_description(_desc(boxes=()) | {"seed": 9, "episode": 4})) == []
    b = Arena.from_description(_desc(goal=(1.0, 1.0), steps=800))
    assert a.differences(b) == ["goal_center", "episode_steps"]
    c = Arena.from_description(_desc(light=dict(LIGHT, noise=0.3), arena_size=3.0))
    assert a.differences(c) == ["light"]          # arena_size 3.0 equals the default


def test_slow_driver_gets_enough_substeps():
    d = rc.build_description("navigation", ["epuck_0"], [], (0.0, 0.5), 0.25, None, 0, 0.2, 50,
                             software={})
    cfg = Arena.from_description(d).sim_config()
    assert cfg.control_period == 0.2 and cfg.physics_substeps == 4


@pytest.mark.parametrize("field,value,match", [
    ("arena_size", 0.0, r"'arena_size' must be a finite number > 0"),
    ("arena_size", "3", r"'arena_size' has type str"),
    ("light", {"noise": float("nan")}, r"light.noise must be a finite number"),
    ("light", {"noise": True}, r"light.noise must be a finite number"),
    ("light", {"preset": 3}, r"light.preset must be a non-empty string"),
    ("light", {"nosie": 0.1}, r"'light' has unknown key\(s\) \['nosie'\]"),
    ("light", [0.1], r"'light' has type list"),
])
def test_optional_description_fields_are_checked(field, value, match):
    d = _desc()
    d[field] = value
    with pytest.raises(rc.ContractError, match=match):
        rc.validate_description(d)


def test_old_descriptions_without_the_new_fields_stay_valid():
    d = _desc()
    assert rc.ARENA_SIZE_KEY not in d and rc.LIGHT_KEY not in d
    assert rc.parse_description(rc.description_to_json(d)) == d


def test_trajectory_from_observations_matches_a_recorded_one():
    arena = Arena.from_description(_desc(task="searching", boxes=[(0.0, 0.0)] * 2))
    rng = np.random.default_rng(0)
    b = rng.random((6, 8))
    tr = Trajectory.from_observations("searching", b, np.zeros(6, bool), robot=2, episode=5,
                                      arena=arena)
    assert tr.robot_name == "epuck_2" and tr.num_boxes == 2 and len(tr) == 6
    np.testing.assert_array_equal(tr.observations, b)
    np.testing.assert_allclose(tr.brightness, b)
    np.testing.assert_allclose(tr.norm, b[:, [0, 7]])
    np.testing.assert_allclose(tr.raw_light, 4095 * (1 - b))
    np.testing.assert_array_equal(tr.stamps_ns, np.arange(6) * 64_000_000)
    recorded = Trajectory(task="searching", bag="x", robot_name="epuck_2", robot=2, episode=5,
                          episode_index=5, stamps_ns=tr.stamps_ns, raw_light=tr.raw_light,
                          poses=np.zeros((6, 3)), flags=tr.flags, complete=True, arena=arena)
    np.testing.assert_allclose(recorded.norm, tr.norm, atol=1e-12)
    nav = Trajectory.from_observations("navigation", np.array([[1.0, 0.5], [0.5, -3.0]]),
                                       [False, True])
    np.testing.assert_allclose(nav.norm, [[1 / 3, (0.5 + np.pi) / (2 * np.pi)],
                                          [1 / 6, (np.pi - 3.0) / (2 * np.pi)]])
    assert np.all(np.isnan(nav.raw_light)) and nav.cmd is None
    with pytest.raises(ValueError, match=r"Trajectory.obs has shape \(2, 3\)"):
        Trajectory.from_observations("navigation", np.zeros((2, 3)), [False, True])


def test_rollout_bags_describe_the_whole_arena(tmp_path):
    """write_rollout_bag publishes arena_size and light, so nothing is defaulted on reading."""
    from types import SimpleNamespace

    from irl_trainer.data import load_demonstrations, write_rollout_bag
    cfg = SimConfig(task="navigation", num_robots=2, episode_steps=6, arena_size=2.4,
                    goal_center=(-0.5, 0.4), light_noise=0.03)
    rng = np.random.default_rng(0)
    ep = SimpleNamespace(boxes=np.zeros((0, 2)), raw_light=rng.integers(0, 4096, (7, 2, 8)),
                         poses=rng.uniform(-1.1, 1.1, (7, 2, 3)), flags=np.zeros((7, 2), bool))
    demos = load_demonstrations([write_rollout_bag(tmp_path / "r", [ep], cfg, seed=1)])
    assert demos.arena == Arena.from_sim_config(cfg) and demos.arena.defaulted == ()
    rebuilt = demos.arena.sim_config()
    assert {k: v for k, v in rebuilt.to_dict().items() if k != "num_boxes"} == \
        {k: v for k, v in cfg.to_dict().items() if k != "num_boxes"}
