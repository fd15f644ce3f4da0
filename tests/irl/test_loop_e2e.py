"""A small end-to-end IRL-RL run through bags: the final policy beats the omega_0 policy."""
import json

import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from irl_trainer.irl import adapters
from irl_trainer.irl.rollouts import collect_episodes
from irl_trainer.algorithm.config import IRLConfig
from irl_trainer.algorithm.rounds import run_irl
from irl_trainer.reward_net import load_reward_net

EPISODE_STEPS = 800


@pytest.fixture(scope="module")
def nav_expert_bag(tmp_path_factory):
    cfg = SimConfig(task="navigation", episode_steps=EPISODE_STEPS)
    world = adapters.make_world(cfg, num_arenas=8, seed=321)
    _, episodes = collect_episodes(world, get_task("navigation").scripted_controller(), seed=321)
    return adapters.write_states_bag(tmp_path_factory.mktemp("demos") / "navigation_expert",
                                     "navigation", episodes, cfg, seed=321)


def test_small_irl_run_improves_on_omega0_policy(nav_expert_bag, tmp_path):
    # ~100 s on a loaded 2-core machine; the budget is about the least at which PPO learns
    # anything on a learned navigation reward (measured: pi_0 0.0 -> pi_1 0.25 in P).
    cfg = IRLConfig(task="navigation", mode="continuous", rounds=2, robot_steps_per_round=100_000,
                    ppo_epochs=20, ppo={"lr_actor": 1e-3},
                    collect_episodes=4, eval_episodes=4, coverage_per_source=1000,
                    epic_samples=64, seed=0)
    # Default options (omega_0 trained on expert vs random-policy states). Measured with the
    # paper's random omega_0 and fresh policies this budget now gives 0.0 -> 0.0 in P
    # (PPO's numerics changed since), with the defaults 0.0 -> 0.7.
    result = run_irl(cfg, [nav_expert_bag], tmp_path, progress=False)
    rounds = result["rounds"]
    assert [r["round"] for r in rounds] == [0, 1]
    metric = "fraction_in_goal_at_end"
    first, last = rounds[0]["policy_scores"][metric], rounds[-1]["policy_scores"][metric]
    assert last > first and last >= 0.1, (first, last)
    # the returned (selected) policy beats the omega_0 policy too
    assert result["final"]["policy"] > result["final"]["omega0_policy"]
    # the learned reward the final policy was trained on correlates with the true one
    assert rounds[-1]["reward_recovery"]["pearson"] > 0.5, rounds[-1]["reward_recovery"]
    # outputs: weights per round, policies, learner bags, metrics.json
    for k in (0, 1):
        load_reward_net(tmp_path / f"reward_round{k}.safetensors")
        assert (tmp_path / f"policy_round{k}" / "actor.safetensors").is_file()
        assert (tmp_path / "bags" / f"round{k}_learner" / "metadata.yaml").is_file()
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["final"]["task_metric_ratio"] == pytest.approx(rounds[-1]["task_metric_ratio"])
    for key in ("pearson", "spearman", "epic", "discriminator_accuracy", "true_return_ratio"):
        assert np.isfinite(saved["final"][key])
    sel = saved["round_selection"]
    assert sel["method"] == "state_match" and len(sel["distances"]) == 2
    assert saved["final"]["round"] == sel["selected"]
    assert saved["last_round"]["round"] == 1
    assert all("state_match" in r for r in rounds)
    match = saved["state_match"]["fresh_discriminator_holdout_accuracy"]
    assert len(match) == 2 and all(0.0 <= a <= 1.0 for a in match)
    assert set(saved["timing_s"]) >= {"ppo", "collection", "bag_io", "reward_training",
                                      "evaluation", "metrics"}
