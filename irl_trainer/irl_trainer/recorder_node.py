"""recorder_node: records contract topics as raw serialized messages into a rosbag2 MCAP bag.

Subscribes with ``raw=True`` (no deserialisation) and QoS matched to the topic contract
(transient-local for the description and /arena, so a late start still gets them), and
writes every message with its receive time as log time (simulated time under
``use_sim_time``). Each topic's channel records the QoS its publishers actually offer, as
``ros2 bag record`` does. Recording starts and stops over ``~/start`` and ``~/stop``
(std_srvs/Trigger), or at launch with ``autostart``. An existing output path is never
overwritten. The bag is flushed every ``flush_interval`` seconds, so a SIGKILL loses at most
about that much data; see docs/bags.md for reading or repairing such a bag.

Every topic of the contract is subscribed as soon as recording starts, with the contract's QoS
(a restarted recorder records again as soon as the publishers match it, without waiting to
discover them first); once a topic's publishers are discovered, a subscription their offers
cannot match is made again with the QoS rosbag2 would pick from them (best effort if any
publisher is best effort, transient-local only if all are), with a log line. The recorder counts what it got against what was published
(:mod:`irl_trainer.bags.completeness`), logs losses while recording (at most every
``loss_log_interval``) and restarts (stamps going back) once, publishes the counts on
``~/completeness`` and writes the summary into the bag at close (custom_data
``completeness``). On SIGINT/SIGTERM it first drains what DDS already delivered.

A recorder that replaces a dead one (the launcher's respawn sets ``previous_bag``) reads the
newest step stamp of that bag's last complete chunk, logs the hole between it and the oldest
stamp it records itself ("N steps (X s of stamps) are in neither bag") and writes it into its
bag (custom_data ``resumed``, JSON of :func:`irl_trainer.bags.stamp_edges.recording_gap`).
Every recording logs when its first stamped message came.

Topics some tasks publish and others do not (``carrying``, for tasks that observe it): with
the ``task`` parameter set they are recorded (and counted) exactly when that task has them;
with it empty, each robot's is recorded if a publisher of it appears, and a bag whose graph
never published it has no such topic, as before the topic existed.

    recorder_node --ros-args -p output_path:=/tmp/demo_bag -p num_robots:=5 -p autostart:=true
"""
from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
import rclpy.executors
import rclpy.experimental
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String
from std_srvs.srv import Trigger

from epuck_sim import cdr
from epuck_sim import ros_contract as rc
from epuck_sim.constants import CONTROL_PERIOD
from epuck_sim.ros_params import describe, refuse_unknown_parameters
from epuck_sim.tasks import check_task, task_names
from irl_trainer.bags import BagError, BagWriter
from irl_trainer.bags import completeness as cm
from irl_trainer.bags import stamp_edges
from irl_trainer.bags.stamp_edges import RESUMED_KEY, header_stamp_ns

EXECUTORS = {"events": rclpy.experimental.EventsExecutor,
             "single": rclpy.executors.SingleThreadedExecutor}

# Receive-queue depth of the recorder's own subscriptions. Reliable keep-last drops the oldest
# sample silently once the queue is full, so it must hold everything DDS delivers while the
# executor is busy elsewhere (a chunk compressed, a metadata refresh, a CPU starved by other
# processes): 5000 samples (Fast DDS caps keep-last at that by default) is > 15 s per topic
# at the lockstep rate. Depth does not affect
# QoS matching, and Fast DDS allocates the queue as it fills.
RECORD_DEPTH = 5000
# Latched topics (description, /arena) and the completeness topic.
COMPLETENESS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Steps older than this (stamp time) behind the newest are settled at each loss check, which
# bounds the counting's memory even for a clock off the period grid (on the grid it is a few
# integers per robot and topic anyway: completeness.CompletenessTracker).
SETTLE_HORIZON_NS = 300 * 1_000_000_000
# Control period assumed for the hole's step count until a description gives the real one.
DEFAULT_PERIOD_NS = int(round(CONTROL_PERIOD * 1e9))


