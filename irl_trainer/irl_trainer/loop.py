"""The steps of the IRL-RL loop (Section 3.2, Fig. 3).

The rounds themselves are algorithm/rounds.py, once for offline and live runs (and its
run_irl, the offline entry point); this module imports neither it nor the collectors, and
holds the steps a round is made of, each a function on plain arrays or trajectories:
loading the expert (load_expert: bags -> ExpertData with the arena and the completeness
accounts), omega_0 (initial_reward_net), the reward-training rows (training_rows,
label0_rows), how PPO sees R_omega (PPOReward, standardisation), pi_k's PPO
(train_round_policy), rollouts and scores (run_episodes, evaluate_policy, sequence_scores),
reward recovery and the after-the-fact state match.

The paper's final IRL policy is pi_{rounds-1} (select_round="last"); by default the round
whose collected states best match the expert's is returned instead (irl/selection.py).
Deviations from the paper are the fields of the Recipe (algorithm/config.py), documented
with their measurements in docs/irl.md; the recipe "paper" (IRLConfig.paper()) switches them
all to the paper. Every phase is timed (PhaseTimer) for bench_irl.
"""
from __future__ import annotations

import dataclasses
import logging
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task

from . import metrics as M
from .bags.digest import bag_sha256
from .algorithm.config import HISTORIES, IRLConfig
from policy_node.irl_features import apply_mode
from .irl import adapters
from .irl.completion import trim_at_completion, trimmed_fraction
from .irl.reward_env import DEFAULT_POTENTIAL_WEIGHT, LearnedRewardEnv, ppo_reward
from .irl.selection import warm_start_round
from .irl.rollouts import collect_episodes
from .data.types import Trajectory
from .irl.sequences import features, task_scores, true_returns
from .reward_net import RewardNet, RewardTrainConfig, init_reward_net, train_reward_net

logger = logging.getLogger("swarm_irl.loop")

class PhaseTimer:
    """Accumulates wall time per named phase."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = defaultdict(float)

    def time(self, phase: str):
        timer = self

        class _Ctx:
            def __enter__(self):
                self.t0 = time.perf_counter()

            def __exit__(self, *exc):
                timer.totals[phase] += time.perf_counter() - self.t0
                return False

        return _Ctx()

    def rounded(self) -> dict[str, float]:
        """{phase: seconds} rounded to ms (metrics.json's timing_s)."""
        return {k: round(v, 3) for k, v in self.totals.items()}


@dataclass
class ExpertData:
    """Expert demonstrations: trajectories from bags, the arena they describe, their
    completeness accounts, features and scores."""

    sequences: list[Any]
    bags: list[str]
    arena: Any = None                          # data.types.Arena of the bags
    accounts: list[Any] = field(default_factory=list)   # data.loader.BagAccount per bag
    bag_sha256: dict[str, str] = field(default_factory=dict)
    features: np.ndarray = field(init=False)
    continuous: np.ndarray = field(init=False)
    training: np.ndarray = field(init=False)    # rows the reward is trained on (maybe trimmed)
    trimmed_fraction: float = field(init=False, default=0.0)
    scores: dict[str, Any] = field(init=False, default_factory=dict)

    def prepare(self, task: str, mode: str, trim: bool = False) -> "ExpertData":
        self.continuous = features(self.sequences, "continuous")
        self.features = apply_mode(self.continuous, mode)
        if trim:
            trimmed = trim_at_completion(self.sequences)
            self.trimmed_fraction = trimmed_fraction(self.sequences, trimmed)
            self.training = features(trimmed, mode)
        else:
            self.training = self.features
        radius = self.arena.goal_radius if self.arena is not None else SimConfig().goal_radius
        self.scores = sequence_scores(task, self.sequences, radius)
        return self

    def summary(self) -> dict[str, Any]:
        """The metrics.json "expert" entry."""
        return {"bags": list(self.bags), "bag_sha256": dict(self.bag_sha256),
                "transitions": int(len(self.features)),
                "training_transitions": int(len(self.training)),
                "trimmed_fraction": self.trimmed_fraction, "scores": self.scores,
                "robot_episodes": len(self.sequences),
                "accounts": [a.to_dict() for a in self.accounts]}

    def account_lines(self) -> list[str]:
        """Log lines: what the bags hold and what the loader left out."""
        lines = [f"expert: {len(self.features)} transitions from {len(self.sequences)} complete "
                 f"robot-episodes in {len(self.bags)} bag(s) ({len(self.training)} for training, "
                 f"{100 * self.trimmed_fraction:.0f} % trimmed); {self.scores}"]
        lines += [f"expert {acc.summary()}" for acc in self.accounts]
        return lines


def expand_bags(paths: list[Path]) -> list[Path]:
    """Bag directories from paths that are bags or folders of bags (sorted, one level).

    In a folder, a sub-directory that is not a bag (no metadata.yaml and no .mcap file) is
    skipped with a warning naming it; files are ignored (a folder holding an .mcap file is
    itself a bag)."""
    from .bags import is_bag
    out: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"expert bag not found: {p}")
        if is_bag(p):
            out.append(p)
            continue
        inner = []
        for q in sorted(p.iterdir()) if p.is_dir() else []:
            if q.is_dir() and is_bag(q):
                inner.append(q)
            elif q.is_dir():
                logger.warning("expert folder %s: skipping %s: not a rosbag2 directory (no "
                               "metadata.yaml and no .mcap file)", p, q)
        if not inner:
            raise ValueError(f"{p}: neither a rosbag2 directory nor a folder of them")
        out.extend(inner)
    return out


