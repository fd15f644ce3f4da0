"""How a round gets pi_k's states: the one place offline and live runs differ.

A collector writes pi_k's episodes as a contract bag and reads them back with the standard
loader, so learner states always take the path real-robot data takes:

* SimCollector rolls pi_k out in the learner's simulator (the arena the expert bags
  describe, plus the run's explicit overrides) and writes the rollout as a bag.
* LiveCollector pushes pi_k (and omega_k) to the live graph's policy nodes and has the
  recorder record a bag of them driving (LiveGraph: trainer_node implements it over ROS;
  the tests drive it with a simulated stand-in).

Both return a Collected: the complete robot-episodes, the bag and an info dict (what was
asked, what came, what was dropped) that the round stores under record["collection"].

A live recording can come back incomplete (the recorder lost messages under load, or the
bag it wrote cannot be loaded: a data.loader.LoaderError). The LiveCollector then re-records
the round's episodes, up to `retries` times, each failed bag moved to bags/aborted/; if the
last attempt is still incomplete it trains on the complete robot-episodes of that bag and
records what was dropped. Either way the log and the record
say which happened. A bag without a single complete episode is never trained on.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol, Sequence

from epuck_sim.config import SimConfig

from ..data.types import complete_episodes
from ..loop import run_episodes
from . import run_paths

Log = Callable[[str], None]


class IncompleteRecording(RuntimeError):
    """The graph recorded the round's bag, but it lacks messages (it is closed and readable).

    counts: {topic: (recorded, expected)} for the topics that came up short."""

    def __init__(self, message: str, counts: dict[str, tuple[int, int]] | None = None) -> None:
        super().__init__(message)
        self.counts = dict(counts or {})


class CollectionError(RuntimeError):
    """A round's collection produced nothing to train on; the message names the bag."""


@dataclass
class Collected:
    """What a collector returns: complete robot-episodes of pi_k, their bag, an account.

    pending: while the bag is still being written and read back in a worker process (the
    SimCollector's background bag), a Future of the loaded robot-episodes; wait() blocks for
    them (and raises what the worker raised). trajectories is empty until then."""

    trajectories: list[Any]                 # complete robot-episodes (loader order)
    bag: Path | None
    info: dict[str, Any] = field(default_factory=dict)
    pending: Any = None

    def wait(self) -> "Collected":
        """The collection finished: the bag written and read back with the loader."""
        if self.pending is not None:
            self.trajectories = complete_episodes(self.pending.result())
            self.pending = None
        return self


class Collector(Protocol):
    """Collects pi_k's states for round k."""

    def describe(self) -> dict[str, Any]:
        """What of the collector changes results (part of the run's fingerprint)."""

    def prepare(self) -> None:
        """Called once before the first round of a run (or of a resumed run)."""

    def close(self) -> None:
        """Called once when the run ends, finished or not (releases workers)."""

    def collect(self, k: int, run: Any, actor_path: Path, reward_path: Path) -> Collected:
        """pi_k's episodes; run is the RunContext (config, learner's simulator, out_dir, log)."""


class SimCollector:
    """pi_k in the learner's simulator: one complete episode per arena, written as a bag.

    pi_k's states are collected with its exploration noise (as the paper's rollouts are);
    the actor's noise generator restarts from the round's collection seed, so a round collects the same states whether pi_k was just
    trained or read back from its file after a restart.

    background: the bag is written and read back with the loader in a worker process while
    the round evaluates pi_k and scores omega_k (neither needs the bag); the round waits for
    the loaded episodes before it trains on them (Collected.wait). The states trained on are
    the loader's, as with background=False; only the order of work changes. The worker is
    one forked process, kept for the run (closed by close()); it ignores Ctrl-C and SIGTERM,
    which stop the run through the main process, and exits if the main process dies.
    """

    def __init__(self, write_bags: bool = True, background: bool = True) -> None:
        self.write_bags = write_bags
        self.background = background
        self._pool: Any = None

    def describe(self) -> dict[str, Any]:
        return {"kind": "sim", "write_bags": self.write_bags}

    def prepare(self) -> None:
        if self.write_bags and self.background:
            self._worker().submit(_ready)     # fork the worker now, before the first PPO

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def collect(self, k: int, run: Any, actor_path: Path, reward_path: Path) -> Collected:
        from ..irl import adapters
        cfg = run.cfg
        actor = adapters.load_actor_policy(actor_path)
        seed = collection_seed(cfg.seed, k)
        actor.reseed(seed)
        _, trajectories, _, arena_eps = run_episodes(
            cfg.task, lambda o: actor.act(o, deterministic=False), run.sim_cfg,
            cfg.collect_episodes, seed)
        info = {"kind": "sim", "episodes": cfg.collect_episodes, "seed": seed}
        if not self.write_bags:
            return Collected(complete_episodes(trajectories), None, info)
        bag = run.out_dir / "bags" / f"round{k}_learner"
        moved = set_aside(bag)
        if moved is not None:
            run.log(f"round {k}: moved the unfinished bag of an earlier attempt to {moved}")
        job = (bag, cfg.task, arena_eps, run.sim_cfg, seed)
        if not self.background:
            return Collected(complete_episodes(write_and_read_bag(*job)), bag, info)
        return Collected([], bag, info, pending=self._worker().submit(write_and_read_bag, *job))

    def _worker(self) -> Any:
        if self._pool is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor
            # fork, not spawn: a spawned child imports the caller's __main__ again, which
            # breaks every script that calls run_irl without a `__main__` guard (measured:
            # BrokenProcessPool). The forked child touches no torch and no lock of the parent's
            # threads: it writes and reads a bag with numpy and Python only.
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork"),
                                             initializer=_ignore_stop_signals)
        return self._pool


