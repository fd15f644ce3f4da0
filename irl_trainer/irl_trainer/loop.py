"""The IRL-RL loop of Section 3.2 (Fig. 3), offline on the batched embedded simulator.

    omega_0 random
    for k = 0 .. rounds-1:
        pi_k   <- PPO on the learned reward R_omega_k          (LearnedRewardEnv)
        D_k    <- states of pi_k, written as a bag, read back   (the real-data path)
        report  metrics of round k (pi_k's task score, omega_k's reward recovery, ...)
        omega_{k+1} <- BCE training on expert states vs D_k     (not after the last round)

The paper's final IRL policy is pi_{rounds-1} (select_round="last"); by default the round
whose collected states best match the expert's is returned instead (irl/selection.py).
Deviations from the paper are the fields of the Recipe (algorithm/config.py), documented
with their measurements in docs/irl.md; the recipe "paper" (IRLConfig.paper()) switches them
all to the paper. Every step the trainer node also needs is
a public function here or in irl/ taking plain arrays / sequences (initial_reward_net,
training_rows, learner_training_rows, effective_reward_form, effective_reward_baseline,
absorbs, standardisation, irl.reward_env.ppo_reward, irl.selection.select_round and
warm_start_round, irl.completion.trim_at_completion).
Every phase is timed (PhaseTimer) for bench_irl.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from epuck_sim.config import SimConfig

from . import metrics as M
from .algorithm.config import HISTORIES, OMEGA0_INITS, IRLConfig  # noqa: F401 (re-exported)
from .features import apply_mode
from .irl import adapters
from .irl.completion import trim_at_completion, trimmed_fraction
from .irl.controllers import RandomController
from .irl.reward_env import DEFAULT_POTENTIAL_WEIGHT, LearnedRewardEnv, ppo_reward
from .irl.selection import select_round, warm_start_round
from .irl.rollouts import collect_episodes
from .irl.sequences import TASK_METRIC, StateSequence, features, task_scores, true_returns
from .reward_net import (RewardNet, RewardTrainConfig, discriminator_accuracy, init_reward_net,
                         save_reward_net, torch_threads, train_reward_net)

log = logging.getLogger("swarm_irl.loop")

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


@dataclass
class ExpertData:
    """Expert demonstrations: states from bags, their features and scores."""

    sequences: list[StateSequence]
    bags: list[str]
    features: np.ndarray = field(init=False)
    continuous: np.ndarray = field(init=False)
    training: np.ndarray = field(init=False)    # rows the reward is trained on (maybe trimmed)
    trimmed_fraction: float = field(init=False, default=0.0)

    def prepare(self, mode: str, trim: bool = False) -> "ExpertData":
        self.continuous = features(self.sequences, "continuous")
        self.features = apply_mode(self.continuous, mode)
        if trim:
            trimmed = trim_at_completion(self.sequences)
            self.trimmed_fraction = trimmed_fraction(self.sequences, trimmed)
            self.training = features(trimmed, mode)
        else:
            self.training = self.features
        return self


def expand_bags(paths: list[Path]) -> list[Path]:
    """Bag directories from paths that are bags or folders of bags (sorted, one level)."""
    from .bags import is_bag
    out: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise FileNotFoundError(f"expert bag not found: {p}")
        if is_bag(p):
            out.append(p)
            continue
        inner = sorted(q for q in p.iterdir() if q.is_dir() and is_bag(q)) if p.is_dir() else []
        if not inner:
            raise ValueError(f"{p}: neither a rosbag2 directory nor a folder of them")
        out.extend(inner)
    return out


def load_expert(bags: list[Path], task: str, mode: str, trim: bool = False) -> ExpertData:
    """Read expert bags (or folders of bags) into features; errors name the bad path.

    trim: also prepare `training` rows cut at task completion (training_rows)."""
    if not bags:
        raise ValueError("no expert bags given")
    bags = expand_bags(bags)
    seqs = adapters.read_states_bags([Path(b) for b in bags], task)
    data = ExpertData(seqs, [str(b) for b in bags]).prepare(mode, trim)
    if len(data.features) < 2:
        raise ValueError(f"expert bags {', '.join(map(str, bags))} hold fewer than 2 transitions "
                         f"for task {task!r}")
    return data


def initial_reward_net(cfg: IRLConfig, expert_rows: np.ndarray,
                       random_rows: np.ndarray) -> tuple[RewardNet, dict[str, float] | None]:
    """omega_0: seeded random weights, then (omega0="random_policy") trained on expert rows vs
    the uniform-random policy's rows (both in the run's mode). Returns (net, training info)."""
    net = init_reward_net(cfg.seed)
    if cfg.omega0 != "random_policy":
        return net, None
    return net, train_reward_net(net, expert_rows, random_rows, cfg.reward_train,
                                 seed=cfg.seed + 999)


def training_rows(sequences: list[StateSequence], mode: str, trim: bool) -> np.ndarray:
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


def effective_reward_form(cfg: IRLConfig, num_boxes: int) -> str:
    """The reward form PPO uses: the logit R in every recipe (log D was a comparison only,
    docs/irl.md)."""
    return "logit"


def effective_reward_baseline(cfg: IRLConfig, num_boxes: int) -> str:
    """The PPO reward baseline: "potential" when cfg.potential_reward and the arena has boxes
    (a find task, where a level reward can be farmed by hovering), else none."""
    return "potential" if cfg.potential_reward and num_boxes > 0 else "none"


def absorbs(cfg: IRLConfig, num_boxes: int) -> bool:
    """Whether PPO's env turns the steps after task completion into absorbing states."""
    return bool(cfg.absorb_at_completion and num_boxes > 0)


