"""Loader and rollout writer: round trips, alignment rules, and every malformed-input error."""
from types import SimpleNamespace

import numpy as np
import pytest

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagWriter
from irl_trainer.data import (LoaderError, BagAccount, load_bag, load_bags, write_contract_bag,
                              write_rollout_bag)

PERIOD = 64_000_000


def _arrays(t_len: int, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    raw = rng.integers(0, 4096, size=(t_len, n, 8)).astype(np.float64)
    poses = np.concatenate([rng.uniform(-1.4, 1.4, (t_len, n, 2)),
                            rng.uniform(-3.1, 3.1, (t_len, n, 1))], axis=-1)
    flags = rng.random((t_len, n)) < 0.2
    return raw, poses, flags


def _desc(task: str, n: int, episode: int, steps: int, **extra):
    return rc.build_description(task, rc.robot_names(n), [[0.2, -0.3]], (1.0, 1.0), 0.25, 5,
                                episode, 0.064, steps, software={"test": "1"}, **extra)


def _write(path, task="searching", t_len=30, n=3, starts=(0, 10, 20), steps=10, seed=0):
    raw, poses, flags = _arrays(t_len, n, seed)
    descs = [_desc(task, n, e, steps) for e in range(len(starts))]
    write_contract_bag(path, descs, np.arange(t_len) * PERIOD, raw, poses, flags, starts)
    return raw, poses, flags


@pytest.mark.parametrize("task", ["searching", "navigation"])
def test_round_trip_contract_bag(tmp_path, task):
    raw, poses, flags = _write(tmp_path / "b", task=task)
    eps = load_bag(tmp_path / "b", task=task)
    assert [(e.episode, e.robot) for e in eps] == [(e, r) for e in range(3) for r in range(3)]
    for e in eps:
        rows = slice(10 * e.episode, 10 * e.episode + 10)
        assert e.robot_name == f"epuck_{e.robot}" and e.episode_index == e.episode
        np.testing.assert_array_equal(e.raw_light, raw[rows, e.robot])
        np.testing.assert_array_equal(e.flags, flags[rows, e.robot])
        np.testing.assert_allclose(e.poses, poses[rows, e.robot], atol=1e-12)
        np.testing.assert_array_equal(e.stamps_ns, np.arange(30)[rows] * PERIOD)
        assert e.complete and e.goal_center == (1.0, 1.0)
        if task == "searching":
            np.testing.assert_allclose(e.observations, (4095 - raw[rows, e.robot]) / 4095)
            np.testing.assert_allclose(e.norm, (4095 - raw[rows, e.robot][:, [0, 7]]) / 4095)
        else:
            p = poses[rows, e.robot]
            d = np.hypot(1.0 - p[:, 0], 1.0 - p[:, 1])
            np.testing.assert_allclose(e.observations[:, 0], d, atol=1e-12)
            assert np.all(np.abs(e.observations[:, 1]) <= np.pi)


def test_write_rollout_bag_from_episode_objects(tmp_path):
    cfg = SimpleNamespace(task="searching", goal_center=(1.0, 1.0), goal_radius=0.25,
                          control_period=0.064, episode_steps=12, num_boxes=1)
    episodes = []
    for a in range(2):
        raw, poses, flags = _arrays(13, 2, seed=a)
        twists = np.full((13, 2, 2), 0.1)
        twists[-1] = np.nan
        episodes.append(SimpleNamespace(arena=a, episode=0, seed=9, boxes=np.array([[0.1, 0.2]]),
                                        poses=poses, raw_light=raw, flags=flags, twists=twists))
    path = write_rollout_bag(tmp_path / "roll", episodes, cfg, seed=9)
    data = load_bags([path], task="searching")
    assert len(data) == 4 and data.num_steps == 4 * 13
    for e in data:
        np.testing.assert_array_equal(e.raw_light, episodes[e.episode].raw_light[:, e.robot])
        assert e.description["arena"] == e.episode and e.complete
        assert e.description[rc.EPISODE_START_STAMP_KEY] == int(e.stamps_ns[0]) == e.episode * 13 * PERIOD
    from irl_trainer.bags import BagReader
    counts = BagReader(path).message_counts()
    assert counts["/epuck_1/cmd_vel"] == 2 * 12 and counts["/epuck_1/ls0"] == 2 * 13


def test_load_bags_numbers_episodes_across_bags(tmp_path):
    _write(tmp_path / "a")
    _write(tmp_path / "b", seed=1)
    reports: list[BagAccount] = []
    data = load_bags([tmp_path / "a", tmp_path / "b"], task="searching", reports=reports)
    assert sorted(data.by_episode()) == list(range(6))
    assert [e.episode_index for e in data][-1] == 2
    assert all(r.dropped_steps == {"epuck_0": 0, "epuck_1": 0, "epuck_2": 0} for r in reports)


# --------------------------------------------------------------------------- alignment rules

def _manual_bag(path, drop=(), flag_every=1, desc_late=False, pose_stride=1, types=None,
                robots=2, t_len=12, task="searching", write_desc=True, skip_robot=None,
                flag_offset=10):
    """A bag written message by message, as another recorder might."""
    topics = rc.recorded_topics(rc.robot_names(robots))
    topics.update(types or {})
    raw, poses, flags = _arrays(t_len, robots)
    with BagWriter(path, topics) as w:
        desc = rc.description_message(_desc(task, robots, 0, t_len))
        if write_desc and not desc_late:
            w.write(rc.DESCRIPTION_TOPIC, desc, 0)
        for k in range(t_len):
            t = k * PERIOD
            log = 1_000 + t
            if desc_late and k == 4:
                w.write(rc.DESCRIPTION_TOPIC, desc, log - 1)
            for j, name in enumerate(rc.robot_names(robots)):
                if name == skip_robot:
                    continue
                msgs = rc.robot_step_messages(name, raw[k, j], poses[k, j], flags[k, j], t)
                for topic, m in msgs.items():
                    if (k, topic) in drop or topic in (types or {}):
                        continue
                    if topic.endswith("pose") and (pose_stride == 0 or k % pose_stride):
                        continue
                    if topic.endswith("task_flag"):
                        if k % flag_every:
                            continue
                        log_flag = log + flag_offset
                        w.write(topic, m, log_flag)
                        continue
                    w.write(topic, m, log + (1 if "ls" in topic else 5))
    return raw, poses, flags


def test_incomplete_step_is_dropped_and_reported(tmp_path):
    raw, _p, flags = _manual_bag(tmp_path / "b", drop={(5, "/epuck_1/ls3")})
    rep = BagAccount("b")
    eps = load_bag(tmp_path / "b", report=rep)
    assert rep.dropped_steps == {"epuck_0": 0, "epuck_1": 1}
    e1 = eps[1]
    assert len(e1) == 11 and 5 * PERIOD not in e1.stamps_ns
    np.testing.assert_array_equal(e1.raw_light, np.delete(raw[:, 1], 5, axis=0))
    # 12 flags for 11 steps: matched by log time, so step 6 keeps its own flag
    np.testing.assert_array_equal(e1.flags, np.delete(flags[:, 1], 5))


@pytest.mark.parametrize("flag_offset", [10, -10])   # flag sent after / before the light
def test_flags_by_log_time_when_some_are_missing(tmp_path, flag_offset):
    _raw, _p, flags = _manual_bag(tmp_path / "b", flag_every=2, flag_offset=flag_offset)
    rep = BagAccount("b")
    e0 = load_bag(tmp_path / "b", report=rep)[0]
    expected = flags[:, 0].copy()
    expected[1::2] = False
    np.testing.assert_array_equal(e0.flags, expected)
    assert rep.missing_flags["epuck_0"] == 6


def test_poses_nearest_preceding_stamp(tmp_path):
    _raw, poses, _f = _manual_bag(tmp_path / "b", pose_stride=3)
    e0 = load_bag(tmp_path / "b")[0]
    np.testing.assert_allclose(e0.poses, poses[(np.arange(12) // 3) * 3, 0], atol=1e-12)


def test_recording_that_starts_mid_episode(tmp_path):
    _manual_bag(tmp_path / "b", desc_late=True)
    eps = load_bag(tmp_path / "b")
    assert [(e.episode, len(e), e.episode_index, e.complete) for e in eps] == \
        [(0, 4, -1, False), (0, 4, -1, False), (1, 8, 0, False), (1, 8, 0, False)]


def _late_delivery_bag(path, with_start_stamps: bool, late: int = 3, steps: int = 10):
    """Two episodes of one robot whose last `late` steps of episode 0 reach the recorder only
    after episode 1's marker (DDS delivery lags the publisher under load)."""
    topics = rc.recorded_topics(rc.robot_names(1))
    raw, poses, flags = _arrays(2 * steps, 1)
    stamps = [k * PERIOD for k in range(steps)] + [(k + 1) * PERIOD for k in range(steps, 2 * steps)]
    with BagWriter(path, topics) as w:
        def describe(episode: int, log: int) -> None:
            extra = {rc.EPISODE_START_STAMP_KEY: stamps[episode * steps]} if with_start_stamps else {}
            w.write(rc.DESCRIPTION_TOPIC, rc.description_message(_desc("searching", 1, episode, steps, **extra)), log)
            w.write(rc.EPISODE_TOPIC, rc.episode_message(episode), log)
        describe(0, 0)
        marker_log = (steps - late) * PERIOD + 500
        for k, t in enumerate(stamps):
            log = t + 1_000 if k < steps - late or k >= steps else marker_log + 1_000 * k
            if k == steps - late:
                describe(1, marker_log)
            for topic, m in rc.robot_step_messages("epuck_0", raw[k, 0], poses[k, 0], flags[k, 0], t).items():
                w.write(topic, m, log)
    return raw


def test_episode_split_by_start_stamps_survives_late_delivery(tmp_path):
    raw = _late_delivery_bag(tmp_path / "b", with_start_stamps=True)
    eps = load_bag(tmp_path / "b")
    assert [(e.episode_index, len(e), e.complete) for e in eps] == [(0, 10, True), (1, 10, True)]
    np.testing.assert_array_equal(eps[0].raw_light, raw[:10, 0])
    assert eps[1].description["episode"] == 1


def test_episode_split_by_log_time_without_start_stamps(tmp_path):
    """Bags of other recorders: the marker's log time decides, so late samples move over."""
    _late_delivery_bag(tmp_path / "b", with_start_stamps=False)
    eps = load_bag(tmp_path / "b")
    assert [(e.episode_index, len(e), e.complete) for e in eps] == [(0, 7, False), (1, 13, True)]


# --------------------------------------------------------------------------- malformed input

def test_error_truncated_file(tmp_path):
    _write(tmp_path / "b", t_len=300, starts=(0,), steps=300)
    mcap = tmp_path / "b" / "b_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(LoaderError, match=r"bag .*b: b_0.mcap is truncated"):
        load_bag(tmp_path / "b")


def test_error_missing_topic(tmp_path):
    topics = rc.recorded_topics(rc.robot_names(2))
    del topics["/epuck_1/ls3"]
    with BagWriter(tmp_path / "b", topics) as w:
        w.write(rc.DESCRIPTION_TOPIC, rc.description_message(_desc("searching", 2, 0, 5)), 0)
        for i in range(8):
            w.write(f"/epuck_0/ls{i}", rc.light_messages("epuck_0", [1] * 8, 0)[i], 1)
    with pytest.raises(LoaderError, match=r"bag .*b: topic /epuck_1/ls3: missing"):
        load_bag(tmp_path / "b")


def test_error_wrong_message_type(tmp_path):
    _manual_bag(tmp_path / "b", types={"/epuck_0/task_flag": "std_msgs/msg/Float32"})
    with pytest.raises(LoaderError, match=r"topic /epuck_0/task_flag: has message type "
                                          r"std_msgs/msg/Float32, the contract says std_msgs/msg/Bool"):
        load_bag(tmp_path / "b")


def test_error_robot_without_messages(tmp_path):
    _manual_bag(tmp_path / "b", skip_robot="epuck_1")
    with pytest.raises(LoaderError, match=r"topic /epuck_1/ls0: robot epuck_1 has no light"):
        load_bag(tmp_path / "b")


def test_error_bag_of_another_task(tmp_path):
    _write(tmp_path / "b", task="searching")
    with pytest.raises(LoaderError, match=r"bag .*b: topic /arena/description: is a searching "
                                          r"bag, expected navigation"):
        load_bag(tmp_path / "b", task="navigation")
    _write(tmp_path / "n", task="navigation")
    with pytest.raises(LoaderError, match=r"/arena/description: is a navigation bag"):
        load_bags([tmp_path / "b", tmp_path / "n"])


def test_error_missing_description_and_override(tmp_path):
    _manual_bag(tmp_path / "b", write_desc=False)
    with pytest.raises(LoaderError, match=r"topic /arena/description: no message"):
        load_bag(tmp_path / "b")
    eps = load_bag(tmp_path / "b", description=_desc("searching", 2, 0, 12))
    assert len(eps) == 2 and all(len(e) == 12 and e.complete for e in eps)


def test_error_navigation_without_poses(tmp_path):
    _manual_bag(tmp_path / "b", task="navigation", pose_stride=0)
    with pytest.raises(LoaderError, match=r"topic /epuck_0/pose: robot epuck_0 has no pose"):
        load_bag(tmp_path / "b")


def test_error_bad_description_json(tmp_path):
    topics = rc.recorded_topics(["epuck_0"])
    with BagWriter(tmp_path / "b", topics) as w:
        w.write(rc.DESCRIPTION_TOPIC, rc.message_class("std_msgs/msg/String")(data='{"task": 1}'), 0)
    with pytest.raises(LoaderError, match=r"/arena/description: arena description: field 'task'"):
        load_bag(tmp_path / "b")
