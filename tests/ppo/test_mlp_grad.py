"""The hand-written chunked backward (mlp_grad.py) gives autograd's full-batch gradients and updates."""
import math

import pytest
import torch

from policy_node.ppo.algorithm import (VALUE_LOSS_SCALE, Batch, clipped_surrogate_loss, gaussian_entropy, gaussian_log_prob,
                                       make_optimizer, policy_log_std, ppo_update)
from policy_node.ppo.config import PPOConfig
from policy_node.ppo.mlp_grad import ActorGrad, CriticGrad
from policy_node.ppo.networks import Actor, Critic

N, OBS_DIM = 1000, 8   # 1000 rows: chunks of 800 + a ragged 200, and chunk sizes below


def make_setup(noise, seed=0):
    torch.manual_seed(seed)
    actor = Actor(OBS_DIM, learned_std=noise == "learned", log_std_init=math.log(0.5))
    critic = Critic(OBS_DIM)
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(N, OBS_DIM, generator=g)
    std = 0.5 if noise == "decay" else None
    with torch.no_grad():
        log_std = policy_log_std(actor, std)
        mean = actor(obs)
        actions = mean + torch.exp(log_std) * torch.randn(N, 2, generator=g)
        # old log-probs of a slightly different policy, so that some ratios fall outside the clip range
        old_lp = gaussian_log_prob(actions, mean, log_std) + 0.3 * torch.randn(N, generator=g)
    batch = Batch(obs, actions, old_lp, torch.randn(N, generator=g), torch.randn(N, generator=g))
    return actor, critic, batch, std


def grads(module):
    return torch.cat([p.grad.reshape(-1) for p in module.parameters()])


@pytest.mark.parametrize("chunk_rows", [800, 333, 5000])
@pytest.mark.parametrize("noise", ["decay", "learned"])
def test_actor_gradient_matches_autograd(noise, chunk_rows):
    actor, _, batch, std = make_setup(noise)
    cfg = PPOConfig(noise=noise)
    log_std = policy_log_std(actor, std)
    loss, ratio = clipped_surrogate_loss(actor, batch, batch.advantages, cfg.clip, log_std)
    (loss - cfg.entropy_coef * gaussian_entropy(log_std)).backward()
    reference = grads(actor).clone()
    clipped = ((ratio - 1).abs() > cfg.clip).float().mean()
    assert 0.1 < float(clipped) < 0.9      # both branches of the clipped objective are exercised

    manual = ActorGrad(actor, batch.obs, batch.actions, batch.old_log_probs, batch.advantages, cfg.clip,
                       cfg.entropy_coef, log_std, chunk_rows=chunk_rows)
    manual()
    torch.testing.assert_close(manual.ratio, ratio.detach(), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(grads(actor), reference, rtol=1e-4, atol=1e-6)
    manual()   # a second call starts from zero again
    torch.testing.assert_close(grads(actor), reference, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("chunk_rows", [800, 333])
def test_critic_gradient_matches_autograd(chunk_rows):
    _, critic, batch, _ = make_setup("decay")
    cfg = PPOConfig()
    value_loss = (critic(batch.obs) - batch.returns).pow(2).mean()
    (VALUE_LOSS_SCALE * value_loss).backward()
    reference = grads(critic).clone()
    manual = CriticGrad(critic, batch.obs, batch.returns, VALUE_LOSS_SCALE, chunk_rows=chunk_rows)
    manual()
    torch.testing.assert_close(grads(critic), reference, rtol=1e-4, atol=1e-6)
    torch.testing.assert_close(manual.value_loss(), value_loss.detach())


@pytest.mark.parametrize("max_grad_norm", [0.0, 0.05])   # 0.05 is below both gradient norms (~0.3, ~0.1)
@pytest.mark.parametrize("noise", ["decay", "learned"])
def test_update_matches_autograd_update(noise, max_grad_norm):
    """A whole update (K epochs, fused Adam, optional norm clipping): same parameters and statistics."""
    results = []
    for manual in (False, True):
        actor, critic, batch, std = make_setup(noise)
        cfg = PPOConfig(epochs=8, noise=noise, manual_backward=manual, max_grad_norm=max_grad_norm)
        stats = ppo_update(actor, critic, make_optimizer(actor, critic, cfg), batch, cfg, std)
        results.append((stats, [p.detach().clone() for p in (*actor.parameters(), *critic.parameters())]))
    (s_ref, p_ref), (s_new, p_new) = results
    assert s_new.keys() == s_ref.keys()
    for key in s_ref:
        assert s_new[key] == pytest.approx(s_ref[key], rel=1e-4, abs=1e-6), key
    for a, b in zip(p_new, p_ref):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=2e-6)
