"""Feature extractor (policy_node.irl_features, imported by the policy node and the trainer):
phi ranges, bin edges, the shift at episode and robot boundaries."""
import math

import numpy as np
import pytest

from policy_node import irl_features as F


def test_every_public_name_exists():
    assert all(hasattr(F, name) for name in F.__all__)


def test_light_phi_maps_raw_counts_to_brightness():
    raw = np.array([0.0, 4095.0, 2047.5, -10.0, 5000.0])
    np.testing.assert_allclose(F.light_phi(raw), [1.0, 0.0, 0.5, 1.0, 0.0])


def test_distance_and_angle_phi_ranges():
    np.testing.assert_allclose(F.distance_phi(np.array([0.0, 1.5, 3.0, 4.0])), [0, 0.5, 1, 1])
    np.testing.assert_allclose(F.angle_phi(np.array([-math.pi, 0.0, math.pi])), [0, 0.5, 1])


def test_eq6_general_form():
    # Eq. 6 with Max_Value -> Max_Output and Min_Value -> Min_Output.
    np.testing.assert_allclose(F.phi(np.array([2.0, 4.0, 3.0]), 2.0, 4.0), [0.0, 1.0, 0.5])


def test_bin_edges_and_centres():
    x = np.array([0.0, 0.199999, 0.2, 0.39, 0.4, 0.6, 0.79, 0.8, 0.999, 1.0])
    expected = [0.1, 0.1, 0.3, 0.3, 0.5, 0.7, 0.7, 0.9, 0.9, 0.9]
    np.testing.assert_allclose(F.segment(x), expected)


def test_sequences_shift_within_each_sequence_only():
    # two robots (or two episodes) with 3 and 2 states: 2 + 1 rows, none crossing.
    a = np.array([[4095.0, 0.0], [2047.5, 4095.0], [0.0, 2047.5]])
    b = np.array([[0.0, 0.0], [4095.0, 4095.0]])
    rows = F.features_from_sequences("searching", [(a, [0, 0, 1]), (b, [1, 0])], "continuous")
    np.testing.assert_allclose(rows, [[0.0, 0.5, 1.0, 0.0, 0.0],
                                      [0.5, 1.0, 0.0, 0.5, 1.0],
                                      [1.0, 0.0, 1.0, 0.0, 0.0]])


def test_shift_features_drops_first_row_of_each_sequence():
    norm = np.array([[0.1, 0.1], [0.2, 0.2], [0.9, 0.9], [0.8, 0.8], [0.7, 0.7]])
    flags = np.array([0, 1, 0, 0, 1])
    ids = np.array([0, 0, 1, 1, 1])     # rows 0-1 robot A; rows 2-4 robot B (or next episode)
    rows = F.shift_features(norm, flags, ids, "continuous")
    np.testing.assert_allclose(rows[:, 0], [0.1, 0.9, 0.8])
    np.testing.assert_allclose(rows[:, 1], [0.2, 0.8, 0.7])
    np.testing.assert_allclose(rows[:, 4], [1, 0, 1])


def test_shift_features_rejects_interleaved_sequences():
    with pytest.raises(ValueError, match="contiguous"):
        F.shift_features(np.zeros((3, 2)), np.zeros(3), np.array([0, 1, 0]), "continuous")


def test_navigation_segmented_values_in_unit_range():
    raw = np.array([[0.0, -math.pi], [3.0, math.pi], [1.0, 0.0]])
    rows = F.features_from_sequences("navigation", [(raw, [0, 1, 0])], "segmented")
    assert rows.shape == (2, 5)
    np.testing.assert_allclose(rows[0], [0.1, 0.9, 0.1, 0.9, 1.0], atol=1e-6)
    np.testing.assert_allclose(rows[1], [0.9, 0.3, 0.9, 0.5, 0.0], atol=1e-6)
    assert set(np.unique(rows[:, :4])) <= set(np.float32(F.BIN_CENTRES))


def test_obs_features_match_raw_features():
    rng = np.random.default_rng(0)
    raw = rng.uniform(0, 4095, size=(6, 8))
    obs = (4095 - raw) / 4095
    rows_obs = F.features_from_obs("searching", obs[:-1], obs[1:], np.zeros(5), "continuous")
    rows_raw = F.features_from_sequences("searching", [(raw[:, [0, 7]], np.zeros(6))], "continuous")
    np.testing.assert_allclose(rows_obs, rows_raw, atol=1e-6)


def test_bad_input_errors_name_the_problem():
    with pytest.raises(ValueError, match="task"):
        F.normalise_raw("flocking", np.zeros((2, 2)))
    with pytest.raises(ValueError, match="mode"):
        F.assemble(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), "binned")
    with pytest.raises(ValueError, match="NaN"):
        F.normalise_raw("searching", np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="sequence 0"):
        F.features_from_sequences("searching", [(np.zeros((3, 2)), np.zeros(2))], "continuous")
