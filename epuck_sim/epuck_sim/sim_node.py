"""sim_node: the E-puck swarm simulator on the ROS graph (DESIGN.md section 5).

Wraps one arena of :class:`epuck_sim.world.SwarmWorld`. For every robot ``<ns>`` it publishes
``/<ns>/ls0..ls7`` (raw e-puck counts), ``ps0..ps7`` (sensor_msgs/Range of the infrared
proximity sensors, as the real driver fills them: :mod:`epuck_sim.proximity`; parameter
``proximity``), ``odom``, ``pose`` and ``task_flag``, and ``carrying`` (std_msgs/Bool, true while
the robot carries a box) for tasks whose observation has that part (foraging); globally
``/tf`` (every robot's ``<ns>/odom -> <ns>/base_link``, one tf2_msgs/TFMessage per step, as the
driver broadcasts its odometry) and the latched ``/tf_static`` (``<ns>/base_link -> <ns>/ps<i>``
and ``<ns>/ls<i>``; parameter ``tf``; the type is built by scripts/build_tf2_msgs.py),
``/clock`` (simulated time), ``/arena`` (markers), ``/arena/description`` (JSON, latched) and
``/arena/episode``. It subscribes ``/<ns>/cmd_vel``. Services: ``~/reset`` (std_srvs/Trigger:
end the episode, start a new one) and ``~/pause`` (std_srvs/SetBool: true pauses, false resumes).

Every observation is one publish of, per robot in order, task_flag, pose, odom, ps0..ps7, ls0..ls7 and
carrying (if the task has it), all stamped with the step's simulated time (task_flag and carrying have no
header: they belong to the step they are published in; carrying comes after its robot's stamped messages,
so a lost one never attaches to the wrong step: :mod:`policy_node.observation`); /clock is published
first, /tf last. The per-step messages are published as pre-serialized standard CDR (:mod:`epuck_sim.cdr`) and cmd_vel is taken raw and
decoded there: rclpy's Python <-> C message conversion was most of this node's CPU per step. An episode is
``episode_steps + 1`` observations (the start and one per step); its first observation is
preceded by ``/arena/episode`` and ``/arena/description``.

mode=lockstep: after publishing, the node waits until every robot answered with one cmd_vel
(see :mod:`epuck_sim.lockstep`), or the wait timeout, after which the missing robots get a zero
command and are no longer waited for; then it steps. The timeout follows the measured answer
latency (a high quantile times a factor, between ``lockstep_timeout`` and
``lockstep_timeout_max``; logged when it changes a lot). With every robot absent it keeps
stepping them with zero commands, one step per control period, until one answers again. The
first observation is published only once every robot has ``min_subscribers`` controllers
(nodes that publish its cmd_vel *and* subscribe each of its observed sensor topics, by node
identity in the graph: an outside monitor of the sensors does not count) and its sensor
writers are matched with ``min_subscribers + recorders`` readers and with every reader the graph
shows (matched counts as DDS reports them, which is what delivery needs; a graph listing can
run ahead of matching), so nothing of episode 0 is lost to discovery. Until then it logs
every few seconds what it waits for and how to proceed (``-p mode:=realtime`` for outside
clients); the description of episode 0 is published
(latched) at start, so a client can read the arena before the first step.
mode=realtime: a steady-clock timer steps every ``control_period`` with each robot's latest
command; a robot whose command is older than ``cmd_timeout`` stops.
"""
from __future__ import annotations

import json
import math
import struct
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from std_srvs.srv import SetBool, Trigger

from . import cdr
from . import ros_contract as rc
from .arena_markers import arena_markers
from .config import DEFAULT_LIGHT_PRESET, LIGHT_PRESETS, SimConfig
from .constants import OMEGA_MAX, ROBOT_RADIUS, SENSOR_HEADINGS, SENSOR_RADIUS, V_MAX
from .lockstep import CLAMPED, REJECTED, AdaptiveTimeout, CommandBook, GraceTimer, ready_controllers
from .quaternion import yaw_to_quaternion
from .proximity import (PS_FIELD_OF_VIEW, PS_FRAME_RADIUS, PS_MAX_RANGE, PS_MIN_RANGE,
                        PS_RADIATION_INFRARED, proximity_ranges)
from .ros_params import describe, refuse_unknown_parameters, require_choice, require_xy
from .ros_spin import raw_publish, run_node
from .tasks import task_names
from .tick_stats import DurationHistogram, TickStats
from .world import SwarmWorld

MODES = ("lockstep", "realtime")
UNMATCHED_GRACE_S = 2.0       # lockstep start: how long a discovered but unmatched reader is waited for
FIRST_ANSWER_TIMEOUT = 15.0   # lockstep: wall seconds granted for the answers to the first observation
WAIT_LOG_PERIOD = 5.0         # wall seconds between "still waiting" log lines


TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
TF_TYPE = "tf2_msgs/msg/TFMessage"
# tf2_ros's broadcaster profiles: /tf reliable, volatile, depth 100; /tf_static latched, depth 1
# (one message holds every static frame).
TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def sensor_frames(name: str, stamp_ns: int = 0) -> list[cdr.Transform]:
    """The static transforms of robot `name`: base_link -> ps<i> on the shell and base_link ->
    ls<i> at the light sensors' radius, both at SENSOR_HEADINGS, x axis pointing out."""
    out: list[cdr.Transform] = []
    base = rc.base_frame(name)
    for frame, radius in ((rc.proximity_frame, PS_FRAME_RADIUS), (rc.light_frame, SENSOR_RADIUS)):
        for k, heading in enumerate(SENSOR_HEADINGS.tolist()):
            out.append((stamp_ns, base, frame(name, k), (radius * math.cos(heading), radius * math.sin(heading),
                                                         0.0, *yaw_to_quaternion(heading))))
    return out


_F64X2 = struct.Struct("<2d")
_F64X6 = struct.Struct("<6d")
_F64X7 = struct.Struct("<7d")
_F32X2 = struct.Struct("<2f")
_ZERO_COV = bytes(36 * 8)


def _wrap_angle(a: float) -> float:
    """An angle wrapped into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class SimNode(Node):
    """One simulated arena with its robots, in lockstep or realtime mode."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim_node", **kwargs)
        self._declare_parameters()
        refuse_unknown_parameters(self)
        self.cfg = self._make_config()
        self.mode: str = self._p("mode")
        self.seed: int = self._p("seed")
        self.names = rc.robot_names(self.cfg.num_robots, self._p("robot_prefix"))
        self.max_episodes: int = self._p("max_episodes")
        self.lockstep_timeout: float = self._p("lockstep_timeout")
        self.min_subscribers: int = self._p("min_subscribers")
        self.recorders: int = self._p("recorders")
        self.history_depth: int = self._p("history_depth")
        self.marker_period: float = self._p("marker_period")
        self.stats_path: str = self._p("stats_path")
        self.proximity: bool = self._p("proximity")
        self.tf: bool = self._p("tf")
        self.fixed_boxes = self._fixed_boxes()

        self.world = SwarmWorld(self.cfg, num_arenas=1, seed=self.seed)
        self.book = CommandBook(self.cfg.num_robots, self._p("cmd_timeout"))
        if self._p("lockstep_timeout_max") < self.lockstep_timeout:
            raise ValueError(f"parameter 'lockstep_timeout_max' ({self._p('lockstep_timeout_max')}) must be "
                             f">= lockstep_timeout ({self.lockstep_timeout})")
        self.wait_timeout = AdaptiveTimeout(self.lockstep_timeout, self._p("lockstep_timeout_max"),
                                            factor=self._p("lockstep_timeout_factor"))
        self.period_ns = int(round(self.cfg.control_period * 1e9))
        self.published = 0            # observations published
        self._stamp_index = 0         # stamp of the next observation, in periods
        self.episode = -1
        self.paused: bool = self._p("start_paused")
        self.started = False
        self._unmatched_readers = GraceTimer(UNMATCHED_GRACE_S)
        self._robots_ready: set[int] = set()   # robots whose controllers and readers were all there
        self.pending_reset = True     # the first advance begins episode 0
        self.done: Future = Future()
        self.ticks = TickStats(self.cfg.control_period)
        self.step_times = DurationHistogram()   # constant memory over any run
        self.stale_robot_ticks = 0    # realtime: robot-ticks stepped with a stale (zeroed) command
        self._last_marker = -math.inf
        self._first_publish: float | None = None
        self._last_publish = 0.0
        self._first_cpu = self._last_cpu = 0.0
        self._odom_origin = np.zeros((self.cfg.num_robots, 3))
        self._prev_pose = np.zeros((self.cfg.num_robots, 3))
        self._desc_json = ""             # the last published description (not republished unchanged)
        self._created = time.monotonic()
        self._last_wait_log = time.monotonic()
        self._all_absent_logged = False

        self._make_interfaces()
        # Episode 0 is laid out already: latch its description now, so that a client sees the
        # arena (and its mode) before the first step, e.g. while the simulator waits for it.
        if self.fixed_boxes is not None:
            self._apply_fixed_boxes(self.fixed_boxes)
        self._publish_description()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.mode == "realtime":
            self._rt_timer = self.create_timer(self.cfg.control_period, self._on_tick, clock=steady)
        # Also the pace of stepping when every robot is absent (one step per control period).
        poll = min(0.05, self.lockstep_timeout / 5.0, self.cfg.control_period / 4.0)
        self.create_timer(poll, self._on_watchdog, clock=steady)
        self.get_logger().info(
            f"{self.mode} {self.cfg.task}, {self.cfg.num_robots} robots {self.names[0]}..{self.names[-1]}, "
            f"seed {self.seed}, period {self.cfg.control_period} s, {self.cfg.episode_steps} steps/episode"
            + (", paused" if self.paused else ""))

    # -- parameters ------------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        self.declare_parameter("task", "searching", describe(f"task, one of {task_names()}"))
        self.declare_parameter("num_robots", 5, describe("number of robots", int_range=(1, 200)))
        self.declare_parameter("robot_prefix", rc.ROBOT_PREFIX, describe(
            "robot namespace prefix: robots are /<prefix>_0 ... /<prefix>_<n-1>"))
        self.declare_parameter("seed", 0, describe("seed of layouts and sensor noise (same seed, same episodes)",
                                                   int_range=(0, 2 ** 31 - 1)))
        self.declare_parameter("mode", "lockstep", describe(f"stepping mode, one of {MODES}"))
        self.declare_parameter("control_period", 0.064, describe("simulated seconds per step",
                                                                 float_range=(0.001, 1.0)))
        self.declare_parameter("episode_steps", 800, describe("steps per episode", int_range=(1, 10 ** 7)))
        self.declare_parameter("num_boxes", 10, describe("light boxes per episode (searching; random positions)",
                                                         int_range=(0, 1000)))
        self.declare_parameter("boxes", Parameter.Type.DOUBLE_ARRAY, describe(
            "fixed box positions as a flat list [x0, y0, x1, y1, ...] (m); unset = random layouts"))
        self.declare_parameter("goal", [1.0, 1.0], describe("goal area centre [x, y] (m)"))
        self.declare_parameter("goal_radius", 0.25, describe("goal area radius (m)", float_range=(0.01, 1.5)))
        self.declare_parameter("light_preset", DEFAULT_LIGHT_PRESET, describe(
            f"light calibration, one of {sorted(LIGHT_PRESETS)} (named in /arena/description)"))
        self.declare_parameter("cmd_timeout", 0.5, describe(
            "realtime: a robot whose last command is older than this (wall s) stops",
            float_range=(0.001, 60.0)))
        # 4 s: a sample a reader missed is repaired only at the writer's next heartbeat (Fast DDS:
        # every 3 s), and the reader holds the later samples of that topic until then; measured
        # under load, a healthy robot came back 2 s after a 1 s timeout.
        self.declare_parameter("lockstep_timeout", 4.0, describe(
            "lockstep: least wall seconds to wait for every robot's command before stepping without it "
            "(the wait follows the measured answer latency above this)",
            float_range=(0.005, 600.0)))
        self.declare_parameter("lockstep_timeout_max", 30.0, describe(
            "lockstep: most wall seconds the latency-following wait may grow to",
            float_range=(0.005, 3600.0)))
        self.declare_parameter("lockstep_timeout_factor", 10.0, describe(
            "lockstep: wait = this factor x the 99th percentile of recent answer latencies (within the "
            "floor and ceiling above)", float_range=(1.0, 1000.0)))
        self.declare_parameter("min_subscribers", 1, describe(
            "lockstep: controllers (nodes that publish the robot's cmd_vel and subscribe its sensor "
            "topics) every robot needs before the first step (0: do not wait for robots)", int_range=(0, 100)))
        self.declare_parameter("recorders", 0, describe(
            "lockstep: recorders that must be matched on every recorded topic before the first step",
            int_range=(0, 100)))
        self.declare_parameter("history_depth", 1000, describe(
            "publisher history depth of the per-robot topics: a reader (a recorder) may fall this "
            "many steps behind before reliable keep-last delivery drops messages for it",
            int_range=(1, 100000)))
        self.declare_parameter("start_paused", False, describe("start paused (resume with ~/pause false)"))
        self.declare_parameter("max_episodes", 0, describe("exit after this many episodes (0 = run until stopped)",
                                                           int_range=(0, 10 ** 6)))
        self.declare_parameter("marker_period", 0.2, describe("wall seconds between /arena marker updates",
                                                              float_range=(0.0, 3600.0)))
        self.declare_parameter("stats_path", "", describe("write timing statistics (JSON) to this file at exit"))
        self.declare_parameter("proximity", True, describe(
            "publish every robot's infrared proximity sensors /<ns>/ps0..ps7 (sensor_msgs/Range, as the "
            "epuck_ros2 driver does); false saves their ray casts and 8 messages per robot-step"))
        self.declare_parameter("tf", True, describe(
            "publish /tf (every robot's <ns>/odom -> <ns>/base_link, one message per step) and the latched "
            "/tf_static (<ns>/base_link -> <ns>/ps<i>, <ns>/ls<i>) as tf2_msgs/TFMessage, like the driver"))

    def _p(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _make_config(self) -> SimConfig:
        task = require_choice("task", self._p("task"), task_names())
        require_choice("mode", self._p("mode"), MODES)
        goal = require_xy("goal", self._p("goal"))
        boxes = self._boxes_param()
        num_boxes = self._p("num_boxes") if boxes is None else len(boxes) // 2
        try:
            return SimConfig(task=task, num_robots=self._p("num_robots"), num_boxes=num_boxes,
                             goal_center=(goal[0], goal[1]), goal_radius=self._p("goal_radius"),
                             control_period=self._p("control_period"),
                             episode_steps=self._p("episode_steps"),
                             light_preset=self._p("light_preset"))
        except ValueError as exc:
            raise ValueError(f"sim_node parameters: {exc}") from None

    def _boxes_param(self) -> list[float] | None:
        """The `boxes` parameter checked for its shape (before it sets num_boxes), or None if unset."""
        try:
            boxes = list(self._p("boxes"))
        except ParameterUninitializedException:
            return None
        if not boxes or len(boxes) % 2 or not all(math.isfinite(b) for b in boxes):
            raise ValueError(f"parameter 'boxes' must be finite pairs [x0, y0, x1, y1, ...] (got {boxes!r})")
        return boxes

    def _fixed_boxes(self) -> np.ndarray | None:
        boxes = self._boxes_param()
        if boxes is None:
            return None
        arr = np.asarray(boxes, dtype=np.float64).reshape(-1, 2)
        half = 0.5 * self.cfg.arena_size - 0.5 * self.cfg.box_size
        if np.any(np.abs(arr) > half):
            raise ValueError(f"parameter 'boxes': every box must lie inside the arena (|x|, |y| <= {half} m)")
        return arr

    # -- ROS interfaces --------------------------------------------------------------------
    def _make_interfaces(self) -> None:
        illum = rc.message_class(rc.KIND_TYPES["ls0"])
        odom_t = rc.message_class(rc.KIND_TYPES["odom"])
        pose_t = rc.message_class(rc.KIND_TYPES["pose"])
        flag_t = rc.message_class(rc.KIND_TYPES["task_flag"])
        twist_t = rc.message_class(rc.KIND_TYPES["cmd_vel"])
        # The contract's sensor QoS with a deeper history (depth does not affect matching).
        q = QoSProfile(history=rc.SENSOR_QOS.history, depth=max(rc.SENSOR_QOS.depth, self.history_depth),
                       reliability=rc.SENSOR_QOS.reliability, durability=rc.SENSOR_QOS.durability)
        self.ls_pubs, self.odom_pubs, self.pose_pubs, self.flag_pubs, self.cmd_subs = [], [], [], [], []
        # carrying: only for tasks that observe it (none otherwise, so their graphs are unchanged)
        self.has_carrying = rc.CARRYING_KIND in rc.task_sensor_kinds(self.cfg.task)
        self.carrying_pubs: list[Any] = []
        self.ps_pubs: list[list[Any]] = []
        range_t = rc.message_class(rc.KIND_TYPES["ps0"])
        self._ps_tails: list[list[bytes]] = []
        # The constant middle of each serialized message: the frame ids after the stamp.
        self._ls_tails: list[list[bytes]] = []
        self._odom_tails: list[bytes] = []
        self._pose_tail = cdr.frames_tail(rc.ARENA_FRAME)
        self._twist_t = twist_t
        for i, name in enumerate(self.names):
            t = rc.robot_topics(name)
            self.ls_pubs.append([self.create_publisher(illum, topic, q) for topic in t.ls])
            self.odom_pubs.append(self.create_publisher(odom_t, t.odom, q))
            self.pose_pubs.append(self.create_publisher(pose_t, t.pose, q))
            self.flag_pubs.append(self.create_publisher(flag_t, t.task_flag, q))
            if self.has_carrying:
                self.carrying_pubs.append(self.create_publisher(flag_t, t.carrying, q))
            self.cmd_subs.append(self.create_subscription(twist_t, t.cmd_vel, self._cmd_callback(i),
                                                          rc.COMMAND_QOS, raw=True))
            self._ls_tails.append([cdr.frames_tail(rc.light_frame(name, k))
                                   for k in range(rc.NUM_LIGHT_SENSORS)])
            self._odom_tails.append(cdr.frames_tail(rc.odom_frame(name), rc.base_frame(name)))
            if self.proximity:
                self.ps_pubs.append([self.create_publisher(range_t, topic, q) for topic in t.ps])
                self._ps_tails.append([cdr.range_tail(rc.proximity_frame(name, k), PS_RADIATION_INFRARED,
                                                      PS_FIELD_OF_VIEW, PS_MIN_RANGE, PS_MAX_RANGE)
                                       for k in range(rc.NUM_PROXIMITY_SENSORS)])
        # publish functions of the per-step messages (serialized bytes)
        self._ls_out = [[raw_publish(p) for p in pubs] for pubs in self.ls_pubs]
        self._odom_out = [raw_publish(p) for p in self.odom_pubs]
        self._pose_out = [raw_publish(p) for p in self.pose_pubs]
        self._flag_out = [raw_publish(p) for p in self.flag_pubs]
        self._carrying_out = [raw_publish(p) for p in self.carrying_pubs]
        self._ps_out = [[raw_publish(p) for p in pubs] for pubs in self.ps_pubs]
        self.clock_pub = self.create_publisher(rc.message_class(rc.GLOBAL_TYPES[rc.CLOCK_TOPIC]),
                                               rc.CLOCK_TOPIC, rc.CLOCK_QOS)
        self.arena_pub = self.create_publisher(rc.message_class(rc.GLOBAL_TYPES[rc.ARENA_TOPIC]),
                                               rc.ARENA_TOPIC, rc.ARENA_QOS)
        self.desc_pub = self.create_publisher(rc.message_class(rc.GLOBAL_TYPES[rc.DESCRIPTION_TOPIC]),
                                              rc.DESCRIPTION_TOPIC, rc.DESCRIPTION_QOS)
        self.episode_pub = self.create_publisher(rc.message_class(rc.GLOBAL_TYPES[rc.EPISODE_TOPIC]),
                                                 rc.EPISODE_TOPIC, rc.EPISODE_QOS)
        self._clock_out = raw_publish(self.clock_pub)
        self._make_tf()
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)

    def _make_tf(self) -> None:
        """The /tf and /tf_static publishers; /tf_static is published (latched) at once."""
        self.tf_pub: Any = None
        self.tf_static_pub: Any = None
        if not self.tf:
            return
        try:
            tf_t = rc.message_class(TF_TYPE)
        except rc.ContractError as exc:
            self.get_logger().warning(
                f"parameter tf is true but {TF_TYPE} is not installed ({exc}); /tf and /tf_static are NOT "
                f"published: build it with `python scripts/build_tf2_msgs.py` (scripts/setup_env.sh runs it)")
            self.tf = False
            return
        self.tf_pub = self.create_publisher(tf_t, TF_TOPIC, TF_QOS)
        self.tf_static_pub = self.create_publisher(tf_t, TF_STATIC_TOPIC, TF_STATIC_QOS)
        self._tf_out = raw_publish(self.tf_pub)
        raw_publish(self.tf_static_pub)(cdr.encode_tf_message(
            [t for name in self.names for t in sensor_frames(name)]))
        self._tf_frames = [(rc.odom_frame(name), rc.base_frame(name)) for name in self.names]

    def unmatched(self) -> list[str]:
        """What the first step still waits for: the robots' controllers, and matched readers.

        A robot's controller is a node that publishes its cmd_vel (a policy node); the first
        step needs ``min_subscribers`` controllers per robot that subscribe every sensor topic
        the task observes (by node identity in the graph, so an outside monitor of the sensor
        topics never stands in for one), and every sensor writer matched with at least
        ``min_subscribers + recorders`` readers and with every reader the graph shows (a reader
        discovered but not matched yet would miss observation 0; one that stays unmatched for
        UNMATCHED_GRACE_S, e.g. of incompatible QoS, is then logged and not waited for).
        """
        out = []
        need = self.min_subscribers + self.recorders
        now = time.monotonic()
        for i in range(self.cfg.num_robots):
            if i in self._robots_ready:     # checked once: the graph queries cost ~13 calls a robot
                continue
            before = len(out)
            # Policy nodes subscribe the lights and the flag, the pose if their task needs it, and
            # carrying where the task has it. Odometry and /arena are not waited for:
            # demonstrations need not record them, and /arena is latched anyway.
            pose_need = need if self.cfg.task_spec.needs_pose else self.recorders
            observed = [(q, need) for q in self.ls_pubs[i]] + [(self.flag_pubs[i], need)]
            if self.cfg.task_spec.needs_pose:
                observed.append((self.pose_pubs[i], pose_need))
            if self.has_carrying:
                observed.append((self.carrying_pubs[i], need))
            pubs = observed if self.cfg.task_spec.needs_pose else observed + [(self.pose_pubs[i], pose_need)]
            # one graph query per topic: who subscribes it (controllers' identity) and how many
            subscribers = {p.topic_name: self.get_subscriptions_info_by_topic(p.topic_name) for p, _n in pubs}
            if self.min_subscribers:
                controllers = {(e.node_namespace, e.node_name)
                               for e in self.get_publishers_info_by_topic(self.cmd_subs[i].topic_name)}
                readers = [{(e.node_namespace, e.node_name) for e in subscribers[p.topic_name]} for p, _n in observed]
                ready = ready_controllers(controllers, readers)
                if len(ready) < self.min_subscribers:
                    out.append(f"{self.cmd_subs[i].topic_name}: {len(ready)}/{self.min_subscribers} controllers "
                               "(nodes publishing it and subscribing this robot's sensor topics)")
            for p, n in pubs:
                matched, shown = p.get_subscription_count(), len(subscribers[p.topic_name])
                if matched < n:
                    out.append(p.topic_name)
                elif matched < shown and not self._unmatched_readers.expired(p.topic_name, now):
                    out.append(f"{p.topic_name}: {shown - matched} discovered reader(s) not matched yet")
            if len(out) == before:
                self._robots_ready.add(i)
        for p, n in ((self.episode_pub, self.recorders), (self.desc_pub, self.recorders)):
            if p.get_subscription_count() < n:
                out.append(p.topic_name)
        for topic in self._unmatched_readers.newly_expired():
            self.get_logger().warning(f"{topic}: a reader the graph shows has not matched within "
                                      f"{UNMATCHED_GRACE_S:g} s (incompatible QoS?): not waiting for it")
        return out

    # -- callbacks -------------------------------------------------------------------------
    def _cmd_callback(self, index: int) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            try:
                v, w = cdr.decode_twist(data)
            except cdr.CdrError:          # another encoding (e.g. big endian): rclpy decodes it
                msg = deserialize_message(data, self._twist_t)
                v, w = msg.linear.x, msg.angular.z
            status = self.book.on_command(index, v, w, time.monotonic())
            if status == REJECTED:
                self.get_logger().warning(f"{self.names[index]}: non-finite cmd_vel (v={v}, w={w}), robot stopped "
                                          f"({self.book.rejected} such commands so far)", throttle_duration_sec=5.0)
            elif status == CLAMPED:
                self.get_logger().warning(
                    f"{self.names[index]}: cmd_vel v={v:g} m/s, w={w:g} rad/s outside the limits "
                    f"(v in [0, {V_MAX:g}], |w| <= {OMEGA_MAX:g}): clamped ({self.book.clamped} "
                    f"clamped commands so far)", throttle_duration_sec=5.0)
            if self.mode == "lockstep" and self.started:
                self._try_advance()
        return callback

    def _wait_log_due(self, now: float) -> bool:
        if now - self._last_wait_log < WAIT_LOG_PERIOD:
            return False
        self._last_wait_log = now
        return True

    def _on_watchdog(self) -> None:
        if self.done.done():
            return
        now = time.monotonic()
        if self.paused:
            if self._wait_log_due(now):
                self.get_logger().info("paused: call the ~/pause service with data false to run "
                                       "(the launcher does so after discovery)")
            return
        if self.mode != "lockstep":
            return
        if not self.started:
            missing = self.unmatched()
            if not missing:
                self.started = True
                self._try_advance()
            elif self._wait_log_due(now):
                shown = ", ".join(missing[:6]) + (f", ... ({len(missing)} in all)" if len(missing) > 6 else "")
                self.get_logger().info(
                    f"lockstep: waiting {now - self._created:.0f} s for matched endpoints before the first step: "
                    f"{shown}. Start a policy node per robot (bash scripts/run_policy.sh <i> ...); for outside "
                    "clients that do not answer every observation use -p mode:=realtime, or -p "
                    "min_subscribers:=0 to step without waiting for robots")
            return
        for i, late in self.book.returns():
            if late:       # only slow: it answered what it owed; the wait was too short
                self.wait_timeout.late_answer(now - self.book.absent_since[i] + self.wait_timeout.timeout)
            self.get_logger().info(
                f"{self.names[i]} answers again ({'it was late' if late else 'from the current observation on'}): "
                f"waiting for it from now on; wait timeout {self.wait_timeout.timeout:.2f} s")
            self._all_absent_logged = False
        if self.book.all_absent():
            # Nobody to wait for: keep stepping (zero commands) at the control period.
            if not self._all_absent_logged:
                self.get_logger().warning("every robot is absent: stepping them with zero commands, one step "
                                          "per control period, until one answers again")
                self._all_absent_logged = True
            if now - self.book.publish_time >= self.cfg.control_period:
                self._try_advance()
            return
        # The first answers may take longer: a policy node answers only once its own writers are
        # matched and the arena description has arrived, which under load can take seconds.
        timeout = self.wait_timeout.timeout
        if self.published <= 1:
            timeout = max(timeout, FIRST_ANSWER_TIMEOUT)
        waited = now - self.book.publish_time
        late = self.book.expire(now, timeout)
        if late:
            self.get_logger().warning(
                f"no command within {timeout:.2f} s from {[self.names[i] for i in late]}: "
                "stopping them and no longer waiting for them")
            self._try_advance()
        elif waited >= WAIT_LOG_PERIOD and self._wait_log_due(now):
            self.get_logger().info(
                f"waiting {waited:.0f} s for the answers of {[self.names[i] for i in self.book.missing()]} to "
                f"observation {self.published - 1}; they are marked absent after {timeout:.1f} s")

    def _on_tick(self) -> None:
        if self.done.done() or self.paused:
            return
        now = time.monotonic()
        until_next = self._rt_timer.time_until_next_call()
        self.ticks.tick(now, (until_next or 0) * 1e-9)
        self.started = True
        v, w = self.book.realtime_commands(now)
        self.stale_robot_ticks += int(self.book.stale(now).sum())
        stopped, resumed = self.book.stale_changes(now)
        if stopped:
            self.get_logger().warning(
                f"no cmd_vel for more than cmd_timeout={self.book.cmd_timeout:g} s from "
                f"{[self.names[i] for i in stopped]}: stopped until the next command")
        if resumed:
            self.get_logger().info(f"cmd_vel again from {[self.names[i] for i in resumed]}: driving")
        self._advance(v, w)
        self.ticks.work.add(time.monotonic() - now)

    def _on_reset(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        self.pending_reset = True
        resp.success = True
        resp.message = f"episode {self.episode} ends; the next step starts episode {self.episode + 1}"
        return resp

    def _on_pause(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        self.paused = bool(req.data)
        resp.success = True
        resp.message = "paused" if self.paused else "running"
        if not self.paused and self.mode == "lockstep" and self.started:
            self._try_advance()
        return resp

    # -- stepping --------------------------------------------------------------------------
    def _try_advance(self) -> None:
        if self.paused or self.done.done() or not self.book.complete():
            return
        latency = self.book.answer_latency(time.monotonic())
        if latency is not None:
            self.wait_timeout.add(latency)
            if self.wait_timeout.changed_a_lot():
                self.get_logger().info(
                    f"lockstep wait timeout now {self.wait_timeout.timeout:.2f} s "
                    f"({self.wait_timeout.factor:g} x the p{100 * self.wait_timeout.quantile:g} answer latency, "
                    f"within {self.wait_timeout.floor:g}..{self.wait_timeout.ceiling:g} s)")
        v, w = self.book.lockstep_commands()
        self._advance(v, w)

    def _advance(self, v: np.ndarray, w: np.ndarray) -> None:
        """Begin an episode or step the world, then publish the new observation."""
        t0 = time.perf_counter()
        if self.pending_reset or self.world.step_count >= self.cfg.episode_steps:
            if self.max_episodes and self.episode + 1 >= self.max_episodes:
                self.wait_for_acks()     # let every reader have the last step before exit
                self.get_logger().info(f"{self.max_episodes} episode(s) done")
                self.done.set_result(True)
                return
            self._begin_episode()
        else:
            self.world.step(v[None, :], w[None, :])
        self._publish_step()
        self.step_times.add(time.perf_counter() - t0)

    def _begin_episode(self) -> None:
        self.pending_reset = False
        self.episode += 1
        if self.episode > 0:
            # Simulated time skips one period at an episode start: consecutive stamps mean
            # consecutive steps of one episode, so a subscriber sees the boundary in-band.
            self._stamp_index += 1
        if self.episode > 0:          # the world starts with episode 0 laid out
            self.world.reset()
        if self.fixed_boxes is not None:
            self._apply_fixed_boxes(self.fixed_boxes)
        self._odom_origin = self.world.poses[0].copy()
        self._prev_pose = self._odom_origin.copy()
        self.episode_pub.publish(rc.episode_message(self.episode))
        self._publish_description()
        self._last_marker = -math.inf

    def _publish_description(self) -> None:
        """Latch the current episode's description, unless exactly that one is latched already."""
        msg = rc.description_message(self.description())
        if msg.data != self._desc_json:
            self._desc_json = msg.data
            self.desc_pub.publish(msg)

    def _apply_fixed_boxes(self, boxes: np.ndarray) -> None:
        """Replace the random box layout of the episode by the `boxes` parameter."""
        setter = getattr(self.world, "set_boxes", None)
        if setter is not None:
            setter(0, boxes)
            return
        # SwarmWorld has no public setter yet: set the layout and re-sense the reset state.
        self.world.boxes[0] = boxes
        self.world.physics.set_boxes(0, boxes)
        self.world._sense(np.ones(1, dtype=bool))

    def description(self) -> dict[str, Any]:
        """The /arena/description of the current episode (published before its first step).

        It carries the stamp of the episode's first step, so bag readers can split episodes
        by stamp whatever order DDS delivered the messages in."""
        boxes = self.world.boxes[0].tolist() if self.cfg.task_spec.uses_boxes else []
        return rc.build_description(
            task=self.cfg.task, robots=self.names, boxes=boxes, goal_center=self.cfg.goal_center,
            goal_radius=self.cfg.goal_radius, seed=self.seed, episode=max(self.episode, 0),
            control_period=self.cfg.control_period, episode_steps=self.cfg.episode_steps,
            arena_size=self.cfg.arena_size,
            light=rc.light_description(self.cfg, preset=self.cfg.described_light_preset),
            mode=self.mode, sim_config=self.cfg.to_dict(),
            **{rc.EPISODE_START_STAMP_KEY: self._stamp_index * self.period_ns})

    def _publish_step(self) -> None:
        t_ns = self._stamp_index * self.period_ns
        self._stamp_index += 1
        # Every message of the step starts with the CDR header and the same stamp; /clock is
        # exactly that (builtin_interfaces/Time).
        pre = cdr.stamp_prefix(t_ns)
        self._clock_out(pre)
        poses = self.world.poses[0]
        raw = self.world.raw_light[0].tolist()
        flags = self.world.flags[0].tolist()
        carrying = self.world.carrying[0].tolist() if self.has_carrying else None
        dt = self.cfg.control_period
        delta = (poses - self._prev_pose).tolist()
        origins = self._odom_origin.tolist()
        pose_pre = pre + self._pose_tail
        ranges = self.proximity_ranges().tolist() if self.proximity else None
        tf: list[cdr.Transform] = []
        for i, (x, y, yaw) in enumerate(poses.tolist()):
            self._flag_out[i](cdr.BOOL_TRUE if flags[i] else cdr.BOOL_FALSE)
            self._pose_out[i](pose_pre + _F64X7.pack(x, y, 0.0, *yaw_to_quaternion(yaw)))
            ox, oy, oa = origins[i]
            c, s = math.cos(oa), math.sin(oa)
            dx, dy = x - ox, y - oy
            d = delta[i]
            v = (d[0] * math.cos(yaw) + d[1] * math.sin(yaw)) / dt
            odom_pose = (c * dx + s * dy, -s * dx + c * dy, 0.0, *yaw_to_quaternion(_wrap_angle(yaw - oa)))
            if self.tf:
                tf.append((t_ns, *self._tf_frames[i], odom_pose))
            self._odom_out[i](
                pre + self._odom_tails[i]
                + _F64X7.pack(*odom_pose)
                + _ZERO_COV + _F64X6.pack(v, 0.0, 0.0, 0.0, 0.0, _wrap_angle(d[2]) / dt) + _ZERO_COV)
            if ranges is not None:
                for value, tail, out in zip(ranges[i], self._ps_tails[i], self._ps_out[i]):
                    out(pre + tail + _F32X2.pack(value, 0.0))
            for value, tail, out in zip(raw[i], self._ls_tails[i], self._ls_out[i]):
                out(pre + tail + _F64X2.pack(value, 0.0))
            if carrying is not None:     # last: it completes the robot's step (policy_node.observation)
                self._carrying_out[i](cdr.BOOL_TRUE if carrying[i] else cdr.BOOL_FALSE)
        if self.tf:
            self._tf_out(cdr.encode_tf_message(tf))
        self._prev_pose = poses.copy()
        self.published += 1
        now = time.monotonic()
        self.book.on_published(now)
        if self._first_publish is None:
            self._first_publish = now
            self._first_cpu = time.process_time()
        self._last_publish = now
        self._last_cpu = time.process_time()
        if now - self._last_marker >= self.marker_period:
            self._last_marker = now
            self.arena_pub.publish(self.markers(rc.ns_to_stamp(t_ns)))

    def proximity_ranges(self) -> np.ndarray:
        """(N, 8) ranges of every robot's proximity sensors in the current state (m)."""
        return proximity_ranges(self.world.poses[0], self.world.boxes[0], ~self.world.box_collected[0],
                                self.cfg.arena_size, self.cfg.box_size)

    def publishers(self) -> list[Any]:
        """Every publisher of this node."""
        out = [self.clock_pub, self.arena_pub, self.desc_pub, self.episode_pub]
        out += [self.tf_pub, self.tf_static_pub] if self.tf else []
        for i in range(self.cfg.num_robots):
            out += self.ls_pubs[i] + [self.odom_pubs[i], self.pose_pubs[i], self.flag_pubs[i]]
            out += [self.carrying_pubs[i]] if self.has_carrying else []
            out += self.ps_pubs[i] if self.proximity else []
        return out

    def wait_for_acks(self, timeout: float = 10.0) -> bool:
        """Block until every reader acknowledged everything published (reliable QoS), at most
        `timeout` s in all: used before exit, so a lagging recorder still gets every step.

        Under load a reader can miss a sample; it is repaired only at the writer's next
        heartbeat (seconds), and the reader holds later samples until then. Exiting earlier
        would lose all of them.
        """
        end = time.monotonic() + timeout
        for pub in self.publishers():
            left = end - time.monotonic()
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(f"{pub.topic_name}: not every reader acknowledged within "
                                          f"{timeout:.0f} s; it may miss the last messages")
                return False
        return True

    def markers(self, stamp: Any) -> Any:
        """The /arena MarkerArray of the current state."""
        task = self.cfg.task_spec
        boxes = self.world.boxes[0] if task.uses_boxes else np.zeros((0, 2))
        lit = ~self.world.box_collected[0] if task.uses_boxes else np.zeros(0, dtype=bool)
        return arena_markers(rc.ARENA_FRAME, stamp, self.cfg.arena_size, boxes, lit, self.cfg.box_size,
                             self.cfg.goal_center if task.uses_goal else None, self.cfg.goal_radius,
                             self.world.poses[0], self.names, ROBOT_RADIUS)

    # -- statistics ------------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        """Timing and protocol statistics of this run (what the graph benchmarks read)."""
        steps = self.step_times
        wall = 0.0 if self._first_publish is None else self._last_publish - self._first_publish
        out: dict[str, Any] = {"mode": self.mode, "num_robots": self.cfg.num_robots,
                               "observations": self.published, "episodes": self.episode + 1,
                               "command_timeouts": self.book.timeouts,
                               "rejected_commands": self.book.rejected,
                               "clamped_commands": self.book.clamped,
                               "wall_s": wall,
                               "cpu_s": self._last_cpu - self._first_cpu,
                               "observations_per_s": (self.published - 1) / wall if wall > 0 else 0.0,
                               "advance_p50_ms": steps.percentile(50) * 1e3,
                               "advance_p99_ms": steps.percentile(99) * 1e3}
        if self.mode == "lockstep":
            out.update(self.wait_timeout.quantiles())
            out["wait_timeout_s"] = self.wait_timeout.timeout
        if self.mode == "realtime":
            out.update(self.ticks.summary())
            out["stale_command_robot_ticks"] = self.stale_robot_ticks
        return out

    def write_stats(self) -> None:
        if self.stats_path:
            path = Path(self.stats_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(self.stats(), indent=2))


def main(args: list[str] | None = None) -> int:
    """Entry point: ``sim_node [--executor events|single] --ros-args -p name:=value ...``."""
    return run_node("sim_node", SimNode, args, done=lambda node: node.done.done(),
                    on_exit=lambda node: node.write_stats())


if __name__ == "__main__":
    sys.exit(main())
