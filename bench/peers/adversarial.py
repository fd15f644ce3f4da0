"""GAIL and AIRL from `imitation`, trained with SB3 PPO on the swarm, scored like swarm-irl.

Settings are typed dataclasses; `train_adversarial` builds the VecEnv (every robot one env),
the state-only reward net, SB3 PPO and imitation's trainer, and runs it for the given
robot-step budget with one progress line per reported round. Evaluation and reward recovery
use the project's own code (irl_trainer.loop.evaluate_policy, irl_trainer.metrics), so the
peers are scored exactly as swarm-irl's rounds are.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

import numpy as np
import torch as th

from .demos import PeerDemos
from .sb3_env import SwarmVecEnv

ALGOS = ("gail", "airl")


@dataclass(frozen=True)
class PPOSettings:
    """SB3 PPO of the generator, matched to swarm-irl's quick-budget PPO where SB3 allows:
    an update every 3200 robot-steps, full batch, K = 20 epochs, lr 1e-3, gamma 0.99,
    GAE 0.95, clip 0.2, tanh MLP 128-64-32 for actor and critic, initial action std 0.6.
    SB3 has one learning rate for both networks and learns its log-std (swarm-train decays
    a fixed one), the differences that remain."""

    robot_steps_per_update: int = 3200
    batch_size: int | None = None          # None: the full update (3200)
    n_epochs: int = 20
    learning_rate: float = 1e-3
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    hidden: tuple[int, ...] = (128, 64, 32)
    action_std_init: float = 0.6

    def __post_init__(self) -> None:
        if self.robot_steps_per_update < 1 or self.n_epochs < 1:
            raise ValueError(f"PPOSettings: robot_steps_per_update and n_epochs must be >= 1, got "
                             f"{self.robot_steps_per_update}, {self.n_epochs}")
        if not (0 < self.action_std_init and math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"PPOSettings: action_std_init and learning_rate must be > 0, got "
                             f"{self.action_std_init}, {self.learning_rate}")


@dataclass(frozen=True)
class AdversarialSettings:
    """One GAIL or AIRL run. The discriminator settings are the imitation documentation's
    examples' (demo batch 1024, 8 discriminator updates per round for GAIL, 16 for AIRL);
    a round is one PPO update (gen_train_timesteps = robot_steps_per_update)."""

    algo: str
    total_robot_steps: int = 300_000
    num_arenas: int = 4
    demo_batch_size: int = 1024
    n_disc_updates_per_round: int | None = None    # None: 8 (GAIL) / 16 (AIRL)
    disc_lr: float = 1e-3
    seed: int = 0
    torch_threads: int = 1
    ppo: PPOSettings = field(default_factory=PPOSettings)

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"AdversarialSettings.algo must be one of {ALGOS}, got {self.algo!r}")
        for name in ("total_robot_steps", "num_arenas", "demo_batch_size", "torch_threads"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) > 0):
                raise ValueError(f"AdversarialSettings.{name} must be a positive integer, got "
                                 f"{getattr(self, name)!r}")

    @property
    def disc_updates(self) -> int:
        if self.n_disc_updates_per_round is not None:
            return self.n_disc_updates_per_round
        return 8 if self.algo == "gail" else 16

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["n_disc_updates_per_round"] = self.disc_updates
        return out


def make_ppo(venv: SwarmVecEnv, s: PPOSettings, seed: int, **overrides: Any) -> Any:
    """SB3 PPO on the swarm VecEnv with `s` (rollout length from the update size)."""
    from stable_baselines3 import PPO
    n_steps = max(1, math.ceil(s.robot_steps_per_update / venv.num_envs))
    batch = s.batch_size or n_steps * venv.num_envs
    kwargs: dict[str, Any] = dict(
        n_steps=n_steps, batch_size=batch, n_epochs=s.n_epochs, learning_rate=s.learning_rate,
        gamma=s.gamma, gae_lambda=s.gae_lambda, clip_range=s.clip_range, ent_coef=s.ent_coef,
        policy_kwargs=dict(net_arch=dict(pi=list(s.hidden), vf=list(s.hidden)),
                           activation_fn=th.nn.Tanh, log_std_init=math.log(s.action_std_init)),
        seed=seed, verbose=0, device="cpu")
    kwargs.update(overrides)
    return PPO("MlpPolicy", venv, **kwargs)


def sb3_act(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """The deterministic (mean) action of an SB3 policy, clipped as the simulator clips."""
    def act(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(np.asarray(obs, np.float32), deterministic=True)
        return np.clip(actions, -1.0, 1.0)
    return act


@dataclass
class AdversarialResult:
    settings: AdversarialSettings
    model: Any                       # SB3 PPO (the generator)
    reward_net: Any                  # StateRewardNet: GAIL's discriminator, AIRL's g
    train_wall_s: float
    train_cpu_s: float
    rounds: int
    robot_steps: int
    progress: list[dict[str, Any]]

    def learned_reward(self) -> Callable[[np.ndarray], np.ndarray]:
        """The reward EPIC scores, on continuous feature rows: GAIL's discriminator logit,
        AIRL's unshaped g."""
        return self.reward_net.feature_reward


