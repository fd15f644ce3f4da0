"""A numpy snapshot of an MLP for rollout inference on small batches.

During a rollout the weights are frozen and each step evaluates actor and critic on only
M*N (about 20) rows; at that size torch's per-op dispatch dominates (measured ~7x slower than
numpy matmuls here). The snapshot computes the same float32 function (max difference ~1e-7)
and is rebuilt after every update.
"""
from __future__ import annotations

import numpy as np
from torch import nn


class NumpyMLP:
    """tanh MLP y = L_k(tanh(...tanh(L_1 x))), optionally tanh on the output too."""

    def __init__(self, layers: nn.ModuleList, tanh_output: bool) -> None:
        self.params = [(layer.weight.detach().numpy().T.copy(), layer.bias.detach().numpy().copy())
                       for layer in layers]
        self.tanh_output = tanh_output

    def __call__(self, x: np.ndarray) -> np.ndarray:
        for w, b in self.params[:-1]:
            x = np.tanh(x @ w + b)
        w, b = self.params[-1]
        x = x @ w + b
        return np.tanh(x) if self.tanh_output else x
