"""load_demonstrations: the arena from the bags, per-value contract checks, restarts, accounts."""
import json
import logging

import numpy as np
import pytest

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagWriter, cdr
from irl_trainer.data import (Arena, BagAccount, Demonstrations, LoaderError, load_bag,
                              load_demonstrations, write_contract_bag)

PERIOD = 64_000_000


def _desc(task="searching", n=2, steps=10, episode=0, goal=(1.0, 1.0), **extra):
    boxes = [[0.2, -0.3], [0.5, 0.5]] if task == "searching" else []
    return rc.build_description(task, rc.robot_names(n), boxes, goal, 0.25, 5, episode, 0.064,
                                steps, software={"test": "1"}, **extra)


def _stream_bag(path, runs=(11,), n=2, task="searching", steps=10, episode_topic=True,
                start_stamps=True, raw_at=None, pose_at=None, stamp_at=None, custom=None,
                episodes_per_run=1, seed=0):
    """A bag written message by message, as a live recorder sees a driver.

    Each entry of `runs` is one process run of that many steps per episode; each run starts
    its stamps at 0 again (a restart), publishes its description (and /arena/episode) before
    its first step. Log time runs on. raw_at {(run, step, robot, sensor): value},
    pose_at {(run, step, robot): (x, y, yaw)}, stamp_at {(run, step, topic): stamp} override
    single values. Returns the raw light (list per run of (T, n, 8)).
    """
    rng = np.random.default_rng(seed)
    names = rc.robot_names(n)
    topics = rc.recorded_topics(names)
    raws = []
    with BagWriter(path, topics, custom_data=custom or {}) as w:
        log = 1_000
        for r, length in enumerate(runs):
            raw = rng.integers(0, 4096, size=(length * episodes_per_run, n, 8)).astype(float)
            raws.append(raw)
            for k in range(length * episodes_per_run):
                t = k * PERIOD
                if k % length == 0:
                    e = k // length
                    extra = {rc.EPISODE_START_STAMP_KEY: t} if start_stamps else {}
                    d = _desc(task, n, steps, episode=e, **extra)
                    w.write(rc.DESCRIPTION_TOPIC, cdr.encode_string(rc.description_to_json(d)), log)
                    if episode_topic:
                        w.write(rc.EPISODE_TOPIC, cdr.encode_uint32(e), log)
                    log += 10
                for j, name in enumerate(names):
                    tp = rc.robot_topics(name)
                    for i in range(8):
                        v = (raw_at or {}).get((r, k, j, i), raw[k, j, i])
                        s = (stamp_at or {}).get((r, k, tp.ls[i]), t)
                        w.write(tp.ls[i], cdr.encode_illuminance(s, rc.light_frame(name, i), v), log + 1)
                    x, y, yaw = (pose_at or {}).get((r, k, j), (0.1 * j, -0.2, 0.3))
                    w.write(tp.pose, cdr.encode_pose_stamped(t, rc.ARENA_FRAME, x, y, yaw), log + 2)
                    w.write(tp.task_flag, cdr.encode_bool(k % 3 == 0), log + 3)
                    w.write(tp.cmd_vel, cdr.encode_twist(0.1, 0.01 * k), log + 4)
                log += PERIOD
            log += 5 * 10 ** 9      # the driver is down for a while
    return raws


# --------------------------------------------------------------------------- the arena

