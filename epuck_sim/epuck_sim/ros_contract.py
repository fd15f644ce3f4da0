"""The ROS 2 topic contract of swarm-irl (DESIGN.md section 5, ARCHITECTURE.md "ROS conventions").

One place that names every topic, its message type and its QoS, builds messages from numpy
arrays for one robot and one step, and turns messages back into arrays. The simulator node,
the policy node, the recorder and the bag loader all use it, so a name or a frame id cannot
drift between them. Only rclpy message classes are used here, never a node; the simulator
core does not import this module.
"""
from __future__ import annotations

import importlib
import json
import math
import re
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Illuminance, Range
from std_msgs.msg import Bool, Float32, String, UInt32

from .proximity import PS_FIELD_OF_VIEW, PS_MAX_RANGE, PS_MIN_RANGE
from .provenance import PROJECT_PACKAGES, package_versions
from .quaternion import quaternion_to_yaw, yaw_to_quaternion  # the pose and odometry builders and readers below
from .tasks import get_task, task_names

# --------------------------------------------------------------------------- names

ROBOT_PREFIX = "epuck"
NUM_LIGHT_SENSORS = 8
RAW_MIN = 0.0
RAW_MAX = 4095.0
ARENA_FRAME = "arena"
LIGHT_ENCODING = "epuck_raw"

CLOCK_TOPIC = "/clock"
ARENA_TOPIC = "/arena"
DESCRIPTION_TOPIC = "/arena/description"
EPISODE_TOPIC = "/arena/episode"
DIAGNOSTICS_TOPIC = "/diagnostics"   # ROS's standard diagnostics topic: the policy nodes' counters

# Per-robot topic kinds (the last name segment under /<ns>/).
LIGHT_KINDS: tuple[str, ...] = tuple(f"ls{i}" for i in range(NUM_LIGHT_SENSORS))
SENSOR_KINDS: tuple[str, ...] = LIGHT_KINDS + ("odom", "pose", "task_flag")
# Sensor kinds published only for tasks whose observation has the matching part
# (epuck_sim.tasks.PART_TOPICS): "carrying", std_msgs/Bool, true while the robot carries a box.
# Like task_flag it has no header and the same QoS: it is published once per step, after the
# robot's ls0..ls7, and belongs to that step by publish order (the n-th to the n-th step).
# Graphs and bags of the other tasks have none.
CARRYING_KIND = "carrying"
TASK_SENSOR_KINDS: tuple[str, ...] = (CARRYING_KIND,)
# Stamp-less kinds the simulator publishes exactly once per step (the n-th belongs to the n-th step).
PER_STEP_UNSTAMPED_KINDS: tuple[str, ...] = ("task_flag", CARRYING_KIND)
COMMAND_KINDS: tuple[str, ...] = ("cmd_vel",)
REWARD_KINDS: tuple[str, ...] = ("reward", "irl_reward")
# The infrared proximity sensors, as the real driver publishes them (sensor_msgs/Range). Not
# part of SENSOR_KINDS: nothing the IRL pipeline needs, so recording them is opt-in.
NUM_PROXIMITY_SENSORS = 8
PROXIMITY_KINDS: tuple[str, ...] = tuple(f"ps{i}" for i in range(NUM_PROXIMITY_SENSORS))
ROBOT_KINDS: tuple[str, ...] = (SENSOR_KINDS + TASK_SENSOR_KINDS + PROXIMITY_KINDS + COMMAND_KINDS
                                 + REWARD_KINDS)

# Message type of each topic kind, as "pkg/msg/Type" (the form rosbag2 metadata uses).
KIND_TYPES: dict[str, str] = {
    **{k: "sensor_msgs/msg/Illuminance" for k in LIGHT_KINDS},
    **{k: "sensor_msgs/msg/Range" for k in PROXIMITY_KINDS},
    "odom": "nav_msgs/msg/Odometry",
    "pose": "geometry_msgs/msg/PoseStamped",
    "task_flag": "std_msgs/msg/Bool",
    CARRYING_KIND: "std_msgs/msg/Bool",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "reward": "std_msgs/msg/Float32",
    "irl_reward": "std_msgs/msg/Float32",
}
GLOBAL_TYPES: dict[str, str] = {
    CLOCK_TOPIC: "rosgraph_msgs/msg/Clock",
    ARENA_TOPIC: "visualization_msgs/msg/MarkerArray",
    DESCRIPTION_TOPIC: "std_msgs/msg/String",
    EPISODE_TOPIC: "std_msgs/msg/UInt32",
    DIAGNOSTICS_TOPIC: "diagnostic_msgs/msg/DiagnosticArray",
}

