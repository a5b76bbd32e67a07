"""The evaluator's report: tables, figures like the paper's Fig. 7-11, and trend verdicts.

``write_report(results, out_dir, meta)`` turns one row per (experiment, condition, method, test
goal) into

- ``report.md``: per experiment a table (condition x method: n, distance and norm jerk
  mean/median [95 % bootstrap interval]/q1/q3, success within 1/2/5 cm, reached %, failures), the
  figures, and the paper's trend beside ours, with a verdict "agrees" / "disagrees" computed from the
  numbers (no direction across unordered conditions such as E6's test sets), the configuration as
  TOML (markdown.py);
- ``figures/<exp>_box.png`` (like Fig. 7a/b): box plots of norm jerk and distance per condition,
  the methods side by side; ``figures/<exp>_vs_y.png`` (like Fig. 7c/d): binned median and
  quartiles of both against the goal's y, one line per condition, for the planner (figures.py);
- ``report.json``: every number of the tables and the verdicts (NaN written as null).

The numbers and the verdict rule are in shared/evaluation (tables.py, trends.py); the result rows
are described in shared/evaluation/scoring.py. Missing values may be None or NaN.

``meta``::

    {"experiments": {"E1": {"title": "...", "trend": "the paper's sentence",
                            "variable": "|A'|", "conditions": ["d=3", "d=4", "d=5"],
                            "notes": "free text",
                            "expect": {"distance": "decreasing", "jerk": "decreasing"},
                            "tables": [{"caption": "...", "columns": [...], "rows": [[...]]}]},
                     ...},
     "run": {"time": "...", "quick": false, ...},     # rendered as a list
     "success_cm": [1, 2, 5]}                          # optional

``expect`` per metric ("distance" | "jerk"): "decreasing", "increasing", "flat",
``{"lowest": cond}``, ``{"highest": cond}`` or ``{"order": [c1, c2, ...]}`` (medians ascending
along that order); see shared/evaluation/trends.py for the rule.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from reach.services.evaluator import figures, markdown
from reach.shared.evaluation import tables
from reach.shared.evaluation.scoring import METHODS

_fmt = markdown.fmt  # the report's number format (the tests look a table number up in report.md)


def _clean(obj: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, NaN/inf to None, tuples to lists."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def write_report(results: list[dict], out_dir: Path, meta: dict) -> dict:
    """Write report.md, report.json and figures/ under ``out_dir``; return the summary dict.

    The summary (also report.json) is ``{"meta": ..., "experiments": {exp: {"title", "trend",
    "variable", "conditions", "methods", "notes", "table": [cell, ...], "trends": {method:
    {"distance": trend, "jerk": trend}}, "figures": {...}}}}`` with one cell per condition x
    method: n, n_jerk (reaches whose jerk was scored), failures (counted apart), distance_cm /
    norm_jerk (executed) / path_jerk (per neuron, planned) / physical_jerk / steps / path_length /
    overshoot_cm summaries (mean, median, median_ci (95 % bootstrap), q1, q3, p90, std, n, n_nan),
    success fractions, reached fraction, and with several babbling seeds their spread (seeds).
    Numbers that are NaN appear as None.
    """
    out_dir = Path(out_dir)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    meta = meta or {}
    emeta_all = meta.get("experiments") or {}
    thresholds = tuple(float(t) for t in meta.get("success_cm", (1.0, 2.0, 5.0)))
    groups = tables.by_experiment(results)
    exps = list(dict.fromkeys([*map(str, emeta_all), *groups]))  # meta's order, then the rest
    summary: dict[str, Any] = {"meta": _clean(meta), "experiments": {}}
    for exp in exps:
        e, by = tables.experiment(exp, groups.get(exp, []), emeta_all.get(exp, {}), thresholds)
        for tr in e["trends"].values():
            for t in tr.values():
                t["sentence"] = markdown.trend_sentence(t, e["variable"])
        if e["table"]:
            conds, methods = e["conditions"], e["methods"]
            box, vs_y = fig_dir / f"{exp}_box.png", fig_dir / f"{exp}_vs_y.png"
            logs = figures.box(box, exp, e["title"], e["variable"], conds, methods, by)
            y_method = "planner" if "planner" in methods else (methods[0] if methods else "planner")
            figures.vs_y(vs_y, exp, e["title"], conds, y_method, by)
            e["figures"] = dict(box=f"figures/{box.name}", vs_y=f"figures/{vs_y.name}", vs_y_method=y_method,
                                log=logs)
            if e["variable"] == "episodes_since_growth":  # E10: accuracy against episodes since growth
                curve = fig_dir / f"{exp}_growth.png"
                figures.growth_curve(curve, exp, e["title"], e["table"])
                e["figures"]["growth"] = f"figures/{curve.name}"
        summary["experiments"][exp] = e
    summary = _clean(summary)
    (out_dir / "report.json").write_text(json.dumps(summary, indent=1, allow_nan=False))
    (out_dir / "report.md").write_text(markdown.report(summary, meta, thresholds))
    return summary


def main_table(report_json: dict | str | Path) -> str:
    """A short text table: experiment, condition, then mean distance (cm) / mean norm jerk per
    method (scoring.METHODS); "-" where a method did not run.
    ``report_json``: the summary dict of :func:`write_report` or a path to report.json."""
    rep = report_json if isinstance(report_json, dict) else json.loads(Path(report_json).read_text())
    exps = rep.get("experiments", {})
    methods = [m for m in METHODS if any(c["method"] == m for e in exps.values() for c in e["table"])]
    methods = methods or list(METHODS)

    def num(v: Any, spec: str) -> str:
        f = tables.as_float(v)
        return "-" if v is None or not math.isfinite(f) else format(f, spec)

    head = ["exp", "condition"] + [f"{m} cm/jerk" for m in methods]
    body = []
    for exp, e in exps.items():
        cells = {(c["condition"], c["method"]): c for c in e["table"]}
        for cond in e["conditions"]:
            row = [exp, cond]
            for m in methods:
                c = cells.get((cond, m))
                row.append("-" if c is None else
                           f"{num(c['distance_cm']['mean'], '.2f')} / {_fmt(c['norm_jerk']['mean']).replace('–', '-')}")
            body.append(row)
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body)] if body else [len(h) for h in head]
    line = lambda r: "  ".join(str(x).ljust(w) for x, w in zip(r, widths))  # noqa: E731
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(r) for r in body])
