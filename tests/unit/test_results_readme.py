"""README sentences about stored results, checked against the reports they cite."""

from __future__ import annotations

import json

from conftest import REPO


def _words() -> str:
    return " ".join((REPO / "README.md").read_text().split())  # line breaks folded


def _between(text: str, start: str, end: str) -> str:
    """The part of text from ``start`` to the next ``end`` (each must occur)."""
    i = text.index(start)
    return text[i:text.index(end, i)]


def _medians(report: dict, exp: str, key: str) -> dict[tuple[str, str], float]:
    return {(c["condition"], c["method"]): c[key]["median"] for c in report["experiments"][exp]["table"]
            if c.get(key) and c[key].get("median") is not None}


def _model_row(report: dict, exp: str) -> dict:
    """The first condition's row of the experiment's model table (the one with a neurons column)."""
    t = next(t for t in report["experiments"][exp]["tables"] if "neurons" in t["columns"])
    return dict(zip(t["columns"], t["rows"][0]))


def test_the_e6_rrtconnect_paragraph_states_its_report():
    rep = json.loads((REPO / "docs/results/E6/rrtconnect/report.json").read_text())
    then = json.loads((REPO / "docs/results/report.json").read_text())  # the 2026-12-18 run of E1-E6, seed 1
    text = _between(_words(), "The classical pipeline a roboticist would run", "### Starts anywhere")
    d, j = _medians(rep, "E6", "distance_cm"), _medians(rep, "E6", "norm_jerk")
    conds = rep["experiments"]["E6"]["conditions"]
    assert conds == ["on-arc", "held-out starts", "off-arc goals"]
    rrt = " / ".join(f"{d[(c, 'rrtconnect')]:.4f}" for c in conds)
    assert f"rrtconnect ends {rrt} cm" in text

    def e(v: float) -> str:
        return f"{v:.1e}".replace("e-0", "e-")

    assert f"norm jerk of {e(j[('on-arc', 'rrtconnect')])} on the arc (the oracle {e(j[('on-arc', 'oracle')])}, " \
           f"the planner {e(j[('on-arc', 'planner')])})" in text
    assert f"the planner's are {d[('on-arc', 'planner')]:.3f} / {d[('held-out starts', 'planner')]:.2f} / " \
           f"{d[('off-arc goals', 'planner')]:.2f} cm" in text
    assert rep["meta"]["run"]["babble_seeds"] == [1] and f"{rep['meta']['run']['seconds']:.0f} s" in text
    row, was = _model_row(rep, "E6"), _model_row(then, "E6")
    assert f"test RMSE {row['test RMSE']:.4f} against {was['test RMSE']:.4f}, {row['neurons']:,} neurons against " \
           f"{was['neurons']:,}" in text
    # "the oracle, replay, NN and LWLR repeat seed 1's medians of 2026-12-18 to the third digit": the
    # committed E6 report pools three seeds, so compare with the E1-E6 run of that day (seed 1)
    old = _medians(then, "E6", "distance_cm")
    for c in conds:
        for m in ("oracle", "replay", "nn", "lwlr"):
            assert f"{d[(c, m)]:.3g}" == f"{old[(c, m)]:.3g}", (c, m)


def test_the_e9_rerun_sentence_states_its_report():
    rep = json.loads((REPO / "docs/results/E9/rrtconnect/report.json").read_text())
    text = _between(_words(), "With this machine's model", "The first measurement, below")
    e = rep["experiments"]["E9"]
    cell = {(c["condition"], c["method"]): c for c in e["table"]}
    conds = e["conditions"]
    assert conds == ["held-out starts", "jittered starts", "pushed starts"]
    planner = ", ".join(f"{cell[(c, 'planner')]['distance_cm']['mean']:.2f} / "
                        f"{cell[(c, 'planner')]['distance_cm']['median']:.3g}" for c in conds)
    rrt = ", ".join(f"{cell[(c, 'rrtconnect')]['distance_cm']['mean']:.4f} / "
                    f"{cell[(c, 'rrtconnect')]['distance_cm']['median']:.4f}" for c in conds)
    assert f"planner {planner}, every plan reaching; rrtconnect {rrt}." in text
    assert all(cell[(c, "planner")]["reached"] == 1.0 for c in conds)
    held, jit, pushed = (cell[(c, "planner")]["distance_cm"] for c in conds)
    assert "misses the never-babbled starts' median goal (<= 1 cm)" in text
    assert held["median"] > 1.0 and jit["median"] > 1.0
    assert "still meets the mean (<= 1.5 cm) and the pushed starts' goals" in text
    assert held["mean"] <= 1.5 and jit["mean"] <= 1.5 and pushed["median"] <= 1.5
    assert f"{rep['meta']['run']['seconds']:.0f} s" in text


