"""Shared helpers of the ROS graph tests: hand-built actors, a topic listener, waits.

The actors are real `ActorPolicy` weights (the same safetensors format PPO ships) whose
behaviour is known by construction, so a test can tell what a robot must do without training.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import torch

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "ros_ws" / "scripts"))

from epuck_sim.tasks import get_task  # noqa: E402
from policy_node.actor import ActorPolicy  # noqa: E402
from policy_node.ppo.networks import Actor  # noqa: E402


def constant_actor(task: str, left: float, right: float) -> ActorPolicy:
    """An actor of `task` (its file records it) whose output is (left, right) pre-tanh biases
    for every observation."""
    actor = Actor(get_task(task).obs_dim)
    with torch.no_grad():
        for layer in actor.layers:
            layer.weight.zero_()
            layer.bias.zero_()
        actor.layers[-1].bias.copy_(torch.tensor([left, right]))
    return ActorPolicy(actor, action_std=0.1, task=task)


def goal_seeking_actor(forward: float = 0.5, gain: float = 2.0) -> ActorPolicy:
    """Navigation actor: drive forward and turn to cancel theta (heading minus bearing to P).

    theta > 0 means the goal lies clockwise of the heading, so the left wheel must run faster:
    left = tanh(forward + gain * g(theta)), right = tanh(forward - gain * g(theta)) with g a
    monotone squashing of theta through the tanh hidden layers.
    """
    actor = Actor(2)
    with torch.no_grad():
        for layer in actor.layers:
            layer.weight.zero_()
            layer.bias.zero_()
        actor.layers[0].weight[0, 1] = 1.0          # unit 0 <- theta
        for layer in actor.layers[1:-1]:
            layer.weight[0, 0] = 1.5                 # pass unit 0 on
        out = actor.layers[-1]
        out.weight[0, 0] = gain
        out.weight[1, 0] = -gain
        out.bias.fill_(forward)
    return ActorPolicy(actor, action_std=0.1, task="navigation")


def save(policy: ActorPolicy, path: Path) -> str:
    policy.save(path)
    return str(path)


def wait_until(cond: Callable[[], bool], timeout: float, spin: Callable[[float], None], what: str) -> None:
    """Spin until cond() holds; fail the test naming `what` after `timeout` s."""
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        spin(0.05)


class Listener:
    """Subscribes topics on a GraphProbe's node and keeps (wall time, message) per topic."""

    def __init__(self, probe: Any, topics: dict[str, type]) -> None:
        from epuck_sim import ros_contract as rc
        self.probe = probe
        self.received: dict[str, list[tuple[float, Any]]] = {t: [] for t in topics}
        self.subs = []
        for topic, cls in topics.items():
            self.subs.append(probe.node.create_subscription(
                cls, topic, self._callback(topic), rc.topic_qos(topic)))

    def _callback(self, topic: str) -> Callable[[Any], None]:
        def cb(msg: Any) -> None:
            self.received[topic].append((time.monotonic(), msg))
        return cb

    def count(self, topic: str) -> int:
        return len(self.received[topic])

    def last(self, topic: str) -> Any:
        return self.received[topic][-1][1]

    def since(self, topic: str, t: float) -> list[Any]:
        return [m for (tm, m) in self.received[topic] if tm >= t]


def stop_process(proc: subprocess.Popen) -> str:
    """SIGTERM a node started with pipes, SIGKILL after 20 s; its stderr."""
    proc.terminate()
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err
