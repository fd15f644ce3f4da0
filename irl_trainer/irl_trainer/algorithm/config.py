"""IRLConfig = a Budget (how much compute) + a Recipe (which algorithm), the only declaration
of an IRL-RL option.

Two named recipes: `paper`, the literal loop of the paper's Section 3.2, and `default`, the
deviations that measured better (each field's help says what it does and where its evidence
is; the measurements are in docs/irl.md). Two named budgets: `paper` (Table 1: 3 rounds x
250k robot-steps, K = 80) and `quick` (the main job's few minutes). The arena the learner
trains in comes from the expert bags' description; `arena_overrides` is the only way to
change it, explicit, so the loop can log and record it.

The `swarm-irl` flags and the trainer_node parameters are generated from these fields
(`option_fields`, `parse_assignment`, `format_mapping`), so no default or spelling is
written twice. The fields are flat on IRLConfig (`cfg.rounds`, `cfg.warm_start`);
`cfg.budget` and `cfg.recipe` give the two halves back.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Mapping

from epuck_sim.config import SimConfig
from epuck_sim.files import jsonable
from policy_node.ppo.config import PPOConfig

from epuck_sim.tasks import task_names
from policy_node.irl_features import MODES
from policy_node.reward_arch import ARCHITECTURES, DEFAULT_ARCH
from ..irl.selection import SELECTIONS
from ..reward_net import RewardTrainConfig

HISTORIES = ("all", "last")
OMEGA0_INITS = ("random", "random_policy")
#: PPOConfig fields the loop sets from the budget (one spelling each: the Budget field)
PPO_FROM_BUDGET = {"total_robot_steps": "robot_steps_per_round", "epochs": "ppo_epochs",
                   "seed": "seed"}
#: fields of earlier versions and where their job went (named by from_dict's refusal)
REMOVED_FIELDS = {
    "gamma": "the run has one discount, PPO's: ppo={'gamma': ...}",
    "num_robots": "the arena comes from the bags; change it with arena_overrides",
    "episode_steps": "the arena comes from the bags; change it with arena_overrides",
    "sim": "renamed arena_overrides",
    "reward_form": "removed: log_d was a comparison (docs/irl.md), PPO sees the logit R",
    "reward_baseline": "replaced by potential_reward (the 'still' baseline was a comparison)",
    "selection_flag_weight": "removed: fixed at 1.0 (irl/selection.py)",
    "stochastic_collection": "removed: pi_k's states are always collected with its noise",
    "disc_max_accuracy": "removed: the discriminator accuracy cap never acted in searching and was "
                         "mixed in navigation (docs/irl.md, 'Rounds that do not turn')",
}


def _opt(default: Any = dataclasses.MISSING, *, help: str, factory: Any = dataclasses.MISSING,
         **meta: Any) -> Any:
    """A dataclass field whose metadata carries its help text (and choices / minimum)."""
    kwargs: dict[str, Any] = {"metadata": {"help": help, **meta}}
    if factory is not dataclasses.MISSING:
        kwargs["default_factory"] = factory
    else:
        kwargs["default"] = default
    return field(**kwargs)


@dataclass(frozen=True, kw_only=True)
class Budget:
    """How much compute a run spends: rounds, PPO steps, episodes, seed. Defaults: the paper's."""

    rounds: int = _opt(3, min=1, help="PPO trainings pi_0 .. pi_{rounds-1} (the paper: 3)")
    robot_steps_per_round: int = _opt(250_000, min=1, help=(
        "PPO budget per round in robot-steps (Table 1, IRL-RL: 250k)"))
    ppo_epochs: int = _opt(80, min=1, help="PPO's K epochs per update (Table 1: 80)")
    ppo_arenas: int = _opt(4, min=1, help="simulated arenas stepped together during PPO")
    collect_episodes: int = _opt(8, min=1, help=(
        "arena-episodes of pi_k's states collected per round (omega_{k+1} trains on them)"))
    eval_episodes: int = _opt(8, min=1, help="deterministic arena-episodes per evaluation of pi_k")
    coverage_per_source: int = _opt(3000, min=1, help=(
        "rows per source (expert, learner, random policy) of the reward-recovery coverage mix"))
    epic_samples: int = _opt(64, min=1, help=(
        "Monte-Carlo states per EPIC expectation (a multiple of 4 also reports their share of "
        "the standard error; measured: at 64 it is below 1e-4, the coverage rows dominate)"))
    seed: int = _opt(0, min=0, help="seed of omega_0, PPO, the collections and the reward training")
    ppo: dict[str, Any] = _opt(factory=dict, keys_of=PPOConfig, exclude=tuple(PPO_FROM_BUDGET), help=(
        "extra PPOConfig fields as KEY=VALUE, e.g. lr_actor=1e-3 (the quick budget's); "
        "gamma=... is the run's one discount (PPO's, also the potential shaping's and EPIC's)"))

    def __post_init__(self) -> None:
        _check_budget(self)

    @property
    def gamma(self) -> float:
        """The run's one discount: PPO's (ppo['gamma'], else PPOConfig's default)."""
        return float(self.ppo.get("gamma", PPOConfig.gamma))


