"""Several IRL runs at once, one spawned process each (`swarm-irl reproduce --jobs N`).

The main job's settings are independent runs (own seed, bags and out_dir), and PPO's
rollouts use one core, so on a 2-core machine two settings side by side take about the
time of the longer one instead of their sum. Each run is `algorithm.rounds.run_irl` in a child process,
exactly as in one process: the same seeds give the same metrics (a child starts from a fresh
interpreter: spawn, not fork, so no torch thread pool or RNG state is inherited).

Children run in their own process group: a Ctrl-C at the terminal reaches the parent only,
which forwards it once to every running child (SIGTERM likewise) and waits for them to record
"interrupted after round k", then raises its own `Interrupted`. A child's log lines carry its
setting's name; children show no progress bars (two bars on one terminal overwrite each
other), each phase still logs its summary line.
"""
from __future__ import annotations

import json
import logging
import multiprocessing as mp
import os
import signal
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from epuck_sim.interrupts import Interrupted, StopSignals

from .algorithm.config import IRLConfig
from .user_errors import REDELIVER_S, user_errors
from .algorithm.rounds import run_irl

log = logging.getLogger("swarm_irl")

#: seconds a child may take to stop after the forwarded signal before it is killed
STOP_TIMEOUT_S = 120.0
#: how often the parent looks at its children
POLL_S = 0.2
#: child exit codes: 0 done, 1 a bug (traceback in its log), 2 bad input (one line), 128 + signal
EXIT_BUG, EXIT_BAD_INPUT = 1, 2


@dataclass(frozen=True)
class RunJob:
    """One IRL run: what `algorithm.rounds.run_irl` takes."""

    cfg: IRLConfig
    expert_bags: tuple[Path, ...]
    out_dir: Path
    write_bags: bool = True
    fresh: bool = False

    @property
    def name(self) -> str:
        return f"{self.cfg.task}_{self.cfg.mode}"


class RunFailed(Exception):
    """A child run ended with an error. exit_code: 2 for bad input (the child's one line
    says what), 1 otherwise (a bug with its traceback, or a child killed by a signal)."""

    def __init__(self, name: str, child_exit: int) -> None:
        self.exit_code = EXIT_BAD_INPUT if child_exit == EXIT_BAD_INPUT else EXIT_BUG
        how = (f"was killed by {signal.Signals(-child_exit).name}" if child_exit < 0 else
               f"stopped with {'bad input' if child_exit == EXIT_BAD_INPUT else 'an error'} "
               f"(exit {child_exit})")
        super().__init__(f"setting {name} {how}; its log lines above say why")


def usable_cpus() -> int:
    """Cores this process may run on (the affinity mask, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                        # not on Linux
        return max(1, os.cpu_count() or 1)


def run_jobs(jobs: Sequence[RunJob], workers: int, progress: bool = True,
             on_done: Callable[[RunJob, dict[str, Any], float], None] | None = None
             ) -> list[dict[str, Any]]:
    """Run the jobs, at most `workers` at a time; returns each one's metrics.json dict in
    order. workers=1 runs them here one after the other (with progress bars if asked).
    on_done(job, metrics, wall_s) is called as each one finishes."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if workers == 1 or len(jobs) <= 1:
        return [_run_here(job, progress, on_done) for job in jobs]
    return _run_children(jobs, workers, on_done)


def _run_here(job: RunJob, progress: bool, on_done) -> dict[str, Any]:
    t0 = time.perf_counter()
    result = run_irl(job.cfg, list(job.expert_bags), job.out_dir, progress=progress,
                     write_bags=job.write_bags, fresh=job.fresh)
    if on_done is not None:
        on_done(job, result, time.perf_counter() - t0)
    return result


def _run_children(jobs: Sequence[RunJob], workers: int, on_done) -> list[dict[str, Any]]:
    ctx = mp.get_context("spawn")
    level = logging.getLogger().getEffectiveLevel()
    pending = list(enumerate(jobs))
    running: dict[int, tuple[Any, float]] = {}
    results: dict[int, dict[str, Any]] = {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                i, job = pending.pop(0)
                child = ctx.Process(target=_child_main, args=(job, level), name=job.name, daemon=False)
                running[i] = (child, time.perf_counter())   # before start: a signal then stops it too
                child.start()
                log.info("setting %s: started in process %d (%d of %d running)", job.name,
                         child.pid, len(running), workers)
            time.sleep(POLL_S)
            for i, (child, t0) in list(running.items()):
                if child.exitcode is None:
                    continue
                del running[i]
                job = jobs[i]
                if child.exitcode != 0:
                    _stop(running, signal.SIGTERM)
                    if child.exitcode > 128:        # stopped by a signal it was sent from outside
                        raise Interrupted(child.exitcode - 128)
                    raise RunFailed(job.name, child.exitcode)
                results[i] = _read_metrics(job)
                wall = time.perf_counter() - t0
                log.info("setting %s: finished in %.1f s", job.name, wall)
                if on_done is not None:
                    on_done(job, results[i], wall)
    except KeyboardInterrupt as exc:                # Ctrl-C / SIGTERM of the parent
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        _stop(running, signum)
        raise
    return [results[i] for i in range(len(jobs))]


def _stop(running: dict[int, tuple[Any, float]], signum: int) -> None:
    """Forward signum once to every started child and wait for them (STOP_TIMEOUT_S in all,
    then the rest are killed); further signals to the parent do not cut the wait short."""
    running = {i: r for i, r in running.items() if r[0].pid is not None}   # started ones
    for child, _ in running.values():
        if child.exitcode is None:
            log.info("setting %s: stopping it (%s)", child.name, signal.Signals(signum).name)
            try:
                os.kill(child.pid, signum)
            except ProcessLookupError:
                pass
    end = time.monotonic() + STOP_TIMEOUT_S
    for child, _ in running.values():
        while child.exitcode is None:
            try:
                child.join(timeout=max(0.0, end - time.monotonic()))
            except KeyboardInterrupt:
                continue
            if child.exitcode is None:
                log.warning("setting %s: still running %.0f s after %s; killed", child.name,
                            STOP_TIMEOUT_S, signal.Signals(signum).name)
                child.kill()
                child.join()


def _read_metrics(job: RunJob) -> dict[str, Any]:
    return json.loads((job.out_dir / "metrics.json").read_text())


def _child_main(job: RunJob, level: int) -> None:
    """A child: its own process group, logging with its name, run_irl without bars; exits
    0, 2 on bad input, 1 on a bug, 128 + the signal when stopped."""
    os.setpgrp()
    logging.basicConfig(level=level, format=f"%(asctime)s [{job.name}] %(name)s %(levelname)s: "
                                            f"%(message)s", force=True)
    with StopSignals(redeliver_s=REDELIVER_S) as interrupts:
        try:
            _run_here(job, progress=False, on_done=None)
        except KeyboardInterrupt as exc:
            interrupts.caught()
            code = exc.exit_code if isinstance(exc, Interrupted) else 130
            print(f"swarm-irl [{job.name}]: interrupted; the finished rounds are in {job.out_dir}",
                  file=sys.stderr)
            sys.exit(code)
        except user_errors() as exc:
            interrupts.caught()
            print(f"swarm-irl [{job.name}]: error: {exc}", file=sys.stderr)
            sys.exit(EXIT_BAD_INPUT)
        except Exception:                            # a bug: keep its traceback
            interrupts.caught()
            traceback.print_exc()
            sys.exit(EXIT_BUG)
