"""PPO maths: rollout storage, GAE returns/advantages, Gaussian log-probs and the clipped update.

Read top to bottom like CleanRL: `RolloutBuffer` is filled by the training loop, then
`compute_gae` turns rewards into advantages and returns, then `ppo_update` runs K full-batch
epochs of the clipped surrogate objective on actor and critic together.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from .config import PPOConfig
from .mlp_grad import LOG_SQRT_2PI, ActorGrad, CriticGrad
from .networks import ACTION_DIM, Actor, Critic


class RolloutBuffer:
    """Preallocated (T, B) arrays for one rollout of B robots over T steps."""

    def __init__(self, steps: int, num_robots: int, obs_dim: int) -> None:
        self.steps, self.num_robots = steps, num_robots
        self.obs = np.zeros((steps, num_robots, obs_dim), np.float32)
        self.actions = np.zeros((steps, num_robots, ACTION_DIM), np.float32)
        self.log_probs = np.zeros((steps, num_robots), np.float32)
        self.rewards = np.zeros((steps, num_robots), np.float32)
        self.values = np.zeros((steps, num_robots), np.float32)
        # V of the state reached after step t: V(obs_{t+1}), or V(terminal obs) when an episode ended.
        self.next_values = np.zeros((steps, num_robots), np.float32)
        # Every episode end is a time limit (the tasks have no terminal state): a truncation.
        self.episode_ends = np.zeros((steps, num_robots), bool)


def compute_gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray,
                episode_ends: np.ndarray, gamma: float, lam: float,
                terminated: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimates and value targets for arrays of shape (T, B).

    `episode_ends[t]` cuts the advantage recursion after step t (any episode end, also a time
    limit); `terminated[t]` additionally drops the bootstrap V(s_{t+1}) (a true terminal state).
    Time-limit ends keep the bootstrap from `next_values`, the value of the terminal observation.
    The swarm tasks only have time limits, so `train` passes no `terminated`.
    """
    rewards = np.asarray(rewards, np.float64)
    values = np.asarray(values, np.float64)
    next_values = np.asarray(next_values, np.float64)
    ends = np.asarray(episode_ends, bool)
    term = np.zeros_like(ends) if terminated is None else np.asarray(terminated, bool)
    if not (rewards.shape == values.shape == next_values.shape == ends.shape == term.shape):
        raise ValueError("compute_gae: rewards, values, next_values, episode_ends and terminated "
                         f"must share one shape, got {[a.shape for a in (rewards, values, next_values, ends, term)]}")
    deltas = rewards + gamma * next_values * (~term) - values
    advantages = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1:], np.float64)
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = deltas[t] + gamma * lam * (~ends[t]) * running
        advantages[t] = running
    returns = advantages + values
    return advantages.astype(np.float32), returns.astype(np.float32)


