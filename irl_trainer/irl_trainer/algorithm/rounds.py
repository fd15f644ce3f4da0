"""The IRL-RL rounds (Section 3.2, Fig. 3), once, for offline and live runs alike.

    omega_0 random (or trained on expert vs random-policy states)
    for k = 0 .. rounds-1:                                     run_round(k, ...)
        pi_k        <- PPO on R_omega_k in the learner's simulator
        D_k         <- collector: pi_k's episodes as a bag, read back with the loader
        score pi_k  deterministic evaluation in the learner's simulator at the expert's
                    episode length (task_metric_ratio, true_return_ratio), plus the
                    collected states' own scores (collected_scores)
        omega_{k+1} <- BCE on expert states vs D_k (and history), unless k is the last

The collector is the only difference between an offline run (SimCollector) and a live one
(LiveCollector); the records, metrics.json and the report are the same code for both.

Resume. metrics.json (written by atomic rename after every round) is the run's state: its
configuration, the finished rounds and the sha256 of every file a later round reuses
(reward, policy, bag, omega_{k+1}). Running the same command into the same out_dir
continues after the last finished round: the files are checked against their recorded
hashes (a mismatch refuses, naming the file), the expert bags too, and a different
configuration is refused naming the differing fields; fresh=True moves the old run aside
into out_dir/superseded_<n>/ and starts again. A round cut short is redone from its start
(its half-written bag moved to bags/aborted/). Every random draw of round k comes from
seeds derived from (seed, k), never from a generator carried across rounds, so a resumed
run ends with the same metrics as an uninterrupted one.

Ctrl-C / SIGTERM: metrics.json says status "interrupted after round k" (no "final" entry)
and the exception propagates (swarm-irl exits 130).

Paths in metrics.json are relative to the run directory for the run's own files and absolute
for the expert bags (algorithm/run_paths.py), so a copied or moved run directory names its
own files. An older metrics.json (paths as the run was given them) is upgraded when resumed.
"""
from __future__ import annotations

import json
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
from policy_node.reward_arch import DEFAULT_ARCH, get_arch

from epuck_sim.tasks import get_task
from epuck_sim.files import json_round_trip, write_json
from epuck_sim.provenance import package_versions
from policy_node.ppo.checkpoint import ResumeError  # one "cannot continue this run" error, PPO and IRL

from .. import loop as L
from .. import metrics as M
from ..bags.digest import sha256_file
from ..irl.selection import select_round
from ..irl.sequences import features
from ..reward_net import (RewardNet, average_reward_nets, discriminator_accuracy, load_reward_net,
                          save_reward_net, torch_threads, train_reward_net)
from ..data.types import complete_episodes
from . import run_paths
from .collectors import Collected, Collector, SimCollector, evaluation_sim_config, learner_sim_config
from .config import IRLConfig

METRICS_FILE, RUN_FORMAT = run_paths.METRICS_FILE, run_paths.RUN_FORMAT

Log = Callable[[str], None]


@dataclass
class RunContext:
    """What every round of a run shares: configuration, expert, learner's simulator, log."""

    cfg: Any                      # IRLConfig
    out_dir: Path
    expert: Any                   # loop.ExpertData
    sim_cfg: Any                  # the learner's SimConfig (PPO and collection)
    eval_cfg: Any                 # the same at the expert's episode length (evaluation)
    ppo_reward: Any               # loop.PPOReward
    random_scores: dict[str, Any]
    random_rows: np.ndarray       # continuous rows of the uniform-random policy
    log: Log
    timer: Any                    # loop.PhaseTimer
    progress: bool = False


@dataclass
class Carry:
    """What round k takes from the rounds before it (rebuilt from their files on resume)."""

    net: RewardNet                # omega_k, the discriminator (trained on in place)
    norm_rows: np.ndarray         # the label-0 rows omega_k was trained on (standardisation)
    omegas: list[RewardNet] = field(default_factory=list)   # copies of omega_0 .. omega_{k-1}
    history: list[np.ndarray] = field(default_factory=list)          # D_j training rows
    selection_rows: list[np.ndarray] = field(default_factory=list)   # D_j continuous rows
    records: list[dict[str, Any]] = field(default_factory=list)
    omega0_training: dict[str, float] | None = None   # how omega_0 was trained (round 0 only)