def load_expert(bags: list[Path], task: str, mode: str, trim: bool = False,
                invalid: str = "refuse") -> ExpertData:
    """Read expert bags (or folders of bags) into features, with their arena and accounts;
    errors name the bad path. trim: also prepare `training` rows cut at task completion;
    invalid="drop": steps with invalid values are dropped (and counted) instead of refused."""
    if not bags:
        raise ValueError("no expert bags given")
    bags = expand_bags(bags)
    trajectories, arena, accounts = adapters.read_demonstrations([Path(b) for b in bags], task, invalid)
    data = ExpertData(trajectories, [str(b) for b in bags], arena, accounts,
                      {str(b): bag_sha256(Path(b)) for b in bags}).prepare(task, mode, trim)
    if len(data.features) < 2:
        raise ValueError(f"expert bags {', '.join(map(str, bags))} hold fewer than 2 transitions "
                         f"for task {task!r}")
    return data


def arena_overrides(cfg: IRLConfig) -> dict[str, Any]:
    """The explicit SimConfig overrides of the learner's arena (logged and recorded)."""
    return dict(cfg.arena_overrides)


def initial_reward_net(cfg: IRLConfig, expert_rows: np.ndarray,
                       random_rows: np.ndarray) -> tuple[RewardNet, dict[str, float] | None]:
    """omega_0: seeded random weights, then (omega0="random_policy") trained on expert rows vs
    the uniform-random policy's rows (both in the run's mode). Returns (net, training info)."""
    net = init_reward_net(cfg.seed, cfg.reward_net)
    if cfg.omega0 != "random_policy":
        return net, None
    return net, train_reward_net(net, expert_rows, random_rows, cfg.reward_train,
                                 seed=cfg.seed + 999)


def training_rows(sequences: list[Trajectory], mode: str, trim: bool) -> np.ndarray:
    """Feature rows the reward network trains on: the sequences, cut at task completion
    (all of an arena's boxes found, from flags and the description's box count) when trim."""
    return features(trim_at_completion(sequences) if trim else sequences, mode)


def learner_training_rows(history: list[np.ndarray], random_rows: np.ndarray | None,
                          learner_history: str = "all", random_negatives: bool = True) -> np.ndarray:
    """The label-0 set for omega_{k+1}: every round's rows ("all") or the last round's, plus
    the random-policy rows (already in the run's mode) when random_negatives."""
    if not history:
        raise ValueError("learner_training_rows needs at least one round of learner rows")
    if learner_history not in HISTORIES:
        raise ValueError(f"learner_history must be one of {HISTORIES}")
    parts = list(history) if learner_history == "all" else [history[-1]]
    if random_negatives and random_rows is not None and len(random_rows):
        parts.append(np.asarray(random_rows, dtype=np.float32))
    return np.concatenate(parts)


