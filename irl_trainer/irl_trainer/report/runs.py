"""Find and validate IRL run directories (what `run_irl` writes) for the report.

A run directory holds metrics.json (task, mode, config, versions, expert, rounds[]) beside
reward_round<k>.safetensors, policy_round<k>/ and bags/round<k>_learner/. `swarm-irl
reproduce` writes one such directory per setting under a common root; `find_runs` accepts
either form. Paths in metrics.json are relative to the run directory (algorithm/run_paths.py),
so a copied or moved run reads its own files. In an older metrics.json they are as the run was
given them. The run's own copy in the default layout is then tried first, then the stored
path from the working directory, the run directory and its ancestors.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from epuck_sim.tasks import task_names
from policy_node.irl_features import MODES

from ..algorithm import run_paths
from ..algorithm.run_paths import METRICS_FILE

ROUND_FIELDS = ("round", "policy_scores", "expert_scores", "task_metric", "task_metric_ratio",
                "true_return_ratio", "reward_recovery", "discriminator_accuracy")


class ReportError(ValueError):
    """Input the report cannot use; the message names the file and the field."""


@dataclass(frozen=True)
class Run:
    """One validated IRL run: its directory and parsed metrics.json."""

    directory: Path
    metrics: dict[str, Any]

    @property
    def task(self) -> str:
        return str(self.metrics["task"])

    @property
    def mode(self) -> str:
        return str(self.metrics["mode"])

    @property
    def name(self) -> str:
        """Setting label used in file names and headings: <task>_<mode>."""
        return f"{self.task}_{self.mode}"

    @property
    def rounds(self) -> list[dict[str, Any]]:
        return list(self.metrics["rounds"])

    @property
    def final_round(self) -> int:
        """The returned round: round_selection.selected when metrics.json has it, else the last."""
        sel = (self.metrics.get("round_selection") or {}).get("selected")
        if isinstance(sel, int) and 0 <= sel < len(self.rounds):
            return int(self.rounds[sel]["round"])
        return int(self.rounds[-1]["round"])

    @property
    def final_record(self) -> dict:
        """The per-round record of final_round."""
        k = self.final_round
        return next((r for r in self.rounds if int(r["round"]) == k), self.rounds[-1])

    def expert_bags(self) -> list[Path]:
        """Expert bag directories named in metrics.json, resolved; errors name the missing one."""
        bags = self.metrics["expert"].get("bags")
        if not isinstance(bags, list) or not bags:
            raise ReportError(f"{self.metrics_path}: field expert.bags must be a non-empty list")
        return [self._resolve(str(b), None, "expert.bags") for b in bags]

    def learner_bag(self, k: int) -> Path:
        """rosbag2 directory of round k's learner states."""
        rec = self._round(k)
        return self._resolve(rec.get("bag"), Path("bags") / f"round{k}_learner", f"rounds[{k}].bag")

    def reward_path(self, k: int) -> Path:
        """reward_round<k>.safetensors of round k."""
        rec = self._round(k)
        return self._resolve(rec.get("reward"), Path(f"reward_round{k}.safetensors"),
                             f"rounds[{k}].reward")

    @property
    def metrics_path(self) -> Path:
        return self.directory / METRICS_FILE

    def _round(self, k: int) -> dict[str, Any]:
        for rec in self.rounds:
            if int(rec["round"]) == k:
                return rec
        raise ReportError(f"{self.metrics_path}: no round {k} in field rounds")

    def _resolve(self, stored: Any, default: Path | None, field: str) -> Path:
        """The stored path against the run directory (an absolute one as it is); a field
        left out means the default layout. For an older metrics.json: the run's own copy
        (default layout) first, so a moved run stays self-contained, then the stored path
        as run_paths.candidates finds it, then its name in the run directory."""
        given = isinstance(stored, str) and bool(stored)
        if run_paths.relative_to_run(self.metrics):
            candidates = (run_paths.candidates(stored, self.directory, self.metrics) if given
                          else [self.directory / default] if default is not None else [])
        else:
            candidates = [self.directory / default] if default is not None else []
            if given:
                candidates += run_paths.candidates(stored, self.directory, self.metrics)
                candidates.append(self.directory / Path(stored).name)
        for c in candidates:
            if c.exists():
                return c
        tried = ", ".join(str(c) for c in candidates[:4]) or "nothing"
        if len(candidates) > 4:
            tried += f" and {len(candidates) - 4} ancestor folder(s)"
        raise ReportError(f"{self.metrics_path}: field {field} points to a missing path "
                          f"(tried {tried})")