def test_goal_robots_and_episode_length_come_from_the_bags(tmp_path):
    """A driver's navigation bag: goal (-0.8, 0.3), 4 robots, 500-step episodes."""
    t_len, n = 501, 4
    rng = np.random.default_rng(1)
    poses = np.concatenate([rng.uniform(-1.4, 1.4, (t_len, n, 2)), rng.uniform(-3, 3, (t_len, n, 1))], -1)
    d = _desc("navigation", n, 500, goal=(-0.8, 0.3))        # no arena_size / light: defaulted
    write_contract_bag(tmp_path / "nav", [d], np.arange(t_len) * PERIOD,
                       rng.integers(0, 4096, (t_len, n, 8)).astype(float), poses,
                       rng.random((t_len, n)) < 0.1, [0])
    demos = load_demonstrations([tmp_path / "nav"])
    assert isinstance(demos, Demonstrations) and demos.task == "navigation"
    a = demos.arena
    assert (a.goal_center, a.num_robots, a.episode_steps, a.num_boxes) == ((-0.8, 0.3), 4, 500, 0)
    assert "arena_size" in a.defaulted and "light.noise" in a.defaulted
    cfg = a.sim_config()
    assert (cfg.task, cfg.goal_center, cfg.num_robots, cfg.episode_steps) == \
        ("navigation", (-0.8, 0.3), 4, 500)
    assert len(demos.trajectories) == 4 and all(t.complete and len(t) == 501 for t in demos.trajectories)
    assert all(t.arena == a for t in demos.trajectories)
    # the learner's simulator really runs that arena
    from epuck_sim.world import SwarmWorld
    world = SwarmWorld(cfg, num_arenas=1, seed=0)
    assert world.poses.shape == (1, 4, 3) and cfg.episode_steps == 500
    acc = demos.accounts[0]
    assert acc.robots["epuck_3"].found == 501 and acc.robots["epuck_3"].described == 500
    assert acc.complete_episodes == 1 and acc.lost == {}
    json.dumps(demos.to_dict())
    assert demos.to_dict()["arena"]["goal_center"] == [-0.8, 0.3]


def test_bags_of_different_arenas_are_refused_naming_both(tmp_path):
    _stream_bag(tmp_path / "a", steps=10)
    _stream_bag(tmp_path / "b", steps=12, runs=(13,))
    with pytest.raises(LoaderError, match=r"bags .*a and .*b describe different arenas: "
                                          r"episode_steps is 10 in .*a and 12 in .*b"):
        load_demonstrations([tmp_path / "a", tmp_path / "b"])
    # box layouts and seeds differ between bags of one arena: accepted
    _stream_bag(tmp_path / "c", seed=4)
    demos = load_demonstrations([tmp_path / "a", tmp_path / "c"])
    assert [a.bag for a in demos.accounts] == [str(tmp_path / "a"), str(tmp_path / "c")]
    assert sorted(demos.trajectories.by_episode()) == [0, 1]


def test_a_bag_whose_own_episodes_describe_different_arenas_is_refused(tmp_path):
    raw = np.zeros((20, 1, 8))
    descs = [_desc(n=1), _desc(n=1, episode=1, goal=(0.5, 0.5))]
    write_contract_bag(tmp_path / "b", descs, np.arange(20) * PERIOD, raw, np.zeros((20, 1, 3)),
                       np.zeros((20, 1), bool), [0, 10])
    with pytest.raises(LoaderError, match=r"episode 1 describes a different arena than episode 0: "
                                          r"goal_center is \[0.5, 0.5\], was \[1.0, 1.0\]"):
        load_bag(tmp_path / "b")


# --------------------------------------------------------------------------- invalid values

@pytest.mark.parametrize("kind,kwargs,match", [
    ("raw too large", {"raw_at": {(0, 4, 1, 3): 1e9}},
     r"topic /epuck_1/ls3: message 4: raw count 1000000000.0 is outside \[0, 4095\]"),
    ("raw negative", {"raw_at": {(0, 6, 0, 0): -5000.0}},
     r"topic /epuck_0/ls0: message 6: raw count -5000.0 is outside"),
    ("raw NaN", {"raw_at": {(0, 2, 0, 7): float("nan")}},
     r"topic /epuck_0/ls7: message 2: raw count nan is outside \[0, 4095\] or not finite"),
    ("pose far away", {"pose_at": {(0, 5, 1): (1e9, 0.0, 0.0)}},
     r"topic /epuck_1/pose: message 5: pose \(x=1000000000.0, y=0.0, yaw=0.0\) is outside the "
     r"arena \(walls at \+-1.5 m, margin 0.1 m\)"),
    ("pose NaN", {"pose_at": {(0, 3, 0): (0.0, float("nan"), 0.0)}},
     r"topic /epuck_0/pose: message 3: pose \(x=0.0, y=nan, yaw=0.0\) is not finite"),
    ("stamp back", {"stamp_at": {(0, 7, "/epuck_0/ls2"): 3 * PERIOD}},
     r"topic /epuck_0/ls2: message 7: stamp 192000000 ns goes back from 384000000 ns within the run"),
])
def test_invalid_values_are_refused_or_dropped(tmp_path, caplog, kind, kwargs, match):
    _stream_bag(tmp_path / "b", runs=(12,), **kwargs)
    with pytest.raises(LoaderError, match=r"bag .*b: " + match + r".*invalid='drop'"):
        load_demonstrations([tmp_path / "b"])
    with caplog.at_level(logging.WARNING, logger="irl_trainer.data"):
        demos = load_demonstrations([tmp_path / "b"], invalid="drop")
    acc = demos.accounts[0]
    assert sum(acc.invalid.values()) == 1 and "dropped" in caplog.text
    lengths = {t.robot_name: len(t) for t in demos.trajectories}
    if kind == "stamp back":      # the message is dropped; its step lacks one sensor
        assert acc.robots["epuck_0"].incomplete == 1 and lengths["epuck_0"] == 11
        assert acc.lost == {"/epuck_0/ls2": 1}
    else:                         # the step it belongs to is dropped
        robot = "epuck_1" if "epuck_1" in match else "epuck_0"
        assert acc.robots[robot].invalid == 1 and lengths[robot] == 11
        assert "1 steps with invalid values dropped" in acc.summary()
    for t in demos.trajectories:
        assert np.all((t.raw_light >= 0) & (t.raw_light <= 4095))
        assert np.all(np.abs(t.poses[:, :2]) <= 1.6)


