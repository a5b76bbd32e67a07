"""The curious babbler's interest model (shared/babbling/interest.py): regions of the goal space
around the arc, learning progress per region, and goal choice that follows it."""

from __future__ import annotations

import numpy as np
import pytest

from reach.shared import config
from reach.shared.babbling import interest

CFG = config.load()
SPACE = interest.GoalSpace.around_arc(CFG)


def test_sampled_goals_lie_in_their_regions_and_around_the_arc():
    rng = np.random.default_rng(0)
    regions = rng.integers(SPACE.n_regions, size=500)
    goals = interest.sample_in(SPACE, CFG, rng, regions)
    np.testing.assert_array_equal(interest.region_of(SPACE, CFG, goals), regions)
    c = interest.coordinates(CFG, goals)
    assert (c[:, 0] >= CFG.task.arc_deg_min).all() and (c[:, 0] <= CFG.task.arc_deg_max).all()
    assert np.abs(c[:, 1:]).max() <= 0.10 + 1e-12


def test_progress_is_the_change_of_competence_over_the_window():
    assert interest.progress([-0.1] * 5, 10) == 0.0  # too few
    assert interest.progress([-0.1] * 10, 10) == 0.0  # flat
    assert interest.progress([-0.2] * 5 + [-0.1] * 5, 10) == pytest.approx(0.1)
    assert interest.progress([-0.1] * 5 + [-0.2] * 5, 10) == pytest.approx(0.1)  # getting worse counts too


def test_goal_choice_follows_a_planted_learning_progress_signal():
    m = interest.Interest(SPACE, window=10, eps=0.2)
    assert np.allclose(m.weights(), 1.0 / SPACE.n_regions)  # nothing learnt yet: uniform
    fast, slow = 3, 17
    for r in range(SPACE.n_regions):
        m.record(np.full(10, r), np.full(10, 0.05))  # every region: flat competence
    m.record(np.full(10, fast), np.linspace(0.15, 0.01, 10))  # one region improves fast
    m.record(np.full(10, slow), np.linspace(0.06, 0.04, 10))  # another slowly
    w = m.weights()
    assert w.argmax() == fast and w[fast] > w[slow] > w[0]
    assert w.sum() == pytest.approx(1.0) and w.min() == pytest.approx(0.2 / SPACE.n_regions)
    drawn = m.choose(np.random.default_rng(1), 5000)
    share = np.bincount(drawn, minlength=SPACE.n_regions) / drawn.size
    assert share[fast] == pytest.approx(w[fast], abs=0.03) and share[fast] > 10 * share[0]


def test_competence_is_capped():
    m = interest.Interest(SPACE, cap_m=0.2)
    m.record(np.array([0, 0]), np.array([5.0, 0.01]))
    assert m.competence[0] == [-0.2, -0.01]