def write_and_read_bag(bag: Path, task: str, arena_episodes: list[Any], sim_cfg: SimConfig,
                       seed: int) -> list[Any]:
    """Write arena episodes as a contract bag and read it back with the loader (the
    robot-episodes, loader order): the path recorded data takes. Runs in the SimCollector's
    worker process or inline."""
    from ..irl import adapters
    adapters.write_states_bag(bag, task, arena_episodes, sim_cfg, seed=seed)
    return adapters.read_states_bags([bag], task)


def _ready() -> None:
    """A first job: the pool forks its worker when a job is submitted."""


def _ignore_stop_signals() -> None:
    """Worker initializer: Ctrl-C and SIGTERM are the main process's to handle; if the main
    process dies (SIGKILL), the worker exits within a second instead of waiting forever on
    its queue (a half-written bag is set aside by the rerun)."""
    import os
    import signal
    import threading
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


class LiveGraph(Protocol):
    """What the live collector needs from the graph (trainer_node implements it)."""

    def prepare(self) -> None:
        """Bring the graph to a quiet state: no recording open, simulator paused."""

    def push(self, round_index: int, actor_bytes: bytes, reward_bytes: bytes | None,
             deterministic: bool) -> None:
        """Give every policy node these weights; raise naming the node if one rejects them."""

    def record(self, bag: Path, episodes: int) -> dict[str, Any]:
        """Record `episodes` complete live episodes into the new bag directory `bag`;
        IncompleteRecording if the closed bag lacks messages."""


