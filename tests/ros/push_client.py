"""Test and benchmark helper process: one parameter push to a policy node, timed.

Pushes actor_weights (`--mb` megabytes of zero bytes, or an actor file, or an actor file plus
reward_weights in one request: --kind garbage | file | mixed) over set_parameters or
set_parameters_atomically and prints one JSON line: success, reasons, seconds to build the
request and seconds from sending it to the answer. Run it as a separate process so the
client's own conversion of a large request (a Python list of one-byte objects) does not load
the measuring process.
"""
import argparse
import json
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically


def byte_value(data: bytes) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY, byte_array_value=list(memoryview(data).cast("c")))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", default="/epuck_0/policy_node")
    ap.add_argument("--mb", type=float, default=1.0, help="size of the pushed actor_weights (garbage kind)")
    ap.add_argument("--kind", choices=("garbage", "file", "mixed"), default="garbage",
                    help="garbage bytes; the actor file --actor; or that actor plus reward weights --reward")
    ap.add_argument("--actor", default="")
    ap.add_argument("--reward", default="", help="reward_weights file (mixed: pushed with the actor)")
    ap.add_argument("--service", choices=("set_parameters", "set_parameters_atomically"), default="set_parameters")
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args()
    t0 = time.monotonic()
    if args.kind == "garbage":
        params = [Parameter(name="actor_weights", value=byte_value(bytes(int(args.mb * 1e6))))]
    else:
        params = [Parameter(name="actor_weights", value=byte_value(open(args.actor, "rb").read()))]
        if args.kind == "mixed":
            params.append(Parameter(name="reward_weights", value=byte_value(open(args.reward, "rb").read())))
    srv_type = SetParameters if args.service == "set_parameters" else SetParametersAtomically
    request = srv_type.Request(parameters=params)
    built = time.monotonic() - t0
    rclpy.init()
    node = rclpy.create_node("push_client")
    client = node.create_client(srv_type, f"{args.node}/{args.service}")
    if not client.wait_for_service(timeout_sec=30.0):
        print(json.dumps({"error": f"{args.node}/{args.service} not available"}), flush=True)
        return
    sent = time.monotonic()
    sent_wall = time.time()
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
    answered = time.monotonic()
    if not future.done():
        print(json.dumps({"error": "no answer", "waited_s": answered - sent}), flush=True)
        return
    resp = future.result()
    results = resp.results if args.service == "set_parameters" else [resp.result]
    print(json.dumps({"successful": [r.successful for r in results], "reasons": [r.reason for r in results],
                      "build_s": built, "call_s": answered - sent, "sent_wall": sent_wall,
                      "answered_wall": time.time()}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
