"""policy_node: runs one robot's actor on the live ROS graph (one process per robot).

Run it in the robot's namespace, e.g.
``policy_node --ros-args -r __ns:=/epuck_3 -p actor_path:=recordings/experts/searching``.
The task comes from the actor file (its metadata; never guessed from its size) unless ``task``
is set; with neither, the node names what to set and exits with code 2.

It subscribes ``ls0..ls7``, ``task_flag``, and ``pose`` and ``carrying`` where the task observes
them (relative names, so the namespace applies), builds the task's observation once every
message of one step has arrived (8 brightness values for searching; (D, theta) to the goal for
navigation; both and the carrying state for foraging), runs the actor and publishes exactly one
``cmd_vel`` per complete observation (the lockstep simulator counts on that), then the
hand-made reward of the step on ``reward``. The goal follows ``/arena/description`` unless
``follow_arena_description`` is false. A reward needs the previous step of the same episode:
stamps one period apart (the simulator skips a period at each episode start), so none is
published for an episode's first observation or after a lost step.

Restarts: a stamp below the previous one on the same topic means the simulator or driver
restarted with its clock starting again; the node starts over at once (a new reward chain),
logs it once, and in lockstep holds the first answer until its cmd_vel writer has matched the
new reader (a command sent earlier is lost, and the simulator would wait for it).

Sensor QoS (``sensor_qos``): ``auto`` subscribes each sensor topic as rosbag2 records, with
the reliability its publishers offer (reliable if all offer reliable, else best effort, which
receives from both); a best-effort publisher appearing later (the reliable subscription's
incompatible-QoS event) turns that subscription best effort. ``reliable`` and ``best_effort`` fix it.

Sensor faults: a pose that is not finite or lies outside the arena, or (for a task that sees
light) a light reading that is not finite or outside its encoding's range
(``observation.light_fault``), gives a zero command (the step is still answered) and no reward
or irl_reward for that step, with a rate-limited warning; the counts are published on
``/diagnostics`` (diagnostic_msgs/DiagnosticArray, every ``diagnostics_period`` s) with the
node's other counters.

Actor weights come from the ``actor_path`` file at start, and can be replaced at run time by
setting ``actor_weights`` (a byte array holding safetensors data) or ``actor_path`` over the
standard parameter service. New weights are validated (size cap, tensor names and shapes,
finite values, observation size of this task) before they replace the old ones in one
assignment; bad weights are rejected with the reason and the node keeps driving with the old
ones. Without weights the node answers every observation with a stop command. The parameter
services run in their own thread and refuse an oversized byte array before converting it, and
every request is all or nothing (``policy_node.param_service``), so a push never holds up the
control callbacks. ``parameter_process:=false`` serves them without the child process (the
robot-sized configuration: one process, no torch; docs/ros_graph.md "A policy node on a robot").

The learned reward: once a reward network is set (``reward_path`` at start or at run time,
or ``reward_weights``, safetensors bytes as ``irl_trainer.reward_net.save_reward_net`` writes
them, pushed over the parameter service), every step that publishes ``reward`` also publishes
``irl_reward`` (std_msgs/Float32, same QoS): the network's raw output R_omega on the step's 5
Table 2 features, built from the same t-1 / t readings and flag with the offline IRL's
functions (``policy_node.irl_features``), binned when the network is segmented. PPO's
standardisation from the file's ``extra`` (ppo_offset, ppo_scale) is not applied. Reward
weights are validated (size cap, safetensors, format, names, shapes, dtype, finite values,
task equal to this node's, mode) and swapped atomically, or rejected with the reason while
the node keeps the old network and keeps driving.
"""
from __future__ import annotations

import os

# One BLAS thread (a batch-of-one MLP gains nothing from more; each pool thread holds its own
# buffers): set before numpy is first imported, which it is here when the node runs.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from typing import Any, Callable  # noqa: E402

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from epuck_sim import cdr
from epuck_sim import ros_contract as rc
from epuck_sim.constants import AXLE_LENGTH, OMEGA_MAX, V_MAX, WHEEL_SPEED_MAX
from epuck_sim.ros_params import describe, refuse_unknown_parameters, require_choice, require_xy
from epuck_sim.ros_spin import raw_publish, run_node
from epuck_sim.tasks import RewardParams, check_task, get_task, navigation_state, task_names

from .actor import ActorPolicy, load_actor
from .irl_features import normalise_raw
from .param_service import TYPE_DESCRIPTION_PARAM, ParameterServices, RawParameter, limit_malloc_arenas, trim_heap
from .observation import (LIGHT_ENCODINGS, RAW_MAX, ObservationAssembler, StepReading, light_fault,
                          raw_to_brightness_list, to_brightness)
from .reward_model import DEFAULT_MAX_BYTES as DEFAULT_MAX_REWARD_BYTES
from .reward_model import RewardModel, load_reward_model

DEFAULT_MAX_WEIGHTS_BYTES = 4 * 1024 * 1024
SENSOR_QOS_MODES = ("auto", "reliable", "best_effort")
ARENA_MARGIN = 0.1           # m beyond the walls a pose may lie (motion-capture noise) before it is refused
RESTART_HOLD_S = 3.0         # lockstep: longest wait for the restarted simulator's cmd_vel reader
BIG_REQUEST_BYTES = 1 << 20  # after a request this large, give freed memory back to the system


