"""Helpers to watch a ROS 2 graph from a small rclpy node: discovery waits and service calls.

Discovery on these machines takes 30 ms to 3 s, so nothing here sleeps for a fixed time: it
spins a probe node and polls publisher and subscriber counts until they reach the expected
numbers, and names what is still missing when it gives up.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


@dataclass
class Expectation:
    """Minimum publisher and subscriber counts per topic."""

    publishers: dict[str, int] = field(default_factory=dict)
    subscribers: dict[str, int] = field(default_factory=dict)

    def need_publishers(self, topic: str, count: int) -> None:
        self.publishers[topic] = max(self.publishers.get(topic, 0), count)

    def need_subscribers(self, topic: str, count: int) -> None:
        self.subscribers[topic] = max(self.subscribers.get(topic, 0), count)

    def missing(self, node: Node) -> list[str]:
        """Human-readable list of the counts not reached yet."""
        out = []
        for topic, n in self.publishers.items():
            have = node.count_publishers(topic)
            if have < n:
                out.append(f"{topic}: {have}/{n} publishers")
        for topic, n in self.subscribers.items():
            have = node.count_subscribers(topic)
            if have < n:
                out.append(f"{topic}: {have}/{n} subscribers")
        return out


class GraphProbe:
    """A private rclpy context and node for watching the graph and calling services."""

    def __init__(self, name: str = "graph_probe") -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float) -> None:
        """Process callbacks for about `seconds` (wall)."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_for(self, expectation: Expectation, timeout: float, alive: Any = None) -> float:
        """Block until every count is reached; returns the seconds it took.

        `alive` is an optional callable returning an error string when a watched process has
        died (then waiting stops at once). Raises TimeoutError naming what is missing.
        """
        start = time.monotonic()
        while True:
            missing = expectation.missing(self.node)
            if not missing:
                return time.monotonic() - start
            if alive is not None:
                problem = alive()
                if problem:
                    raise RuntimeError(f"while waiting for discovery: {problem}")
            if time.monotonic() - start > timeout:
                shown = "; ".join(missing[:8]) + (f"; ... ({len(missing)} in all)" if len(missing) > 8 else "")
                raise TimeoutError(f"discovery incomplete after {timeout:.1f} s: {shown}")
            self.spin_for(0.02)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0) -> Any:
        """Call a service and return its response; raises TimeoutError if it does not answer."""
        client = self.node.create_client(srv_type, name)
        try:
            start = time.monotonic()
            while not client.wait_for_service(timeout_sec=0.05):
                if time.monotonic() - start > timeout:
                    raise TimeoutError(f"service {name} is not available after {timeout:.1f} s")
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=max(0.1, timeout - (time.monotonic() - start)))
            if not future.done():
                raise TimeoutError(f"service {name} did not answer within {timeout:.1f} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)

    def __enter__(self) -> "GraphProbe":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
