"""CompletenessTracker: expected counts from stamps, the episode grid, lockstep, restarts."""
import json

import pytest

from epuck_sim import ros_contract as rc
from irl_trainer.bags import completeness as cm

P = 64_000_000          # control period in ns


def _tracker(robots=("epuck_0", "epuck_1")) -> cm.CompletenessTracker:
    return cm.CompletenessTracker(rc.recorded_topics(list(robots)))


def _step(tr, name: str, k: int, skip=(), stamp=None, t=0) -> None:
    """One step of robot `name`: 11 stamped sensors + task_flag, minus the `skip` topics."""
    for topic in rc.robot_topics(name).sensors():
        if topic in skip:
            continue
        stamped = tr.is_stamped(topic)
        tr.on_message(topic, t or k, (k * P if stamp is None else stamp) if stamped else None)


def _desc(mode=None, start=0, steps=100) -> dict:
    extra = {"mode": mode} if mode else {}
    return rc.build_description("searching", ["epuck_0", "epuck_1"], [[0, 0]], (1, 1), 0.25, 0,
                                0, 0.064, steps, **{rc.EPISODE_START_STAMP_KEY: start}, **extra)


def test_complete_recording_counts_exactly():
    tr = _tracker()
    for k in range(20):
        for name in ("epuck_0", "epuck_1"):
            _step(tr, name, k)
    s = tr.summary()
    assert s["format"] == cm.FORMAT and s["complete"] and s["restarts"] == []
    assert s["topics"]["/epuck_1/ls3"] == {"received": 20, "expected": 20}
    assert s["topics"]["/epuck_0/cmd_vel"] == {"received": 0, "expected": 0}
    assert cm.describe_loss(s) == "no messages lost"
    assert cm.loads(cm.dumps(s)) == s


def test_a_message_missing_on_one_topic_is_counted_from_the_other_topics():
    tr = _tracker()
    for k in range(20):
        _step(tr, "epuck_0", k, skip={"/epuck_0/ls5"} if k in (3, 4, 9) else ())
        _step(tr, "epuck_1", k)
    s = tr.summary()
    assert not s["complete"]
    assert s["topics"]["/epuck_0/ls5"] == {"received": 17, "expected": 20}
    assert cm.lost_by_topic(s) == {"/epuck_0/ls5": 3}
    assert "3 messages lost on robots epuck_0: /epuck_0/ls5 3" == cm.describe_loss(s)


def test_late_start_and_early_end_are_not_losses():
    tr = _tracker(["epuck_0"])
    for k in range(50, 60):           # the recorder joined at step 50
        _step(tr, "epuck_0", k)
    tr.on_description(_desc(), 0)     # the latched description says the episode began at 0
    assert tr.summary()["complete"]


def test_step_lost_on_every_topic_needs_the_description_grid():
    tr = _tracker(["epuck_0"])
    for k in range(30):
        if k != 12:
            _step(tr, "epuck_0", k)
    assert tr.summary()["complete"]           # nothing in the stamps reveals it
    tr.on_description(_desc(), 0)
    s = tr.summary()
    assert s["topics"]["/epuck_0/ls0"] == {"received": 29, "expected": 30}
    assert s["topics"]["/epuck_0/task_flag"] == {"received": 29, "expected": 30}


def test_grid_respects_episode_boundaries_and_off_grid_clocks():
    tr = _tracker(["epuck_0"])
    tr.on_description(_desc(steps=10, start=0), 0)
    for k in range(11):                        # episode 0: 11 observations, stamps 0..10
        _step(tr, "epuck_0", k)
    tr.on_description(_desc(steps=10, start=12 * P), 1)   # next episode skips one period
    for k in range(12, 20):
        _step(tr, "epuck_0", k)
    assert tr.summary()["complete"]            # stamp 11 is the skipped period, not a loss
    off = _tracker(["epuck_0"])
    off.on_description(_desc(steps=100, start=0), 0)
    for k in (0, 1, 5):                        # a driver whose stamps are not on the grid
        _step(off, "epuck_0", k, stamp=k * P + 1234)
    assert off.summary()["complete"]


def test_lockstep_steps_are_shared_by_all_robots():
    tr = _tracker()
    for k in range(10):
        _step(tr, "epuck_0", k)
        if k not in (4, 5):                   # robot 1 lost two whole steps
            _step(tr, "epuck_1", k)
    assert tr.summary()["complete"]           # per robot, nothing reveals it
    tr.on_description(_desc(mode="lockstep", steps=1000), 0)
    lost = cm.lost_by_topic(tr.summary())
    assert lost["/epuck_1/ls0"] == 2 and lost["/epuck_1/task_flag"] == 2
    assert not any(t.startswith("/epuck_0/") for t in lost)


