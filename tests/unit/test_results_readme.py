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
