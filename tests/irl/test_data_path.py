"""Simulated states written as a bag and read back give the same features and scores."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.irl import adapters
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.irl.sequences import features, task_scores


@pytest.mark.parametrize("task", ["searching", "navigation"])
def test_bag_round_trip_keeps_features(task, tmp_path):
    cfg = SimConfig(task=task, episode_steps=60)
    rollout, episodes = collect_episodes(adapters.make_world(cfg, 2, 9), get_task(task).scripted_controller(), seed=9)
    bag = adapters.write_states_bag(tmp_path / "bag", task, episodes, cfg, seed=9)
    from_bag = adapters.read_states_bags([bag], task)
    from_sim = list(rollout.sequences)
    assert len(from_bag) == len(from_sim) == 2 * cfg.num_robots
    for mode in ("continuous", "segmented"):
        np.testing.assert_allclose(features(from_bag, mode), features(from_sim, mode), atol=1e-6)
    assert task_scores(task, from_bag) == task_scores(task, from_sim)


def test_expert_folder_of_bags_is_expanded_and_bad_paths_named(tmp_path):
    from irl_trainer.loop import expand_bags, load_expert
    cfg = SimConfig(task="navigation", episode_steps=10)
    for seed in (1, 2):
        _, eps = collect_episodes(adapters.make_world(cfg, 1, seed), get_task("navigation").scripted_controller(), seed=seed)
        adapters.write_states_bag(tmp_path / "demos" / f"seed_{seed}", "navigation", eps, cfg, seed=seed)
    bags = expand_bags([tmp_path / "demos"])
    assert [b.name for b in bags] == ["seed_1", "seed_2"]
    data = load_expert([tmp_path / "demos"], "navigation", "continuous")
    assert data.features.shape == (2 * cfg.num_robots * 10, 5)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="empty"):
        expand_bags([tmp_path / "empty"])
    with pytest.raises(FileNotFoundError, match="nope"):
        expand_bags([tmp_path / "nope"])