@dataclass(frozen=True, kw_only=True)
class Recipe:
    """Which loop runs. Defaults: the measured deviations (`default`); RECIPES['paper'] is the
    paper's literal loop. Box-arena switches are no-ops without boxes (navigation)."""

    omega0: str = _opt("random_policy", choices=OMEGA0_INITS, help=(
        "omega_0: random weights (the paper) or random_policy: trained on expert vs uniform-"
        "random-policy states. Searching pi_0 collected 9.13 and 6.38 boxes instead of 0-0.75 "
        "(docs/irl.md, 'What recovers it', runs 13-16)"))
    learner_history: str = _opt("all", choices=HISTORIES, help=(
        "omega_{k+1} is trained against the states of all earlier rounds or of the last one "
        "(the paper). With random_negatives, navigation omega_1 reached Pearson 0.97 instead of "
        "0.26-0.34 (docs/irl.md, 'The loop')"))
    random_negatives: bool = _opt(True, help=(
        "2 episodes of a uniform-random policy join omega_{k+1}'s label-0 set (off: the paper)"))
    warm_start: bool = _opt(True, help=(
        "pi_k starts from the earlier round whose states best match the expert's, if it beats "
        "the random policy (off: fresh weights each round, the paper). Searching seed 1: 0.63 -> "
        "6.63 boxes (docs/irl.md, runs 12-13)"))
    trim_at_completion: bool = _opt(True, help=(
        "box arenas: expert and learner episodes end, for the reward, once all boxes are found "
        "(73 % of the expert's rows are after that; docs/irl.md, 'Searching')"))
    absorb_at_completion: bool = _opt(True, help=(
        "box arenas: PPO earns 0 in an arena once its task is complete (absorbing state, the "
        "counterpart of trim_at_completion)"))
    potential_reward: bool = _opt(True, help=(
        "box arenas: PPO optimises gamma Phi(s') - Phi(s) + the learned value of the flag, "
        "Phi(s) = R of staying at s, instead of R itself (the paper). Searching, paper budget: "
        "0 boxes without it, 10.0 and 6.25 with it; its EPIC to the true reward 0.03 against "
        "R's 0.68-0.70 (docs/irl.md, runs 9-12)"))
    potential_weight: float = _opt(0.5, min=0.0, help=(
        "weight of the shaping part of potential_reward (0: the learned flag value alone); 0.5 "
        "returned 10, 10, 10, 9.75 boxes on seeds 0-3 (docs/irl.md, runs 17-22)"))
    reward_std: float = _opt(0.1, min=0.0, exclusive_min=True, help=(
        "std of the standardised learned reward PPO sees (raw logits reach +-7 and PPO learned "
        "nothing in 100k robot-steps on them; docs/irl.md, 'Reward network')"))
    select_round: str = _opt("state_match", choices=SELECTIONS, help=(
        "the returned policy: state_match = the round whose states best match the expert's, or "
        "last (the paper). state_match returned the best round in all 20 runs of docs/irl.md's "
        "searching table"))
    grad_penalty: float = _opt(0.0, min=0.0, help=(
        "R1 gradient penalty (Mescheder et al. 2018) on the discriminator of the rounds, "
        "omega_1 .. : loss + grad_penalty / 2 * E_expert |d R / d x|^2 (0: off). Replayed: "
        "navigation omega_2's EPIC 0.24-0.28 -> 0.04-0.20, but in searching it turned a good "
        "reward in one run (docs/irl.md, 'Rounds that do not turn'); off in both recipes"))
    reward_average: int = _opt(1, min=1, help=(
        "PPO of round k (and the round's reward file) sees the parameter average of the last "
        "reward_average discriminators omega_{k-n+1} .. omega_k (1: omega_k alone, the paper). "
        "2 kept the one turned searching run from turning (10.0, 10.0, 9.88 boxes instead of "
        "10.0, 9.75, 0; docs/irl.md, 'Rounds that do not turn')"))
    reward_net: str = _opt(DEFAULT_ARCH, choices=tuple(ARCHITECTURES), help=(
        "architecture of the reward network R_omega (policy_node/reward_arch.py): "
        + "; ".join(f"{a.name}: {a.summary}" for a in ARCHITECTURES.values())))
    reward_train: RewardTrainConfig = _opt(factory=RewardTrainConfig, keys_of=RewardTrainConfig, help=(
        "reward-network training (RewardTrainConfig) fields as KEY=VALUE, e.g. max_steps=4000"))

    def __post_init__(self) -> None:
        _check_recipe(self)


