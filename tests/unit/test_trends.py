"""The trend rule and verdicts (shared/evaluation/trends.py) and the report's cell numbers
(shared/evaluation/tables.py), on small hand-made samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reach.shared.errors import BadRequest
from reach.shared.evaluation import tables, trends

C3 = ["a", "b", "c"]


def test_classify_decreasing_monotonic_and_not():
    rng = np.random.default_rng(0)
    s = [m + 0.01 * rng.standard_normal(30) for m in (3.0, 2.0, 1.0)]
    obs = trends.classify(s)
    assert obs["direction"] == "decreasing" and obs["monotonic"]
    assert obs["kruskal_p"] < trends.ALPHA
    assert obs["change_rel"] == pytest.approx((obs["medians"][-1] - obs["medians"][0]) / obs["medians"][0])
    bumpy = trends.classify([s[0], s[2], s[1]])  # 3 -> 1 -> 2: down overall, not monotonic
    assert bumpy["direction"] == "decreasing" and not bumpy["monotonic"]
    up = trends.classify(s[::-1])
    assert up["direction"] == "increasing" and up["monotonic"]


def test_classify_flat_by_test_or_by_spread():
    same = [np.arange(10.0)] * 3
    assert trends.classify(same)["direction"] == "flat"  # Kruskal-Wallis p = 1
    const = [np.ones(5), np.ones(5)]
    obs = trends.classify(const)  # all values identical: scipy raises, p taken as 1
    assert obs["direction"] == "flat" and obs["kruskal_p"] == 1.0
    rng = np.random.default_rng(1)
    small = [100.0 + 0.001 * rng.standard_normal(50), 105.0 + 0.001 * rng.standard_normal(50)]
    obs = trends.classify(small)  # significant, but the medians spread 5 % < FLAT_REL
    assert obs["kruskal_p"] < trends.ALPHA and obs["spread_rel"] < trends.FLAT_REL and obs["direction"] == "flat"


def test_classify_same_first_and_last_median_is_non_monotonic():
    rng = np.random.default_rng(2)
    s = [1.0 + 0.01 * rng.standard_normal(30), 3.0 + 0.01 * rng.standard_normal(30)]
    s.append(s[0].copy())
    obs = trends.classify(s)
    assert obs["direction"] == "non-monotonic" and not obs["monotonic"]
    zero = trends.classify([np.zeros(5), np.ones(5)])
    assert math.isnan(zero["change_rel"])


def test_verdicts():
    dec = dict(direction="decreasing", medians=[3.0, 1.0, 2.0])
    assert trends.verdict("decreasing", dec, C3) == "agrees"
    assert trends.verdict("flat", dec, C3) == "disagrees"
    assert trends.verdict(None, dec, C3) == "no expectation"
    assert trends.verdict("decreasing", dict(direction=None), C3) == "no data"
    assert trends.verdict({"lowest": "b"}, dec, C3) == "agrees"
    assert trends.verdict({"highest": "c"}, dec, C3) == "disagrees"
    assert trends.verdict({"lowest": "z"}, dec, C3) == "no data"
    assert trends.verdict({"order": ["b", "c", "a"]}, dec, C3) == "agrees"
    assert trends.verdict({"order": ["a", "b"]}, dec, C3) == "disagrees"
    assert trends.verdict({"order": ["a", "z"]}, dec, C3) == "no data"
    assert trends.verdict({"lowest": "b"}, dict(dec, direction="flat"), C3) == "disagrees"
    with pytest.raises(BadRequest):
        trends.verdict("sideways", dec, C3)
    with pytest.raises(ValueError):  # BadRequest is a ValueError, as before
        trends.verdict({"what": 1}, dec, C3)


def test_expect_text():
    assert trends.expect_text(None) == "–"
    assert trends.expect_text("flat") == "flat"
    assert trends.expect_text({"order": ["lnr", "par", "fix"]}) == "ascending along lnr < par < fix"
    assert trends.expect_text({"lowest": "phi=3"}) == "lowest at phi=3"
    assert trends.expect_text({"highest": 2}) == "highest at 2"


def test_trend_leaves_out_conditions_without_values():
    cells = {"a": np.array([3.0, 3.1, 2.9] * 5), "b": np.full(4, np.nan), "c": np.array([1.0, 1.1, 0.9] * 5)}
    t = trends.trend("distance", "planner", C3, cells, "decreasing")
    assert t["conditions"] == ["a", "c"] and t["direction"] == "decreasing" and t["verdict"] == "agrees"
    assert list(t)[:5] == ["metric", "method", "conditions", "expect", "expect_text"]
    none = trends.trend("jerk", "faithful", C3, {"a": cells["a"]}, None)
    assert none["direction"] is None and none["verdict"] == "no data"


def test_tables_cell_and_experiment():
    rows = [dict(experiment="E", condition=c, method=m, test=k, goal=[0.4, 0.1, 0.1], distance_m=d,
                 norm_jerk=0.01, physical_jerk=5.0, steps=None if m == "oracle" else 10, path_length=None,
                 overshoot_m=0.0, reached=None if m == "oracle" else k % 2 == 0)
            for c, d in (("y", 0.02), ("x", 0.01)) for m in ("oracle", "planner") for k in range(4)]
    cell = tables.cell([r for r in rows if r["condition"] == "x" and r["method"] == "planner"], (1.0, 2.0))
    assert cell["n"] == 4 and cell["distance_cm"]["median"] == pytest.approx(1.0)
    assert cell["success"] == {"success_1cm": 1.0, "success_2cm": 1.0} and cell["reached"] == 0.5
    e, by = tables.experiment("E", rows, {"conditions": ["x", "y"], "expect": {"distance": "increasing"}}, (1.0,))
    assert e["title"] == "E" and e["conditions"] == ["x", "y"] and e["methods"] == ["planner", "oracle"]
    assert [(c["condition"], c["method"]) for c in e["table"]] == [("x", "planner"), ("x", "oracle"),
                                                                   ("y", "planner"), ("y", "oracle")]
    assert list(e["trends"]) == ["planner"] and e["figures"] is None
    assert e["trends"]["planner"]["distance"]["verdict"] == "agrees"
    assert len(by[("y", "oracle")]) == 4
    empty, _ = tables.experiment("F", [], {"title": "t", "conditions": [1, 2]}, (1.0,))
    assert empty["conditions"] == ["1", "2"] and empty["table"] == [] and empty["trends"] == {}
    assert tables.ordered(["b", "z", "a", "b"], ["a", "b", "c"]) == ["a", "b", "z"]
    assert math.isnan(tables.as_float("x")) and math.isnan(tables.as_float(None)) and tables.as_float("2") == 2.0