RUNS = ("E1-E3a", "E3b", "E4-E5b")  # docs/results/<run>/rrtconnect/: the runs of 2026-12-21 with rrtconnect
ONE_START = ("E1", "E2", "E3a")


def test_the_rrtconnect_paragraph_of_the_papers_experiments_states_its_reports():
    reps = {run: json.loads((REPO / f"docs/results/{run}/rrtconnect/report.json").read_text()) for run in RUNS}
    then = json.loads((REPO / "docs/results/report.json").read_text())  # the 2026-12-18 run of E1-E6, seed 1
    text = _between(_words(), "The paper's other experiments with it too", "### Starts anywhere")
    exps = [e for r in reps.values() for e in r["experiments"]]
    assert f"({', '.join(exps)})" in text
    for run, r in reps.items():
        assert r["meta"]["run"]["babble_seeds"] == [1]
        assert f"{run}, {r['meta']['run']['seconds']:.0f} s" in text, run
    cells = {}  # (experiment, condition) -> method -> median cm, today and then
    for r in reps.values():
        for e, x in r["experiments"].items():
            new, old = _medians(r, e, "distance_cm"), _medians(then, e, "distance_cm")
            for c in x["conditions"]:
                cells[(e, c)] = ({m: v for (cc, m), v in new.items() if cc == c}, {m: v for (cc, m), v in old.items() if cc == c})
            assert all(c["failures"]["total"] == 0 for c in x["table"] if c["method"] == "rrtconnect"), e
    assert "with no failed plan" in text
    one = [k for k in cells if k[0] in ONE_START]
    eight = [k for k in cells if k[0] not in ONE_START]

    def span(keys, method: str, digits: int) -> str:
        """The range of ``method``'s medians over the conditions ``keys``, as the text gives it."""
        lo, hi = (f"{f(cells[k][0][method] for k in keys):.{digits}f}" for f in (min, max))
        return lo if lo == hi else f"{lo}-{hi}"

    assert f"ends {span(one, 'rrtconnect', 4)} cm from the goal (median) in each of the {len(one)} one-start " \
           f"conditions and {span(eight, 'rrtconnect', 4)} cm in each of the {len(eight)} eight-start" in text
    assert f"(LWLR, {span(one, 'lwlr', 4)} cm with one start; NN, {span(eight, 'nn', 4)} cm with eight)" in text
    both = one + eight
    best = [min(cells[k][0][m] for m in ("nn", "lwlr")) / cells[k][0]["rrtconnect"] for k in both]
    assert f"ends {min(best):.0f}-{max(best):.0f} times farther from the goal" in text
    assert f"the corrected planner {span(both, 'corrected', 3)} cm" in text
    assert f"the planner's single move {span(both, 'planner', 2)} cm" in text
    for k in both:  # the same babbling: the baselines repeat 2026-12-18's medians
        for m in ("oracle", "replay", "nn", "lwlr"):
            assert f"{cells[k][0][m]:.4f}" == f"{cells[k][1][m]:.4f}", (k, m)
    diff = [cells[k][0]["planner"] - cells[k][1]["planner"] for k in both]
    assert f"by {min(diff):.2f} to +{max(diff):.2f} cm from then" in text


MAIN_TABLE = ("E1-E3a", "E3b", "E4-E5b", "E6")  # docs/results/<run>/rrtconnect/: the runs of the main table


def _main_runs() -> dict:
    from reach.services.evaluator import prose
    return prose.merge([json.loads((REPO / f"docs/results/{run}/rrtconnect/report.json").read_text())
                        for run in MAIN_TABLE])


