"""Actor and critic MLPs (input-128-64-32-output, tanh), as in the paper's Fig. 2 / Table 1.

The actor's mean passes through tanh, so deterministic actions are already wheel commands in
[-1, 1]. With the "learned" noise scheme the actor also owns a state-independent log-std.
Tensor names are fixed (`layers.<i>.weight|bias`, `log_std`) because checkpoints and weights
pushed to robots are validated against them.
"""
from __future__ import annotations

import torch
from torch import nn

# The actor's tensor layout (names, shapes) is torch-free in policy_node.safe_weights, so the
# policy node validates weights without torch.
from ..safe_weights import ACTION_DIM


def _mlp(sizes: list[int]) -> nn.ModuleList:
    return nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))


class Actor(nn.Module):
    """Shared policy: observation -> mean wheel commands (tanh-bounded), optional log-std."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...] = (128, 64, 32),
                 learned_std: bool = False, log_std_init: float = 0.0) -> None:
        super().__init__()
        self.obs_dim, self.hidden = int(obs_dim), tuple(hidden)
        self.layers = _mlp([self.obs_dim, *self.hidden, ACTION_DIM])
        self.log_std = nn.Parameter(torch.full((ACTION_DIM,), float(log_std_init))) if learned_std else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Mean action in [-1, 1], shape (B, 2)."""
        x = obs
        for layer in self.layers[:-1]:
            x = torch.tanh(layer(x))
        return torch.tanh(self.layers[-1](x))


class Critic(nn.Module):
    """State-value function V(s), shape (B,)."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...] = (128, 64, 32)) -> None:
        super().__init__()
        self.layers = _mlp([int(obs_dim), *tuple(hidden), 1])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs
        for layer in self.layers[:-1]:
            x = torch.tanh(layer(x))
        return self.layers[-1](x).squeeze(-1)
