"""Per-robot command bookkeeping of the simulator node (the lockstep and realtime protocols).

Pure Python and numpy, no ROS, so the protocol is unit-tested without a graph.

Lockstep: the simulator publishes one observation per robot, then waits until every robot has
answered it with one command. Twist carries no stamp, so answers are matched by *count*: a
policy node publishes exactly one command per complete observation, hence robot i has
answered observation k once it has sent k commands in total. A late answer to an older
observation therefore never counts for a newer one. A robot that does not answer within the
wait timeout is marked absent: it gets a zero command (it stops) and is not waited for until
it sends a command again, so one dead policy node costs one timeout, not one per step.

Realtime: the simulator steps on a wall-clock timer with each robot's latest command; a robot
whose latest command is older than the command timeout stops.
"""
from __future__ import annotations

import math

import numpy as np


class CommandBook:
    """Latest (v, omega) per robot, answer counting, absence and staleness."""

    def __init__(self, num_robots: int, cmd_timeout: float) -> None:
        if num_robots < 1:
            raise ValueError(f"CommandBook: num_robots must be >= 1 (got {num_robots})")
        if not (cmd_timeout > 0 and math.isfinite(cmd_timeout)):
            raise ValueError(f"CommandBook: cmd_timeout must be a positive number of seconds (got {cmd_timeout})")
        self.num_robots = num_robots
        self.cmd_timeout = float(cmd_timeout)
        self.latest = np.zeros((num_robots, 2), dtype=np.float64)
        self.last_time = np.full(num_robots, -math.inf)
        self.answers = np.zeros(num_robots, dtype=np.int64)
        self.absent = np.zeros(num_robots, dtype=bool)
        self.published = 0
        self.publish_time = -math.inf
        self.rejected = 0
        self.timeouts = 0

    # -- events ----------------------------------------------------------------------------
    def on_published(self, now: float) -> None:
        """One observation was published to every robot at wall time `now` (s)."""
        self.published += 1
        self.publish_time = now

    def on_command(self, robot: int, v: float, w: float, now: float) -> bool:
        """Record a command of `robot`; non-finite values count as an answer but stop the robot.

        Returns False when the values were rejected (not finite).
        """
        ok = math.isfinite(v) and math.isfinite(w)
        if ok:
            self.latest[robot] = (v, w)
        else:
            self.latest[robot] = 0.0
            self.rejected += 1
        self.last_time[robot] = now
        if self.absent[robot]:
            # Back after an absence: count this command as the answer to the current observation.
            self.absent[robot] = False
            self.answers[robot] = self.published
        else:
            self.answers[robot] += 1
        return ok

    # -- lockstep --------------------------------------------------------------------------
    def missing(self) -> np.ndarray:
        """Indices of present robots that have not answered the latest observation yet."""
        return np.flatnonzero(~self.absent & (self.answers < self.published))

    def complete(self) -> bool:
        """Every present robot has answered the latest observation."""
        # Called on every command: plain Python over the few robots beats numpy's call overhead.
        published = self.published
        return all(absent or answers >= published
                   for absent, answers in zip(self.absent.tolist(), self.answers.tolist()))

    def expire(self, now: float, wait_timeout: float) -> list[int]:
        """Mark robots absent that have not answered within `wait_timeout` s of the publish.

        Their commands become zero and their answer count is caught up, so they are not waited
        for. Returns the robots marked absent now (empty if the wait has not timed out).
        """
        if now - self.publish_time < wait_timeout:
            return []
        late = self.missing()
        for i in late:
            self.absent[i] = True
            self.answers[i] = self.published
            self.latest[i] = 0.0
        self.timeouts += int(late.size)
        return [int(i) for i in late]

    def lockstep_commands(self) -> tuple[np.ndarray, np.ndarray]:
        """(v, omega) of every robot for the next lockstep step; absent robots get zero."""
        cmd = np.where(self.absent[:, None], 0.0, self.latest)
        return cmd[:, 0].copy(), cmd[:, 1].copy()

    # -- realtime --------------------------------------------------------------------------
    def realtime_commands(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """(v, omega) of every robot at wall time `now`; commands older than cmd_timeout are zero."""
        stale = (now - self.last_time) > self.cmd_timeout
        cmd = np.where(stale[:, None], 0.0, self.latest)
        return cmd[:, 0].copy(), cmd[:, 1].copy()

    def stale(self, now: float) -> np.ndarray:
        """Boolean mask of robots whose latest command is older than cmd_timeout."""
        return (now - self.last_time) > self.cmd_timeout