@dataclass(frozen=True)
class PPOReward:
    """How PPO sees R_omega in a run: the effective options of cfg in its arena."""

    form: str
    baseline: str
    gamma: float              # PPO's discount, for the "potential" baseline
    absorb: bool
    num_boxes: int
    potential_weight: float

    @classmethod
    def of(cls, cfg: IRLConfig) -> "PPOReward":
        num_boxes = int(getattr(sim_config(cfg), "effective_num_boxes", 0) or 0)
        return cls(effective_reward_form(cfg, num_boxes), effective_reward_baseline(cfg, num_boxes),
                   cfg.gamma, absorbs(cfg, num_boxes), num_boxes,
                   float(cfg.potential_weight))

    def standardisation(self, net: RewardNet, expert_rows: np.ndarray, learner_rows: np.ndarray,
                        target_std: float) -> tuple[float, float]:
        """standardisation() of the reward PPO will see."""
        return standardisation(net, expert_rows, learner_rows, target_std, form=self.form,
                               baseline=self.baseline, gamma=self.gamma,
                               potential_weight=self.potential_weight)

    def env(self, cfg: IRLConfig, k: int, net: RewardNet, scale: float, offset: float) -> LearnedRewardEnv:
        """Round k's PPO environment: the batched simulator with this learned reward."""
        return LearnedRewardEnv(adapters.make_env(sim_config(cfg), cfg.ppo_arenas, cfg.seed + 100 * k),
                                net, cfg.task, cfg.mode, scale, offset, reward_form=self.form,
                                absorb_at_completion=self.absorb, num_boxes=self.num_boxes,
                                reward_baseline=self.baseline, reward_gamma=self.gamma,
                                potential_weight=self.potential_weight)

    def file_metadata(self, offset: float, scale: float) -> dict[str, Any]:
        """The ppo_* entries saved with a reward network (what a robot needs to reproduce it)."""
        return {"ppo_offset": offset, "ppo_scale": scale, "ppo_form": self.form,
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
    """The simulator configuration of a run (task, cfg.arena_overrides)."""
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
                 episodes: int, seed: int, goal_radius: float):
    """One complete episode per arena: task score, true return, sequences, arena records."""
    world = adapters.make_world(sim_cfg, num_arenas=episodes, seed=seed)
    rollout, arena_eps = collect_episodes(world, act, seed=seed)
    seqs = adapters.rollout_to_sequences(task, rollout,
                                         int(getattr(sim_cfg, "effective_num_boxes", 0) or 0))
    scores = sequence_scores(task, seqs, goal_radius)
    scores["env_episode_metrics"] = _mean_metrics(rollout.episode_metrics)
    return scores, seqs, rollout, arena_eps