# ---------------------------------------------------------------------------- one round

def run_round(k: int, ctx: RunContext, carry: Carry, collector: Collector) -> dict[str, Any]:
    """Round k: PPO, collection, scores, omega_{k+1}; returns the round's record."""
    cfg, out, timer = ctx.cfg, ctx.out_dir, ctx.timer
    pr = ctx.ppo_reward
    t_round, phases_before = time.perf_counter(), dict(timer.totals)
    rec: dict[str, Any] = {"round": k}
    net = round_reward_net(carry, cfg.reward_average)      # what PPO sees: omega_k or an average
    with timer.time("reward_training"):
        offset, scale = pr.standardisation(net, ctx.expert.training, carry.norm_rows,
                                           cfg.reward_std)
    rec["ppo_reward"] = {"offset": offset, "scale": scale, **pr.to_dict()}
    averaged = list(range(max(0, k - cfg.reward_average + 1), k + 1))
    if len(averaged) > 1:
        rec["ppo_reward"]["averaged_omegas"] = averaged
        ctx.log(f"round {k}: PPO's reward is the parameter average of omega_{averaged}")
    meta = {"round": k, **pr.file_metadata(offset, scale)}
    if len(averaged) > 1:
        meta["averaged_omegas"] = averaged
    reward_path = save_reward_net(net, out / f"reward_round{k}.safetensors", cfg.task,
                                     cfg.mode, meta)
    rec["reward"] = run_paths.store(reward_path, out)

    j = rec["warm_start_from"] = L.warm_start_source(cfg, k, ctx.expert.continuous,
                                                     carry.selection_rows, ctx.random_rows)
    init_actor = None
    if j is not None:
        from ..irl import adapters
        init_actor = adapters.load_actor_policy(run_paths.in_run(out, carry.records[j]["policy"]))
        ctx.log(f"round {k}: PPO starts from pi_{j}'s weights (warm_start={cfg.warm_start!r})")
    ctx.log(f"round {k}: PPO on R_omega_{k} for {cfg.robot_steps_per_round} robot-steps")
    policy_dir = out / f"policy_round{k}"
    t = time.perf_counter()
    with timer.time("ppo"):
        L.train_round_policy(cfg, k, ctx.sim_cfg, net, offset, scale, init_actor,
                             policy_dir, ctx.progress)
    ppo_s = time.perf_counter() - t
    policy_path = policy_dir / "actor.safetensors"
    rec["policy"] = run_paths.store(policy_path, out)

    with timer.time("collection"):
        got: Collected = collector.collect(k, ctx, policy_path, reward_path)

    # Scoring pi_k and omega_k needs neither D_k nor its bag: it runs while a background
    # collector still writes and reads the bag (Collected.wait below).
    from ..irl import adapters
    actor = adapters.load_actor_policy(policy_path)
    with timer.time("evaluation"):
        scores, eval_rows = L.evaluate_policy(cfg.task, lambda o: actor.act(o, deterministic=True),
                                              ctx.eval_cfg, cfg.eval_episodes,
                                              evaluation_seed(cfg.seed, k))
    with timer.time("metrics"):
        # with the potential shaping, the same comparison for the reward PPO actually optimised
        recovery = L.reward_recoveries(cfg, net, ctx.expert.continuous, eval_rows, ctx.random_rows,
                                       ctx.eval_cfg.goal_radius, pr if pr.potential else None)
    t = time.perf_counter()
    with timer.time("collection"):
        got.wait()
    wait_s = time.perf_counter() - t
    if got.bag is not None:
        rec["bag"] = run_paths.store(got.bag, out)
    rec["collection"] = got.info
    learner = got.trajectories
    if not learner:
        raise ValueError(f"round {k}: the collector returned no complete episode")
    rows = L.training_rows(learner, cfg.mode, cfg.trim_at_completion)
    carry.history.append(rows)
    carry.selection_rows.append(features(learner, "continuous"))
    rec["learner_rows"] = {"training": int(len(rows)), "collected": int(len(carry.selection_rows[-1])),
                           "robot_episodes": len(learner)}

    metric = get_task(cfg.task).metric
    expert_scores = ctx.expert.scores
    collected = L.sequence_scores(cfg.task, learner, ctx.eval_cfg.goal_radius)
    rec.update({"policy_scores": scores, "collected_scores": collected,
                "expert_scores": expert_scores, "task_metric": metric,
                "task_metric_ratio": M.ratio(scores[metric], expert_scores[metric]),
                "true_return_ratio": M.ratio(scores["true_return"], expert_scores["true_return"]),
                "collected_task_metric_ratio": M.ratio(collected[metric], expert_scores[metric])})

    with timer.time("metrics"):
        rec["reward_recovery"] = recovery["reward"]
        if pr.potential:
            rec["ppo_reward_recovery"] = recovery["ppo"]
        rec["discriminator_accuracy"] = discriminator_accuracy(carry.net, ctx.expert.training, rows)
        rec["state_match"] = select_round(ctx.expert.continuous, [carry.selection_rows[-1]], "last")["per_round"][0]

    nxt: Path | None = None
    if k < cfg.rounds - 1:
        with timer.time("reward_training"):
            training = L.label0_rows(cfg, carry.history, ctx.random_rows)
            carry.omegas.append(carry.net.copy())
            rec["reward_training"] = train_reward_net(carry.net, ctx.expert.training, training,
                                                      cfg.reward_train, seed=reward_seed(cfg.seed, k),
                                                      grad_penalty=cfg.grad_penalty)
            carry.norm_rows = training
        nxt = save_reward_net(carry.net, out / f"omega{k + 1}.safetensors", cfg.task, cfg.mode,
                                 {"round": k + 1, "trained_after_round": k})
        rec["next_reward"] = run_paths.store(nxt, out)
        ctx.log(f"round {k}: omega_{k + 1} trained, holdout accuracy "
                f"{rec['reward_training']['holdout_accuracy']:.3f}")
    rec["artefacts"] = artefact_hashes(out, [reward_path, policy_path, got.bag, nxt])
    # per phase this round (collection includes collection_wait: the wait for the bag)
    rec["timing_s"] = {"round": round(time.perf_counter() - t_round, 3), "ppo": round(ppo_s, 3),
                       **{name: round(total - phases_before.get(name, 0.0), 3)
                          for name, total in timer.totals.items() if name != "ppo"},
                       "collection_wait": round(wait_s, 3)}
    rr, t = rec["reward_recovery"], rec["timing_s"]
    ctx.log(f"round {k}: {metric}={scores[metric]:.3f} (expert {expert_scores[metric]:.3f}, ratio "
            f"{_fmt(rec['task_metric_ratio'])}; collected {collected[metric]:.3f}), "
            f"epic={rr['epic']:.3f} +- {rr['epic_se']:.3f}; {t['round']:.1f} s: PPO {t['ppo']:.1f}, "
            f"collection {t.get('collection', 0.0):.1f} (waiting for the bag {t['collection_wait']:.1f}), "
            f"evaluation {t.get('evaluation', 0.0):.1f}, metrics {t.get('metrics', 0.0):.1f}, "
            f"reward training {t.get('reward_training', 0.0):.1f}")
    carry.records.append(rec)
    return rec


