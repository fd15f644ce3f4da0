"""PPOConfig: every PPO and training-harness hyperparameter in one typed, validated dataclass.

Defaults are the paper's Table 1 (and the PPO-PyTorch code its numbers come from) unless a
comment says otherwise. `add_arguments` / `from_args` turn each field into a CLI flag, so the
console scripts never duplicate a default.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Any, Mapping

from epuck_sim.config import require_known_fields

NOISE_SCHEMES = ("decay", "learned")


@dataclass(frozen=True)
class PPOConfig:
    """Hyperparameters of one PPO run (Table 1 defaults)."""

    # Budget and batching -------------------------------------------------------------------
    total_robot_steps: int = 1_000_000
    """Training budget in robot-steps (one robot acting once); Table 1: 1M (RL), 250k (IRL-RL)."""
    robot_steps_per_update: int = 3200
    """"An update every 4 episodes' worth of transitions": 4 x 800 robot-transitions, pooled
    over all robots and arenas (the shared actor sees each robot-step as one transition)."""
    epochs: int = 80
    """K: full-batch optimisation epochs per update."""
    # PPO objective ------------------------------------------------------------------------
    clip: float = 0.2
    gamma: float = 0.99
    gae_lambda: float = 0.95
    """GAE lambda (not in Table 1; 1.0 gives bootstrapped Monte-Carlo returns)."""
    lr_actor: float = 3e-4
    lr_critic: float = 1e-3
    hidden: tuple[int, ...] = (128, 64, 32)
    entropy_coef: float = 0.01
    """Weight of the policy's entropy bonus. It acts only with noise="learned" (the log-std is
    then a parameter); under the default "decay" the std follows the schedule, the entropy is a
    constant of the update, and its gradient is 0 (swarm-train says so when it is set)."""
    normalize_advantages: bool = True
    parallel_update: bool = True
    """Run the actor's and the critic's K epochs on two threads at once (same maths; ~2x on 2 cores)."""
    manual_backward: bool = True
    """Gradients from the hand-written, chunked backward in mlp_grad.py instead of autograd (same
    full-batch gradients up to float32 rounding; faster, see docs/ppo.md "Performance")."""
    max_grad_norm: float = 0.0
    """Global gradient-norm clip per network; 0 disables it (PPO-PyTorch does not clip)."""
    # Action noise -------------------------------------------------------------------------
    noise: str = "decay"
    """"decay": fixed std decayed on a schedule (PPO-PyTorch); "learned": state-independent log-std."""
    action_std_init: float = 0.6
    action_std_decay: float = 0.05
    action_std_min: float = 0.1
    action_std_decay_every: int = 100_000
    """Robot-steps between std decays (PPO-PyTorch: 250k of a 3M budget; scaled to 1M here)."""
    # Harness ------------------------------------------------------------------------------
    seed: int = 0
    torch_threads: int = 1
    checkpoint_every: int = 20
    """Updates between checkpoints (0: only at the end)."""
    eval_every: int = 50
    """Updates between deterministic evaluations (0: never during training)."""
    eval_episodes: int = 4

    def __post_init__(self) -> None:
        positive_ints = ("total_robot_steps", "robot_steps_per_update", "epochs", "torch_threads",
                         "action_std_decay_every", "eval_episodes")
        for name in positive_ints:
            _require(isinstance(getattr(self, name), int) and getattr(self, name) > 0, name,
                     "must be a positive integer")
        for name in ("checkpoint_every", "eval_every"):
            _require(isinstance(getattr(self, name), int) and getattr(self, name) >= 0, name,
                     "must be an integer >= 0")
        for name in ("clip", "lr_actor", "lr_critic", "action_std_init", "action_std_min"):
            value = getattr(self, name)
            _require(math.isfinite(value) and value > 0, name, f"must be finite and > 0, got {value}")
        for name in ("gamma", "gae_lambda"):
            value = getattr(self, name)
            _require(0.0 <= value <= 1.0, name, f"must be in [0, 1], got {value}")
        for name in ("entropy_coef", "max_grad_norm", "action_std_decay"):
            value = getattr(self, name)
            _require(math.isfinite(value) and value >= 0, name, f"must be finite and >= 0, got {value}")
        _require(self.action_std_min <= self.action_std_init, "action_std_min",
                 "must not exceed action_std_init")
        _require(self.noise in NOISE_SCHEMES, "noise", f"must be one of {NOISE_SCHEMES}, got {self.noise!r}")
        _require(len(self.hidden) > 0 and all(isinstance(h, int) and h > 0 for h in self.hidden),
                 "hidden", f"must be a non-empty tuple of positive ints, got {self.hidden!r}")

    def action_std(self, robot_steps: int) -> float:
        """Std of the "decay" scheme after `robot_steps` steps of training."""
        decays = robot_steps // self.action_std_decay_every
        return max(self.action_std_min, round(self.action_std_init - decays * self.action_std_decay, 6))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (tuples become lists)."""
        out = dataclasses.asdict(self)
        out["hidden"] = list(self.hidden)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "PPOConfig":
        """Inverse of to_dict; unknown keys are an error that names them."""
        require_known_fields(cls, data)
        kwargs = dict(data)
        if "hidden" in kwargs:
            kwargs["hidden"] = tuple(int(h) for h in kwargs["hidden"])
        return cls(**kwargs)


def _require(ok: bool, name: str, message: str) -> None:
    if not ok:
        raise ValueError(f"PPOConfig.{name} {message}")


def _int_tuple(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated ints, got {text!r}") from exc


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add one `--field-name` flag per PPOConfig field, defaulting to the dataclass default."""
    hints = typing.get_type_hints(PPOConfig)
    group = parser.add_argument_group("PPO hyperparameters (PPOConfig)")
    for f in dataclasses.fields(PPOConfig):
        flag = "--" + f.name.replace("_", "-")
        kind = hints[f.name]
        if kind is bool:
            group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=f.default)
        elif kind == tuple[int, ...]:
            group.add_argument(flag, dest=f.name, type=_int_tuple, default=f.default,
                               help="comma-separated, default %(default)s")
        else:
            group.add_argument(flag, dest=f.name, type=kind, default=f.default,
                               help="default %(default)s")


def from_args(args: argparse.Namespace) -> PPOConfig:
    """Build a PPOConfig from a namespace filled by add_arguments."""
    return PPOConfig(**{f.name: getattr(args, f.name) for f in dataclasses.fields(PPOConfig)})


__all__ = ["PPOConfig", "NOISE_SCHEMES", "add_arguments", "from_args"]
