"""One PPO update on a fixed batch lowers the clipped surrogate loss (both noise schemes)."""
import math

import pytest
import torch

from policy_node.ppo.algorithm import (Batch, clipped_surrogate_loss, gaussian_log_prob, make_optimizer,
                                       policy_log_std, ppo_update)
from policy_node.ppo.config import PPOConfig
from policy_node.ppo.networks import Actor, Critic


def make_batch(actor, action_std, n=256, obs_dim=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(n, obs_dim, generator=g)
    with torch.no_grad():
        mean = actor(obs)
        log_std = policy_log_std(actor, action_std)
        actions = mean + torch.exp(log_std) * torch.randn(n, 2, generator=g)
        old_lp = gaussian_log_prob(actions, mean, log_std)
    advantages = torch.randn(n, generator=g)
    returns = torch.randn(n, generator=g)
    return Batch(obs, actions, old_lp, advantages, returns)


@pytest.mark.parametrize("noise", ["decay", "learned"])
def test_update_lowers_clipped_loss(noise):
    torch.manual_seed(0)
    cfg = PPOConfig(epochs=10, noise=noise, entropy_coef=0.0)
    actor = Actor(3, cfg.hidden, learned_std=noise == "learned", log_std_init=math.log(0.5))
    critic = Critic(3, cfg.hidden)
    std = 0.5 if noise == "decay" else None
    batch = make_batch(actor, std)
    norm_adv = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
    with torch.no_grad():
        before, ratio = clipped_surrogate_loss(actor, batch, norm_adv, cfg.clip, policy_log_std(actor, std))
        value_before = (critic(batch.obs) - batch.returns).pow(2).mean()
    torch.testing.assert_close(ratio, torch.ones_like(ratio))  # fresh batch: ratio 1, loss = -mean(adv)
    stats = ppo_update(actor, critic, make_optimizer(actor, critic, cfg), batch, cfg, std)
    with torch.no_grad():
        after, _ = clipped_surrogate_loss(actor, batch, norm_adv, cfg.clip, policy_log_std(actor, std))
        value_after = (critic(batch.obs) - batch.returns).pow(2).mean()
    assert float(after) < float(before) - 1e-3
    assert float(value_after) < float(value_before)
    assert stats["policy_loss"] == pytest.approx(float(after), abs=0.05)
    assert math.isfinite(stats["approx_kl"]) and 0.0 <= stats["clip_fraction"] <= 1.0


def test_gaussian_log_prob_matches_torch_distribution():
    mean, log_std = torch.tensor([[0.1, -0.3]]), torch.tensor([-0.5, 0.2])
    a = torch.tensor([[0.4, 0.0]])
    ref = torch.distributions.Normal(mean, torch.exp(log_std)).log_prob(a).sum(-1)
    torch.testing.assert_close(gaussian_log_prob(a, mean, log_std), ref)


def test_numpy_rollout_snapshot_matches_torch():
    import numpy as np

    from policy_node.ppo.fast_mlp import NumpyMLP
    torch.manual_seed(0)
    actor, critic = Actor(8), Critic(8)
    obs = np.random.default_rng(0).random((20, 8), dtype=np.float32)
    with torch.no_grad():
        np.testing.assert_allclose(NumpyMLP(actor.layers, True)(obs), actor(torch.from_numpy(obs)).numpy(), atol=1e-6)
        np.testing.assert_allclose(NumpyMLP(critic.layers, False)(obs)[:, 0], critic(torch.from_numpy(obs)).numpy(),
                                   atol=1e-6)


@pytest.mark.parametrize("noise", ["decay", "learned"])
def test_parallel_update_equals_sequential(noise):
    results = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the parallel path runs one torch thread per network: same rounding
    for parallel in (False, True):
        torch.manual_seed(0)
        cfg = PPOConfig(epochs=5, noise=noise, parallel_update=parallel)
        actor = Actor(3, cfg.hidden, learned_std=noise == "learned")
        critic = Critic(3, cfg.hidden)
        batch = make_batch(actor, 0.5 if noise == "decay" else None)
        stats = ppo_update(actor, critic, make_optimizer(actor, critic, cfg), batch, cfg,
                           0.5 if noise == "decay" else None)
        results.append((stats, [p.detach().clone() for p in (*actor.parameters(), *critic.parameters())]))
    torch.set_num_threads(threads)
    (s0, p0), (s1, p1) = results
    assert s0 == s1
    for a, b in zip(p0, p1):
        assert torch.equal(a, b)


def _update_with_entropy(noise, entropy_coef):
    torch.manual_seed(0)
    cfg = PPOConfig(epochs=5, noise=noise, entropy_coef=entropy_coef)
    actor = Actor(3, cfg.hidden, learned_std=noise == "learned", log_std_init=math.log(0.5))
    critic = Critic(3, cfg.hidden)
    std = 0.5 if noise == "decay" else None
    stats = ppo_update(actor, critic, make_optimizer(actor, critic, cfg), make_batch(actor, std), cfg, std)
    return actor.state_dict(), stats


def test_entropy_coef_acts_only_on_a_learned_std():
    # decay: the std is the schedule's, its entropy a constant of the update: no effect at all
    (a0, s0), (a1, s1) = _update_with_entropy("decay", 0.0), _update_with_entropy("decay", 0.5)
    assert all(torch.equal(a0[k], a1[k]) for k in a0) and s0["entropy"] == s1["entropy"]
    # learned: the bonus pushes the log-std up
    (l0, _), (l1, _) = _update_with_entropy("learned", 0.0), _update_with_entropy("learned", 0.5)
    assert (l1["log_std"] > l0["log_std"]).all()


def test_value_coef_is_gone():
    # it was no knob (the critic's own Adam cancels a constant loss scale); the flag is refused
    assert "value_coef" not in PPOConfig().to_dict()
    with pytest.raises(ValueError, match="value_coef"):
        PPOConfig.from_dict({"value_coef": 0.5})
