"""recorder_node: records contract topics as raw serialized messages into a rosbag2 MCAP bag.

Subscribes with ``raw=True`` (no deserialisation) and QoS matched to the topic contract
(transient-local for the description and /arena, so a late start still gets them), and
writes every message with its receive time as log time (simulated time under
``use_sim_time``). Each topic's channel records the QoS its publishers actually offer, as
``ros2 bag record`` does. Recording starts and stops over ``~/start`` and ``~/stop``
(std_srvs/Trigger), or at launch with ``autostart``. An existing output path is never
overwritten. The bag is flushed every ``flush_interval`` seconds, so a SIGKILL loses at most
about that much data; see docs/bags.md for reading or repairing such a bag.

    recorder_node --ros-args -p output_path:=/tmp/demo_bag -p num_robots:=5 -p autostart:=true
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import rclpy
import rclpy.executors
import rclpy.experimental
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from epuck_sim import ros_contract as rc
from epuck_sim.ros_params import describe
from irl_trainer.bags import BagError, BagWriter

EXECUTORS = {"events": rclpy.experimental.EventsExecutor,
             "single": rclpy.executors.SingleThreadedExecutor}

# Receive-queue depth of the recorder's own subscriptions: deep enough to ride out a
# burst while a chunk is compressed (publishers' depths are in the contract).
RECORD_DEPTH = 1000


def subscription_qos(topic: str) -> QoSProfile:
    """QoS the recorder requests: the contract's reliability/durability, a deep queue."""
    try:
        offered = rc.topic_qos(topic)
    except rc.ContractError:
        offered = rc.SENSOR_QOS
    depth = 1 if offered.durability == DurabilityPolicy.TRANSIENT_LOCAL else RECORD_DEPTH
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=offered.durability)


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
        self.declare_parameter("autostart", False, settable(
            "start recording to output_path at launch"))
        self.declare_parameter("flush_interval", 0.5, settable(
            "seconds between flushes: the most data a SIGKILL can lose", float_range=(0.05, 10.0)))
        self.declare_parameter("metadata_interval", 2.0, settable(
            "seconds between metadata.yaml refreshes (counts after a SIGKILL lag by at most this "
            "much; the topic list is always current)", float_range=(0.1, 60.0)))
        self.declare_parameter("executor", "events", describe(
            "events (rclpy EventsExecutor, default) or single (SingleThreadedExecutor); "
            "read once by main()"))
        self.add_on_set_parameters_callback(self._check_parameters)
        executor = self.get_parameter("executor").value
        if executor not in EXECUTORS:
            raise ValueError(f"parameter executor must be one of {sorted(EXECUTORS)}, "
                             f"got {executor!r}")
        self._writer: BagWriter | None = None
        self._subs: list = []
        self._pending: dict[str, str] = {}   # topic -> type, no channel registered yet
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.create_service(Trigger, "~/start", self._on_start)
        self.create_service(Trigger, "~/stop", self._on_stop)
        period = float(self.get_parameter("flush_interval").value)
        self.create_timer(period / 2.0, self._on_timer)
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

    def topic_list(self) -> dict[str, str]:
        """{topic: type} that a recording subscribes to, from the parameters."""
        robots = [r for r in self.get_parameter("robots").value if r]
        if not robots:
            robots = rc.robot_names(int(self.get_parameter("num_robots").value),
                                    str(self.get_parameter("robot_prefix").value))
        topics = [t for t in self.get_parameter("topics").value if t]
        if not topics:
            return rc.recorded_topics(robots)
        out = {}
        for t in topics:
            out[t] = rc.topic_type(t)   # ContractError names a topic outside the contract
        return out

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
        self._pending = dict(topics)
        for topic, type_name in topics.items():
            sub = self.create_subscription(
                rc.message_class(type_name), topic, self._message_callback(topic),
                subscription_qos(topic), raw=True)
            self._subs.append(sub)
        self.get_logger().info(f"recording {len(topics)} topics to {path}")
        return True, f"recording {len(topics)} topics to {path}"

    def stop(self) -> tuple[bool, str]:
        """Unsubscribe and close the bag; (ok, message)."""
        if self._writer is None:
            return False, "not recording"
        for sub in self._subs:
            self.destroy_subscription(sub)
        self._subs = []
        writer, self._writer = self._writer, None
        for topic, type_name in self._pending.items():   # topics that never had a message
            writer.add_topic(topic, type_name, rc.topic_qos(topic) if rc.parse_robot_topic(topic)
                             or topic in rc.GLOBAL_TYPES else None)
        self._pending = {}
        writer.close()
        text = f"wrote {writer.message_count} messages to {writer.path}"
        if self.context.ok():
            self.get_logger().info(text)
        return True, text

    def _offered_qos(self, topic: str) -> list:
        """QoS profiles the topic's publishers offer now (contract QoS if none is visible)."""
        infos = self.get_publishers_info_by_topic(topic)
        profiles = [i.qos_profile for i in infos if i.node_name != self.get_name()]
        if profiles:
            return profiles
        return [rc.topic_qos(topic)]

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds if self._use_sim_time else time.time_ns()

    def _on_message(self, topic: str, data: bytes) -> None:
        writer = self._writer
        if writer is None:
            return
        t = self._now_ns()
        if topic in self._pending:
            writer.add_topic(topic, self._pending.pop(topic), self._offered_qos(topic))
        writer.write(topic, data, t)

    def _message_callback(self, topic: str) -> Any:
        """The subscription callback of one topic: _on_message with one call level less (it
        runs ~65 times per lockstep step with 5 robots)."""
        if self._use_sim_time:
            return lambda data: self._on_message(topic, data)
        time_ns = time.time_ns

        def callback(data: bytes) -> None:
            writer = self._writer
            if writer is None:
                return
            if topic in self._pending:
                writer.add_topic(topic, self._pending.pop(topic), self._offered_qos(topic))
            writer.write(topic, data, time_ns())
        return callback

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


def main(args: list[str] | None = None) -> None:
    """Run the recorder (EventsExecutor by default: ~1.5x the loss-free rate, ~2x less CPU).

    ``EventsExecutor.spin()`` (rclpy 7.1.6) ignores SIGINT/SIGTERM and busy-waits once the
    context is shut down, so the node is spun with ``spin_once`` until rclpy is no longer ok.
    """
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = RecorderNode()
        executor = EXECUTORS[node.get_parameter("executor").value]()
        executor.add_node(node)
        context = rclpy.get_default_context()       # rclpy.ok() looks it up on every call
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RuntimeError, ValueError, rc.ContractError) as exc:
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
