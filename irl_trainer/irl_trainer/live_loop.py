"""The IRL-RL rounds against a live graph, without ROS: artefacts, state file, resume.

The offline loop (loop.run_irl) collects pi_k's states on the embedded simulator. Here the
states come from the live graph instead: pi_k and omega_k are pushed to the robots' policy
nodes and the recorder records a bag of them driving, which is read back with the standard
loader, the same path as real-robot data. PPO itself still trains offline on the batched
embedded simulator with the learned reward, as run_irl does (fast, and a PPO run on the live
graph would take hours). Per round k:

    omega_k  random (k = 0) or trained at the end of round k-1
    pi_k     <- PPO on R_omega_k, standardised as in run_irl           (offline)
    push     pi_k actor weights and omega_k reward weights to every policy node
    record   episodes_per_round live episodes of pi_k into bags/round<k>_live
    D_k      <- complete episodes of that bag (loader -> features)
    omega_{k+1} <- BCE on expert states vs D_k (and earlier rounds), unless k is the last

Everything a round produces is a file in out_dir, and trainer_state.json (written by atomic
rename after every phase) lists the finished rounds with their paths and metrics. A restarted
run with the same configuration resumes after the last finished round; a round that was cut
short starts again (its PPO result is reused if it had been saved, a half-written bag is
moved to bags/aborted/, never overwritten). A different configuration is refused.

The graph side is anything with the LiveGraph methods; trainer_node implements them over
ROS services, and the tests drive this module with a simulated stand-in as well.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np
import torch

from . import metrics as M
from .features import apply_mode
from .irl import adapters
from .irl.selection import select_round
from .irl.sequences import TASK_METRIC, StateSequence, features
from .loop import (ExpertData, IRLConfig, PPOReward, expand_bags, initial_reward_net, jsonable,
                   label0_rows, load_expert, random_policy_rows, sequence_scores, sim_config,
                   train_round_policy, training_rows, warm_start_source)
from .reward_net import (RewardNet, discriminator_accuracy, load_reward_net, save_reward_net,
                         torch_threads, train_reward_net)

STATE_FILE = "trainer_state.json"
STATE_FORMAT = "swarm-irl-live-trainer/1"

Log = Callable[[str], None]


class ResumeError(ValueError):
    """out_dir holds a run this configuration cannot continue."""


class LiveGraph(Protocol):
    """What the loop needs from the live graph."""

    def prepare(self) -> None:
        """Bring the graph to a quiet state: no recording open, simulator paused."""

    def push(self, round_index: int, actor_bytes: bytes, reward_bytes: bytes | None,
             deterministic: bool) -> None:
        """Give every policy node these weights; raise naming the node if one rejects them."""

    def record(self, bag: Path, episodes: int) -> dict[str, Any]:
        """Record `episodes` complete live episodes into the new bag directory `bag`."""


@dataclass(frozen=True)
class LiveConfig:
    """One live run: the offline loop's hyperparameters plus what the live part needs."""

    irl: IRLConfig
    expert_bags: tuple[str, ...]
    episodes_per_round: int = 2
    push_reward: bool = True      # push omega_k as reward_weights (policy nodes then publish irl_reward)

    def __post_init__(self) -> None:
        if self.episodes_per_round < 1:
            raise ValueError("episodes_per_round must be >= 1")
        if not self.expert_bags:
            raise ValueError("no expert bags given")

    def fingerprint(self) -> dict[str, Any]:
        """What must be equal for a run to be resumed (push_reward does not change results)."""
        return _json_roundtrip({"irl": self.irl.to_dict(), "expert_bags": list(self.expert_bags),
                                "episodes_per_round": self.episodes_per_round})


def resolve_expert_bags(paths: list[str]) -> tuple[str, ...]:
    """Absolute bag directories from bags or folders of bags; errors name the bad path."""
    paths = [p for p in paths if p]
    if not paths:
        raise ValueError("no expert bags given (parameter expert_bags is empty)")
    return tuple(str(Path(p).resolve()) for p in expand_bags([Path(p) for p in paths]))


# ---------------------------------------------------------------------------- state file

