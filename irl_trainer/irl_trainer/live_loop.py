"""The IRL-RL rounds against a live graph, without ROS: the live collector's run.

The rounds are those of the offline loop (algorithm.rounds.run_round); only the collection
differs: pi_k and omega_k are pushed to the robots' policy nodes and the recorder records
a bag of them driving (algorithm.collectors.LiveCollector), read back with the standard
loader. PPO trains in the learner's simulator (the expert bags' arena), scores come from the
same deterministic evaluation as offline plus the live states' own scores, and the run
writes the same metrics.json, which `python -m irl_trainer.report DIR` renders.

Resume, the interrupted status and the configuration check are those of
algorithm.rounds (metrics.json is the state); an incomplete live recording is re-recorded
up to `record_retries` times, then the round trains on its complete episodes and records
what it dropped (collectors.LiveCollector).

The graph side is anything with the LiveGraph methods; trainer_node implements them over
ROS services, and the tests drive this module with a simulated stand-in as well.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .algorithm.collectors import IncompleteRecording, LiveCollector, LiveGraph, set_aside
from .algorithm.rounds import METRICS_FILE, ResumeError, run
from .loop import ExpertData, IRLConfig, expand_bags, load_expert

__all__ = ["IncompleteRecording", "LiveConfig", "LiveGraph", "METRICS_FILE", "ResumeError",
           "resolve_expert_bags", "run_live", "set_aside"]

Log = Callable[[str], None]


@dataclass(frozen=True)
class LiveConfig:
    """One live run: the loop's configuration plus what the live collection needs."""

    irl: IRLConfig
    expert_bags: tuple[str, ...]
    episodes_per_round: int = 2
    push_reward: bool = True      # push omega_k as reward_weights (policy nodes then publish irl_reward)
    record_retries: int = 2       # re-recordings of an incomplete round before training on what is complete

    def __post_init__(self) -> None:
        if self.episodes_per_round < 1:
            raise ValueError("episodes_per_round must be >= 1")
        if self.record_retries < 0:
            raise ValueError("record_retries must be >= 0")
        if not self.expert_bags:
            raise ValueError("no expert bags given")

    def collector(self, graph: LiveGraph) -> LiveCollector:
        return LiveCollector(graph, self.episodes_per_round, self.push_reward, self.record_retries)


def resolve_expert_bags(paths: list[str]) -> tuple[str, ...]:
    """Absolute bag directories from bags or folders of bags; errors name the bad path."""
    paths = [p for p in paths if p]
    if not paths:
        raise ValueError("no expert bags given (parameter expert_bags is empty)")
    return tuple(str(Path(p).resolve()) for p in expand_bags([Path(p) for p in paths]))


def run_live(cfg: LiveConfig, graph: LiveGraph, out_dir: Path, log: Log = print,
             expert: ExpertData | None = None, fresh: bool = False) -> dict[str, Any]:
    """Run (or resume) the live rounds; returns the metrics.json dict."""
    irl = cfg.irl
    if expert is None:
        expert = load_expert([Path(b) for b in cfg.expert_bags], irl.task, irl.mode,
                             trim=irl.trim_at_completion)
    return run(irl, expert, Path(out_dir), cfg.collector(graph), fresh=fresh, log=log)