@dataclass(frozen=True, kw_only=True)
class IRLConfig(Recipe, Budget):
    """One IRL-RL run: task and feature mode, a Budget, a Recipe, explicit arena overrides."""

    task: str = _opt("searching", choices=task_names, help="task of the expert bags (a registered task)")
    mode: str = _opt("segmented", choices=MODES, help="feature mode (Table 2)")
    arena_overrides: dict[str, Any] = _opt(factory=dict, keys_of=SimConfig, exclude=("task",), help=(
        "explicit changes of the learner's arena (SimConfig fields) as KEY=VALUE, e.g. "
        "episode_steps=500; logged and recorded in metrics.json beside the bags' arena"))

    def __post_init__(self) -> None:
        _check_choice(self, fields_by_name(IRLConfig)["task"])
        _check_choice(self, fields_by_name(IRLConfig)["mode"])
        _check_budget(self)
        _check_recipe(self)
        object.__setattr__(self, "arena_overrides",
                           _check_mapping(self, fields_by_name(IRLConfig)["arena_overrides"]))

    # -- construction from named presets ---------------------------------------------------
    @classmethod
    def make(cls, *, budget: str | Budget = "paper", recipe: str | Recipe = "default",
             **kwargs: Any) -> "IRLConfig":
        """A config from a named (or given) budget and recipe; kwargs override single fields.
        Mapping fields in kwargs (ppo, reward_train as a dict) are merged over the preset's."""
        b = _preset(BUDGETS, "budget", budget)
        r = _preset(RECIPES, "recipe", recipe)
        base = {**_shallow(b), **_shallow(r)}
        if isinstance(kwargs.get("ppo"), Mapping):
            kwargs["ppo"] = {**base["ppo"], **kwargs["ppo"]}
        if isinstance(kwargs.get("reward_train"), Mapping):
            kwargs["reward_train"] = _reward_train(base["reward_train"], kwargs["reward_train"])
        unknown = sorted(set(kwargs) - set(fields_by_name(cls)))
        if unknown:
            raise ValueError(f"IRLConfig: unknown field(s) {unknown}" + _removed_hint(unknown))
        return cls(**{**base, **kwargs})

    @classmethod
    def paper(cls, **kwargs: Any) -> "IRLConfig":
        """The literal paper loop (RECIPES['paper']) with the paper budget; kwargs override."""
        return cls.make(recipe="paper", **kwargs)

    @property
    def budget(self) -> Budget:
        return Budget(**{f.name: getattr(self, f.name) for f in dataclasses.fields(Budget)})

    @property
    def recipe(self) -> Recipe:
        return Recipe(**{f.name: getattr(self, f.name) for f in dataclasses.fields(Recipe)})

    def recipe_name(self) -> str:
        """'default' or 'paper' when the recipe is one of them, else the closer one plus its
        changed fields, e.g. "default + warm_start=False" (for logs)."""
        mine = _shallow(self.recipe)
        diffs = {name: {k: v for k, v in mine.items() if _shallow(r)[k] != v}
                 for name, r in RECIPES.items()}
        name = min(diffs, key=lambda n: len(diffs[n]))
        extra = ", ".join(f"{k}={v!r}" for k, v in diffs[name].items())
        return name + (f" + {extra}" if extra else "")

    # -- metrics.json / resume -------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready nested view: task, mode, budget, recipe, arena_overrides."""
        return {"task": self.task, "mode": self.mode,
                "budget": jsonable(dataclasses.asdict(self.budget)),
                "recipe": jsonable(dataclasses.asdict(self.recipe)),
                "arena_overrides": jsonable(dict(self.arena_overrides))}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "IRLConfig":
        """Inverse of to_dict; an unknown key (also a field of an earlier version) is refused
        with a message naming it. Missing keys take the defaults."""
        if not isinstance(data, Mapping):
            raise ValueError(f"IRLConfig.from_dict: expected a mapping, got {type(data).__name__}")
        top = ("task", "mode", "budget", "recipe", "arena_overrides")
        _refuse_unknown("IRLConfig", data, top)
        kwargs: dict[str, Any] = {k: data[k] for k in ("task", "mode", "arena_overrides") if k in data}
        for part, klass in (("budget", Budget), ("recipe", Recipe)):
            section = data.get(part, {})
            if not isinstance(section, Mapping):
                raise ValueError(f"IRLConfig.from_dict: '{part}' must be a mapping, got {section!r}")
            _refuse_unknown(f"IRLConfig.{part}", section, [f.name for f in dataclasses.fields(klass)])
            kwargs.update(section)
        if "reward_train" in kwargs:
            kwargs["reward_train"] = _reward_train(RewardTrainConfig(), kwargs["reward_train"])
        return cls(**kwargs)          # JSON lists become tuples in the mapping checks


