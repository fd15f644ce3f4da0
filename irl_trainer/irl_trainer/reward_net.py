"""The reward network R_omega (Section 3.2): an interface with registered architectures, and
its binary cross-entropy training.

The network's scalar output R is both the learned reward and the discriminator's logit:
sigmoid(R) is the probability that a feature row comes from the expert. The loss is the
BCE the paper's Eq. 7 means: -log sigmoid(R_expert) - log(1 - sigmoid(R_training)),
computed on balanced batches (the same number of expert and training rows in every batch,
drawn with replacement from the smaller set), so neither set dominates by its size.

``RewardNet`` is what the algorithm uses (forward, reward, copy, EPIC's transition means);
``TanhMLPRewardNet`` implements it for every architecture of the registry
``policy_node.reward_arch.ARCHITECTURES`` (the paper's 5-15-1 network is the default, IRLConfig's
``reward_net`` picks another by name), built by ``build_reward_net``. Weights travel in the
reward-network file format of policy_node.reward_model (safetensors with a small metadata
block naming the architecture), written and validated there: one definition for the trainer
and the policy node; nothing is ever unpickled.
"""
from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from policy_node.reward_arch import DEFAULT_ARCH, RewardArch, arch_from_metadata, get_arch, tanh_layers
from policy_node.reward_model import parse_reward_weights, read_reward_file, write_reward_file
from torch import nn

from policy_node.irl_features import NUM_FEATURES, check_mode, check_task, feature_names


