"""The evaluator's report writer (services/evaluator/report.py: figures.py, markdown.py) on synthetic
results with planted trends."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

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


def test_corrected_cells_count_submovements_and_why_they_stopped(tmp_path):
    from reach.services.evaluator import report

    rows = synthetic_results()
    reasons = ["within_tol", "within_tol", "budget", "no_progress"]
    for k in range(20):
        rows.append(dict(experiment="E3a", condition="phi=3", method="corrected", test=k, goal=[0.45, 0.1, 0.08],
                         distance_m=0.0004, norm_jerk=0.001, submovements=k % 4, corrections=reasons[k % 4],
                         reached=True))
    summary = report.write_report(rows, tmp_path, synthetic_meta())
    cells = {(c["condition"], c["method"]): c for c in summary["experiments"]["E3a"]["table"]}
    c = cells[("phi=3", "corrected")]
    assert c["submovements"]["mean"] == pytest.approx(1.5) and c["submovements"]["max"] == 3
    assert c["corrections"] == {"within_tol": 10, "budget": 5, "no_progress": 5}
    assert "submovements" not in cells[("phi=3", "planner")]
    md = (tmp_path / "report.md").read_text()
    assert "| phi=3 | corrected | 1.50 | 1.50 | 3.00 | within_tol 10, budget 5, no_progress 5 |" in md