def gaussian_log_prob(actions: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Log-density of a diagonal Gaussian, summed over the action dimensions -> (B,)."""
    z = (actions - mean) * torch.exp(-log_std)
    return (-0.5 * z.pow(2) - log_std - LOG_SQRT_2PI).sum(-1)


def gaussian_entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of the diagonal Gaussian (independent of the mean)."""
    return (0.5 + LOG_SQRT_2PI + log_std).sum(-1)


def policy_log_std(actor: Actor, action_std: float | None) -> torch.Tensor:
    """The actor's learned log-std, or the log of the scheduled fixed std."""
    if actor.log_std is not None:
        return actor.log_std
    if action_std is None:
        raise ValueError("policy_log_std: a fixed-std actor needs action_std")
    return torch.full((ACTION_DIM,), math.log(action_std))


@dataclass
class Batch:
    """Flat (n, ...) tensors of one rollout, constant during the K epochs."""

    obs: torch.Tensor
    actions: torch.Tensor
    old_log_probs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor

    @classmethod
    def from_buffer(cls, buf: RolloutBuffer, advantages: np.ndarray, returns: np.ndarray) -> "Batch":
        flat = lambda a: torch.from_numpy(np.ascontiguousarray(a.reshape(-1, *a.shape[2:])))
        return cls(flat(buf.obs), flat(buf.actions), flat(buf.log_probs), flat(advantages), flat(returns))


def clipped_surrogate_loss(actor: Actor, batch: Batch, advantages: torch.Tensor, clip: float,
                           log_std: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """PPO's clipped policy loss (to minimise) and the probability ratios."""
    log_probs = gaussian_log_prob(batch.actions, actor(batch.obs), log_std)
    ratio = torch.exp(log_probs - batch.old_log_probs)
    return clipped_surrogate(ratio, advantages, clip), ratio


def clipped_surrogate(ratio: torch.Tensor, advantages: torch.Tensor, clip: float) -> torch.Tensor:
    """-mean min(r A, clip(r, 1 - clip, 1 + clip) A): the policy loss given the probability ratios."""
    surrogate = torch.minimum(ratio * advantages, torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages)
    return -surrogate.mean()


class PPOOptimizer:
    """Adam for the actor and Adam for the critic, each with its own learning rate.

    The same update rule as one Adam with two parameter groups; two instances let the
    actor's and the critic's K epochs run on two cores at once (their losses share no
    parameters). `state_dict` / `load_state_dict` use one flat parameter index, actor first.
    `fused=True`: Adam's per-parameter maths in one kernel, fewer dispatches.
    """

    def __init__(self, actor: Actor, critic: Critic, cfg: PPOConfig) -> None:
        self.actor = torch.optim.Adam(actor.parameters(), lr=cfg.lr_actor, fused=True)
        self.critic = torch.optim.Adam(critic.parameters(), lr=cfg.lr_critic, fused=True)
        self.num_actor_params = len(list(actor.parameters()))

    def state_dict(self) -> dict:
        a, c = self.actor.state_dict(), self.critic.state_dict()
        state = {**a["state"], **{self.num_actor_params + i: st for i, st in c["state"].items()}}
        return {"state": state, "param_groups": a["param_groups"] + c["param_groups"]}

    def load_state_dict(self, state_dict: dict) -> None:
        n = self.num_actor_params
        state = state_dict["state"]
        self.actor.load_state_dict({"state": {i: st for i, st in state.items() if i < n},
                                    "param_groups": self.actor.state_dict()["param_groups"]})
        self.critic.load_state_dict({"state": {i - n: st for i, st in state.items() if i >= n},
                                     "param_groups": self.critic.state_dict()["param_groups"]})


def make_optimizer(actor: Actor, critic: Critic, cfg: PPOConfig) -> PPOOptimizer:
    """The optimizer pair of a run (lr_actor, lr_critic)."""
    return PPOOptimizer(actor, critic, cfg)


def actor_epochs(actor: Actor, optimizer: torch.optim.Optimizer, batch: Batch, advantages: torch.Tensor,
                 cfg: PPOConfig, fixed_log_std: torch.Tensor | None) -> dict[str, float]:
    """K epochs of the clipped surrogate (minus the entropy bonus) on the actor.

    cfg.manual_backward: the gradient comes from mlp_grad.ActorGrad (hand-written, chunked);
    otherwise from autograd on the same loss. Both leave it in the parameters' .grad.
    """
    log_std = actor.log_std if fixed_log_std is None else fixed_log_std
    manual = (ActorGrad(actor, batch.obs, batch.actions, batch.old_log_probs, advantages, cfg.clip,
                        cfg.entropy_coef, log_std) if cfg.manual_backward else None)
    first_loss = float("nan")
    for epoch in range(cfg.epochs):
        if manual is not None:
            manual()
            ratio = manual.ratio
        else:
            policy_loss, ratio = clipped_surrogate_loss(actor, batch, advantages, cfg.clip, log_std)
            optimizer.zero_grad(set_to_none=True)
            (policy_loss - cfg.entropy_coef * gaussian_entropy(log_std)).backward()
        if epoch == 0:
            first_loss = float(clipped_surrogate(ratio.detach(), advantages, cfg.clip))
        if epoch == cfg.epochs - 1:   # statistics of the last epoch, at the parameters before its step
            stats = policy_stats(ratio.detach(), advantages, log_std, cfg.clip)
        if cfg.max_grad_norm > 0:
            nn.utils.clip_grad_norm_(actor.parameters(), cfg.max_grad_norm)
        optimizer.step()
    return {"policy_loss_first": first_loss, **stats}


@torch.no_grad()
def policy_stats(ratio: torch.Tensor, advantages: torch.Tensor, log_std: torch.Tensor, clip: float) -> dict[str, float]:
    """Logged policy loss, entropy, approximate KL(old || new) and the fraction of clipped ratios."""
    return {"policy_loss": float(clipped_surrogate(ratio, advantages, clip)),
            "entropy": float(gaussian_entropy(log_std)),
            "approx_kl": float(((ratio - 1) - torch.log(ratio)).mean()),
            "clip_fraction": float(((ratio - 1).abs() > clip).float().mean())}


VALUE_LOSS_SCALE = 0.5
"""The critic minimises 0.5 * mean (V - R)^2 (gradient: the mean residual). A coefficient on this
loss would be no knob: the critic has its own Adam, which is invariant to a constant loss
scale (up to its eps), so its step size is lr_critic. 0.5 is the former value_coef default,
kept so that results stay bit-identical."""


def critic_epochs(critic: Critic, optimizer: torch.optim.Optimizer, batch: Batch, cfg: PPOConfig) -> dict[str, float]:
    """K epochs of value regression (0.5 * MSE to the returns) on the critic (gradient as in actor_epochs)."""
    manual = CriticGrad(critic, batch.obs, batch.returns, VALUE_LOSS_SCALE) if cfg.manual_backward else None
    for _ in range(cfg.epochs):
        if manual is not None:
            manual()
        else:
            value_loss = (critic(batch.obs) - batch.returns).pow(2).mean()
            optimizer.zero_grad(set_to_none=True)
            (VALUE_LOSS_SCALE * value_loss).backward()
        if cfg.max_grad_norm > 0:
            nn.utils.clip_grad_norm_(critic.parameters(), cfg.max_grad_norm)
        optimizer.step()
    if manual is not None:
        value_loss = manual.value_loss()   # of the last epoch, at the parameters before its step
    return {"value_loss": float(value_loss.detach())}


def ppo_update(actor: Actor, critic: Critic, optimizer: PPOOptimizer, batch: Batch,
               cfg: PPOConfig, action_std: float | None = None) -> dict[str, float]:
    """K full-batch epochs of loss = clipped surrogate + 0.5 * MSE - entropy_coef * entropy.

    Actor and critic share no parameters, so the gradient of that sum is the actor's part for
    the actor and the critic's part for the critic: the two K-epoch loops are independent and,
    with cfg.parallel_update, run at the same time on two threads (one torch thread each).
    """
    advantages = batch.advantages
    if cfg.normalize_advantages and advantages.numel() > 1:
        advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    fixed_log_std = None if actor.log_std is not None else policy_log_std(actor, action_std)
    if not cfg.parallel_update:
        stats = actor_epochs(actor, optimizer.actor, batch, advantages, cfg, fixed_log_std)
        return {**stats, **critic_epochs(critic, optimizer.critic, batch, cfg)}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with ThreadPoolExecutor(max_workers=1) as pool:
            critic_future = pool.submit(critic_epochs, critic, optimizer.critic, batch, cfg)
            stats = actor_epochs(actor, optimizer.actor, batch, advantages, cfg, fixed_log_std)
            return {**stats, **critic_future.result()}
    finally:
        torch.set_num_threads(threads)