# ---------------------------------------------------------------------------- options

def fields_by_name(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls)}


def option_fields() -> list[dataclasses.Field]:
    """The fields a user sets by flag or parameter besides task and mode, in the order
    Budget, Recipe, arena_overrides (the order of --help and of the node's declaration)."""
    by_name = fields_by_name(IRLConfig)
    names = ([f.name for f in dataclasses.fields(Budget)] + [f.name for f in dataclasses.fields(Recipe)]
             + ["arena_overrides"])
    return [by_name[n] for n in names]


def choices_of(f: dataclasses.Field) -> tuple[Any, ...]:
    """The allowed values of a choice field (a callable is asked each time: the task registry
    may have grown since the field was declared)."""
    choices = f.metadata["choices"]
    return tuple(choices() if callable(choices) else choices)


def option_kind(f: dataclasses.Field) -> str:
    """'int', 'float', 'bool', 'choice' or 'mapping' (KEY=VALUE pairs of another dataclass)."""
    if "keys_of" in f.metadata:
        return "mapping"
    if "choices" in f.metadata:
        return "choice"
    hint = typing.get_type_hints(IRLConfig)[f.name]
    return {int: "int", float: "float", bool: "bool", str: "str"}[hint]


def mapping_keys(f: dataclasses.Field) -> list[str]:
    """The KEY names a mapping option accepts."""
    excluded = set(f.metadata.get("exclude", ()))
    return [g.name for g in dataclasses.fields(f.metadata["keys_of"]) if g.name not in excluded]


def parse_assignment(f: dataclasses.Field, text: str) -> tuple[str, Any]:
    """'KEY=VALUE' of a mapping option -> (key, value typed as the target dataclass's field);
    ValueError naming the key and what is allowed. Tuples are comma-separated."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ValueError(f"{f.name}: expected KEY=VALUE, got {text!r}")
    target = f.metadata["keys_of"]
    if key in f.metadata.get("exclude", ()):
        where = PPO_FROM_BUDGET.get(key) if target is PPOConfig else None
        raise ValueError(f"{f.name}: {key} is not set here" + (f" (use {where})" if where else ""))
    allowed = mapping_keys(f)
    if key not in allowed:
        raise ValueError(f"{f.name}: unknown key {key!r}; {target.__name__} fields: {', '.join(allowed)}")
    hint = typing.get_type_hints(target)[key]
    try:
        return key, _convert(hint, raw.strip())
    except ValueError as exc:
        raise ValueError(f"{f.name}: {key}={raw!r}: {exc}") from None


def format_mapping(value: Any) -> list[str]:
    """A mapping option's value as KEY=VALUE strings (the inverse of parse_assignment)."""
    items = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else dict(value)
    out = []
    for k, v in items.items():
        if isinstance(v, (tuple, list)):
            v = ",".join(str(x) for x in v)
        out.append(f"{k}={v}")
    return out


