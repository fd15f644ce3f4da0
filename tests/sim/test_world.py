"""SwarmWorld and BatchedSwarmEnv: seeding, shapes, episodes, auto-reset, metrics."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.world import SwarmWorld


def _rollout(world, steps, seed=0):
    rng = np.random.default_rng(seed)
    trace = []
    for _ in range(steps):
        world.step(rng.uniform(0, 0.3, world.poses.shape[:2]), rng.uniform(-3, 3, world.poses.shape[:2]))
        trace.append((world.poses.copy(), world.raw_light.copy(), world.rewards.copy(), world.flags.copy()))
    return trace


@pytest.mark.parametrize("task", ["searching", "navigation"])
def test_same_seed_same_episode_bit_for_bit(task):
    cfg = SimConfig(task=task)
    a, b = SwarmWorld(cfg, 3, seed=7), SwarmWorld(cfg, 3, seed=7)
    np.testing.assert_array_equal(a.boxes, b.boxes)
    ta, tb = _rollout(a, 150), _rollout(b, 150)
    for xa, xb in zip(ta, tb):
        for u, v in zip(xa, xb):
            np.testing.assert_array_equal(u, v)
    # reset(seed) on a used world replays the same episode as a fresh world
    a.reset(seed=7)
    tc = _rollout(a, 150)
    for xa, xc in zip(tb, tc):
        for u, v in zip(xa, xc):
            np.testing.assert_array_equal(u, v)


def test_different_seeds_arenas_and_episodes_differ():
    cfg = SimConfig()
    a, b = SwarmWorld(cfg, 2, seed=1), SwarmWorld(cfg, 2, seed=2)
    assert not np.array_equal(a.poses, b.poses)
    assert not np.array_equal(a.poses[0], a.poses[1])          # arenas of one batch differ
    first = a.poses.copy()
    a.reset()
    assert not np.array_equal(first, a.poses)                  # next episode, new layout
    assert a.arena_episode.tolist() == [1, 1]


@pytest.mark.parametrize("task", ["searching", "navigation"])
def test_layouts_are_free_and_valid(task):
    cfg = SimConfig(task=task, num_robots=10)
    world = SwarmWorld(cfg, 8, seed=5)
    p = world.poses
    assert (np.abs(p[..., :2]) < 1.5 - 0.037).all()
    d = np.linalg.norm(p[:, :, None, :2] - p[:, None, :, :2], axis=-1) + np.eye(10) * 9
    assert d.min() > 2 * 0.037
    if task == "navigation":
        assert (world.nav_distance > cfg.goal_radius).all() and not world.flags.any()
    else:
        db = np.linalg.norm(p[:, :, None, :2] - world.boxes[:, None, :, :], axis=-1)
        assert db.min() > 0.037 + cfg.find_radius - 1e-9
        assert world.boxes.shape == (8, 10, 2)


def test_state_shapes_and_types():
    cfg = SimConfig(num_robots=4, num_boxes=6)
    world = SwarmWorld(cfg, 3, seed=0)
    world.step(0.1, 0.2)
    assert world.poses.shape == (3, 4, 3)
    assert world.raw_light.shape == (3, 4, 8) and world.raw_light.dtype == np.int32
    assert world.brightness.shape == (3, 4, 8)
    np.testing.assert_allclose(world.brightness, (4095 - world.raw_light) / 4095)
    assert world.observations.shape == (3, 4, 8) and world.observations.dtype == np.float32
    assert world.rewards.shape == (3, 4) and world.flags.dtype == bool
    assert world.boxes.shape == (3, 6, 2) and world.box_collect_step.shape == (3, 6)
    assert world.step_count == 1 and world.sim_time == pytest.approx(0.064)
    nav = SwarmWorld(SimConfig(task="navigation"), 2, seed=0)
    assert nav.observations.shape == (2, 5, 2)


def test_episode_is_800_steps_and_metrics_are_complete():
    world = SwarmWorld(SimConfig(), 1, seed=3)
    steps = 0
    while not world.done:
        world.step(0.2, 0.3)
        steps += 1
    assert steps == 800
    m = world.episode_metrics()[0]
    for key in ("boxes_collected", "collect_times_s", "time_all_collected_s", "episode_return",
                "episode_return_mean", "path_length_m", "steps", "duration_s"):
        assert key in m
    assert m["steps"] == 800 and m["duration_s"] == pytest.approx(51.2)
    assert len(m["episode_return"]) == 5 and len(m["path_length_m"]) == 5


def test_vec_env_api_and_auto_reset():
    cfg = SimConfig(episode_steps=30)
    env = BatchedSwarmEnv(cfg, num_arenas=2, seed=4)
    obs = env.reset()
    assert obs.shape == (10, 8) and obs.dtype == np.float32 and env.num_envs == 10
    rng = np.random.default_rng(0)
    for t in range(1, 31):
        prev = obs
        obs, rew, flags, dones, info = env.step(rng.uniform(-1, 1, (10, 2)))
        np.testing.assert_array_equal(info["prev_observation"], prev)
        assert rew.shape == (10,) and flags.shape == (10,) and dones.shape == (10,)
        if t < 30:
            assert not dones.any() and info["episode_metrics"] == []
            np.testing.assert_array_equal(info["terminal_observation"], obs)
    assert dones.all()
    assert [m["arena"] for m in info["episode_metrics"]] == [0, 1]
    assert all(m["steps"] == 30 for m in info["episode_metrics"])
    assert not np.array_equal(info["terminal_observation"], obs)   # obs is the next episode's first
    # construction is episode 0, env.reset() started episode 1, the auto-reset episode 2
    assert env.world.step_count == 0 and env.world.arena_episode.tolist() == [2, 2]
    obs2, *_ = env.step(np.zeros((10, 2)))
    assert env.world.arena_steps.tolist() == [1, 1]


def test_vec_env_rejects_bad_actions_and_stops_on_nan():
    env = BatchedSwarmEnv(SimConfig(num_robots=2), num_arenas=1, seed=0)
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(np.zeros((3, 2)))
    before = env.world.poses.copy()
    obs, *_ = env.step(np.full((2, 2), np.nan))
    assert np.isfinite(obs).all()
    np.testing.assert_allclose(env.world.poses[..., :2], before[..., :2], atol=1e-9)


def test_vec_env_seeded_runs_are_identical():
    def run():
        env = BatchedSwarmEnv(SimConfig(episode_steps=20), num_arenas=2, seed=9)
        rng = np.random.default_rng(1)
        out = []
        for _ in range(45):
            o, r, f, d, _ = env.step(rng.uniform(-1, 1, (10, 2)))
            out.append((o, r, f, d))
        return out
    for a, b in zip(run(), run()):
        for u, v in zip(a, b):
            np.testing.assert_array_equal(u, v)


def test_auto_reset_layouts_are_valid_and_boxes_come_back():
    cfg = SimConfig(num_robots=8, num_boxes=12)
    world = SwarmWorld(cfg, 4, seed=8)
    world.box_collected[:, :5] = True                  # as if found
    world.physics.remove_boxes(world.box_collected)
    world.reset_arenas([0, 2])
    assert world.physics.box_enabled().tolist() == [[True] * 12, [False] * 5 + [True] * 7,
                                                    [True] * 12, [False] * 5 + [True] * 7]
    p = world.poses
    d = np.linalg.norm(p[:, :, None, :2] - p[:, None, :, :2], axis=-1) + np.eye(8) * 9
    assert d.min() > 2 * 0.037
    np.testing.assert_allclose(world.physics.poses(), world.poses, atol=1e-12)


def test_reset_arenas_only_touches_the_given_arenas():
    world = SwarmWorld(SimConfig(), 3, seed=2)
    for _ in range(5):
        world.step(0.2, 0.1)
    keep = world.poses[[0, 2]].copy()
    world.reset_arenas([1])
    np.testing.assert_array_equal(world.poses[[0, 2]], keep)
    assert world.arena_steps.tolist() == [5, 0, 5] and world.arena_episode.tolist() == [0, 1, 0]
    with pytest.raises(ValueError, match="out of range"):
        world.reset_arenas([3])


def test_place_validates_input():
    world = SwarmWorld(SimConfig(num_robots=2, num_boxes=1), 1, seed=0)
    with pytest.raises(ValueError, match="robot_poses"):
        world.place(robot_poses=np.zeros((1, 3, 3)))
    with pytest.raises(ValueError, match="inside the arena"):
        world.place(robot_poses=np.array([[[2.0, 0, 0], [0, 0, 0]]]))
    with pytest.raises(ValueError, match="boxes"):
        world.place(boxes=np.array([[[np.nan, 0.0]]]))
    with pytest.raises(ValueError, match="arena must be"):
        world.set_boxes(1, np.zeros((1, 2)))
    with pytest.raises(ValueError, match="boxes must be finite with shape"):
        world.set_boxes(0, np.zeros((2, 2)))


def test_set_boxes_and_robot_poses_per_arena():
    world = SwarmWorld(SimConfig(num_robots=1, num_boxes=2), 2, seed=0)
    for _ in range(3):
        world.step(0.1, 0.0)
    other = world.boxes[1].copy()
    world.set_boxes(0, np.array([[0.3, 0.0], [-1.0, 1.0]]))
    world.set_robot_poses(0, np.array([[0.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(world.boxes[0], [[0.3, 0.0], [-1.0, 1.0]])
    np.testing.assert_array_equal(world.boxes[1], other)
    assert world.brightness[0, 0, 0] > 0.2                     # re-sensed: facing the new box
    assert world.arena_steps.tolist() == [3, 3]


_DIGEST_SCRIPT = """
import hashlib, numpy as np
from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
env = BatchedSwarmEnv(SimConfig(episode_steps=40), num_arenas=3, seed=21)
rng = np.random.default_rng(5)
h = hashlib.sha256()
for _ in range(100):
    obs, rew, flags, dones, info = env.step(rng.uniform(-1, 1, (15, 2)))
    for a in (obs, rew, flags, env.world.poses, env.world.raw_light):
        h.update(np.ascontiguousarray(a).tobytes())
print(h.hexdigest())
"""


def test_seeded_runs_agree_across_processes():
    import subprocess
    import sys
    digests = {subprocess.run([sys.executable, "-c", _DIGEST_SCRIPT], capture_output=True, text=True,
                              check=True, timeout=120).stdout.strip() for _ in range(2)}
    assert len(digests) == 1 and len(next(iter(digests))) == 64