class RewardNet(nn.Module, ABC):
    """R_omega over (B, 5) feature rows, of the architecture ``arch``.

    A subclass implements ``forward``; training, copies, averages and EPIC's transition
    means work for any. A reward file (save_reward_net) needs a registered architecture:
    a policy node evaluates it as that architecture's tanh stack."""

    def __init__(self, arch: RewardArch) -> None:
        super().__init__()
        self.arch = arch

    @abstractmethod
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 5) features -> (B,) reward / discriminator logit."""

    @torch.no_grad()
    def reward(self, features: np.ndarray) -> np.ndarray:
        """Numpy convenience: (B, 5) float features -> (B,) float32 rewards."""
        x = torch.as_tensor(np.asarray(features, dtype=np.float32))
        return self(x).numpy().astype(np.float32)

    def copy(self) -> "RewardNet":
        """An independent copy: same architecture, equal parameters."""
        return copy.deepcopy(self)

    @torch.no_grad()
    def transition_means(self, from_states: np.ndarray, to_states: np.ndarray,
                         weights: np.ndarray) -> np.ndarray:
        """sum_j weights_j R([s_i.x1, t_j.x1, s_i.x2, t_j.x2, t_j.flag]) for each from-state
        s_i (n, 2) over the arriving states t_j (m, 3) (EPIC's sample means). Any network:
        the n x m grid of rows, evaluated a block of from-states at a time."""
        s, t = np.asarray(from_states, np.float32), np.asarray(to_states, np.float32)
        weights = np.asarray(weights, np.float32)
        per_block = max(1, _GRID_BLOCK_ELEMENTS // max(1, len(t) * NUM_FEATURES))
        out = np.empty(len(s), dtype=np.float64)
        for start in range(0, len(s), per_block):
            blk = s[start:start + per_block]
            rows = np.empty((len(blk), len(t), NUM_FEATURES), np.float32)
            rows[..., [0, 2]] = blk[:, None, :]
            rows[..., [1, 3, 4]] = t[None, :, :]
            r = self.reward(rows.reshape(-1, NUM_FEATURES)).reshape(len(blk), len(t))
            out[start:start + per_block] = r @ weights
        return out


class TanhMLPRewardNet(RewardNet):
    """Fully connected layers fc1 .. fcN with tanh between them (smooth reward surfaces):
    5 -> arch.hidden... -> 1. The paper's 5-15-1 network; without hidden layers, a reward
    linear in the features."""

    def __init__(self, arch: RewardArch) -> None:
        super().__init__(arch)
        sizes = arch.layer_sizes
        for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:]), start=1):
            self.add_module(f"fc{i}", nn.Linear(n_in, n_out))

    @property
    def layers(self) -> list[nn.Linear]:
        """fc1 .. fcN, input first."""
        return [getattr(self, f"fc{i}") for i in range(1, len(self.arch.layer_sizes))]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        *hidden, out = self.layers
        for layer in hidden:
            x = torch.tanh(layer(x))
        return out(x).squeeze(-1)

    def numpy_layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(weight, bias) float32 copies per layer, fc1 first."""
        return [(layer.weight.detach().numpy().astype(np.float32),
                 layer.bias.detach().numpy().astype(np.float32)) for layer in self.layers]

    def feature_weights(self, task: str) -> dict[str, float]:
        """A linear reward read by a person: feature name -> its weight (and "bias")."""
        if self.arch.hidden:
            raise ValueError(f"feature_weights: {self.arch.describe()} is not linear in the features")
        (w, b), = self.numpy_layers()
        return {**dict(zip(feature_names(check_task(task)), map(float, w[0]))), "bias": float(b[0])}

    @torch.no_grad()
    def transition_means(self, from_states: np.ndarray, to_states: np.ndarray,
                         weights: np.ndarray) -> np.ndarray:
        """RewardNet.transition_means without the n x m grid of rows: fc1 splits into a
        from-part and a to-part, so the grid's first pre-activations are sums of an (n, H)
        and an (m, H) table; the layers after fc1 run block by block."""
        (w1, b1), *rest = self.numpy_layers()
        a = (np.asarray(from_states, np.float64) @ w1[:, [0, 2]].T).astype(np.float32) + b1  # (n, H)
        b = (np.asarray(to_states, np.float64) @ w1[:, [1, 3, 4]].T).astype(np.float32)     # (m, H)
        weights = np.asarray(weights, np.float32)
        per_block = max(1, _GRID_BLOCK_ELEMENTS // max(1, len(b) * max(self.arch.layer_sizes[1:])))
        out_bias = float(rest[-1][1][0]) if rest else 0.0    # linear: fc1's bias is in a
        out = np.empty(len(a), dtype=np.float64)
        for start in range(0, len(a), per_block):
            z = a[start:start + per_block, None, :] + b[None, :, :]          # (blk, m, H)
            r = tanh_layers(rest[:-1], np.tanh(z)) @ rest[-1][0][0] if rest else z[..., 0]
            out[start:start + per_block] = r @ weights
        return out + out_bias * float(weights.sum())


#: hidden activations per block of transition_means (about 1 MB of float32): fits in L2
_GRID_BLOCK_ELEMENTS = 1 << 18


def build_reward_net(arch: str = DEFAULT_ARCH) -> RewardNet:
    """A freshly initialised network of a registered architecture (ValueError naming the
    known ones for another name)."""
    return TanhMLPRewardNet(get_arch(arch))


def init_reward_net(seed: int, arch: str = DEFAULT_ARCH) -> RewardNet:
    """omega_0: PyTorch's default random initialisation under a fixed seed."""
    gen_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    try:
        net = build_reward_net(arch)
    finally:
        torch.random.set_rng_state(gen_state)
    return net


@dataclass(frozen=True)
class RewardTrainConfig:
    """Hyperparameters of one reward-network (re)training."""

    epochs: int = 30             # passes over the larger of the two sets
    batch_size: int = 256        # rows per class per batch (so 2x this per step)
    lr: float = 1e-3             # Adam learning rate
    weight_decay: float = 1e-4   # Adam L2 penalty, keeps logits bounded
    max_steps: int = 2000        # hard cap on optimiser steps per training
    holdout: float = 0.2         # fraction of each set held out for accuracy

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size", "max_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"RewardTrainConfig.{name} must be >= 1")
        if self.lr <= 0:
            raise ValueError("RewardTrainConfig.lr must be > 0")
        if self.weight_decay < 0:
            raise ValueError("RewardTrainConfig.weight_decay must be >= 0")
        if not 0.0 <= self.holdout < 1.0:
            raise ValueError("RewardTrainConfig.holdout must be in [0, 1)")


@contextmanager
def torch_threads(n: int):
    """Run a block with n intra-op threads. Tiny networks on a shared 2-core machine run
    ~30x slower with 2 contended threads than with one, so training pins itself to one."""
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def bce_loss(r_expert: torch.Tensor, r_training: torch.Tensor) -> torch.Tensor:
    """Mean of -log sigmoid(R_expert) - log(1 - sigmoid(R_training)), numerically stable."""
    return (nn.functional.softplus(-r_expert).mean()
            + nn.functional.softplus(r_training).mean())


@torch.no_grad()
def discriminator_accuracy(net: RewardNet, expert: np.ndarray, training: np.ndarray) -> float:
    """Balanced accuracy of sigmoid(R) > 0.5 as 'expert': mean of the two class accuracies."""
    if len(expert) == 0 or len(training) == 0:
        raise ValueError("discriminator_accuracy needs non-empty expert and training sets")
    acc_e = float((net.reward(expert) > 0).mean())
    acc_t = float((net.reward(training) <= 0).mean())
    return 0.5 * (acc_e + acc_t)


def r1_penalty(net: RewardNet, x_expert: torch.Tensor) -> torch.Tensor:
    """R1 (Mescheder et al. 2018): mean squared norm of dR/dx at expert rows, differentiable
    in the weights (the caller scales it by grad_penalty / 2)."""
    x = x_expert.detach().requires_grad_(True)
    (grad,) = torch.autograd.grad(net(x).sum(), x, create_graph=True)
    return grad.pow(2).sum(dim=1).mean()


def train_reward_net(net: RewardNet, expert: np.ndarray, training: np.ndarray,
                     cfg: RewardTrainConfig, seed: int, *,
                     grad_penalty: float = 0.0) -> dict[str, float]:
    """Train net in place to tell expert rows (label 1) from training rows (label 0).

    grad_penalty: weight of the R1 penalty on expert rows (0: plain BCE). Returns loss, steps
    and balanced accuracies on the training split and the held-out split.
    """
    if not grad_penalty >= 0.0 or not math.isfinite(grad_penalty):
        raise ValueError(f"grad_penalty must be finite and >= 0, got {grad_penalty!r}")
    with torch_threads(1):
        return _train(net, _check_features(expert, "expert features"),
                      _check_features(training, "training features"), cfg, seed,
                      float(grad_penalty))


def _train(net: RewardNet, expert: np.ndarray, training: np.ndarray, cfg: RewardTrainConfig,
           seed: int, grad_penalty: float = 0.0) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    e_fit, e_val = _split(expert, cfg.holdout, rng)
    t_fit, t_val = _split(training, cfg.holdout, rng)
    steps_per_epoch = max(1, max(len(e_fit), len(t_fit)) // cfg.batch_size)
    steps = min(cfg.max_steps, cfg.epochs * steps_per_epoch)
    if grad_penalty == 0.0 and isinstance(net, TanhMLPRewardNet):
        loss_value, penalty_value = _fit_numpy(net, e_fit, t_fit, cfg, rng, steps), 0.0
    else:
        loss_value, penalty_value = _fit_torch(net, e_fit, t_fit, cfg, rng, steps, grad_penalty)

    info = {"loss": loss_value, "steps": float(steps),
            "train_accuracy": discriminator_accuracy(net, e_fit, t_fit),
            "holdout_accuracy": discriminator_accuracy(net, e_val, t_val)}
    if grad_penalty > 0.0:
        info["r1_penalty"] = penalty_value
    return info


def _fit_torch(net: RewardNet, e_fit: np.ndarray, t_fit: np.ndarray, cfg: RewardTrainConfig,
               rng: np.random.Generator, steps: int, grad_penalty: float) -> tuple[float, float]:
    """BCE (+ R1 if grad_penalty > 0) with autograd: the R1 penalty is a gradient of the net
    (second-order), and a network that is not a tanh MLP has no hand-written gradient."""
    xe, xt = torch.from_numpy(e_fit), torch.from_numpy(t_fit)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    loss_value, penalty_value = float("nan"), 0.0
    for _ in range(steps):
        ie = torch.from_numpy(rng.integers(0, len(xe), cfg.batch_size))
        it = torch.from_numpy(rng.integers(0, len(xt), cfg.batch_size))
        loss = bce_loss(net(xe[ie]), net(xt[it]))
        loss_value = float(loss.detach())
        if grad_penalty > 0.0:
            penalty = r1_penalty(net, xe[ie])
            penalty_value = float(penalty.detach())
            loss = loss + 0.5 * grad_penalty * penalty
        opt.zero_grad()
        loss.backward()
        opt.step()
    return loss_value, penalty_value


def _fit_numpy(net: TanhMLPRewardNet, e_fit: np.ndarray, t_fit: np.ndarray, cfg: RewardTrainConfig,
               rng: np.random.Generator, steps: int) -> float:
    """BCE with a hand-written gradient and torch's Adam (L2 weight decay added to the
    gradient), in float32 numpy, for any tanh MLP: the same batches and update rule as
    autograd with torch.optim.Adam, about 8x faster for the paper's 5-15-1 network (measured
    0.33 s against 2.72 s for 750 steps: torch's per-op dispatch dominates a 2 x 256-row step
    of so small a net). Writes the trained weights back into net.

    Gradient of L = mean_e softplus(-r_e) + mean_t softplus(r_t), r = w_N . h_{N-1} + b_N,
    h_i = tanh(W_i h_{i-1} + b_i), h_0 = x: dL/dr_e = -sigmoid(-r_e) / B,
    dL/dr_t = sigmoid(r_t) / B; then back through the layers."""
    params = [p.detach().numpy().astype(np.float32).copy() for p in net.parameters()]
    layers = list(zip(params[0::2], params[1::2]))                       # (W_i, b_i), fc1 first
    (w_out, b_out), hidden = layers[-1], layers[:-1]
    first = [np.zeros_like(p) for p in params]
    second = [np.zeros_like(p) for p in params]
    beta1, beta2, eps = 0.9, 0.999, 1e-8          # torch.optim.Adam's defaults
    lr, wd, batch = np.float32(cfg.lr), np.float32(cfg.weight_decay), cfg.batch_size
    sign = np.concatenate([-np.ones(batch, np.float32), np.ones(batch, np.float32)])
    loss_value = float("nan")
    for step in range(1, steps + 1):
        ie = rng.integers(0, len(e_fit), batch)
        it = rng.integers(0, len(t_fit), batch)
        acts = [np.concatenate([e_fit[ie], t_fit[it]])]                  # h_0 = x, (2B, 5)
        for w, b in hidden:
            acts.append(np.tanh(acts[-1] @ w.T + b))                     # h_i, (2B, H_i)
        r = acts[-1] @ w_out[0] + b_out[0]                               # (2B,)
        z = sign * r                                                     # softplus(z) is each row's loss
        loss_value = float(np.logaddexp(0.0, z).reshape(2, batch).mean(axis=1).sum())
        g_r = sign / (1.0 + np.exp(-z)) / np.float32(batch)              # dL/dr
        grads = [(g_r @ acts[-1])[None, :], np.array([g_r.sum()], np.float32)]
        if hidden:
            g_h = np.outer(g_r, w_out[0])                                # dL/dh_{N-1}
        for i in range(len(hidden), 0, -1):
            g_z = g_h * (1.0 - acts[i] * acts[i])                        # dL/d(W_i h_{i-1} + b_i)
            grads[:0] = [g_z.T @ acts[i - 1], g_z.sum(axis=0)]
            if i > 1:
                g_h = g_z @ hidden[i - 1][0]
        c1, c2 = 1.0 - beta1 ** step, 1.0 - beta2 ** step
        for p, g, m, v in zip(params, grads, first, second):
            g = g.astype(np.float32) + wd * p
            m *= beta1
            m += (1.0 - beta1) * g
            v *= beta2
            v += (1.0 - beta2) * g * g
            p -= (lr / c1) * m / (np.sqrt(v) / np.sqrt(c2) + eps)
    with torch.no_grad():
        for param, value in zip(net.parameters(), params):
            param.copy_(torch.from_numpy(value))
    return loss_value


def average_reward_nets(nets: list[RewardNet]) -> RewardNet:
    """A network whose parameters are the mean of nets' (Polyak averaging over rounds); one
    net is returned as a copy. All nets of a run descend from omega_0 by further training,
    so they share its architecture and their parameters stay comparable."""
    if not nets:
        raise ValueError("average_reward_nets needs at least one network")
    archs = sorted({n.arch.name for n in nets})
    if len(archs) > 1:
        raise ValueError(f"average_reward_nets: networks of different architectures {archs}")
    out = nets[0].copy()
    states = [n.state_dict() for n in nets]
    out.load_state_dict({k: torch.stack([s[k].detach() for s in states]).mean(dim=0)
                         for k in states[0]})
    return out


def save_reward_net(net: RewardNet, path: str | Path, task: str, mode: str,
                    extra: dict | None = None) -> Path:
    """Write weights + metadata (task, mode, architecture, format) as a reward-weights file
    (atomic)."""
    check_task(task)
    check_mode(mode)
    tensors = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in net.state_dict().items()}
    return write_reward_file(path, tensors, task, mode, extra, net.arch.name)


def load_reward_net(path: str | Path) -> tuple[RewardNet, dict[str, str]]:
    """Read a reward network written by save_reward_net; errors name the file and problem.

    Validation (size, safetensors, format, architecture, names, shapes, dtype, finite
    values, task, mode) is policy_node.reward_model's, the same a policy node applies to
    pushed weights. A file without architecture metadata is the paper's 5-15-1 network.
    """
    tensors, meta = parse_reward_weights(read_reward_file(path), source=str(path))
    net = build_reward_net(arch_from_metadata(meta, str(path)).name)
    net.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in tensors.items()})
    return net, meta


def _check_features(x: np.ndarray, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    if x.ndim != 2 or x.shape[1] != NUM_FEATURES:
        raise ValueError(f"{name} must have shape (N, {NUM_FEATURES}), got {x.shape}")
    if len(x) < 2:
        raise ValueError(f"{name}: need at least 2 rows, got {len(x)}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    return np.ascontiguousarray(x)


def _split(x: np.ndarray, holdout: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Shuffle and split; both parts keep at least one row."""
    perm = rng.permutation(len(x))
    n_val = min(len(x) - 1, max(1, int(round(holdout * len(x))))) if holdout > 0 else 0
    if n_val == 0:
        return x[perm], x[perm]
    return x[perm[n_val:]], x[perm[:n_val]]
