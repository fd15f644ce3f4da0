"""Light presets: the default ("paper") calibration is unchanged, the "epuck_ambient" preset has
its documented values and behaviour, and the preset name travels through arena descriptions
(sim_node, rollout bags) so that Arena.sim_config rebuilds the same simulator from a bag."""
from __future__ import annotations

import numpy as np
import pytest

from epuck_sim import ros_contract as rc
from epuck_sim.config import (DEFAULT_LIGHT_PRESET, LIGHT_PRESETS, LightPreset, SimConfig,
                              light_preset_for_description)
from epuck_sim.light import LightModel, irradiance_to_brightness, raw_to_brightness
from epuck_sim.world import SwarmWorld

PAPER = {"light_intensity": 0.04, "light_softening": 0.01, "light_noise": 0.02, "find_threshold": 0.8,
         "find_radius": 0.15, "light_ambient": 0.0, "light_noise_raw": 0.0, "light_range": 0.0}
EPUCK_AMBIENT = {"light_intensity": 0.04, "light_softening": 0.01, "light_noise": 0.02,
                 "find_threshold": 0.9, "find_radius": 0.15, "light_ambient": 0.078,
                 "light_noise_raw": 20.0, "light_range": 0.3}


def _fields(cfg: SimConfig) -> dict[str, float]:
    return {k: getattr(cfg, k) for k in PAPER}


def _facing(distance: float, preset: str) -> float:
    """Noise-free brightness of LS0 with a box `distance` m straight ahead of it."""
    model = LightModel.from_config(SimConfig(light_preset=preset))
    pose = np.array([[[0.0, 0.0, np.deg2rad(17.0)]]])          # LS0 (-17 deg) faces +x
    box = np.array([[[0.034 + distance, 0.0]]])
    e = model.measure(pose, box, np.ones((1, 1), bool), None).irradiance[0, 0, 0]
    return float(irradiance_to_brightness(e))


def test_default_preset_is_paper_with_the_current_numbers():
    cfg = SimConfig()
    assert DEFAULT_LIGHT_PRESET == "paper" and cfg.light_preset == "paper"
    assert _fields(cfg) == PAPER and LIGHT_PRESETS["paper"].values() == PAPER
    assert cfg.described_light_preset is None
    # the world's light model is the old three-parameter model, reading for reading
    assert LightModel.from_config(cfg) == LightModel(0.04, 0.01, 0.02)
    rng = np.random.default_rng(3)
    poses = rng.uniform(-1.4, 1.4, (2, 5, 3))
    boxes = rng.uniform(-1.4, 1.4, (2, 10, 2))
    lit = rng.random((2, 10)) < 0.7
    a = LightModel.from_config(cfg).measure(poses, boxes, lit, np.random.default_rng(9))
    b = LightModel(0.04, 0.01, 0.02).measure(poses, boxes, lit, np.random.default_rng(9))
    np.testing.assert_array_equal(a.raw, b.raw)
    # darkness is exactly dark and a far box is seen, as before
    assert SwarmWorld(cfg.replace(num_boxes=1), seed=0).light.measure(
        poses, boxes[:, :0], lit[:, :0], np.random.default_rng(0)).raw.min() == 4095
    assert _facing(1.5, "paper") > 0.01


def test_epuck_ambient_values_and_overrides():
    cfg = SimConfig(light_preset="epuck_ambient")
    assert _fields(cfg) == EPUCK_AMBIENT and cfg.described_light_preset == "epuck_ambient"
    assert SimConfig.from_light_preset("epuck_ambient", num_robots=3).light_range == 0.3
    # described fields may be overridden; the others are fixed by the name
    assert SimConfig(light_preset="epuck_ambient", light_noise=0.0).light_noise == 0.0
    with pytest.raises(ValueError, match=r"SimConfig\.light_ambient=0\.5 differs from light preset 'epuck_ambient'"):
        SimConfig(light_preset="epuck_ambient", light_ambient=0.5)
    with pytest.raises(ValueError, match=r"light_preset must be one of \['epuck_ambient', 'paper'\] \(got 'disco'\)"):
        SimConfig(light_preset="disco")
    # switching presets with replace switches every light value, and back
    assert _fields(SimConfig().replace(light_preset="epuck_ambient")) == EPUCK_AMBIENT
    assert _fields(cfg.replace(light_preset="paper")) == PAPER
    assert cfg.replace(num_robots=2).light_preset == "epuck_ambient"
    # to_dict / from_dict round trip, and an old dict (no preset, no new fields) is the paper preset
    assert SimConfig.from_dict(cfg.to_dict()) == cfg
    old = {k: v for k, v in SimConfig().to_dict().items()
           if k not in ("light_preset", "light_ambient", "light_noise_raw", "light_range")}
    assert SimConfig.from_dict(old) == SimConfig()
    assert set(LightPreset.field_names()) == set(PAPER)


