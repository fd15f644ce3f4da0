"""swarm-sim-demo: JSON metrics and output files; the scripted controllers do their tasks."""
from __future__ import annotations

import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.demo import main, run_episode
from epuck_sim.tasks import RandomController, get_task


def test_demo_writes_png_gif_and_prints_metrics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["--task", "navigation", "--robots", "3", "--steps", "40", "--seed", "2", "--every", "10",
               "--width", "300", "--out", str(tmp_path)])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["metrics"]["task"] == "navigation" and report["metrics"]["steps"] == 40
    assert Path(report["files"]["png"]).is_file()
    gif = Path(report["files"]["gif"])
    assert iio.imread(gif, index=None).shape[0] == int(report["files"]["gif_frames"]) == 5


def test_demo_rejects_bad_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--robots", "0", "--out", str(tmp_path)]) == 2
    assert "num_robots" in capsys.readouterr().err
    assert main(["--every", "0", "--out", str(tmp_path), "--no-png", "--no-gif"]) == 2
    assert main(["--width", "50", "--out", str(tmp_path)]) == 2
    assert "--width" in capsys.readouterr().err


def test_goal_seeking_brings_most_robots_into_p() -> None:
    cfg = SimConfig(task="navigation", num_robots=5, episode_steps=400)
    metrics = run_episode(cfg, get_task("navigation").scripted_controller(cfg.goal_radius), seed=0)
    assert metrics["fraction_in_goal_at_end"] >= 0.6


def test_phototaxis_beats_random_driving() -> None:
    cfg = SimConfig(task="searching", num_robots=5, episode_steps=300)
    photo = run_episode(cfg, get_task("searching").scripted_controller(seed=0), seed=4)
    rand = run_episode(cfg, RandomController(seed=0), seed=4)
    assert photo["boxes_collected"] > rand["boxes_collected"]


def test_goal_seeking_turns_towards_p() -> None:
    # theta > 0: P is on the robot's right, so the right wheel must be slower (turn right).
    wheels = get_task("navigation").scripted_controller(0.25)(np.array([[1.0, 0.5], [1.0, -0.5]]))
    assert wheels[0, 1] < wheels[0, 0] and wheels[1, 1] > wheels[1, 0]


def test_demo_drives_robots_with_a_saved_actor(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import policy_node.actor as actor_mod          # our own package: a missing module must fail, not skip
    import policy_node.ppo.networks as networks
    import torch

    torch.manual_seed(0)
    path = tmp_path / "actor.safetensors"
    actor_mod.ActorPolicy(networks.Actor(2), task="navigation").save(path)
    rc = main(["--task", "navigation", "--steps", "20", "--actor", str(path), "--no-png", "--no-gif",
               "--out", str(tmp_path)])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["controller"] == "actor" and report["metrics"]["steps"] == 20
    # The same actor cannot drive the searching task (8 inputs): a clear error, exit code 2.
    assert main(["--task", "searching", "--actor", str(path), "--out", str(tmp_path)]) == 2
    assert "takes 2 inputs" in capsys.readouterr().err