def task_of_actor(policy: ActorPolicy) -> str:
    """The task an actor file records (its metadata); ValueError if it records none or an
    unknown one: the task is never guessed from the observation size."""
    if not policy.task:
        raise ValueError("the actor file records no task; set -p task:=<task>")
    return check_task(policy.task)


def wheels_to_twist_scalar(left: float, right: float) -> tuple[float, float]:
    """``epuck_sim.kinematics.wheels_to_twist`` of one (left, right) pair of Python floats:
    the same float64 operations in the same order, so the same (v, omega) bit for bit,
    without numpy's per-call overhead."""
    if not (math.isfinite(left) and math.isfinite(right)):
        return 0.0, 0.0
    vl = min(max(left, -1.0), 1.0) * WHEEL_SPEED_MAX
    vr = min(max(right, -1.0), 1.0) * WHEEL_SPEED_MAX
    v = min(max(0.5 * (vl + vr), 0.0), V_MAX)
    w = min(max((vr - vl) / AXLE_LENGTH, -OMEGA_MAX), OMEGA_MAX)
    return v, w


def weights_bytes(value: Any, name: str = "actor_weights") -> bytes:
    """The bytes of a BYTE_ARRAY parameter value (rclpy gives a list of 1-byte `bytes`)."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return bytes(value)
    if isinstance(value, (list, tuple)):
        return b"".join(bytes(v) for v in value)
    raise ValueError(f"{name} must be a byte array, got {type(value).__name__}")


class PolicyNode(Node):
    """One robot's actor: sensor topics in, cmd_vel and the hand-made reward out."""

    def __init__(self, **kwargs: Any) -> None:
        # The parameter services are served from their own thread (ParameterServices below).
        kwargs.setdefault("start_parameter_services", False)
        # No ~/get_type_description service (rclpy starts one per node): it loads the type
        # description machinery, ~14 MB of a robot's memory (bench/bench_policy_node.py).
        kwargs.setdefault("parameter_overrides", [Parameter(TYPE_DESCRIPTION_PARAM, value=False)])
        super().__init__("policy_node", **kwargs)
        self._declare_parameters()
        refuse_unknown_parameters(self)
        path = self._param("actor_path")
        self.task: str = self._param("task")
        first_policy: ActorPolicy | None = None
        if not self.task:
            if not path:
                raise ValueError("parameter 'task' is not set and there is no actor_path to take it "
                                 f"from: set -p task:=<one of {task_names()}> or -p actor_path:=<actor>")
            first_policy = load_actor(path, max_bytes=self._param("max_weights_bytes"))
            try:
                self.task = task_of_actor(first_policy)
            except ValueError as exc:
                raise ValueError(f"actor_path {path}: {exc}") from None
        self.task_spec = get_task(self.task)
        self.obs_dim = self.task_spec.obs_dim
        self.light_encoding: str = self._param("light_encoding")
        self.lux_half: float = self._param("lux_half_brightness")
        self.deterministic: bool = self._param("deterministic")
        self.max_weights_bytes: int = self._param("max_weights_bytes")
        self.max_reward_bytes: int = self._param("max_reward_bytes")
        self.seed: int = self._param("seed")
        goal = self._param("goal")
        self.goal_center = (float(goal[0]), float(goal[1]))
        self.goal_radius: float = self._param("goal_radius")
        self.follow_description: bool = self._param("follow_arena_description")

        self._created = time.monotonic()
        self._warned_no_publisher = False
        self.description_received = False
        self.lockstep = False              # the description's mode (restart handling)
        self.arena_half = 1.5              # m, half the arena side (the description's, once known)
        self.policy: ActorPolicy | None = None
        self.weights_source = ""
        if path:
            # A bad file at start is a configuration error: fail loudly rather than drive blind.
            self.policy = self._load_path(path)
            self.weights_source = path
        self.reward_model: RewardModel | None = None
        self.reward_source = ""
        reward_path = self._param("reward_path")
        if reward_path:
            self.reward_model = self._load_reward_path(reward_path)
            self.reward_source = reward_path
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._staged: dict[str, Any] = {}   # weights parsed by _prevalidate, used by _on_set_parameters

        self.needs_carrying = rc.CARRYING_KIND in self.task_spec.topics
        self.assembler = ObservationAssembler(need_pose=self.task_spec.needs_pose,
                                              need_carrying=self.needs_carrying)
        self.flag = False
        self.pose: np.ndarray | None = None
        self.prev: np.ndarray | None = None      # reward state of the previous step
        self.prev_norm: np.ndarray | None = None  # its normalised Table 2 pair (irl_reward)
        self.prev_stamp = -1
        self.control_period_ns = int(round(self._param("control_period") * 1e9))
        self.steps = 0
        self.rewards_published = 0
        self.irl_rewards_published = 0
        self.bad_poses = 0
        self.bad_lights = 0
        self._warned_no_policy = False
        self._restarts_seen = 0

        # Sensor topics are taken as serialized bytes and decoded by epuck_sim.cdr (rclpy's
        # conversion to Python messages cost more than the rest of a step); a message in
        # another encoding is deserialized by rclpy instead.
        self._flag_t = rc.message_class(rc.KIND_TYPES["task_flag"])
        self._pose_t = rc.message_class(rc.KIND_TYPES["pose"])
        self._light_t = rc.message_class(rc.KIND_TYPES["ls0"])
        self.sensor_qos: str = self._param("sensor_qos")
        # The flag first: the simulator publishes it first in a step.
        self._sensor_topics: list[tuple[str, Any, Callable[[bytes], None]]] = [
            ("task_flag", self._flag_t, self._on_flag)]
        if self.task_spec.needs_pose:
            self._sensor_topics.append(("pose", self._pose_t, self._on_pose))
        if self.needs_carrying:
            self._sensor_topics.append((rc.CARRYING_KIND, self._flag_t, self._on_carrying))
        self._sensor_topics += [(kind, self._light_t, self._light_callback(i))
                                for i, kind in enumerate(rc.LIGHT_KINDS)]
        self._sensor_subs: dict[str, tuple[Any, ReliabilityPolicy]] = {}
        self._qos_timer = None
        self._recheck_timer = None
        self._ensure_subscriptions()
        if len(self._sensor_subs) < len(self._sensor_topics):
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._qos_timer = self.create_timer(0.02, self._ensure_subscriptions, clock=steady)
        self.create_subscription(rc.message_class(rc.GLOBAL_TYPES[rc.DESCRIPTION_TOPIC]),
                                 rc.DESCRIPTION_TOPIC, self._on_description, rc.DESCRIPTION_QOS)
        # The contract's QoS with a deeper history, so a lagging recorder loses nothing.
        out_qos = QoSProfile(history=rc.COMMAND_QOS.history,
                             depth=max(rc.COMMAND_QOS.depth, self._param("history_depth")),
                             reliability=rc.COMMAND_QOS.reliability, durability=rc.COMMAND_QOS.durability)
        # Matched events count new cmd_vel readers: after a restart the first answer waits for one.
        self._cmd_readers_matched = 0
        self._readers_at_answer = 0
        self.cmd_pub = self.create_publisher(
            rc.message_class(rc.KIND_TYPES["cmd_vel"]), "cmd_vel", out_qos,
            event_callbacks=PublisherEventCallbacks(matched=self._on_cmd_matched))
        self.reward_pub = None
        if self._param("publish_reward"):
            self.reward_pub = self.create_publisher(rc.message_class(rc.KIND_TYPES["reward"]), "reward",
                                                    out_qos)
        # Created at start (not when reward weights arrive) so that readers are matched by then.
        self.irl_reward_pub = self.create_publisher(rc.message_class(rc.KIND_TYPES["irl_reward"]),
                                                    "irl_reward", out_qos)
        # serialized publishing without rclpy's per-call wrapper (epuck_sim.ros_spin.raw_publish)
        self._cmd_out = raw_publish(self.cmd_pub)
        self._reward_out = raw_publish(self.reward_pub) if self.reward_pub is not None else None
        self._irl_reward_out = raw_publish(self.irl_reward_pub)
        # Answer only once our own writers are matched (cmd_vel with the simulator and any
        # recorder, reward with any recorder; a message sent before matching is lost, and the
        # lockstep simulator would wait for it) and, when following it, the arena description
        # (the goal) has arrived. Until then the latest step is held back.
        self.cmd_subscribers: int = self._param("cmd_subscribers")
        self.reward_subscribers: int = self._param("reward_subscribers")
        self._pending: StepReading | None = None
        self._warned_no_description = False
        self._hold_until = 0.0            # after a restart (lockstep): wait for a new cmd_vel reader until then
        self._links_ready = self._links_matched()
        self._link_timer = None
        if not self._links_ready:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._link_timer = self.create_timer(0.005, self._on_link_timer, clock=steady)
        self._diag_pub = None
        self._faults_at_diag = 0
        if self._param("diagnostics_period") > 0:
            self._diag_pub = self.create_publisher(rc.message_class(rc.GLOBAL_TYPES[rc.DIAGNOSTICS_TOPIC]),
                                                   rc.DIAGNOSTICS_TOPIC, 10)
            self.create_timer(self._param("diagnostics_period"), self._publish_diagnostics,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Last: the parameter services answer only once the node is complete.
        self.param_services = ParameterServices(self, self._byte_cap, self._prevalidate, self._after_request,
                                                byte_array_names=("actor_weights", "reward_weights"),
                                                in_process=not self._param("parameter_process"))
        trim_heap()                        # what the imports and the set-up freed goes back
        self.get_logger().info(
            f"ready: task={self.task} light_encoding={self.light_encoding} deterministic={self.deterministic} "
            f"weights={'<none: stop commands>' if self.policy is None else self.weights_source} "
            f"reward_weights={self.reward_source or '<none: no irl_reward>'} sensor_qos={self.sensor_qos} "
            f"parameter_process={self._param('parameter_process')}")

    def destroy_node(self) -> None:
        services = getattr(self, "param_services", None)
        if services is not None:
            services.close()
        super().destroy_node()

    # -- parameters ------------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        self.declare_parameter("task", "", describe(
            f"task, one of {task_names()}; empty: the task of the actor file (actor_path)"))
        self.declare_parameter("actor_path", "", describe(
            "safetensors actor file (or a directory holding actor.safetensors) to load; "
            "setting it at run time loads that file", read_only=False))
        self.declare_parameter("actor_weights", Parameter.Type.BYTE_ARRAY, describe(
            "safetensors bytes of new actor weights, pushed at run time; validated, then swapped "
            "in atomically or rejected with a reason", read_only=False))
        self.declare_parameter("reward_path", "", describe(
            "safetensors reward-network file (as irl_trainer's save_reward_net writes) to load; "
            "setting it at run time loads that file; once set, irl_reward is published",
            read_only=False))
        self.declare_parameter("reward_weights", Parameter.Type.BYTE_ARRAY, describe(
            "safetensors bytes of a reward network, pushed at run time; validated, then swapped "
            "in atomically or rejected with a reason", read_only=False))
        self.declare_parameter("max_weights_bytes", DEFAULT_MAX_WEIGHTS_BYTES, describe(
            "size cap of actor weights (bytes)",
            int_range=(1024, 256 * 1024 * 1024)))
        self.declare_parameter("max_reward_bytes", DEFAULT_MAX_REWARD_BYTES, describe(
            "size cap of reward-network weights (bytes)", int_range=(1024, 64 * 1024 * 1024)))
        self.declare_parameter("deterministic", True, describe(
            "act with the actor's mean (true) or sample from the policy (false)", read_only=False))
        self.declare_parameter("seed", 0, describe("seed of the action noise when sampling"))
        self.declare_parameter("light_encoding", "epuck_raw", describe(
            f"what the ls topics carry, one of {LIGHT_ENCODINGS}: e-puck raw counts "
            "(0..4095, higher = darker) or irradiance"))
        self.declare_parameter("lux_half_brightness", 1.0, describe(
            "irradiance at which brightness is 0.5 (light_encoding=lux)",
            float_range=(1e-9, 1e9)))
        self.declare_parameter("goal", [1.0, 1.0], describe("goal area centre [x, y] in frame arena (m)"))
        self.declare_parameter("goal_radius", 0.25, describe(
            "goal area radius (m)", float_range=(1e-3, 10.0)))
        self.declare_parameter("follow_arena_description", True, describe(
            "take the goal from /arena/description when it arrives"))
        self.declare_parameter("publish_reward", True, describe("publish the hand-made reward on reward"))
        self.declare_parameter("control_period", 0.064, describe(
            "step period (s) until /arena/description gives it; stamps further apart than 1.5 "
            "periods start a new reward chain (episode start or a lost step)",
            float_range=(1e-3, 10.0)))
        self.declare_parameter("history_depth", 1000, describe(
            "history depth of cmd_vel, reward and irl_reward: how many steps a reader may lag without losses",
            int_range=(1, 100000)))
        self.declare_parameter("cmd_subscribers", 0, describe(
            "matched cmd_vel subscribers (simulator + recorders) required before the first answer",
            int_range=(0, 100)))
        self.declare_parameter("reward_subscribers", 0, describe(
            "matched reward subscribers (recorders) required before the first answer",
            int_range=(0, 100)))
        self.declare_parameter("parameter_process", True, describe(
            "serve set_parameters from a small child process (true: a large request is taken there, "
            "never holding up this node's control loop) or from this process's parameter thread "
            "(false: no second process, the robot-sized configuration; rmw still takes a request "
            "under this process's lock before its size can be checked)"))
        self.declare_parameter("sensor_qos", "auto", describe(
            f"reliability of the sensor subscriptions, one of {SENSOR_QOS_MODES}: auto follows what "
            "the publishers offer (best effort if any offers best effort), as rosbag2 does"))
        self.declare_parameter("diagnostics_period", 1.0, describe(
            f"seconds between the node's counters on {rc.DIAGNOSTICS_TOPIC} (steps, rewards, sensor "
            "faults, dropped steps, restarts); 0 publishes none", float_range=(0.0, 3600.0)))
        self._validate_parameters()

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _validate_parameters(self) -> None:
        if self._param("task"):
            require_choice("task", self._param("task"), task_names())
        require_choice("sensor_qos", self._param("sensor_qos"), SENSOR_QOS_MODES)
        require_choice("light_encoding", self._param("light_encoding"), LIGHT_ENCODINGS)
        require_xy("goal", self._param("goal"))

    def _load_path(self, path: str) -> ActorPolicy:
        policy = load_actor(path, max_bytes=self.max_weights_bytes, expected_obs_dim=self.obs_dim)
        policy.reseed(self.seed)
        return policy

    def _load_reward_path(self, path: str) -> RewardModel:
        try:
            return load_reward_model(path, expected_task=self.task, max_bytes=self.max_reward_bytes)
        except OSError as exc:          # FileNotFoundError and unreadable files
            raise ValueError(f"reward_path: {exc}") from None

    # -- parameter pushes (served from the parameter-services thread) ----------------------
    def _byte_cap(self, name: str) -> tuple[int, str]:
        if name == "actor_weights":
            return self.max_weights_bytes, "max_weights_bytes"
        if name == "reward_weights":
            return self.max_reward_bytes, "max_reward_bytes"
        return 64 * 1024, "the cap of byte arrays this node does not declare"

    def _prevalidate(self, raw: list[RawParameter]) -> str:
        """Parse pushed weights from the request's bytes before rclpy's conversion; '' if they
        are valid (the parsed objects wait in _staged for _on_set_parameters), else the reason."""
        self._staged = {}
        for p in raw:
            # (RawParameter.type_ is rcl_interfaces' integer code; byte arrays arrive as bytes)
            if not isinstance(p.value, bytes) or p.name not in ("actor_weights", "reward_weights"):
                continue
            try:
                self._staged[p.name] = (len(p.value), self._parse_weights(p.name, p.value))
            except ValueError as exc:
                self._staged = {}
                return self._reject(str(exc)).reason
        return ""

    def _after_request(self, raw: list[RawParameter]) -> None:
        self._staged = {}
        if sum(len(p.value) for p in raw if isinstance(p.value, bytes)) >= BIG_REQUEST_BYTES:
            trim_heap()

    def _parse_weights(self, name: str, data: bytes) -> Any:
        if name == "reward_weights":
            return RewardModel.from_bytes(data, source="reward_weights", max_bytes=self.max_reward_bytes,
                                          expected_task=self.task)
        if not data:
            raise ValueError("actor_weights is empty")
        return ActorPolicy.from_safetensors_bytes(data, max_bytes=self.max_weights_bytes,
                                                  expected_obs_dim=self.obs_dim, source="actor_weights")

    def _weights(self, p: Parameter) -> tuple[bytes | None, Any]:
        """(bytes or None, parsed weights) of a byte-array parameter: staged by _prevalidate if
        this is the request it parsed, else parsed now."""
        staged = self._staged.get(p.name)
        if staged is not None and staged[0] == len(p.value):
            return None, staged[1]
        data = weights_bytes(p.value, p.name)
        return data, self._parse_weights(p.name, data)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate run-time parameter changes; new weights are swapped in only if all are valid."""
        new_policy: ActorPolicy | None = None
        source = ""
        new_reward: RewardModel | None = None
        reward_source = ""
        deterministic = self.deterministic
        for p in params:
            if p.name == "reward_weights":
                if p.type_ != Parameter.Type.BYTE_ARRAY:
                    return self._reject(f"reward_weights must be a byte array, got type {p.type_.name}")
                try:
                    _data, new_reward = self._weights(p)
                except ValueError as exc:
                    return self._reject(str(exc))
                reward_source = f"reward_weights ({len(p.value)} bytes)"
                continue
            if p.name == "reward_path":
                if p.type_ != Parameter.Type.STRING:
                    return self._reject(f"reward_path must be a string, got type {p.type_.name}")
                if not p.value:
                    return self._reject("reward_path is empty")
                try:
                    new_reward = self._load_reward_path(p.value)
                except ValueError as exc:
                    return self._reject(str(exc))
                reward_source = p.value
                continue
            if p.name == "actor_weights":
                if p.type_ != Parameter.Type.BYTE_ARRAY:
                    return self._reject(f"actor_weights must be a byte array, got type {p.type_.name}")
                try:
                    _data, new_policy = self._weights(p)
                except ValueError as exc:
                    return self._reject(str(exc))
                source = f"actor_weights ({len(p.value)} bytes)"
            elif p.name == "actor_path":
                if p.type_ != Parameter.Type.STRING:
                    return self._reject(f"actor_path must be a string, got type {p.type_.name}")
                if not p.value:
                    return self._reject("actor_path is empty")
                try:
                    new_policy = self._load_path(p.value)
                except ValueError as exc:
                    return self._reject(str(exc))
                source = p.value
            elif p.name == "deterministic":
                if p.type_ != Parameter.Type.BOOL:
                    return self._reject(f"deterministic must be a bool, got type {p.type_.name}")
                deterministic = bool(p.value)
        if new_policy is not None:
            new_policy.reseed(self.seed)
            self.policy = new_policy          # one assignment: the swap is atomic
            self.weights_source = source
            self.get_logger().info(f"new actor weights from {source}")
        if new_reward is not None:
            self.reward_model = new_reward    # one assignment: the swap is atomic
            self.reward_source = reward_source
            self.get_logger().info(f"new reward network ({new_reward.task}, {new_reward.mode}) from "
                                   f"{reward_source}: publishing irl_reward")
        self.deterministic = deterministic
        return SetParametersResult(successful=True)

    def _reject(self, reason: str) -> SetParametersResult:
        self.get_logger().warning(f"rejected parameter change, keeping the current weights and "
                                  f"reward network: {reason}")
        return SetParametersResult(successful=False, reason=reason)

    # -- sensor subscriptions (QoS as rosbag2 chooses it) ------------------------------------
    def _offered(self, topic: str) -> ReliabilityPolicy | None:
        """Reliability to request on `topic`: what its publishers offer (None: no publisher yet)."""
        if self.sensor_qos == "reliable":
            return ReliabilityPolicy.RELIABLE
        if self.sensor_qos == "best_effort":
            return ReliabilityPolicy.BEST_EFFORT
        infos = self.get_publishers_info_by_topic(self.resolve_topic_name(topic))
        if not infos:
            return None
        best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
        return ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE

    def _ensure_subscriptions(self) -> None:
        """Subscribe each sensor topic once it has a publisher, with the offered reliability; turn a
        reliable subscription best effort when a best-effort publisher appears (a reliable reader
        does not match it: its incompatible-QoS event brings us here). A best-effort subscription
        is kept: it receives from both."""
        if self._recheck_timer is not None:
            self.destroy_timer(self._recheck_timer)
            self._recheck_timer = None
        for topic, msg_t, callback in self._sensor_topics:
            have = self._sensor_subs.get(topic)
            if have is not None and have[1] == ReliabilityPolicy.BEST_EFFORT:
                continue
            want = self._offered(topic)
            if want is None or (have is not None and want == have[1]):
                continue
            if have is not None:
                self.destroy_subscription(have[0])
                self.get_logger().warning(f"{topic}: a publisher offers best effort; subscribing best effort "
                                          "(lost samples are then not repaired)")
            qos = QoSProfile(history=rc.SENSOR_QOS.history, depth=rc.SENSOR_QOS.depth, reliability=want,
                             durability=rc.SENSOR_QOS.durability)
            events = (SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible_qos)
                      if self.sensor_qos == "auto" and want == ReliabilityPolicy.RELIABLE else None)
            self._sensor_subs[topic] = (self.create_subscription(msg_t, topic, callback, qos, raw=True,
                                                                 event_callbacks=events), want)
        if len(self._sensor_subs) == len(self._sensor_topics) and self._qos_timer is not None:
            # All subscribed: no more polling (a best-effort publisher appearing later raises an
            # incompatible-QoS event on the reliable subscription).
            self.destroy_timer(self._qos_timer)
            self._qos_timer = None
        elif (self._qos_timer is not None and not self._warned_no_publisher
              and time.monotonic() - self._created > 5.0):
            missing = [t for t, _m, _c in self._sensor_topics if t not in self._sensor_subs]
            self.get_logger().warning(f"no publisher of {missing} yet: waiting for the simulator or driver")
            self._warned_no_publisher = True

    def _on_incompatible_qos(self, _info: Any) -> None:
        # Not from inside the subscription's own event: re-check on a timer tick right after.
        if self._recheck_timer is None:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._recheck_timer = self.create_timer(0.01, self._ensure_subscriptions, clock=steady)

    def _on_cmd_matched(self, info: Any) -> None:
        if info.current_count_change > 0:
            self._cmd_readers_matched += 1
            if not self._links_ready:
                self._on_link_timer()

    def _on_restart(self) -> None:
        """Time went back on a sensor topic: the simulator or driver restarted. Start over."""
        old, new = self.assembler.last_restart
        self.prev = None
        self.prev_norm = None
        self.prev_stamp = -1
        self.get_logger().warning(
            f"time went back from {old / 1e9:.3f} s to {new / 1e9:.3f} s: the simulator or driver restarted; "
            "starting over", throttle_duration_sec=2.0)
        if self.lockstep and self._cmd_readers_matched <= self._readers_at_answer:
            # The restarted simulator waits for one answer per observation; one sent before our
            # writer matched its new reader would be lost, so hold it until then.
            self._hold_until = time.monotonic() + RESTART_HOLD_S
            self._links_ready = False
            if self._link_timer is None:
                steady = Clock(clock_type=ClockType.STEADY_TIME)
                self._link_timer = self.create_timer(0.005, self._on_link_timer, clock=steady)

    # -- topics ----------------------------------------------------------------------------
    def _light_callback(self, index: int) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            try:
                stamp, value = cdr.decode_illuminance_value(data)
            except cdr.CdrError:
                msg = deserialize_message(data, self._light_t)
                stamp, value = rc.stamp_to_ns(msg.header.stamp), float(msg.illuminance)
            reading = self.assembler.add_light(index, stamp, value)
            if self.assembler.restarts != self._restarts_seen:
                self._restarts_seen = self.assembler.restarts
                self._on_restart()
            if reading is not None:
                self._on_step(reading)
        return callback

    def _on_pose(self, data: bytes) -> None:
        try:
            stamp, _frame, x, y, yaw = cdr.decode_pose_stamped(data)
            pose = np.array([x, y, yaw], dtype=np.float64)
        except cdr.CdrError:
            msg = deserialize_message(data, self._pose_t)
            stamp, pose = rc.stamp_to_ns(msg.header.stamp), rc.pose_to_array(msg)
        # A bad pose still completes its step (checked in _on_step): the step must be answered.
        self.pose = pose
        if self.assembler.need_pose:
            reading = self.assembler.add_pose(stamp, pose)
            if self.assembler.restarts != self._restarts_seen:
                self._restarts_seen = self.assembler.restarts
                self._on_restart()
            if reading is not None:
                self._on_step(reading)

    def _on_flag(self, data: bytes) -> None:
        try:
            self.flag = cdr.decode_bool(data)
        except cdr.CdrError:
            self.flag = bool(deserialize_message(data, self._flag_t).data)

    def _on_carrying(self, data: bytes) -> None:
        try:
            carrying = cdr.decode_bool(data)
        except cdr.CdrError:
            carrying = bool(deserialize_message(data, self._flag_t).data)
        reading = self.assembler.add_carrying(carrying)
        if reading is not None:
            self._on_step(reading)

    def _on_description(self, msg: Any) -> None:
        try:
            desc = rc.parse_description(msg.data)
        except rc.ContractError as exc:
            self.get_logger().error(f"ignoring a bad /arena/description: {exc}")
            return
        if desc["task"] != self.task:
            self.get_logger().error(f"/arena/description says task {desc['task']!r}, this node runs "
                                    f"{self.task!r}; keeping its own goal")
            return
        self.control_period_ns = int(round(desc["control_period"] * 1e9))
        self.lockstep = desc.get("mode") == "lockstep"
        arena = desc.get("sim_config", {}).get("arena_size") if isinstance(desc.get("sim_config"), dict) else None
        if isinstance(arena, (int, float)) and math.isfinite(arena) and arena > 0:
            self.arena_half = 0.5 * float(arena)
        if self.follow_description:
            self.goal_center = tuple(desc["goal"]["center"])
            self.goal_radius = desc["goal"]["radius"]
        self.description_received = True
        if not self._links_ready:
            self._on_link_timer()

    # -- the step --------------------------------------------------------------------------
    def _links_matched(self) -> bool:
        if self.follow_description and not self.description_received:
            if not self._warned_no_description and time.monotonic() - self._created > 5.0:
                self.get_logger().warning("still waiting for /arena/description before the first answer "
                                          "(set follow_arena_description:=false to use the goal parameter)")
                self._warned_no_description = True
            return False
        if self._hold_until:
            if self._cmd_readers_matched > self._readers_at_answer:
                self._hold_until = 0.0
            elif time.monotonic() < self._hold_until:
                return False
            else:
                self.get_logger().warning(f"no new cmd_vel reader matched within {RESTART_HOLD_S} s of the "
                                          "restart: answering anyway")
                self._hold_until = 0.0
        if self.cmd_pub.get_subscription_count() < self.cmd_subscribers:
            return False
        return self.reward_pub is None or self.reward_pub.get_subscription_count() >= self.reward_subscribers

    def _on_link_timer(self) -> None:
        if not self._links_matched():
            return
        self._links_ready = True
        if self._link_timer is not None:
            self._link_timer.cancel()
            self.destroy_timer(self._link_timer)
            self._link_timer = None
        pending, self._pending = self._pending, None
        if pending is not None:
            self._on_step(pending)

    def observation_parts(self, reading: StepReading) -> dict[str, np.ndarray]:
        """The observation parts of one complete step that the task uses (tasks.Parts):
        "light" brightness (8,), "goal" (D, theta), "carrying" [1.0 or 0.0]."""
        parts: dict[str, np.ndarray] = {}
        if self.task_spec.sees_light:
            if self.light_encoding == "epuck_raw":
                parts["light"] = np.array(raw_to_brightness_list(reading.light.tolist()))
            else:
                parts["light"] = to_brightness(reading.light, self.light_encoding, self.lux_half)
        if self.task_spec.needs_pose:
            d, theta = navigation_state(reading.pose, self.goal_center)
            parts["goal"] = np.array([float(d), float(theta)])
        if self.needs_carrying:
            parts["carrying"] = np.array([1.0 if reading.carrying else 0.0])
        return parts

    def _on_step(self, reading: StepReading) -> None:
        if not self._links_ready:
            if self._pending is not None:
                self.get_logger().warning("dropping an observation while waiting for matched subscribers")
            self._pending = reading
            return
        fault = self.sensor_fault(reading)
        if fault is not None:
            self._answer_fault(reading, *fault)
            return
        parts = self.observation_parts(reading)
        obs = self.task_spec.compose(parts)
        state = self.task_spec.reward_state(parts)
        policy = self.policy
        if policy is None:
            v, w = 0.0, 0.0
            if not self._warned_no_policy:
                self.get_logger().warning("no actor weights yet: answering with stop commands")
                self._warned_no_policy = True
        else:
            left, right = policy.act_one(obs, deterministic=self.deterministic).tolist()
            v, w = wheels_to_twist_scalar(left, right)
        self._cmd_out(cdr.encode_twist(v, w))     # serialized: no message conversion
        self._readers_at_answer = self._cmd_readers_matched
        self.steps += 1
        # A reward needs the previous step of the same episode: consecutive stamps. The
        # simulator skips one period at an episode start, and a lost step breaks the chain too.
        if not 0 < reading.stamp_ns - self.prev_stamp <= 1.5 * self.control_period_ns:
            self.prev = None
            self.prev_norm = None
        self.prev_stamp = reading.stamp_ns
        model = self.reward_model
        norm = self.irl_pair(reading, parts) if model is not None else None
        if self.reward_pub is not None and self.prev is not None:
            self._reward_out(cdr.encode_float32(self.reward(self.prev, state)))
            self.rewards_published += 1
        if model is not None and self.reward_pub is not None and self.prev_norm is not None:
            self._irl_reward_out(cdr.encode_float32(model.step_reward(self.prev_norm, norm, self.flag)))
            self.irl_rewards_published += 1
        self.prev = state
        self.prev_norm = norm

    def counters(self) -> dict[str, int]:
        """What this node has done and met so far (published on /diagnostics)."""
        return {"steps_answered": self.steps, "rewards_published": self.rewards_published,
                "irl_rewards_published": self.irl_rewards_published, "bad_pose_steps": self.bad_poses,
                "bad_light_steps": self.bad_lights, "incomplete_steps_dropped": self.assembler.dropped,
                "stale_messages": self.assembler.stale, "restarts": self.assembler.restarts}

    def _publish_diagnostics(self) -> None:
        """One DiagnosticStatus: WARN when sensor faults came in since the last one, else OK."""
        counts = self.counters()
        faults = counts["bad_pose_steps"] + counts["bad_light_steps"]
        new_faults, self._faults_at_diag = faults - self._faults_at_diag, faults
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if new_faults else DiagnosticStatus.OK,
            name=f"{self.get_namespace().rstrip('/')}/{self.get_name()}", hardware_id=self.get_namespace(),
            message=f"{new_faults} sensor fault steps in the last period" if new_faults else "ok",
            values=[KeyValue(key=k, value=str(v)) for k, v in counts.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    def sensor_fault(self, reading: StepReading) -> tuple[str, str] | None:
        """(kind, what is wrong) when this step's pose or light values cannot be used, else None."""
        if reading.pose is not None:
            x, y, yaw = reading.pose.tolist()
            limit = self.arena_half + ARENA_MARGIN
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)
                    and abs(x) <= limit and abs(y) <= limit):
                return "pose", (f"pose {reading.pose.tolist()} is not finite or outside the arena "
                                f"(|x|, |y| <= {limit} m)")
        if self.task_spec.sees_light:
            problem = light_fault(reading.light.tolist(), self.light_encoding)
            if problem is not None:
                return "light", f"light reading {problem} ({self.light_encoding} encoding)"
        return None

    def _answer_fault(self, reading: StepReading, kind: str, what: str) -> None:
        """A sensor fault: answer with a stop command, publish no reward for this step, and
        start the reward chain again at the next good one."""
        self._cmd_out(cdr.encode_twist(0.0, 0.0))
        self._readers_at_answer = self._cmd_readers_matched
        self.steps += 1
        self.prev = None
        self.prev_norm = None
        self.prev_stamp = reading.stamp_ns
        # one call site per kind: rclpy throttles per call site, and a light fault must not hide
        # behind a pose fault's warning
        if kind == "pose":
            self.bad_poses += 1
            self.get_logger().warning(f"{what} at {reading.stamp_ns / 1e9:.3f} s: stop command, no reward "
                                      f"({self.bad_poses} such steps so far)", throttle_duration_sec=5.0)
        else:
            self.bad_lights += 1
            self.get_logger().warning(f"{what} at {reading.stamp_ns / 1e9:.3f} s: stop command, no reward "
                                      f"({self.bad_lights} such steps so far)", throttle_duration_sec=5.0)

    def irl_pair(self, reading: StepReading, parts: dict[str, np.ndarray]) -> np.ndarray:
        """Table 2's normalised pair of one step, as the offline IRL computes it from a bag:
        the task's phi of its raw pair, from the raw parts (raw light counts; (D, theta) from
        the pose; the carrying state), each one row."""
        raw: dict[str, np.ndarray] = {}
        brightness = parts.get("light")
        if brightness is not None:
            if self.light_encoding == "epuck_raw":   # in range: sensor_fault() answered the others
                raw["light"] = np.asarray(reading.light, dtype=np.float64).reshape(1, -1)
            else:                                 # lux: the count whose phi is the brightness
                raw["light"] = (RAW_MAX * (1.0 - np.clip(brightness, 0.0, 1.0))).reshape(1, -1)
        for name in ("goal", "carrying"):
            if name in parts:
                raw[name] = parts[name].reshape(1, -1)
        return normalise_raw(self.task, self.task_spec.raw_pair(raw))[0]

    @property
    def reward_params(self) -> RewardParams:
        """The hand-made reward's constants: the defaults with this node's goal radius."""
        return RewardParams(goal_radius=self.goal_radius)

    def reward(self, prev: np.ndarray, state: np.ndarray) -> float:
        """The task's hand-made reward of the step prev -> state (Eqs. 1-2 or 3-4)."""
        return float(self.task_spec.reward(prev, state, self.flag, self.reward_params))


def _wait_for_readers(node: PolicyNode, timeout: float = 3.0) -> None:
    """Let readers (the recorder) receive the last command and reward before the writers go
    away; unacknowledged samples die with them."""
    end = time.monotonic() + timeout
    for pub in (node.cmd_pub, node.reward_pub, node.irl_reward_pub):
        left = end - time.monotonic()
        if pub is not None and left > 0:
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))


def main(args: list[str] | None = None) -> int:
    """Entry point: ``policy_node [--executor events|single] --ros-args -r __ns:=/epuck_0 ...``."""
    limit_malloc_arenas()
    return run_node("policy_node", PolicyNode, args, on_exit=_wait_for_readers)


if __name__ == "__main__":
    sys.exit(main())
