"""trainer_node: the IRL-RL loop against the live graph.

    trainer_node --ros-args -p task:=navigation -p expert_bags:="[recordings/demos/navigation_expert]" \\
        -p out_dir:=/tmp/live_irl

It reads the expert bags, waits for the graph (``/arena/description`` from the simulator, the
services of the simulator, the recorder and every policy node), then runs the rounds of
:mod:`irl_trainer.live_loop`. Per round k: PPO trains pi_k offline on the batched embedded
simulator with the learned reward R_omega_k; pi_k's actor weights (``actor_weights``, and
``deterministic``) and omega_k's reward weights (``reward_weights``) are set on every
``/<prefix>_<i>/policy_node`` over the standard parameter service; the recorder records
``episodes_per_round`` live episodes of them (output_path set, ``~/start``, the simulator reset
and resumed, ``/arena/episode`` counted, paused, ``~/stop``); the bag is read back with the
standard loader and omega_{k+1} is trained on expert vs these states. The simulator stays
paused while the trainer computes, so the graph does not compete with PPO for the CPU.

The rounds are those of the offline loop (algorithm.rounds) with the live collector, so
``out_dir/metrics.json`` has the same schema as an offline run's and ``python -m
irl_trainer.report out_dir`` renders it. PPO trains in the learner's simulator, built from
the expert bags' arena; where the live graph's arena differs (robots, episode length, goal,
boxes, period) the live values are explicit arena overrides, logged and recorded. A
recording that comes back incomplete (the recorder wrote fewer messages than the episodes
hold) is recorded again, up to ``record_retries`` times, then the round trains on its
complete episodes and records what it dropped. A restarted trainer with the same
parameters resumes after the last finished round (``fresh:=true`` starts again). Exit
codes: 0 done (or stopped by SIGINT/SIGTERM: metrics.json says "interrupted after round k"),
1 the graph failed (a service missing after its timeout, a node rejecting weights, no
complete episode after the retries), 2 bad parameters, unreadable expert bags or an out_dir
of another configuration; the message names the parameter, bag or service.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Callable

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import SetBool, Trigger

from epuck_sim import ros_contract as rc
from epuck_sim.interrupts import Interrupted, StopSignals
from epuck_sim.tasks import get_task, task_names
from epuck_sim.ros_params import describe, refuse_unknown_parameters, require_choice

from policy_node.irl_features import MODES
from .algorithm.collectors import CollectionError, IncompleteRecording
from .live_loop import LiveConfig, ResumeError, resolve_expert_bags, run_live
from .algorithm.config import (BUDGETS, RECIPES, IRLConfig, help_text, option_fields, option_kind,
                               parse_assignment)
from .loop import load_expert

#: seconds between the recorder's metadata.yaml refreshes while the trainer records
METADATA_INTERVAL = 0.2


class GraphError(RuntimeError):
    """The live graph did not do what a round needs; the message names the node or service."""


class TrainerNode(Node):
    """Runs the live IRL-RL rounds; the graph calls are its LiveGraph methods."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("trainer_node", **kwargs)
        self._declare_parameters()
        refuse_unknown_parameters(self)
        p = self._param
        self.task: str = require_choice("task", p("task"), task_names())
        self.task_spec = get_task(self.task)
        mode = p("mode") or self.task_spec.default_mode
        self.mode: str = require_choice("mode", mode, MODES)
        # every IRLConfig field is checked here, before any wait on the graph (the arena is
        # added once the graph describes it)
        self.config_options = self._config_options()
        self.base_config = self._config(arena_overrides=self.config_options["arena_overrides"])
        self.out_dir = Path(p("out_dir")).expanduser()
        if not p("out_dir"):
            raise ValueError("parameter 'out_dir' is empty: give the directory for the run's files")
        self.num_robots: int = p("num_robots")
        self.prefix: str = p("robot_prefix")
        rc.validate_robot_name(f"{self.prefix}_0")
        self.robots = rc.robot_names(self.num_robots, self.prefix)
        self.sim_name: str = p("sim_node")
        self.recorder_name: str = p("recorder_node")
        self.policy_name: str = p("policy_node")
        self.service_timeout: float = p("service_timeout")
        self.description_timeout: float = p("description_timeout")
        self.episode_timeout: float = p("episode_timeout")
        self.expert_bags = resolve_expert_bags(list(p("expert_bags")))
        self.get_logger().info(f"reading {len(self.expert_bags)} expert bag(s)")
        # Unreadable or malformed bags fail here, before any wait on the graph, naming the bag.
        self.expert = load_expert([Path(b) for b in self.expert_bags], self.task, self.mode,
                                  trim=self.base_config.trim_at_completion)

        self.description: dict[str, Any] | None = None   # the latest /arena/description
        self.arena_info: dict[str, Any] | None = None    # the arena the run trains for
        self.episodes_seen: list[int] = []
        self.create_subscription(rc.message_class(rc.GLOBAL_TYPES[rc.DESCRIPTION_TOPIC]),
                                 rc.DESCRIPTION_TOPIC, self._on_description, rc.DESCRIPTION_QOS)
        self.create_subscription(rc.message_class(rc.GLOBAL_TYPES[rc.EPISODE_TOPIC]),
                                 rc.EPISODE_TOPIC, self._on_episode, rc.topic_qos(rc.EPISODE_TOPIC))
        self.executor_ = SingleThreadedExecutor(context=self.context)
        self.executor_.add_node(self)
        self._service_clients: dict[tuple[Any, str], Any] = {}
        self._recording = False

    # -- parameters ------------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        d = self.declare_parameter
        d("task", "searching", describe(f"task, one of {task_names()}; must match /arena/description"))
        d("mode", "", describe(f"feature mode, one of {MODES}; empty = the paper's mode of the task "
                               f"({', '.join(f'{t}: {get_task(t).default_mode}' for t in task_names())})"))
        d("expert_bags", [""], describe("expert rosbag2 directories, or folders of them"))
        d("out_dir", "", describe("directory of the run: rewards, policies, bags, metrics.json"))
        d("episodes_per_round", 2, describe("live episodes recorded per round", int_range=(1, 10000)))
        d("record_retries", 2, describe("re-recordings of a round whose bag is incomplete, before "
                                        "training on its complete episodes", int_range=(0, 100)))
        d("fresh", False, describe("start afresh in out_dir (an earlier run there is moved to "
                                   "out_dir/superseded_<n>/); default: resume it"))
        d("push_reward_weights", True, describe(
            "push omega_k as reward_weights too (policy nodes then publish irl_reward)"))
        self._declare_config_parameters()
        d("num_robots", 5, describe("robots <prefix>_0..n-1; must match /arena/description",
                                    int_range=(1, 1000)))
        d("robot_prefix", rc.ROBOT_PREFIX, describe("namespace prefix of the robots"))
        d("sim_node", "sim_node", describe(
            "simulator node whose ~/reset and ~/pause the trainer calls; empty = none (real robots: "
            "episodes are delimited by /arena/episode alone)"))
        d("recorder_node", "recorder_node", describe("recorder node (output_path, ~/start, ~/stop)"))
        d("policy_node", "policy_node", describe("policy node name inside each robot namespace"))
        d("service_timeout", 30.0, describe("seconds to wait for a service or its answer",
                                            float_range=(0.1, 3600.0)))
        d("description_timeout", 60.0, describe("seconds to wait for /arena/description",
                                                float_range=(0.1, 3600.0)))
        d("episode_timeout", 600.0, describe("wall seconds allowed per live episode",
                                             float_range=(1.0, 86400.0)))

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _declare_config_parameters(self) -> None:
        """budget, recipe and one parameter per IRLConfig field, generated from the dataclass
        (as swarm-irl's flags): defaults from the named budget and recipe, descriptions from
        the fields' help. Mapping fields are string arrays of KEY=VALUE, merged over the
        preset's values."""
        d = self.declare_parameter
        d("budget", "paper", describe(f"named budget the IRLConfig parameters start from: {tuple(BUDGETS)}"))
        d("recipe", "default", describe(f"named recipe: {tuple(RECIPES)} (docs/irl.md)"))
        budget = BUDGETS[require_choice("budget", self._param("budget"), tuple(BUDGETS))]
        recipe = RECIPES[require_choice("recipe", self._param("recipe"), tuple(RECIPES))]
        for f in option_fields():
            text = help_text(f)
            if option_kind(f) == "mapping":
                d(f.name, Parameter.Type.STRING_ARRAY, describe(f"{text}; KEY=VALUE strings"))
            else:
                preset = recipe if hasattr(recipe, f.name) else budget
                d(f.name, getattr(preset, f.name), describe(text))

    def _config_options(self) -> dict[str, Any]:
        """The IRLConfig fields as the parameters give them (mappings parsed to dicts)."""
        out: dict[str, Any] = {}
        for f in option_fields():
            if option_kind(f) != "mapping":
                out[f.name] = self._param(f.name)
                continue
            try:
                items = [t for t in self.get_parameter(f.name).value if t]
            except ParameterUninitializedException:
                items = []
            parsed = {}
            for text in items:
                try:
                    key, value = parse_assignment(f, text)
                except ValueError as exc:
                    raise ValueError(f"parameter '{f.name}': {exc}") from None
                parsed[key] = value
            out[f.name] = parsed
        return out

    def _config(self, arena_overrides: dict[str, Any]) -> IRLConfig:
        options = {**self.config_options, "arena_overrides": arena_overrides}
        try:
            return IRLConfig.make(budget=self._param("budget"), recipe=self._param("recipe"),
                                  task=self.task, mode=self.mode, **options)
        except ValueError as exc:
            raise ValueError(f"parameters: {exc} (each IRLConfig field is the parameter of its "
                             "name)") from None

    def live_config(self) -> LiveConfig:
        """The run's configuration: parameters, plus as arena overrides the fields in which the
        live graph's arena differs from the expert bags' (the learner trains for the arena its
        policy drives in), under the arena_overrides parameter."""
        desc = self.arena_info
        assert desc is not None
        bags = self.expert.arena
        live: dict[str, Any] = {"control_period": float(desc["control_period"]),
                                "num_robots": self.num_robots,
                                "episode_steps": int(desc["episode_steps"])}
        if self.task_spec.uses_goal:
            live["goal_center"] = tuple(float(v) for v in desc["goal"]["center"])
            live["goal_radius"] = float(desc["goal"]["radius"])
        if self.task_spec.uses_boxes:
            live["num_boxes"] = len(desc["boxes"])
        in_bags = {"control_period": bags.control_period, "num_robots": bags.num_robots,
                   "episode_steps": bags.episode_steps, "goal_center": tuple(bags.goal_center),
                   "goal_radius": bags.goal_radius, "num_boxes": bags.num_boxes}
        differing = {k: v for k, v in live.items() if v != in_bags[k]}
        if differing:
            self.get_logger().warning(
                "the live graph's arena differs from the expert bags' in "
                + ", ".join(f"{k} ({in_bags[k]} in the bags, {v} live)" for k, v in differing.items())
                + ": the learner trains in the live arena (recorded as arena overrides)")
        irl = self._config({**differing, **self.config_options["arena_overrides"]})
        p = self._param
        return LiveConfig(irl=irl, expert_bags=self.expert_bags,
                          episodes_per_round=p("episodes_per_round"),
                          push_reward=p("push_reward_weights"),
                          record_retries=p("record_retries"))

    # -- topics ----------------------------------------------------------------------------
    def _on_description(self, msg: Any) -> None:
        try:
            self.description = rc.parse_description(msg.data)
        except rc.ContractError as exc:
            self.get_logger().error(f"ignoring a bad /arena/description: {exc}")

    def _on_episode(self, msg: Any) -> None:
        self.episodes_seen.append(int(msg.data))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor_.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def _wait_until(self, ready: Callable[[], bool], timeout: float, problem: Callable[[], str],
                    poll: float = 0.05) -> None:
        """Spin until ready() holds; after `timeout` s raise GraphError(problem())."""
        end = time.monotonic() + timeout
        while not ready():
            if time.monotonic() > end:
                raise GraphError(problem())
            self.spin_for(poll)

    def arena(self) -> dict[str, Any]:
        """What the live arena is, checked against this node's task and robots.

        With a simulator, from its parameters (a paused simulator has published no
        /arena/description yet); without one (real robots), from the latched description.
        """
        desc = self._sim_arena() if self.sim_name else self._wait_for_description()
        if desc["task"] != self.task:
            raise GraphError(f"{rc.DESCRIPTION_TOPIC} says task {desc['task']!r}, this trainer is "
                             f"configured for {self.task!r}")
        if list(desc["robots"]) != self.robots:
            raise GraphError(f"{rc.DESCRIPTION_TOPIC} lists robots {desc['robots']}, this trainer "
                             f"expects {self.robots} (parameters num_robots, robot_prefix)")
        return desc

    def _wait_for_description(self) -> dict[str, Any]:
        self._wait_until(lambda: self.description is not None, self.description_timeout,
                         lambda: f"no {rc.DESCRIPTION_TOPIC} within {self.description_timeout:.1f} s: "
                                 "is the graph running?")
        return self.description

    def _sim_arena(self) -> dict[str, Any]:
        names = ["task", "num_robots", "robot_prefix", "episode_steps", "control_period", "goal",
                 "goal_radius", "num_boxes"]
        name = f"/{self.sim_name}/get_parameters"
        resp = self._call(GetParameters, name, GetParameters.Request(names=names))
        v = {n: _value(m) for n, m in zip(names, resp.values)}
        if len(resp.values) != len(names) or any(v[n] is None for n in names):
            raise GraphError(f"{name}: {self.sim_name} does not have all of the parameters {names}: "
                             "not this project's simulator?")
        # `boxes` (a fixed layout) is unset unless given: asked alone, an empty answer means unset.
        fixed = self._call(GetParameters, name, GetParameters.Request(names=["boxes"])).values
        v["boxes"] = _value(fixed[0]) if fixed else None
        boxes = len(v["boxes"]) // 2 if v["boxes"] else int(v["num_boxes"])
        return {"task": v["task"], "robots": rc.robot_names(int(v["num_robots"]), v["robot_prefix"]),
                "episode_steps": int(v["episode_steps"]), "control_period": float(v["control_period"]),
                "goal": {"center": [float(x) for x in v["goal"]], "radius": float(v["goal_radius"])},
                "boxes": [[0.0, 0.0]] * boxes}

    # -- services --------------------------------------------------------------------------
    def _call(self, srv_type: Any, name: str, request: Any) -> Any:
        key = (srv_type, name)
        client = self._service_clients.get(key)
        if client is None:
            client = self._service_clients[key] = self.create_client(srv_type, name)
        start = time.monotonic()
        while not client.service_is_ready():
            if time.monotonic() - start > self.service_timeout:
                raise GraphError(f"service {name} is not available after {self.service_timeout:.1f} s")
            self.spin_for(0.05)
        future = client.call_async(request)
        while not future.done():
            if time.monotonic() - start > self.service_timeout:
                client.remove_pending_request(future)
                raise GraphError(f"service {name} did not answer within {self.service_timeout:.1f} s")
            self.executor_.spin_once(timeout_sec=0.05)
        return future.result()

    def _set_parameters(self, node: str, params: list[ParameterMsg]) -> None:
        """Set parameters of one node; a rejected one raises with the node's reason."""
        resp = self._call(SetParameters, f"{node}/set_parameters", SetParameters.Request(parameters=params))
        for param, result in zip(params, resp.results):
            if not result.successful:
                reason = result.reason or "no reason given"
                hint = ""
                if param.name == "reward_weights" and "declared" in reason:
                    hint = (" (this policy node does not take reward weights; set "
                            "push_reward_weights:=false to train without irl_reward)")
                raise GraphError(f"{node} rejected {param.name}: {reason}{hint}")

    def _trigger(self, name: str, allow_refusal: bool = False) -> str:
        resp = self._call(Trigger, name, Trigger.Request())
        if not resp.success and not allow_refusal:
            raise GraphError(f"{name} refused: {resp.message}")
        return resp.message

    def _pause(self, paused: bool) -> None:
        if not self.sim_name:
            return
        name = f"/{self.sim_name}/pause"
        resp = self._call(SetBool, name, SetBool.Request(data=paused))
        if not resp.success:
            raise GraphError(f"{name} refused: {resp.message}")

    # -- LiveGraph -------------------------------------------------------------------------
    def prepare(self) -> None:
        """Pause the simulator and close any recording a killed trainer left open."""
        self._pause(True)
        message = self._trigger(f"/{self.recorder_name}/stop", allow_refusal=True)
        if "wrote" in message:
            self.get_logger().info(f"closed a recording left open by an earlier run: {message}")

    def push(self, round_index: int, actor_bytes: bytes, reward_bytes: bytes | None,
             deterministic: bool) -> None:
        actor = [_byte_array("actor_weights", actor_bytes), _bool("deterministic", deterministic)]
        for robot in self.robots:
            node = f"/{robot}/{self.policy_name}"
            self._set_parameters(node, actor)
            if reward_bytes is not None:
                self._set_parameters(node, [_byte_array("reward_weights", reward_bytes)])
        what = "actor weights" + (" and reward weights" if reward_bytes is not None else "")
        self.get_logger().info(f"round {round_index}: {what} of pi_{round_index} accepted by "
                               f"{len(self.robots)} policy nodes ({len(actor_bytes)} bytes)")

    def record(self, bag: Path, episodes: int) -> dict[str, Any]:
        recorder = f"/{self.recorder_name}"
        t0 = time.monotonic()
        self._pause(True)
        # metadata.yaml (with per-topic counts) refreshed often: it tells when the recorder caught up
        self._set_parameters(recorder, [_string("output_path", str(bag)),
                                        _double("metadata_interval", METADATA_INTERVAL)])
        watched = self._recorded_topics()
        self._wait_recorder_subscriptions(watched, present=False)
        self._trigger(f"{recorder}/start")
        self._recording = True
        self._wait_recorder_subscriptions(watched, present=True)
        self._wait_publishers(rc.EPISODE_TOPIC)
        seen = len(self.episodes_seen)
        if self.sim_name:
            self._trigger(f"/{self.sim_name}/reset")
        self._pause(False)
        t_start = time.monotonic()
        # Episode e0 starts at the reset; the marker of e0 + episodes means the last one ended.
        need = episodes + 1
        last_report = seen
        deadline = t_start + self.episode_timeout * need
        while len(self.episodes_seen) - seen < need:
            if time.monotonic() > deadline:
                raise GraphError(f"only {len(self.episodes_seen) - seen} of {need} {rc.EPISODE_TOPIC} "
                                 f"markers within {self.episode_timeout * need:.0f} s")
            self.executor_.spin_once(timeout_sec=0.1)
            if len(self.episodes_seen) > last_report:
                last_report = len(self.episodes_seen)
                self.get_logger().info(f"live episode {self.episodes_seen[-1]} started "
                                       f"({last_report - seen}/{need} markers)")
        self._pause(True)
        short = self._wait_recorded(bag, episodes)
        message = self._trigger(f"{recorder}/stop")
        self._recording = False
        t_end = time.monotonic()
        markers = self.episodes_seen[seen:]
        if short:
            shown = ", ".join(f"{t} {have}/{n}" for t, (have, n) in list(short.items())[:4])
            raise IncompleteRecording(
                f"{self.recorder_name} wrote too few messages into {bag} within "
                f"{self.service_timeout:.1f} s of the pause ({len(short)} topics short: {shown})",
                short)
        self.get_logger().info(f"recorded {episodes} live episode(s) in {t_end - t_start:.1f} s: {message}")
        return {"episodes": markers[:episodes], "wall_s": round(t_end - t_start, 3),
                "setup_s": round(t_start - t0, 3), "recorder": message}

    def _wait_recorded(self, bag: Path, episodes: int) -> dict[str, tuple[int, int]]:
        """Wait until the bag holds every observation of the recorded episodes; returns the
        topics still short after service_timeout ({topic: (recorded, expected)}, {} if none).

        The lockstep simulator does not wait for the recorder, which on a loaded machine lags
        behind; stopping it at once would drop what it has not written yet.
        """
        steps = int(self.arena_info["episode_steps"]) if self.arena_info else 1
        need = {t: episodes * (steps + 1) for t in self._recorded_topics() if t.startswith(f"/{self.prefix}_")}
        need[rc.EPISODE_TOPIC] = episodes + 1

        def short() -> dict[str, tuple[int, int]]:
            counts = _bag_counts(bag)
            return {t: (counts.get(t, 0), n) for t, n in need.items() if counts.get(t, 0) < n}

        end = time.monotonic() + self.service_timeout
        missing = short()
        while missing and time.monotonic() < end:
            self.spin_for(0.05)
            missing = short()
        return missing

    def _recorded_topics(self) -> list[str]:
        """Topics the loader needs, which the recorder must subscribe before the episode starts."""
        out = [rc.EPISODE_TOPIC, rc.DESCRIPTION_TOPIC]
        kinds = rc.policy_sensor_kinds(self.task_spec.name)
        for robot in self.robots:
            out += [f"/{robot}/{kind}" for kind in kinds]
        return out

    def _wait_recorder_subscriptions(self, topics: list[str], present: bool) -> None:
        """Wait until the recorder's own subscriptions on `topics` are (or are no longer) listed."""
        def pending() -> list[str]:
            return [t for t in topics if self._recorder_subscribes(t) != present]

        def problem() -> str:
            left = pending()
            return (f"{self.recorder_name}'s subscriptions have not "
                    f"{'appeared' if present else 'gone away'} after {self.service_timeout:.1f} s on "
                    f"{left[:4]}" + (f" ... ({len(left)} topics)" if len(left) > 4 else ""))

        self._wait_until(lambda: not pending(), self.service_timeout, problem, poll=0.02)

    def _recorder_subscribes(self, topic: str) -> bool:
        return any(i.node_name == self.recorder_name for i in self.get_subscriptions_info_by_topic(topic))

    def _wait_publishers(self, topic: str) -> None:
        self._wait_until(lambda: self.count_publishers(topic) >= 1, self.service_timeout,
                         lambda: f"no publisher of {topic} after {self.service_timeout:.1f} s", poll=0.02)

    def abort(self) -> None:
        """Best effort on the way out: close an open recording and leave the simulator paused."""
        if not self._recording:
            return
        self.service_timeout = min(self.service_timeout, 3.0)
        try:
            self._pause(True)
            self._trigger(f"/{self.recorder_name}/stop", allow_refusal=True)
            self._recording = False
        except (GraphError, Interrupted) as exc:
            self.get_logger().warning(f"could not close the recording: {exc}")

    # -- the run ---------------------------------------------------------------------------
    def run(self) -> int:
        desc = self.arena_info = self.arena()
        self.get_logger().info(f"graph: {desc['task']}, robots {desc['robots']}, "
                               f"{desc['episode_steps']} steps per episode")
        cfg = self.live_config()
        run_live(cfg, self, self.out_dir, log=self.get_logger().info, expert=self.expert,
                 fresh=self._param("fresh"))
        return 0