def evaluate_policy(task: str, act: Callable[[np.ndarray], np.ndarray], sim_cfg: SimConfig,
                    episodes: int, seed: int, goal_radius: float) -> tuple[dict, np.ndarray]:
    """Scores of complete episodes and their continuous feature rows."""
    scores, seqs, _, _ = run_episodes(task, act, sim_cfg, episodes, seed, goal_radius)
    return scores, features(seqs, "continuous")


def sequence_scores(task: str, sequences: list[StateSequence], goal_radius: float) -> dict[str, Any]:
    """Task metrics of state sequences plus their mean true-reward return ("true_return")."""
    scores = task_scores(task, sequences)
    scores["true_return"] = true_returns(task, sequences, goal_radius)
    return scores


def random_policy_rows(cfg: IRLConfig) -> tuple[dict[str, Any], np.ndarray]:
    """Scores and continuous feature rows of the uniform-random policy (2 seeded episodes)."""
    sim_cfg = sim_config(cfg)
    return evaluate_policy(cfg.task, RandomController(cfg.seed), sim_cfg, episodes=2,
                           seed=cfg.seed + 7, goal_radius=sim_cfg.goal_radius)


def label0_rows(cfg: IRLConfig, history: list[np.ndarray], random_rows: np.ndarray) -> np.ndarray:
    """The label-0 set of the next reward training: learner_training_rows with cfg's options
    (random_rows: the random policy's continuous rows)."""
    return learner_training_rows(history, apply_mode(random_rows, cfg.mode), cfg.learner_history,
                                 cfg.random_negatives)


def train_round_policy(cfg: IRLConfig, k: int, net: RewardNet, offset: float, scale: float,
                       init_actor: Any, policy_dir: Path, progress: bool = False) -> Any:
    """pi_k: PPO on the batched simulator with the standardised learned reward, from
    init_actor's weights (the round warm_start_source picked) or fresh ones (None); saved as
    policy_dir/actor.safetensors."""
    env = PPOReward.of(cfg).env(cfg, k, net, scale, offset)
    actor = adapters.train_policy(make_ppo_config(cfg, k), env, init_actor, policy_dir, progress)
    actor.task = cfg.task
    actor.save(policy_dir / "actor.safetensors")
    return actor


def run_irl(cfg: IRLConfig, expert_bags: list[Path], out_dir: Path,
            progress: bool = True, write_bags: bool = True) -> dict[str, Any]:
    """Run the loop, write reward_round<k>.safetensors, policy_round<k>/, bags, metrics.json.

    torch runs single-threaded throughout: every network here is small, and on a shared
    2-core machine contended intra-op threads made updates many times slower.
    """
    with torch_threads(1):
        return _run_irl(cfg, expert_bags, out_dir, progress, write_bags)


