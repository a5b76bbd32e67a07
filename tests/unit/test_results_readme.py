"""README sentences about stored results, checked against the report they cite."""

from __future__ import annotations

import json

from conftest import REPO


def _medians(report: dict, exp: str, key: str) -> dict[tuple[str, str], float]:
    return {(c["condition"], c["method"]): c[key]["median"] for c in report["experiments"][exp]["table"]
            if c.get(key) and c[key].get("median") is not None}


def test_the_e6_rrtconnect_paragraph_states_its_report():
    rep = json.loads((REPO / "docs/results/E6/rrtconnect/report.json").read_text())
    readme = (REPO / "README.md").read_text()
    d, j = _medians(rep, "E6", "distance_cm"), _medians(rep, "E6", "norm_jerk")
    conds = rep["experiments"]["E6"]["conditions"]
    assert conds == ["on-arc", "held-out starts", "off-arc goals"]
    rrt = " / ".join(f"{d[(c, 'rrtconnect')]:.4f}" for c in conds)
    assert f"rrtconnect ends {rrt} cm" in readme
    assert f"norm jerk of {j[('on-arc', 'rrtconnect')]:.1e}".replace("e-0", "e-") in readme
    assert f"the oracle {j[('on-arc', 'oracle')]:.1e}".replace("e-0", "e-") in readme
    assert f"the planner {j[('on-arc', 'planner')]:.1e}".replace("e-0", "e-") in readme
    words = " ".join(readme.split())  # the README wraps lines: compare words
    assert f"the planner's are {d[('on-arc', 'planner')]:.3f} / {d[('held-out starts', 'planner')]:.2f} / " \
           f"{d[('off-arc goals', 'planner')]:.2f} cm" in words
    assert rep["meta"]["run"]["babble_seeds"] == [1] and f"{rep['meta']['run']['seconds']:.0f} s" in words
    model = rep["experiments"]["E6"]["tables"][0]
    row = dict(zip(model["columns"], model["rows"][0]))
    then = json.loads((REPO / "docs/results/report.json").read_text())["experiments"]["E6"]["tables"][0]
    was = dict(zip(then["columns"], then["rows"][0]))  # the 2026-12-18 run of E1-E6 (seed 1)
    assert f"test RMSE {row['test RMSE']:.4f} against {was['test RMSE']:.4f}, {row['neurons']:,} neurons against " \
           f"{was['neurons']:,}" in words


def test_the_e9_rerun_sentence_states_its_report():
    rep = json.loads((REPO / "docs/results/E9/rrtconnect/report.json").read_text())
    words = " ".join((REPO / "README.md").read_text().split())
    e = rep["experiments"]["E9"]
    cell = {(c["condition"], c["method"]): c for c in e["table"]}
    conds = e["conditions"]
    assert conds == ["held-out starts", "jittered starts", "pushed starts"]

    planner = ", ".join(f"{cell[(c, 'planner')]['distance_cm']['mean']:.2f} / "
                        f"{cell[(c, 'planner')]['distance_cm']['median']:.3g}" for c in conds)
    rrt = ", ".join(f"{cell[(c, 'rrtconnect')]['distance_cm']['mean']:.4f} / "
                    f"{cell[(c, 'rrtconnect')]['distance_cm']['median']:.4f}" for c in conds)
    assert f"planner {planner}, every plan reaching; rrtconnect {rrt}." in words
    assert all(cell[(c, "planner")]["reached"] == 1.0 for c in conds)
    held, jit = (cell[(c, "planner")]["distance_cm"]["median"] for c in conds[:2])
    assert held > 1.0 and jit > 1.0  # "misses the never-babbled starts' median goal (<= 1 cm)"
    assert f"{rep['meta']['run']['seconds']:.0f} s" in words
