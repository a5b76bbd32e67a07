"""The results prose generated from report.json (services/evaluator/prose.py): issue 10, defect 6."""

from __future__ import annotations

import copy

import pytest

from reach.services.evaluator import prose
from reach.services.evaluator.markdown import fmt
from reach.shared.evaluation import tables

from test_report import synthetic_meta, synthetic_results


def report_of(rows):
    meta = synthetic_meta("decreasing")
    meta["run"].update(started="now", seconds=1.0, backend="local",
                       seeds=[dict(seed=1, role="training"), dict(seed=3001, role="test")])
    e, _ = tables.experiment("E3a", rows, meta["experiments"]["E3a"], (1.0, 2.0, 5.0))
    return {"meta": meta, "experiments": {"E3a": e}}


def test_prose_states_the_computed_verdicts_and_medians_and_the_planner_against_baselines():
    rows = synthetic_results()
    for r in [r for r in rows if r["method"] == "oracle"]:
        b = copy.deepcopy(r)
        b.update(method="lwlr", distance_m=r["distance_m"] * 100)  # far worse than the planner
        rows.append(b)
    rep = report_of(rows)
    text = prose.render(rep)
    assert text.startswith(prose.BEGIN) and text.rstrip().endswith(prose.END)
    t = rep["experiments"]["E3a"]["trends"]["planner"]["distance"]
    assert " → ".join(fmt(m) for m in t["medians"]) in text and f"**{t['verdict']}**" in text
    assert ("not monotone" in text) or ("monotone" in text)
    assert "planner wins by" in text and "seed 3001: test" in text
    # the prose follows the numbers: flip a verdict in the report and the text changes with it
    rep["experiments"]["E3a"]["trends"]["planner"]["distance"]["verdict"] = "disagrees"
    assert "**disagrees**" in prose.render(rep)


def test_splice_replaces_only_the_block():
    text = f"intro\n{prose.BEGIN}\nold\n{prose.END}\noutro\n"
    out = prose.splice(text, f"{prose.BEGIN}\nnew\n{prose.END}")
    assert out == f"intro\n{prose.BEGIN}\nnew\n{prose.END}\noutro\n"
    with pytest.raises(ValueError):
        prose.splice("no markers", "x")


def test_prose_holds_the_corrected_method_against_the_baselines_too():
    rows = synthetic_results()
    for r in [r for r in rows if r["method"] == "planner"]:
        c = copy.deepcopy(r)
        c.update(method="corrected", distance_m=r["distance_m"] / 50, submovements=3, corrections="within_tol")
        b = copy.deepcopy(r)
        b.update(method="lwlr", distance_m=r["distance_m"] / 5)  # better than the planner, worse than corrected
        rows += [c, b]
    text = prose.render(report_of(rows))
    assert "- planner against the learned baselines" in text and "- corrected against the learned baselines" in text
    assert "planner loses by" in text and "corrected wins by" in text


def test_the_main_table_gives_each_method_per_condition_and_the_best_learned_one():
    rows = synthetic_results()
    for r in [r for r in rows if r["method"] == "planner"]:
        b = copy.deepcopy(r)
        b.update(method="nn", distance_m=r["distance_m"] * 1e-4)  # better than every learned method
        rows.append(b)
    rep = report_of(rows)
    table = prose.main_table(rep)
    e = rep["experiments"]["E3a"]
    assert len(table) == 2 + len(e["conditions"])
    header = [h.strip() for h in table[0].strip("|").split("|")]
    assert header[:2] == ["exp", "condition"] and header[-1] == "best learned" and "oracle" in header
    cells = {(c["condition"], c["method"]): c for c in e["table"]}
    for cond, line in zip(e["conditions"], table[2:]):
        vals = dict(zip(header, [v.strip() for v in line.strip("|").split("|")]))
        assert vals["planner"].startswith(fmt(cells[(cond, "planner")]["distance_cm"]["median"]))
        assert vals["nn"] == fmt(cells[(cond, "nn")]["distance_cm"]["median"])
        assert vals["best learned"] == "nn"  # the oracle is better still, but not learned
    assert "\n".join(table) in prose.render(rep)


def test_the_main_table_escapes_a_pipe_in_a_condition():
    rep = report_of(synthetic_results())
    e = rep["experiments"]["E3a"]
    old = e["conditions"][0]
    e["conditions"][0] = "|A'|=3"
    for c in e["table"]:
        if c["condition"] == old:
            c["condition"] = "|A'|=3"
    row = prose.main_table(rep)[2]
    assert row.startswith("| E3a | \\|A'\\|=3 | ") and row.count(" | ") == len(prose.main_table(rep)[0].split(" | ")) - 1


def test_rrtconnect_has_a_column_but_is_never_the_best_learned():
    """The classical pipeline uses the body's kinematic model, as the oracle: it gets its column
    in the main table and is left out of "best learned" however near it ends."""
    rows = synthetic_results()
    for r in [r for r in rows if r["method"] == "planner"]:
        b = copy.deepcopy(r)
        b.update(method="rrtconnect", distance_m=r["distance_m"] * 1e-6)  # better than everything
        rows.append(b)
    rep = report_of(rows)
    table = prose.main_table(rep)
    header = [h.strip() for h in table[0].strip("|").split("|")]
    assert "rrtconnect" in header
    for line in table[2:]:
        vals = dict(zip(header, [v.strip() for v in line.strip("|").split("|")]))
        assert vals["best learned"] not in ("rrtconnect", "oracle", "–") and vals["rrtconnect"] != "–"


def test_several_runs_make_one_block_each_experiment_from_its_run():
    a, b = report_of(synthetic_results()), report_of(synthetic_results())
    b["experiments"] = {"E9x": b["experiments"].pop("E3a")}
    b["meta"]["run"] = {**a["meta"]["run"], "started": "2026-12-21 03:16:03", "seconds": 470.3}
    m = prose.merge([a, b])
    assert list(m["experiments"]) == ["E3a", "E9x"] and m["experiments"]["E9x"] is b["experiments"]["E9x"]
    text = prose.render(m)
    assert "*Generated from the report.json of 2 runs" in text
    assert "E3a: run started" in text and "E9x: run started 2026-12-21 03:16:03, 470.3 s" in text
    assert "| E3a |" in text and "| E9x |" in text
    with pytest.raises(ValueError, match="E3a is in two"):
        prose.merge([a, a])
    c = copy.deepcopy(b)
    c["meta"]["run"]["seeds"] = [{"seed": 7, "role": "test goals"}]
    with pytest.raises(ValueError, match="seeds differ"):
        prose.merge([a, c])
