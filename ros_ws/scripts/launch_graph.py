#!/usr/bin/env python3
"""Start the whole swarm graph: sim_node, one policy_node per robot, optionally the recorder.

There is no ros2 launch here, so this script is the launcher: it starts every node as a
child process (each in its own process group, so a Ctrl-C reaches only this script), waits
for discovery by counting publishers and subscribers of the contract topics, then unpauses
the simulator. It stops when the simulator exits (``--episodes`` reached) or on Ctrl-C /
SIGTERM, and then stops the children in order (policy nodes and simulator first, the recorder
last so it closes its bag after the final messages) with SIGINT, escalating to SIGTERM and
SIGKILL for a child that does not exit.

Nodes run from the colcon install tree (``--install-base ros_ws/install``, i.e.
``install/<pkg>/lib/<pkg>/<exe>``, what ``ros2 run`` runs) or, by default, from the console
scripts next to this Python interpreter.

Example: record 10 expert episodes of searching in lockstep:
    python ros_ws/scripts/launch_graph.py --task searching --episodes 10 \\
        --actor recordings/experts/searching/actor.safetensors --record /tmp/demo_bag

Supervision: a policy node or the recorder that dies is restarted, at most ``--max-restarts``
times per node (a log line each time), while the other robots keep driving; a restarted
recorder records into ``<record>.<k>`` (its first bag is left as the crash left it). The
simulator or a trainer that dies ends the run. At the end the launcher reads the recording's
completeness summary (custom_data ``completeness``) and, in lockstep with ``--episodes``, checks
that every recorded sensor topic holds episodes x (episode_steps + 1) messages; it names the
robots and topics that lost messages and exits with code 3 when the recording is incomplete.
Exit codes: 0 done, 1 a node failed, 2 bad arguments, 3 incomplete recording, 130 Ctrl-C
(SIGINT), 143 SIGTERM.

With ``--train --expert DIR --train-out OUT`` it also starts the trainer_node (the IRL-RL
loop against this graph) and an idle recorder that the trainer starts and stops; the
simulator then stays paused until the trainer resumes it, and the launcher ends when the
trainer exits (its exit code is the launcher's):
    python ros_ws/scripts/launch_graph.py --task navigation --num-robots 5 --actor "" \\
        --train --expert recordings/demos/navigation_expert --train-out /tmp/live_irl
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Callable, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))
from graph_tools import Expectation, GraphProbe  # noqa: E402

from epuck_sim import ros_contract as rc  # noqa: E402
from epuck_sim.tasks import task_names  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
# Fast DDS protocol timing for the graph (100 ms heartbeats); see the file and docs/ros_graph.md.
FASTDDS_PROFILE = REPO / "ros_ws" / "config" / "fastdds_graph.xml"


def ros_value(value: Any) -> str:
    """A Python value as a ``-p name:=value`` literal (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return json.dumps(json.dumps(value))  # a string parameter holding JSON
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return json.dumps(list(value))        # quoted: paths may hold YAML syntax
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(ros_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def ros_args(params: dict[str, Any], namespace: str | None = None, node_name: str | None = None) -> list[str]:
    """``--ros-args`` list with namespace/name remaps and parameters."""
    out = ["--ros-args"]
    if namespace:
        out += ["-r", f"__ns:={namespace}"]
    if node_name:
        out += ["-r", f"__node:={node_name}"]
    for k, v in params.items():
        out += ["-p", f"{k}:={ros_value(v)}"]
    return out


def node_command(package: str, executable: str, install_base: str | None = None) -> list[str]:
    """Command that runs a node: from a colcon install tree, else the venv console script."""
    if install_base:
        exe = Path(install_base) / package / "lib" / package / executable
        if not exe.is_file():
            raise FileNotFoundError(f"{exe} does not exist: build the workspace first "
                                    "(bash scripts/build_overlay.sh)")
        return [str(exe)]
    local = Path(sys.executable).parent / executable
    if local.is_file():
        return [str(local)]
    found = shutil.which(executable)
    if found:
        return [found]
    raise FileNotFoundError(f"executable {executable!r} of package {package!r} not found next to "
                            f"{sys.executable} nor on PATH")


def check_paths(cfg: GraphConfig, actor: str | None) -> None:
    """ValueError naming the option before anything starts: a missing actor or expert bag, or a
    --record path that exists (a bag is never overwritten; the nodes would start, then fail)."""
    if actor and not Path(actor).exists():
        raise ValueError(f"--actor {actor}: no such file or directory")
    if cfg.record and Path(cfg.record).exists():
        raise ValueError(f"--record {cfg.record} exists: a recording is never overwritten; choose a new path")
    if cfg.record and Path(cfg.record).parent.exists() and not Path(cfg.record).parent.is_dir():
        raise ValueError(f"--record {cfg.record}: {Path(cfg.record).parent} is a file, not a directory")
    for bag in (cfg.trainer_params or {}).get("expert_bags", []):
        if not Path(bag).exists():
            raise ValueError(f"--expert {bag}: no such file or directory")


def default_actor(task: str) -> str | None:
    """The shipped expert of a task, if present."""
    path = REPO / "recordings" / "experts" / task / "actor.safetensors"
    return str(path) if path.is_file() else None


@dataclass
class GraphConfig:
    """What to start."""

    task: str = "searching"
    num_robots: int = 5
    mode: str = "lockstep"
    seed: int = 0
    episodes: int = 0                     # 0 = run until stopped
    episode_steps: int = 800
    actor: str | None = None              # safetensors path; None = the shipped expert if any
    deterministic: bool = True
    record: str | None = None             # bag directory; None = no recorder
    record_topics: Sequence[str] | None = None   # None = the recorder's default (every contract topic)
    policy_robots: Sequence[int] | None = None   # robots that get a policy node (default all)
    install_base: str | None = None
    executor: str = "events"
    log_dir: str | None = None
    robot_prefix: str = "epuck"
    discovery_timeout: float = 60.0
    # Policy nodes never read the clock; with use_sim_time they would still subscribe /clock
    # (measured: ~15 % more policy-node CPU per lockstep step), so it is off by default.
    policy_sim_time: bool = False
    sim_params: dict[str, Any] = field(default_factory=dict)
    policy_params: dict[str, Any] = field(default_factory=dict)
    recorder_params: dict[str, Any] = field(default_factory=dict)
    # A recorder that starts idle (no autostart, nothing waited for): the trainer drives it.
    idle_recorder: bool = False
    # trainer_node parameters (task, robots and prefix are added); None = no trainer.
    trainer_params: dict[str, Any] | None = None
    # Restarts allowed per policy node / recorder when it dies (0 = a death ends the run).
    max_restarts: int = 3
    # Fast DDS XML profile for every node (FASTRTPS_DEFAULT_PROFILES_FILE), unless the
    # environment sets one; "" = none.
    fastdds_profile: str = str(FASTDDS_PROFILE)

    def robots(self) -> list[str]:
        return [f"{self.robot_prefix}_{i}" for i in range(self.num_robots)]

    def with_policy(self) -> list[int]:
        return list(range(self.num_robots)) if self.policy_robots is None else list(self.policy_robots)


SETPRIV = shutil.which("setpriv") if sys.platform.startswith("linux") else None
"""util-linux setpriv: gives each child a parent-death signal before it execs the node."""


def die_with_launcher(cmd: list[str]) -> list[str]:
    """cmd prefixed so that the node gets SIGTERM when the launcher dies, even by SIGKILL.

    Children run in sessions of their own (so a Ctrl-C reaches only the launcher, which stops
    them in order); without a parent-death signal a killed launcher would leave the whole
    swarm running (seen: a graph left driving for 1.5 h after its launcher was killed).
    """
    return [SETPRIV, "--pdeathsig", "TERM", "--", *cmd] if SETPRIV else list(cmd)


class Child:
    """One node process."""

    def __init__(self, name: str, cmd: list[str], log_dir: str | None, append: bool = False,
                 extra_env: dict[str, str] | None = None) -> None:
        self.name = name
        self.cmd = cmd
        self.log: IO[bytes] | None = None
        out: Any = None
        if log_dir:
            Path(log_dir).mkdir(parents=True, exist_ok=True)
            self.log = open(Path(log_dir) / f"{name}.log", "ab" if append else "wb")
            out = self.log
        env = dict(os.environ)
        env.update(extra_env or {})
        self.proc = subprocess.Popen(die_with_launcher(cmd), stdout=out,
                                     stderr=subprocess.STDOUT if out else None,
                                     start_new_session=True, env=env)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            try:
                os.kill(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def close_log(self) -> None:
        if self.log is not None:
            self.log.close()
            self.log = None


class Graph:
    """The started graph; use as a context manager so children are always reaped."""

    def __init__(self, cfg: GraphConfig) -> None:
        if cfg.task not in task_names():
            raise ValueError(f"task must be one of {task_names()} (got {cfg.task!r})")
        if cfg.num_robots < 1:
            raise ValueError(f"num_robots must be >= 1 (got {cfg.num_robots})")
        self.cfg = cfg
        self.sim: Child | None = None
        self.policies: dict[int, Child] = {}
        self.recorder: Child | None = None
        self.trainer: Child | None = None
        if cfg.record and (cfg.idle_recorder or cfg.trainer_params is not None):
            raise ValueError("record and a trainer/idle recorder exclude each other: the trainer "
                             "records its own bags")
        self.actor = cfg.actor if cfg.actor is not None else default_actor(cfg.task)
        check_paths(cfg, self.actor)
        self.restarts: dict[str, int] = {}
        self.record_paths: list[str] = [str(cfg.record)] if cfg.record else []

    # -- start -----------------------------------------------------------------------------
    def sim_command(self) -> list[str]:
        c = self.cfg
        params: dict[str, Any] = {
            "task": c.task, "num_robots": c.num_robots, "robot_prefix": c.robot_prefix, "seed": c.seed,
            "mode": c.mode, "episode_steps": c.episode_steps, "max_episodes": c.episodes,
            "start_paused": True, "recorders": 1 if c.record else 0,
            "min_subscribers": 1 if len(c.with_policy()) == c.num_robots else 0}
        params.update(c.sim_params)
        return node_command("epuck_sim", "sim_node", c.install_base) + ["--executor", c.executor] + ros_args(params)

    def _recorded(self, topic: str) -> int:
        """1 if the recorder records `topic`, else 0."""
        c = self.cfg
        return int(bool(c.record) and (c.record_topics is None or topic in c.record_topics))

    def policy_command(self, index: int) -> list[str]:
        c = self.cfg
        params: dict[str, Any] = {"task": c.task, "deterministic": c.deterministic, "seed": c.seed + index,
                                  "use_sim_time": c.policy_sim_time,
                                  "cmd_subscribers": 1 + self._recorded(f"/{c.robot_prefix}_{index}/cmd_vel"),
                                  "reward_subscribers": self._recorded(f"/{c.robot_prefix}_{index}/reward")}
        if self.actor:
            params["actor_path"] = self.actor
        params.update(c.policy_params)
        return (node_command("policy_node", "policy_node", c.install_base) + ["--executor", c.executor]
                + ros_args(params, namespace=f"/{c.robot_prefix}_{index}"))

    @property
    def wants_idle_recorder(self) -> bool:
        return self.cfg.idle_recorder or self.cfg.trainer_params is not None

    def recorder_command(self) -> list[str]:
        c = self.cfg
        params: dict[str, Any] = {"num_robots": c.num_robots, "robot_prefix": c.robot_prefix,
                                  "autostart": bool(c.record), "task": c.task}
        if c.record:
            params["output_path"] = self.record_paths[-1]
            if len(self.record_paths) > 1:        # a respawn: measure the hole after the last bag
                params["previous_bag"] = self.record_paths[-2]
        if c.record_topics is not None:
            params["topics"] = list(c.record_topics)
        params.update(c.recorder_params)
        return node_command("irl_trainer", "recorder_node", c.install_base) + ros_args(params)

    def trainer_command(self, extra: dict[str, Any] | None = None) -> list[str]:
        """trainer_node with this graph's task, robots and prefix, plus trainer_params and extra."""
        c = self.cfg
        params: dict[str, Any] = {"task": c.task, "num_robots": c.num_robots, "robot_prefix": c.robot_prefix}
        params.update(c.trainer_params or {})
        params.update(extra or {})
        return node_command("irl_trainer", "trainer_node", c.install_base) + ros_args(params)

    def start_trainer(self, extra: dict[str, Any] | None = None, name: str = "trainer_node") -> Child:
        """(Re)start the trainer (after discovery: it pauses and resumes the simulator itself)."""
        self.trainer = Child(name, self.trainer_command(extra), self.cfg.log_dir, extra_env=self.env())
        return self.trainer

    def start(self) -> None:
        """Start every process (the simulator paused); the trainer is started by start_trainer."""
        c = self.cfg
        if c.record or self.wants_idle_recorder:
            self.recorder = Child("recorder_node", self.recorder_command(), c.log_dir, extra_env=self.env())
        self.sim = Child("sim_node", self.sim_command(), c.log_dir, extra_env=self.env())
        for i in c.with_policy():
            self.policies[i] = Child(f"policy_node_{i}", self.policy_command(i), c.log_dir, extra_env=self.env())

    def start_policy(self, index: int, append: bool = False) -> Child:
        """(Re)start the policy node of one robot (`append`: keep the log of the previous one)."""
        self.policies[index] = Child(f"policy_node_{index}", self.policy_command(index), self.cfg.log_dir,
                                     append=append, extra_env=self.env())
        return self.policies[index]

    def env(self) -> dict[str, str]:
        """Environment additions of every node: the graph's Fast DDS profile (unless the caller
        set FASTRTPS_DEFAULT_PROFILES_FILE)."""
        if not self.cfg.fastdds_profile or "FASTRTPS_DEFAULT_PROFILES_FILE" in os.environ:
            return {}
        if not Path(self.cfg.fastdds_profile).is_file():
            if not getattr(self, "_warned_profile", False):
                self._warned_profile = True
                print(f"[launch_graph] Fast DDS profile {self.cfg.fastdds_profile} is missing; running "
                      "with Fast DDS defaults (3 s heartbeats: recordings lose messages under load)",
                      file=sys.stderr, flush=True)
            return {}
        return {"FASTRTPS_DEFAULT_PROFILES_FILE": self.cfg.fastdds_profile}

    def supervise(self) -> str:
        """Restart a dead policy node or recorder (within max_restarts); returns '' or why the
        run must end (the simulator died, or a node died once too often)."""
        for child in self.children():
            if child is self.trainer or child.poll() is None:
                continue
            code = child.poll()
            what = f"{child.name} (pid {child.pid}) exited with code {code}"
            if child is self.sim:
                return what
            used = self.restarts.get(child.name, 0)
            if used >= self.cfg.max_restarts:
                return f"{what} and was restarted {used} time(s) already (--max-restarts)"
            self.restarts[child.name] = used + 1
            child.close_log()
            if child is self.recorder:
                note = ""
                if self.cfg.record:
                    self.record_paths.append(f"{self.cfg.record}.{used + 1}")
                    note = (f"; the recording goes on in {self.record_paths[-1]} "
                            f"({self.record_paths[-2]} ends where it crashed)")
                self.recorder = Child("recorder_node", self.recorder_command(), self.cfg.log_dir,
                                      append=True, extra_env=self.env())
                new = self.recorder
            else:
                index = next(i for i, c in self.policies.items() if c is child)
                new = self.start_policy(index, append=True)
                note = "; the other robots keep driving"
            print(f"[launch_graph] {what}; restarted it as pid {new.pid} "
                  f"(restart {used + 1} of {self.cfg.max_restarts}){note}", file=sys.stderr, flush=True)
        return ""

    def children(self) -> list[Child]:
        out = [self.trainer] if self.trainer is not None else []
        out += list(self.policies.values())
        if self.sim is not None:
            out.append(self.sim)
        if self.recorder is not None:
            out.append(self.recorder)
        return out

    def dead_child(self) -> str:
        """'' if every node child runs, else which one exited and how (the trainer may end)."""
        for child in self.children():
            if child is self.trainer:
                continue
            code = child.poll()
            if code is not None:
                return f"{child.name} (pid {child.pid}) exited with code {code}"
        return ""

    def expectation(self) -> Expectation:
        """Counts the running graph must reach before the simulator may start."""
        c = self.cfg
        exp = Expectation()

        def rec_of(topic: str) -> int:
            if not c.record:
                return 0
            return 1 if c.record_topics is None or topic in c.record_topics else 0

        policies = c.with_policy()
        for i, name in enumerate(c.robots()):
            has_policy = 1 if i in policies else 0
            ns = f"/{name}"
            # policy nodes subscribe the lights and the flag, and the task's other topics (pose, carrying)
            policy_kinds = rc.policy_sensor_kinds(c.task)
            for kind in rc.SENSOR_KINDS + rc.task_sensor_kinds(c.task):
                exp.need_publishers(f"{ns}/{kind}", 1)
                exp.need_subscribers(f"{ns}/{kind}", rec_of(f"{ns}/{kind}")
                                     + (has_policy if kind in policy_kinds else 0))
            exp.need_subscribers(f"{ns}/cmd_vel", 1 + rec_of(f"{ns}/cmd_vel"))
            exp.need_publishers(f"{ns}/cmd_vel", has_policy)
            exp.need_publishers(f"{ns}/reward", has_policy)
            exp.need_subscribers(f"{ns}/reward", rec_of(f"{ns}/reward") if has_policy else 0)
        exp.need_publishers("/arena/description", 1)
        exp.need_subscribers("/arena/description", len(policies) + rec_of("/arena/description"))
        exp.need_subscribers("/arena/episode", rec_of("/arena/episode"))
        exp.need_publishers("/clock", 1)
        return exp

    def wait_ready(self, probe: GraphProbe, timeout: float | None = None) -> float:
        """Wait for discovery; returns the seconds it took."""
        return probe.wait_for(self.expectation(), self.cfg.discovery_timeout if timeout is None else timeout,
                              alive=self.dead_child)

    def set_paused(self, probe: GraphProbe, paused: bool) -> None:
        from std_srvs.srv import SetBool
        resp = probe.call(SetBool, "/sim_node/pause", SetBool.Request(data=paused))
        if not resp.success:
            raise RuntimeError(f"/sim_node/pause refused: {resp.message}")

    def run(self, probe: GraphProbe) -> None:
        """start + wait for discovery + unpause."""
        self.start()
        waited = self.wait_ready(probe)
        print(f"[launch_graph] discovery complete after {waited:.2f} s; starting the simulation", flush=True)
        self.set_paused(probe, False)

    # -- stop ------------------------------------------------------------------------------
    @staticmethod
    def _stop_group(children: list[Child], grace: float) -> None:
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [c for c in children if c.poll() is None]
            if not alive:
                return
            for c in alive:
                c.signal(sig)
            end = time.monotonic() + wait
            while time.monotonic() < end and any(c.poll() is None for c in alive):
                time.sleep(0.02)
            if sig != signal.SIGINT:
                name = signal.Signals(sig).name
                for c in alive:
                    print(f"[launch_graph] {c.name} needed {name}", file=sys.stderr, flush=True)

    def stop(self, grace: float = 10.0) -> None:
        """Stop every child: the trainer, policy nodes and the simulator, then the recorder."""
        if self.trainer is not None:
            self._stop_group([self.trainer], grace)
        self._stop_group(list(self.policies.values()) + ([self.sim] if self.sim else []), grace)
        if self.recorder is not None:
            # It drains its queues (at most drain_timeout, 10 s) before closing the bag.
            self._stop_group([self.recorder], grace + 15.0)
        for c in self.children():
            c.close_log()

    def __enter__(self) -> "Graph":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def recording_report(graph: Graph, sim_finished: bool) -> tuple[bool, list[str]]:
    """(complete, lines) for the bag(s) of a --record run: the recorder's completeness
    summary of each bag and, in lockstep with --episodes after the simulator finished, the
    exact count every recorded sensor topic must hold (docs/ros_graph.md)."""
    from irl_trainer.bags import completeness as cm
    from irl_trainer.bags import metadata as md
    c = graph.cfg
    complete, lines = True, []
    counts: dict[str, int] = {}
    for previous, path in zip(graph.record_paths, graph.record_paths[1:]):
        lines.append(recorder_gap_line(previous, path))
        complete = False
    for path in graph.record_paths:
        meta = Path(path) / md.METADATA_FILE
        try:
            info = md.parse(meta.read_text(), source=str(meta))
        except (OSError, md.MetadataError) as exc:
            complete = False
            lines.append(f"{path}: no readable metadata.yaml ({exc})")
            continue
        for t in info.topics:
            counts[t.name] = counts.get(t.name, 0) + t.message_count
        text = info.custom_data.get(cm.CUSTOM_DATA_KEY)
        if text is None:
            complete = False
            lines.append(f"{path}: no completeness summary (the recorder did not close the bag: "
                         "killed?)")
            continue
        try:
            summary = cm.loads(text, source=f"{meta} custom_data completeness")
        except ValueError as exc:
            complete = False
            lines.append(str(exc))
            continue
        if not summary["complete"]:
            complete = False
        unanswered = cm.describe_commands(summary)
        lines.append(f"{path}: {info.message_count} messages, {cm.describe_loss(summary)}"
                     + (f", {len(summary['restarts'])} restart(s)" if summary["restarts"] else "")
                     + (f"; {unanswered}" if unanswered else ""))
    if c.mode == "lockstep" and c.episodes and sim_finished and graph.record_paths:
        want = c.episodes * (c.episode_steps + 1)
        short = []
        for name in c.robots():
            for kind in rc.SENSOR_KINDS + rc.task_sensor_kinds(c.task):
                topic = f"/{name}/{kind}"
                if c.record_topics is not None and topic not in c.record_topics:
                    continue
                if counts.get(topic, 0) != want:
                    short.append(f"{topic} {counts.get(topic, 0)}")
        if short:
            complete = False
            lines.append(f"expected {want} messages on every sensor topic "
                         f"({c.episodes} x {c.episode_steps + 1}); got: " + ", ".join(short[:12])
                         + (f", ... ({len(short)} topics)" if len(short) > 12 else ""))
    return complete, lines


def _period_ns(bag: str) -> int:
    """The control period of the bag's recording: what its recorder took from the description
    (custom_data resumed), else the simulator's default."""
    from irl_trainer.bags import metadata as md
    from irl_trainer.bags.stamp_edges import RESUMED_KEY
    try:
        info = md.parse((Path(bag) / md.METADATA_FILE).read_text(), source=bag)
        return int(json.loads(info.custom_data[RESUMED_KEY])["period_ns"])
    except (OSError, ValueError, KeyError, TypeError, md.MetadataError):
        from epuck_sim import constants
        return int(round(constants.CONTROL_PERIOD * 1e9))


def recorder_gap_line(previous: str, path: str) -> str:
    """What neither bag holds between a dead recorder's bag and its replacement's, from their
    stamps (the newest in `previous`'s last complete chunk, the oldest in `path`'s first)."""
    from irl_trainer.bags import stamp_edges
    try:
        newest, oldest = stamp_edges.newest_stamp(previous), stamp_edges.oldest_stamp(path)
    except (OSError, ValueError) as exc:
        return f"{path}: the hole after {previous} is not measured ({exc})"
    if newest is None or oldest is None:
        return (f"{path}: the hole after {previous} is not measured (no stamped message in "
                f"{previous if newest is None else path})")
    gap = stamp_edges.recording_gap(newest, oldest, _period_ns(path))
    if gap["stamps_went_back"]:
        return (f"{path}: starts at stamp {oldest / 1e9:.3f} s, before {previous} ends "
                f"({newest / 1e9:.3f} s): the stamps went back, no hole measured")
    return (f"{path}: the recorder was restarted: {gap['missing_steps']} steps "
            f"({gap['missing_s']:.3f} s of stamps, {newest / 1e9:.3f} to {oldest / 1e9:.3f} s) "
            f"are in neither {previous} nor {path}")


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", choices=task_names(), default="searching")
    p.add_argument("--num-robots", type=int, default=5)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=0, help="stop after this many episodes (0 = until Ctrl-C)")
    p.add_argument("--episode-steps", type=int, default=800)
    p.add_argument("--actor", default=None,
                   help="actor safetensors for every robot (default: recordings/experts/<task>/actor.safetensors)")
    p.add_argument("--stochastic", action="store_true", help="sample actions instead of the actor's mean")
    p.add_argument("--record", default=None, help="record a rosbag2 (MCAP) into this directory")
    p.add_argument("--record-topics", default=None,
                   help="comma-separated topics to record (default: every contract topic)")
    p.add_argument("--install-base", default=None,
                   help="run nodes from a colcon install tree (e.g. ros_ws/install) instead of the venv")
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--log-dir", default=None, help="write each node's output to <dir>/<node>.log")
    p.add_argument("--discovery-timeout", type=float, default=60.0)
    p.add_argument("--max-restarts", type=int, default=3,
                   help="restarts allowed per policy node / recorder that dies (0 = a death ends the run)")
    p.add_argument("--sim-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra sim_node parameter (repeatable)")
    p.add_argument("--policy-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra policy_node parameter for every robot (repeatable)")
    p.add_argument("--recorder-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra recorder_node parameter (repeatable)")
    t = p.add_argument_group("IRL-RL against this graph (trainer_node)")
    t.add_argument("--train", action="store_true",
                   help="start trainer_node and an idle recorder; the launcher ends with the trainer")
    t.add_argument("--expert", nargs="+", default=None, metavar="BAG",
                   help="expert rosbag2 directories or folders of them (with --train)")
    t.add_argument("--train-out", default=None, help="the trainer's out_dir (with --train)")
    t.add_argument("--idle-recorder", action="store_true",
                   help="start the recorder idle and leave the simulator paused, for a trainer_node "
                        "started separately (scripts/run_trainer.sh)")
    t.add_argument("--trainer-param", action="append", default=[], metavar="NAME:=VALUE",
                   help="extra trainer_node parameter, e.g. rounds:=2 (repeatable)")
    a = p.parse_args(argv)
    if a.num_robots < 1:
        p.error(f"--num-robots must be >= 1 (got {a.num_robots})")
    if a.episodes < 0 or a.episode_steps < 1:
        p.error(f"--episodes must be >= 0 and --episode-steps >= 1 (got {a.episodes}, {a.episode_steps})")
    if a.max_restarts < 0:
        p.error(f"--max-restarts must be >= 0 (got {a.max_restarts})")
    if a.train and (not a.expert or not a.train_out):
        p.error("--train needs --expert and --train-out")
    if (a.train or a.idle_recorder) and a.record:
        p.error("--train/--idle-recorder and --record exclude each other: the trainer records its own bags")
    if not a.train and (a.expert or a.train_out or a.trainer_param):
        p.error("--expert, --train-out and --trainer-param need --train")
    return a


def _kv(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for item in items:
        if ":=" not in item:
            raise SystemExit(f"launch_graph: {what} {item!r} must look like name:=value")
        k, v = item.split(":=", 1)
        out[k] = v
    return out


def main(argv: Sequence[str] | None = None, make_graph: Callable[[GraphConfig], Graph] | None = None) -> int:
    """The launcher; `make_graph` builds the Graph from the parsed configuration (default
    Graph; netns_graph.py passes one that runs each node in a network namespace)."""
    a = parse_args(argv)
    cfg = GraphConfig(task=a.task, num_robots=a.num_robots, mode=a.mode, seed=a.seed, episodes=a.episodes,
                      episode_steps=a.episode_steps, actor=a.actor, deterministic=not a.stochastic,
                      record=a.record,
                      record_topics=[t for t in a.record_topics.split(",") if t] if a.record_topics else None,
                      install_base=a.install_base, executor=a.executor, log_dir=a.log_dir,
                      discovery_timeout=a.discovery_timeout,
                      sim_params=_kv(a.sim_param, "--sim-param"),
                      policy_params=_kv(a.policy_param, "--policy-param"),
                      recorder_params=_kv(a.recorder_param, "--recorder-param"),
                      idle_recorder=a.idle_recorder, max_restarts=a.max_restarts)
    if a.train:
        cfg.trainer_params = {"expert_bags": [str(Path(e).resolve()) for e in a.expert],
                              "out_dir": str(Path(a.train_out).resolve()),
                              **_kv(a.trainer_param, "--trainer-param")}
    stop = {"signal": None}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        graph = (make_graph or Graph)(cfg)
    except ValueError as exc:
        print(f"launch_graph: {exc}", file=sys.stderr, flush=True)
        return 2
    if graph.actor is None:
        print("[launch_graph] no actor weights: robots will stand still", file=sys.stderr, flush=True)
    if SETPRIV is None:
        print("[launch_graph] WARNING: setpriv (util-linux) not found: if this launcher is killed "
              "(SIGKILL), its nodes keep running; stop them by hand", file=sys.stderr, flush=True)
    code = 0
    probe = GraphProbe("launch_graph")
    try:
        graph.start()
        for child in graph.children():
            print(f"[launch_graph] started {child.name} (pid {child.pid})", flush=True)
        waited = probe.wait_for(graph.expectation(), cfg.discovery_timeout,
                                alive=lambda: graph.dead_child() or (
                                    f"interrupted by {signal.Signals(stop['signal']).name}" if stop["signal"] else ""))
        if cfg.trainer_params is not None:
            trainer = graph.start_trainer()
            print(f"[launch_graph] discovery complete after {waited:.2f} s; started trainer_node "
                  f"(pid {trainer.pid}), which resumes the simulation when it records", flush=True)
        elif cfg.idle_recorder:
            print(f"[launch_graph] discovery complete after {waited:.2f} s; the simulator stays paused "
                  "and the recorder idle until a trainer_node drives them", flush=True)
        else:
            print(f"[launch_graph] discovery complete after {waited:.2f} s; starting the simulation", flush=True)
            graph.set_paused(probe, False)
        while stop["signal"] is None:
            if graph.trainer is not None and graph.trainer.poll() is not None:
                code = graph.trainer.poll() or 0
                print(f"[launch_graph] trainer_node finished (code {code})", flush=True)
                break
            if graph.sim is not None and graph.sim.poll() is not None:
                code = graph.sim.poll() or 0
                print(f"[launch_graph] sim_node finished (code {code})", flush=True)
                break
            problem = graph.supervise()
            if problem:
                print(f"[launch_graph] {problem}; stopping the graph", file=sys.stderr, flush=True)
                code = 1
                break
            time.sleep(0.1)
    except (TimeoutError, RuntimeError, FileNotFoundError) as exc:
        print(f"[launch_graph] {exc}", file=sys.stderr, flush=True)
        code = 1
    finally:
        probe.close()
        graph.stop()
    if cfg.record:
        sim_finished = graph.sim is not None and graph.sim.poll() == 0 and stop["signal"] is None
        complete, lines = recording_report(graph, sim_finished)
        for line in lines:
            print(f"[launch_graph] recording {line}", flush=True, file=sys.stdout if complete else sys.stderr)
    if stop["signal"] is not None:
        print(f"[launch_graph] stopped by {signal.Signals(stop['signal']).name}", flush=True)
        code = 128 + stop["signal"]
    if cfg.record and not complete and code in (0, 128 + signal.SIGINT, 128 + signal.SIGTERM):
        # an incomplete recording is exit 3 whatever stopped it (a node's failure stays 1)
        print("[launch_graph] the recording is INCOMPLETE (see above)", file=sys.stderr, flush=True)
        code = 3
    return code


if __name__ == "__main__":
    sys.exit(main())