_ROBOT_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_ROBOT_TOPIC_RE = re.compile(r"^/([A-Za-z][A-Za-z0-9_]*)/([A-Za-z0-9_]+)$")


class ContractError(ValueError):
    """Raised when a name, message or description does not follow the topic contract."""


def task_sensor_kinds(task: str | None) -> tuple[str, ...]:
    """The kinds of TASK_SENSOR_KINDS that `task` publishes (its observation has the part);
    () for None (no task known)."""
    if task is None:
        return ()
    topics = get_task(task).topics
    return tuple(k for k in TASK_SENSOR_KINDS if k in topics)


def policy_sensor_kinds(task: str) -> tuple[str, ...]:
    """The per-robot sensor kinds a policy node of `task` subscribes (and the loader needs):
    ls0..ls7 and task_flag always, then the task's other topics (Task.topics: pose, carrying)."""
    return LIGHT_KINDS + ("task_flag",) + tuple(k for k in get_task(task).topics if k != "ls")


def robot_name(index: int, prefix: str = ROBOT_PREFIX) -> str:
    """Name (and namespace without the slash) of robot `index`: ``epuck_3``."""
    if int(index) != index or index < 0:
        raise ContractError(f"robot index must be a non-negative integer, got {index!r}")
    name = f"{prefix}_{int(index)}"
    validate_robot_name(name)
    return name


def robot_names(num_robots: int, prefix: str = ROBOT_PREFIX) -> list[str]:
    """Names of a swarm of `num_robots` robots: ``[epuck_0, ..., epuck_{n-1}]``."""
    if int(num_robots) != num_robots or num_robots < 1:
        raise ContractError(f"num_robots must be a positive integer, got {num_robots!r}")
    return [robot_name(i, prefix) for i in range(int(num_robots))]


def validate_robot_name(name: str) -> str:
    """Check that `name` is usable as a ROS namespace segment; return it."""
    if not isinstance(name, str) or not _ROBOT_NAME_RE.match(name):
        raise ContractError(
            f"robot name {name!r} is not a valid namespace segment (letters, digits, '_', "
            "starting with a letter)")
    return name


def namespace(name: str) -> str:
    """Absolute namespace of a robot: ``/epuck_3``."""
    return "/" + validate_robot_name(name.lstrip("/"))


def robot_topic(name: str, kind: str) -> str:
    """Absolute topic of one kind for one robot: ``/epuck_3/ls0``."""
    if kind not in KIND_TYPES:
        raise ContractError(f"unknown robot topic kind {kind!r}; expected one of {ROBOT_KINDS}")
    return f"{namespace(name)}/{kind}"


def light_frame(name: str, index: int) -> str:
    """Frame id of light sensor `index` of a robot: ``epuck_3/ls5``."""
    return f"{validate_robot_name(name)}/ls{int(index)}"


def proximity_frame(name: str, index: int) -> str:
    """Frame id of proximity sensor `index` of a robot: ``epuck_3/ps5`` (the real driver's
    ``ps5`` under the robot's frame prefix, like every frame of this contract)."""
    return f"{validate_robot_name(name)}/ps{int(index)}"


def odom_frame(name: str) -> str:
    """Odometry parent frame of a robot: ``epuck_3/odom``."""
    return f"{validate_robot_name(name)}/odom"


def base_frame(name: str) -> str:
    """Body frame of a robot: ``epuck_3/base_link``."""
    return f"{validate_robot_name(name)}/base_link"


@dataclass(frozen=True)
class RobotTopics:
    """All topic names of one robot."""

    name: str
    ns: str
    ls: tuple[str, ...]
    odom: str
    pose: str
    task_flag: str
    cmd_vel: str
    reward: str
    irl_reward: str
    ps: tuple[str, ...] = ()
    carrying: str = ""

    def task_sensors(self, task: str | None) -> tuple[str, ...]:
        """The sensor topics only `task` publishes (``carrying`` for foraging; () for None)."""
        return tuple(f"{self.ns}/{k}" for k in task_sensor_kinds(task))

    def sensors(self, task: str | None = None) -> tuple[str, ...]:
        """Topics the simulator (or a robot driver) publishes; with a task, also the ones only
        that task publishes (task_sensors)."""
        return self.ls + (self.odom, self.pose, self.task_flag) + self.task_sensors(task)

    def all(self, task: str | None = None) -> tuple[str, ...]:
        """Every topic of this robot (with the task's own sensor topics when a task is given)."""
        return self.sensors(task) + (self.cmd_vel, self.reward, self.irl_reward)


