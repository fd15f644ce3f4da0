"""Test helper process: a stand-in robot driver that publishes best effort (SensorDataQoS).

Independent of the simulator: for robot /<ns> it publishes ls0..ls7 (raw count 2000), pose
(0.2, -0.3, yaw 0.5 in frame arena) and task_flag every `period` seconds with rclpy's
qos_profile_sensor_data, stamps k * period; after `restart_after` steps its clock starts again
at 0 (what a restarted driver does). It subscribes cmd_vel best effort and prints one JSON
line: per step whether a command arrived before the next step, and the wall time from the
clock restart to the first command after it. Steps in [--bad-from, --bad-to) carry a pose at
(nan, 1e9) instead, and steps in [--bad-light-from, --bad-light-to) a faulty ls3 (NaN, +inf,
-inf, 1e9, -1e9 in turn): the policy must still answer them, with a stop command and no
reward. The rewards the policy published during each step are counted too, and the last
/diagnostics counters of the policy node are printed. --carrying also publishes the carrying
state (std_msgs/Bool, after the lights) for a task that observes it.
"""
import argparse
import json
import math
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Illuminance
from std_msgs.msg import Bool, Float32

FAULTY_LIGHTS = (math.nan, math.inf, -math.inf, 1e9, -1e9)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="epuck_0")
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--restart-after", type=int, default=75)
    ap.add_argument("--period", type=float, default=0.064)
    ap.add_argument("--wait", type=float, default=30.0, help="max seconds to wait for the policy node")
    ap.add_argument("--bad-from", type=int, default=-1)
    ap.add_argument("--bad-to", type=int, default=-1)
    ap.add_argument("--bad-light-from", type=int, default=-1)
    ap.add_argument("--bad-light-to", type=int, default=-1)
    ap.add_argument("--carrying", action="store_true")
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("besteffort_driver")
    ns = f"/{args.ns}"
    lights = [node.create_publisher(Illuminance, f"{ns}/ls{i}", qos_profile_sensor_data) for i in range(8)]
    pose_pub = node.create_publisher(PoseStamped, f"{ns}/pose", qos_profile_sensor_data)
    flag_pub = node.create_publisher(Bool, f"{ns}/task_flag", qos_profile_sensor_data)
    carrying_pub = node.create_publisher(Bool, f"{ns}/carrying", qos_profile_sensor_data) if args.carrying else None
    diagnostics: dict[str, str] = {}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.hardware_id == ns:
                diagnostics.update({kv.key: kv.value for kv in status.values})
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
    commands: list[tuple[float, float]] = []
    node.create_subscription(Twist, f"{ns}/cmd_vel", lambda m: commands.append((time.monotonic(), m.linear.x)),
                             qos_profile_sensor_data)
    rewards: list[float] = []
    node.create_subscription(Float32, f"{ns}/reward", lambda m: rewards.append(m.data), qos_profile_sensor_data)
    deadline = time.monotonic() + args.wait
    while (any(p.get_subscription_count() < 1 for p in lights + [pose_pub])
           or node.count_publishers(f"{ns}/cmd_vel") < 1):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "the policy node did not subscribe"}), flush=True)
            return
        rclpy.spin_once(node, timeout_sec=0.02)
    rclpy.spin_once(node, timeout_sec=0.5)        # let the reverse direction match too
    answered, restart_wall, t0 = [], None, time.monotonic()
    step_v: list[float | None] = []
    step_rewards: list[int] = []
    for k in range(args.steps):
        if k == args.restart_after:
            restart_wall = time.monotonic()
        step = k if k < args.restart_after else k - args.restart_after
        stamp_ns = step * int(args.period * 1e9)
        sec, nsec = divmod(stamp_ns, 10 ** 9)
        before, rewards_before = len(commands), len(rewards)
        bad = args.bad_from <= k < args.bad_to
        flag_pub.publish(Bool(data=False))
        pose = PoseStamped()
        pose.header.frame_id = "arena"
        pose.header.stamp.sec, pose.header.stamp.nanosec = sec, nsec
        pose.pose.position.x, pose.pose.position.y = (math.nan, 1e9) if bad else (0.2, -0.3)
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(0.25), math.cos(0.25)
        pose_pub.publish(pose)
        bad_light = args.bad_light_from <= k < args.bad_light_to
        for i, pub in enumerate(lights):
            value = FAULTY_LIGHTS[k % len(FAULTY_LIGHTS)] if bad_light and i == 3 else 2000.0
            msg = Illuminance(illuminance=value)
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            pub.publish(msg)
        if carrying_pub is not None:
            carrying_pub.publish(Bool(data=False))
        end = t0 + (k + 1) * args.period
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=max(0.0, end - time.monotonic()))
        answered.append(len(commands) > before)
        step_v.append(commands[-1][1] if len(commands) > before else None)
        step_rewards.append(len(rewards) - rewards_before)
    end = time.monotonic() + 3.0          # the node's next /diagnostics (every 1 s by default)
    while time.monotonic() < end and int(diagnostics.get("steps_answered", -1)) < sum(answered):
        rclpy.spin_once(node, timeout_sec=0.1)
    first_after = next((t for t, _v in commands if restart_wall is not None and t >= restart_wall), None)
    print(json.dumps({"steps": args.steps, "answered": sum(answered),
                      "answered_before_restart": sum(answered[:args.restart_after]),
                      "answered_after_restart": sum(answered[args.restart_after:]),
                      "first_answer_after_restart_s": None if first_after is None else first_after - restart_wall,
                      "v": step_v, "rewards": step_rewards, "diagnostics": diagnostics}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
