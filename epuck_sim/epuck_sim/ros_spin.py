"""Executor choice and a signal-aware spin loop shared by this project's node processes.

rclpy's EventsExecutor (measured: several times the message rate of the default executor) does
not return from ``spin()`` or ``spin_until_future_complete()`` on SIGINT/SIGTERM in this rclpy
version, and busy-polls a Python future. So the nodes install plain Python handlers for
SIGINT and SIGTERM that set a flag, and spin with ``spin_once(timeout)`` in a loop, which
returns to Python often enough to see the flag (and costs no CPU when idle).
"""
from __future__ import annotations

import signal
import sys
from typing import Any, Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

EXECUTORS = ("events", "single")


def raw_publish(pub: Any) -> Callable[[bytes], None]:
    """A function publishing serialized bytes on `pub`, without rclpy's per-call wrapper.

    ``Publisher.publish`` type-checks its argument and enters the handle's context on every
    call, ~4 us of the ~20 us a publish costs here; the lockstep simulator publishes 56
    messages per step with 5 robots. Only for publishers that live as long as their node and
    are used from the executor's thread. Falls back to ``pub.publish`` if this rclpy version
    keeps its publisher handle elsewhere.
    """
    inner = getattr(pub, "_Publisher__publisher", None)
    fn = getattr(inner, "publish_raw", None)
    return fn if callable(fn) else pub.publish


def make_executor(kind: str) -> Any:
    """`events` (rclpy.experimental.EventsExecutor) or `single` (SingleThreadedExecutor)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    if kind == "single":
        return SingleThreadedExecutor()
    raise ValueError(f"--executor must be one of {EXECUTORS} (got {kind!r})")


class StopFlag:
    """Set by SIGINT or SIGTERM; remembers which signal arrived."""

    def __init__(self) -> None:
        self.signal: int | None = None
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)

    def _on_signal(self, signum: int, _frame: Any) -> None:
        self.signal = signum

    def __bool__(self) -> bool:
        return self.signal is not None


def spin_until(executor: Any, stop: StopFlag, done: Callable[[], bool] = lambda: False,
               poll: float = 0.1) -> None:
    """Process callbacks until a stop signal arrives or `done()` is true."""
    while not stop and not done():
        executor.spin_once(timeout_sec=poll)


def pop_option(argv: list[str], name: str, default: str) -> str:
    """Remove ``name value`` from argv (before --ros-args) and return value, or the default."""
    if name not in argv:
        return default
    i = argv.index(name)
    if i + 1 >= len(argv) or argv[i + 1].startswith("-"):
        raise ValueError(f"{name} needs a value")
    value = argv[i + 1]
    del argv[i:i + 2]
    return value


def run_node(prog: str, make_node: Callable[[], Any], args: list[str] | None = None,
             done: Callable[[Any], bool] = lambda node: False,
             on_exit: Callable[[Any], None] = lambda node: None) -> int:
    """The whole life of one node process; what every node's ``main()`` calls.

    Parses ``--executor events|single`` (before ``--ros-args``), initialises rclpy without
    its signal handlers, builds the node, spins until SIGINT/SIGTERM or ``done(node)``, runs
    ``on_exit(node)`` (flush statistics, let readers acknowledge the last samples) and shuts
    down. Returns 0 when done, 2 (after ``prog: reason``) for a bad option or parameter, and
    128 + the signal number (130 SIGINT, 143 SIGTERM) when a signal stopped it.
    """
    argv = list(sys.argv if args is None else args)
    try:
        executor_kind = pop_option(argv, "--executor", "events")
        if executor_kind not in EXECUTORS:
            raise ValueError(f"--executor must be one of {EXECUTORS} (got {executor_kind!r})")
    except ValueError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopFlag()
    node = None
    code = 0
    executor = make_executor(executor_kind)   # needs the initialised context
    try:
        node = make_node()
        executor.add_node(node)
        spin_until(executor, stop, lambda: done(node))
    except ExternalShutdownException:
        pass
    except (ValueError, ParameterException) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            on_exit(node)
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if code == 0 and stop.signal is not None:
        code = 128 + stop.signal
    return code