def test_pose_inside_the_margin_is_accepted(tmp_path):
    _stream_bag(tmp_path / "b", runs=(12,), pose_at={(0, 5, 1): (1.58, -1.55, 0.0)})
    assert load_demonstrations([tmp_path / "b"]).accounts[0].invalid == {}


# --------------------------------------------------------------------------- restarts

@pytest.mark.parametrize("episode_topic,start_stamps", [(True, True), (True, False),
                                                        (False, True), (False, False)])
def test_restart_splits_episodes(tmp_path, caplog, episode_topic, start_stamps):
    """The simulator restarts after 7 steps of episode 0 and publishes episode 0 again."""
    raws = _stream_bag(tmp_path / "b", runs=(7, 11), episode_topic=episode_topic,
                       start_stamps=start_stamps)
    with caplog.at_level(logging.WARNING, logger="irl_trainer.data"):
        eps = load_bag(tmp_path / "b")
    assert "restarted" in caplog.text
    assert [(e.episode, e.robot, len(e), e.episode_index, e.complete) for e in eps] == \
        [(0, 0, 7, 0, False), (0, 1, 7, 0, False), (1, 0, 11, 0, True), (1, 1, 11, 0, True)]
    np.testing.assert_array_equal(eps[0].raw_light, raws[0][:, 0])
    np.testing.assert_array_equal(eps[3].raw_light, raws[1][:, 1])
    np.testing.assert_array_equal(eps[2].stamps_ns, np.arange(11) * PERIOD)
    np.testing.assert_array_equal(eps[2].flags, np.arange(11) % 3 == 0)
    np.testing.assert_allclose(eps[2].cmd[:, 1], 0.01 * np.arange(11))
    demos = load_demonstrations([tmp_path / "b"])
    r = demos.accounts[0].restarts
    assert len(r) == 1 and r[0]["stamp_before_ns"] == 6 * PERIOD and r[0]["stamp_after_ns"] == 0
    assert demos.accounts[0].episodes == 2 and demos.accounts[0].complete_episodes == 1
    assert demos.accounts[0].summary().endswith(
        "b: 1/2 episodes complete; 36 robot-steps found of 40 described; 1 restart(s)")


def test_restart_without_a_new_description_starts_an_episode(tmp_path):
    """Another driver: one description at the start, a restart, no markers after it."""
    names = rc.robot_names(1)
    with BagWriter(tmp_path / "b", rc.recorded_topics(names)) as w:
        w.write(rc.DESCRIPTION_TOPIC, rc.description_message(_desc(n=1, steps=5)), 0)
        log = 10
        for run in range(2):
            for k in range(6):      # the flag is sent just before the step's light messages
                for topic, m in rc.robot_step_messages("epuck_0", [100] * 8, (0, 0, 0), k == 0,
                                                       k * PERIOD).items():
                    w.write(topic, m, log - 5 if topic.endswith("flag") else log)
                log += PERIOD
            log += 10 ** 9
    acc = BagAccount("b")
    eps = load_bag(tmp_path / "b", report=acc)
    assert [(e.episode, len(e), e.complete) for e in eps] == [(0, 6, True), (1, 6, True)]
    assert [e.flags.tolist() for e in eps] == [[True] + [False] * 5] * 2
    assert acc.missing_flags == {"epuck_0": 0} and len(acc.restarts) == 1