def _run_irl(cfg: IRLConfig, expert_bags: list[Path], out_dir: Path, progress: bool,
             write_bags: bool) -> dict[str, Any]:
    from tqdm.auto import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    timer = PhaseTimer()
    torch.manual_seed(cfg.seed)
    sim_cfg = sim_config(cfg)
    goal_radius = sim_cfg.goal_radius

    trim = bool(cfg.trim_at_completion)
    pr = PPOReward.of(cfg)
    form, baseline, shaping_gamma = pr.form, pr.baseline, pr.gamma
    with timer.time("bag_io"):
        expert = load_expert(expert_bags, cfg.task, cfg.mode, trim=trim)
    expert_scores = sequence_scores(cfg.task, expert.sequences, goal_radius)
    log.info("expert: %d transitions from %d bag(s) (%d for training, %.0f %% trimmed); %s; "
             "PPO reward form %s, baseline %s", len(expert.features), len(expert.bags),
             len(expert.training), 100 * expert.trimmed_fraction, expert_scores, form, baseline)

    with timer.time("collection"):
        rnd_scores, random_rows = random_policy_rows(cfg)

    norm_rows = apply_mode(random_rows, cfg.mode)       # learner-side rows for the standardisation
    with timer.time("reward_training"):
        net, omega0_training = initial_reward_net(cfg, expert.training, norm_rows)   # omega_0
    if omega0_training is not None:
        log.info("omega_0 trained on expert vs random-policy states: %s", omega0_training)
    actor = None
    learner_history: list[np.ndarray] = []
    selection_rows: list[np.ndarray] = []              # untrimmed continuous rows of each D_k
    rounds: list[dict[str, Any]] = []
    bar = tqdm(range(cfg.rounds), desc=f"IRL {cfg.task}/{cfg.mode}", unit="round",
               disable=not progress)
    for k in bar:
        rec: dict[str, Any] = {"round": k}
        if k == 0 and omega0_training is not None:
            rec["omega0_training"] = omega0_training
        offset, scale = pr.standardisation(net, expert.training, norm_rows, cfg.reward_std)
        rec["ppo_reward"] = {"offset": offset, "scale": scale, "form": form,
                             "baseline": baseline, "gamma": shaping_gamma,
                             "absorb_at_completion": pr.absorb}
        reward_path = save_reward_net(net, out_dir / f"reward_round{k}.safetensors", cfg.task,
                                      cfg.mode, {"round": k, **pr.file_metadata(offset, scale)})
        rec["reward"] = str(reward_path)

        bar.set_postfix_str(f"PPO pi_{k}")
        log.info("round %d: PPO on R_omega_%d for %d robot-steps", k, k, cfg.robot_steps_per_round)
        j = rec["warm_start_from"] = warm_start_source(cfg, k, expert.continuous, selection_rows,
                                                       random_rows)
        init_actor = None if j is None else adapters.load_actor_policy(rounds[j]["policy"])
        policy_dir = out_dir / f"policy_round{k}"
        with timer.time("ppo"):
            actor = train_round_policy(cfg, k, net, offset, scale, init_actor, policy_dir, progress)
        rec["policy"] = str(policy_dir / "actor.safetensors")

        bar.set_postfix_str(f"collect pi_{k}")
        with timer.time("collection"):
            det = False                 # pi_k's states with its exploration noise
            seed_k = cfg.seed + 100 * k + 1
            _, sim_seqs, rollout, arena_eps = run_episodes(
                cfg.task, lambda o: actor.act(o, deterministic=det), sim_cfg,
                cfg.collect_episodes, seed_k, goal_radius)
        with timer.time("bag_io"):
            if write_bags:
                bag = adapters.write_states_bag(out_dir / "bags" / f"round{k}_learner", cfg.task,
                                                arena_eps, sim_cfg, seed=seed_k)
                learner_seqs = adapters.read_states_bags([bag], cfg.task)
                rec["bag"] = str(bag)
            else:
                learner_seqs = sim_seqs
        learner_rows = training_rows(learner_seqs, cfg.mode, trim)
        learner_history.append(learner_rows)
        selection_rows.append(features(learner_seqs, "continuous"))
        rec["learner_rows"] = {"training": int(len(learner_rows)),
                               "collected": int(len(selection_rows[-1]))}

        bar.set_postfix_str(f"evaluate pi_{k}")
        with timer.time("evaluation"):
            scores, eval_rows = evaluate_policy(cfg.task, lambda o: actor.act(o, deterministic=True),
                                                sim_cfg, cfg.eval_episodes, cfg.seed + 100 * k + 2,
                                                goal_radius)
        metric = TASK_METRIC[cfg.task]
        rec["policy_scores"] = scores
        rec["expert_scores"] = expert_scores
        rec["task_metric"] = metric
        rec["task_metric_ratio"] = M.ratio(scores[metric], expert_scores[metric])
        rec["true_return_ratio"] = M.ratio(scores["true_return"], expert_scores["true_return"])

        with timer.time("metrics"):
            rec["reward_recovery"] = reward_recovery(cfg, net, expert.continuous, eval_rows,
                                                     random_rows, goal_radius)
            if baseline != "none" or form != "logit":
                # the same comparison for the reward PPO actually optimised
                rec["ppo_reward_recovery"] = reward_recovery(
                    cfg, net, expert.continuous, eval_rows, random_rows, goal_radius,
                    {"form": form, "baseline": baseline, "gamma": shaping_gamma,
                     "potential_weight": cfg.potential_weight})
            rec["discriminator_accuracy"] = discriminator_accuracy(net, expert.training, learner_rows)
            rec["state_match"] = select_round(expert.continuous, [selection_rows[-1]], "last")["per_round"][0]

        if k < cfg.rounds - 1:
            bar.set_postfix_str(f"train omega_{k + 1}")
            with timer.time("reward_training"):
                training = label0_rows(cfg, learner_history, random_rows)
                rec["reward_training"] = train_reward_net(net, expert.training, training,
                                                          cfg.reward_train, seed=cfg.seed + k)
                norm_rows = training
            log.info("round %d: omega_%d trained, %s", k, k + 1, rec["reward_training"])
        log.info("round %d: %s=%.3f (expert %.3f, ratio %s), epic=%.3f", k, metric, scores[metric],
                 expert_scores[metric], rec["task_metric_ratio"], rec["reward_recovery"]["epic"])
        rounds.append(rec)
        selection = select_round(expert.continuous, selection_rows, cfg.select_round)
        _write_metrics(out_dir, cfg, expert, expert_scores, rnd_scores, rounds, timer,
                       selection=selection)

    with timer.time("metrics"):
        match = state_match(expert.training, learner_history, cfg.reward_train, cfg.seed)
    selection = select_round(expert.continuous, selection_rows, cfg.select_round)
    log.info("round selection (%s): pi_%d, distances %s", cfg.select_round, selection["selected"],
             [round(d, 3) for d in selection["distances"]])
    return _write_metrics(out_dir, cfg, expert, expert_scores, rnd_scores, rounds, timer, match,
                          selection)