def _value(msg: ParameterValue) -> Any:
    """The Python value of a ParameterValue message (None if not set)."""
    t = msg.type
    if t == ParameterType.PARAMETER_NOT_SET:
        return None
    fields = {ParameterType.PARAMETER_BOOL: "bool_value", ParameterType.PARAMETER_INTEGER: "integer_value",
              ParameterType.PARAMETER_DOUBLE: "double_value", ParameterType.PARAMETER_STRING: "string_value",
              ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
              ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array_value",
              ParameterType.PARAMETER_STRING_ARRAY: "string_array_value"}
    value = getattr(msg, fields[t]) if t in fields else None
    return list(value) if t in (ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
                                ParameterType.PARAMETER_STRING_ARRAY) else value


def _bag_counts(bag: Path) -> dict[str, int]:
    """Per-topic message counts of an open bag's metadata.yaml ({} while it is unreadable)."""
    from .bags.metadata import MetadataError, parse
    try:
        info = parse((Path(bag) / "metadata.yaml").read_text())
    except (OSError, MetadataError, ValueError):
        return {}
    return {t.name: int(t.message_count) for t in info.topics}


def _double(name: str, value: float) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=float(value)))


def _byte_array(name: str, data: bytes) -> ParameterMsg:
    value = ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY,
                           byte_array_value=[bytes([b]) for b in data])
    return ParameterMsg(name=name, value=value)


def _bool(name: str, flag: bool) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=flag))


def _string(name: str, text: str) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                        string_value=text))


def main(args: list[str] | None = None) -> int:
    """Entry point: ``trainer_node --ros-args -p expert_bags:=[...] -p out_dir:=...``.

    Exit 0 done, 1 the graph failed a round, 2 bad parameters or data, 130 / 143 stopped by
    SIGINT / SIGTERM (metrics.json then says after which round).
    """
    argv = list(sys.argv if args is None else args)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node: TrainerNode | None = None
    code = 0
    with StopSignals() as stop:
        try:
            node = TrainerNode()
            code = node.run()
        except Interrupted as exc:
            stop.caught()
            print(f"trainer_node: stopped by {exc.name}; metrics.json keeps the finished rounds",
                  file=sys.stderr)
            code = exc.exit_code
        except (GraphError, CollectionError) as exc:
            print(f"trainer_node: {exc}", file=sys.stderr)
            code = 1
        except (ValueError, FileNotFoundError, ResumeError, ParameterException, rc.ContractError) as exc:
            print(f"trainer_node: {exc}", file=sys.stderr)
            code = 2
        finally:
            stop.caught()
            if node is not None:
                node.abort()
                node.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
