"""Hand-written forward and backward of the tanh MLPs, over row chunks, into reused buffers.

Why: the K=80 full-batch epochs are ~87 % of training time, and profiling showed the
elementwise parts (tanh, tanh_backward, copies) running at L3 speed because every
3200x128 float32 activation (1.6 MB) and its gradient are freshly allocated and the working
set of one epoch exceeds the 2 MB L2 of a core. Here the batch is split into row chunks
whose whole forward and backward stay in L2, every intermediate lives in a buffer allocated
once per update, and no autograd graph is built. The result is the same full-batch gradient
(only float32 summation order differs); tests/ppo/test_mlp_grad.py checks it against autograd.

Gradient of one layer h' = act(z), z = h W^T + b, for a loss L = sum over rows of l(row):

    dL/dW = G^T h,   dL/db = sum_rows G,   dL/dh = G W,   with G = dL/dz,

and for act = tanh, dL/dz = dL/dh' * (1 - h'^2) (tanh' written with the output). Rows are
independent until the loss sums them, so summing dL/dW, dL/db over chunks gives exactly the
full-batch gradient. The loss-side gradients G of the last layer:

- critic, L = c * mean_i (v_i - R_i)^2 (c = algorithm.VALUE_LOSS_SCALE = 0.5):  dL/dv_i = 2 c (v_i - R_i) / n.
- actor, L = -mean_i min(r_i A_i, clip(r_i) A_i) - entropy_coef * H, with
  r_i = exp(log p_i - log p_old_i), log p_i = sum_j [-(a_ij - mu_ij)^2 / (2 s_j^2) - log s_j] - const:
  dL/dr_i = -A_i / n where the unclipped term is the minimum (ties included: inside the clip
  range both terms are equal and carry the same gradient), else 0;
  dL/dlog p_i = r_i dL/dr_i;  dL/dmu_ij = dL/dlog p_i (a_ij - mu_ij) / s_j^2;
  dL/dlog s_j = sum_i dL/dlog p_i ((a_ij - mu_ij)^2 / s_j^2 - 1) - entropy_coef  (learned std);
  the mean passes through tanh: dL/dz = dL/dmu (1 - mu^2).
"""
from __future__ import annotations

import math

import torch
from torch import nn

LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)

DEFAULT_CHUNK_ROWS = 800
"""Rows per chunk: a chunk's activations (800 x 128 x 4 B = 400 kB for the widest layer) and
their gradients fit in L2 together. Measured CPU ms per actor / critic epoch on 3200 rows (one
thread, min of 10): chunks of 3200 2.89/2.65, 1600 2.83/2.54, 800 2.83/2.44, 534 2.86/2.41,
400 2.94/2.47 (smaller chunks pay more per-op overhead)."""


class FlatGrads:
    """Every parameter's .grad as a view into one flat buffer, zeroed in one op per epoch."""

    def __init__(self, params: list[nn.Parameter]) -> None:
        self.params = list(params)
        self.flat = torch.zeros(sum(p.numel() for p in self.params))
        self.views, offset = [], 0
        for p in self.params:
            self.views.append(self.flat[offset:offset + p.numel()].view_as(p))
            offset += p.numel()

    def view_of(self, param: nn.Parameter) -> torch.Tensor:
        return next(v for p, v in zip(self.params, self.views) if p is param)

    def zero_(self) -> None:
        """Zero the buffer and (re)attach the views as .grad (optimizer.zero_grad(set_to_none) drops them)."""
        self.flat.zero_()
        for p, view in zip(self.params, self.views):
            if p.grad is not view:
                p.grad = view


