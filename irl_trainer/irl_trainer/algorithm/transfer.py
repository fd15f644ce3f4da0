"""Transfer: the learned reward used where it was not learned.

A reward is worth more than a policy if it still says what the task is when the world
changes. For a finished IRL run (metrics.json format swarm-irl-run/2) this retrains PPO
from scratch on the run's returned reward (the file of its returned round, with the
standardisation and potential shaping PPO saw in the run) in settings the run never saw,
and scores every policy with the true task metric in that setting, beside:

* PPO on the true (hand-made) reward, same budget, same seeds, same simulator;
* behaviour cloning (algorithm/bc.py) from the run's own expert bags (their cmd_vel);
* the run's returned policy as it is (no retraining), for what the reward adds.

Settings (TransferSetting, SETTINGS): swarm sizes 1, 2, 10, 20; box counts 5 and 20
(searching); a 5 m arena; a moved goal (navigation). Each is the run's learner arena (the
bags' arena plus the run's overrides) with one change. The target is
irl_reward_ppo >= TARGET_RATIO x true_reward_ppo in every setting.

Output: <run>/transfer.json (rewritten after every setting, so an interrupted transfer
keeps what it finished), the trained actors under <run>/transfer/. A later transfer of the
same round with the same budget keeps the earlier file's other settings (a few settings at a
time add up); one with another budget moves the earlier file to transfer_superseded_<n>.json.
Bad run directories raise TransferError (a ValueError) naming the file and the field.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from epuck_sim.config import SimConfig
from epuck_sim.files import write_json
from epuck_sim.provenance import package_versions
from epuck_sim.tasks import get_task

from ..loop import expand_bags, make_ppo_config
from . import run_paths

TRANSFER_FILE = "transfer.json"
TRANSFER_DIR = "transfer"
TRANSFER_FORMAT = "swarm-irl-transfer/1"
RUN_FORMAT = run_paths.RUN_FORMAT
TARGET_RATIO = 0.9
#: the arms of a setting, in table order
ARMS = ("irl_reward_ppo", "true_reward_ppo", "bc", "irl_policy")

Log = Callable[[str], None]


class TransferError(ValueError):
    """The run directory (or a file it names) cannot be transferred; the message says why."""


@dataclass(frozen=True)
class TransferSetting:
    """One unseen setting: a name, the SimConfig fields it changes, and what a task must use
    for it to apply ("boxes", "goal", or None for every task)."""

    name: str
    overrides: Mapping[str, Any]
    what: str
    needs: str | None = None

    def applies_to(self, task: str) -> bool:
        """Whether the setting changes something the task uses."""
        spec = get_task(task)
        return {None: True, "boxes": spec.uses_boxes, "goal": spec.uses_goal}[self.needs]


#: every setting the command knows; "trained" (the run's own arena) is a reference, not default
SETTINGS: dict[str, TransferSetting] = {s.name: s for s in (
    TransferSetting("robots_1", {"num_robots": 1}, "1 robot"),
    TransferSetting("robots_2", {"num_robots": 2}, "2 robots"),
    TransferSetting("robots_10", {"num_robots": 10}, "10 robots"),
    TransferSetting("robots_20", {"num_robots": 20}, "20 robots"),
    TransferSetting("boxes_5", {"num_boxes": 5}, "5 boxes", "boxes"),
    TransferSetting("boxes_20", {"num_boxes": 20}, "20 boxes", "boxes"),
    TransferSetting("arena_5m", {"arena_size": 5.0}, "5 m x 5 m arena"),
    TransferSetting("goal_moved", {"goal_center": (-1.0, 0.5)}, "goal P moved to (-1.0, 0.5)", "goal"),
    TransferSetting("trained", {}, "the run's own arena (reference)"),
)}


def default_settings(task: str) -> list[str]:
    """The unseen settings of a task (all but the reference "trained")."""
    return [n for n, s in SETTINGS.items() if s.applies_to(task) and n != "trained"]


@dataclass(frozen=True)
class TransferConfig:
    """What a transfer runs. None fields take the run's own values (its budget)."""

    settings: tuple[str, ...] | None = None     # None: default_settings(task)
    robot_steps: int | None = None              # PPO budget per policy; None: the run's per round
    ppo_epochs: int | None = None               # K; None: the run's
    seeds: tuple[int, ...] = (0,)               # one PPO run per seed and arm
    eval_episodes: int | None = None            # None: the run's eval_episodes
    eval_seed: int = 12345                      # layouts of the evaluation episodes
    bc_epochs: int | None = None                # None: BCConfig's default

    def __post_init__(self) -> None:
        for name in ("robot_steps", "ppo_epochs", "eval_episodes", "bc_epochs"):
            v = getattr(self, name)
            if v is not None and int(v) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {v}")
        if not self.seeds:
            raise ValueError("--seeds: give at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"--seeds: repeated seed in {list(self.seeds)}")


# ---------------------------------------------------------------------------- the run read

@dataclass
class SourceRun:
    """A finished IRL run as the transfer needs it (read_run checks every piece)."""

    directory: Path
    metrics: dict[str, Any]
    cfg: Any                      # IRLConfig
    arena: Any                    # data.types.Arena of the expert bags
    overrides: dict[str, Any]     # the run's arena overrides
    round: int                    # the returned round
    reward_path: Path
    policy_path: Path
    expert_bags: list[Path]

    @property
    def task(self) -> str:
        return self.cfg.task

    @property
    def mode(self) -> str:
        return self.cfg.mode

    def learner_sim_config(self, setting: TransferSetting) -> SimConfig:
        """The run's learner arena with the setting's change (SimConfig validates it)."""
        try:
            return self.arena.sim_config(**{**self.overrides, **dict(setting.overrides)})
        except ValueError as exc:
            raise ValueError(f"setting {setting.name}: {exc}") from None


def read_run(run_dir: str | Path) -> SourceRun:
    """The finished IRL run in run_dir; TransferError naming the file and field otherwise."""
    from ..data.types import Arena
    from .config import IRLConfig
    d = Path(run_dir)
    if not d.exists():
        raise TransferError(f"run directory {d}: does not exist")
    if not d.is_dir():
        raise TransferError(f"run directory {d}: is a file, not a directory")
    path = d / "metrics.json"
    if not path.is_file():
        raise TransferError(f"{d}: no metrics.json, not an IRL run directory "
                            "(`swarm-irl train --out DIR` writes one)")
    try:
        m = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise TransferError(f"{path}: unreadable ({exc})") from None
    if not isinstance(m, dict):
        raise TransferError(f"{path}: expected a JSON object, got {type(m).__name__}")
    if m.get("format") != RUN_FORMAT:
        raise TransferError(f"{path}: format is {m.get('format')!r}, expected {RUN_FORMAT!r}")
    if m.get("status") != "finished" or not isinstance(m.get("final"), dict) or "round" not in m["final"]:
        raise TransferError(f"{path}: the run is not finished (status {m.get('status')!r}, no "
                            "'final' round); rerun its command to finish it")
    try:
        cfg = IRLConfig.from_dict(m.get("config"))
    except (ValueError, TypeError) as exc:
        raise TransferError(f"{path}: field 'config': {exc}") from None
    arena_rec = (m.get("arena") or {}).get("bags")
    if not isinstance(arena_rec, dict):
        raise TransferError(f"{path}: field 'arena.bags' is missing")
    try:
        arena = Arena.from_dict(arena_rec)
    except (ValueError, TypeError) as exc:
        raise TransferError(f"{path}: field 'arena.bags': {exc}") from None
    overrides = dict((m.get("arena") or {}).get("overrides") or {})
    k = m["final"]["round"]
    if not isinstance(k, int) or k < 0:
        raise TransferError(f"{path}: field 'final.round' is {k!r}, expected a round index")
    reward = d / f"reward_round{k}.safetensors"
    policy = d / f"policy_round{k}" / "actor.safetensors"
    for what, p in (("reward", reward), ("policy", policy)):
        if not p.is_file():
            raise TransferError(f"{p}: the returned round's {what} file is missing")
    stored = (m.get("expert") or {}).get("bags") or []
    if not stored:
        raise TransferError(f"{path}: field 'expert.bags' is empty")
    bags = [run_paths.resolve(str(b), d, m) for b in stored]
    missing = [str(b) for b, found in zip(stored, bags) if not found.exists()]
    if missing:
        where = ("absolute, or relative to the run directory" if run_paths.relative_to_run(m) else
                 "tried the working directory, the run directory and its ancestors")
        raise TransferError(f"{path}: field 'expert.bags': not found: {', '.join(missing)} ({where})")
    return SourceRun(d, m, cfg, arena, overrides, k, reward, policy, bags)


def learned_reward(run: SourceRun) -> tuple[Any, dict[str, Any]]:
    """(RewardNet, how PPO saw it in the run) from the returned round's reward file."""
    from ..reward_net import load_reward_net
    net, meta = load_reward_net(run.reward_path)
    for key in ("task", "mode"):
        if meta.get(key) != getattr(run.cfg, key):
            raise TransferError(f"{run.reward_path}: reward network {key} is {meta.get(key)!r}, "
                                f"the run's is {getattr(run.cfg, key)!r}")
    try:
        extra = json.loads(meta.get("extra") or "{}")
    except ValueError:
        raise TransferError(f"{run.reward_path}: metadata 'extra' is not JSON") from None
    for key in ("ppo_offset", "ppo_scale"):
        if not isinstance(extra.get(key), (int, float)) or not math.isfinite(extra[key]):
            raise TransferError(f"{run.reward_path}: metadata extra.{key} is missing or not a number "
                                "(the file predates the recorded PPO standardisation)")
    spec = {"offset": float(extra["ppo_offset"]), "scale": float(extra["ppo_scale"]),
            "potential": extra.get("ppo_baseline", "none") == "potential",
            "gamma": float(extra.get("ppo_gamma", run.cfg.gamma)),
            "potential_weight": float(extra.get("ppo_potential_weight", run.cfg.potential_weight)),
            "absorb": bool(extra.get("ppo_absorb_at_completion", run.cfg.absorb_at_completion))}
    return net, spec


# ---------------------------------------------------------------------------- one setting

def ppo_config(run: SourceRun, tcfg: TransferConfig, seed: int) -> Any:
    """The PPOConfig of one transfer policy: the run's PPO options with the transfer budget."""
    cfg = dataclasses.replace(run.cfg, robot_steps_per_round=budget_steps(run, tcfg),
                              ppo_epochs=int(tcfg.ppo_epochs or run.cfg.ppo_epochs), seed=int(seed))
    return make_ppo_config(cfg, 0)


def budget_steps(run: SourceRun, tcfg: TransferConfig) -> int:
    return int(tcfg.robot_steps or run.cfg.robot_steps_per_round)


def _learned_env(run: SourceRun, net: Any, spec: dict[str, Any], sim_cfg: SimConfig, seed: int) -> Any:
    from ..irl import adapters
    from ..irl.reward_env import LearnedRewardEnv
    boxes = int(sim_cfg.effective_num_boxes)
    return LearnedRewardEnv(adapters.make_env(sim_cfg, run.cfg.ppo_arenas, seed), net, run.task,
                            run.mode, spec["scale"], spec["offset"],
                            absorb_at_completion=spec["absorb"] and boxes > 0, num_boxes=boxes,
                            potential=spec["potential"] and boxes > 0, reward_gamma=spec["gamma"],
                            potential_weight=spec["potential_weight"])


def _score(actor: Any, sim_cfg: SimConfig, episodes: int, seed: int) -> dict[str, Any]:
    from policy_node.evaluate import evaluate
    summary = evaluate(actor, sim_cfg, episodes, seed=seed)["summary"]
    value = summary[get_task(sim_cfg.task).metric]
    return {"value": None if value is None else float(value), "summary": summary}


def _train(ppo_cfg: Any, env: Any, out: Path, task: str, progress: bool) -> tuple[Any, float]:
    from ..irl import adapters
    t0 = time.perf_counter()
    actor = adapters.train_policy(ppo_cfg, env, None, out, progress)
    actor.task = task
    actor.save(out / "actor.safetensors")
    return actor, time.perf_counter() - t0


def run_setting(run: SourceRun, setting: TransferSetting, tcfg: TransferConfig, net: Any,
                spec: dict[str, Any], bc_actor: Any, irl_actor: Any, log: Log,
                progress: bool = False) -> dict[str, Any]:
    """Train and score every arm in one setting; returns its transfer.json entry."""
    sim_cfg = run.learner_sim_config(setting)
    eval_cfg = dataclasses.replace(sim_cfg, episode_steps=int(run.arena.episode_steps))
    episodes = int(tcfg.eval_episodes or run.cfg.eval_episodes)
    out = run.directory / TRANSFER_DIR / setting.name
    steps = budget_steps(run, tcfg)
    entry: dict[str, Any] = {"name": setting.name, "what": setting.what,
                             "overrides": dict(setting.overrides), "metric": get_task(run.task).metric,
                             "sim_config": sim_cfg.to_dict(), "robot_steps": steps,
                             "eval_episodes": episodes, "eval_seed": tcfg.eval_seed}
    t_setting = time.perf_counter()
    from ..irl import adapters
    for arm in ("irl_reward_ppo", "true_reward_ppo"):
        per_seed, walls, actors = [], [], []
        for seed in tcfg.seeds:
            env_seed = int(seed) + 100
            if arm == "irl_reward_ppo":
                env = _learned_env(run, net, spec, sim_cfg, env_seed)
                what = "the learned reward"
            else:
                env = adapters.make_env(sim_cfg, run.cfg.ppo_arenas, env_seed)
                what = "the true reward"
            log(f"transfer {setting.name}: PPO on {what}, seed {seed}, {steps} robot-steps")
            d = out / f"seed{seed}" / arm
            actor, wall = _train(ppo_config(run, tcfg, seed), env, d, run.task, progress)
            score = _score(actor, eval_cfg, episodes, tcfg.eval_seed)
            per_seed.append(score["value"])
            walls.append(round(wall, 2))
            actors.append(str(d / "actor.safetensors"))
            log(f"transfer {setting.name}: {arm} seed {seed}: {entry['metric']} "
                f"{_fmt(score['value'])} ({wall:.0f} s)")
        entry[arm] = {"per_seed": per_seed, "mean": _mean(per_seed), "wall_s": walls,
                      "actors": actors}
    for arm, actor in (("bc", bc_actor), ("irl_policy", irl_actor)):
        score = _score(actor, eval_cfg, episodes, tcfg.eval_seed)
        entry[arm] = {"mean": score["value"], "summary": score["summary"]}
        log(f"transfer {setting.name}: {arm}: {entry['metric']} {_fmt(score['value'])}")
    entry["ratio"] = _ratio(entry["irl_reward_ppo"]["mean"], entry["true_reward_ppo"]["mean"])
    entry["bc_ratio"] = _ratio(entry["bc"]["mean"], entry["true_reward_ppo"]["mean"])
    entry["meets_target"] = None if entry["ratio"] is None else bool(entry["ratio"] >= TARGET_RATIO)
    entry["wall_s"] = round(time.perf_counter() - t_setting, 1)
    log(f"transfer {setting.name}: learned-reward PPO {_fmt(entry['irl_reward_ppo']['mean'])}, "
        f"true-reward PPO {_fmt(entry['true_reward_ppo']['mean'])}, BC {_fmt(entry['bc']['mean'])}, "
        f"ratio {_fmt(entry['ratio'])} (target >= {TARGET_RATIO})")
    return entry


# ---------------------------------------------------------------------------- the transfer

def resolve_settings(task: str, names: Sequence[str] | None) -> list[TransferSetting]:
    """The settings by name (default: all unseen ones of the task); ValueError names a bad one."""
    chosen = list(names) if names else default_settings(task)
    out = []
    for n in chosen:
        if n not in SETTINGS:
            raise ValueError(f"--settings: unknown setting {n!r}; known: {', '.join(SETTINGS)}")
        if not SETTINGS[n].applies_to(task):
            raise ValueError(f"--settings: {n!r} does not apply to task {task!r} "
                             f"(settings of {task}: {', '.join(default_settings(task))}, trained)")
        if n in [s.name for s in out]:
            raise ValueError(f"--settings: {n!r} given twice")
        out.append(SETTINGS[n])
    return out


def train_bc_actor(run: SourceRun, tcfg: TransferConfig, log: Log) -> tuple[Any, dict[str, Any]]:
    """Behaviour cloning on the run's expert bags (their cmd_vel), saved under transfer/bc/."""
    from ..data.transitions import transitions_from_trajectories
    from ..irl import adapters
    from .bc import BCConfig, train_bc
    bags = expand_bags(run.expert_bags)
    trajectories, _arena, _acc = adapters.read_demonstrations(bags, run.task)
    pairs = transitions_from_trajectories(trajectories)
    if pairs.missing or pairs.without_cmd:
        log(f"behaviour cloning: {pairs.missing} step(s) without a recorded command and "
            f"{pairs.without_cmd} trajectory(ies) without cmd_vel left out")
    cfg = BCConfig(seed=int(tcfg.seeds[0]), **({"epochs": tcfg.bc_epochs} if tcfg.bc_epochs else {}))
    actor, info = train_bc(pairs, cfg, task=run.task, log=log)
    path = actor.save(run.directory / TRANSFER_DIR / "bc" / "actor.safetensors")
    return actor, {**info, "actor": str(path), "bags": [str(b) for b in bags]}


def run_transfer(run_dir: str | Path, tcfg: TransferConfig = TransferConfig(), *,
                 log: Log | None = None, progress: bool = False) -> dict[str, Any]:
    """Transfer the run in run_dir (see the module docstring); returns transfer.json's dict."""
    from ..irl import adapters
    from ..reward_net import torch_threads
    log = log or _log
    run = read_run(run_dir)
    settings = resolve_settings(run.task, tcfg.settings)
    for s in settings:                 # every setting's simulator checked before any work
        run.learner_sim_config(s)
    net, spec = learned_reward(run)
    irl_actor = adapters.load_actor_policy(run.policy_path)
    path = run.directory / TRANSFER_FILE
    t0 = time.perf_counter()
    data: dict[str, Any] = {
        "format": TRANSFER_FORMAT, "status": "running",
        "run": {"directory": str(run.directory), "task": run.task, "mode": run.mode,
                "round": run.round, "reward": str(run.reward_path), "policy": str(run.policy_path),
                "expert_bags": [str(b) for b in run.expert_bags], "ppo_reward": spec},
        "budget": {"robot_steps": budget_steps(run, tcfg),
                   "ppo_epochs": int(tcfg.ppo_epochs or run.cfg.ppo_epochs),
                   "ppo_arenas": int(run.cfg.ppo_arenas), "ppo": dict(run.cfg.ppo),
                   "seeds": list(tcfg.seeds),
                   "eval_episodes": int(tcfg.eval_episodes or run.cfg.eval_episodes),
                   "eval_seed": tcfg.eval_seed},
        "target_ratio": TARGET_RATIO, "settings_requested": [s.name for s in settings],
        "settings": []}
    earlier = earlier_settings(path, data, [s.name for s in settings], log)
    log(f"transfer of {run.directory} ({run.task}/{run.mode}, returned round {run.round}): "
        f"{len(settings)} setting(s) {[s.name for s in settings]}, {data['budget']['robot_steps']} "
        f"robot-steps per PPO policy, seeds {list(tcfg.seeds)}")
    try:
        with torch_threads(1):
            bc_actor, data["bc"] = train_bc_actor(run, tcfg, log)
            write_transfer(path, {**data, "settings": _ordered(earlier)})
            for i, s in enumerate(settings):
                log(f"transfer: setting {i + 1} of {len(settings)}: {s.name} ({s.what})")
                data["settings"].append(run_setting(run, s, tcfg, net, spec, bc_actor, irl_actor,
                                                    log, progress))
                data["settings_kept"] = [e["name"] for e in earlier]
                data["summary"] = summarise(data["settings"] + earlier)
                data["wall_s"] = round(time.perf_counter() - t0, 1)
                write_transfer(path, {**data, "settings": _ordered(data["settings"] + earlier)})
    except BaseException as exc:
        done = len(data["settings"])
        kind = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        data["status"] = f"{kind} after {done} of {len(settings)} setting(s): {type(exc).__name__}"
        data["wall_s"] = round(time.perf_counter() - t0, 1)
        write_transfer(path, {**data, "settings": _ordered(data["settings"] + earlier)})
        log(f"transfer: {data['status']}; {path} keeps the finished settings")
        raise
    data["status"] = "finished"
    data["settings_kept"] = [e["name"] for e in earlier]
    data["settings"] = _ordered(data["settings"] + earlier)
    data["summary"] = summarise(data["settings"])
    data["wall_s"] = round(time.perf_counter() - t0, 1)
    write_transfer(path, data)
    log(f"transfer: {data['summary']['met']} of {data['summary']['settings']} setting(s) reach "
        f"the target; written {path}")
    return data


def earlier_settings(path: Path, data: Mapping[str, Any], names: Sequence[str],
                     log: Log) -> list[dict[str, Any]]:
    """Settings of an earlier finished transfer.json that this one keeps: those not run again,
    when it transferred the same round with the same budget (so runs of a few settings at a
    time add up). An incompatible or unreadable earlier file is moved aside, with a log line."""
    if not path.is_file():
        return []
    try:
        old = json.loads(path.read_text())
        same = (old.get("format") == TRANSFER_FORMAT and old.get("status") == "finished"
                and old.get("budget") == json.loads(json.dumps(data["budget"]))
                and (old.get("run") or {}).get("round") == data["run"]["round"])
    except (OSError, ValueError, AttributeError):
        old, same = None, False
    if not same:
        n = 0
        while path.with_name(f"transfer_superseded_{n}.json").exists():
            n += 1
        aside = path.with_name(f"transfer_superseded_{n}.json")
        path.rename(aside)
        log(f"transfer: the earlier {path.name} is of another budget, round or unfinished: "
            f"moved to {aside.name}")
        return []
    kept = [e for e in old.get("settings", []) if e.get("name") not in set(names)]
    if kept:
        log(f"transfer: keeping {len(kept)} setting(s) of the earlier {path.name} (same round "
            f"and budget): {[e['name'] for e in kept]}")
    return kept


def _ordered(entries: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Entries in the order of SETTINGS (unknown names last)."""
    order = {n: i for i, n in enumerate(SETTINGS)}
    return sorted(entries, key=lambda e: order.get(e.get("name"), len(order)))


def summarise(entries: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """How many settings reach the target, and which miss it."""
    return {"settings": len(entries), "met": sum(1 for e in entries if e.get("meets_target")),
            "missed": [e["name"] for e in entries if not e.get("meets_target")],
            "min_ratio": min((e["ratio"] for e in entries if e.get("ratio") is not None), default=None)}


def write_transfer(path: Path, data: Mapping[str, Any]) -> None:
    """transfer.json through a temporary file and a rename (a reader sees old or new)."""
    write_json(path, {**data, "versions": package_versions()})


# ---------------------------------------------------------------------------- the table

TABLE_HEADER = ("setting", "metric", "IRL-reward PPO", "true-reward PPO", "BC",
                "IRL policy as is", "ratio IRL/true", "target")


def table_rows(data: Mapping[str, Any]) -> list[list[str]]:
    """One row per setting of a transfer.json dict (cells as text)."""
    target = float(data.get("target_ratio", TARGET_RATIO))
    rows = []
    for e in data.get("settings", []):
        met = e.get("meets_target")
        rows.append([f"{e['name']} ({e['what']})", e["metric"], _fmt_seeds(e["irl_reward_ppo"]),
                     _fmt_seeds(e["true_reward_ppo"]), _fmt(e["bc"]["mean"]),
                     _fmt(e["irl_policy"]["mean"]), _fmt(e.get("ratio")),
                     f">= {target:g}: " + ("met" if met else "n/a" if met is None else "MISSED")])
    return rows


def format_table(data: Mapping[str, Any]) -> str:
    """Plain-text table of a transfer.json dict."""
    table = [list(TABLE_HEADER)] + table_rows(data)
    widths = [max(len(r[i]) for r in table) for i in range(len(TABLE_HEADER))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in table)


def _fmt_seeds(arm: Mapping[str, Any]) -> str:
    seeds = arm.get("per_seed") or []
    text = _fmt(arm.get("mean"))
    if len(seeds) > 1:
        text += " (" + ", ".join(_fmt(v) for v in seeds) + ")"
    return text


def _mean(values: Sequence[float | None]) -> float | None:
    good = [v for v in values if v is not None]
    return float(np.mean(good)) if good and len(good) == len(values) else None


def _ratio(a: float | None, b: float | None) -> float | None:
    from .. import metrics as M
    if a is None or b is None:
        return None
    return M.ratio(a, b)


def _fmt(x: Any) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.3f}"


def _log(text: str) -> None:
    import logging
    logging.getLogger("swarm_irl.transfer").info(text)
