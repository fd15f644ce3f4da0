"""Property tests of phi (Eq. 6) and the IRL features (policy_node.irl_features, imported
directly by the policy node and the trainer): ranges, monotonicity, the exact brightness formula, the per-sequence shift
and the five bins."""
import math

import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from epuck_sim.tasks import task_names
from policy_node import irl_features as F

SETTINGS = settings(max_examples=50, deadline=None)
ANY = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@SETTINGS
@given(hnp.arrays(np.float64, st.integers(1, 30), elements=ANY), st.floats(-100, 100), st.floats(-100, 100))
def test_phi_is_clipped_monotone_and_maps_the_ends(s, lo, hi):
    if abs(hi - lo) < 1e-6:
        hi = lo + 1.0
    out = F.phi(s, lo, hi)
    assert np.all((out >= 0.0) & (out <= 1.0))
    order = np.argsort(s, kind="stable")
    steps = np.diff(out[order])
    assert np.all(steps >= -1e-12) if hi > lo else np.all(steps <= 1e-12)
    np.testing.assert_allclose(F.phi(np.array([lo, hi]), lo, hi), [0.0, 1.0], atol=1e-9)


@SETTINGS
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 20), st.just(2)), elements=st.floats(0, F.RAW_DARK)))
def test_light_phi_is_the_brightness_formula(raw):
    np.testing.assert_allclose(F.light_phi(raw), (F.RAW_DARK - raw) / F.RAW_DARK, atol=1e-12)
    np.testing.assert_allclose(F.normalise_raw("searching", raw), (F.RAW_DARK - raw) / F.RAW_DARK, atol=1e-12)


@SETTINGS
@given(hnp.arrays(np.float64, st.integers(1, 40), elements=st.floats(-2, 3)))
def test_segment_keeps_each_value_in_its_bin(x):
    seg = F.segment(x)
    clipped = np.clip(x, 0.0, 1.0)
    assert set(np.round(seg, 12)) <= set(np.round(F.BIN_CENTRES, 12))
    assert np.all(np.abs(seg - clipped) <= 0.1 + 1e-12)
    order = np.argsort(x, kind="stable")
    assert np.all(np.diff(seg[order]) >= 0)


def _sequences(task):
    lo, hi = ((0.0, F.RAW_DARK), (0.0, F.RAW_DARK)) if task == "searching" else ((0.0, 3.0), (-math.pi, math.pi))
    state = st.tuples(st.floats(*lo), st.floats(*hi))
    seq = st.integers(1, 8).flatmap(lambda t: st.tuples(st.lists(state, min_size=t, max_size=t),
                                                         st.lists(st.booleans(), min_size=t, max_size=t)))
    return st.lists(seq, min_size=1, max_size=5)


@SETTINGS
@given(st.sampled_from(task_names()), st.data())
def test_shift_never_crosses_a_sequence_and_modes_agree(task, data):
    seqs = data.draw(_sequences(task))
    raws = [np.array(r, np.float64) for r, _ in seqs]
    flags = [np.array(f, bool) for _, f in seqs]
    cont = F.features_from_sequences(task, list(zip(raws, flags)), "continuous")
    assert cont.shape == (sum(len(r) - 1 for r in raws), F.NUM_FEATURES)
    assert np.all((cont >= 0.0) & (cont <= 1.0))
    # row by row: [x1_{t-1}, x1_t, x2_{t-1}, x2_t, flag_t] of the same sequence
    expected = []
    for r, f in zip(raws, flags):
        norm = F.normalise_raw(task, r)
        for t in range(1, len(r)):
            expected.append([norm[t - 1, 0], norm[t, 0], norm[t - 1, 1], norm[t, 1], float(f[t])])
    np.testing.assert_allclose(cont, np.array(expected, np.float32).reshape(-1, 5), atol=1e-6)
    # the flat-table path with sequence ids gives the same rows
    ids = np.concatenate([np.full(len(r), i) for i, r in enumerate(raws)])
    flat = F.shift_features(F.normalise_raw(task, np.concatenate(raws)), np.concatenate(flags), ids, "continuous")
    np.testing.assert_array_equal(flat, cont)
    # segmented = the bins of continuous; the flag column untouched
    seg = F.features_from_sequences(task, list(zip(raws, flags)), "segmented")
    np.testing.assert_allclose(seg, F.segment_features(cont), atol=1e-6)
    np.testing.assert_array_equal(seg[:, 4], cont[:, 4])


@SETTINGS
@given(hnp.arrays(np.float64, (6, 2), elements=st.floats(0, 1)), st.booleans())
def test_denormalise_inverts_navigation_phi(pairs, flag):
    d, theta = pairs[:, 0] * 3.0, pairs[:, 1] * 2 * math.pi - math.pi
    norm = F.normalise_raw("navigation", np.stack([d, theta], axis=1))
    rows = F.assemble(norm[:-1], norm[1:], np.full(5, flag), "continuous")
    back = F.denormalise("navigation", rows)
    np.testing.assert_allclose(back["D"], d[1:], atol=1e-5)
    np.testing.assert_allclose(back["theta_prev"], theta[:-1], atol=1e-5)
    assert np.all(back["flag"] == flag)