class TanhMLPGrad:
    """Forward and backward of nn.Linear layers with tanh between them on the rows of x, chunk by chunk.

    All buffers and their per-chunk views are made once (per update), so an epoch only runs
    kernels. `forward(k)` returns chunk k's output (through tanh if tanh_output); the caller
    writes dL/d(output) into `output_grad(k)`, and `backward(k)` adds the chunk's dL/dW, dL/db
    into the parameters' views in `grads` (chunks in order 0, 1, ...; the last one completes them).
    """

    def __init__(self, layers: nn.ModuleList, tanh_output: bool, grads: FlatGrads, x: torch.Tensor,
                 chunk_rows: int) -> None:
        self.weights = [layer.weight.detach() for layer in layers]
        self.biases = [layer.bias.detach() for layer in layers]
        self.weights_t = [w.t() for w in self.weights]                # views: follow the in-place updates
        self.w_grads = [grads.view_of(layer.weight) for layer in layers]
        self.b_grads = [grads.view_of(layer.bias) for layer in layers]
        self.tanh_output = tanh_output
        self.slices = row_chunks(x.shape[0], chunk_rows)
        outs = [torch.empty(chunk_rows, w.shape[0]) for w in self.weights]    # layer outputs
        g_outs = [torch.empty(chunk_rows, w.shape[0]) for w in self.weights]  # dL/d(layer output), then dL/dz
        # dL/dW of the first layer is summed transposed, (in, out): x^T G runs ~2.5x faster than
        # G^T x for a narrow input (measured 13 vs 33 us per 800-row chunk, 8 -> 128).
        self.w0_grad_t = torch.zeros(self.weights[0].shape[1], self.weights[0].shape[0])
        self.chunks = []
        for rows in self.slices:
            c = rows.stop - rows.start
            out = [o[:c] for o in outs]
            g = [o[:c] for o in g_outs]
            self.chunks.append(([x[rows], *out[:-1]], out, g, [t.t() for t in g], torch.ones(c), x[rows].t()))

    def forward(self, k: int) -> torch.Tensor:
        inputs, outs = self.chunks[k][:2]
        last = len(self.weights) - 1
        for i in range(last + 1):
            torch.addmm(self.biases[i], inputs[i], self.weights_t[i], out=outs[i])
            if i < last or self.tanh_output:
                outs[i].tanh_()
        return outs[last]

    def output_grad(self, k: int) -> torch.Tensor:
        """Buffer for dL/d(output) of chunk k, to be filled before backward(k)."""
        return self.chunks[k][2][-1]

    def backward(self, k: int) -> None:
        inputs, outs, g, g_t, ones, x_t = self.chunks[k]
        last = len(self.weights) - 1
        tanh_backward = torch.ops.aten.tanh_backward.grad_input      # dL/dz = dL/dh (1 - h^2), in place
        if self.tanh_output:
            tanh_backward(g[last], outs[last], grad_input=g[last])
        for i in range(last, 0, -1):
            self.w_grads[i].addmm_(g_t[i], inputs[i])                 # dL/dW += G^T h
            self.b_grads[i].addmv_(g_t[i], ones)                      # dL/db += sum_rows G
            torch.mm(g[i], self.weights[i], out=g[i - 1])             # dL/dh = G W
            tanh_backward(g[i - 1], outs[i - 1], grad_input=g[i - 1])
        self.w0_grad_t.addmm_(x_t, g[0], beta=0.0 if k == 0 else 1.0)
        self.b_grads[0].addmv_(g_t[0], ones)
        if k == len(self.chunks) - 1:
            self.w_grads[0].copy_(self.w0_grad_t.t())


def row_chunks(n: int, chunk_rows: int) -> list[slice]:
    return [slice(s, min(s + chunk_rows, n)) for s in range(0, n, chunk_rows)]


class CriticGrad:
    """Full-batch gradient of loss_scale * mean (V(obs) - returns)^2 into critic.parameters()' .grad."""

    def __init__(self, critic: nn.Module, obs: torch.Tensor, returns: torch.Tensor, loss_scale: float,
                 chunk_rows: int = DEFAULT_CHUNK_ROWS) -> None:
        n = obs.shape[0]
        self.grads = FlatGrads(list(critic.parameters()))
        self.mlp = TanhMLPGrad(critic.layers, False, self.grads, obs, min(chunk_rows, n))
        self.scale = 2.0 * loss_scale / n
        self.errors = torch.empty(n, 1)   # V - R at the latest call, for the logged loss
        returns = returns.reshape(n, 1)
        self.rows = [(returns[s], self.errors[s]) for s in self.mlp.slices]

    @torch.no_grad()
    def __call__(self) -> None:
        self.grads.zero_()
        for k, (returns, errors) in enumerate(self.rows):
            torch.sub(self.mlp.forward(k), returns, out=errors)
            torch.mul(errors, self.scale, out=self.mlp.output_grad(k))
            self.mlp.backward(k)

    def value_loss(self) -> torch.Tensor:
        """mean (V - R)^2 at the parameters of the latest call."""
        return self.errors.pow(2).mean()


