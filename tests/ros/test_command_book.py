"""Unit tests of the simulator node's command bookkeeping (lockstep answers, absence, staleness)."""
import math

import numpy as np
import pytest

from epuck_sim.constants import OMEGA_MAX, V_MAX
from epuck_sim.lockstep import (ACCEPTED, CLAMPED, REJECTED, CommandBook, GraceTimer,
                                ready_controllers)


def test_lockstep_waits_for_every_robot_and_matches_answers_by_count():
    book = CommandBook(3, cmd_timeout=0.5)
    assert book.complete()                       # nothing published yet
    book.on_published(0.0)
    assert book.missing().tolist() == [0, 1, 2]
    book.on_command(0, 0.1, 0.0, 0.01)
    book.on_command(2, 0.2, 0.5, 0.01)
    assert not book.complete() and book.missing().tolist() == [1]
    book.on_command(1, 0.15, -0.5, 0.02)
    assert book.complete()
    v, w = book.lockstep_commands()
    assert v.tolist() == [0.1, 0.15, 0.2] and w.tolist() == [0.0, -0.5, 0.5]


def test_a_late_answer_to_an_older_observation_does_not_count_for_the_newer_one():
    book = CommandBook(1, cmd_timeout=0.5)
    book.on_published(0.0)
    book.on_published(0.1)                       # two observations out, no answer yet
    book.on_command(0, 0.1, 0.0, 0.1)            # the answer to the first one
    assert not book.complete()
    book.on_command(0, 0.2, 0.0, 0.2)
    assert book.complete()


def test_a_silent_robot_is_stopped_after_the_wait_timeout_and_no_longer_waited_for():
    book = CommandBook(2, cmd_timeout=0.5)
    book.on_published(0.0)
    book.on_command(0, 0.1, 0.0, 0.0)
    book.on_command(1, 0.2, 1.0, 0.0)
    book.on_published(1.0)
    book.on_command(0, 0.1, 0.0, 1.0)
    assert book.expire(1.5, wait_timeout=1.0) == []        # not yet
    assert book.expire(2.0, wait_timeout=1.0) == [1]
    assert book.complete() and book.timeouts == 1
    v, w = book.lockstep_commands()
    assert v.tolist() == [0.1, 0.0] and w.tolist() == [0.0, 0.0]
    book.on_published(2.1)                       # robot 1 is absent: only robot 0 is awaited
    assert book.missing().tolist() == [0]


def test_a_late_robot_answers_what_it_owes_and_is_waited_for_again_in_step():
    """Marked absent while only slow: its late answer must not count for a newer observation."""
    book = CommandBook(2, cmd_timeout=0.5)
    book.on_published(0.0)
    book.on_command(0, 0.1, 0.0, 0.0)
    assert book.expire(1.0, wait_timeout=1.0) == [1]
    book.on_published(1.0)                       # observation 2; robot 1 still owes observation 1
    book.on_command(1, 0.15, 0.0, 1.1)            # its late answer to observation 1
    assert book.absent[1] and book.returns() == []
    book.on_command(1, 0.24, 0.0, 1.2)            # its answer to observation 2: caught up
    assert not book.absent[1] and book.returns() == [(1, True)]
    book.on_command(0, 0.1, 0.0, 1.2)
    assert book.complete() and book.lockstep_commands()[0].tolist() == [0.1, 0.24]
    book.on_published(1.3)                       # and it is waited for on the next observation
    assert book.missing().tolist() == [0, 1]


def test_a_restarted_robot_that_missed_observations_is_caught_up():
    book = CommandBook(1, cmd_timeout=0.5)
    book.on_published(0.0)
    assert book.expire(1.0, wait_timeout=1.0) == [0] and book.all_absent()
    for k in range(5):                           # stepped with zero commands meanwhile
        book.on_published(1.0 + k)
    book.on_command(0, 0.2, 0.0, 6.0)            # answers observation 6 only (it never saw 1..5)
    assert book.absent[0]
    book.on_published(6.1)
    book.on_command(0, 0.2, 0.0, 6.2)            # its count stays behind: caught up now
    assert not book.absent[0] and book.returns() == [(0, False)] and book.complete()
    book.on_published(6.3)
    assert book.missing().tolist() == [0]


def test_the_wait_timeout_follows_the_answer_latency():
    from epuck_sim.lockstep import AdaptiveTimeout
    t = AdaptiveTimeout(floor=1.0, ceiling=30.0, factor=10.0, quantile=0.99, window=200, every=50)
    for _ in range(200):
        t.add(0.005)
    assert t.timeout == 1.0 and not t.changed_a_lot()           # fast answers: the floor
    for _ in range(200):
        t.add(0.3)
    assert t.timeout == pytest.approx(3.0) and t.changed_a_lot() and not t.changed_a_lot()
    for _ in range(200):
        t.add(10.0)
    assert t.timeout == 30.0                                     # the ceiling
    t2 = AdaptiveTimeout(floor=1.0, ceiling=30.0)
    t2.late_answer(1.7)
    assert t2.timeout == pytest.approx(3.4)                      # a late answer raises it at once
    with pytest.raises(ValueError, match="floor"):
        AdaptiveTimeout(floor=2.0, ceiling=1.0)