class RunState:
    """trainer_state.json: configuration, finished rounds, the round in progress."""

    def __init__(self, path: Path, data: dict[str, Any]) -> None:
        self.path = path
        self.data = data

    @classmethod
    def open(cls, out_dir: Path, cfg: LiveConfig) -> "RunState":
        """The state of out_dir if it is a run of cfg, a new one if there is none."""
        path = Path(out_dir) / STATE_FILE
        fingerprint = cfg.fingerprint()
        if not path.exists():
            return cls(path, {"format": STATE_FORMAT, "config": fingerprint, "rounds": [],
                              "current": None, "status": "new", "history": []})
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ResumeError(f"{path}: unreadable state file ({exc}); move it away to start "
                              "a new run in this directory") from exc
        if data.get("format") != STATE_FORMAT:
            raise ResumeError(f"{path}: format {data.get('format')!r}, expected {STATE_FORMAT!r}")
        diff = _differences(data.get("config", {}), fingerprint)
        if diff:
            shown = "; ".join(diff[:6]) + (f"; ... ({len(diff)} in all)" if len(diff) > 6 else "")
            raise ResumeError(f"{path} belongs to a run with a different configuration ({shown}): "
                              "use another out_dir, or the same parameters to resume it")
        return cls(path, data)

    @property
    def rounds(self) -> list[dict[str, Any]]:
        return self.data["rounds"]

    @property
    def current(self) -> dict[str, Any] | None:
        return self.data.get("current")

    @current.setter
    def current(self, value: dict[str, Any] | None) -> None:
        self.data["current"] = value

    def event(self, text: str) -> None:
        """Append a time-stamped line to the run's history (starts, resumes, set-asides)."""
        self.data.setdefault("history", []).append(
            {"time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "event": text})

    def save(self) -> None:
        """Write atomically: a reader (or a restart after a kill) sees the old or the new file."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w") as f:
            f.write(json.dumps(_json_roundtrip(self.data), indent=2))
            f.flush()
            os.fsync(f.fileno())
        tmp.replace(self.path)


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            name = f"{prefix}.{key}" if prefix else str(key)
            if key not in old:
                out.append(f"{name} is new")
            elif key not in new:
                out.append(f"{name} is missing")
            else:
                out.extend(_differences(old[key], new[key], name))
        return out
    return [] if old == new else [f"{prefix}: {old!r} in the state file, {new!r} now"]


def _json_roundtrip(x: Any) -> Any:
    return json.loads(json.dumps(jsonable(x)))


# ---------------------------------------------------------------------------- per-round pieces

def set_aside(path: Path) -> Path | None:
    """Move an existing (half-written) bag directory to <parent>/aborted/<name>_<n>."""
    path = Path(path)
    if not path.exists():
        return None
    target_dir = path.parent / "aborted"
    target_dir.mkdir(parents=True, exist_ok=True)
    n = 0
    while (target_dir / f"{path.name}_{n}").exists():
        n += 1
    target = target_dir / f"{path.name}_{n}"
    path.rename(target)
    return target


def save_reward_atomic(net: RewardNet, path: Path, task: str, mode: str, extra: dict) -> Path:
    """save_reward_net through a temporary file and a rename."""
    tmp = path.with_name(path.name + ".tmp")
    save_reward_net(net, tmp, task, mode, extra)
    tmp.replace(path)
    return path


def live_sequences(bag: Path, task: str) -> list[StateSequence]:
    """The complete robot-episodes of a live bag, read with the standard loader.

    The simulator's descriptions carry each episode's start stamp, so the loader splits
    episodes by stamp, exactly, however late DDS delivered samples to the recorder (measured:
    up to 315 ms after the next episode's marker at lockstep speed under load). The recording
    ends a few steps into the episode after the last one asked for; the loader marks that
    fragment incomplete and it is left out, as are episodes with lost steps.
    """
    out = [s for s in adapters.read_states_bags([Path(bag)], task) if s.complete and len(s.flags) > 1]
    if not out:
        raise ValueError(f"bag {bag}: no complete episode of task {task!r} (was the policy "
                         "graph running while it was recorded?)")
    return out


# ---------------------------------------------------------------------------- the run

def run_live(cfg: LiveConfig, graph: LiveGraph, out_dir: Path, log: Log = print,
             expert: ExpertData | None = None) -> dict[str, Any]:
    """Run (or resume) the live rounds; returns the final state dict."""
    with torch_threads(1):
        return _run_live(cfg, graph, Path(out_dir), log, expert)


def _run_live(cfg: LiveConfig, graph: LiveGraph, out_dir: Path, log: Log,
              expert: ExpertData | None) -> dict[str, Any]:
    irl = cfg.irl
    out_dir.mkdir(parents=True, exist_ok=True)
    state = RunState.open(out_dir, cfg)
    done = len(state.rounds)
    if done >= irl.rounds:
        log(f"all {irl.rounds} rounds of {out_dir} are finished already; nothing to do")
        return state.data
    if done or state.current:
        log(f"resuming {out_dir}: {done} of {irl.rounds} rounds finished, continuing at round {done}")
        state.event(f"resumed at round {done}")
    else:
        state.event("started")
    state.data["status"] = "running"
    state.save()

    t0 = time.perf_counter()
    if expert is None:
        expert = load_expert([Path(b) for b in cfg.expert_bags], irl.task, irl.mode,
                             trim=irl.trim_at_completion)
    expert_scores = sequence_scores(irl.task, expert.sequences, sim_config(irl).goal_radius)
    state.data["expert"] = {"bags": expert.bags, "transitions": int(len(expert.features)),
                            "scores": expert_scores}
    _, random_rows = random_policy_rows(irl)
    log(f"expert: {len(expert.features)} transitions from {len(expert.bags)} bag(s), "
        f"{TASK_METRIC[irl.task]}={expert_scores[TASK_METRIC[irl.task]]:.3f} "
        f"(prepared in {time.perf_counter() - t0:.1f} s)")

    # Rebuild what the finished rounds left behind: their states, omega_{done}, pi_{done-1}.
    history: list[np.ndarray] = []
    selection_rows: list[np.ndarray] = []
    for r in state.rounds:
        seqs = live_sequences(Path(r["bag"]), irl.task)
        history.append(training_rows(seqs, irl.mode, irl.trim_at_completion))
        selection_rows.append(features(seqs, "continuous"))
    torch.manual_seed(irl.seed)
    if done == 0:
        norm_rows = apply_mode(random_rows, irl.mode)
        net, omega0_training = initial_reward_net(irl, expert.training, norm_rows)   # omega_0
        if omega0_training is not None:
            log(f"omega_0 trained on expert vs random-policy states: {omega0_training}")
    else:
        net, _ = load_reward_net(state.rounds[-1]["next_reward"])
        norm_rows = label0_rows(irl, history, random_rows)

    try:
        graph.prepare()
        for k in range(done, irl.rounds):
            net, norm_rows = _round(cfg, k, state, graph, out_dir, log, expert, expert_scores,
                                    net, norm_rows, history, selection_rows, random_rows)
    except BaseException as exc:
        # The finished rounds stay as they are; the file says why the run stopped.
        state.data["status"] = "stopped"
        state.event(f"stopped after {len(state.rounds)} finished round(s): "
                    f"{type(exc).__name__}: {exc}")
        state.save()
        raise
    selection = select_round(expert.continuous, selection_rows, irl.select_round)
    chosen = state.rounds[int(selection["selected"])]
    state.data["status"] = "finished"
    state.data["selection"] = selection
    state.data["final"] = {"round": chosen["round"], "policy": chosen["policy"],
                           "reward": chosen["reward"], "select_round": irl.select_round}
    state.event("finished")
    state.save()
    log(f"all {irl.rounds} rounds finished; selected pi_{chosen['round']} ({irl.select_round}): "
        f"{chosen['policy']}")
    return state.data


def _round(cfg: LiveConfig, k: int, state: RunState, graph: LiveGraph, out_dir: Path, log: Log,
           expert: ExpertData, expert_scores: dict, net: RewardNet, norm_rows: np.ndarray,
           history: list[np.ndarray], selection_rows: list[np.ndarray],
           random_rows: np.ndarray) -> tuple[RewardNet, np.ndarray]:
    irl = cfg.irl
    n = irl.rounds
    timing: dict[str, float] = {}
    t_round = time.perf_counter()
    reward_path = out_dir / f"reward_round{k}.safetensors"
    policy_dir = out_dir / f"policy_round{k}"
    cur = state.current
    if (cur and cur.get("round") == k and Path(cur["policy"]).is_file()
            and Path(cur["reward"]).is_file()):
        # Cut short after PPO: pi_k is on disk, go straight to the live part.
        actor = adapters.load_actor_policy(cur["policy"])
        offset, scale = cur["ppo_reward"]["offset"], cur["ppo_reward"]["scale"]
        timing["ppo"] = cur.get("timing_s", {}).get("ppo", 0.0)
        log(f"round {k}/{n}: reusing pi_{k} trained before the restart ({cur['policy']})")
    else:
        pr = PPOReward.of(irl)
        offset, scale = pr.standardisation(net, expert.training, norm_rows, irl.reward_std)
        save_reward_atomic(net, reward_path, irl.task, irl.mode,
                           {"round": k, **pr.file_metadata(offset, scale)})
        j = warm_start_source(irl, k, expert.continuous, selection_rows, random_rows)
        init = None if j is None else adapters.load_actor_policy(state.rounds[j]["policy"])
        if j is not None:
            log(f"round {k}/{n}: PPO starts from pi_{j}'s weights (warm_start={irl.warm_start!r})")
        log(f"round {k}/{n}: PPO on R_omega_{k} for {irl.robot_steps_per_round} robot-steps "
            f"(offline, {irl.ppo_arenas} arena(s))")
        t = time.perf_counter()
        actor = train_round_policy(irl, k, net, offset, scale, init, policy_dir)
        timing["ppo"] = time.perf_counter() - t
        log(f"round {k}/{n}: pi_{k} trained in {timing['ppo']:.1f} s -> {policy_dir / 'actor.safetensors'}")
        state.current = {"round": k, "reward": str(reward_path),
                         "policy": str(policy_dir / "actor.safetensors"),
                         "warm_start_from": j,
                         "ppo_reward": {"offset": offset, "scale": scale,
                                        **dataclasses.asdict(PPOReward.of(irl))},
                         "timing_s": dict(timing)}
        state.save()

    t = time.perf_counter()
    graph.push(k, actor.to_safetensors_bytes(),
               reward_path.read_bytes() if cfg.push_reward else None,
               deterministic=False)    # live episodes sample pi_k, as the offline collection
    timing["push"] = time.perf_counter() - t

    bag = out_dir / "bags" / f"round{k}_live"
    moved = set_aside(bag)
    if moved is not None:
        log(f"round {k}/{n}: moved the unfinished bag of an earlier attempt to {moved}")
        state.event(f"round {k}: moved {bag} to {moved}")
        state.save()
    log(f"round {k}/{n}: recording {cfg.episodes_per_round} live episode(s) of pi_{k} into {bag}")
    t = time.perf_counter()
    live = graph.record(bag, cfg.episodes_per_round)
    timing["live"] = time.perf_counter() - t

    t = time.perf_counter()
    seqs = live_sequences(bag, irl.task)
    rows = training_rows(seqs, irl.mode, irl.trim_at_completion)
    history.append(rows)
    selection_rows.append(features(seqs, "continuous"))
    scores = sequence_scores(irl.task, seqs, sim_config(irl).goal_radius)
    metric = TASK_METRIC[irl.task]
    rec: dict[str, Any] = {
        "round": k, "reward": str(reward_path), "policy": str(policy_dir / "actor.safetensors"),
        "bag": str(bag), "live": live,
        "ppo_reward": {"offset": offset, "scale": scale, **dataclasses.asdict(PPOReward.of(irl))},
        "transitions": int(len(selection_rows[-1])), "training_rows": int(len(rows)),
        "complete_robot_episodes": len(seqs),
        "live_scores": scores, "task_metric": metric,
        "task_metric_ratio": M.ratio(scores[metric], expert_scores[metric]),
        "true_return_ratio": M.ratio(scores["true_return"], expert_scores["true_return"]),
        "discriminator_accuracy": discriminator_accuracy(net, expert.training, rows),
        "state_match": select_round(expert.continuous, [selection_rows[-1]], "last")["per_round"][0]}
    timing["bag_io"] = time.perf_counter() - t
    log(f"round {k}/{n}: live bag read, {len(rows)} transitions from {len(seqs)} robot-episodes; "
        f"{metric}={scores[metric]:.3f} (expert {expert_scores[metric]:.3f})")
    expected = sim_config(irl).num_robots * cfg.episodes_per_round
    if len(seqs) < expected:
        rec["warning"] = (f"only {len(seqs)} of {expected} robot-episodes of {bag} are complete "
                          "(messages lost or logged out of order); trained on those")
        log(f"round {k}/{n}: WARNING {rec['warning']}")

    if k < n - 1:
        t = time.perf_counter()
        training = label0_rows(irl, history, random_rows)
        rec["reward_training"] = train_reward_net(net, expert.training, training,
                                                  irl.reward_train, seed=irl.seed + k)
        next_path = save_reward_atomic(net, out_dir / f"reward_round{k + 1}.safetensors", irl.task,
                                       irl.mode, {"round": k + 1, "trained_after_round": k})
        rec["next_reward"] = str(next_path)
        norm_rows = training
        timing["reward_training"] = time.perf_counter() - t
        log(f"round {k}/{n}: omega_{k + 1} trained on {len(expert.training)} expert vs "
            f"{len(training)} learner rows, holdout accuracy "
            f"{rec['reward_training']['holdout_accuracy']:.3f} -> {next_path}")
    timing["round"] = time.perf_counter() - t_round
    rec["timing_s"] = {key: round(v, 3) for key, v in timing.items()}
    state.rounds.append(rec)
    state.current = None
    state.save()
    log(f"round {k}/{n} finished in {timing['round']:.1f} s (PPO {timing['ppo']:.1f} s, "
        f"live {timing['live']:.1f} s); state in {state.path}")
    return net, norm_rows