def potential_shaped(cfg: IRLConfig, num_boxes: int) -> bool:
    """Whether PPO sees the potential-shaped reward: cfg.potential_reward and the arena has
    boxes (a find task, where a level reward can be farmed by hovering); else R itself."""
    return bool(cfg.potential_reward and num_boxes > 0)


def absorbs(cfg: IRLConfig, num_boxes: int) -> bool:
    """Whether PPO's env turns the steps after task completion into absorbing states."""
    return bool(cfg.absorb_at_completion and num_boxes > 0)


@dataclass(frozen=True)
class PPOReward:
    """How PPO sees R_omega in a run: the effective options of cfg in its arena."""

    potential: bool           # potential-shaped reward (else R itself)
    gamma: float              # PPO's discount, for the potential shaping
    absorb: bool
    num_boxes: int
    potential_weight: float

    @classmethod
    def of(cls, cfg: IRLConfig, sim_cfg: SimConfig) -> "PPOReward":
        """The options in effect for the learner's simulator sim_cfg."""
        num_boxes = int(getattr(sim_cfg, "effective_num_boxes", 0) or 0)
        return cls(potential_shaped(cfg, num_boxes), cfg.gamma, absorbs(cfg, num_boxes), num_boxes,
                   float(cfg.potential_weight))

    def standardisation(self, net: RewardNet, expert_rows: np.ndarray, learner_rows: np.ndarray,
                        target_std: float) -> tuple[float, float]:
        """standardisation() of the reward PPO will see."""
        return standardisation(net, expert_rows, learner_rows, target_std,
                               potential=self.potential, gamma=self.gamma,
                               potential_weight=self.potential_weight)

    @property
    def baseline(self) -> str:
        """The name records and reward files keep for the reward's shape: "potential" or
        "none" (the key predates the removal of the comparison-only variants)."""
        return "potential" if self.potential else "none"

    def to_dict(self) -> dict[str, Any]:
        """The record's ppo_reward entry (beside offset and scale). "form" is always "logit"
        and "baseline" names the shape, so runs recorded before and after read alike."""
        return {"form": "logit", "baseline": self.baseline, "gamma": self.gamma,
                "absorb": self.absorb, "num_boxes": self.num_boxes,
                "potential_weight": self.potential_weight}

    def env(self, cfg: IRLConfig, k: int, sim_cfg: SimConfig, net: RewardNet, scale: float,
            offset: float) -> LearnedRewardEnv:
        """Round k's PPO environment: the learner's batched simulator with this learned reward."""
        return LearnedRewardEnv(adapters.make_env(sim_cfg, cfg.ppo_arenas, cfg.seed + 100 * k),
                                net, cfg.task, cfg.mode, scale, offset,
                                absorb_at_completion=self.absorb, num_boxes=self.num_boxes,
                                potential=self.potential, reward_gamma=self.gamma,
                                potential_weight=self.potential_weight)

    def file_metadata(self, offset: float, scale: float) -> dict[str, Any]:
        """The ppo_* entries saved with a reward network (what a robot needs to reproduce it)."""
        return {"ppo_offset": offset, "ppo_scale": scale, "ppo_form": "logit",
                "ppo_baseline": self.baseline, "ppo_gamma": self.gamma,
                "ppo_potential_weight": self.potential_weight,
                "ppo_absorb_at_completion": self.absorb}


def warm_start_source(cfg: IRLConfig, k: int, expert_rows: np.ndarray,
                      selection_rows: list[np.ndarray], random_rows: np.ndarray) -> int | None:
    """The earlier round whose policy pi_k starts from, or None for fresh weights: with
    warm_start, the most expert-like earlier round if it beats the random policy
    (irl.selection.warm_start_round)."""
    if k == 0 or not cfg.warm_start:
        return None
    return warm_start_round(expert_rows, selection_rows, random_rows,
                            first=1 if cfg.omega0 == "random" else 0)


def sim_config(cfg: IRLConfig) -> SimConfig:
    """A simulator from the configuration alone (task, cfg.arena_overrides): what
    demonstrations for tests are recorded in. A run's learner uses the expert bags' arena
    with the overrides instead (algorithm.collectors.learner_sim_config)."""
    return SimConfig(task=cfg.task, **cfg.arena_overrides)


