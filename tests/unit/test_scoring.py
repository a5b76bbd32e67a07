"""Scoring a reach (shared/evaluation/scoring.py) and a cell's counts (tables.cell): issue 10."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared.evaluation import scoring, tables

LO, HI = np.full(5, -2.0), np.full(5, 2.0)


def _reach(method: str, path_q: np.ndarray, reached, reason=None) -> dict:
    t = np.linspace(0, 1, 41)[:, None]
    cmd = np.hstack([0.3 * t**3 * np.ones((1, 5)), np.zeros((41, 5))])
    ex = dict(hand=np.zeros((41, 3)), final_hand=np.array([0.01, 0.0, 0.0]))
    return scoring.score(method, "E", "c", 0, np.zeros(3), np.zeros(5), ex, path_q, cmd, LO, HI, 0.05,
                         np.zeros(3), 3, None, reached, reason)


def test_a_failed_or_unmoved_plan_has_no_jerk():
    """Defect 1: a plan that never moved (< 4 points) or did not reach is not scored as jerk 0."""
    moved = np.cumsum(np.random.default_rng(0).normal(size=(20, 5)), axis=0) * 0.01
    ok = _reach("planner", moved, True, "goal")
    assert ok["jerk_scored"] and ok["norm_jerk"] > 0 and ok["physical_jerk"] > 0
    short = _reach("faithful", np.zeros((2, 5)), True, "goal")
    # a path of 2 neurons has no per-neuron jerk; its executed commands (41 samples) have one
    assert short["path_jerk"] is None and short["norm_jerk"] is not None
    miss_short = _reach("faithful", np.zeros((2, 5)), False, "max_step")
    assert miss_short["norm_jerk"] is None and miss_short["physical_jerk"] is None and not miss_short["jerk_scored"]
    miss = _reach("faithful", moved, False, "no_path")
    assert miss["norm_jerk"] is None and miss["distance_m"] == pytest.approx(0.01)
    base = _reach("oracle", None, None)
    assert base["jerk_scored"]


def test_cell_counts_scored_jerk_and_failures_apart():
    moved = np.cumsum(np.ones((20, 5)) * 0.01, axis=0) ** 2
    rows = [_reach("planner", moved, True, "goal"), _reach("planner", moved, False, "no_path"),
            _reach("planner", moved, False, "max_step"), _reach("planner", np.zeros((1, 5)), True, "goal"),
            scoring.failed("planner", "E", "c", 4, np.zeros(3), "unreachable")]
    c = tables.cell(rows, (1.0,))
    assert c["n"] == 5 and c["n_jerk"] == 2 and c["norm_jerk"]["n"] == 2 and c["path_jerk"]["n"] == 1
    assert c["failures"] == dict(total=3, unreachable=1, no_path=1, not_reached=1)
    assert c["distance_cm"]["n"] == 4


def test_every_method_gets_the_same_jerk_on_what_it_executed():
    """Defect 2: norm_jerk is taken on the executed commands (every dt) whatever the method; the
    per-neuron jerk of the planned path is its own field, for the planners only."""
    few = np.linspace(0, 1, 6)[:, None] ** 3 * np.ones((1, 5))  # 6 neurons, very jerky per point
    planner, oracle = _reach("planner", few, True, "goal"), _reach("oracle", None, None)
    assert planner["norm_jerk"] == pytest.approx(oracle["norm_jerk"])
    assert planner["path_jerk"] > 10 * planner["norm_jerk"]
    assert oracle["path_jerk"] is None
    c = tables.cell([planner, oracle], (1.0,))
    assert c["path_jerk"]["n"] == 1 and c["norm_jerk"]["n"] == 2


def test_cells_carry_median_intervals_and_the_spread_between_babbling_seeds():
    """Defect 7: every summary has a bootstrap interval of its median; records of several
    babbling seeds give per-seed medians and their spread."""
    moved = np.cumsum(np.ones((20, 5)) * 0.01, axis=0) ** 2
    rows = []
    for s, off in ((1, 0.0), (2, 0.01), (3, 0.03)):
        for k in range(5):
            r = _reach("planner", moved, True, "goal")
            r.update(distance_m=0.01 + off + 0.001 * k, babble_seed=s)
            rows.append(r)
    c = tables.cell(rows, (1.0,))
    lo, hi = c["distance_cm"]["median_ci"]
    assert lo <= c["distance_cm"]["median"] <= hi and len(c["steps"]["median_ci"]) == 2
    sp = c["seeds"]["distance_cm"]
    assert sp["per_seed"] == {"1": pytest.approx(1.2), "2": pytest.approx(2.2), "3": pytest.approx(4.2)}
    assert sp["range"] == pytest.approx(3.0)
    assert "seeds" not in tables.cell(rows[:5], (1.0,))