def help_text(f: dataclasses.Field) -> str:
    """A field's help plus its value in each named preset, e.g. 'default True, paper False'."""
    text = f.metadata["help"]
    presets = RECIPES if f.name in fields_by_name(Recipe) else BUDGETS
    if f.name in fields_by_name(Recipe) or f.name in fields_by_name(Budget):
        shown = ", ".join(f"{n} {_show(getattr(p, f.name))}" for n, p in presets.items())
        text += f" [{'recipe' if presets is RECIPES else 'budget'} {shown}]"
    return text


def _show(v: Any) -> str:
    if dataclasses.is_dataclass(v):
        return "defaults" if v == type(v)() else " ".join(format_mapping(v))
    if isinstance(v, dict):
        return " ".join(format_mapping(v)) or "-"
    return str(v)


def _convert(hint: Any, raw: str) -> Any:
    if hint is bool:
        low = raw.lower()
        if low in ("true", "1", "yes", "on"):
            return True
        if low in ("false", "0", "no", "off"):
            return False
        raise ValueError("expected true or false")
    if hint is int:
        return int(raw)
    if hint is float:
        return float(raw)
    if hint is str:
        return raw
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        elem = args[0]
        parts = [p.strip() for p in raw.split(",") if p.strip()]
        return tuple(elem(p) for p in parts)
    raise ValueError(f"cannot parse a value of type {hint}")


# ---------------------------------------------------------------------------- validation

def _check_budget(cfg: Any) -> None:
    for f in dataclasses.fields(Budget):
        if f.name != "ppo":
            _check_number(cfg, f)
    object.__setattr__(cfg, "ppo", _check_mapping(cfg, fields_by_name(Budget)["ppo"]))


def _check_recipe(cfg: Any) -> None:
    for f in dataclasses.fields(Recipe):
        if f.name == "reward_train":
            if not isinstance(cfg.reward_train, RewardTrainConfig):
                raise ValueError(f"{_cls(cfg)}.reward_train must be a RewardTrainConfig, got "
                                 f"{cfg.reward_train!r}")
        elif "choices" in f.metadata:
            _check_choice(cfg, f)
        else:
            _check_number(cfg, f)


def _cls(cfg: Any) -> str:
    return type(cfg).__name__


def _check_choice(cfg: Any, f: dataclasses.Field) -> None:
    value = getattr(cfg, f.name)
    if value not in choices_of(f):
        raise ValueError(f"{_cls(cfg)}.{f.name} must be one of {choices_of(f)}, "
                         f"got {value!r}")


def _check_number(cfg: Any, f: dataclasses.Field) -> None:
    """bool / int / float fields: the right type (bools are not ints), finite, above min."""
    value, hint = getattr(cfg, f.name), typing.get_type_hints(type(cfg))[f.name]
    name = f"{_cls(cfg)}.{f.name}"
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if hint is int and not isinstance(value, int):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    low = f.metadata.get("min")
    if low is not None:
        if f.metadata.get("exclusive_min") and not value > low:
            raise ValueError(f"{name} must be > {low}, got {value!r}")
        if value < low:
            raise ValueError(f"{name} must be >= {low}, got {value!r}")


def _check_mapping(cfg: Any, f: dataclasses.Field) -> dict[str, Any]:
    """A mapping field: a dict whose keys are fields of its target (minus the excluded ones),
    values of the target's types; PPO values are checked by building a PPOConfig."""
    value = getattr(cfg, f.name)
    name = f"{_cls(cfg)}.{f.name}"
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} must be a mapping of {f.metadata['keys_of'].__name__} fields, "
                         f"got {value!r}")
    target = f.metadata["keys_of"]
    excluded = set(f.metadata.get("exclude", ()))
    bad = sorted(k for k in value if k in excluded)
    if bad:
        hint = "; ".join(f"{k}: use {PPO_FROM_BUDGET[k]}" for k in bad if k in PPO_FROM_BUDGET)
        raise ValueError(f"{name}: {bad} cannot be set here" + (f" ({hint})" if hint else ""))
    unknown = sorted(set(value) - set(mapping_keys(f)))
    if unknown:
        raise ValueError(f"{name}: unknown {target.__name__} field(s) {unknown}")
    hints = typing.get_type_hints(target)
    out: dict[str, Any] = {}
    for k, v in value.items():
        out[k] = _typed(f"{name}[{k!r}]", hints[k], v)
    if target is PPOConfig:
        try:
            PPOConfig(**out)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: {exc}") from None
    return out