def make_ppo_config(cfg: IRLConfig, round_index: int) -> Any:
    """PPOConfig of one round: the round budget, K epochs, a per-round seed."""
    from policy_node.ppo.config import PPOConfig
    fields = {f.name for f in dataclasses.fields(PPOConfig)}
    kwargs: dict[str, Any] = {"total_robot_steps": cfg.robot_steps_per_round,
                              "epochs": cfg.ppo_epochs, "seed": cfg.seed + 1000 * round_index}
    # keep the action-noise decay proportional to the round's budget (Table 1 scaling)
    if "action_std_decay_every" in fields:
        kwargs["action_std_decay_every"] = max(1, cfg.robot_steps_per_round // 10)
    for name in ("eval_every", "checkpoint_every"):
        if name in fields:
            kwargs[name] = 0
    kwargs.update(cfg.ppo)          # keys checked against PPOConfig by IRLConfig
    return PPOConfig(**kwargs)


def run_episodes(task: str, act: Callable[[np.ndarray], np.ndarray], sim_cfg: SimConfig,
                 episodes: int, seed: int):
    """One complete episode per arena: scores, trajectories, rollout, arena records."""
    world = adapters.make_world(sim_cfg, num_arenas=episodes, seed=seed)
    rollout, arena_eps = collect_episodes(world, act, seed=seed)
    seqs = list(rollout.sequences)
    scores = sequence_scores(task, seqs, sim_cfg.goal_radius)
    scores["env_episode_metrics"] = _mean_metrics(rollout.episode_metrics)
    return scores, seqs, rollout, arena_eps


def evaluate_policy(task: str, act: Callable[[np.ndarray], np.ndarray], sim_cfg: SimConfig,
                    episodes: int, seed: int) -> tuple[dict, np.ndarray]:
    """Scores of complete episodes in sim_cfg and their continuous feature rows."""
    scores, seqs, _, _ = run_episodes(task, act, sim_cfg, episodes, seed)
    return scores, features(seqs, "continuous")


def sequence_scores(task: str, sequences: list[Any], goal_radius: float) -> dict[str, Any]:
    """Task metrics of trajectories plus their mean true-reward return ("true_return")."""
    scores = task_scores(task, sequences)
    scores["true_return"] = true_returns(task, sequences, goal_radius)
    return scores


def random_policy_rows(cfg: IRLConfig, sim_cfg: SimConfig) -> tuple[dict[str, Any], np.ndarray]:
    """Scores and continuous feature rows of the uniform-random policy (2 seeded episodes)."""
    return evaluate_policy(cfg.task, get_task(cfg.task).random_controller(cfg.seed), sim_cfg, episodes=2,
                           seed=cfg.seed + 7)


def label0_rows(cfg: IRLConfig, history: list[np.ndarray], random_rows: np.ndarray) -> np.ndarray:
    """The label-0 set of the next reward training: learner_training_rows with cfg's options
    (random_rows: the random policy's continuous rows)."""
    return learner_training_rows(history, apply_mode(random_rows, cfg.mode), cfg.learner_history,
                                 cfg.random_negatives)


def train_round_policy(cfg: IRLConfig, k: int, sim_cfg: SimConfig, net: RewardNet, offset: float,
                       scale: float, init_actor: Any, policy_dir: Path, progress: bool = False) -> Any:
    """pi_k: PPO on the learner's batched simulator with the standardised learned reward, from
    init_actor's weights (the round warm_start_source picked) or fresh ones (None); saved
    (through a rename) as policy_dir/actor.safetensors. PPO seeds itself from
    make_ppo_config's per-round seed."""
    env = PPOReward.of(cfg, sim_cfg).env(cfg, k, sim_cfg, net, scale, offset)
    actor = adapters.train_policy(make_ppo_config(cfg, k), env, init_actor, policy_dir, progress)
    actor.task = cfg.task
    actor.save(policy_dir / "actor.safetensors")        # atomic (epuck_sim.files)
    return actor


def state_match(expert_rows: np.ndarray, learner_rows: list[np.ndarray],
                train_cfg: RewardTrainConfig, seed: int, arch: str) -> dict[str, Any]:
    """How expert-like each round's states are, judged after the fact on equal terms.

    For each round a fresh discriminator (same seed, same budget, the run's reward
    architecture arch) is trained on expert rows
    vs that round's collected rows; its held-out accuracy is 0.5 when the states cannot be
    told apart. Unlike the per-round discriminator_accuracy, every round faces the same
    judge. Measured: not a reliable stand-in for the task metric (searching-segmented pi_0
    scored 0.54 with no box collected), so it is reported, never used to pick a policy.
    """
    accuracies = []
    for rows in learner_rows:
        net = init_reward_net(seed + 77, arch)
        accuracies.append(train_reward_net(net, expert_rows, rows, train_cfg, seed + 77)
                          ["holdout_accuracy"])
    return {"fresh_discriminator_holdout_accuracy": accuracies}


def standardisation(net: RewardNet, expert_rows: np.ndarray, learner_rows: np.ndarray,
                    target_std: float, potential: bool = False, gamma: float = 1.0,
                    potential_weight: float = DEFAULT_POTENTIAL_WEIGHT) -> tuple[float, float]:
    """(offset, scale) so that scale * (R - offset) has mean 0 and std target_std over an
    equal mix of expert and learner rows (the states the reward was trained to separate).

    potential: the std of the potential-shaped reward (reward_env.ppo_reward), offset 0 (a
    constant offset would break the shaping's telescoping; standing still earns 0)."""
    n = min(len(expert_rows), len(learner_rows), 20000)
    rng = np.random.default_rng(0)
    mix = np.concatenate([expert_rows[rng.choice(len(expert_rows), n, replace=False)],
                          learner_rows[rng.choice(len(learner_rows), n, replace=False)]])
    r = ppo_reward(net, mix, 1.0, 0.0, potential, gamma, potential_weight).astype(np.float64)
    std = float(r.std())
    offset = 0.0 if potential else float(r.mean())
    return offset, float(target_std / max(std, 1e-6))


def reward_recovery(cfg: IRLConfig, net: RewardNet, expert_rows: np.ndarray,
                    learner_rows: np.ndarray, random_rows: np.ndarray,
                    goal_radius: float, shaped: "PPOReward | None" = None) -> dict[str, float]:
    """Pearson, Spearman, EPIC of R_omega vs the true reward on the coverage mix.

    shaped: score the potential-shaped reward PPO sees (reward_env.ppo_reward of the same net
    with shaped's gamma and potential_weight, scale 1, offset 0) instead of R_omega itself."""
    key = "ppo" if shaped is not None else "reward"
    return reward_recoveries(cfg, net, expert_rows, learner_rows, random_rows, goal_radius,
                             shaped)[key]


def reward_recoveries(cfg: IRLConfig, net: RewardNet, expert_rows: np.ndarray,
                      learner_rows: np.ndarray, random_rows: np.ndarray, goal_radius: float,
                      shaped: "PPOReward | None" = None) -> dict[str, dict[str, float]]:
    """reward_recovery of R_omega ("reward") and, with shaped, of the potential-shaped reward
    PPO sees ("ppo"), on one coverage mix: the true reward is canonicalised once for both."""
    from .irl.learned_reward import LearnedReward
    coverage = M.coverage_mix({"expert": expert_rows, "learner": learner_rows,
                               "random": random_rows}, cfg.coverage_per_source, cfg.seed)
    learned = {"reward": LearnedReward(net, cfg.mode)}
    if shaped is not None:
        learned["ppo"] = LearnedReward(net, cfg.mode, (shaped.gamma, shaped.potential_weight))
    return M.reward_recoveries(cfg.task, learned, coverage, cfg.gamma, cfg.epic_samples, cfg.seed,
                               goal_radius)


def _mean_metrics(items: list[dict]) -> dict[str, float]:
    """Mean of each numeric field over episode-metric dicts (None and lists skipped)."""
    numeric = (int, float, bool, np.number)
    keys = {k for d in items for k, v in d.items() if isinstance(v, numeric)}
    return {k: float(np.mean([float(d[k]) for d in items if isinstance(d.get(k), numeric)]))
            for k in sorted(keys)}
