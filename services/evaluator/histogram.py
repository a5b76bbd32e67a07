"""Log-spaced histograms of a metric (end distance in cm, norm jerk), for the recording's
distribution views: pure numpy, no rerun.

The values of one experiment span several decades (the oracle's 0.03 cm beside the faithful
planner's 25 cm), so the bins are equal in log10: BINS_PER_DECADE per decade, from the decade
below the smallest positive value to the decade above the largest, shared by every condition and
method of the experiment so that their bars line up.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

BINS_PER_DECADE = 4
MAX_DECADES = 8  # a stray near-zero value must not stretch the axis over 15 empty decades


def log_edges(values: Iterable[float], per_decade: int = BINS_PER_DECADE) -> np.ndarray:
    """Bin edges (value units, increasing) at whole decades and per_decade steps between, spanning
    the finite positive ``values`` (at most MAX_DECADES, the top ones kept); one decade around 1
    when there is none."""
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        lo, hi = 0, 1
    else:
        lo, hi = int(np.floor(np.log10(v.min()))), int(np.ceil(np.log10(v.max())))
        hi = max(hi, lo + 1)
        lo = max(lo, hi - MAX_DECADES)
    return 10.0 ** np.linspace(lo, hi, (hi - lo) * per_decade + 1)


def shares(values: Iterable[float], edges: np.ndarray) -> tuple[np.ndarray, int]:
    """The percentage of the finite ``values`` in each bin of ``edges`` and their number; values
    below the first edge (zeros included) count in the first bin, above the last in the last, so
    the bars always add up to 100 %."""
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return np.zeros(len(edges) - 1), 0
    idx = np.clip(np.searchsorted(edges, v, side="right") - 1, 0, len(edges) - 2)
    counts = np.bincount(idx, minlength=len(edges) - 1)
    return 100.0 * counts / v.size, int(v.size)


def grouped_bars(edges: np.ndarray, slot: int, n_slots: int) -> tuple[np.ndarray, np.ndarray]:
    """Bar centres and widths on a log10 axis for the ``slot``-th of ``n_slots`` series sharing the
    bins (a grouped histogram: each bin split into n_slots side-by-side bars, so methods that share
    a condition's view do not hide each other)."""
    x = np.log10(edges)
    w = np.diff(x) / max(n_slots, 1)
    return x[:-1] + (slot + 0.5) * w, w