def adapted_qos(offered: list, depth: int = RECORD_DEPTH) -> QoSProfile:
    """The subscription QoS rosbag2 derives from the publishers' offered profiles.

    Best effort if any publisher offers best effort (a reliable reader would match none of
    them), else reliable; transient-local only if every publisher offers it (a
    transient-local reader matches no volatile writer); keep-last with a deep queue.
    """
    best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                      else ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _matches(reader: QoSProfile, offered: list) -> bool:
    """True if a reader with QoS `reader` matches every offered writer profile (a reliable
    reader matches no best-effort writer, a transient-local one no volatile writer)."""
    for q in offered:
        if reader.reliability == ReliabilityPolicy.RELIABLE and \
                q.reliability == ReliabilityPolicy.BEST_EFFORT:
            return False
        if reader.durability == DurabilityPolicy.TRANSIENT_LOCAL and \
                q.durability == DurabilityPolicy.VOLATILE:
            return False
    return True


def _qos_text(q: QoSProfile) -> str:
    return (f"{'best effort' if q.reliability == ReliabilityPolicy.BEST_EFFORT else 'reliable'}, "
            f"{'transient local' if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else 'volatile'}")


class RecorderNode(Node):
    """Records a topic list into rosbag2 MCAP bags, started and stopped over services."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder_node", **kwargs)
        # Every parameter but the executor may change between recordings (_check_parameters).
        def settable(text: str, **ranges: Any) -> Any:
            return describe(text, read_only=False, **ranges)

        self.declare_parameter("output_path", "", settable(
            "bag directory to create; must not exist yet"))
        self.declare_parameter("num_robots", 5, settable(
            "robots epuck_0..epuck_{n-1} whose topics are recorded (if robots is empty)",
            int_range=(1, 1000)))
        self.declare_parameter("robot_prefix", rc.ROBOT_PREFIX, settable(
            "namespace prefix of the robots: <prefix>_<i>"))
        self.declare_parameter("robots", [""], settable(
            "explicit robot names (overrides num_robots when non-empty)"))
        self.declare_parameter("topics", [""], settable(
            "topics to record (default: every robot topic, /arena, /arena/description, "
            "/arena/episode)"))
        self.declare_parameter("task", "", settable(
            "task of the recorded graph: records the sensor topics only it publishes (carrying for "
            "foraging); empty: record them if a publisher appears (ignored when topics is set)"))
        self.declare_parameter("proximity", False, settable(
            "also record every robot's proximity sensors ps0..ps7 (sensor_msgs/Range; opt-in: the IRL "
            "pipeline does not read them; ignored when topics is set)"))
        self.declare_parameter("autostart", False, settable(
            "start recording to output_path at launch"))
        self.declare_parameter("flush_interval", 0.5, settable(
            "seconds between flushes: the most data a SIGKILL can lose", float_range=(0.05, 10.0)))
        self.declare_parameter("metadata_interval", 2.0, settable(
            "seconds between metadata.yaml refreshes (counts after a SIGKILL lag by at most this "
            "much; the topic list is always current)", float_range=(0.1, 60.0)))
        self.declare_parameter("queue_depth", RECORD_DEPTH, settable(
            "receive queue (keep-last depth) of each subscription; a full queue drops the oldest "
            "message, which the completeness summary counts", int_range=(1, 1_000_000)))
        self.declare_parameter("loss_log_interval", 2.0, settable(
            "seconds between loss checks while recording (a warning when messages were lost "
            "since the last one; the counts are published on ~/completeness)",
            float_range=(0.1, 600.0)))
        self.declare_parameter("drain_quiet", 0.5, settable(
            "on SIGINT/SIGTERM keep recording until no message came for this long (s)",
            float_range=(0.0, 60.0)))
        self.declare_parameter("drain_timeout", 10.0, settable(
            "on SIGINT/SIGTERM drain for at most this long (s)", float_range=(0.0, 600.0)))
        self.declare_parameter("previous_bag", "", settable(
            "bag of the recorder this one replaces (the launcher sets it on a respawn): the hole "
            "between its newest stamp and this recording's oldest is logged and written into the "
            "bag (custom_data resumed)"))
        self.declare_parameter("executor", "events", describe(
            "events (rclpy EventsExecutor, default) or single (SingleThreadedExecutor); "
            "read once by main()"))
        refuse_unknown_parameters(self)
        self.add_on_set_parameters_callback(self._check_parameters)
        executor = self.get_parameter("executor").value
        if executor not in EXECUTORS:
            raise ValueError(f"parameter executor must be one of {sorted(EXECUTORS)}, "
                             f"got {executor!r}")
        self._writer: BagWriter | None = None
        self._subs: dict[str, Any] = {}      # topic -> subscription
        self._sub_qos: dict[str, QoSProfile] = {}
        self._offered: dict[str, list] = {}  # topic -> offered profiles when subscribed
        self._unsubscribed: dict[str, str] = {}   # optional topic -> type, no publisher seen yet
        self._provisional: dict[str, str] = {}    # topic -> type, subscribed with the contract QoS
        self._pending: dict[str, str] = {}   # topic -> type, no channel registered yet
        self._optional: set[str] = set()     # recorded only if a publisher appears
        self._tracker: cm.CompletenessTracker | None = None
        self._warned_qos: set[str] = set()
        self._last_lost: dict[str, int] = {}
        self._last_message = time.monotonic()
        self.last_summary: dict[str, Any] | None = None
        self._previous: tuple[str, int] | None = None    # previous bag, its newest stamp
        self._oldest_stamp: int | None = None
        self._started_at = time.monotonic()
        self._first_logged = False
        self.resumed: dict[str, Any] | None = None      # the hole after previous_bag
        self._callback_errors = 0
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_service(Trigger, "~/stop", self._on_stop)
        self._completeness_pub = self.create_publisher(String, "~/completeness", COMPLETENESS_QOS)
        period = float(self.get_parameter("flush_interval").value)
        self.create_timer(period / 2.0, self._on_timer)
        self.create_timer(0.2, self._subscribe_discovered)
        self._loss_timer = self.create_timer(
            float(self.get_parameter("loss_log_interval").value), self._check_loss)
        if self.get_parameter("autostart").value:
            ok, text = self.start()
            if not ok:
                raise RuntimeError(text)

    # ------------------------------------------------------------------ parameters

    def _check_parameters(self, params: list) -> SetParametersResult:
        for p in params:
            try:
                if p.name == "robot_prefix":
                    rc.validate_robot_name(f"{p.value}_0")
                elif p.name == "robots":
                    for name in p.value:
                        if name:
                            rc.validate_robot_name(name)
                elif p.name == "task":
                    if p.value and p.value not in task_names():
                        raise ValueError(f"task must be empty or one of {task_names()}, got {p.value!r}")
                elif p.name == "topics":
                    bad = [t for t in p.value if t and not t.startswith("/")]
                    if bad:
                        raise ValueError(f"topics must be absolute names, got {bad}")
                elif p.name == "output_path" and self._writer is not None:
                    raise ValueError("output_path cannot change while recording")
                elif p.name == "flush_interval" and self._writer is not None:
                    raise ValueError("flush_interval cannot change while recording")
            except (ValueError, rc.ContractError) as exc:
                return SetParametersResult(successful=False, reason=f"{p.name}: {exc}")
        return SetParametersResult(successful=True)

    def robot_list(self) -> list[str]:
        """The recorded robots: the ``robots`` parameter, else num_robots names with robot_prefix."""
        robots = [r for r in self.get_parameter("robots").value if r]
        if robots:
            return robots
        return rc.robot_names(int(self.get_parameter("num_robots").value),
                              str(self.get_parameter("robot_prefix").value))

    def topic_list(self) -> dict[str, str]:
        """{topic: type} that a recording subscribes to, from the parameters."""
        robots = self.robot_list()
        topics = [t for t in self.get_parameter("topics").value if t]
        if not topics:
            task = str(self.get_parameter("task").value) or None
            return rc.recorded_topics(robots, proximity=bool(self.get_parameter("proximity").value),
                                      task=check_task(task) if task else None)
        out = {}
        for t in topics:
            out[t] = rc.topic_type(t)   # ContractError names a topic outside the contract
        return out

    def optional_topics(self) -> dict[str, str]:
        """{topic: type} recorded only once a publisher appears: every robot's task-only
        sensor topics (carrying) when neither task nor topics is set."""
        if self.get_parameter("task").value or any(self.get_parameter("topics").value):
            return {}
        return {rc.robot_topic(r, k): rc.KIND_TYPES[k] for r in self.robot_list()
                for k in rc.TASK_SENSOR_KINDS}

    # ------------------------------------------------------------------ recording

    @property
    def recording(self) -> bool:
        """True while a bag is open."""
        return self._writer is not None

    def start(self) -> tuple[bool, str]:
        """Open the bag and subscribe; (ok, message)."""
        if self._writer is not None:
            return False, f"already recording to {self._writer.path}"
        path = str(self.get_parameter("output_path").value)
        if not path:
            return False, "parameter output_path is empty"
        try:
            topics = self.topic_list()
        except rc.ContractError as exc:
            return False, f"parameter topics: {exc}"
        try:
            self._writer = BagWriter(
                Path(path), flush_interval=float(self.get_parameter("flush_interval").value),
                metadata_interval=float(self.get_parameter("metadata_interval").value),
                custom_data={"recorder": "irl_trainer/recorder_node",
                             "software": ",".join(f"{k}={v}" for k, v in
                                                  rc.software_versions().items())})
        except (BagError, OSError, ValueError) as exc:
            return False, str(exc)
        optional = self.optional_topics()
        self._optional = set(optional)
        self._pending = dict(topics) | optional
        self._unsubscribed = dict(optional)
        self._offered, self._sub_qos = {}, {}
        self._tracker = cm.CompletenessTracker(topics)
        depth = int(self.get_parameter("queue_depth").value)
        for topic, type_name in topics.items():      # subscribed now: no wait for discovery
            self._subscribe(topic, type_name, adapted_qos([rc.topic_qos(topic)], depth))
        self._provisional = dict(topics)
        self.destroy_timer(self._loss_timer)          # loss_log_interval may have changed
        self._loss_timer = self.create_timer(
            float(self.get_parameter("loss_log_interval").value), self._check_loss)
        self._last_lost = {}
        self._warned_qos = set()
        self._last_message = self._started_at = time.monotonic()
        self._oldest_stamp, self._first_logged, self.resumed = None, False, None
        self._previous = self._read_previous_bag()
        self._subscribe_discovered()
        waiting = len(self._unsubscribed)
        text = (f"recording {len(topics)} topics to {path}"
                + (f" ({waiting} optional ones subscribed once they have a publisher)" if waiting else ""))
        self.get_logger().info(text)
        return True, text

    def stop(self) -> tuple[bool, str]:
        """Unsubscribe and close the bag with its completeness summary; (ok, message)."""
        if self._writer is None:
            return False, "not recording"
        for sub in self._subs.values():
            self.destroy_subscription(sub)
        self._subs = {}
        writer, self._writer = self._writer, None
        for topic, type_name in self._pending.items():   # topics that never had a message
            if topic in self._optional and topic in self._unsubscribed:
                continue                                 # never published: not part of this graph
            writer.add_topic(topic, type_name, self._offered.get(topic) or (
                rc.topic_qos(topic) if rc.parse_robot_topic(topic) or topic in rc.GLOBAL_TYPES
                else None))
        self._pending = {}
        self._unsubscribed = {}
        self._provisional = {}
        summary = self._tracker.summary() if self._tracker is not None else None
        resumed = self._measure_gap(log=False)
        self._tracker = None
        extra = {cm.CUSTOM_DATA_KEY: cm.dumps(summary)} if summary else {}
        if resumed is not None:
            extra[RESUMED_KEY] = json.dumps(resumed, sort_keys=True)
        writer.close(custom_data=extra or None)
        text = f"wrote {writer.message_count} messages to {writer.path}"
        if summary is not None:
            text += "; " + cm.describe_loss(summary)
            if summary["restarts"]:
                text += f"; {len(summary['restarts'])} restart(s) of the stamps"
            unanswered = cm.describe_commands(summary)
            if unanswered:
                text += "; " + unanswered
            self.last_summary = summary
            self._publish_completeness(summary, str(writer.path), writer.message_count, final=True)
        if self.context.ok():
            (self.get_logger().info if summary is None or (summary["complete"] and not unanswered)
             else self.get_logger().warning)(text)
        return True, text

    # ------------------------------------------------------------------ subscriptions

    def _publishers_of(self, topic: str) -> list:
        """Endpoint infos of the topic's publishers other than this node."""
        return [i for i in self.get_publishers_info_by_topic(topic)
                if not (i.node_name == self.get_name() and i.node_namespace == self.get_namespace())]

    def _subscribe_discovered(self) -> None:
        """Subscribe the optional topics that have a publisher now, and check the contract-QoS
        subscriptions of the topics whose publishers appeared against what they offer."""
        if self._writer is None or not (self._unsubscribed or self._provisional):
            return
        try:
            self._subscribe_discovered_now()
        except Exception as exc:  # noqa: BLE001 - the EventsExecutor would swallow it
            self.get_logger().error(f"subscribing discovered topics failed: {exc!r}")

    def _subscribe(self, topic: str, type_name: str, qos: QoSProfile) -> None:
        self._sub_qos[topic] = qos
        self._subs[topic] = self.create_subscription(
            rc.message_class(type_name), topic, self._message_callback(topic), qos, raw=True)

    def _subscribe_discovered_now(self) -> None:
        known = {name for name, _types in self.get_topic_names_and_types()}
        depth = int(self.get_parameter("queue_depth").value)
        for topic in [t for t in self._provisional if t in known]:
            offered = [i.qos_profile for i in self._publishers_of(topic)]
            if not offered:
                continue
            type_name = self._provisional.pop(topic)
            self._offered[topic] = offered
            qos, current = adapted_qos(offered, depth), self._sub_qos[topic]
            if _matches(current, offered):
                continue
            self.destroy_subscription(self._subs.pop(topic))
            self._subscribe(topic, type_name, qos)
            if qos.reliability == ReliabilityPolicy.BEST_EFFORT and \
                    current.reliability == ReliabilityPolicy.RELIABLE:
                why = "a publisher offers best effort; recording it best effort (as rosbag2 does)"
            else:
                why = (f"its publishers offer QoS the contract's ({_qos_text(current)}) does not "
                       f"match; recording it {_qos_text(qos)} (as rosbag2 does)")
            self.get_logger().info(f"{topic}: {why}")
        for topic in [t for t in self._unsubscribed if t in known]:
            offered = [i.qos_profile for i in self._publishers_of(topic)]
            if not offered:
                continue
            type_name = self._unsubscribed.pop(topic)
            if self._tracker is not None:
                self._tracker.add_topic(topic)          # part of this graph: count it
            qos = adapted_qos(offered, depth)
            self._offered[topic] = offered
            self._subscribe(topic, type_name, qos)
            if qos.reliability == ReliabilityPolicy.BEST_EFFORT:
                self.get_logger().info(f"{topic}: a publisher offers best effort; recording it "
                                       "best effort (as rosbag2 does)")

    def _offered_qos(self, topic: str) -> list:
        """QoS profiles the topic's publishers offer (contract QoS if none is visible)."""
        profiles = [i.qos_profile for i in self._publishers_of(topic)] or self._offered.get(topic)
        if profiles:
            return profiles
        return [rc.topic_qos(topic)]

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds if self._use_sim_time else time.time_ns()

    def _message_callback(self, topic: str) -> Any:
        """The subscription callback of one topic (it runs ~65 times per lockstep step with 5
        robots): write the message and count it with its header stamp.

        The message info (DDS publication sequence numbers, which would reveal losses on
        stamp-less topics too) is not used: with raw messages, rclpy 7.1.6 fails in
        ``spin_once`` with ``SystemError: null argument to internal routine`` on both executors
        when a callback takes it."""
        clock = self._now_ns if self._use_sim_time else time.time_ns
        stamped = self._tracker is not None and self._tracker.is_stamped(topic)
        is_description = topic == rc.DESCRIPTION_TOPIC

        def callback(data: bytes) -> None:
            try:
                record(data)
            except Exception as exc:  # noqa: BLE001 - the EventsExecutor would swallow it
                self._callback_errors += 1
                if self._callback_errors <= 5 or self._callback_errors % 1000 == 0:
                    self.get_logger().error(f"{topic}: recording a message failed "
                                            f"({self._callback_errors} so far): {exc!r}")

        def record(data: bytes) -> None:
            writer = self._writer
            if writer is None:
                return
            t = clock()
            self._last_message = time.monotonic()
            if topic in self._pending:
                writer.add_topic(topic, self._pending.pop(topic), self._offered_qos(topic))
            writer.write(topic, data, t)
            stamp = header_stamp_ns(data) if stamped else None
            if stamp is not None and (self._oldest_stamp is None or stamp < self._oldest_stamp):
                self._oldest_stamp = stamp
                if not self._first_logged:
                    self._first_logged = True
                    self.get_logger().info(
                        f"first stamped message {time.monotonic() - self._started_at:.2f} s after "
                        f"recording started ({topic}, stamp {stamp / 1e9:.3f} s)")
            restart = self._tracker.on_message(topic, t, stamp)
            if is_description:
                restart = self._on_description(data, t) or restart
            if restart is not None:
                self._log_restart(topic, restart)
        return callback

    def _on_description(self, data: bytes, t: int) -> cm.Restart | None:
        try:
            desc = json.loads(cdr.decode_string(data))
            if not isinstance(desc, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as exc:
            self.get_logger().warning(f"{rc.DESCRIPTION_TOPIC}: unreadable description ({exc}); "
                                      "it is recorded but not used for the completeness counts")
            return None
        return self._tracker.on_description(desc, t)

    def _log_restart(self, topic: str, r: cm.Restart) -> None:
        self.get_logger().warning(
            f"{topic}: stamps went back from {r.stamp_before_ns / 1e9:.3f} s to "
            f"{r.stamp_after_ns / 1e9:.3f} s: the simulator or driver restarted; recording goes "
            "on and the restart is recorded in the bag (custom_data completeness) so readers "
            "split episodes there")

    def _check_loss(self) -> None:
        """Every loss_log_interval: warn about new losses, publish the counts, watch the QoS."""
        try:
            self._check_loss_now()
        except Exception as exc:  # noqa: BLE001 - the EventsExecutor would swallow it
            self.get_logger().error(f"loss check failed: {exc!r}")

    def _check_loss_now(self) -> None:
        writer, tracker = self._writer, self._tracker
        if writer is None or tracker is None:
            return
        for topic, qos in self._sub_qos.items():
            if topic not in self._subs:
                continue
            offered = [i.qos_profile for i in self._publishers_of(topic)]
            if (qos.reliability == ReliabilityPolicy.RELIABLE and topic not in self._warned_qos
                    and any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)):
                self._warned_qos.add(topic)
                self.get_logger().warning(
                    f"{topic}: a best-effort publisher appeared after the recorder subscribed "
                    "reliable; its messages are not recorded (restart the recording to adapt)")
        tracker.compact(SETTLE_HORIZON_NS)
        if self._previous is not None and self.resumed is None:
            self._measure_gap(log=True)
        summary = tracker.summary(final=False)
        lost = cm.lost_by_topic(summary)
        new = {t: n - self._last_lost.get(t, 0) for t, n in lost.items()
               if n > self._last_lost.get(t, 0)}
        self._last_lost = lost
        if new:
            worst = sorted(new.items(), key=lambda kv: (-kv[1], kv[0]))
            self.get_logger().warning(
                f"lost {sum(new.values())} messages since the last check ({sum(lost.values())} in "
                "this recording so far; topics judged up to their newest stamp): " + ", ".join(f"{t} {n}" for t, n in worst[:8])
                + (f", ... ({len(new)} topics)" if len(new) > 8 else ""))
        self.last_summary = summary
        self._publish_completeness(summary, str(writer.path), writer.message_count, final=False)

    def _read_previous_bag(self) -> tuple[str, int] | None:
        """(path, newest step stamp) of the previous_bag parameter's bag, or None (logged)."""
        path = str(self.get_parameter("previous_bag").value)
        if not path:
            return None
        try:
            newest = stamp_edges.newest_stamp(path)
        except (OSError, ValueError) as exc:
            self.get_logger().warning(f"previous_bag {path}: unreadable ({exc}); the hole between "
                                      "it and this recording is not measured")
            return None
        if newest is None:
            self.get_logger().warning(f"previous_bag {path}: no stamped message in a complete chunk; "
                                      "the hole between it and this recording is not measured")
            return None
        return path, newest

    def _measure_gap(self, log: bool) -> dict[str, Any] | None:
        """The hole between previous_bag's newest stamp and this recording's oldest (see
        stamp_edges.recording_gap), kept in self.resumed; logged once when `log`."""
        if self._previous is None or self._oldest_stamp is None:
            return self.resumed
        path, newest = self._previous
        period = (self._tracker.period_ns if self._tracker is not None else None) or DEFAULT_PERIOD_NS
        gap = {"previous_bag": path, **stamp_edges.recording_gap(newest, self._oldest_stamp, period)}
        first_report = self.resumed is None
        self.resumed = gap
        if self._writer is not None:
            self._writer.set_custom_data(RESUMED_KEY, json.dumps(gap, sort_keys=True))
        if log and first_report:
            if gap["stamps_went_back"]:
                self.get_logger().warning(
                    f"this recording starts at stamp {self._oldest_stamp / 1e9:.3f} s, before the "
                    f"newest stamp of {path} ({newest / 1e9:.3f} s): the stamps went back (a "
                    "restarted simulator?), no hole measured")
            else:
                (self.get_logger().warning if gap["missing_steps"] else self.get_logger().info)(
                    f"resumed after {path}: it ends at stamp {newest / 1e9:.3f} s, this recording "
                    f"starts at {self._oldest_stamp / 1e9:.3f} s: {gap['missing_steps']} steps "
                    f"({gap['missing_s']:.3f} s of stamps) are in neither bag")
        return gap

    def _publish_completeness(self, summary: dict[str, Any], path: str, count: int,
                              final: bool) -> None:
        """~/completeness: JSON {output_path, final, message_count, lost, completeness}."""
        if not self.context.ok():
            return
        payload = {"output_path": path, "final": final, "message_count": int(count),
                   "lost": sum(cm.lost_by_topic(summary).values()), "completeness": summary}
        self._completeness_pub.publish(String(data=json.dumps(payload, sort_keys=True)))

    @property
    def idle_for(self) -> float:
        """Seconds since the last recorded message."""
        return time.monotonic() - self._last_message

    def _on_timer(self) -> None:
        if self._writer is not None:
            self._writer.maybe_flush()

    # ------------------------------------------------------------------ services

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.start()
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.stop()
        return response

    def destroy_node(self) -> None:
        """Close an open bag cleanly before the node goes away."""
        if self._writer is not None:
            self.stop()
        super().destroy_node()


