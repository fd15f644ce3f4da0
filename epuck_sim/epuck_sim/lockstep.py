"""Per-robot command bookkeeping of the simulator node (the lockstep and realtime protocols).

Pure Python and numpy, no ROS, so the protocol is unit-tested without a graph.

Lockstep: the simulator publishes one observation per robot, then waits until every robot has
answered it with one command. Twist carries no stamp, so answers are matched by *count*: a
policy node publishes exactly one command per complete observation, hence robot i has
answered observation k once it has sent k commands in total. A late answer to an older
observation therefore never counts for a newer one. A robot that does not answer within the
wait timeout is marked absent: it gets a zero command (it stops) and is not waited for, so one
dead policy node costs one timeout, not one per step. Its commands keep being counted: a
robot that was only slow answers the observations it owes and is waited for again once it has
caught up (so its later commands still answer the right observations); a robot whose count
stays behind while it answers the new observations (a restarted policy node never saw the
ones it missed) is caught up at its second such command.
When every robot is absent the simulator keeps stepping them with zero commands (at the
control period, see sim_node); a robot that answers again is waited for from then on.

The wait timeout follows the measured answer latency (:class:`AdaptiveTimeout`): a high
quantile of the recent steps' latencies times a factor, between a floor and a ceiling, so a
loaded machine does not get healthy robots marked absent while a dead one still costs seconds,
not minutes.

Realtime: the simulator steps on a wall-clock timer with each robot's latest command; a robot
whose latest command is older than the command timeout stops (:meth:`CommandBook.stale_changes`
tells the node when a robot stops or drives again, so it can say so).

Every command is checked against the contract's limits (v in [0, V_MAX] m/s, |omega| <=
OMEGA_MAX rad/s): a command outside them is clamped and counted (``clamped``), a non-finite one
stops the robot and is counted (``rejected``); :meth:`CommandBook.on_command` says which, so the
node can warn instead of driving a different command than the one sent without a word.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from .constants import OMEGA_MAX, V_MAX

ACCEPTED, CLAMPED, REJECTED = "accepted", "clamped", "rejected"
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"   # rmw's name of an endpoint whose node is not discovered yet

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
        self.expired_since_publish = False   # a robot timed out on the latest observation
        self.rejected = 0
        self.clamped = 0
        self.timeouts = 0
        self.returned: list[tuple[int, bool]] = []   # (robot, was only late) back since the last returns()
        self.absent_since = np.zeros(num_robots)      # wall time a robot was marked absent
        self._deficit = np.zeros(num_robots, dtype=np.int64)
        self._stuck = np.zeros(num_robots, dtype=np.int64)
        self._was_stale = np.zeros(num_robots, dtype=bool)  # stopped for a stale command (not: never had one)

    # -- events ----------------------------------------------------------------------------
    def on_published(self, now: float) -> None:
        """One observation was published to every robot at wall time `now` (s)."""
        self.published += 1
        self.publish_time = now
        self.expired_since_publish = False

    def on_command(self, robot: int, v: float, w: float, now: float) -> str:
        """Record a command of `robot`; it counts as an answer whatever its values.

        Returns ACCEPTED; CLAMPED when v or omega lay outside the limits (the clamped command
        is kept); REJECTED when a value was not finite (the robot stops).
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            status = REJECTED
            self.latest[robot] = 0.0
            self.rejected += 1
        else:
            cv, cw = min(max(v, 0.0), V_MAX), min(max(w, -OMEGA_MAX), OMEGA_MAX)
            status = ACCEPTED if (cv == v and cw == w) else CLAMPED
            if status == CLAMPED:
                self.clamped += 1
            self.latest[robot] = (cv, cw)
        self.last_time[robot] = now
        self.answers[robot] += 1
        if self.absent[robot]:
            deficit = self.published - int(self.answers[robot])
            if deficit <= 0:                 # it was late, and has answered what it owed
                self._return(robot, late=True)
            else:
                self._stuck[robot] = self._stuck[robot] + 1 if deficit >= self._deficit[robot] else 0
                self._deficit[robot] = deficit
                if self._stuck[robot] >= 2:  # answering new observations only: it missed the others
                    self.answers[robot] = self.published
                    self._return(robot, late=False)
        return status

    def _return(self, robot: int, late: bool) -> None:
        self.absent[robot] = False
        self._stuck[robot] = 0
        self.returned.append((robot, late))

    # -- lockstep --------------------------------------------------------------------------
    def missing(self) -> np.ndarray:
        """Indices of present robots that have not answered the latest observation yet."""
        return np.flatnonzero(~self.absent & (self.answers < self.published))

    def all_absent(self) -> bool:
        """No robot is waited for (every one timed out and has not answered since)."""
        return bool(self.absent.all())

    def returns(self) -> list[tuple[int, bool]]:
        """(robot, it was only late) of the robots waited for again since the last call."""
        out, self.returned = self.returned, []
        return out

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
            self.absent_since[i] = now
            self._deficit[i] = self.published - self.answers[i]
            self._stuck[i] = 0
            self.latest[i] = 0.0
        self.timeouts += int(late.size)
        if late.size:
            self.expired_since_publish = True
        return [int(i) for i in late]

    def answer_latency(self, now: float) -> float | None:
        """Wall s from the latest publish to `now`, if that is an answer latency of this machine.

        None when the step was not completed by answers alone: nothing published yet, the first
        observation (its answers wait for discovery and the arena description), a robot that
        timed out on it (the wait then lasted the timeout itself, and feeding that back would
        raise the timeout after every dead robot), or every robot absent.
        """
        if self.published <= 1 or self.expired_since_publish or self.all_absent():
            return None
        return now - self.publish_time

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

    def stale_changes(self, now: float) -> tuple[list[int], list[int]]:
        """(robots stopped for a stale command since the last call, robots driving again).

        Only a robot that had commands and lost them is reported as stopped; a robot that has
        not sent its first command yet is neither.
        """
        stale = self.stale(now) & np.isfinite(self.last_time)
        stopped = np.flatnonzero(stale & ~self._was_stale)
        resumed = np.flatnonzero(~stale & self._was_stale)
        self._was_stale = stale
        return [int(i) for i in stopped], [int(i) for i in resumed]


