"""BatchedSwarmEnv.snapshot / restore and SwarmWorld.episode_start: exact rebuild, clear refusals."""
import json

import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.vec_env import BatchedSwarmEnv
from epuck_sim.world import SwarmWorld

CFG = SimConfig(task="searching", num_robots=3, num_boxes=6, episode_steps=40)


def _actions(steps, rows, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, size=(steps, rows, 2))


def _trace(env, actions):
    out = []
    for a in actions:
        obs, rewards, flags, dones, info = env.step(a)
        out.append((obs, rewards, flags, dones, env.world.poses.copy(), env.world.physics.velocities()))
    return out


def _assert_same(ta, tb):
    assert len(ta) == len(tb)
    for xa, xb in zip(ta, tb):
        for u, v in zip(xa, xb):
            np.testing.assert_array_equal(u, v)


@pytest.mark.parametrize("task", ["searching", "foraging"])
def test_restore_continues_bit_for_bit_mid_episode(task):
    cfg = CFG.replace(task=task)
    env = BatchedSwarmEnv(cfg, num_arenas=2, seed=4, fresh_physics=True)
    acts = _actions(150, env.num_envs)
    _trace(env, acts[:95])                           # two episode ends, then 15 steps into episode 3
    state, actions = env.snapshot()
    assert actions.shape == (15, env.num_envs, 2) and actions.dtype == np.float64
    state = json.loads(json.dumps(state))            # as a checkpoint's JSON sidecar holds it
    obs_now = env.world.observations.reshape(env.num_envs, -1).copy()
    reference = _trace(env, acts[95:])
    other = BatchedSwarmEnv(cfg, num_arenas=2, seed=99, fresh_physics=True)
    other.step(acts[0])                              # a used env with another seed
    np.testing.assert_array_equal(other.restore(state, actions), obs_now)
    _assert_same(reference, _trace(other, acts[95:]))


def test_fresh_physics_rebuilds_the_space_only_when_every_arena_ends():
    for fresh in (False, True):
        env = BatchedSwarmEnv(CFG, num_arenas=2, seed=1, fresh_physics=fresh)
        space = env.world.physics.space
        _trace(env, _actions(40, env.num_envs))       # exactly one episode: auto-reset at its end
        assert (env.world.physics.space is space) != fresh
        assert list(env.world.arena_episode) == [1, 1]
        assert (env.snapshot() is None) != fresh      # the old space's history cannot be rebuilt
    env.reset(seed=1)
    assert env.snapshot()[1].shape == (0, env.num_envs, 2)


def test_episode_start_replays_the_full_reset():
    a, b = SwarmWorld(CFG, 2, seed=8), SwarmWorld(CFG, 2, seed=3)
    for _ in range(12):
        a.step(0.1, 1.0)
    a.reset()
    start = json.loads(json.dumps(a.episode_start()))
    assert start["seed"] == 8 and start["arena_episode"] == [1, 1]
    b.restore_episode_start(start)
    for name in ("poses", "boxes", "raw_light", "brightness", "observations", "arena_episode"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for _ in range(10):
        a.step(0.12, -0.5)
        b.step(0.12, -0.5)
    np.testing.assert_array_equal(a.raw_light, b.raw_light)
    np.testing.assert_array_equal(a.physics.velocities(), b.physics.velocities())


@pytest.mark.parametrize("change, match", [
    (lambda s: s.pop("noise_rng"), "noise_rng"),
    (lambda s: s.update(arena_episode=[1]), "arena_episode must be 2"),
    (lambda s: s.update(arena_episode=[1, -1]), "arena_episode"),
    (lambda s: s.update(seed=-3), "seed"),
    (lambda s: s.update(noise_rng={"bit_generator": "PCG64", "state": "x"}), "noise_rng is not a PCG64 state"),
])
def test_bad_episode_start_is_refused_by_name_and_changes_nothing(change, match):
    world = SwarmWorld(CFG, 2, seed=8)
    start = world.episode_start()
    change(start)
    poses = world.poses.copy()
    with pytest.raises(ValueError, match=match):
        world.restore_episode_start(start)
    np.testing.assert_array_equal(world.poses, poses)


def test_restore_refuses_another_env_by_name():
    env = BatchedSwarmEnv(CFG, num_arenas=2, seed=0, fresh_physics=True)
    env.step(_actions(1, env.num_envs)[0])
    state, actions = env.snapshot()
    with pytest.raises(ValueError, match="num_arenas"):
        BatchedSwarmEnv(CFG, num_arenas=3, seed=0, fresh_physics=True).restore(state, actions)
    with pytest.raises(ValueError, match=r"sim_config \(episode_steps\)"):
        BatchedSwarmEnv(CFG.replace(episode_steps=50), num_arenas=2, seed=0, fresh_physics=True).restore(state, actions)
    with pytest.raises(ValueError, match="fresh_physics"):
        BatchedSwarmEnv(CFG, num_arenas=2, seed=0).restore(state, actions)
    with pytest.raises(ValueError, match=r"actions must be float64 of shape \(T, 6, 2\)"):
        BatchedSwarmEnv(CFG, num_arenas=2, seed=0, fresh_physics=True).restore(state, actions[:, :4])