def state_match(expert_rows: np.ndarray, learner_rows: list[np.ndarray],
                train_cfg: RewardTrainConfig, seed: int) -> dict[str, Any]:
    """How expert-like each round's states are, judged after the fact on equal terms.

    For each round a fresh discriminator (same seed, same budget) is trained on expert rows
    vs that round's collected rows; its held-out accuracy is 0.5 when the states cannot be
    told apart. Unlike the per-round discriminator_accuracy, every round faces the same
    judge. Measured: not a reliable stand-in for the task metric (searching-segmented pi_0
    scored 0.54 with no box collected), so it is reported, never used to pick a policy.
    """
    accuracies = []
    for rows in learner_rows:
        net = init_reward_net(seed + 77)
        accuracies.append(train_reward_net(net, expert_rows, rows, train_cfg, seed + 77)
                          ["holdout_accuracy"])
    return {"fresh_discriminator_holdout_accuracy": accuracies}


def standardisation(net: RewardNet, expert_rows: np.ndarray, learner_rows: np.ndarray,
                    target_std: float, form: str = "logit",
                    baseline: str = "none", gamma: float = 1.0,
                    potential_weight: float = DEFAULT_POTENTIAL_WEIGHT) -> tuple[float, float]:
    """(offset, scale) so that scale * (R - offset) has mean 0 and std target_std over an
    equal mix of expert and learner rows (the states the reward was trained to separate).

    form="log_d": the same for log sigmoid(R), but with offset 0, so the reward stays < 0
    (an absorbing state's 0 is then the best reward there is). baseline="still": the
    statistics of the still-baseline difference (reward_env.ppo_reward), offset 0 (standing
    still earns 0)."""
    n = min(len(expert_rows), len(learner_rows), 20000)
    rng = np.random.default_rng(0)
    mix = np.concatenate([expert_rows[rng.choice(len(expert_rows), n, replace=False)],
                          learner_rows[rng.choice(len(learner_rows), n, replace=False)]])
    r = ppo_reward(net, mix, form, 1.0, 0.0, baseline, gamma, potential_weight).astype(np.float64)
    std = float(r.std())
    offset = 0.0 if (form == "log_d" or baseline != "none") else float(r.mean())
    return offset, float(target_std / max(std, 1e-6))