def ready_controllers(controllers: set[tuple[str, str]], readers: list[set[tuple[str, str]]]) -> set[tuple[str, str]]:
    """The controllers (nodes publishing a robot's cmd_vel, as (namespace, name)) that also
    subscribe every one of the robot's observed topics (`readers`: the subscribing nodes of
    each). Only these may start a lockstep run: a monitor that subscribes the sensors without
    answering, or a controller whose sensor subscriptions are not there yet, would leave the
    first observation unanswered. An endpoint whose node is not known yet (rmw reports
    UNKNOWN_NODE_NAME until the participant's node list arrives; every such endpoint then
    looks alike) identifies no controller."""
    ready = {c for c in controllers if c[1] != UNKNOWN_NODE_NAME}
    for nodes in readers:
        ready &= nodes
    return ready


class GraceTimer:
    """Per key, the wall time it was first seen waiting; expired once it waited `grace` s."""

    def __init__(self, grace: float) -> None:
        self.grace = grace
        self._since: dict[str, float] = {}
        self._expired: set[str] = set()
        self._new: list[str] = []

    def expired(self, key: str, now: float) -> bool:
        """True once `key` has been asked about for `grace` s (reported once by newly_expired)."""
        if key in self._expired:
            return True
        since = self._since.setdefault(key, now)
        if now - since >= self.grace:
            self._expired.add(key)
            self._new.append(key)
            return True
        return False

    def newly_expired(self) -> list[str]:
        out, self._new = self._new, []
        return out


class AdaptiveTimeout:
    """The lockstep wait timeout from the measured answer latency.

    timeout = min(ceiling, max(floor, factor * q)), q the `quantile` of the latencies (wall s
    from publishing an observation to its last answer) of the last `window` steps, recomputed
    every `every` steps. Until `every` steps are measured the timeout is the floor.
    """

    def __init__(self, floor: float, ceiling: float, factor: float = 10.0, quantile: float = 0.99,
                 window: int = 2000, every: int = 50) -> None:
        if not (0 < floor <= ceiling and math.isfinite(ceiling)):
            raise ValueError(f"AdaptiveTimeout: need 0 < floor <= ceiling < inf (got {floor}, {ceiling})")
        if not (factor >= 1 and 0 < quantile <= 1 and window >= every >= 1):
            raise ValueError(f"AdaptiveTimeout: bad factor {factor}, quantile {quantile}, "
                             f"window {window} or every {every}")
        self.floor, self.ceiling, self.factor, self.quantile = float(floor), float(ceiling), factor, quantile
        self.every = every
        self.latencies: deque[float] = deque(maxlen=window)
        self.timeout = self.floor
        self.late_floor = 0.0             # twice the longest answer that came after a timeout
        self.logged = self.floor          # the value last reported by changed_a_lot()
        self.max_latency = 0.0
        self._since = 0

    def add(self, latency: float) -> None:
        """One step's answer latency (s)."""
        self.latencies.append(latency)
        self.max_latency = max(self.max_latency, latency)
        self._since += 1
        if self._since >= self.every:
            self._since = 0
            self._update()

    def _update(self) -> None:
        q = float(np.quantile(np.fromiter(self.latencies, dtype=np.float64), self.quantile)) if self.latencies else 0.0
        self.timeout = min(self.ceiling, max(self.floor, self.factor * q, self.late_floor))

    def late_answer(self, latency: float) -> None:
        """A robot marked absent answered after all, `latency` s after the observation: the
        timeout was too short for this machine; it becomes at least twice that from now on."""
        self.max_latency = max(self.max_latency, latency)
        self.late_floor = max(self.late_floor, 2.0 * latency)
        self._update()

    def changed_a_lot(self, ratio: float = 1.5) -> bool:
        """True once per change by more than `ratio` since the last report (for a log line)."""
        if self.timeout > self.logged * ratio or self.timeout * ratio < self.logged:
            self.logged = self.timeout
            return True
        return False

    def quantiles(self) -> dict[str, float]:
        """p50 / p99 / max of the recent latencies, in ms (statistics)."""
        lat = np.fromiter(self.latencies, dtype=np.float64) if self.latencies else np.zeros(1)
        return {"answer_latency_p50_ms": float(np.percentile(lat, 50) * 1e3),
                "answer_latency_p99_ms": float(np.percentile(lat, 99) * 1e3),
                "answer_latency_max_ms": float(self.max_latency * 1e3)}