def robot_topics(name: str) -> RobotTopics:
    """Topic names of robot `name` (``epuck_0`` or ``/epuck_0``)."""
    name = validate_robot_name(name.lstrip("/"))
    return RobotTopics(
        name=name,
        ns=namespace(name),
        ls=tuple(robot_topic(name, k) for k in LIGHT_KINDS),
        odom=robot_topic(name, "odom"),
        pose=robot_topic(name, "pose"),
        task_flag=robot_topic(name, "task_flag"),
        cmd_vel=robot_topic(name, "cmd_vel"),
        reward=robot_topic(name, "reward"),
        irl_reward=robot_topic(name, "irl_reward"),
        ps=tuple(robot_topic(name, k) for k in PROXIMITY_KINDS),
        carrying=robot_topic(name, CARRYING_KIND),
    )


def parse_robot_topic(topic: str) -> tuple[str, str] | None:
    """Split ``/epuck_3/ls5`` into (``epuck_3``, ``ls5``); None if it is not a robot topic."""
    m = _ROBOT_TOPIC_RE.match(topic)
    if m is None or m.group(2) not in KIND_TYPES or topic in GLOBAL_TYPES:
        return None
    return m.group(1), m.group(2)


def topic_type(topic: str) -> str:
    """Contract message type ("pkg/msg/Type") of a global or per-robot topic."""
    if topic in GLOBAL_TYPES:
        return GLOBAL_TYPES[topic]
    parsed = parse_robot_topic(topic)
    if parsed is None:
        raise ContractError(f"topic {topic!r} is not part of the topic contract")
    return KIND_TYPES[parsed[1]]


def recorded_topics(robots: Iterable[str], include_clock: bool = False,
                    proximity: bool = False, task: str | None = None) -> dict[str, str]:
    """Default recording set: every robot topic, /arena, the description and the episode index.

    Returns {topic: type}. /clock is left out by default: every recorded message already
    carries simulated time in its header or its log time. ``proximity`` adds every robot's
    ps0..ps7 (opt-in: the IRL pipeline does not read them). ``task`` adds the sensor topics
    only that task publishes (``carrying`` for foraging); without it they are left out.
    """
    topics: dict[str, str] = {DESCRIPTION_TOPIC: GLOBAL_TYPES[DESCRIPTION_TOPIC],
                              EPISODE_TOPIC: GLOBAL_TYPES[EPISODE_TOPIC],
                              ARENA_TOPIC: GLOBAL_TYPES[ARENA_TOPIC]}
    if include_clock:
        topics[CLOCK_TOPIC] = GLOBAL_TYPES[CLOCK_TOPIC]
    for name in robots:
        rt = robot_topics(name)
        for t in rt.all(task) + (rt.ps if proximity else ()):
            topics[t] = topic_type(t)
    return topics


def message_class(type_name: str) -> type:
    """rclpy message class of "pkg/msg/Type" (also accepts "pkg/Type")."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise ContractError(f"message type {type_name!r} is not of the form pkg/msg/Type")
    try:
        module = importlib.import_module(f"{parts[0]}.msg")
        return getattr(module, parts[2])
    except (ImportError, AttributeError) as exc:
        raise ContractError(f"message type {type_name!r} is not installed: {exc}") from exc


def type_name_of(msg_or_class: Any) -> str:
    """"pkg/msg/Type" of an rclpy message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


# --------------------------------------------------------------------------- QoS

