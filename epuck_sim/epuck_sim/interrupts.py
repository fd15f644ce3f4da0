"""Ctrl-C and SIGTERM for the long-running commands: one exception, delivered until handled.

A signal handler's exception is raised wherever the main thread happens to be, and some places
swallow it: measured once, a KeyboardInterrupt landed in a pymunk garbage-collection callback
during PPO, where Python only prints "Exception ignored", and the run went on. So after the
first signal a daemon thread sends it again to the main thread every `redeliver_s` seconds
until the command says it has it (`caught()`). A real signal (not `_thread.interrupt_main`)
also ends a blocking call such as a sleep.

`Interrupted` subclasses KeyboardInterrupt, so code that cleans up on Ctrl-C does so on SIGTERM
too; its `exit_code` is the shell's convention, 128 + the signal number (130 SIGINT, 143
SIGTERM). No ROS: swarm-train, swarm-eval, swarm-irl and trainer_node share it.
"""
from __future__ import annotations

import signal
import threading
from types import FrameType
from typing import Any, Callable, Sequence

Handler = Callable[[int, "FrameType | None"], Any] | int | None


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM reached the main thread."""

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


class StopSignals:
    """Context manager: the given signals raise `Interrupted` in the main thread, again every
    `redeliver_s` s until `caught()`; the previous handlers are restored on exit.

    Outside the main thread (where Python cannot install handlers) it does nothing.
    """

    def __init__(self, signals: Sequence[int] = (signal.SIGINT, signal.SIGTERM), redeliver_s: float = 1.0) -> None:
        if not redeliver_s > 0:
            raise ValueError(f"StopSignals: redeliver_s must be > 0 (got {redeliver_s})")
        self.signals = tuple(signals)
        self.redeliver_s = float(redeliver_s)
        self._caught = threading.Event()
        self._first: int | None = None
        self._previous: dict[int, Handler] = {}

    def __enter__(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():
            for s in self.signals:
                self._previous[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: Any) -> bool:
        self._caught.set()
        for s, previous in self._previous.items():
            signal.signal(s, previous if previous is not None else signal.SIG_DFL)
        self._previous.clear()
        return False

    def caught(self) -> None:
        """The command has the exception: stop delivering it (later signals are ignored)."""
        self._caught.set()

    def _handler(self, signum: int, _frame: FrameType | None) -> None:
        if self._caught.is_set():
            return
        if self._first is None:
            self._first = signum
            threading.Thread(target=self._redeliver, daemon=True, name="stop-signal-redeliver").start()
        raise Interrupted(self._first)

    def _redeliver(self) -> None:
        main = threading.main_thread().ident
        assert main is not None and self._first is not None
        while not self._caught.wait(self.redeliver_s):
            signal.pthread_kill(main, self._first)
