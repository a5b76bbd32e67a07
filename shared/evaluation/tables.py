"""The numbers of an evaluation report: one cell per condition x method, the trends of the learned
planners, per experiment. Pure functions on result records, no I/O (services/evaluator/report.py
writes them, with figures and markdown).

Result records (dicts, one per experiment, condition, method and test goal): experiment ("E3a"),
condition ("phi=3"), method ("planner" | "faithful" | "oracle" | "replay"), test (int), goal (3
floats, m, chest frame: x forward, y left, z up), distance_m, norm_jerk, physical_jerk (rad/s^3),
steps (int or None), path_length (A' units, or None), overshoot_m, reached (bool or None).
Missing values may be None or NaN.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from reach.shared.evaluation import metrics, trends
from reach.shared.evaluation.scoring import METHODS


def as_float(v: Any) -> float:
    """A value as float, None/unparseable -> NaN."""
    if v is None:
        return float("nan")
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def ordered(seen: Sequence[str], preferred: Sequence[str]) -> list[str]:
    """The distinct values of ``seen``: those in ``preferred`` first, in its order, then the rest
    in order of first appearance."""
    pref = [p for p in preferred if p in seen]
    return pref + [s for s in dict.fromkeys(seen) if s not in pref]


def column(rows: list[dict], key: str, scale: float = 1.0) -> np.ndarray:
    """(n,) float: ``rows[i][key] * scale``, NaN where missing."""
    return np.array([as_float(r.get(key)) * scale for r in rows], dtype=float)


def cell(rows: list[dict], thresholds: Sequence[float]) -> dict:
    """Every number of one condition x method cell: n, summaries (metrics.summarize) of
    distance_cm, norm_jerk, physical_jerk, steps, path_length and overshoot_cm, success fractions
    within ``thresholds`` (cm), the reached fraction (None when no record says) and how many
    records say."""
    d = column(rows, "distance_m")
    reached = [r.get("reached") for r in rows if r.get("reached") is not None]
    return dict(
        n=len(rows),
        distance_cm=metrics.summarize(d * 100.0),
        norm_jerk=metrics.summarize(column(rows, "norm_jerk")),
        physical_jerk=metrics.summarize(column(rows, "physical_jerk")),
        steps=metrics.summarize(column(rows, "steps")),
        path_length=metrics.summarize(column(rows, "path_length")),
        overshoot_cm=metrics.summarize(column(rows, "overshoot_m", 100.0)),
        success=metrics.success_rates(d, thresholds),
        reached=(float(np.mean([bool(x) for x in reached])) if reached else None),
        n_reached_known=len(reached),
    )


def by_experiment(results: list[dict]) -> dict[str, list[dict]]:
    """The records grouped by experiment name, in order of first appearance."""
    groups: dict[str, list[dict]] = {}
    for r in results:
        groups.setdefault(str(r["experiment"]), []).append(r)
    return groups


def experiment(name: str, rows: list[dict], em: dict, thresholds: Sequence[float]
               ) -> tuple[dict, dict[tuple[str, str], list[dict]]]:
    """The summary of the experiment ``name`` and its records by (condition, method).

    rows: the experiment's records; em: its meta (title, trend, variable, conditions, notes,
    expect, tables; see services/evaluator/report.py). The summary is ``{title, trend, variable,
    conditions, methods, notes, tables, table: [cell, ...], trends: {method: {"distance": trend,
    "jerk": trend}}, figures: None}`` (trends.trend per learned method; the report writer fills in
    figures and each trend's sentence). Without rows: conditions from the meta, no table.
    """
    title = str(em.get("title", name))
    trend_text = em.get("trend", em.get("paper_trend"))
    variable = str(em.get("variable", "condition"))
    if not rows:
        return dict(title=title, trend=trend_text, variable=variable,
                    conditions=[str(c) for c in em.get("conditions", [])], methods=[], notes=em.get("notes"),
                    tables=em.get("tables"), table=[], trends={}, figures=None), {}
    conds = ordered([str(r["condition"]) for r in rows], [str(c) for c in em.get("conditions", [])])
    methods = ordered([str(r["method"]) for r in rows], METHODS)
    by: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        by.setdefault((str(r["condition"]), str(r["method"])), []).append(r)
    table = [dict(condition=c, method=m, **cell(by[(c, m)], thresholds))
             for c in conds for m in methods if (c, m) in by]
    expect = em.get("expect") or {}
    tr: dict[str, dict] = {}
    for m in [m for m in methods if m in trends.LEARNED]:
        tr[m] = {}
        for metric in ("distance", "jerk"):
            key, scale, _, _ = trends.METRICS[metric]
            cells = {c: column(by[(c, m)], key, scale) for c in conds if (c, m) in by}
            tr[m][metric] = trends.trend(metric, m, conds, cells, expect.get(metric))
            if variable in trends.UNORDERED or em.get("ordered") is False:  # no direction across categories
                tr[m][metric] = trends.unordered(tr[m][metric])
    return dict(title=title, trend=trend_text, variable=variable, conditions=conds, methods=methods,
                notes=em.get("notes"), tables=em.get("tables"), table=table, trends=tr, figures=None), by

