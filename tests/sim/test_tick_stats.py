"""The simulator's timing statistics: constant memory, percentiles within one bin of numpy's."""
import numpy as np

from epuck_sim.tick_stats import DurationHistogram, TickStats


def test_percentiles_are_within_a_bin_of_the_exact_ones():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.lognormal(np.log(0.003), 0.6, 5000), np.zeros(500), [0.2]])
    h = DurationHistogram()
    for v in values:
        h.add(float(v))
    size = h.counts.nbytes
    for q in (50, 90, 99):
        exact = float(np.percentile(values, q, method="inverted_cdf"))
        assert abs(h.percentile(q) - exact) <= 0.03 * exact, (q, h.percentile(q), exact)
    assert h.max == 0.2 and len(h) == len(values) and h.percentile(100) == 0.2
    assert h.percentile(5) == 0.0                          # the zeros
    for v in values:                                      # twice the data, the same memory
        h.add(float(v))
    assert h.counts.nbytes == size
    assert DurationHistogram().percentile(99) == 0.0


def test_tick_stats_count_missed_periods_and_clamp_early_ticks():
    t = TickStats(0.064)
    t.tick(0.0, 0.064)
    t.tick(0.064, 0.070)             # 6 ms early: lateness 0
    t.tick(0.3, 0.02)                # next call jumped 3 periods ahead: 2 missed
    s = t.summary()
    assert s["ticks"] == 3 and s["missed_periods"] == 2
    assert abs(s["jitter_max_ms"] - 44.0) < 1e-9 and s["jitter_p50_ms"] == 0.0