def round_reward_net(carry: Carry, average: int) -> RewardNet:
    """The reward of round k: omega_k itself (average 1), else the parameter average of
    omega_{k-average+1} .. omega_k (reward_net.average_reward_nets)."""
    if average <= 1:
        return carry.net
    return average_reward_nets([*carry.omegas[-(average - 1):], carry.net])


def evaluation_seed(seed: int, k: int) -> int:
    """Seed of round k's deterministic evaluation episodes."""
    return int(seed) + 100 * int(k) + 2


def reward_seed(seed: int, k: int) -> int:
    """Seed of the reward training at the end of round k (omega_{k+1})."""
    return int(seed) + int(k)


# ---------------------------------------------------------------------------- the run

def run(cfg: Any, expert: Any, out_dir: Path, collector: Collector, *, fresh: bool = False,
        progress: bool = False, log: Log | None = None, timer: Any = None) -> dict[str, Any]:
    """Run (or resume) all rounds into out_dir; returns the metrics.json dict.

    expert: loop.ExpertData (with arena and completeness accounts); timer: a loop.PhaseTimer
    that already holds earlier phases of the run (e.g. reading the expert bags). torch runs
    single-threaded throughout: every network here is small, and on a shared 2-core machine
    contended intra-op threads made updates many times slower.
    """
    with torch_threads(1), _sigterm_as_interrupt():
        return _run(cfg, expert, Path(out_dir), collector, fresh, progress, log or _log, timer)