def test_multiple_episodes_per_run_and_restart(tmp_path):
    _stream_bag(tmp_path / "b", runs=(11, 11), episodes_per_run=2)
    eps = load_bag(tmp_path / "b")
    assert [(e.episode, e.episode_index, len(e)) for e in eps if e.robot == 0] == \
        [(0, 0, 11), (1, 1, 11), (2, 0, 11), (3, 1, 11)]


# --------------------------------------------------------------------------- completeness

def test_bag_without_a_complete_episode_is_refused(tmp_path):
    _stream_bag(tmp_path / "b", runs=(6,))
    with pytest.raises(LoaderError, match=r"bag .*b: no complete episode \(bag .*: 0/1 episodes "
                                          r"complete; 12 robot-steps found of 20 described"):
        load_demonstrations([tmp_path / "b"])
    assert len(load_bag(tmp_path / "b")) == 2      # the low-level reader still reads it


def test_lost_messages_are_counted(tmp_path):
    names = rc.robot_names(1)
    with BagWriter(tmp_path / "b", rc.recorded_topics(names)) as w:
        w.write(rc.DESCRIPTION_TOPIC, rc.description_message(_desc(n=1, steps=5)), 0)
        for k in range(8):
            for topic, m in rc.robot_step_messages("epuck_0", [100] * 8, (0, 0, 0), True,
                                                   k * PERIOD).items():
                if (k == 2 and topic == "/epuck_0/ls4") or (k == 5 and topic.endswith("flag")):
                    continue
                w.write(topic, m, 10 + k * PERIOD)
    acc = load_demonstrations([tmp_path / "b"]).accounts[0]
    assert acc.lost == {"/epuck_0/ls4": 1, "/epuck_0/task_flag": 1}
    assert acc.robots["epuck_0"].incomplete == 1 and acc.robots["epuck_0"].found == 7
    assert "2 messages lost on 2 topics" in acc.summary()


def _completeness(**over):
    data = {"format": "swarm-irl-completeness/1",
            "topics": {"/epuck_0/ls0": {"received": 10, "expected": 12}},
            "restarts": [{"log_time_ns": 5, "stamp_before_ns": 4, "stamp_after_ns": 0}],
            "complete": False}
    data.update(over)
    return {"completeness": json.dumps(data)}


def test_recorder_completeness_is_read_into_the_account(tmp_path):
    _stream_bag(tmp_path / "b", custom=_completeness())
    acc = load_demonstrations([tmp_path / "b"]).accounts[0]
    assert acc.recorder == json.loads(_completeness()["completeness"])
    assert "recorder: incomplete (2 lost)" in acc.summary()
    assert json.loads(json.dumps(acc.to_dict()))["recorder"]["complete"] is False
    _stream_bag(tmp_path / "plain")
    assert load_demonstrations([tmp_path / "plain"]).accounts[0].recorder is None


@pytest.mark.parametrize("custom,match", [
    ({"completeness": "{not json"}, r" is not JSON"),
    (_completeness(format="other/2"), r" has format 'other/2', expected 'swarm-irl-completeness/1'"),
    (_completeness(topics={"/x": {"received": -1, "expected": 2}}), r": 'topics' must map"),
    (_completeness(restarts=[{"log_time_ns": 1}]), r": 'restarts' must be a list"),
    (_completeness(complete="yes"), r": 'complete' must be true or false"),
])
def test_malformed_completeness_is_refused(tmp_path, custom, match):
    _stream_bag(tmp_path / "b", custom=custom)
    with pytest.raises(LoaderError, match=r"bag .*b: metadata custom_data 'completeness'" + match):
        load_demonstrations([tmp_path / "b"])


def test_account_types_and_bad_mode(tmp_path):
    _stream_bag(tmp_path / "b")
    demos = load_demonstrations(tmp_path / "b")
    assert isinstance(demos.accounts[0], BagAccount) and isinstance(demos.arena, Arena)
    assert demos.summary().count("\n") == 0 and "1/1 episodes complete" in demos.summary()
    with pytest.raises(ValueError, match=r"invalid must be one of \('refuse', 'drop'\)"):
        load_demonstrations([tmp_path / "b"], invalid="skip")
