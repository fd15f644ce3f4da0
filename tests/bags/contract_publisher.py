"""Test helper process: publishes contract sensor traffic for N robots at a fixed step rate.

Waits until every topic has a subscriber (the recorder), publishes the latched description
and the episode index, then `steps` steps of 8 light + odom + pose + flag messages per robot.
Step k carries header stamp k * 64 ms and raw light value k % 4096 on every sensor, so a test
can tell exactly which steps reached the bag. Prints one JSON line when done.

Test options: ``--best-effort`` publishes the sensor topics with SensorDataQoS (as many drivers
do); ``--drop TOPIC:STEP`` leaves one message out (repeatable); ``--skip-step K`` leaves out
every message of step K (all robots, all topics); ``--mode lockstep`` puts that mode in the
description.
"""
import argparse
import json
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import qos_profile_sensor_data

from epuck_sim import ros_contract as rc


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--rate", type=float, default=100.0, help="steps per second")
    ap.add_argument("--wait", type=float, default=20.0, help="max seconds to wait for subscribers")
    ap.add_argument("--subscribers", type=int, default=1, help="matched subscribers to wait for on every topic")
    ap.add_argument("--best-effort", action="store_true", help="sensor topics with SensorDataQoS")
    ap.add_argument("--drop", action="append", default=[], metavar="TOPIC:STEP")
    ap.add_argument("--skip-step", type=int, action="append", default=[])
    ap.add_argument("--first-step", type=int, default=0, help="stamp of the first step, in periods")
    ap.add_argument("--mode", default=None)
    args = ap.parse_args()
    drops = {(t, int(k)) for t, k in (d.rsplit(":", 1) for d in args.drop)}
    rclpy.init()
    node = rclpy.create_node("contract_publisher")
    names = rc.robot_names(args.robots)
    pubs = {}
    for name in names:
        for t in rc.robot_topics(name).sensors():
            pubs[t] = node.create_publisher(rc.message_class(rc.topic_type(t)), t,
                                            qos_profile_sensor_data if args.best_effort
                                            else rc.topic_qos(t))
    desc_pub = node.create_publisher(rc.message_class(rc.topic_type(rc.DESCRIPTION_TOPIC)),
                                     rc.DESCRIPTION_TOPIC, rc.DESCRIPTION_QOS)
    ep_pub = node.create_publisher(rc.message_class(rc.topic_type(rc.EPISODE_TOPIC)),
                                   rc.EPISODE_TOPIC, rc.EPISODE_QOS)
    deadline = time.monotonic() + args.wait
    while any(p.get_subscription_count() < args.subscribers for p in [*pubs.values(), ep_pub]):
        if time.monotonic() > deadline:
            print(json.dumps({"error": "no subscriber"}), flush=True)
            sys.exit(2)
        time.sleep(0.01)
    extra = {"mode": args.mode} if args.mode else {}
    desc = rc.build_description("searching", names, [[0.0, 0.0]], (1.0, 1.0), 0.25, 1, 0,
                                0.064, args.steps, **{rc.EPISODE_START_STAMP_KEY: 0}, **extra)
    desc_pub.publish(rc.description_message(desc))
    ep_pub.publish(rc.episode_message(0))
    t0 = time.monotonic()
    print(json.dumps({"t0_wall": time.time(), "rate": args.rate}), flush=True)
    for k in range(args.steps):
        target = t0 + k / args.rate
        while (now := time.monotonic()) < target:
            time.sleep(min(0.002, target - now))
        stamp = (k + args.first_step) * 64_000_000
        if k in args.skip_step:
            continue
        for name in names:
            msgs = rc.robot_step_messages(name, [k % 4096] * 8, [0.0, 0.0, 0.0], k % 2 == 1, stamp)
            for topic, msg in msgs.items():
                if (topic, k) not in drops:
                    pubs[topic].publish(msg)
    elapsed = time.monotonic() - t0
    print(json.dumps({"steps": args.steps, "messages": args.steps * len(pubs) + 2,
                      "elapsed": elapsed, "wall_end": time.time()}), flush=True)
    # Stay up until every reader acknowledged every sample: a reader that missed one holds the
    # later ones until the repair, which Fast DDS sends after its next heartbeat (3 s default).
    for pub in [*pubs.values(), ep_pub, desc_pub]:
        pub.wait_for_all_acked(Duration(seconds=15))
    time.sleep(0.2)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