def test_epuck_ambient_sees_light_only_nearby():
    base = float(irradiance_to_brightness(0.078))
    sigma = 20.0 / 4095.0
    assert _facing(0.05, "epuck_ambient") > 0.9 > _facing(0.1, "epuck_ambient")   # find only up close
    assert _facing(0.3, "epuck_ambient") - base > 10 * sigma                     # seen nearby
    assert _facing(0.6, "epuck_ambient") - base < 0.5 * sigma                   # lost in the noise
    assert _facing(1.5, "epuck_ambient") - base < 1e-6
    # in darkness: the ambient baseline with ~20 counts of additive noise, never pinned at 4095
    model = LightModel.from_config(SimConfig(light_preset="epuck_ambient"))
    poses = np.zeros((50, 20, 3))
    raw = model.measure(poses, np.zeros((50, 0, 2)), np.zeros((50, 0), bool), np.random.default_rng(1)).raw
    b = raw_to_brightness(raw)
    assert abs(b.mean() - base) < 0.002 and 15.0 < raw.std() < 25.0 and raw.max() < 4095
    boxes = np.full((50, 1, 2), 1.2)
    raw_far = model.measure(poses, boxes, np.ones((50, 1), bool), np.random.default_rng(1)).raw
    assert abs(float(raw_far.mean()) - float(raw.mean())) < 2.0                 # a box 1.7 m away: nothing
    assert model.measure(poses, boxes, np.ones((50, 1), bool), None).raw.std() == 0.0   # noise-free


def test_unknown_description_preset_falls_back_with_a_warning(caplog):
    assert light_preset_for_description(None) == "paper"
    assert light_preset_for_description("epuck_ambient") == "epuck_ambient"
    with caplog.at_level("WARNING"):
        assert light_preset_for_description("bright") == "paper"
    assert "light preset 'bright' is not one of" in caplog.text


def test_rollout_bag_names_the_preset_and_rebuilds_it(tmp_path):
    from types import SimpleNamespace

    from irl_trainer.data import Arena, load_demonstrations, write_rollout_bag
    cfg = SimConfig(task="searching", num_robots=2, num_boxes=3, episode_steps=6,
                    light_preset="epuck_ambient")
    world = SwarmWorld(cfg, seed=2)
    raws, poses, flags = [world.raw_light[0].copy()], [world.poses[0].copy()], [world.flags[0].copy()]
    for _ in range(6):
        world.step(np.full((1, 2), 0.1), np.zeros((1, 2)))
        raws.append(world.raw_light[0].copy()); poses.append(world.poses[0].copy()); flags.append(world.flags[0].copy())
    ep = SimpleNamespace(boxes=world.boxes[0], raw_light=np.array(raws), poses=np.array(poses),
                         flags=np.array(flags))
    demos = load_demonstrations([write_rollout_bag(tmp_path / "r", [ep], cfg, seed=2)])
    assert demos.arena.light["preset"] == "epuck_ambient" and demos.arena.defaulted == ()
    assert demos.arena == Arena.from_sim_config(cfg)
    assert demos.arena.sim_config().to_dict() == cfg.to_dict()
    # the default preset is not named, exactly as descriptions were before presets existed
    paper = SimConfig(task="searching", num_robots=2, num_boxes=3, episode_steps=6)
    assert "preset" not in Arena.from_sim_config(paper).light
    assert Arena.from_sim_config(paper).sim_config().to_dict() == paper.to_dict()


def test_sim_node_description_names_the_preset():
    import rclpy
    from rclpy.parameter import Parameter

    from epuck_sim.sim_node import SimNode
    from irl_trainer.data import Arena
    rclpy.init()
    try:
        node = SimNode(parameter_overrides=[Parameter("num_robots", value=2),
                                            Parameter("light_preset", value="epuck_ambient")])
        try:
            desc = rc.parse_description(rc.description_to_json(node.description()))
            assert desc["light"]["preset"] == "epuck_ambient" and desc["light"]["find_threshold"] == 0.9
            assert desc["sim_config"]["light_range"] == 0.3
            assert node.world.light == LightModel.from_config(SimConfig(light_preset="epuck_ambient"))
            assert Arena.from_description(desc).sim_config() == node.cfg
        finally:
            node.destroy_node()
        node = SimNode(parameter_overrides=[Parameter("num_robots", value=2)])
        try:
            assert "preset" not in node.description()["light"]
        finally:
            node.destroy_node()
        with pytest.raises(ValueError, match=r"sim_node parameters: SimConfig\.light_preset must be one of"):
            SimNode(parameter_overrides=[Parameter("light_preset", value="disco")])
    finally:
        rclpy.shutdown()


def test_shipped_hard_expert_and_demos_use_the_preset():
    """recordings/experts/searching_hard meets its target on the preset (and is recorded as
    trained on it); its demonstration bags name the preset, so IRL rebuilds it from them."""
    import json
    from pathlib import Path

    from irl_trainer.data import load_demonstrations
    from policy_node.actor import load_actor
    from policy_node.evaluate import evaluate, main as eval_main
    root = Path(__file__).resolve().parents[2] / "recordings"
    expert = root / "experts" / "searching_hard"
    meta = json.loads((expert / "metadata.json").read_text())
    assert meta["sim_config"]["light_preset"] == "epuck_ambient" and meta["robot_steps"] >= 1_000_000
    assert json.loads((expert / "eval.json").read_text())["summary"]["boxes_collected"] >= 8.0
    cfg = SimConfig(light_preset="epuck_ambient")
    summary = evaluate(load_actor(expert), cfg, episodes=2, seed=777)["summary"]
    assert summary["boxes_collected"] >= 8.0
    assert eval_main([str(expert), "--light-preset", "disco", "--episodes", "1"]) == 2
    demos = load_demonstrations([root / "demos" / "searching_hard_expert" / "seed_0"])
    assert demos.arena.light["preset"] == "epuck_ambient" and demos.arena.defaulted == ()
    rebuilt = demos.arena.sim_config()
    assert rebuilt == cfg and len(demos.trajectories) == 5