def test_non_finite_commands_stop_the_robot_but_count_as_an_answer():
    book = CommandBook(1, cmd_timeout=0.5)
    book.on_published(0.0)
    assert book.on_command(0, math.nan, 0.0, 0.0) == REJECTED
    assert book.complete() and book.rejected == 1
    assert book.lockstep_commands()[0].tolist() == [0.0]


@pytest.mark.parametrize("v, w, expected", [(1e9, 0.0, (V_MAX, 0.0)), (-0.1, 0.5, (0.0, 0.5)),
                                            (0.1, -1e9, (0.1, -OMEGA_MAX)), (0.1, 4.0, (0.1, OMEGA_MAX))])
def test_commands_outside_the_limits_are_clamped_and_counted(v, w, expected):
    book = CommandBook(1, cmd_timeout=0.5)
    book.on_published(0.0)
    assert book.on_command(0, v, w, 0.0) == CLAMPED
    assert book.clamped == 1 and book.complete()
    assert tuple(np.concatenate(book.lockstep_commands()).tolist()) == expected
    assert book.on_command(0, V_MAX, -OMEGA_MAX, 0.1) == ACCEPTED      # the limits themselves are fine
    assert book.clamped == 1


def test_stale_changes_report_a_stop_once_and_the_return():
    book = CommandBook(2, cmd_timeout=0.5)
    assert book.stale_changes(0.0) == ([], [])           # no command yet: not "stopped"
    book.on_command(0, 0.1, 0.0, 1.0)
    assert book.stale_changes(1.2) == ([], [])            # the first command is no "driving again"
    assert book.stale_changes(1.6) == ([0], [])
    assert book.stale_changes(1.7) == ([], [])            # reported once
    book.on_command(0, 0.1, 0.0, 1.8)
    assert book.stale_changes(1.8) == ([], [0])


def test_realtime_commands_older_than_the_timeout_are_zero():
    book = CommandBook(2, cmd_timeout=0.5)
    book.on_command(0, 0.2, 0.3, 10.0)
    book.on_command(1, 0.1, 0.1, 10.4)
    v, w = book.realtime_commands(10.7)
    np.testing.assert_array_equal(v, [0.0, 0.1])
    np.testing.assert_array_equal(w, [0.0, 0.1])
    assert book.stale(10.7).tolist() == [True, False]
    assert CommandBook(1, 0.5).stale(0.0).tolist() == [True]


@pytest.mark.parametrize("n, timeout", [(0, 0.5), (2, 0.0), (2, math.inf)])
def test_bad_construction_is_rejected_with_the_reason(n, timeout):
    with pytest.raises(ValueError, match="num_robots|cmd_timeout"):
        CommandBook(n, timeout)


def test_only_steps_completed_by_answers_are_answer_latencies():
    """A step that ended by a timeout lasted the timeout itself: feeding that into the adaptive
    timeout would raise it (10 x) after every dead robot, so it is not a latency sample."""
    book = CommandBook(2, cmd_timeout=0.5)
    assert book.answer_latency(0.0) is None          # nothing published
    book.on_published(0.0)
    book.on_command(0, 0.1, 0.0, 3.0)
    book.on_command(1, 0.1, 0.0, 3.0)
    assert book.answer_latency(3.0) is None          # the first observation waits for discovery
    book.on_published(3.0)
    book.on_command(0, 0.1, 0.0, 3.02)
    book.on_command(1, 0.1, 0.0, 3.03)
    assert book.answer_latency(3.03) == pytest.approx(0.03)
    book.on_published(4.0)
    book.on_command(0, 0.1, 0.0, 4.01)
    assert book.expire(8.0, wait_timeout=4.0) == [1]
    assert book.complete() and book.answer_latency(8.0) is None
    book.on_published(8.1)                            # robot 1 absent, robot 0 answers: a real latency
    book.on_command(0, 0.1, 0.0, 8.15)
    assert book.answer_latency(8.15) == pytest.approx(0.05)
    book.expire(20.0, wait_timeout=4.0)
    book.on_published(20.1)
    assert book.expire(30.0, wait_timeout=4.0) == [0] and book.all_absent()
    assert book.answer_latency(30.0) is None          # all absent: stepped at the period, no answers


def test_only_a_controller_that_subscribes_every_observed_topic_is_ready():
    policy, monitor, teleop = ("/epuck_0", "policy_node"), ("/", "monitor"), ("/", "teleop")
    controllers = {policy, teleop}                       # both publish cmd_vel
    assert ready_controllers(controllers, [{policy, monitor}, {policy, monitor}]) == {policy}
    assert ready_controllers(controllers, [{policy, monitor}, {monitor}]) == set()   # one topic not yet
    assert ready_controllers(set(), [{monitor}]) == set()                           # a monitor alone
    unknown = ("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_")        # nodes not discovered yet look alike
    assert ready_controllers({unknown}, [{unknown}]) == set()


def test_grace_timer_expires_once_per_key():
    timer = GraceTimer(2.0)
    assert not timer.expired("/a", 10.0) and not timer.expired("/a", 11.9)
    assert timer.expired("/a", 12.0) and timer.newly_expired() == ["/a"]
    assert timer.expired("/a", 12.1) and timer.newly_expired() == []