class ActorGrad:
    """Full-batch gradient of the clipped surrogate minus entropy_coef * entropy into actor.parameters()' .grad.

    `log_std` is the actor's learned log-std parameter, or a fixed tensor (then no gradient for it).
    After a call, `ratio` holds the probability ratios of all rows at the parameters used.
    """

    def __init__(self, actor: nn.Module, obs: torch.Tensor, actions: torch.Tensor, old_log_probs: torch.Tensor,
                 advantages: torch.Tensor, clip: float, entropy_coef: float, log_std: torch.Tensor,
                 chunk_rows: int = DEFAULT_CHUNK_ROWS) -> None:
        n, action_dim = actions.shape
        chunk_rows = min(chunk_rows, n)
        self.grads = FlatGrads(list(actor.parameters()))
        self.mlp = TanhMLPGrad(actor.layers, True, self.grads, obs, chunk_rows)
        self.learned = isinstance(log_std, nn.Parameter)
        self.log_std_grad = self.grads.view_of(log_std) if self.learned else None
        self.log_std = log_std.detach()
        self.lo, self.hi = 1.0 - clip, 1.0 + clip
        self.entropy_coef = entropy_coef
        ratio = torch.empty(n, 1)
        self.ratio = ratio[:, 0]
        advantages = advantages.reshape(n, 1)
        coef = -advantages / n                    # dL/dr where the unclipped term is the minimum
        old_log_probs = old_log_probs.reshape(n, 1)
        z, z2 = torch.empty(chunk_rows, action_dim), torch.empty(chunk_rows, action_dim)
        tmp = torch.empty(chunk_rows, 1)
        self.rows = []
        for s in self.mlp.slices:
            c = s.stop - s.start
            self.rows.append((actions[s], old_log_probs[s], advantages[s], coef[s], ratio[s],
                              z[:c], z2[:c], tmp[:c], z2[:c].t()))

    @torch.no_grad()
    def __call__(self) -> None:
        self.grads.zero_()
        inv_std = torch.exp(-self.log_std)
        log_norm = float(-(self.log_std.sum() + self.log_std.numel() * LOG_SQRT_2PI))
        for k, (actions, old_log_probs, adv, coef, ratio, z, z2, tmp, z2_t) in enumerate(self.rows):
            mean = self.mlp.forward(k)
            torch.sub(actions, mean, out=z).mul_(inv_std)                          # z = (a - mu) / s
            torch.mul(z, z, out=z2)
            torch.sum(z2, 1, keepdim=True, out=ratio)                              # r = exp(log p - log p_old)
            ratio.mul_(-0.5).add_(log_norm).sub_(old_log_probs).exp_()
            torch.clamp(ratio, self.lo, self.hi, out=tmp).mul_(adv)
            unclipped = torch.mul(ratio, adv) <= tmp
            g_logp = torch.mul(ratio, coef, out=tmp).mul_(unclipped)               # dL/dlog p = r dL/dr
            torch.mul(z, g_logp, out=self.mlp.output_grad(k)).mul_(inv_std)       # dL/dmu = dL/dlog p z / s
            if self.learned:
                self.log_std_grad.addmv_(z2_t, g_logp[:, 0]).sub_(g_logp.sum())   # sum_i dL/dlog p (z^2 - 1)
            self.mlp.backward(k)
        if self.learned:
            self.log_std_grad.sub_(self.entropy_coef)
