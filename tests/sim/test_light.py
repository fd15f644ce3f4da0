"""Light model and raw/brightness encoding (DESIGN.md section 3)."""
import numpy as np
import pytest

from epuck_sim.config import SimConfig
from epuck_sim.constants import ROBOT_RADIUS
from epuck_sim.light import (RAW_DARK, LightModel, box_contributions, brightness_to_raw, irradiance_to_raw,
                             raw_to_brightness)

CFG = SimConfig()
MODEL = LightModel(CFG.light_intensity, CFG.light_softening, CFG.light_noise)
QUIET = LightModel(CFG.light_intensity, CFG.light_softening, 0.0)


def _read(model, robot, box, lit=True, rng=None):
    poses = np.asarray(robot, dtype=float).reshape(1, 1, 3)
    boxes = np.asarray(box, dtype=float).reshape(1, 1, 2)
    return model.measure(poses, boxes, np.array([[lit]]), rng).raw[0, 0]


def test_encoding_endpoints_and_round_trip():
    assert RAW_DARK == 4095
    np.testing.assert_allclose(raw_to_brightness([4095, 0, 2047.5, 5000, -3]), [0.0, 1.0, 0.5, 0.0, 1.0])
    assert raw_to_brightness(np.nan) == 0.0
    raw = np.arange(0, 4096)
    np.testing.assert_array_equal(brightness_to_raw(raw_to_brightness(raw)), raw)
    assert irradiance_to_raw(0.0) == 4095


def test_dark_arena_reads_4095_with_noise_on():
    rng = np.random.default_rng(0)
    raw = MODEL.measure(np.zeros((2, 3, 3)), np.array([[[0.5, 0.5]], [[0.2, 0.0]]]),
                        np.zeros((2, 1), dtype=bool), rng).raw
    assert (raw == 4095).all()


def test_sensor_facing_away_reads_dark():
    raw = _read(MODEL, (0.0, 0.0, np.pi), (0.3, 0.0), rng=np.random.default_rng(1))
    # box straight behind: the front sensors and all sensors within 90 deg of forward are dark
    assert raw[0] == raw[7] == raw[1] == raw[6] == 4095
    assert raw[3] < 4095 and raw[4] < 4095


def test_ls0_is_front_right_and_ls7_front_left():
    right = _read(QUIET, (0.0, 0.0, 0.0), (0.3 * np.cos(-0.4), 0.3 * np.sin(-0.4)))
    left = _read(QUIET, (0.0, 0.0, 0.0), (0.3 * np.cos(0.4), 0.3 * np.sin(0.4)))
    assert right[0] < right[7]          # lower raw = brighter
    assert left[7] < left[0]
    side_right = _read(QUIET, (0.0, 0.0, 0.0), (0.0, -0.3))
    assert np.argmin(side_right) == 2   # ls2 points at -90 deg
    side_left = _read(QUIET, (0.0, 0.0, 0.0), (0.0, 0.3))
    assert np.argmin(side_left) == 5


def test_approaching_a_box_raises_brightness_monotonically():
    distances = np.linspace(2.5, ROBOT_RADIUS + 0.03, 60)
    b = [raw_to_brightness(_read(QUIET, (0.0, 0.0, 0.0), (d, 0.0))) for d in distances]
    b = np.asarray(b)
    assert (np.diff(b[:, 0]) >= 0).all() and (np.diff(b[:, 7]) >= 0).all()
    assert b[0, 0] < 0.02 and b[-1, 0] > 0.9


def test_box_at_1p5_m_reads_clearly_above_noise():
    rng = np.random.default_rng(2)
    raws = np.array([_read(MODEL, (0.0, 0.0, 0.0), (1.5, 0.0), rng=rng)[0] for _ in range(300)])
    signal = 4095 - raws.mean()
    assert signal > 50 and signal > 10 * raws.std()


def test_find_threshold_reached_only_within_0p1_m_of_a_box():
    """Facing a box, LS0/LS7 exceed find_threshold only when the robot's front is within
    0.1 m of the box centre; from 0.1 m further on it never does, at any heading."""
    rng = np.random.default_rng(3)
    for d in np.linspace(ROBOT_RADIUS + 0.1, 1.5, 40):
        for yaw in np.linspace(-np.pi, np.pi, 24, endpoint=False):
            raw = _read(MODEL, (0.0, 0.0, yaw), (d, 0.0), rng=rng)
            assert raw_to_brightness(raw[[0, 7]]).max() <= CFG.find_threshold
    close = _read(MODEL, (0.0, 0.0, 0.0), (ROBOT_RADIUS + 0.05, 0.0), rng=rng)
    assert raw_to_brightness(close[[0, 7]]).max() > CFG.find_threshold


def test_batched_kernel_matches_float64_reference():
    rng = np.random.default_rng(4)
    poses = np.concatenate([rng.uniform(-1.4, 1.4, (3, 4, 2)), rng.uniform(-3, 3, (3, 4, 1))], axis=-1)
    boxes = rng.uniform(-1.4, 1.4, (3, 6, 2))
    lit = rng.random((3, 6)) > 0.3
    reading = QUIET.measure(poses, boxes, lit, None)
    contrib, d2 = box_contributions(poses, boxes, lit, QUIET.intensity, QUIET.softening)
    np.testing.assert_allclose(reading.irradiance, contrib.sum(-1), rtol=1e-4, atol=1e-9)
    fc, fd = reading.front()
    np.testing.assert_allclose(fc, contrib[:, :, [0, 7]], rtol=1e-4, atol=1e-9)
    mask = np.broadcast_to(lit[:, None, None, :], fd.shape)
    np.testing.assert_allclose(fd[mask], d2[:, :, [0, 7]][mask], rtol=1e-4)


def test_noise_is_seeded():
    a = MODEL.measure(np.zeros((1, 2, 3)), np.array([[[0.4, 0.1]]]), np.ones((1, 1), bool), np.random.default_rng(5))
    b = MODEL.measure(np.zeros((1, 2, 3)), np.array([[[0.4, 0.1]]]), np.ones((1, 1), bool), np.random.default_rng(5))
    np.testing.assert_array_equal(a.raw, b.raw)


@pytest.mark.parametrize("n_boxes", [0, 1])
def test_measure_handles_tiny_shapes(n_boxes):
    reading = MODEL.measure(np.zeros((1, 1, 3)), np.full((1, n_boxes, 2), 0.5), np.ones((1, n_boxes), bool), None)
    assert reading.raw.shape == (1, 1, 8)