def _log(text: str) -> None:
    import logging
    logging.getLogger("swarm_irl.rounds").info(text)


def _run(cfg: Any, expert: Any, out_dir: Path, collector: Collector, fresh: bool, progress: bool,
         log: Log, timer: Any) -> dict[str, Any]:
    out_dir.mkdir(parents=True, exist_ok=True)
    timer = timer if timer is not None else L.PhaseTimer()
    overrides = dict(L.arena_overrides(cfg))
    sim_cfg = learner_sim_config(expert.arena, overrides)
    eval_cfg = evaluation_sim_config(sim_cfg, expert.arena.episode_steps)
    head = {"format": RUN_FORMAT, run_paths.FIELD: run_paths.RUN_DIRECTORY, "task": cfg.task,
            "mode": cfg.mode, "config": cfg.to_dict(), "collector": collector.describe(),
            "arena": {"bags": expert.arena.to_dict(), "overrides": overrides,
                      "learner": sim_cfg.to_dict(), "evaluation_episode_steps": eval_cfg.episode_steps},
            "expert": run_paths.expert_entry(expert.summary(), out_dir)}
    if overrides:
        log(f"learner's arena: the bags' arena with overrides {overrides}")
    log(f"learner's simulator: {sim_cfg.task}, {sim_cfg.num_robots} robots, goal "
        f"{tuple(sim_cfg.goal_center)} r {sim_cfg.goal_radius}, {sim_cfg.episode_steps} steps, "
        f"{sim_cfg.effective_num_boxes} boxes (from the expert bags' /arena/description)")
    log(f"reward network: {get_arch(cfg.reward_net).describe()}")
    if expert.arena.defaulted:
        log(f"the expert bags' description does not give {', '.join(expert.arena.defaulted)}: "
            "the learner uses the simulator's defaults for them (metrics.json arena.bags.defaulted)")
    for line in expert.account_lines():
        log(line)

    previous = read_metrics(out_dir)
    if previous is not None and fresh:
        moved = supersede(out_dir)
        log(f"--fresh: moved the earlier run in {out_dir} to {moved}")
        previous = None
    records: list[dict[str, Any]] = []
    events: list[dict[str, Any]] = []
    if previous is not None:
        if not run_paths.relative_to_run(previous):
            log(f"{out_dir}: metrics.json stores paths as the run was given them (an older "
                "version); resuming with paths relative to the run directory")
            previous = run_paths.upgrade(previous, out_dir)
        records = check_resumable(out_dir, previous, head)
        events = list(previous.get("history", []))
        if previous.get("status") == "finished" and len(records) >= cfg.rounds:
            log(f"{out_dir}: all {cfg.rounds} rounds are finished already; nothing to do "
                "(use --fresh to start again)")
            return previous
        log(f"resuming {out_dir}: {len(records)} of {cfg.rounds} rounds finished, "
            f"continuing at round {len(records)}")
        events.append(_event(f"resumed at round {len(records)}"))
    else:
        events.append(_event("started"))

    pr = L.PPOReward.of(cfg, sim_cfg)
    with timer.time("collection"):
        rnd_scores, random_rows = L.random_policy_rows(cfg, eval_cfg)
    ctx = RunContext(cfg, out_dir, expert, sim_cfg, eval_cfg, pr, rnd_scores, random_rows, log,
                     timer, progress)
    carry = rebuild(ctx, records)
    state = {**head, "status": "running", "history": events, "random_policy_scores": rnd_scores}
    write_metrics(out_dir, {**state, "rounds": carry.records, "rounds_finished": len(carry.records),
                            "timing_s": timer.rounded()})
    try:
        collector.prepare()
        for k in range(len(carry.records), cfg.rounds):
            rec = run_round(k, ctx, carry, collector)
            if k == 0 and carry.omega0_training is not None:
                rec["omega0_training"] = carry.omega0_training
            selection = select_round(expert.continuous, carry.selection_rows, cfg.select_round)
            write_metrics(out_dir, {**state, "rounds": carry.records,
                                    "rounds_finished": len(carry.records),
                                    "round_selection": selection, "timing_s": timer.rounded()})
        with timer.time("metrics"):
            match = L.state_match(expert.training, carry.history, cfg.reward_train, cfg.seed,
                                  cfg.reward_net)
    except BaseException as exc:
        collector.close()
        done = len(carry.records)
        where = f"after round {done - 1}" if done else "before round 0 finished"
        kind = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        status = f"{kind} {where}"
        events.append(_event(f"{status}: {type(exc).__name__}: {exc}".rstrip(": ")))
        write_metrics(out_dir, {**state, "status": status, "history": events,
                                "rounds": carry.records, "rounds_finished": done,
                                "timing_s": timer.rounded()})
        log(f"{out_dir}: {status}; rerun the same command to continue")
        raise
    collector.close()
    selection = select_round(expert.continuous, carry.selection_rows, cfg.select_round)
    log(f"round selection ({cfg.select_round}): pi_{selection['selected']}, distances "
        f"{[round(d, 3) for d in selection['distances']]}")
    events.append(_event("finished"))
    result = {**state, "status": "finished", "history": events, "rounds": carry.records,
              "rounds_finished": len(carry.records),
              "final": final_summary(carry.records, selection["selected"]),
              "last_round": final_summary(carry.records, None),
              "round_selection": selection, "state_match": match, "timing_s": timer.rounded()}
    write_metrics(out_dir, result)
    return result