def test_restart_is_recorded_once_and_counting_goes_on():
    tr = _tracker()
    restarts = []
    for k in range(10):
        for name in ("epuck_0", "epuck_1"):
            _step(tr, name, k)
    for k in range(5):                         # the simulator restarted: stamps from 0 again
        for name in ("epuck_0", "epuck_1"):
            for topic in rc.robot_topics(name).sensors():
                r = tr.on_message(topic, 1000 + k, k * P if tr.is_stamped(topic) else None)
                if r is not None:
                    restarts.append(r)
    assert len(restarts) == 1
    s = tr.summary()
    assert s["restarts"] == [{"log_time_ns": 1000, "stamp_before_ns": 9 * P, "stamp_after_ns": 0}]
    assert s["complete"] and s["topics"]["/epuck_1/ls7"] == {"received": 15, "expected": 15}
    # a description whose episode start goes back joins the same restart, or makes the next
    tr2 = _tracker(["epuck_0"])
    tr2.on_description(_desc(start=50 * P), 0)
    assert tr2.on_description(_desc(start=0), 5) is not None
    assert tr2.on_message("/epuck_0/ls0", 6, 0) is None      # already known
    assert len(tr2.restarts) == 1


def test_steps_without_a_command_are_counted_but_do_not_make_the_recording_incomplete():
    """A cmd_vel per answered step; a shortfall (lost, or not answered) is reported apart."""
    tr = _tracker()
    for k in range(30):
        for name in ("epuck_0", "epuck_1"):
            _step(tr, name, k)
        tr.on_message("/epuck_0/cmd_vel", k)
        if not 10 <= k < 20:                 # robot 1's policy was away for 10 steps
            tr.on_message("/epuck_1/cmd_vel", k)
    s = tr.summary()
    assert s["complete"]
    assert s["commands"] == {"/epuck_0/cmd_vel": {"received": 30, "steps": 30},
                             "/epuck_1/cmd_vel": {"received": 20, "steps": 30}}
    assert cm.unanswered_steps(s) == {"/epuck_1/cmd_vel": 10}
    text = cm.describe_commands(s)
    assert text is not None and text.startswith("10 steps have no cmd_vel in the recording: "
                                                "/epuck_1/cmd_vel 10 of 30")
    assert "commands" not in tr.summary(final=False)
    assert cm.loads(cm.dumps(s)) == s
    # the last step's command may come after the recording stopped: one short is no report
    s["commands"]["/epuck_1/cmd_vel"]["received"] = 29
    assert cm.describe_commands(s) is None and cm.unanswered_steps(s) == {}
    # a summary written before the section existed reads as before
    del s["commands"]
    assert cm.loads(cm.dumps(s)) == s and cm.describe_commands(s) is None


def test_loads_names_bad_summaries():
    with pytest.raises(ValueError, match="format"):
        cm.loads(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="restarts"):
        cm.loads(json.dumps({"format": cm.FORMAT, "topics": {}, "restarts": 3, "complete": True}))
    with pytest.raises(ValueError, match="commands"):
        cm.loads(json.dumps({"format": cm.FORMAT, "topics": {}, "restarts": [], "complete": True,
                             "commands": {"/epuck_0/cmd_vel": {"received": "3"}}}))


def test_compaction_keeps_the_counts_and_bounds_memory():
    """Settling old steps gives the same counts as keeping every stamp, also for a topic whose
    messages arrive long after the others (a stalled DDS reader releasing its samples)."""
    lagging = "/epuck_1/ls7"

    def feed(tr, compact_every=0):
        tr.on_description(_desc(mode="lockstep", steps=1000), 0)
        for k in range(300):
            _step(tr, "epuck_0", k, skip={"/epuck_0/ls2"} if k in (10, 150) else ())
            _step(tr, "epuck_1", k, skip={"/epuck_1/pose", lagging} if k == 299 else {lagging})
            if compact_every and k % compact_every == 0:
                tr.compact(50 * P)
        for k in range(299):                      # the lagging topic, all but its last step
            tr.on_message(lagging, 1000 + k, k * P)
        return tr
    plain, packed = feed(_tracker()), feed(_tracker(), compact_every=20)
    assert packed.summary() == plain.summary()
    assert packed.memory_items() <= 40
    assert cm.lost_by_topic(packed.summary()) == {"/epuck_0/ls2": 2, "/epuck_1/pose": 1, lagging: 1}


def test_memory_does_not_grow_with_the_recording():
    """Two robots, realtime, losses on single topics, 12 000 steps in 4 episodes: the counting
    holds a fixed number of integers (runs, episode starts), not one per stamp."""
    tr = _tracker()
    sizes = []
    for k in range(12_000):
        if k % 3000 == 0:
            tr.on_description(_desc(start=k * P, steps=2999), k)
        for name in ("epuck_0", "epuck_1"):
            _step(tr, name, k, skip={f"/{name}/ls{k % 8}"} if k % 97 == 0 else ())
        if k % 500 == 499:
            tr.compact(100 * P)
            sizes.append(tr.memory_items())
    assert max(sizes) <= 40 and sizes[-1] <= sizes[3], sizes
    lost = cm.lost_by_topic(tr.summary())
    assert sum(lost.values()) == 2 * len(range(0, 12_000, 97)), lost
