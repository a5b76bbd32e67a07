"""The evaluator's report: tables, figures like the paper's Fig. 7-11, and trend verdicts.

``write_report(results, out_dir, meta)`` turns one row per (experiment, condition, method, test
goal) into

- ``report.md``: per experiment a table (condition x method: n, distance and norm jerk
  mean/median/q1/q3, success within 1/2/5 cm, reached %), the figures, and the paper's trend
  beside ours, with a verdict "agrees" / "disagrees" computed from the numbers;
- ``figures/<exp>_box.png`` (like Fig. 7a/b): box plots of norm jerk and distance per condition,
  the methods side by side; ``figures/<exp>_vs_y.png`` (like Fig. 7c/d): binned mean and std of
  both against the goal's y, one line per condition, for the planner;
- ``report.json``: every number of the tables and the verdicts (NaN written as null).

Result rows (dicts): experiment ("E3a"), condition ("phi=3"), method ("planner" | "faithful" |
"oracle" | "replay"), test (int), goal (3 floats, m, chest frame: x forward, y left, z up),
distance_m, norm_jerk, physical_jerk, steps (int or None), path_length (float or None),
overshoot_m, reached (bool or None). Missing values may be None or NaN.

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
along that order). The rule that turns numbers into a direction is fixed here (``ALPHA``,
``FLAT_REL``) and stated in the report; it is not tuned to any result.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from scipy import stats  # noqa: E402

from reach.shared.evaluation import metrics  # noqa: E402

METHODS = ("planner", "faithful", "oracle", "replay")
LEARNED = ("planner", "faithful")  # the methods whose trends are compared with the paper's
COLORS = {"planner": "tab:blue", "faithful": "tab:orange", "oracle": "tab:green", "replay": "tab:red"}
METHOD_NOTE = {
    "planner": "our planner (default mode)",
    "faithful": "literal Alg. 2 (faithful mode)",
    "oracle": "IK + minimum-jerk trajectory (upper bound)",
    "replay": "nearest babbled trajectory replayed",
}
# metric key -> (row field, scale to the reported unit, unit, label)
METRICS = {
    "distance": ("distance_m", 100.0, "cm", "end-effector distance"),
    "jerk": ("norm_jerk", 1.0, "", "norm jerk"),
}
ALPHA = 0.05  # Kruskal-Wallis level below which the conditions differ
FLAT_REL = 0.10  # medians spread less than this fraction of the largest: "flat"
N_BINS = 8  # goal-y bins of the *_vs_y figures
LOG_RATIO = 20.0  # box plots go to a log axis when p95/p5 of the positive values exceeds this


# ----------------------------------------------------------------------------------- helpers
def _f(v: Any) -> float:
    """A value as float, None/unparseable -> NaN."""
    if v is None:
        return float("nan")
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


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


def _fmt(v: Any, digits: int = 3) -> str:
    """``digits`` significant figures, trailing zeros kept (2.10, 0.0420, 336); tiny/huge in e-notation."""
    v = _f(v)
    if not math.isfinite(v):
        return "–"
    if v == 0:
        return "0"
    if abs(v) < 1e-4 or abs(v) >= 1e6:
        return f"{v:.{digits - 1}e}"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(v))))
    return f"{v:.{decimals}f}"


def _pct(v: Any) -> str:
    v = _f(v)
    return "–" if not math.isfinite(v) else f"{100 * v:.0f} %"


def _ordered(seen: Sequence[str], preferred: Sequence[str]) -> list[str]:
    pref = [p for p in preferred if p in seen]
    return pref + [s for s in dict.fromkeys(seen) if s not in pref]


def _column(rows: list[dict], key: str, scale: float = 1.0) -> np.ndarray:
    return np.array([_f(r.get(key)) * scale for r in rows], dtype=float)


# ----------------------------------------------------------------------------------- tables
def _cell(rows: list[dict], thresholds: Sequence[float]) -> dict:
    """Every number of one condition x method cell."""
    d = _column(rows, "distance_m")
    reached = [r.get("reached") for r in rows if r.get("reached") is not None]
    return dict(
        n=len(rows),
        distance_cm=metrics.summarize(d * 100.0),
        norm_jerk=metrics.summarize(_column(rows, "norm_jerk")),
        physical_jerk=metrics.summarize(_column(rows, "physical_jerk")),
        steps=metrics.summarize(_column(rows, "steps")),
        path_length=metrics.summarize(_column(rows, "path_length")),
        overshoot_cm=metrics.summarize(_column(rows, "overshoot_m", 100.0)),
        success=metrics.success_rates(d, thresholds),
        reached=(float(np.mean([bool(x) for x in reached])) if reached else None),
        n_reached_known=len(reached),
    )


# ----------------------------------------------------------------------------------- trends
def _classify(samples: list[np.ndarray]) -> dict:
    """Direction of the medians across the ordered conditions, by the fixed rule of the report.

    flat: Kruskal-Wallis p >= ALPHA, or the medians spread less than FLAT_REL of the largest;
    otherwise decreasing / increasing by the sign of last - first (monotonic or not), or
    non-monotonic when first and last medians are equal.
    """
    med = np.array([np.median(s) for s in samples])
    try:
        p = float(stats.kruskal(*samples).pvalue)
    except ValueError:  # all values identical
        p = 1.0
    if not math.isfinite(p):
        p = 1.0
    top = float(np.max(np.abs(med)))
    spread = float((med.max() - med.min()) / top) if top > 0 else 0.0
    steps = np.diff(med)
    mono_dec, mono_inc = bool(np.all(steps <= 0)), bool(np.all(steps >= 0))
    change = float((med[-1] - med[0]) / abs(med[0])) if med[0] != 0 else float("nan")
    if p >= ALPHA or spread < FLAT_REL:
        direction = "flat"
    elif med[-1] < med[0]:
        direction = "decreasing"
    elif med[-1] > med[0]:
        direction = "increasing"
    else:
        direction = "non-monotonic"
    monotonic = (direction == "decreasing" and mono_dec) or (direction == "increasing" and mono_inc)
    return dict(medians=med.tolist(), kruskal_p=p, spread_rel=spread, change_rel=change,
                direction=direction, monotonic=bool(monotonic))


def _expect_text(expect: Any) -> str:
    if expect is None:
        return "–"
    if isinstance(expect, str):
        return expect
    if "order" in expect:
        return "ascending along " + " < ".join(map(str, expect["order"]))
    if "lowest" in expect:
        return f"lowest at {expect['lowest']}"
    if "highest" in expect:
        return f"highest at {expect['highest']}"
    return json.dumps(expect)


def _verdict(expect: Any, obs: dict, conds: list[str]) -> str:
    """'agrees' | 'disagrees' | 'no expectation' | 'no data'."""
    if obs.get("direction") is None:
        return "no data"
    if expect is None:
        return "no expectation"
    d, med = obs["direction"], dict(zip(conds, obs["medians"]))
    if isinstance(expect, str):
        if expect not in ("decreasing", "increasing", "flat"):
            raise ValueError(f"expect: unknown direction {expect!r}")
        return "agrees" if d == expect else "disagrees"
    if d == "flat":
        return "disagrees"
    if "order" in expect:
        order = [str(c) for c in expect["order"]]
        if any(c not in med for c in order):
            return "no data"
        vals = [med[c] for c in order]
        return "agrees" if all(a < b for a, b in zip(vals, vals[1:])) else "disagrees"
    if "lowest" in expect or "highest" in expect:
        c = str(expect.get("lowest", expect.get("highest")))
        if c not in med:
            return "no data"
        pick = min if "lowest" in expect else max
        return "agrees" if pick(med, key=med.get) == c else "disagrees"
    raise ValueError(f"expect: cannot read {expect!r}")


def _trend(metric: str, method: str, conds: list[str], cells: dict, variable: str, expect: Any) -> dict:
    key, scale, unit, label = METRICS[metric]
    use = [c for c in conds if cells.get(c) is not None and np.isfinite(cells[c]).any()]
    out: dict[str, Any] = dict(metric=metric, method=method, conditions=use, expect=expect,
                               expect_text=_expect_text(expect))
    if len(use) < 2:
        out.update(direction=None, verdict="no data",
                   sentence=f"{method}: fewer than two conditions with {label} values; no trend.")
        return out
    samples = [cells[c][np.isfinite(cells[c])] for c in use]
    obs = _classify(samples)
    out.update(obs)
    out["verdict"] = _verdict(expect, obs, use)
    u = f" {unit}" if unit else ""
    path = " → ".join(_fmt(m) for m in obs["medians"])
    if obs["direction"] == "flat":
        how = (f"flat (medians within {100 * obs['spread_rel']:.0f} % of each other"
               + (f", no significant difference, Kruskal–Wallis p = {obs['kruskal_p']:.2g})"
                  if obs["kruskal_p"] >= ALPHA else f"; Kruskal–Wallis p = {obs['kruskal_p']:.2g})"))
    else:
        mono = "monotonically" if obs["monotonic"] else "overall but not monotonically"
        ch = obs["change_rel"]
        chs = f", {100 * ch:+.0f} % from first to last" if math.isfinite(ch) else ""
        how = (f"{obs['direction']} {mono}{chs} (Kruskal–Wallis p = {obs['kruskal_p']:.2g})"
               if obs["direction"] != "non-monotonic"
               else f"non-monotonic, same median first and last (Kruskal–Wallis p = {obs['kruskal_p']:.2g})")
        lo_c = use[int(np.argmin(obs["medians"]))]
        how += f"; lowest at {lo_c}"
    out["sentence"] = (f"{method} median {label} across {variable} ({', '.join(use)}): {path}{u}; {how}. "
                       f"Expected: {out['expect_text']} → **{out['verdict']}**.")
    return out


# ----------------------------------------------------------------------------------- figures
def _box_panel(ax, conds, methods, data, ylabel, title):
    m = len(methods)
    w = 0.8 / max(m, 1)
    allpos = np.concatenate([v[v > 0] for v in data.values() if v.size] or [np.array([])])
    log = allpos.size > 1 and np.percentile(allpos, 95) / max(np.percentile(allpos, 5), 1e-300) > LOG_RATIO
    floor = float(allpos.min()) / 2 if allpos.size else 1e-6
    for j, meth in enumerate(methods):
        vals, pos = [], []
        for i, c in enumerate(conds):
            v = data.get((c, meth), np.array([]))
            v = v[np.isfinite(v)]
            if v.size == 0:
                continue
            vals.append(np.maximum(v, floor) if log else v)
            pos.append(i + (j - (m - 1) / 2) * w)
        if not vals:
            continue
        bp = ax.boxplot(vals, positions=pos, widths=w * 0.85, patch_artist=True, manage_ticks=False,
                        flierprops=dict(marker=".", markersize=3, alpha=0.5,
                                        markeredgecolor=COLORS.get(meth, "grey")),
                        medianprops=dict(color="black", linewidth=1.2))
        for b in bp["boxes"]:
            b.set_facecolor(COLORS.get(meth, "grey"))
            b.set_alpha(0.75)
    ax.set_xticks(range(len(conds)))
    ax.set_xticklabels(conds, rotation=0 if len(conds) < 6 else 30)
    ax.set_xlim(-0.6, len(conds) - 0.4)
    if log:
        ax.set_yscale("log")
        ylabel += " (log scale)"
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3, which="both" if log else "major")
    return log


def _fig_box(path: Path, exp: str, title: str, variable: str, conds: list[str], methods: list[str],
             by: dict) -> dict:
    panel_w = 1.5 + 0.45 * len(conds) * max(len(methods), 1)
    if panel_w <= 7.0:  # side by side like the paper; stacked when the panels would be too wide
        fig, axes = plt.subplots(1, 2, figsize=(max(10.0, 2 * panel_w), 4.8), layout="constrained")
    else:
        fig, axes = plt.subplots(2, 1, figsize=(min(panel_w, 14.0), 8.6), layout="constrained")
    logs = {}
    for ax, (metric, letter) in zip(axes, (("jerk", "a"), ("distance", "b"))):
        key, scale, unit, label = METRICS[metric]
        data = {(c, m): _column(by.get((c, m), []), key, scale) for c in conds for m in methods}
        ylabel = "norm jerk (unitless)" if metric == "jerk" else f"distance ({unit})"
        logs[metric] = _box_panel(ax, conds, methods, data, ylabel, f"({letter}) {label.capitalize()}")
        ax.set_xlabel(variable)
    handles = [Patch(facecolor=COLORS.get(m, "grey"), alpha=0.75, label=m) for m in methods]
    fig.suptitle(f"{exp}: {title}")
    fig.legend(handles=handles, loc="outside lower center", ncol=len(methods), frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return logs


def _goal_y(row: dict) -> float:
    g = row.get("goal")
    if g is None:
        return float("nan")
    g = np.asarray(g, dtype=float).ravel()
    return float(g[1]) if g.size >= 2 else float("nan")


def _fig_vs_y(path: Path, exp: str, title: str, conds: list[str], method: str, by: dict) -> None:
    ys = {c: np.array([_goal_y(r) for r in by.get((c, method), [])], dtype=float) for c in conds}
    ally = np.concatenate([y[np.isfinite(y)] for y in ys.values()] or [np.array([])])
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4))
    if ally.size:
        lo, hi = float(ally.min()), float(ally.max())
        if hi - lo < 1e-9:
            lo, hi = lo - 0.005, hi + 0.005
        edges = np.linspace(lo, hi, N_BINS + 1)
        centres = 0.5 * (edges[1:] + edges[:-1])
        width = edges[1] - edges[0]
        k = len(conds)
        for ax, (metric, letter) in zip(axes, (("jerk", "c"), ("distance", "d"))):
            key, scale, unit, label = METRICS[metric]
            for i, c in enumerate(conds):
                rows = by.get((c, method), [])
                if not rows:
                    continue
                v, y = _column(rows, key, scale), ys[c]
                ok = np.isfinite(v) & np.isfinite(y)
                idx = np.clip(np.digitize(y[ok], edges) - 1, 0, N_BINS - 1)
                mean = np.array([v[ok][idx == b].mean() if np.any(idx == b) else np.nan for b in range(N_BINS)])
                # no error bar for a bin holding a single goal
                std = np.array([v[ok][idx == b].std() if np.sum(idx == b) > 1 else np.nan for b in range(N_BINS)])
                off = (i - (k - 1) / 2) * width * 0.6 / max(k, 1)
                ax.errorbar(centres + off, mean, yerr=std, marker="o", markersize=4, capsize=3,
                            linewidth=1.3, label=c)
            u = f" ({unit})" if unit else " (normalised, unit step)"
            ax.set_xlabel("goal y (m, chest frame, + = robot's left)")
            ax.set_ylabel(f"{label}{u}: mean ± std")
            ax.set_title(f"({letter}) {label.capitalize()} vs goal y, {method}")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, title="condition", title_fontsize=8, loc="best", framealpha=0.6)
    else:
        for ax in axes:
            ax.text(0.5, 0.5, f"no {method} results", ha="center", va="center", transform=ax.transAxes)
    fig.suptitle(f"{exp}: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


# ----------------------------------------------------------------------------------- markdown
def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    cell = lambda x: str(x).replace("|", "\\|")  # "|A'|=3" must not split a table cell
    out = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return out


def _md_experiment(exp: str, e: dict, thresholds: Sequence[float]) -> list[str]:
    L = [f"## {exp}: {e['title']}", ""]
    L.append(f"Variable: **{e['variable']}**; conditions in order: {', '.join(e['conditions']) or '–'}.")
    if e.get("notes"):
        L += ["", str(e["notes"])]
    if not e["table"]:
        return L + ["", f"**No results for {exp} in this run.** Paper's trend: {e.get('trend') or '(not given)'}", ""]
    L += ["", "### Results", ""]
    head = (["condition", "method", "n", "dist mean (cm)", "median", "q1", "q3",
             "jerk mean", "median", "q1", "q3"]
            + [f"≤ {t:g} cm" for t in thresholds] + ["reached"])
    body = []
    for cell in e["table"]:
        d, j = cell["distance_cm"], cell["norm_jerk"]
        body.append([cell["condition"], cell["method"], cell["n"],
                     _fmt(d["mean"]), _fmt(d["median"]), _fmt(d["q1"]), _fmt(d["q3"]),
                     _fmt(j["mean"]), _fmt(j["median"]), _fmt(j["q1"]), _fmt(j["q3"])]
                    + [_pct(cell["success"].get(metrics.success_key(t))) for t in thresholds]
                    + [_pct(cell["reached"])])
    L += _md_table(head, body)
    L += ["", "Further measures (medians; physical jerk on the joint angles in rad/s³, steps and path "
              "length in A' for the learned planners, overshoot past the target along the reach):", ""]
    body = [[c["condition"], c["method"], _fmt(c["physical_jerk"]["median"]), _fmt(c["steps"]["median"]),
             _fmt(c["path_length"]["median"]), _fmt(c["overshoot_cm"]["median"]), _fmt(c["overshoot_cm"]["p90"]),
             _fmt(c["distance_cm"]["p90"])]
            for c in e["table"]]
    L += _md_table(["condition", "method", "physical jerk (rad/s³)", "steps", "path length (A')",
                    "overshoot (cm)", "overshoot p90 (cm)", "distance p90 (cm)"], body)
    for t in e.get("tables") or []:
        L += ["", f"*{t.get('caption', '')}*", ""]
        L += _md_table([str(c) for c in t.get("columns", [])], [[_fmt(x) if isinstance(x, float) else x
                                                                 for x in r] for r in t.get("rows", [])])
    f = e["figures"]
    L += ["", "### Figures", "", f"![{exp} box plots]({f['box']})", "",
          f"*{exp}, box plots (like the paper's Fig. 7a/b). (a) Norm jerk and (b) end-effector distance (cm) "
          f"of every test goal per condition of {e['variable']}; methods side by side in colour "
          f"({', '.join(e['methods'])}). Boxes: quartiles; line: median; whiskers: 1.5 IQR; dots: outliers."
          + (" Log axis where marked (the methods differ by orders of magnitude; values ≤ 0 drawn at half the "
             "smallest positive value)." if any(f["log"].values()) else "")
          + "*", "",
          f"![{exp} against goal y]({f['vs_y']})", "",
          f"*{exp}, against the goal's y (like the paper's Fig. 7c/d): mean ± std of (c) norm jerk and "
          f"(d) end-effector distance (cm) of the {f['vs_y_method']} in {N_BINS} equal bins of the goal's y "
          f"(chest frame, + = the robot's left, across the torso); one line per condition, slightly offset "
          f"in x so the error bars do not overlap; a bin with one goal has no bar, an empty bin breaks the line.*", ""]
    L += ["### Paper's trend vs ours", "", f"**Paper's trend:** {e.get('trend') or '(not given)'}", ""]
    rows = []
    for meth, tr in e["trends"].items():
        for metric, t in tr.items():
            rows.append([metric, meth, t["expect_text"], t.get("direction") or "–",
                         "yes" if t.get("monotonic") else ("–" if t.get("direction") is None else "no"),
                         f"**{t['verdict']}**"])
    L += _md_table(["metric", "method", "paper (expected)", "ours", "monotonic", "verdict"], rows)
    L += ["", "**Ours:**", ""] + [f"- {t['sentence']}" for tr in e["trends"].values() for t in tr.values()]
    return L + [""]


def _md(summary: dict, meta: dict, thresholds: Sequence[float]) -> str:
    L = ["# reach: evaluation report (paper section VI)", ""]
    run = {k: v for k, v in meta.items() if k not in ("experiments", "run")}
    run.update(meta.get("run") or {})
    if run:
        L += ["## Run", ""] + [f"- {k}: {v}" for k, v in run.items()] + [""]
    L += ["## Metrics and the verdict rule", "",
          "- **End-effector distance**: ||g − g̃|| between the target and the hand after the planned commands "
          "ran in the simulator; reported in cm. Success within " + "/".join(f"{t:g}" for t in thresholds)
          + " cm: fraction of test goals within that distance (a reach without a final position fails).",
          "- **Norm jerk** (the paper's (1/f) Σ_t ||a⃛_t||): the 5 joint-angle features min-max normalised to "
          "[0, 1] with the model's normalisation of the commanded joint positions, third finite difference "
          "between consecutive samples with a unit step (no division by dt³), norm over the joints, mean over "
          "the f − 3 points. This is the scale of the paper's 0.015 (lnr) / 0.02 (par). The physical jerk in "
          "rad/s³ is in the further measures.",
          f"- **Trend rule** (fixed, not tuned): over the ordered conditions, the medians are *flat* when a "
          f"Kruskal–Wallis test gives p ≥ {ALPHA} or they spread less than {100 * FLAT_REL:.0f} % of the "
          f"largest; otherwise *decreasing* / *increasing* by the sign of last − first (reported monotonic or "
          f"not). A verdict compares that with the direction the paper reports: agrees or disagrees.",
          "- Methods: " + "; ".join(f"{m}: {METHOD_NOTE[m]}" for m in METHODS) + ".", ""]
    L += ["## Summary of verdicts", ""]
    rows = [[exp, meth, metric, t["expect_text"], t.get("direction") or "–", f"**{t['verdict']}**"]
            for exp, e in summary["experiments"].items() for meth, tr in e["trends"].items()
            for metric, t in tr.items()]
    L += _md_table(["experiment", "method", "metric", "paper", "ours", "verdict"], rows) + [""]
    for exp, e in summary["experiments"].items():
        L += _md_experiment(exp, e, thresholds)
    return "\n".join(L)


# ----------------------------------------------------------------------------------- entry points
def write_report(results: list[dict], out_dir: Path, meta: dict) -> dict:
    """Write report.md, report.json and figures/ under ``out_dir``; return the summary dict.

    The summary (also report.json) is ``{"meta": ..., "experiments": {exp: {"title", "trend",
    "variable", "conditions", "methods", "notes", "table": [cell, ...], "trends": {method:
    {"distance": trend, "jerk": trend}}, "figures": {...}}}}`` with one cell per condition x
    method: n, distance_cm / norm_jerk / physical_jerk / steps / path_length / overshoot_cm
    summaries (mean, median, q1, q3, p90, std, n, n_nan), success fractions, reached fraction.
    Numbers that are NaN appear as None.
    """
    out_dir = Path(out_dir)
    fig_dir = out_dir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    meta = meta or {}
    emeta_all = meta.get("experiments") or {}
    thresholds = tuple(float(t) for t in meta.get("success_cm", (1.0, 2.0, 5.0)))
    groups: dict[str, list[dict]] = {}
    for r in results:
        groups.setdefault(str(r["experiment"]), []).append(r)
    exps = list(dict.fromkeys([*map(str, emeta_all), *groups]))  # meta's order, then the rest
    summary: dict[str, Any] = {"meta": _clean(meta), "experiments": {}}
    for exp in exps:
        rows = groups.get(exp, [])
        em = emeta_all.get(exp, {})
        if not rows:
            summary["experiments"][exp] = dict(
                title=str(em.get("title", exp)), trend=em.get("trend", em.get("paper_trend")),
                variable=str(em.get("variable", "condition")),
                conditions=[str(c) for c in em.get("conditions", [])], methods=[], notes=em.get("notes"),
                tables=em.get("tables"), table=[], trends={}, figures=None)
            continue
        conds = _ordered([str(r["condition"]) for r in rows], [str(c) for c in em.get("conditions", [])])
        methods = _ordered([str(r["method"]) for r in rows], METHODS)
        by: dict[tuple[str, str], list[dict]] = {}
        for r in rows:
            by.setdefault((str(r["condition"]), str(r["method"])), []).append(r)
        table = [dict(condition=c, method=m, **_cell(by[(c, m)], thresholds))
                 for c in conds for m in methods if (c, m) in by]
        variable = str(em.get("variable", "condition"))
        expect = em.get("expect") or {}
        trends = {}
        for m in [m for m in methods if m in LEARNED]:
            trends[m] = {}
            for metric in ("distance", "jerk"):
                key, scale, _, _ = METRICS[metric]
                cells = {c: _column(by[(c, m)], key, scale) for c in conds if (c, m) in by}
                trends[m][metric] = _trend(metric, m, conds, cells, variable, expect.get(metric))
        title = str(em.get("title", exp))
        box, vs_y = fig_dir / f"{exp}_box.png", fig_dir / f"{exp}_vs_y.png"
        logs = _fig_box(box, exp, title, variable, conds, methods, by)
        y_method = "planner" if "planner" in methods else (methods[0] if methods else "planner")
        _fig_vs_y(vs_y, exp, title, conds, y_method, by)
        summary["experiments"][exp] = dict(
            title=title, trend=em.get("trend", em.get("paper_trend")), variable=variable,
            conditions=conds, methods=methods, notes=em.get("notes"), tables=em.get("tables"),
            table=table, trends=trends,
            figures=dict(box=f"figures/{box.name}", vs_y=f"figures/{vs_y.name}", vs_y_method=y_method,
                         log=logs))
    summary = _clean(summary)
    (out_dir / "report.json").write_text(json.dumps(summary, indent=1, allow_nan=False))
    (out_dir / "report.md").write_text(_md(summary, meta, thresholds))
    return summary


def main_table(report_json: dict | str | Path) -> str:
    """A short text table: experiment, condition, then mean distance (cm) / mean norm jerk per
    method (planner, faithful, oracle, replay); "-" where a method did not run.
    ``report_json``: the summary dict of :func:`write_report` or a path to report.json."""
    rep = report_json if isinstance(report_json, dict) else json.loads(Path(report_json).read_text())
    exps = rep.get("experiments", {})
    methods = [m for m in METHODS if any(c["method"] == m for e in exps.values() for c in e["table"])]
    methods = methods or list(METHODS)

    def num(v: Any, spec: str) -> str:
        return "-" if v is None or not math.isfinite(_f(v)) else format(_f(v), spec)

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
