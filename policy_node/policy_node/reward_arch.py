"""Reward-network architectures by name, and the numpy forward pass they share.

Every registered architecture is a stack of fully connected layers ``fc1`` .. ``fcN`` over
the 5 IRL features (the 5th is the task flag) with tanh between them and one output, R_omega:
the paper's 5-15-1 network is the default; a stack without hidden layers is a reward linear
in the features, whose weights a person can read. The registry lives here, torch-free, in
the lower package, because both sides need it: the IRL trainer builds its torch modules from
it (``irl_trainer.reward_net``) and a policy node validates and evaluates pushed or loaded
weights with it (``policy_node.reward_model``). A reward file names its architecture and
layer sizes in its metadata; a name not in ``ARCHITECTURES`` is refused, and a file without
them (written before architectures were selectable) is the paper's network.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .irl_features import NUM_FEATURES

ARCH_KEY = "architecture"
LAYER_SIZES_KEY = "layer_sizes"


@dataclass(frozen=True)
class RewardArch:
    """One architecture: its registry name and its hyper-parameters (hidden layer widths)."""

    name: str
    hidden: tuple[int, ...]   # tanh layer widths between the 5 features and the output
    summary: str              # one line for logs, --help and the report

    @property
    def layer_sizes(self) -> tuple[int, ...]:
        """Widths from input to output, e.g. (5, 15, 1)."""
        return (NUM_FEATURES, *self.hidden, 1)

    def tensor_shapes(self) -> dict[str, tuple[int, ...]]:
        """Tensor name -> shape, torch's nn.Linear layout: ``fc<i>.weight`` (out, in), ``fc<i>.bias``."""
        sizes = self.layer_sizes
        shapes: dict[str, tuple[int, ...]] = {}
        for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:]), start=1):
            shapes[f"fc{i}.weight"] = (n_out, n_in)
            shapes[f"fc{i}.bias"] = (n_out,)
        return shapes

    def metadata(self) -> dict[str, str]:
        """The reward file's metadata entries that record this architecture."""
        return {ARCH_KEY: self.name, LAYER_SIZES_KEY: ",".join(map(str, self.layer_sizes))}

    def describe(self) -> str:
        """E.g. "paper_mlp (5-15-1, tanh MLP)", "linear (5-1, linear in the features)"."""
        shape = "-".join(map(str, self.layer_sizes))
        kind = "tanh MLP" if self.hidden else "linear in the features"
        return f"{self.name} ({shape}, {kind})"


#: the registry: the paper's network first (the default), then the alternatives
ARCHITECTURES: dict[str, RewardArch] = {a.name: a for a in (
    RewardArch("paper_mlp", (15,), "the paper's 5-15-1 network, one tanh hidden layer"),
    RewardArch("linear", (), "R = w . features + b: each weight says how much its feature is rewarded"),
    RewardArch("mlp_32_32", (32, 32), "wider and deeper: two tanh hidden layers of 32"),
)}
DEFAULT_ARCH = "paper_mlp"


def get_arch(name: str, source: str = "reward network") -> RewardArch:
    """The registered architecture of that name; ValueError naming the known ones otherwise."""
    try:
        return ARCHITECTURES[name]
    except (KeyError, TypeError):
        raise ValueError(f"{source}: unknown reward architecture {name!r}, expected one of "
                         f"{tuple(ARCHITECTURES)}") from None


def arch_from_metadata(meta: Mapping[str, str], source: str) -> RewardArch:
    """The architecture a reward file's metadata records. Neither key: a file written before
    architectures were recorded, the paper's network. Both keys: a registered name whose layer
    sizes match. One key alone, an unknown name or other sizes: ValueError naming it."""
    if ARCH_KEY not in meta and LAYER_SIZES_KEY not in meta:
        return ARCHITECTURES[DEFAULT_ARCH]
    for key in (ARCH_KEY, LAYER_SIZES_KEY):
        if key not in meta:
            raise ValueError(f"{source}: metadata has no {key!r} (files record both "
                             f"{ARCH_KEY!r} and {LAYER_SIZES_KEY!r}, or neither)")
    arch = get_arch(meta[ARCH_KEY], source)
    expected = arch.metadata()[LAYER_SIZES_KEY]
    if meta[LAYER_SIZES_KEY] != expected:
        raise ValueError(f"{source}: metadata layer_sizes is {meta[LAYER_SIZES_KEY]!r}, "
                         f"architecture {arch.name!r} has {expected!r}")
    return arch


Layers = Sequence[tuple[np.ndarray, np.ndarray]]


def layers_of(tensors: Mapping[str, np.ndarray], arch: RewardArch) -> list[tuple[np.ndarray, np.ndarray]]:
    """(weight, bias) per layer, fc1 first, as float32 arrays (tensors already validated)."""
    return [(np.asarray(tensors[f"fc{i}.weight"], np.float32), np.asarray(tensors[f"fc{i}.bias"], np.float32))
            for i in range(1, len(arch.layer_sizes))]


def tanh_layers(layers: Layers, x: np.ndarray) -> np.ndarray:
    """tanh(... tanh(x W1^T + b1) ...) through every given layer (none: x itself)."""
    for w, b in layers:
        x = np.tanh(x @ w.T + b)
    return x


def forward(layers: Layers, x: np.ndarray) -> np.ndarray:
    """R_omega of (B, 5) float32 rows: the tanh layers, then the linear output layer -> (B,)."""
    w, b = layers[-1]
    return (tanh_layers(layers[:-1], x) @ w.T + b)[:, 0]