def rebuild(ctx: RunContext, records: list[dict[str, Any]]) -> Carry:
    """omega_k, the label-0 rows and the histories after the finished rounds, from their files."""
    from ..irl import adapters
    from policy_node.irl_features import apply_mode
    cfg = ctx.cfg
    if not records:
        norm_rows = apply_mode(ctx.random_rows, cfg.mode)
        with ctx.timer.time("reward_training"):
            net, omega0 = L.initial_reward_net(cfg, ctx.expert.training, norm_rows)
        if omega0 is not None:
            ctx.log(f"omega_0 trained on expert vs random-policy states: {omega0}")
        return Carry(net, norm_rows, omega0_training=omega0)
    history, selection_rows = [], []
    for rec in records:
        if "bag" not in rec:
            raise ResumeError(f"round {rec['round']} of {ctx.out_dir} kept its states in memory "
                              "(no bag): it cannot be resumed; use --fresh")
        trajectories = complete_episodes(adapters.read_states_bags([run_paths.in_run(ctx.out_dir, rec["bag"])],
                                                                   cfg.task))
        history.append(L.training_rows(trajectories, cfg.mode, cfg.trim_at_completion))
        selection_rows.append(features(trajectories, "continuous"))
    # the discriminators omega_0 .. omega_{k-1}: omega_0 is round 0's reward (an average of one),
    # omega_j (j >= 1) the file round j-1 trained
    def file(stored: str) -> Path:
        return run_paths.in_run(ctx.out_dir, stored)
    omegas = [load_reward_net(file(records[0]["reward"]))[0]]
    omegas += [load_reward_net(file(rec["next_reward"]))[0] for rec in records[:-1]]
    net, _ = load_reward_net(file(records[-1]["next_reward"]))
    return Carry(net, L.label0_rows(cfg, history, ctx.random_rows), omegas, history,
                 selection_rows, list(records))