def load_run(directory: str | Path) -> Run:
    """Parse and validate <directory>/metrics.json."""
    directory = Path(directory)
    path = directory / METRICS_FILE
    if not path.is_file():
        raise ReportError(f"{directory}: no {METRICS_FILE} (not an IRL run directory)")
    try:
        metrics = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReportError(f"{path}: not readable JSON ({exc})") from exc
    validate_metrics(metrics, path)
    return Run(directory, metrics)


def validate_metrics(metrics: Any, path: Path) -> None:
    """Check the fields the report reads; the error names the file and the field."""
    if not isinstance(metrics, dict):
        raise ReportError(f"{path}: top level must be a JSON object")
    for key, kind in (("task", str), ("mode", str), ("config", dict), ("versions", dict),
                      ("expert", dict), ("rounds", list)):
        if not isinstance(metrics.get(key), kind):
            raise ReportError(f"{path}: field {key!r} missing or not a {kind.__name__}")
    if metrics["task"] not in task_names():
        raise ReportError(f"{path}: field 'task' is {metrics['task']!r}, expected one of {task_names()}")
    if metrics["mode"] not in MODES:
        raise ReportError(f"{path}: field 'mode' is {metrics['mode']!r}, expected one of {MODES}")
    if not metrics["rounds"]:
        raise ReportError(f"{path}: field 'rounds' is empty (the run finished no round)")
    for i, rec in enumerate(metrics["rounds"]):
        if not isinstance(rec, dict):
            raise ReportError(f"{path}: rounds[{i}] is not an object")
        for key in ROUND_FIELDS:
            if key not in rec:
                raise ReportError(f"{path}: rounds[{i}] has no field {key!r}")
        rr = rec["reward_recovery"]
        for key in ("pearson", "spearman", "epic"):
            if not isinstance(rr, dict) or not _number(rr.get(key)):
                raise ReportError(f"{path}: rounds[{i}].reward_recovery.{key} missing or not a number")
        metric = rec["task_metric"]
        for side in ("policy_scores", "expert_scores"):
            if not isinstance(rec[side], dict) or not _number(rec[side].get(metric)):
                raise ReportError(f"{path}: rounds[{i}].{side}.{metric} missing or not a number")


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and (math.isfinite(v) or math.isnan(v))


def find_runs(paths: str | Path | Iterable[str | Path]) -> list[Run]:
    """Runs in the given directories: each is a run itself or a root of run subdirectories."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    runs: list[Run] = []
    for p in map(Path, paths):
        if not p.is_dir():
            raise ReportError(f"{p}: not a directory")
        if (p / METRICS_FILE).exists():
            runs.append(load_run(p))
            continue
        subs = sorted(d for d in p.iterdir() if d.is_dir() and (d / METRICS_FILE).exists())
        if not subs:
            raise ReportError(f"{p}: no {METRICS_FILE} here or in its subdirectories "
                              "(expected the output of `swarm-irl train` or `reproduce`)")
        # the registry's order (the paper's: searching before navigation), then by mode
        runs.extend(sorted((load_run(d) for d in subs),
                           key=lambda r: (task_names().index(r.task), MODES.index(r.mode), r.directory.name)))
    return runs
