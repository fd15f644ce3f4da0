"""The report's "Transfer" section: a run's transfer.json (swarm-irl transfer) as a table.

Rendered only when the run directory holds a transfer.json; a file that is there but
unusable raises ReportError naming the file and the field, like the rest of the report.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from . import document as doc
from ..algorithm.transfer import ARMS
from .runs import ReportError

TRANSFER_FILE = "transfer.json"
TRANSFER_FORMAT = "swarm-irl-transfer/1"
_ENTRY_FIELDS = ("name", "what", "metric", *ARMS)


def read_transfer(run_dir: Path) -> dict[str, Any] | None:
    """transfer.json of a run directory, None if there is none; ReportError if unusable."""
    path = Path(run_dir) / TRANSFER_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != TRANSFER_FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise ReportError(f"{path}: field format is {got!r}, expected {TRANSFER_FORMAT!r}")
    for i, e in enumerate(data.get("settings") or []):
        for key in _ENTRY_FIELDS:
            if not isinstance(e, dict) or key not in e:
                raise ReportError(f"{path}: field settings[{i}].{key} is missing")
        for arm in ARMS:
            if not isinstance(e[arm], dict) or "mean" not in e[arm]:
                raise ReportError(f"{path}: field settings[{i}].{arm}.mean is missing")
    for key in ("budget", "run"):
        if not isinstance(data.get(key), dict):
            raise ReportError(f"{path}: field {key} is missing")
    return data


def transfer_blocks(run_dir: Path) -> list[doc.Block]:
    """The section's blocks (empty without transfer.json)."""
    from ..algorithm.transfer import TABLE_HEADER, table_rows
    data = read_transfer(run_dir)
    if data is None:
        return []
    b = data["budget"]
    seeds = b.get("seeds") or []
    status = data.get("status", "-")
    summary = data.get("summary") or {}
    bc = data.get("bc") or {}
    text = (f"`swarm-irl transfer {run_dir}`: PPO trained from scratch on this run's returned "
            f"reward (round {data['run'].get('round')}, with the standardisation and shaping PPO "
            f"saw in the run) in settings the run never saw, each the run's arena with one change. "
            f"Beside it: PPO on the true reward with the same budget ({b.get('robot_steps')} "
            f"robot-steps, K = {b.get('ppo_epochs')}, {b.get('ppo_arenas')} arenas, seeds "
            f"{seeds}), behaviour cloning (BC) from the run's expert bags "
            f"({bc.get('pairs', '-')} observation-command pairs), and the run's returned policy "
            f"as it is. Scores: the true task metric of deterministic evaluation, "
            f"{b.get('eval_episodes')} episodes per policy on the layouts of seed "
            f"{b.get('eval_seed')}; with several seeds the mean, then the seeds. Target: "
            f"learned-reward PPO >= {data.get('target_ratio')} x true-reward PPO in every setting.")
    result = (f"Status: {status}. {summary.get('met', 0)} of {summary.get('settings', 0)} "
              f"setting(s) reach the target" + (f"; missed: {', '.join(summary['missed'])}."
                                                 if summary.get("missed") else "."))
    return [doc.Heading(3, "Transfer"), doc.Paragraph(text),
            doc.Table(list(TABLE_HEADER), table_rows(data)), doc.Paragraph(result)]