def _drain(node: RecorderNode, executor: Any) -> None:
    """Keep recording what DDS already delivered until no message came for ``drain_quiet``
    (at most ``drain_timeout``): a lockstep simulator exits as soon as every reader has
    *acknowledged* its samples, which may still sit unprocessed in the recorder's queues."""
    if not node.recording:
        return
    quiet = float(node.get_parameter("drain_quiet").value)
    end = time.monotonic() + float(node.get_parameter("drain_timeout").value)
    start_count = node._writer.message_count
    t0 = time.monotonic()
    while node.idle_for < quiet and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    if time.monotonic() >= end and node.idle_for < quiet:
        node.get_logger().warning(
            f"still receiving after drain_timeout ({node.get_parameter('drain_timeout').value} s); "
            "closing the bag now")
    if node._writer is not None and node._writer.message_count > start_count:
        node.get_logger().info(f"drained {node._writer.message_count - start_count} queued messages "
                               f"in {time.monotonic() - t0:.2f} s before closing")


def main(args: list[str] | None = None) -> None:
    """Run the recorder (EventsExecutor by default: ~1.5x the loss-free rate, ~2x less CPU).

    ``EventsExecutor.spin()`` (rclpy 7.1.6) ignores SIGINT/SIGTERM and busy-waits once the
    context is shut down, so the node is spun with ``spin_once`` under its own signal flag; on
    a signal it drains the queues, closes the bag and exits 0. A bad parameter is one line on
    stderr and exit code 2.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {"signal": None}

    def on_signal(signum: int, _frame: Any) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    status = 0
    try:
        node = RecorderNode()
        executor = EXECUTORS[node.get_parameter("executor").value]()
        executor.add_node(node)
        context = rclpy.get_default_context()       # rclpy.ok() looks it up on every call
        while context.ok() and stop["signal"] is None:
            executor.spin_once(timeout_sec=0.1)
        if context.ok():
            _drain(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterException, ParameterUninitializedException) as exc:
        print(f"recorder_node: bad parameter: {exc}", file=sys.stderr)
        status = 2
    except (ValueError, rc.ContractError) as exc:        # bad input: a parameter, a topic, a path
        print(f"recorder_node: {exc}", file=sys.stderr)
        status = 2
    except RuntimeError as exc:
        print(f"recorder_node: {exc}", file=sys.stderr)
        status = 1
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if status:
        sys.exit(status)


if __name__ == "__main__":
    main()