def test_the_readme_results_block_is_the_one_generated_from_the_main_tables_runs():
    from reach.services.evaluator import prose
    text = (REPO / "README.md").read_text()
    i, j = text.index(prose.BEGIN), text.index(prose.END) + len(prose.END)
    assert text[i:j] == prose.render(_main_runs())


def test_where_the_planner_stands_states_the_main_tables_numbers():
    m = _main_runs()
    text = _between(_words(), "Where the planner stands, from the same numbers", "<!-- results:begin -->")
    cells: dict = {}
    for e, x in m["experiments"].items():
        for c in x["table"]:
            cells.setdefault((e, c["condition"]), {})[c["method"]] = c
    keys = list(cells)
    assert len(keys) == 27 and f"over the {len(keys)} conditions" in text

    def med(k, method: str) -> float:
        return cells[k][method]["distance_cm"]["median"]

    def span(values, fmt: str) -> str:
        lo, hi = (format(f(values), fmt) for f in (min, max))
        return lo if lo == hi else f"{lo}-{hi}"

    nn = [med(k, "planner") / med(k, "nn") for k in keys]
    lw = [med(k, "planner") / med(k, "lwlr") for k in keys]
    assert min(nn + lw) > 1 and "loses to both learned inverse models in every one" in text
    assert f"(NN by {min(nn):.1f}-{max(nn):.0f}x, LWLR by {min(lw):.1f}-{max(lw):.0f}x at the median)" in text
    learned = ("planner", "weighted", "corrected", "faithful", "faithful-group", "replay", "nn", "lwlr")
    best = {k: min(learned, key=lambda x: med(k, x)) for k in keys}
    assert f"the most accurate learned method in {sum(b in ('nn', 'lwlr') for b in best.values())} of 27" in text
    beats = [sum(med(k, "corrected") < med(k, b) for k in keys) for b in ("nn", "lwlr")]
    assert f"it beats NN in {beats[0]} and LWLR in {beats[1]} of the 27" in text
    one = [k for k in keys if k[0] in ONE_START]
    arc8 = [k for k in keys if k[0] not in ONE_START and k[1] != "off-arc goals"]
    off = [k for k in keys if k[1] == "off-arc goals"]
    assert all(best[k] == "lwlr" for k in one) and all(best[k] == "nn" for k in arc8)
    assert all(best[k] == "corrected" for k in off) and len(off) == 1
    assert f"medians {span([med(k, 'lwlr') for k in one], '.4f')} cm against corrected's " \
           f"{span([med(k, 'corrected') for k in one], '.3f')} cm" in text
    assert f"NN every eight-start condition on the arc ({span([med(k, 'nn') for k in arc8], '.4f')} cm against " \
           f"corrected's {span([med(k, 'corrected') for k in arc8], '.3f')} cm)" in text
    k = off[0]
    assert f"corrected wins off the arc ({med(k, 'corrected'):.3f} cm against NN {med(k, 'nn'):.3f}, LWLR " \
           f"{med(k, 'lwlr'):.3f})" in text
    rr = [med(k, "rrtconnect") for k in keys]
    near = [med(k, best[k]) / med(k, "rrtconnect") for k in keys]
    assert f"ends {span(rr, '.4f')} cm from the goal in every condition, {min(near):.0f}-{max(near):.0f} times " \
           f"nearer than the best learned method" in text
    short = [(k, cells[k]["planner"]) for k in keys if cells[k]["planner"]["reached"] < 1]
    assert len(short) == 1 and short[0][0] == ("E2", "train=100")
    f, n = short[0][1]["failures"], short[0][1]["n"]
    assert f["total"] == f["unreachable"] and f["not_reached"] == 0  # no plan, not a plan that missed
    assert f"every plan of the default mode reached its goal group; in one condition, E2 with 100 training " \
           f"trajectories, {f['total']} of the {n} goals got no plan" in text
    limits = _between(_words(), "The planner's single move loses to the NN and LWLR inverse models", "- The plan defaults")
    assert f"({min(nn):.1f}-{max(nn):.0f}x and {min(lw):.1f}-{max(lw):.0f}x at the median)" in limits
    assert f"beats NN in {beats[0]} and LWLR in {beats[1]} of the 27" in limits
    assert f"ends {min(near):.0f}-{max(near):.0f} times nearer than the best learned method" in limits
