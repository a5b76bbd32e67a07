"""The choice procedure on the validation goals (shared/evaluation/tuning.py): issue 10, defect 3."""

from __future__ import annotations

import math

import pytest

from reach.shared.evaluation import tuning


def test_one_at_a_time_finds_each_parameters_best_in_one_pass_scoring_each_setting_once():
    calls = []

    def score(s):
        calls.append(s)
        return (s["a"] - 2) ** 2 + (s["b"] - 30) ** 2 + (math.nan if s["a"] == 9 else 0.0)

    out = tuning.one_at_a_time({"a": 1, "b": 10}, {"a": (0, 1, 2, 9), "b": (10, 30, 50)}, score)
    assert out["choice"] == {"a": 2, "b": 30} and out["score"] == 0.0
    assert len(calls) == len({tuple(sorted(c.items())) for c in calls}) == 1 + 3 + 2
    assert out["trials"][0]["settings"] == {"a": 1, "b": 10}


def test_ties_keep_the_current_value_and_a_missing_base_is_an_error():
    out = tuning.one_at_a_time({"a": 1}, {"a": (0, 1, 2)}, lambda s: 1.0)
    assert out["choice"] == {"a": 1}
    with pytest.raises(ValueError):
        tuning.one_at_a_time({}, {"a": (1,)}, lambda s: 0.0)


def test_seed_roles_name_three_seeds():
    roles = tuning.seed_roles(1, 1001, 3001)
    assert [r["seed"] for r in roles] == [1, 1001, 3001] and "never looked at" in roles[2]["role"]


def test_the_plan_grid_contains_the_defaults():
    from reach.shared.config import PlanConf
    p = PlanConf()
    for k, values in tuning.PLAN_GRID.items():
        assert getattr(p, k) in values, k
