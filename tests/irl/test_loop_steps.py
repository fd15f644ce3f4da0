"""The loop's public steps on plain arrays: trimming at completion, round selection,
learner rows, the PPO reward (R or its potential-shaped form) and the absorbing state after completion."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.tasks import get_task
from irl_trainer.irl.completion import (completion_step, episode_completion_steps,
                                        trim_at_completion, trimmed_fraction)
from irl_trainer.irl.reward_env import LearnedRewardEnv, ppo_reward, still_rows
from irl_trainer.irl.selection import select_round, state_match_distance
from irl_trainer.data.types import Trajectory
from irl_trainer.loop import (IRLConfig, PPOReward, learner_training_rows, potential_shaped,
                              standardisation, training_rows)
from irl_trainer.reward_net import init_reward_net


def _seq(flags, episode=0, robot=0, num_boxes=3, value=0.5):
    flags = np.asarray(flags, dtype=bool)
    norm = np.full((len(flags), 2), value) + np.arange(len(flags))[:, None] * 0.01
    obs = np.zeros((len(flags), 8))
    obs[:, 0], obs[:, 7] = norm[:, 0], norm[:, 1]            # searching: norm = (b0, b7)
    return Trajectory.from_observations("searching", obs, flags, robot=robot, episode=episode,
                                        num_boxes=num_boxes)


def test_completion_step_counts_finds_over_robots():
    assert completion_step(np.array([0, 1, 0, 2, 1]), 3) == 3
    assert completion_step(np.array([[0, 1, 0, 0], [0, 0, 1, 1]]), 3) == 3
    assert completion_step(np.array([0, 1, 0]), 3) is None
    assert completion_step(np.array([0, 1, 0]), 0) is None          # no boxes: never complete


def test_trim_cuts_every_robot_of_a_completed_episode_after_the_last_find():
    a = _seq([0, 1, 0, 0, 1, 0, 0, 0], robot=0)
    b = _seq([0, 0, 1, 0, 0, 0, 0, 0], robot=1)
    c = _seq([0, 1, 0, 0, 0, 0, 0, 0], episode=1)                    # not completed
    steps = episode_completion_steps([a, b, c])
    assert steps == {0: 4, 1: None}
    out = trim_at_completion([a, b, c])
    assert [len(s.norm) for s in out] == [5, 5, 8]
    assert out[0].flags[-1] and out[0].flags.sum() == 2              # the last find is kept
    np.testing.assert_array_equal(out[1].norm, b.norm[:5])
    assert trimmed_fraction([a, b, c], out) == pytest.approx(1 - (4 + 4 + 7) / 21)
    rows = training_rows([a, b, c], "continuous", trim=True)
    assert rows.shape == (15, 5)
    assert training_rows([a, b, c], "continuous", trim=False).shape == (21, 5)


def test_trim_leaves_boxless_sequences_alone():
    s = _seq([0, 1, 1, 1, 1], num_boxes=0)
    assert trim_at_completion([s])[0] is s


def test_state_match_prefers_the_expert_like_round():
    rng = np.random.default_rng(0)
    expert = np.column_stack([rng.uniform(0.2, 0.6, (500, 4)), rng.random(500) < 0.02])
    far = np.column_stack([rng.uniform(0.0, 0.1, (500, 4)), np.zeros(500)])
    close = expert.copy()
    d = state_match_distance(expert, close)
    assert d["distance"] == pytest.approx(0.0) and d["flag_rate"] == pytest.approx(d["expert_flag_rate"])
    sel = select_round(expert, [far, close, far], "state_match")
    assert sel["selected"] == 1 and len(sel["distances"]) == 3
    assert select_round(expert, [far, close, far], "last")["selected"] == 2
    with pytest.raises(ValueError):
        select_round(expert, [far], "best")


def test_learner_training_rows_history_and_random():
    h = [np.zeros((3, 5), np.float32), np.ones((2, 5), np.float32)]
    rnd = np.full((4, 5), 0.5, np.float32)
    assert len(learner_training_rows(h, rnd, "all", True)) == 9
    assert len(learner_training_rows(h, rnd, "last", True)) == 6
    assert len(learner_training_rows(h, rnd, "last", False)) == 2


def test_ppo_reward_is_the_rescaled_logit_and_standardised_on_the_mix():
    net = init_reward_net(0)
    rng = np.random.default_rng(1)
    x = rng.random((64, 5)).astype(np.float32)
    raw = net.reward(x).astype(np.float64)
    np.testing.assert_allclose(ppo_reward(net, x, 2.0, 0.5), 2.0 * (raw - 0.5), rtol=1e-5)
    still = still_rows(x)
    np.testing.assert_array_equal(still[:, 1], x[:, 0])
    assert np.all(still[:, 4] == 0)
    # R itself: offset = the mix's mean, scale -> the target std
    off, scale = standardisation(net, x, x[::-1], 0.1)
    assert off == pytest.approx(float(raw.mean()), rel=1e-5)
    assert np.std(ppo_reward(net, x, scale, off)) == pytest.approx(0.1, rel=1e-3)
    # the shaped reward: offset 0 (a constant would break the telescoping), std -> the target
    off, scale = standardisation(net, x, x[::-1], 0.1, potential=True, gamma=0.9)
    shaped = ppo_reward(net, x, scale, off, True, 0.9)
    assert off == 0.0 and np.std(shaped) == pytest.approx(0.1, rel=1e-3)
    assert not np.allclose(shaped, ppo_reward(net, x, scale, off))


def test_potential_shaping_in_each_recipe_and_paper_config():
    assert potential_shaped(IRLConfig(task="searching"), 10)
    assert not potential_shaped(IRLConfig(task="navigation", mode="continuous"), 0)
    assert not potential_shaped(IRLConfig.paper(task="searching"), 10)
    assert not potential_shaped(IRLConfig(task="searching", potential_reward=False), 10)
    paper = IRLConfig.paper(task="searching")
    assert (paper.select_round, paper.learner_history, paper.trim_at_completion,
            paper.random_negatives, paper.absorb_at_completion) == ("last", "last", False, False, False)
    assert (paper.omega0, paper.warm_start, paper.potential_reward) == ("random", False, False)
    assert (IRLConfig().omega0, IRLConfig().warm_start) == ("random_policy", True)


def test_the_reward_file_and_record_keep_their_ppo_keys():
    boxes = SimConfig(task="searching", num_robots=2, num_boxes=3)
    shaped, plain = (PPOReward.of(c, boxes) for c in (IRLConfig(task="searching"),
                                                        IRLConfig.paper(task="searching")))
    assert (shaped.potential, plain.potential) == (True, False)
    meta = shaped.file_metadata(0.0, 2.0)
    assert (meta["ppo_form"], meta["ppo_baseline"], meta["ppo_scale"]) == ("logit", "potential", 2.0)
    assert plain.file_metadata(0.3, 1.0)["ppo_baseline"] == "none"
    assert shaped.to_dict() == {"form": "logit", "baseline": "potential", "gamma": shaped.gamma,
                                "absorb": True, "num_boxes": 3, "potential_weight": 0.5}


class _ConstNet:
    def reward(self, feats):
        return np.full(len(feats), -1.0, dtype=np.float32)


def test_absorbing_after_completion_gives_zero_until_the_episode_ends():
    cfg = SimConfig(task="searching", num_robots=2, num_boxes=1, episode_steps=40)
    env = BatchedSwarmEnv(cfg, num_arenas=2, seed=3)
    wrapped = LearnedRewardEnv(env, _ConstNet(), "searching", "continuous", 1.0, 0.0,
                               absorb_at_completion=True)
    assert wrapped.num_boxes == 1
    obs = wrapped.reset()
    ctrl = get_task("searching").scripted_controller(cfg.goal_radius, seed=0)
    finds = np.zeros(2, int)
    absorbed = 0
    for _ in range(200):
        done_before = finds >= 1
        obs, r, flags, dones, _ = wrapped.step(ctrl(obs))
        arena_r = r.reshape(2, 2)
        for a in range(2):
            expected = 0.0 if done_before[a] else -1.0
            np.testing.assert_allclose(arena_r[a], expected)
        absorbed += int(done_before.sum())
        finds += np.asarray(flags).reshape(2, 2).sum(axis=1)
        finds[np.asarray(dones).reshape(2, 2)[:, 0]] = 0
    assert absorbed > 0            # some arena completed and was absorbed before its end


def test_potential_shaping_pays_nothing_for_a_cycle_or_for_staying():
    net = init_reward_net(3)
    states = np.array([[0.1, 0.1], [0.3, 0.1], [0.5, 0.7], [0.3, 0.9], [0.1, 0.1]], np.float32)
    rows = np.column_stack([states[:-1, 0], states[1:, 0], states[:-1, 1], states[1:, 1],
                            np.zeros(len(states) - 1)]).astype(np.float32)
    r = ppo_reward(net, rows, 2.0, 0.0, True)
    assert abs(float(r.sum())) < 1e-5                  # back where it started: nothing earned
    assert np.any(np.abs(r) > 1e-4)
    np.testing.assert_allclose(ppo_reward(net, still_rows(rows), 2.0, 0.0, True),
                               0.0, atol=1e-7)
    flagged = rows.copy()
    flagged[:, 4] = 1.0
    bonus = ppo_reward(net, flagged, 1.0, 0.0, True) - ppo_reward(net, rows, 1.0, 0.0, True)
    np.testing.assert_allclose(bonus, net.reward(flagged) - net.reward(rows), rtol=1e-4, atol=1e-5)


def test_warm_start_round_only_from_a_round_better_than_random():
    from irl_trainer.irl.selection import warm_start_round
    rng = np.random.default_rng(2)
    expert = np.column_stack([rng.uniform(0.2, 0.6, (400, 4)), rng.random(400) < 0.05])
    randomish = np.column_stack([rng.uniform(0.0, 0.4, (400, 4)), rng.random(400) < 0.01])
    dead = np.column_stack([np.zeros((400, 4)), np.zeros(400)])
    assert warm_start_round(expert, [], randomish) is None
    assert warm_start_round(expert, [dead], randomish) is None
    assert warm_start_round(expert, [dead, expert.copy(), dead], randomish) == 1
    assert warm_start_round(expert, [expert.copy(), dead], randomish, first=1) is None
    assert warm_start_round(expert, [dead, dead, expert.copy()], randomish, first=1) == 2
    with pytest.raises(ValueError, match="warm_start"):
        IRLConfig(warm_start="first")


def test_warm_start_source_per_setting():
    """The one rule both loops (offline and live) use to pick pi_k's initial weights."""
    from irl_trainer.loop import warm_start_source
    rng = np.random.default_rng(3)
    expert = np.column_stack([rng.uniform(0.2, 0.6, (400, 4)), rng.random(400) < 0.05])
    randomish = np.column_stack([rng.uniform(0.0, 0.4, (400, 4)), rng.random(400) < 0.01])
    dead = np.column_stack([np.zeros((400, 4)), np.zeros(400)])
    rows = [dead, expert.copy(), dead]
    assert warm_start_source(IRLConfig(warm_start=False), 3, expert, rows, randomish) is None
    assert warm_start_source(IRLConfig(warm_start=True), 0, expert, [], randomish) is None
    assert warm_start_source(IRLConfig(warm_start=True), 3, expert, rows, randomish) == 1
    # with the paper's random omega_0, pi_0 learned a random reward: never a starting point
    paper_omega0 = IRLConfig(warm_start=True, omega0="random")
    assert warm_start_source(paper_omega0, 1, expert, [expert.copy()], randomish) is None


def test_initial_reward_net_random_or_trained_on_random_policy_states():
    from irl_trainer.loop import initial_reward_net
    rng = np.random.default_rng(4)
    expert = rng.uniform(0.5, 1.0, (300, 5)).astype(np.float32)
    rnd = rng.uniform(0.0, 0.5, (300, 5)).astype(np.float32)
    net, info = initial_reward_net(IRLConfig(omega0="random", seed=3), expert, rnd)
    assert info is None
    np.testing.assert_allclose(net.reward(expert), init_reward_net(3).reward(expert))
    net, info = initial_reward_net(IRLConfig(seed=3), expert, rnd)
    assert info["holdout_accuracy"] > 0.7 and net.reward(expert).mean() > net.reward(rnd).mean()