# Sensor, state and command topics: reliable, keep-last. Reliable keep-last never blocks the
# publisher (overflow is dropped silently), so the depth must cover the burst of one lockstep
# step plus the slack a recorder needs: 100 messages per topic is ~6 s at 64 ms per step.
SENSOR_QOS_DEPTH = 100
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SENSOR_QOS_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
COMMAND_QOS = SENSOR_QOS
REWARD_QOS = SENSOR_QOS
EPISODE_QOS = SENSOR_QOS
# Latched topics: a late subscriber (recorder, RViz) still gets the last description/markers.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
DESCRIPTION_QOS = LATCHED_QOS
ARENA_QOS = LATCHED_QOS
# /clock: reliable keep-last; rclpy's time source subscribes best-effort, which is compatible.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def topic_qos(topic: str) -> QoSProfile:
    """QoS profile publishers of `topic` offer (and subscribers should request)."""
    if topic in (DESCRIPTION_TOPIC, ARENA_TOPIC):
        return LATCHED_QOS
    if topic == CLOCK_TOPIC:
        return CLOCK_QOS
    if topic == EPISODE_TOPIC:
        return EPISODE_QOS
    parsed = parse_robot_topic(topic)
    if parsed is None:
        raise ContractError(f"topic {topic!r} is not part of the topic contract")
    return SENSOR_QOS


# --------------------------------------------------------------------------- time

