"""What counts as bad input for the swarm-irl commands (one line, exit 2) rather than a bug.

Shared by the command line (cli) and the worker processes that run its settings side by side
(settings_pool), which must report a run's bad input the same way.
"""
from __future__ import annotations

__all__ = ["UsageError", "REDELIVER_S", "user_errors"]

#: seconds between deliveries of a Ctrl-C or SIGTERM that has not reached main() yet (longer
#: than the rounds need to record "interrupted after round k" on the way out)
REDELIVER_S = 3.0


class UsageError(Exception):
    """A problem with the command line or its paths; printed as one line, exit 2."""


def user_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean bad input (flags, paths, bags), printed as one line with exit 2.
    Anything else is a bug and keeps its traceback. (The bag modules load rclpy's
    serialization, so they are imported here, not when `swarm-irl --help` starts.)"""
    from .bags.schemas import SchemaError
    from .bags.writer import BagError
    return (UsageError, ValueError, OSError, BagError, SchemaError)
