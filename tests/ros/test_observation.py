"""Unit tests of the policy node's observation assembly and light encodings."""
import math

import numpy as np
import pytest

from epuck_sim.light import irradiance_to_raw, raw_to_brightness
from policy_node.observation import ObservationAssembler, light_fault, to_brightness


def test_a_step_is_complete_once_all_eight_lights_of_one_stamp_arrived():
    asm = ObservationAssembler(need_pose=False)
    for i in range(7):
        assert asm.add_light(i, 100, 4000.0 - i) is None
    reading = asm.add_light(7, 100, 3993.0)
    assert reading is not None and reading.stamp_ns == 100
    np.testing.assert_array_equal(reading.light, 4000.0 - np.arange(8))
    assert asm.add_light(0, 100, 1.0) is None and asm.stale == 1     # duplicate of a done step


def test_navigation_needs_the_pose_of_the_same_stamp():
    asm = ObservationAssembler(need_pose=True)
    for i in range(8):
        assert asm.add_light(i, 5, 4095.0) is None
    assert asm.add_pose(4, np.array([0.0, 0.0, 0.0])) is None           # older stamp: stale
    reading = asm.add_pose(5, np.array([0.1, 0.2, 0.3]))
    assert reading is not None and reading.pose.tolist() == [0.1, 0.2, 0.3]


def test_a_newer_stamp_drops_an_incomplete_step():
    asm = ObservationAssembler(need_pose=False)
    asm.add_light(0, 1, 4095.0)
    assert asm.add_light(1, 2, 100.0) is None and asm.dropped == 1
    assert asm.add_light(3, 1, 0.0) is None and asm.stale == 1       # late message of step 1 on ls3
    for i in range(8):
        reading = asm.add_light(i, 2, 100.0)
    assert reading is not None and reading.stamp_ns == 2 and asm.restarts == 0


def test_time_going_back_on_one_topic_starts_over_at_once():
    """A restarted simulator stamps from 0 again: its first step is assembled and handed out,
    not discarded as stale until the old time is passed again."""
    asm = ObservationAssembler(need_pose=True)
    for i in range(8):
        asm.add_light(i, 5_000, 1.0)
    assert asm.add_pose(5_000, np.zeros(3)) is not None
    assert asm.add_light(0, 0, 2.0) is None and asm.restarts == 1
    assert asm.last_restart == (5_000, 0)
    for i in range(1, 8):
        assert asm.add_light(i, 0, 2.0) is None
    reading = asm.add_pose(0, np.ones(3))
    assert reading is not None and reading.stamp_ns == 0 and asm.restarts == 1
    assert reading.light.tolist() == [2.0] * 8
    assert asm.add_light(0, 0, 3.0) is None and asm.restarts == 1       # a duplicate is no restart


def test_epuck_raw_encoding_matches_the_simulator_and_clips():
    raw = np.array([0, 1, 2047, 4095, 5000, -3, np.nan, np.inf])
    b = to_brightness(raw, "epuck_raw")
    np.testing.assert_allclose(b[:4], raw_to_brightness(raw[:4]))
    assert b[4] == 0.0 and b[5] == 1.0 and b[6] == 0.0 and b[7] == 0.0


def test_lux_encoding_gives_the_brightness_of_the_simulated_sensor():
    e = np.array([0.0, 0.01, 0.5, 1.0, 3.0, 40.0, 500.0, 1e4])
    via_raw = raw_to_brightness(irradiance_to_raw(e))
    np.testing.assert_allclose(to_brightness(e, "lux", 1.0), via_raw, atol=0.6 / 4095)
    assert to_brightness(np.array([-1.0, np.nan]), "lux").tolist() == [0.0, 0.0]


def test_unknown_encoding_and_bad_lux_scale_are_errors():
    with pytest.raises(ValueError, match="light encoding"):
        to_brightness(np.zeros(8), "volts")
    with pytest.raises(ValueError, match="lux_half"):
        to_brightness(np.zeros(8), "lux", 0.0)


def test_scalar_fast_paths_equal_the_numpy_functions():
    """The policy node's per-step shortcuts give exactly what the shared functions give."""
    from epuck_sim.kinematics import wheels_to_twist
    from policy_node.observation import raw_to_brightness_list
    from policy_node.policy_node import wheels_to_twist_scalar
    rng = np.random.default_rng(1)
    raw = np.concatenate([rng.uniform(-100, 4200, 500), [np.nan, np.inf, -np.inf, 0.0, 4095.0]])
    assert raw_to_brightness_list(raw.tolist()) == to_brightness(raw, "epuck_raw").tolist()
    a = rng.uniform(-1.5, 1.5, size=(2000, 2)).astype(np.float32)
    a[:4] = [[np.nan, 0.0], [0.0, np.inf], [1.0, -1.0], [-0.0, 0.0]]
    v, w = wheels_to_twist(a)
    got = np.array([wheels_to_twist_scalar(l, r) for l, r in a.tolist()])
    np.testing.assert_array_equal(got[:, 0], v)
    np.testing.assert_array_equal(got[:, 1], w)


@pytest.mark.parametrize("learned_std", [False, True])
def test_numpy_actor_equals_torch(learned_std):
    import torch
    from policy_node.actor import ActorPolicy
    from policy_node.ppo.networks import Actor
    torch.manual_seed(0)
    policy = ActorPolicy(Actor(8, learned_std=learned_std), action_std=0.3)
    obs = np.random.default_rng(0).uniform(size=(64, 8)).astype(np.float32)
    np.testing.assert_allclose(np.array([policy.act_one(o) for o in obs]), policy.act(obs), atol=1e-6)
    policy.reseed(4)
    sampled = policy.act(obs[:6], deterministic=False)
    policy.reseed(4)
    one_by_one = np.array([policy.act_one(o, deterministic=False) for o in obs[:6]])
    np.testing.assert_allclose(one_by_one, sampled, atol=1e-6)
    with pytest.raises(ValueError, match="shape"):
        policy.act_one(obs[:2])


@pytest.mark.parametrize("value, encoding, expected", [
    (math.nan, "epuck_raw", "ls3 = nan is not finite"), (math.inf, "lux", "ls3 = inf is not finite"),
    (-math.inf, "epuck_raw", "ls3 = -inf is not finite"), (1e9, "epuck_raw", "outside the raw count range"),
    (-1.0, "epuck_raw", "outside the raw count range"), (-1e9, "lux", "negative irradiance")])
def test_a_light_value_out_of_its_encodings_range_is_a_named_fault(value, encoding, expected):
    values = [2000.0] * 8
    values[3] = value
    assert expected in light_fault(values, encoding)


def test_light_values_in_range_are_no_fault():
    assert light_fault([0.0, 4095.0] + [2000.0] * 6, "epuck_raw") is None
    assert light_fault([0.0, 1e9] + [2.0] * 6, "lux") is None