def reward_recovery(cfg: IRLConfig, net: RewardNet, expert_rows: np.ndarray,
                    learner_rows: np.ndarray, random_rows: np.ndarray,
                    goal_radius: float, ppo_form: dict[str, Any] | None = None) -> dict[str, float]:
    """Pearson, Spearman, EPIC of R_omega vs the true reward on the coverage mix.

    ppo_form (keys form, baseline, gamma, potential_weight): score the reward as PPO sees it
    (reward_env.ppo_reward of the same net, scale 1, offset 0) instead of R_omega itself."""
    coverage = M.coverage_mix({"expert": expert_rows, "learner": learner_rows,
                               "random": random_rows}, cfg.coverage_per_source, cfg.seed)
    if ppo_form is None:
        learned = lambda f: net.reward(apply_mode(f, cfg.mode))
    else:
        learned = lambda f: ppo_reward(net, apply_mode(f, cfg.mode), ppo_form["form"], 1.0, 0.0,
                                       ppo_form["baseline"], ppo_form["gamma"],
                                       ppo_form.get("potential_weight", DEFAULT_POTENTIAL_WEIGHT))
    return M.reward_recovery(cfg.task, learned, coverage, cfg.gamma, cfg.epic_samples, cfg.seed,
                             goal_radius)


def versions() -> dict[str, str]:
    """Versions of the packages that shape the results."""
    from importlib import metadata
    out = {}
    for name in ("epuck_sim", "policy_node", "irl_trainer", "torch", "numpy", "pymunk"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "unknown"
    return out


def _write_metrics(out_dir: Path, cfg: IRLConfig, expert: ExpertData, expert_scores: dict,
                   random_scores: dict, rounds: list[dict], timer: PhaseTimer,
                   match: dict[str, Any] | None = None,
                   selection: dict[str, Any] | None = None) -> dict[str, Any]:
    selected = selection["selected"] if selection else None
    result = {"task": cfg.task, "mode": cfg.mode, "config": cfg.to_dict(), "versions": versions(),
              "expert": {"bags": expert.bags, "transitions": int(len(expert.features)),
                         "training_transitions": int(len(expert.training)),
                         "trimmed_fraction": expert.trimmed_fraction,
                         "scores": expert_scores},
              "random_policy_scores": random_scores,
              "rounds": rounds, "final": _final(rounds, selected=selected),
              "last_round": _final(rounds),
              "round_selection": selection or {}, "state_match": match or {},
              "timing_s": {k: round(v, 3) for k, v in timer.totals.items()}}
    path = out_dir / "metrics.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(jsonable(result), indent=2, sort_keys=False))
    tmp.replace(path)
    return result


def _final(rounds: list[dict], first: dict | None = None,
           selected: int | None = None) -> dict[str, Any]:
    """Summary of the returned round (selected, else the last) and the omega_0 policy's score."""
    if not rounds:
        return {}
    last = rounds[selected] if selected is not None and selected < len(rounds) else rounds[-1]
    first = first or rounds[0]
    metric = last["task_metric"]
    return {"round": last["round"], "policy_path": last["policy"], "task_metric": metric,
            "policy": last["policy_scores"][metric],
            "expert": last["expert_scores"][metric],
            "omega0_policy": first["policy_scores"][metric],
            "task_metric_ratio": last["task_metric_ratio"],
            "true_return_ratio": last["true_return_ratio"],
            **{k: last["reward_recovery"][k] for k in ("pearson", "spearman", "epic")},
            "discriminator_accuracy": last["discriminator_accuracy"],
            "last_round_policy": rounds[-1]["policy_scores"][metric]}


def _mean_metrics(items: list[dict]) -> dict[str, float]:
    """Mean of each numeric field over episode-metric dicts (None and lists skipped)."""
    numeric = (int, float, bool, np.number)
    keys = {k for d in items for k, v in d.items() if isinstance(v, numeric)}
    return {k: float(np.mean([float(d[k]) for d in items if isinstance(d.get(k), numeric)]))
            for k in sorted(keys)}


def jsonable(x: Any) -> Any:
    """x with numpy scalars as Python numbers, paths as strings, NaN/inf as None (JSON-ready)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x
