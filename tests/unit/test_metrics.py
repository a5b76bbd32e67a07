"""The evaluator's metrics (shared/evaluation/metrics.py); the report writer is in test_report.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reach.shared.evaluation import metrics

LO, HI = np.zeros(5), np.ones(5)


# ------------------------------------------------------------------------------------ distance
def test_end_effector_distance_3_4_5():
    assert metrics.end_effector_distance([0.0, 0.0, 0.0], [0.3, 0.4, 0.0]) == pytest.approx(0.5)
    assert metrics.end_effector_distance(np.ones(3), np.ones(3)) == 0.0


# ------------------------------------------------------------------------------------ jerk
def test_norm_jerk_of_cubic_is_six_per_unit_step():
    t = np.arange(10.0)
    q = np.zeros((10, 5))
    q[:, 0] = t**3  # third difference of t^3 with unit step: exactly 6
    assert metrics.norm_jerk(q, LO, HI) == pytest.approx(6.0)
    # normalisation: range [0, 2] halves the values; the norm over joints combines joints
    assert metrics.norm_jerk(q, LO, 2 * HI) == pytest.approx(3.0)
    q2 = np.repeat(t[:, None] ** 3, 5, axis=1)
    assert metrics.norm_jerk(q2, LO, HI) == pytest.approx(6.0 * math.sqrt(5))
    # an offset lo does not change differences
    assert metrics.norm_jerk(q + 7.0, LO + 7.0, HI + 7.0) == pytest.approx(6.0)


def test_norm_jerk_straight_line_and_parabola_are_zero():
    t = np.linspace(0, 1, 41)[:, None]
    line = 0.2 + 0.5 * t * np.ones((1, 5))
    assert metrics.norm_jerk(line, LO, HI) == pytest.approx(0.0, abs=1e-12)
    assert metrics.norm_jerk(0.3 * t**2 * np.ones((1, 5)), LO, HI) == pytest.approx(0.0, abs=1e-12)


def test_norm_jerk_mean_over_valid_points_and_short_trajectories():
    q = np.zeros((5, 5))
    q[3, 0] = 1.0  # third differences (points 0..1): [1, -3] -> norms 1, 3 -> mean 2
    assert metrics.norm_jerk(q, LO, HI) == pytest.approx(2.0)
    # issue 10, defect 1: a path too short for a third difference has no jerk, not jerk 0
    assert math.isnan(metrics.norm_jerk(np.zeros((3, 5)), LO, HI))
    assert math.isnan(metrics.physical_jerk(np.zeros((3, 5)), 0.05))
    with pytest.raises(ValueError):
        metrics.norm_jerk(q, HI, LO)


def test_physical_jerk_divides_by_dt_cubed():
    dt = 0.05
    t = np.arange(20) * dt
    q = np.zeros((20, 5))
    q[:, 2] = 2.0 * t**3  # d3q/dt3 = 12 rad/s^3 exactly, also for finite differences
    assert metrics.physical_jerk(q, dt) == pytest.approx(12.0)


# ------------------------------------------------------------------------------------ others
def test_success_rates_small_array():
    d = np.array([0.005, 0.01, 0.015, 0.03, 0.2, np.nan])  # m
    s = metrics.success_rates(d)
    assert set(s) == {"success_1cm", "success_2cm", "success_5cm"}
    assert s["success_1cm"] == pytest.approx(2 / 6)
    assert s["success_2cm"] == pytest.approx(3 / 6)
    assert s["success_5cm"] == pytest.approx(4 / 6)
    assert metrics.success_rates([0.001], (0.5,)) == {"success_0.5cm": 1.0}
    assert all(math.isnan(v) for v in metrics.success_rates([]).values())


def test_path_length():
    Z = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]])
    assert metrics.path_length(Z) == pytest.approx(6.0)
    assert metrics.path_length(Z[:1]) == 0.0


def test_overshoot_known_and_none():
    start, target = np.zeros(3), np.array([0.2, 0.0, 0.0])
    # goes to x = 0.25 (5 cm past the target, also 1 cm sideways), comes back
    hand = np.array([[0.0, 0, 0], [0.1, 0.01, 0], [0.25, 0.01, 0], [0.21, 0, 0], [0.2, 0, 0]])
    assert metrics.overshoot(hand, start, target) == pytest.approx(0.05)
    approach = np.linspace(start, target, 10)
    assert metrics.overshoot(approach, start, target) == 0.0
    assert metrics.overshoot(approach[:5], start, target) == 0.0  # stops short
    assert metrics.overshoot(hand, target, target) == 0.0  # degenerate reach


def test_summarize_nan_safe_and_empty():
    s = metrics.summarize([1.0, 2.0, 3.0, 4.0, None, float("nan")])
    assert s["n"] == 4 and s["n_nan"] == 2
    assert s["mean"] == pytest.approx(2.5) and s["median"] == pytest.approx(2.5)
    assert s["q1"] == pytest.approx(1.75) and s["q3"] == pytest.approx(3.25)
    assert s["p90"] == pytest.approx(3.7) and s["std"] == pytest.approx(np.std([1, 2, 3, 4]))
    e = metrics.summarize([])
    assert e["n"] == 0 and all(math.isnan(e[k]) for k in ("mean", "median", "q1", "q3", "p90", "std"))


def test_bootstrap_median_interval_is_seeded_covers_the_median_and_shrinks_with_n():
    """Issue 10, defect 7: a 95 % percentile-bootstrap interval of the median, reproducible."""
    rng = np.random.default_rng(5)
    small, big = rng.normal(3.0, 1.0, 30), rng.normal(3.0, 1.0, 3000)
    lo, hi = metrics.bootstrap_median_ci(small)
    assert lo <= np.median(small) <= hi and (lo, hi) == metrics.bootstrap_median_ci(small)
    blo, bhi = metrics.bootstrap_median_ci(list(big) + [None, float("nan")])
    assert bhi - blo < (hi - lo) / 4 and blo < 3.0 + 0.1 and bhi > 3.0 - 0.1
    assert metrics.bootstrap_median_ci([2.0]) == (2.0, 2.0)
    assert all(math.isnan(x) for x in metrics.bootstrap_median_ci([]))
    with pytest.raises(ValueError):
        metrics.bootstrap_median_ci(small, level=1.0)
