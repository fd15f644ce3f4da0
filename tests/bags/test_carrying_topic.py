"""The per-robot carrying topic (std_msgs/Bool) of tasks that observe the carrying state.

Foraging episodes simulated, written as a contract bag and loaded back keep the carrying state
and the IRL pair of the simulator's observations; a foraging bag without the topic is refused
naming it; searching and navigation keep their topic sets; the recorder's completeness counts
carrying once per step like the task flag; a policy node's step waits for its carrying message.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from epuck_sim import ros_contract as rc
from epuck_sim.config import SimConfig
from epuck_sim.tasks import get_task
from epuck_sim.world import SwarmWorld
from irl_trainer.bags import BagWriter, cdr
from irl_trainer.bags.completeness import CompletenessTracker
from irl_trainer.data import LoaderError, Trajectory, load_bag, load_bags
from irl_trainer.irl import adapters
from policy_node.irl_features import normalise_obs
from policy_node.observation import ObservationAssembler

PERIOD = 64_000_000


def _foraging_episodes(num_arenas: int = 2, steps: int = 150, seed: int = 3):
    """Complete foraging episodes of every arena, with float64 observations (the world's
    parts composed), as write_rollout_bag takes them."""
    cfg = SimConfig(task="foraging", num_robots=3, episode_steps=steps)
    world = SwarmWorld(cfg, num_arenas=num_arenas, seed=seed)
    world.reset(seed=seed)
    task = get_task("foraging")
    controller = task.scripted_controller(seed=1)
    from epuck_sim.kinematics import wheels_to_twist
    boxes = np.array(world.boxes, copy=True)

    def snapshot():
        return (world.poses.copy(), world.raw_light.copy(), world.flags.copy(), world.carrying.copy(),
                task.compose(world.parts(), dtype=np.float64))

    rows = [snapshot()]
    for _ in range(steps):
        obs = rows[-1][4].reshape(num_arenas * cfg.num_robots, -1)
        v, w = wheels_to_twist(np.asarray(controller(obs)).reshape(num_arenas, cfg.num_robots, 2))
        world.step(v, w)
        rows.append(snapshot())
    poses, raw, flags, carrying, obs = (np.asarray(x) for x in zip(*rows))
    flags[0] = False
    episodes = [SimpleNamespace(arena=a, episode=0, seed=seed, boxes=boxes[a], poses=poses[:, a],
                                raw_light=raw[:, a], flags=flags[:, a], obs=obs[:, a])
                for a in range(num_arenas)]
    return cfg, episodes, carrying


def test_foraging_states_bag_round_trip_keeps_carrying_and_the_irl_pair(tmp_path):
    cfg, episodes, carrying = _foraging_episodes()
    assert carrying.any() and not carrying.all()          # robots picked boxes up and delivered some
    bag = adapters.write_states_bag(tmp_path / "bag", "foraging", episodes, cfg, seed=3)
    trajectories = load_bags([bag], task="foraging")
    assert len(trajectories) == 2 * cfg.num_robots
    for tr in trajectories:
        ep = episodes[tr.episode]
        obs = ep.obs[:, tr.robot]
        assert tr.obs is None and tr.carrying is not None and tr.carrying.shape == (len(obs),)
        np.testing.assert_array_equal(tr.carrying, carrying[:, tr.episode, tr.robot])
        np.testing.assert_allclose(tr.norm, normalise_obs("foraging", obs), rtol=0, atol=1e-9)
        np.testing.assert_allclose(tr.observations, obs, rtol=0, atol=1e-9)
        sim = Trajectory.from_observations("foraging", obs, ep.flags[:, tr.robot])
        np.testing.assert_array_equal(sim.carrying, tr.carrying)
        np.testing.assert_allclose(sim.norm, tr.norm, rtol=0, atol=1e-9)


def test_other_tasks_have_no_carrying_topic(tmp_path):
    names = rc.robot_names(2)
    assert rc.recorded_topics(names) == rc.recorded_topics(names, task="searching") \
        == rc.recorded_topics(names, task="navigation")
    assert not any(t.endswith("/carrying") for t in rc.recorded_topics(names))
    foraging = rc.recorded_topics(names, task="foraging")
    assert set(foraging) - set(rc.recorded_topics(names)) == {"/epuck_0/carrying", "/epuck_1/carrying"}
    assert foraging["/epuck_0/carrying"] == "std_msgs/msg/Bool" == rc.topic_type("/epuck_1/carrying")
    assert rc.topic_qos("/epuck_0/carrying") == rc.topic_qos("/epuck_0/task_flag")
    assert rc.policy_sensor_kinds("searching") == rc.LIGHT_KINDS + ("task_flag",)
    assert rc.policy_sensor_kinds("navigation") == rc.LIGHT_KINDS + ("task_flag", "pose")
    assert rc.policy_sensor_kinds("foraging") == rc.LIGHT_KINDS + ("task_flag", "pose", "carrying")
    msgs = rc.robot_step_messages("epuck_0", [4095.0] * 8, (0.0, 0.0, 0.0), False, 0, carrying=True)
    assert msgs["/epuck_0/carrying"].data is True
    with pytest.raises(ValueError, match="carrying"):
        cfg = SimConfig(task="searching", num_robots=1, episode_steps=2)
        ep = SimpleNamespace(boxes=np.zeros((1, 2)), poses=np.zeros((3, 1, 3)),
                             raw_light=np.full((3, 1, 8), 4095.0), flags=np.zeros((3, 1), bool))
        from irl_trainer.data import write_contract_bag
        write_contract_bag(tmp_path / "refused", [rc.build_description("searching", ["epuck_0"], [[0.5, 0.5]], (1.0, 1.0),
                                                           0.25, 0, 0, 0.064, 2, software={})],
                           np.arange(3) * PERIOD, ep.raw_light, ep.poses, ep.flags, [0],
                           carrying=np.zeros((3, 1), bool))


def _hand_bag(path, carrying_topic: bool, carrying_messages: bool = True, steps: int = 6):
    """A one-robot foraging bag written message by message (as a driver's recorder would)."""
    names = ["epuck_0"]
    topics = rc.recorded_topics(names, task="foraging" if carrying_topic else None)
    desc = rc.build_description("foraging", names, [[0.5, 0.5]], (1.0, 1.0), 0.25, 1, 0, 0.064,
                                steps - 1, software={}, **{rc.EPISODE_START_STAMP_KEY: 0})
    tp = rc.robot_topics("epuck_0")
    with BagWriter(path, topics) as w:
        w.write(rc.DESCRIPTION_TOPIC, cdr.encode_string(rc.description_to_json(desc)), 1)
        w.write(rc.EPISODE_TOPIC, cdr.encode_uint32(0), 1)
        for k in range(steps):
            t, log = k * PERIOD, 10 + k * PERIOD
            w.write(tp.task_flag, cdr.encode_bool(False), log)
            w.write(tp.pose, cdr.encode_pose_stamped(t, rc.ARENA_FRAME, 0.1 * k, 0.0, 0.0), log + 1)
            for i in range(8):
                w.write(tp.ls[i], cdr.encode_illuminance(t, rc.light_frame("epuck_0", i), 4000.0), log + 2)
            if carrying_topic and carrying_messages:
                w.write(tp.carrying, cdr.encode_bool(k >= 3), log + 3)
    return path


def test_a_foraging_bag_without_the_carrying_topic_is_refused_naming_it(tmp_path):
    (tr,) = load_bag(_hand_bag(tmp_path / "ok", carrying_topic=True))
    assert tr.carrying.tolist() == [False, False, False, True, True, True] and tr.complete
    with pytest.raises(LoaderError, match=r"topic /epuck_0/carrying: missing .*foraging needs it"):
        load_bag(_hand_bag(tmp_path / "none", carrying_topic=False))
    with pytest.raises(LoaderError, match=r"topic /epuck_0/carrying: robot epuck_0 has no carrying messages"):
        load_bag(_hand_bag(tmp_path / "empty", carrying_topic=True, carrying_messages=False))


def test_completeness_expects_one_carrying_message_per_step():
    tracker = CompletenessTracker(rc.recorded_topics(["epuck_0"], task="foraging"))
    tp = rc.robot_topics("epuck_0")
    tracker.on_description({"control_period": 0.064, "episode_steps": 3, "robots": ["epuck_0"],
                            rc.EPISODE_START_STAMP_KEY: 0}, 0)
    for k in range(4):
        for topic in tp.ls + (tp.pose, tp.odom):
            tracker.on_message(topic, k, k * PERIOD)
        tracker.on_message(tp.task_flag, k)
        if k != 2:
            tracker.on_message(tp.carrying, k)
    counts = tracker.summary()["topics"]
    assert counts[tp.carrying] == {"received": 3, "expected": 4}
    assert counts[tp.task_flag] == {"received": 4, "expected": 4}


def test_a_step_waits_for_its_carrying_message_and_a_lost_one_costs_one_step():
    asm = ObservationAssembler(need_pose=True, need_carrying=True)
    pose = np.zeros(3)

    def lights(stamp):
        out = [asm.add_light(i, stamp, 4000.0) for i in range(8)]
        return [r for r in out if r is not None]

    assert asm.add_pose(1, pose) is None and lights(1) == []        # complete but for carrying
    reading = asm.add_carrying(True)
    assert reading is not None and reading.stamp_ns == 1 and reading.carrying is True
    # step 2's carrying is lost: step 2 waits, and step 3 (whose carrying comes last) is not shifted
    assert asm.add_pose(2, pose) is None and lights(2) == []
    assert asm.add_pose(3, pose) is None and asm.dropped == 1
    assert lights(3) == []
    reading = asm.add_carrying(False)
    assert reading.stamp_ns == 3 and reading.carrying is False
    # a carrying message that overtakes its step's messages is kept for that step
    assert asm.add_carrying(True) is None
    asm.add_pose(4, pose)
    (reading,) = lights(4)
    assert reading.stamp_ns == 4 and reading.carrying is True
    # tasks without carrying do not wait for it
    plain = ObservationAssembler(need_pose=False)
    assert [plain.add_light(i, 7, 1.0) for i in range(8)][-1].carrying is None
