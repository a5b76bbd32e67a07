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

from collections import Counter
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


def failures(rows: list[dict]) -> dict[str, int]:
    """The planner failures of a cell, counted apart (issue 10, defect 1): ``{"total": ...,
    "unreachable": no plan (no learned hand near the target), "no_path": no path from the start to
    the goal, "not_reached": any other plan that did not reach its goal}``. Baselines (reached
    None) never fail here."""
    out = dict(total=0, unreachable=0, no_path=0, not_reached=0)
    for r in rows:
        if r.get("reached") is not False:
            continue
        out["total"] += 1
        why = "unreachable" if r.get("error") else r.get("reason")
        out[why if why in ("unreachable", "no_path") else "not_reached"] += 1
    return out


def cell(rows: list[dict], thresholds: Sequence[float]) -> dict:
    """Every number of one condition x method cell: n, summaries (metrics.summarize) of
    distance_cm, norm_jerk (on the executed commands), path_jerk (per neuron, planned path),
    physical_jerk, steps, path_length and overshoot_cm, success fractions
    within ``thresholds`` (cm), the reached fraction (None when no record says) and how many
    records say; n_jerk, how many reaches had their jerk scored (a failed plan has none, see
    scoring.py), and the failures counted apart (:func:`failures`)."""
    d = column(rows, "distance_m")
    reached = [r.get("reached") for r in rows if r.get("reached") is not None]
    nj = column(rows, "norm_jerk")
    out = dict(
        n=len(rows),
        n_jerk=int(np.isfinite(nj).sum()),
        failures=failures(rows),
        distance_cm=summary(d * 100.0),
        norm_jerk=summary(nj),
        path_jerk=summary(column(rows, "path_jerk")),
        physical_jerk=summary(column(rows, "physical_jerk")),
        steps=summary(column(rows, "steps")),
        path_length=summary(column(rows, "path_length")),
        overshoot_cm=summary(column(rows, "overshoot_m", 100.0)),
        success=metrics.success_rates(d, thresholds),
        reached=(float(np.mean([bool(x) for x in reached])) if reached else None),
        n_reached_known=len(reached),
    )
    subs = column(rows, "submovements")
    if np.isfinite(subs).any():  # a method with corrective submovements (corrected)
        out["submovements"] = summary(subs)
        out["submovements"]["max"] = float(np.nanmax(subs))
        out["corrections"] = dict(Counter(str(r.get("corrections")) for r in rows if r.get("corrections")))
    spread = seed_spread(rows)
    if spread:
        out["seeds"] = spread
    return out


def summary(v: np.ndarray) -> dict:
    """metrics.summarize of v plus ``median_ci``: the 95 % bootstrap interval [lo, hi] of its
    median (metrics.bootstrap_median_ci: 1000 resamples, fixed seed)."""
    out = metrics.summarize(v)
    out["median_ci"] = list(metrics.bootstrap_median_ci(v))
    return out


# the per-seed medians a cell reports when its records come from several babbling seeds
SEED_METRICS = (("distance_cm", "distance_m", 100.0), ("norm_jerk", "norm_jerk", 1.0))


def seed_spread(rows: list[dict]) -> dict | None:
    """With records from several babbling seeds (their ``babble_seed``): per metric of
    SEED_METRICS the median per seed and the spread between seeds, ``{metric: {"per_seed":
    {seed: median}, "min", "max", "range"}}``; None with one seed or none."""
    seeds = sorted({r["babble_seed"] for r in rows if r.get("babble_seed") is not None})
    if len(seeds) < 2:
        return None
    out = {}
    for name, key, scale in SEED_METRICS:
        per = {}
        for s in seeds:
            v = column([r for r in rows if r.get("babble_seed") == s], key, scale)
            per[str(s)] = float(np.median(v[np.isfinite(v)])) if np.isfinite(v).any() else float("nan")
        vals = np.array([x for x in per.values() if np.isfinite(x)])
        lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (float("nan"), float("nan"))
        out[name] = dict(per_seed=per, min=lo, max=hi, range=hi - lo)
    return out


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
        for metric in ("distance", "jerk", "path_jerk"):
            key, scale, _, _ = trends.METRICS[metric]
            cells = {c: column(by[(c, m)], key, scale) for c in conds if (c, m) in by}
            if metric == "path_jerk" and not any(np.isfinite(v).any() for v in cells.values()):
                continue  # records without a planned path (older results)
            # the paper's jerk expectation is about its per-neuron measure: both jerks are held to it
            want = expect.get(metric, expect.get("jerk") if metric == "path_jerk" else None)
            tr[m][metric] = trends.trend(metric, m, conds, cells, want)
            if variable in trends.UNORDERED or em.get("ordered") is False:  # no direction across categories
                tr[m][metric] = trends.unordered(tr[m][metric])
    return dict(title=title, trend=trend_text, variable=variable, conditions=conds, methods=methods,
                notes=em.get("notes"), tables=em.get("tables"), table=table, trends=tr, figures=None), by

