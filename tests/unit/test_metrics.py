"""The evaluator's metrics (shared/evaluation/metrics.py) and its report writer (services/evaluator/report.py)."""

from __future__ import annotations

import copy
import json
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
    assert metrics.norm_jerk(np.zeros((3, 5)), LO, HI) == 0.0
    assert metrics.physical_jerk(np.zeros((3, 5)), 0.05) == 0.0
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


# ------------------------------------------------------------------------------------ report
CONDS = ["phi=1", "phi=3", "phi=6"]


def synthetic_results(seed: int = 0) -> list[dict]:
    """3 conditions x 4 methods x 20 tests; the learned planners have a planted decreasing trend
    in distance and in jerk across CONDS, the baselines none."""
    rng = np.random.default_rng(seed)
    rows = []
    for i, cond in enumerate(CONDS):
        for method in ("planner", "faithful", "oracle", "replay"):
            for k in range(20):
                goal = [0.45, float(rng.uniform(-0.1, 0.5)), 0.08]
                if method in ("planner", "faithful"):
                    base = 1.0 if method == "planner" else 1.5
                    dist = base * (0.06 - 0.02 * i) * rng.lognormal(0, 0.25)
                    jerk = base * (0.04 - 0.01 * i) * rng.lognormal(0, 0.25)
                    steps, plen, reached = int(rng.integers(10, 80)), float(rng.uniform(1, 3)), bool(rng.random() < 0.7)
                else:
                    dist = (0.001 if method == "oracle" else 0.003) * rng.lognormal(0, 0.3)
                    jerk = (0.0005 if method == "oracle" else 0.002) * rng.lognormal(0, 0.3)
                    steps, plen, reached = None, None, None
                rows.append(dict(experiment="E3a", condition=cond, method=method, test=k, goal=goal,
                                 distance_m=dist, norm_jerk=jerk, physical_jerk=jerk * 8000.0, steps=steps,
                                 path_length=plen, overshoot_m=float(rng.uniform(0, 0.01)), reached=reached))
    return rows


def synthetic_meta(expect: str = "decreasing") -> dict:
    return {"experiments": {"E3a": {
        "title": "Varying bundle width, one start", "variable": "phi", "conditions": CONDS,
        "trend": "(synthetic) distance and jerk decrease as phi grows.",
        "notes": "synthetic", "expect": {"distance": expect, "jerk": expect}}},
        "run": {"time": "now", "quick": True, "tests": 20}}


def test_report_files_numbers_and_verdicts(tmp_path):
    from matplotlib import image

    from reach.services.evaluator import report

    rows = synthetic_results()
    out = tmp_path / "rep"
    summary = report.write_report(rows, out, synthetic_meta("decreasing"))
    for f in ("report.md", "report.json", "figures/E3a_box.png", "figures/E3a_vs_y.png"):
        assert (out / f).is_file(), f
    for f in ("E3a_box.png", "E3a_vs_y.png"):
        img = image.imread(out / "figures" / f)
        assert img.shape[0] > 200 and img.shape[1] > 400
        assert float(np.std(img[..., :3])) > 0.01  # not blank

    rep = json.loads((out / "report.json").read_text())
    assert rep == summary
    e = rep["experiments"]["E3a"]
    assert e["conditions"] == CONDS and e["methods"] == ["planner", "faithful", "oracle", "replay"]
    assert len(e["table"]) == 12
    cell = next(c for c in e["table"] if c["condition"] == "phi=3" and c["method"] == "planner")
    mine = [r for r in rows if r["condition"] == "phi=3" and r["method"] == "planner"]
    d = np.array([r["distance_m"] for r in mine]) * 100
    assert cell["n"] == 20
    assert cell["distance_cm"]["mean"] == pytest.approx(d.mean())
    assert cell["distance_cm"]["median"] == pytest.approx(np.median(d))
    assert cell["norm_jerk"]["q3"] == pytest.approx(np.percentile([r["norm_jerk"] for r in mine], 75))
    assert cell["success"]["success_5cm"] == pytest.approx(np.mean(d <= 5.0))
    assert cell["reached"] == pytest.approx(np.mean([r["reached"] for r in mine]))
    oracle = next(c for c in e["table"] if c["method"] == "oracle")
    assert oracle["reached"] is None and oracle["steps"]["n"] == 0

    for method in ("planner", "faithful"):
        for metric in ("distance", "jerk"):
            t = e["trends"][method][metric]
            assert t["direction"] == "decreasing" and t["monotonic"] and t["verdict"] == "agrees", t
    md = (out / "report.md").read_text()
    assert "figures/E3a_box.png" in md and "figures/E3a_vs_y.png" in md
    assert "**agrees**" in md and "**disagrees**" not in md
    assert report._fmt(np.median(d)) in md  # the table number is in the markdown

    text = report.main_table(rep)
    assert "E3a" in text and "phi=6" in text and f"{d.mean():.2f}" in text
    assert report.main_table(out / "report.json") == text

    flipped = report.write_report(rows, tmp_path / "flip", synthetic_meta("increasing"))
    for metric in ("distance", "jerk"):
        assert flipped["experiments"]["E3a"]["trends"]["planner"][metric]["verdict"] == "disagrees"
    assert "**disagrees**" in (tmp_path / "flip" / "report.md").read_text()


def test_report_trend_rules(tmp_path):
    from reach.services.evaluator import report

    rows = synthetic_results(1)
    meta = synthetic_meta()
    # flat: identical distributions in every condition
    flat = copy.deepcopy(rows)
    for r in flat:
        r["experiment"] = "E4"
        r["distance_m"] = 0.01 + 0.001 * (r["test"] % 5)
    meta["experiments"]["E4"] = dict(title="flat", variable="res", conditions=CONDS,
                                     expect={"distance": "flat", "jerk": {"order": CONDS[::-1]}})
    summary = report.write_report(rows + flat, tmp_path, meta)
    t = summary["experiments"]["E4"]["trends"]["planner"]
    assert t["distance"]["direction"] == "flat" and t["distance"]["verdict"] == "agrees"
    assert t["jerk"]["verdict"] == "agrees"  # jerk still decreases: ascending along reversed order
    # missing values do not break anything
    rows[0]["distance_m"] = None
    rows[1]["norm_jerk"] = float("nan")
    rows[2]["goal"] = np.array(rows[2]["goal"])
    rows[3]["goal"] = None
    report.write_report(rows, tmp_path / "nan", synthetic_meta())
