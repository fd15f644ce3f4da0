"""The loader splits a bag at simulator restarts, also when the restart step reached the
recorder on some topics only (issue: the whole recording was refused).

The bags are written message by message as the recorder writes them, and the recorder's own
completeness tracker (the code recorder_node runs) marks the restarts into custom_data.
"""
import json
import logging

import numpy as np
import pytest

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagWriter
from irl_trainer.bags import completeness as cm
from irl_trainer.data import LoaderError, load_demonstrations

PERIOD = 64_000_000
STEPS = 10                                   # episode_steps: a full episode has 11 stamps
ROBOTS = rc.robot_names(3)
LOST = tuple(f"/epuck_1/ls{i}" for i in range(8)) + ("/epuck_1/pose", "/epuck_1/task_flag")


def _desc(episode: int, start: int) -> dict:
    return rc.build_description("searching", ROBOTS, [[0.2, -0.3]], (1.0, 1.0), 0.25, 5, episode,
                                PERIOD / 1e9, STEPS, software={"test": "1"}, mode="lockstep",
                                **{rc.EPISODE_START_STAMP_KEY: start})


def _raw(run: int, k: int, j: int) -> list[float]:
    return [float((run * 1000 + k * 10 + j * 3 + i) % 4096) for i in range(8)]


def _recording(path, runs, drop=lambda run, k, topic: False, stamp_at=None, recorder=True,
               extra_marks=()):
    """A lockstep simulator recorded live: each run is a list of (episode, steps) started at
    stamp 0 (the process restarts between runs, down for 3 s); an episode's first stamp
    skips one period. drop(run, k, topic): a message the recorder never got. stamp_at
    {(run, k, topic): stamp} overrides one stamp. recorder: write the tracker's summary."""
    topics = rc.recorded_topics(ROBOTS)
    tracker = cm.CompletenessTracker(topics)
    log = 10 ** 9
    with BagWriter(path, topics) as w:
        def write(topic, msg, stamp=None):
            w.write(topic, msg, log)
            tracker.on_message(topic, log, stamp)

        for run, episodes in enumerate(runs):
            index = 0
            for n_ep, (episode, length) in enumerate(episodes):
                if n_ep:
                    index += 1                                 # the period skipped at a start
                desc = _desc(episode, index * PERIOD)
                write(rc.DESCRIPTION_TOPIC, rc.description_message(desc))
                tracker.on_description(desc, log)
                write(rc.EPISODE_TOPIC, rc.episode_message(episode))
                log += 1000
                for k in range(length):
                    stamp = index * PERIOD
                    for j, name in enumerate(ROBOTS):
                        msgs = rc.robot_step_messages(name, _raw(run, k, j), (0.1 * j, 0.0, 0.0),
                                                      k % 3 == 0, stamp)
                        for topic, msg in msgs.items():
                            if drop(run, k, topic):
                                continue
                            s = (stamp_at or {}).get((run, k, topic), stamp)
                            if s != stamp:
                                msg.header.stamp = rc.ns_to_stamp(s)
                            write(topic, msg, s if tracker.is_stamped(topic) else None)
                            log += 1000
                    index += 1
                    log += PERIOD
            log += 3 * 10 ** 9                                # down, then respawned
        summary = tracker.summary()
        summary["restarts"] += [dict(m) for m in extra_marks]
        w.close(custom_data={cm.CUSTOM_DATA_KEY: cm.dumps(summary)} if recorder else None)
    return summary


def _restart_step_lost(run, k, topic):
    return run == 1 and k == 0 and topic in LOST


@pytest.mark.parametrize("recorder", [True, False], ids=["recorder_marks", "other_recorder"])
@pytest.mark.parametrize("invalid", ["refuse", "drop"])
def test_restart_step_lost_on_ten_topics_of_one_robot(tmp_path, caplog, recorder, invalid):
    """The issue's bag: SIGKILL in episode 1, restart, step 0 of the new run lost on 10 of
    epuck_1's topics. Only that step of epuck_1 is lost; every episode is kept."""
    summary = _recording(tmp_path / "b", [[(0, 11), (1, 5)], [(0, 11)]], drop=_restart_step_lost,
                         recorder=recorder)
    assert len(summary["restarts"]) == 1 and cm.lost_by_topic(summary) == {t: 1 for t in LOST}
    with caplog.at_level(logging.WARNING, logger="irl_trainer.data"):
        demos = load_demonstrations([tmp_path / "b"], invalid=invalid)
    acc = demos.accounts[0]
    assert acc.restarts == [{"log_time_ns": acc.restarts[0]["log_time_ns"],
                             "stamp_before_ns": 16 * PERIOD, "stamp_after_ns": 0,
                             "recorder_marked": recorder}]
    assert acc.invalid == {} and acc.ignored_restart_marks == []
    got = [(t.episode, t.robot_name, len(t), t.complete) for t in demos.trajectories]
    assert got == [(0, "epuck_0", 11, True), (0, "epuck_1", 11, True), (0, "epuck_2", 11, True),
                   (1, "epuck_0", 5, False), (1, "epuck_1", 5, False), (1, "epuck_2", 5, False),
                   (2, "epuck_0", 11, True), (2, "epuck_1", 10, True), (2, "epuck_2", 11, True)]
    after = demos.trajectories[7]                      # epuck_1 after the restart
    np.testing.assert_array_equal(after.stamps_ns, np.arange(1, 11) * PERIOD)
    np.testing.assert_array_equal(after.raw_light, [_raw(1, k, 1) for k in range(1, 11)])
    np.testing.assert_array_equal(after.flags, np.arange(1, 11) % 3 == 0)
    # the account says which step is lost and why; the log says it too
    r1 = acc.robots["epuck_1"]
    assert (r1.absent, r1.incomplete, r1.invalid, r1.found) == (1, 0, 0, 26)
    assert r1.dropped == [{"why": "absent", "run": 1, "stamp_ns": 0,
                           "missing": [f"/epuck_1/ls{i}" for i in range(8)]}]
    assert acc.robots["epuck_0"].absent == 0 and acc.robots["epuck_0"].dropped == []
    assert acc.lost == {f"/epuck_1/ls{i}": 1 for i in range(8)}
    assert "1 steps lost on all 8 light sensors of a robot" in acc.summary()
    assert "robot epuck_1: 1 step(s) not loaded: 1 lost on all 8 light topics" in caplog.text
    assert "run 1 stamp 0 ns" in caplog.text and "restarted" in caplog.text
    assert json.loads(json.dumps(demos.to_dict()))["bags"][0]["robots"]["epuck_1"]["absent"] == 1