class LiveCollector:
    """pi_k on the live graph: push weights, record with the recorder, read the bag.

    retries: re-recordings of a round whose bag is incomplete (default 2); after them the
    round trains on the complete robot-episodes of the last bag and records the dropped ones.
    """

    def __init__(self, graph: LiveGraph, episodes_per_round: int = 2, push_reward: bool = True,
                 retries: int = 2) -> None:
        if episodes_per_round < 1:
            raise ValueError("episodes_per_round must be >= 1")
        if retries < 0:
            raise ValueError("retries must be >= 0")
        self.graph = graph
        self.episodes_per_round = int(episodes_per_round)
        self.push_reward = bool(push_reward)
        self.retries = int(retries)

    def describe(self) -> dict[str, Any]:
        # push_reward and retries do not change what pi_k is trained on when recordings
        # are complete, so a run may be resumed with other values.
        return {"kind": "live", "episodes_per_round": self.episodes_per_round}

    def prepare(self) -> None:
        self.graph.prepare()

    def close(self) -> None:
        pass

    def collect(self, k: int, run: Any, actor_path: Path, reward_path: Path) -> Collected:
        cfg = run.cfg
        actor_bytes = Path(actor_path).read_bytes()
        self.graph.push(k, actor_bytes, Path(reward_path).read_bytes() if self.push_reward else None,
                        deterministic=False)    # sampled, as the offline collection
        expected = run.sim_cfg.num_robots * self.episodes_per_round
        bag = run.out_dir / "bags" / f"round{k}_live"
        attempts: list[dict[str, Any]] = []
        for attempt in range(self.retries + 1):
            moved = set_aside(bag)
            if moved is not None:
                run.log(f"round {k}: moved the bag of an earlier attempt to {moved}")
                if attempts:
                    attempts[-1]["moved_to"] = run_paths.store(moved, run.out_dir)
            run.log(f"round {k}: recording {self.episodes_per_round} live episode(s) of pi_{k} "
                    f"into {bag} (attempt {attempt + 1} of {self.retries + 1})")
            problem, live = None, {}
            try:
                live = self.graph.record(bag, self.episodes_per_round) or {}
            except IncompleteRecording as exc:
                problem = {"message": str(exc), "short_topics": {t: list(c) for t, c in exc.counts.items()}}
            loaded, unreadable = read_round_bag(bag, cfg.task)
            if unreadable is not None:
                run.log(f"round {k}: WARNING the live bag {bag} cannot be loaded: {unreadable}")
                problem = {**(problem or {}), "unreadable": unreadable}
                problem.setdefault("message", f"bag cannot be loaded: {unreadable}")
            complete = complete_episodes(loaded)
            account = {"attempt": attempt + 1, "bag": run_paths.store(bag, run.out_dir), "live": live,
                       "complete_robot_episodes": len(complete), "expected_robot_episodes": expected}
            if problem:
                account["incomplete"] = problem
            attempts.append(account)
            if not problem and len(complete) >= expected:
                decision = "complete" if attempt == 0 else f"re-recorded ({attempt} retries)"
                run.log(f"round {k}: live bag complete: {len(complete)} robot-episodes"
                        + ("" if attempt == 0 else f" after {attempt} re-recording(s)"))
                return Collected(complete, bag, {"kind": "live", "decision": decision,
                                                 "attempts": attempts, "dropped": {}})
            what = problem["message"] if problem else (
                f"only {len(complete)} of {expected} robot-episodes complete")
            if attempt < self.retries:
                run.log(f"round {k}: WARNING the recording is incomplete ({what}); "
                        f"re-recording the round's episodes ({attempt + 1} of {self.retries} retries)")
        if not complete:
            raise CollectionError(f"round {k}: bag {bag}: no complete episode after "
                                  f"{self.retries + 1} recording(s); last problem: {what}")
        dropped = dropped_account(loaded, complete, expected)
        run.log(f"round {k}: WARNING the recording is still incomplete after {self.retries} "
                f"re-recording(s) ({what}); training on the {len(complete)} complete robot-episodes, "
                f"dropped {dropped['robot_episodes']} ({dropped['detail']})")
        return Collected(complete, bag, {"kind": "live", "decision": "trained on complete episodes",
                                         "attempts": attempts, "dropped": dropped})


def read_round_bag(bag: Path, task: str) -> tuple[list[Any], str | None]:
    """A round's recorded bag read with the loader: (robot-episodes, None), or ([], why) when
    the bag cannot be loaded (data.loader.LoaderError: a truncated or malformed file, a
    description the loader refuses). A bag the recorder never closed (no metadata.yaml) holds
    no episodes. An unloadable bag is an incomplete recording, never the end of the round."""
    from ..data.loader import LoaderError
    from ..irl import adapters
    if not (Path(bag) / "metadata.yaml").exists():
        return [], None
    try:
        return adapters.read_states_bags([bag], task), None
    except LoaderError as exc:
        return [], str(exc)


def dropped_account(loaded: Sequence[Any], complete: Sequence[Any], expected: int) -> dict[str, Any]:
    """What a round left out: robot-episodes expected but not complete, with their lengths."""
    kept = {id(t) for t in complete}
    partial = [{"robot": int(t.robot), "episode": int(t.episode), "steps": int(len(t.flags))}
               for t in loaded if id(t) not in kept]
    missing = max(0, expected - len(complete))
    return {"robot_episodes": missing, "partial": partial,
            "detail": f"{len(partial)} partial robot-episode(s) in the bag, "
                      f"{max(0, missing - len(partial))} not recorded at all"}


def collection_seed(seed: int, k: int) -> int:
    """Seed of round k's collection (simulator layouts and the actor's noise)."""
    return int(seed) + 100 * int(k) + 1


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


def learner_sim_config(arena: Any, overrides: dict[str, Any]) -> SimConfig:
    """The learner's simulator: the expert bags' arena with the run's explicit overrides."""
    return arena.sim_config(**dict(overrides))


def evaluation_sim_config(sim_cfg: SimConfig, episode_steps: int) -> SimConfig:
    """The learner's simulator with the expert's episode length, so ratios compare equal
    episode lengths even when the run overrides the learner's."""
    if sim_cfg.episode_steps == episode_steps:
        return sim_cfg
    return dataclasses.replace(sim_cfg, episode_steps=int(episode_steps))
