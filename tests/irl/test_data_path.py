"""Simulated states written as a bag and read back give the same features and scores."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from irl_trainer.irl import adapters
from irl_trainer.irl.controllers import expert_controller
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.irl.sequences import features, task_scores


@pytest.mark.parametrize("task", ["searching", "navigation"])
def test_bag_round_trip_keeps_features(task, tmp_path):
    cfg = SimConfig(task=task, episode_steps=60)
    rollout, episodes = collect_episodes(adapters.make_world(cfg, 2, 9), expert_controller(task), seed=9)
    bag = adapters.write_states_bag(tmp_path / "bag", task, episodes, cfg, seed=9)
    from_bag = adapters.read_states_bags([bag], task)
    from_sim = adapters.rollout_to_sequences(task, rollout)
    assert len(from_bag) == len(from_sim) == 2 * cfg.num_robots
    for mode in ("continuous", "segmented"):
        np.testing.assert_allclose(features(from_bag, mode), features(from_sim, mode), atol=1e-6)
    assert task_scores(task, from_bag) == task_scores(task, from_sim)