def test_restart_step_lost_on_some_light_topics_drops_only_that_step(tmp_path, caplog):
    """Step 0 after the restart lost on ls1 and ls2 of epuck_1 only: that step lacks two
    sensors and is dropped as incomplete, the rest of the run loads."""
    lost = ("/epuck_1/ls1", "/epuck_1/ls2")
    _recording(tmp_path / "b", [[(0, 11)], [(0, 11)]],
               drop=lambda run, k, topic: run == 1 and k == 0 and topic in lost)
    with caplog.at_level(logging.WARNING, logger="irl_trainer.data"):
        acc = load_demonstrations([tmp_path / "b"]).accounts[0]
    assert len(acc.restarts) == 1 and acc.restarts[0]["recorder_marked"]
    r1 = acc.robots["epuck_1"]
    assert (r1.incomplete, r1.absent, r1.found) == (1, 0, 21)
    assert r1.dropped == [{"why": "incomplete", "run": 1, "stamp_ns": 0, "missing": list(lost)}]
    assert acc.lost == {t: 1 for t in lost}
    assert "without all 8 light sensors (run 1 stamp 0 ns: ls1, ls2 missing)" in caplog.text


def test_a_single_stamp_going_back_is_no_restart_though_the_recorder_marked_one(tmp_path, caplog):
    """The recorder marks any stamp going back as a restart; one bad stamp on one topic is
    an invalid value: refused naming it, or dropped, and the recorder's mark is set aside."""
    _recording(tmp_path / "b", [[(0, 11)]], stamp_at={(0, 7, "/epuck_2/ls5"): 3 * PERIOD})
    with pytest.raises(LoaderError, match=r"topic /epuck_2/ls5: message 7: stamp 192000000 ns goes "
                                          r"back from 384000000 ns within the run .*--invalid drop"):
        load_demonstrations([tmp_path / "b"])
    with caplog.at_level(logging.WARNING, logger="irl_trainer.data"):
        acc = load_demonstrations([tmp_path / "b"], invalid="drop").accounts[0]
    assert acc.restarts == [] and acc.invalid == {"/epuck_2/ls5": 1}
    assert [m["stamp_after_ns"] for m in acc.ignored_restart_marks] == [3 * PERIOD]
    assert "the recorder marked a restart" in caplog.text and "not split there" in caplog.text
    assert acc.robots["epuck_2"].incomplete == 1 and acc.robots["epuck_2"].found == 10


def test_restarts_without_the_restart_step_anywhere_and_twice(tmp_path):
    """Two restarts; at the second the restart step is lost on every topic (no stamp goes
    back to the run's first stamp anywhere): still two splits, nothing refused."""
    _recording(tmp_path / "b", [[(0, 11)], [(0, 11)], [(0, 12)]],
               drop=lambda run, k, topic: run == 2 and k == 0 and rc.parse_robot_topic(topic))
    acc = load_demonstrations([tmp_path / "b"]).accounts[0]
    assert [(r["stamp_before_ns"], r["stamp_after_ns"]) for r in acc.restarts] == \
        [(10 * PERIOD, 0), (10 * PERIOD, PERIOD)]
    assert acc.episodes == 3 and acc.complete_episodes == 3
    assert all(a.found == 33 and a.absent == 0 for a in acc.robots.values())


def test_split_runs_confirms_candidates_by_the_majority_of_a_robots_topics():
    """split_runs directly: a description announcing the restart splits before the first
    stamp of the new run, the recorder's later mark of the same restart joins it, a mark
    in the middle of a run is set aside, a single topic going back is no restart."""
    from irl_trainer.data.runs import split_runs
    logs = np.array([10, 20, 30, 100, 110, 120])
    good = (logs, np.array([0, 1, 2, 0, 1, 2]) * PERIOD)
    glitch = (logs, np.array([0, 1, 2, 3, 1, 5]) * PERIOD)     # goes back at log 110 only
    mark = lambda lg: {"log_time_ns": lg, "stamp_before_ns": 2 * PERIOD, "stamp_after_ns": 0}
    split = split_runs({"a": [good, good, glitch]}, [(5, 0)], [mark(100), mark(25)])
    assert split.restarts == [{"log_time_ns": 100, "stamp_before_ns": 2 * PERIOD,
                               "stamp_after_ns": 0, "recorder_marked": True}]
    assert [m["log_time_ns"] for m in split.ignored_marks] == [25]
    split = split_runs({"a": [good, good, glitch]}, [(5, 2 * PERIOD), (95, 0)], [mark(100), mark(25)])
    assert split.boundaries.tolist() == [95] and split.restarts[0]["recorder_marked"]
    assert [m["log_time_ns"] for m in split.ignored_marks] == [25]
    assert split.run_of(np.array([30, 95, 120])).tolist() == [0, 1, 1]
    assert split_runs({"a": [good, good, glitch]}, [], []).boundaries.tolist() == [100]