def ns_to_stamp(t_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds (non-negative)."""
    t_ns = int(t_ns)
    if t_ns < 0:
        raise ContractError(f"stamp must be non-negative nanoseconds, got {t_ns}")
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def stamp_to_ns(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _as_stamp(stamp: Time | int) -> Time:
    return stamp if isinstance(stamp, Time) else ns_to_stamp(stamp)


# --------------------------------------------------------------------------- builders

def _finite_vector(values: Any, size: int, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.shape != (size,):
        raise ContractError(f"{what} must have {size} values, got shape {np.shape(values)}")
    if not np.all(np.isfinite(arr)):
        raise ContractError(f"{what} must be finite, got {arr.tolist()}")
    return arr


def light_messages(name: str, raw: Sequence[float], stamp: Time | int) -> list[Illuminance]:
    """The 8 Illuminance messages of one robot and one step (raw counts 0..4095, one stamp)."""
    values = _finite_vector(raw, NUM_LIGHT_SENSORS, f"raw light of {name}")
    if np.any(values < RAW_MIN) or np.any(values > RAW_MAX):
        raise ContractError(f"raw light of {name} must be in [0, 4095], got {values.tolist()}")
    st = _as_stamp(stamp)
    msgs = []
    for i, v in enumerate(values):
        m = Illuminance()
        m.header.stamp = st
        m.header.frame_id = light_frame(name, i)
        m.illuminance = float(v)
        m.variance = 0.0
        msgs.append(m)
    return msgs


def range_messages(name: str, ranges: Sequence[float], stamp: Time | int) -> list[Range]:
    """The 8 proximity Range messages of one robot and one step, as the real driver fills
    them (INFRARED, field of view, min and max range of :mod:`epuck_sim.proximity`)."""
    values = _finite_vector(ranges, NUM_PROXIMITY_SENSORS, f"proximity ranges of {name}")
    if np.any(values < 0.0):
        raise ContractError(f"proximity ranges of {name} must be >= 0, got {values.tolist()}")
    st = _as_stamp(stamp)
    msgs = []
    for i, v in enumerate(values):
        m = Range()
        m.header.stamp = st
        m.header.frame_id = proximity_frame(name, i)
        m.radiation_type = Range.INFRARED
        m.field_of_view = float(PS_FIELD_OF_VIEW)
        m.min_range = float(PS_MIN_RANGE)
        m.max_range = float(PS_MAX_RANGE)
        m.range = float(v)
        msgs.append(m)
    return msgs


def odom_message(name: str, pose: Sequence[float], twist: Sequence[float],
                 stamp: Time | int) -> Odometry:
    """Odometry ``<ns>/odom`` -> ``<ns>/base_link`` from pose (x, y, yaw) and twist (v, omega)."""
    x, y, yaw = _finite_vector(pose, 3, f"odometry pose of {name}")
    v, w = _finite_vector(twist, 2, f"odometry twist of {name}")
    m = Odometry()
    m.header.stamp = _as_stamp(stamp)
    m.header.frame_id = odom_frame(name)
    m.child_frame_id = base_frame(name)
    m.pose.pose.position.x, m.pose.pose.position.y = float(x), float(y)
    q = yaw_to_quaternion(float(yaw))
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    m.twist.twist.linear.x = float(v)
    m.twist.twist.angular.z = float(w)
    return m


def pose_message(pose: Sequence[float], stamp: Time | int) -> PoseStamped:
    """Ground-truth PoseStamped in frame ``arena`` from (x, y, yaw)."""
    x, y, yaw = _finite_vector(pose, 3, "pose")
    m = PoseStamped()
    m.header.stamp = _as_stamp(stamp)
    m.header.frame_id = ARENA_FRAME
    m.pose.position.x, m.pose.position.y = float(x), float(y)
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = yaw_to_quaternion(float(yaw))
    return m


def flag_message(flag: bool) -> Bool:
    """Task flag (box found / inside P)."""
    return Bool(data=bool(flag))


def carrying_message(carrying: bool) -> Bool:
    """Carrying state (the robot carries a box), for tasks that observe it."""
    return Bool(data=bool(carrying))


def twist_message(v: float, w: float) -> Twist:
    """Velocity command: linear.x = v (m/s), angular.z = omega (rad/s)."""
    v, w = _finite_vector([v, w], 2, "twist command")
    m = Twist()
    m.linear.x = float(v)
    m.angular.z = float(w)
    return m


def reward_message(value: float) -> Float32:
    """Per-step reward (hand-made or learned)."""
    return Float32(data=float(value))


def episode_message(index: int) -> UInt32:
    """/arena/episode message."""
    if int(index) != index or not 0 <= index < 2 ** 32:
        raise ContractError(f"episode index must be an integer in [0, 2^32), got {index!r}")
    return UInt32(data=int(index))


def robot_step_messages(name: str, raw: Sequence[float], pose: Sequence[float],
                        flag: bool, stamp: Time | int,
                        odom_pose: Sequence[float] | None = None,
                        twist: Sequence[float] = (0.0, 0.0),
                        carrying: bool | None = None) -> dict[str, Any]:
    """All sensor messages of one robot and one step, keyed by topic.

    `odom_pose` is the pose in the robot's odometry frame; default: the arena pose (a
    simulator may start odometry wherever it likes, the contract only fixes the frames).
    `carrying` (tasks that observe it) adds the carrying message, last.
    """
    t = robot_topics(name)
    st = _as_stamp(stamp)
    out: dict[str, Any] = dict(zip(t.ls, light_messages(name, raw, st)))
    out[t.odom] = odom_message(name, pose if odom_pose is None else odom_pose, twist, st)
    out[t.pose] = pose_message(pose, st)
    out[t.task_flag] = flag_message(flag)
    if carrying is not None:
        out[t.carrying] = carrying_message(carrying)
    return out


# --------------------------------------------------------------------------- inverses

def light_index(msg: Illuminance) -> int | None:
    """Sensor index from an Illuminance frame id ``<ns>/ls<i>``; None if it has none."""
    m = re.search(r"ls([0-7])$", msg.header.frame_id)
    return int(m.group(1)) if m else None


def light_raw(msgs: Sequence[Illuminance]) -> np.ndarray:
    """(8,) raw counts from the 8 Illuminance messages of one step (ordered ls0..ls7)."""
    if len(msgs) != NUM_LIGHT_SENSORS:
        raise ContractError(f"expected {NUM_LIGHT_SENSORS} light messages, got {len(msgs)}")
    stamps = {stamp_to_ns(m.header.stamp) for m in msgs}
    if len(stamps) != 1:
        raise ContractError(f"light messages of one step must share one stamp, got {sorted(stamps)}")
    return np.array([m.illuminance for m in msgs], dtype=np.float64)


def pose_to_array(msg: PoseStamped) -> np.ndarray:
    """(3,) x, y, yaw from a PoseStamped."""
    p, o = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, quaternion_to_yaw(o.x, o.y, o.z, o.w)], dtype=np.float64)


def odom_to_arrays(msg: Odometry) -> tuple[np.ndarray, np.ndarray]:
    """((x, y, yaw), (v, omega)) from an Odometry message."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    pose = np.array([p.x, p.y, quaternion_to_yaw(o.x, o.y, o.z, o.w)], dtype=np.float64)
    twist = np.array([msg.twist.twist.linear.x, msg.twist.twist.angular.z], dtype=np.float64)
    return pose, twist


def twist_to_array(msg: Twist) -> np.ndarray:
    """(2,) v, omega from a Twist."""
    return np.array([msg.linear.x, msg.angular.z], dtype=np.float64)


# --------------------------------------------------------------------------- description

DESCRIPTION_FIELDS = ("task", "num_robots", "robots", "boxes", "goal", "seed", "episode",
                      "control_period", "episode_steps", "light_encoding", "software")