# ---------------------------------------------------------------------------- resume checks

def read_metrics(out_dir: Path) -> dict[str, Any] | None:
    """metrics.json of out_dir, None if there is none; unreadable -> ResumeError."""
    path = Path(out_dir) / METRICS_FILE
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ResumeError(f"{path}: unreadable ({exc}); use --fresh to start again "
                          "(the old files are moved aside)") from exc


def _with_reward_net(config: Any) -> Any:
    """A recorded configuration from before the reward_net field: those runs all used the
    paper's network, so they resume under the default."""
    if isinstance(config, dict) and isinstance(config.get("recipe"), dict):
        return {**config, "recipe": {"reward_net": DEFAULT_ARCH, **config["recipe"]}}
    return config


def check_resumable(out_dir: Path, previous: dict[str, Any], head: dict[str, Any]) -> list[dict]:
    """The finished rounds of `previous` if this command may continue them, else ResumeError."""
    path = Path(out_dir) / METRICS_FILE
    if previous.get("format") != RUN_FORMAT:
        raise ResumeError(f"{path}: written by another version of the loop (format "
                          f"{previous.get('format')!r}, expected {RUN_FORMAT!r}); use --fresh "
                          "to start again (the old files are moved aside) or another --out")
    old = {"config": _with_reward_net(previous.get("config")), "collector": previous.get("collector"),
           "arena": previous.get("arena"),
           "expert.bags": (previous.get("expert") or {}).get("bags")}
    new = json_round_trip({"config": head["config"], "collector": head["collector"],
                              "arena": head["arena"], "expert.bags": head["expert"]["bags"]})
    diff = differences(old, new)
    if diff:
        shown = "; ".join(diff[:6]) + (f"; ... ({len(diff)} in all)" if len(diff) > 6 else "")
        raise ResumeError(f"{path} belongs to a run with a different configuration ({shown}): "
                          "use the same options to resume it, --fresh to start again, or "
                          "another --out")
    old_hashes = (previous.get("expert") or {}).get("bag_sha256") or {}
    for bag, digest in (head["expert"].get("bag_sha256") or {}).items():
        if old_hashes.get(bag) not in (None, digest):
            raise ResumeError(f"expert bag {bag} changed since {path} was written (sha256 "
                              f"{old_hashes[bag][:12]}... then, {digest[:12]}... now); use --fresh")
    records = list(previous.get("rounds") or [])
    for rec in records:
        for rel, digest in (rec.get("artefacts") or {}).items():
            f = Path(out_dir) / rel
            if not f.is_file():
                raise ResumeError(f"{f}: file of finished round {rec['round']} is missing; "
                                  "use --fresh to start again")
            now = sha256_file(f)
            if now != digest:
                raise ResumeError(f"{f}: changed since round {rec['round']} wrote it (sha256 "
                                  f"{digest[:12]}... recorded, {now[:12]}... now); use --fresh "
                                  "to start again")
        if not rec.get("artefacts"):
            raise ResumeError(f"{path}: round {rec['round']} records no file hashes; use --fresh")
    return records


def differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    """'field: old then, new now' for every leaf that differs between two JSON values."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in old:
                out.append(f"{name}: absent then, {new[key]!r} now")
            elif key not in new:
                out.append(f"{name}: {old[key]!r} then, absent now")
            else:
                out.extend(differences(old[key], new[key], name))
        return out
    return [] if old == new else [f"{prefix}: {old!r} then, {new!r} now"]


def supersede(out_dir: Path) -> Path:
    """Move a run's files (metrics.json, rewards, policies, bags) into out_dir/superseded_<n>/."""
    n = 0
    while (out_dir / f"superseded_{n}").exists():
        n += 1
    target = out_dir / f"superseded_{n}"
    target.mkdir()
    for p in sorted(out_dir.iterdir()):
        if p.name.startswith("superseded_"):
            continue
        if (p.name == METRICS_FILE or p.name == "bags" or p.name.startswith(("reward_round", "omega",
                                                                             "policy_round"))):
            p.rename(target / p.name)
    return target


# ---------------------------------------------------------------------------- files

def artefact_hashes(out_dir: Path, paths: list[Any]) -> dict[str, str]:
    """{path relative to out_dir: sha256} of the given files and of every file in bag dirs."""
    out: dict[str, str] = {}
    for p in paths:
        if p is None:
            continue
        p = Path(p)
        files = sorted(q for q in p.rglob("*") if q.is_file()) if p.is_dir() else [p]
        for f in files:
            out[run_paths.store(f, out_dir)] = sha256_file(f)
    return out


def write_metrics(out_dir: Path, data: dict[str, Any]) -> None:
    """metrics.json by fsync + atomic rename: a reader (or a restart after a kill) sees the
    old file or the new one."""
    write_json(Path(out_dir) / METRICS_FILE, {**data, "versions": package_versions()})


def _event(text: str) -> dict[str, str]:
    return {"time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "event": text}


def _fmt(x: Any) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.3f}"


def final_summary(rounds: list[dict], selected: int | None) -> dict[str, Any]:
    """Summary of the returned round (selected, else the last) and the omega_0 policy's score."""
    if not rounds:
        return {}
    last = rounds[selected] if selected is not None and selected < len(rounds) else rounds[-1]
    metric = last["task_metric"]
    return {"round": last["round"], "policy_path": last["policy"], "reward_path": last["reward"],
            "task_metric": metric, "policy": last["policy_scores"][metric],
            "expert": last["expert_scores"][metric],
            "omega0_policy": rounds[0]["policy_scores"][metric],
            "task_metric_ratio": last["task_metric_ratio"],
            "true_return_ratio": last["true_return_ratio"],
            "collected_task_metric_ratio": last["collected_task_metric_ratio"],
            **{k: last["reward_recovery"][k] for k in ("pearson", "spearman", "epic")},
            "discriminator_accuracy": last["discriminator_accuracy"],
            "last_round_policy": rounds[-1]["policy_scores"][metric]}


class _sigterm_as_interrupt:
    """SIGTERM raises KeyboardInterrupt in the main thread while a run is in progress, so a
    terminated run records where it stopped; left alone if someone else handles SIGTERM."""

    def __enter__(self) -> "_sigterm_as_interrupt":
        self.installed = False
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
            signal.signal(signal.SIGTERM, self._raise)
            self.installed = True
        return self

    def __exit__(self, *exc: Any) -> bool:
        if self.installed:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
        return False

    @staticmethod
    def _raise(signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)


def run_irl(cfg: IRLConfig, expert_bags: list[Path], out_dir: Path, progress: bool = True,
            write_bags: bool = True, fresh: bool = False,
            log: Callable[[str], None] | None = None, invalid: str = "refuse") -> dict[str, Any]:
    """Run (or resume) the offline loop into out_dir; returns the metrics.json dict.

    The rounds are :func:`run` with the SimCollector (pi_k rolled out in the learner's
    simulator, written as a bag, read back with the loader). Rerunning into the same out_dir
    continues after the last finished round; fresh=True starts again.
    """
    timer = L.PhaseTimer()
    with timer.time("bag_io"):
        expert = L.load_expert(expert_bags, cfg.task, cfg.mode, trim=bool(cfg.trim_at_completion),
                               invalid=invalid)
    return run(cfg, expert, out_dir, SimCollector(write_bags=write_bags), fresh=fresh,
               progress=progress, log=log or L.logger.info, timer=timer)
