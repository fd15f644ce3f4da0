"""Behaviour cloning: the PPO actor's network fitted to the expert's (observation, action) pairs.

The baseline every imitation method is measured against: no reward, no simulator, just
supervised learning of the demonstrated commands. The policy is the same
``policy_node.ppo.networks.Actor`` PPO trains (input-128-64-32-2, tanh, mean in [-1, 1]),
so it is saved as an ``actor.safetensors`` that ``policy_node``, ``swarm-eval`` and the
transfer evaluation run unchanged.

Loss: mean squared error between the actor's mean and the demonstrated wheel commands,
i.e. the maximum-likelihood fit of a Gaussian policy with a fixed, state-independent std.
That std (the residual RMS on the training pairs, at least ``min_action_std``) is stored as
the actor's ``action_std`` for sampled actions. Adam, shuffled minibatches; whole
trajectories are held out (``holdout_fraction``) so the held-out error is not flattered by
neighbouring steps of the same trajectory. Data: ``irl_trainer.data.transitions``.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from policy_node.actor import ActorPolicy
from policy_node.ppo.networks import Actor

from ..data.transitions import Transitions
from ..reward_net import torch_threads


@dataclass(frozen=True)
class BCConfig:
    """Hyperparameters of behaviour cloning."""

    epochs: int = 30                  # passes over the training pairs (capped by max_steps)
    max_steps: int = 6000             # optimiser steps at most
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 0.0
    holdout_fraction: float = 0.1     # share of trajectories held out for the reported error
    hidden: tuple[int, ...] = (128, 64, 32)   # the PPO actor's (Table 1)
    min_action_std: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("epochs", "max_steps", "batch_size"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"BCConfig.{name} must be >= 1, got {getattr(self, name)!r}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise ValueError(f"BCConfig.lr must be a finite number > 0, got {self.lr!r}")
        if not 0.0 <= self.holdout_fraction < 1.0:
            raise ValueError(f"BCConfig.holdout_fraction must be in [0, 1), got {self.holdout_fraction!r}")
        if not (self.min_action_std > 0):
            raise ValueError(f"BCConfig.min_action_std must be > 0, got {self.min_action_std!r}")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "hidden": list(self.hidden)}


def split_by_trajectory(data: Transitions, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Row indices (train, holdout): a seeded `fraction` of the trajectories held out whole
    (none when fewer than 2 trajectories)."""
    ids = np.unique(data.trajectory)
    n_hold = int(round(fraction * len(ids))) if len(ids) >= 2 else 0
    n_hold = min(n_hold, len(ids) - 1)
    held = np.random.default_rng(seed).choice(ids, size=n_hold, replace=False) if n_hold else []
    mask = np.isin(data.trajectory, held)
    return np.nonzero(~mask)[0], np.nonzero(mask)[0]


def train_bc(data: Transitions, cfg: BCConfig = BCConfig(), task: str | None = None,
             log: Any = None) -> tuple[ActorPolicy, dict[str, Any]]:
    """Fit an Actor to data; returns the policy (task recorded in it) and a training account:
    pairs used, MSE on training and held-out pairs at the start and end, steps, seconds."""
    if len(data) == 0:
        raise ValueError("train_bc: no (observation, action) pairs")
    obs = np.asarray(data.obs, dtype=np.float32)
    acts = np.asarray(data.acts, dtype=np.float32)
    if not (np.isfinite(obs).all() and np.isfinite(acts).all()):
        raise ValueError("train_bc: observations and actions must be finite")
    if np.abs(acts).max() > 1.0 + 1e-6:
        raise ValueError("train_bc: actions must be wheel commands in [-1, 1] "
                         f"(max |action| {float(np.abs(acts).max()):.3f})")
    train_idx, hold_idx = split_by_trajectory(data, cfg.holdout_fraction, cfg.seed)
    t0 = time.perf_counter()
    with torch_threads(1):
        torch.manual_seed(cfg.seed)
        actor = Actor(data.obs_dim, cfg.hidden)
        opt = torch.optim.Adam(actor.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        x = torch.from_numpy(obs)
        y = torch.from_numpy(acts)

        def mse(idx: np.ndarray) -> float | None:
            if len(idx) == 0:
                return None
            with torch.no_grad():
                return float(((actor(x[idx]) - y[idx]) ** 2).mean())

        start = {"train": mse(train_idx), "holdout": mse(hold_idx)}
        rng = np.random.default_rng(cfg.seed)
        steps = 0
        for epoch in range(cfg.epochs):
            order = rng.permutation(train_idx)
            for lo in range(0, len(order), cfg.batch_size):
                batch = torch.from_numpy(order[lo:lo + cfg.batch_size])
                loss = ((actor(x[batch]) - y[batch]) ** 2).mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                steps += 1
                if steps >= cfg.max_steps:
                    break
            if steps >= cfg.max_steps:
                break
        end = {"train": mse(train_idx), "holdout": mse(hold_idx)}
        with torch.no_grad():
            resid = (actor(x[train_idx]) - y[train_idx]).numpy()
    std = max(float(np.sqrt(np.mean(resid ** 2))), cfg.min_action_std)
    policy = ActorPolicy(actor, action_std=std, task=task or data.task)
    info = {"pairs": int(len(data)), "train_pairs": int(len(train_idx)),
            "holdout_pairs": int(len(hold_idx)),
            "trajectories": int(len(np.unique(data.trajectory))),
            "steps_without_command": int(data.missing),
            "trajectories_without_commands": int(data.without_cmd),
            "mse_start": start, "mse_end": end, "optimiser_steps": steps,
            "epochs_run": epoch + 1, "action_std": std,
            "wall_s": round(time.perf_counter() - t0, 3), "config": cfg.to_dict()}
    if log is not None:
        log(f"behaviour cloning: {len(train_idx)} pairs, {steps} steps, MSE "
            f"{_f(start['train'])} -> {_f(end['train'])} (held out {_f(end['holdout'])}, "
            f"{len(hold_idx)} pairs) in {info['wall_s']:.1f} s")
    return policy, info


def _f(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.4f}"