EPISODE_START_STAMP_KEY = "episode_start_stamp_ns"
"""Optional description field: header stamp (ns) of the episode's first step. Bag readers split
episodes by it exactly; without it they fall back to the log time of /arena/episode."""
ARENA_SIZE_KEY = "arena_size"
"""Optional description field: side of the square arena (m, > 0); walls at +-arena_size / 2."""
LIGHT_KEY = "light"
"""Optional description field: the light model's parameters (see LIGHT_PARAMS), plus an
optional ``preset`` name. Drivers that do not simulate light leave it out."""
LIGHT_PARAMS: dict[str, str] = {
    "intensity": "light_intensity", "softening": "light_softening", "noise": "light_noise",
    "find_threshold": "find_threshold", "find_radius": "find_radius"}
"""Description ``light`` key -> the SimConfig field it mirrors."""
LIGHT_PRESET_KEY = "preset"
OPTIONAL_DESCRIPTION_FIELDS = (EPISODE_START_STAMP_KEY, ARENA_SIZE_KEY, LIGHT_KEY)


def light_description(cfg: Any, preset: str | None = None) -> dict[str, Any]:
    """The description's ``light`` dict from an object with SimConfig's light fields."""
    out: dict[str, Any] = {key: float(getattr(cfg, field)) for key, field in LIGHT_PARAMS.items()}
    if preset is not None:
        out[LIGHT_PRESET_KEY] = str(preset)
    return out


def build_description(task: str, robots: Sequence[str], boxes: Sequence[Sequence[float]],
                      goal_center: Sequence[float], goal_radius: float, seed: int | None,
                      episode: int, control_period: float, episode_steps: int,
                      software: Mapping[str, str] | None = None,
                      arena_size: float | None = None, light: Mapping[str, Any] | None = None,
                      **extra: Any) -> dict[str, Any]:
    """The /arena/description dict (validated); `extra` keys are kept as they are.

    arena_size and light are optional (left out when None): drivers that do not know them
    still publish a valid description, and readers fall back to the simulator's defaults."""
    desc: dict[str, Any] = {
        "task": task,
        "num_robots": len(robots),
        "robots": list(robots),
        "boxes": [[float(b[0]), float(b[1])] for b in boxes],
        "goal": {"center": [float(goal_center[0]), float(goal_center[1])],
                 "radius": float(goal_radius)},
        "seed": None if seed is None else int(seed),
        "episode": int(episode),
        "control_period": float(control_period),
        "episode_steps": int(episode_steps),
        "light_encoding": LIGHT_ENCODING,
        "software": dict(software) if software is not None else software_versions(),
        **extra,
    }
    if arena_size is not None:
        desc[ARENA_SIZE_KEY] = float(arena_size)
    if light is not None:
        desc[LIGHT_KEY] = dict(light)
    return validate_description(desc)


def software_versions() -> dict[str, str]:
    """Versions of this project's packages (for self-describing bags)."""
    return package_versions(PROJECT_PACKAGES)


def _require(desc: Mapping[str, Any], key: str, types: tuple[type, ...]) -> Any:
    if key not in desc:
        raise ContractError(f"arena description: missing field {key!r}")
    value = desc[key]
    if not isinstance(value, types) or isinstance(value, bool) and bool not in types:
        raise ContractError(f"arena description: field {key!r} has type "
                            f"{type(value).__name__}, expected {'/'.join(t.__name__ for t in types)}")
    return value


def _point(value: Any, what: str) -> list[float]:
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            or not all(math.isfinite(v) for v in value)):
        raise ContractError(f"arena description: {what} must be [x, y] finite numbers, got {value!r}")
    return [float(value[0]), float(value[1])]