def train_adversarial(demos: PeerDemos, sim_cfg: Any, s: AdversarialSettings,
                      log: Callable[[str], None] | None = None, report_every: int = 10) -> AdversarialResult:
    """Train GAIL or AIRL on demos in sim_cfg's arena for s.total_robot_steps robot-steps."""
    from imitation.algorithms.adversarial.airl import AIRL
    from imitation.algorithms.adversarial.gail import GAIL
    from imitation.util import logger as ilogger

    from .reward_nets import StateRewardNet, airl_reward_net

    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    th.set_num_threads(s.torch_threads)
    th.manual_seed(s.seed)
    venv = SwarmVecEnv(sim_cfg, num_arenas=s.num_arenas, seed=s.seed)
    model = make_ppo(venv, s.ppo, s.seed)
    gen_steps = model.n_steps * venv.num_envs
    if s.algo == "airl":
        net = airl_reward_net(venv.observation_space, venv.action_space, sim_cfg.task, s.ppo.gamma)
        base = net.base
        cls = AIRL
    else:
        net = base = StateRewardNet(venv.observation_space, venv.action_space, sim_cfg.task)
        cls = GAIL
    folder = tempfile.mkdtemp(prefix=f"peers_{s.algo}_")
    trainer = cls(demonstrations=demos.trajectories, demo_batch_size=s.demo_batch_size,
                  gen_replay_buffer_capacity=gen_steps, n_disc_updates_per_round=s.disc_updates,
                  venv=venv, gen_algo=model, reward_net=net, log_dir=folder,
                  disc_opt_kwargs={"lr": s.disc_lr}, gen_train_timesteps=gen_steps,
                  custom_logger=ilogger.configure(folder, format_strs=[]),
                  allow_variable_horizon=False)
    n_rounds = s.total_robot_steps // gen_steps
    progress: list[dict[str, Any]] = []
    t0, c0 = time.perf_counter(), time.process_time()

    def on_round(r: int) -> None:
        done = r + 1
        metrics = venv.finished_metrics[-s.num_arenas:]
        if done % report_every == 0 or done == n_rounds:
            head = _headline(metrics)
            row = {"round": done, "robot_steps": done * gen_steps,
                   "wall_s": round(time.perf_counter() - t0, 1), "train_metric": head}
            progress.append(row)
            log(f"[peers] {s.algo} {sim_cfg.task}: round {done}/{n_rounds}, {done * gen_steps} "
                f"robot-steps, {row['wall_s']} s, last training episodes' metric "
                f"{'-' if head is None else f'{head:.3f}'}")

    trainer.train(n_rounds * gen_steps, callback=on_round)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return AdversarialResult(s, model, base, wall, cpu, n_rounds, n_rounds * gen_steps, progress)


def _headline(metrics: list[dict[str, Any]]) -> float | None:
    """Mean task metric (swarm-train's headline) of finished training episodes."""
    from policy_node.train import headline_metric
    values = [h[1] for h in map(headline_metric, metrics) if h is not None]
    return float(np.mean(values)) if values else None
