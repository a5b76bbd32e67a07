"""The recording's log-spaced histograms (services/evaluator/histogram.py)."""

import numpy as np

from reach.services.evaluator import histogram


def test_edges_span_the_positive_values_in_whole_decades():
    e = histogram.log_edges([0.03, 0.2, 25.0, 0.0, float("nan")])
    assert np.isclose(e[0], 0.01) and np.isclose(e[-1], 100.0)
    assert len(e) == 4 * histogram.BINS_PER_DECADE + 1
    assert np.allclose(histogram.log_edges([]), 10.0 ** np.linspace(0, 1, histogram.BINS_PER_DECADE + 1))
    far = histogram.log_edges([1e-15, 10.0])  # a stray near-zero value: at most MAX_DECADES
    assert np.isclose(np.log10(far[-1] / far[0]), histogram.MAX_DECADES)


def test_shares_add_up_to_100_with_out_of_range_values_in_the_end_bins():
    e = histogram.log_edges([0.1, 10.0])
    pct, n = histogram.shares([0.0, 0.15, 5.0, 1e6], e)
    assert n == 4 and np.isclose(pct.sum(), 100.0)
    assert pct[0] == 50.0 and pct[-1] == 25.0  # 0 and 0.15 in the first bin, 1e6 in the last
    assert histogram.shares([], e)[1] == 0


def test_grouped_bars_split_each_bin():
    e = histogram.log_edges([1.0, 10.0])
    x0, w = histogram.grouped_bars(e, 0, 2)
    x1, _ = histogram.grouped_bars(e, 1, 2)
    assert np.allclose(w, 0.125) and np.allclose(x1 - x0, 0.125) and np.isclose(x0[0], 0.0625)