def _typed(name: str, hint: Any, v: Any) -> Any:
    """v checked against a target field's type; JSON lists become tuples for tuple fields."""
    if hint is bool:
        ok = isinstance(v, bool)
    elif hint is int:
        ok = isinstance(v, int) and not isinstance(v, bool)
    elif hint is float:
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        v = float(v) if ok else v
    elif hint is str:
        ok = isinstance(v, str)
    elif typing.get_origin(hint) is tuple and isinstance(v, (list, tuple)):
        elem = typing.get_args(hint)[0]
        ok = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        v = tuple(elem(x) for x in v) if ok else v
    else:
        ok = False
    if not ok:
        raise ValueError(f"{name} must be of type {getattr(hint, '__name__', hint)}, got {v!r}")
    return v


# ---------------------------------------------------------------------------- helpers

def _preset(table: Mapping[str, Any], what: str, value: Any) -> Any:
    if isinstance(value, str):
        if value not in table:
            raise ValueError(f"unknown {what} {value!r}; the {what}s are {tuple(table)}")
        return table[value]
    return value


def _shallow(obj: Any) -> dict[str, Any]:
    """Fields of a dataclass instance without recursing (copies the dict fields)."""
    return {f.name: (dict(v) if isinstance(v := getattr(obj, f.name), dict) else v)
            for f in dataclasses.fields(obj)}


def _reward_train(base: RewardTrainConfig, changes: Any) -> RewardTrainConfig:
    if isinstance(changes, RewardTrainConfig):
        return changes
    if not isinstance(changes, Mapping):
        raise ValueError(f"IRLConfig.reward_train must be a mapping of RewardTrainConfig fields, "
                         f"got {changes!r}")
    allowed = [f.name for f in dataclasses.fields(RewardTrainConfig)]
    _refuse_unknown("IRLConfig.reward_train", changes, allowed)
    hints = typing.get_type_hints(RewardTrainConfig)
    typed = {k: _typed(f"IRLConfig.reward_train[{k!r}]", hints[k], v) for k, v in changes.items()}
    try:
        return dataclasses.replace(base, **typed)
    except ValueError as exc:
        raise ValueError(f"IRLConfig.reward_train: {exc}") from None


def _refuse_unknown(where: str, data: Mapping[str, Any], allowed: Any) -> None:
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown} (known: {', '.join(allowed)})"
                         + _removed_hint(unknown))


def _removed_hint(names: list[str]) -> str:
    notes = [f"{n}: {REMOVED_FIELDS[n]}" for n in names if n in REMOVED_FIELDS]
    return ("; " + "; ".join(notes)) if notes else ""


# ---------------------------------------------------------------------------- presets

#: the two recipes: the paper's literal loop and the measured deviations
RECIPES: dict[str, Recipe] = {
    "default": Recipe(),
    "paper": Recipe(omega0="random", learner_history="last", random_negatives=False,
                    warm_start=False, trim_at_completion=False, absorb_at_completion=False,
                    potential_reward=False, select_round="last"),
}
#: the two budgets: the paper's (Table 1) and the main job's quick one (a few minutes on 2 cores;
#: the higher actor learning rate makes up for the shorter PPO)
BUDGETS: dict[str, Budget] = {
    "paper": Budget(),
    "quick": Budget(robot_steps_per_round=100_000, ppo_epochs=20, collect_episodes=4,
                    eval_episodes=4, ppo={"lr_actor": 1e-3}),
}


__all__ = ["Budget", "Recipe", "IRLConfig", "RECIPES", "BUDGETS", "HISTORIES", "OMEGA0_INITS",
           "SELECTIONS", "REMOVED_FIELDS", "option_fields", "option_kind", "mapping_keys",
           "parse_assignment", "format_mapping", "help_text"]