def validate_description(desc: Mapping[str, Any]) -> dict[str, Any]:
    """Check an arena description dict against the contract; return a normalised copy."""
    if not isinstance(desc, Mapping):
        raise ContractError(f"arena description must be a JSON object, got {type(desc).__name__}")
    out = dict(desc)
    task = _require(desc, "task", (str,))
    if task not in task_names():
        raise ContractError(f"arena description: field 'task' is {task!r}, expected one of {task_names()}")
    robots = _require(desc, "robots", (list, tuple))
    if not robots:
        raise ContractError("arena description: field 'robots' is empty")
    out["robots"] = [validate_robot_name(r) for r in robots]
    if len(set(out["robots"])) != len(robots):
        raise ContractError(f"arena description: field 'robots' has duplicates: {robots}")
    n = _require(desc, "num_robots", (int,))
    if n != len(robots):
        raise ContractError(f"arena description: field 'num_robots' is {n} but 'robots' lists "
                            f"{len(robots)} names")
    boxes = _require(desc, "boxes", (list, tuple))
    out["boxes"] = [_point(b, f"boxes[{i}]") for i, b in enumerate(boxes)]
    goal = _require(desc, "goal", (dict,))
    if "center" not in goal or "radius" not in goal:
        raise ContractError(f"arena description: field 'goal' needs 'center' and 'radius', got {goal!r}")
    radius = goal["radius"]
    if not isinstance(radius, (int, float)) or isinstance(radius, bool) or not radius > 0 \
            or not math.isfinite(radius):
        raise ContractError(f"arena description: goal.radius must be a positive number, got {radius!r}")
    out["goal"] = {"center": _point(goal["center"], "goal.center"), "radius": float(radius)}
    if "seed" not in desc:
        raise ContractError("arena description: missing field 'seed'")
    if desc["seed"] is not None and (not isinstance(desc["seed"], int) or isinstance(desc["seed"], bool)):
        raise ContractError(f"arena description: field 'seed' must be an integer or null, got {desc['seed']!r}")
    episode = _require(desc, "episode", (int,))
    if episode < 0:
        raise ContractError(f"arena description: field 'episode' must be >= 0, got {episode}")
    period = _require(desc, "control_period", (int, float))
    if not period > 0 or not math.isfinite(period):
        raise ContractError(f"arena description: field 'control_period' must be > 0, got {period}")
    out["control_period"] = float(period)
    steps = _require(desc, "episode_steps", (int,))
    if steps < 1:
        raise ContractError(f"arena description: field 'episode_steps' must be >= 1, got {steps}")
    enc = _require(desc, "light_encoding", (str,))
    if enc != LIGHT_ENCODING:
        raise ContractError(f"arena description: field 'light_encoding' is {enc!r}, "
                            f"expected {LIGHT_ENCODING!r}")
    software = _require(desc, "software", (dict,))
    out["software"] = {str(k): str(v) for k, v in software.items()}
    if ARENA_SIZE_KEY in desc:
        size = _require(desc, ARENA_SIZE_KEY, (int, float))
        if not size > 0 or not math.isfinite(size):
            raise ContractError(f"arena description: field {ARENA_SIZE_KEY!r} must be a finite "
                                f"number > 0 (m), got {size!r}")
        out[ARENA_SIZE_KEY] = float(size)
    if LIGHT_KEY in desc:
        out[LIGHT_KEY] = _light(_require(desc, LIGHT_KEY, (dict,)))
    return out


def _light(light: Mapping[str, Any]) -> dict[str, Any]:
    """Check the optional ``light`` field: known keys, finite numbers, ``preset`` a string."""
    unknown = sorted(set(light) - set(LIGHT_PARAMS) - {LIGHT_PRESET_KEY})
    if unknown:
        raise ContractError(f"arena description: field 'light' has unknown key(s) {unknown}; "
                            f"expected {sorted(LIGHT_PARAMS)} and optionally {LIGHT_PRESET_KEY!r}")
    out: dict[str, Any] = {}
    for key, value in light.items():
        if key == LIGHT_PRESET_KEY:
            if not isinstance(value, str) or not value:
                raise ContractError(f"arena description: light.{key} must be a non-empty "
                                    f"string, got {value!r}")
            out[key] = value
        elif (not isinstance(value, (int, float)) or isinstance(value, bool)
              or not math.isfinite(value)):
            raise ContractError(f"arena description: light.{key} must be a finite number, "
                                f"got {value!r}")
        else:
            out[key] = float(value)
    return out


def description_to_json(desc: Mapping[str, Any]) -> str:
    """Canonical JSON text of a (validated) description."""
    return json.dumps(validate_description(desc), sort_keys=True, separators=(",", ":"))


def parse_description(text: str) -> dict[str, Any]:
    """Parse and validate /arena/description JSON text; errors name the bad field."""
    try:
        desc = json.loads(text)
    except (TypeError, json.JSONDecodeError) as exc:
        raise ContractError(f"arena description is not valid JSON: {exc}") from exc
    return validate_description(desc)


def description_message(desc: Mapping[str, Any]) -> String:
    """std_msgs/String carrying the description JSON."""
    return String(data=description_to_json(desc))
