"""The evaluator's report.md: per experiment a table (condition x method: n, distance and norm
jerk mean/median [95 % bootstrap interval]/q1/q3, success within 1/2/5 cm, reached %, failures),
the spread between babbling seeds when a run has several, the figures, and the paper's trend
beside ours with its verdict; and the sentence that states each trend (also in report.json).

Text only: the numbers come from shared/evaluation (tables.py, trends.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from reach.services.evaluator.figures import N_BINS, variable_label
from reach.shared.evaluation import metrics
from reach.shared.evaluation.scoring import METHODS
from reach.shared.evaluation.tables import as_float
from reach.shared.evaluation.trends import ALPHA, FLAT_REL, METRICS, UNORDERED

METHOD_NOTE = {
    "planner": "our planner (default mode)",
    "faithful": "literal Alg. 2 (faithful mode: one start neuron, one goal neuron, the paper's setup)",
    "nn": "NN inverse model: the joints of the babbled sample (any time step) whose hand is nearest the target, "
          "a minimum-jerk move from the start (learned from the babbling alone, no oracle)",
    "lwlr": "LWLR inverse model: locally weighted linear regression hand → joints over the k babbled samples "
            "nearest the target (Gaussian weights), a minimum-jerk move from the start (no oracle)",
    "faithful-group": "Alg. 2 towards a graded goal group within the goal radius, stopping on any member",
    "oracle": "IK + minimum-jerk trajectory (upper bound)",
    "replay": "nearest babbled trajectory replayed (its end lies on the arc, so off the arc it is capped at "
              "the goal's distance from the arc by construction)",
    "corrected": "the planner's move, then corrective submovements planned from the map on the hand error the "
                 "robot sees (a local forward model over the neurons nearest its joints; config [correct])",
    "weighted": "default mode with weighted spreading: a synapse of weight F passes activity after "
                "1 + kappa (1 - F / F_max) (plan.facility = kappa), so strong bundles are preferred (issue 11)",
    "planner-arm": "our planner on a map learned with the elbow and wrist as the camera sees them (ae.vision = arm), "
                   "the arm's links and palm put on them (plan.body = template): a neuron whose predicted arm "
                   "meets an obstacle is inhibited (E8)",
    "rrtconnect": "IK + OMPL RRTConnect + shortcutting + ruckig time law (the classical pipeline, on the body's "
                  "kinematic model like the oracle)",
}


def fmt(v: Any, digits: int = 3) -> str:
    """``digits`` significant figures, trailing zeros kept (2.10, 0.0420, 336); tiny/huge in e-notation."""
    v = as_float(v)
    if not math.isfinite(v):
        return "–"
    if v == 0:
        return "0"
    if abs(v) < 1e-4 or abs(v) >= 1e6:
        return f"{v:.{digits - 1}e}"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(v))))
    return f"{v:.{decimals}f}"


def pct(v: Any) -> str:
    """A fraction as a whole percentage ("42 %"), "–" when missing."""
    v = as_float(v)
    return "–" if not math.isfinite(v) else f"{100 * v:.0f} %"


def med(summary: dict | None) -> str:
    """A summary's median with its 95 % bootstrap interval: "0.740 [0.610, 0.880]"."""
    if not summary:
        return "–"
    ci = summary.get("median_ci")
    m = fmt(summary.get("median"))
    if not ci or m == "–" or not all(math.isfinite(as_float(x)) for x in ci):
        return m
    return f"{m} [{fmt(ci[0])}, {fmt(ci[1])}]"


def failed_text(f: dict | None) -> str:
    """A cell's failures (tables.failures) as "total (unreachable / no path / not reached)"."""
    if not f:
        return "–"
    return f"{f['total']} ({f['unreachable']} / {f['no_path']} / {f['not_reached']})" if f["total"] else "0"


def trend_sentence(t: dict, variable: str) -> str:
    """One sentence stating the trend ``t`` (shared/evaluation/trends.py trend) across ``variable``."""
    _, _, unit, label = METRICS[t["metric"]]
    method, use = t["method"], t["conditions"]
    if t.get("direction") is None:
        return f"{method}: fewer than two conditions with {label} values; no trend."
    u = f" {unit}" if unit else ""
    path = " → ".join(fmt(m) for m in t["medians"])
    if t.get("ordered") is False:  # categories without an order: whether they differ, no direction
        hi_c, lo_c = use[int(np.argmax(t["medians"]))], use[int(np.argmin(t["medians"]))]
        how = (f"the {variable_label(variable)}s differ (Kruskal–Wallis p = {t['kruskal_p']:.2g}); highest at "
               f"{hi_c}, lowest at {lo_c}" if t["direction"] == "differs" else
               f"no difference between the {variable_label(variable)}s (Kruskal–Wallis p = {t['kruskal_p']:.2g}, "
               f"medians within {100 * t['spread_rel']:.0f} % of each other)")
        how += "; no increasing / decreasing: the conditions have no order"
    elif t["direction"] == "flat":
        how = (f"flat (medians within {100 * t['spread_rel']:.0f} % of each other"
               + (f", no significant difference, Kruskal–Wallis p = {t['kruskal_p']:.2g})"
                  if t["kruskal_p"] >= ALPHA else f"; Kruskal–Wallis p = {t['kruskal_p']:.2g})"))
    else:
        mono = "monotonically" if t["monotonic"] else "overall but not monotonically"
        ch = t["change_rel"]
        chs = f", {100 * ch:+.0f} % from first to last" if math.isfinite(ch) else ""
        how = (f"{t['direction']} {mono}{chs} (Kruskal–Wallis p = {t['kruskal_p']:.2g})"
               if t["direction"] != "non-monotonic"
               else f"non-monotonic, same median first and last (Kruskal–Wallis p = {t['kruskal_p']:.2g})")
        lo_c = use[int(np.argmin(t["medians"]))]
        how += f"; lowest at {lo_c}"
    return (f"{method} median {label} across {variable_label(variable)} ({', '.join(use)}): {path}{u}; {how}. "
            f"Expected: {t['expect_text']} → **{t['verdict']}**.")


def toml(cfg: dict) -> str:
    """A configuration as config.to_dict gives it ({section: {key: value}}) as TOML text, the
    format of config.to_toml; a value outside a section becomes a comment."""
    from reach.shared.config import toml_value
    lines = []
    for section, values in cfg.items():
        if not isinstance(values, dict):
            lines.append(f"# {section} = {values!r}")
            continue
        lines.append(f"[{section}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in values.items()]
        lines.append("")
    return "\n".join(lines)


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A markdown table as lines."""
    cell = lambda x: str(x).replace("|", "\\|")  # "|A'|=3" must not split a table cell
    out = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return out


def experiment(exp: str, e: dict, thresholds: Sequence[float]) -> list[str]:
    """The section of one experiment (its summary ``e``, as in report.json) as lines."""
    L = [f"## {exp}: {e['title']}", ""]
    L.append(f"Variable: **{variable_label(e['variable'])}** (`{e['variable']}`); conditions"
             f"{' (no order)' if e['variable'] in UNORDERED else ' in order'}: {', '.join(e['conditions']) or '–'}.")
    if e.get("notes"):
        L += ["", str(e["notes"])]
    if not e["table"]:
        return L + ["", f"**No results for {exp} in this run.** Paper's trend: {e.get('trend') or '(not given)'}", ""]
    L += ["", "### Results", ""]
    head = (["condition", "method", "n", "dist mean (cm)", "median [95 % CI]", "q1", "q3",
             "jerk n", "jerk mean", "median [95 % CI]", "q1", "q3"]
            + [f"≤ {t:g} cm" for t in thresholds] + ["reached", "failed (unreachable / no path / not reached)"])
    body = []
    for cell in e["table"]:
        d, j = cell["distance_cm"], cell["norm_jerk"]
        body.append([cell["condition"], cell["method"], cell["n"],
                     fmt(d["mean"]), med(d), fmt(d["q1"]), fmt(d["q3"]),
                     cell.get("n_jerk", j.get("n")), fmt(j["mean"]), med(j), fmt(j["q1"]), fmt(j["q3"])]
                    + [pct(cell["success"].get(metrics.success_key(t))) for t in thresholds]
                    + [pct(cell["reached"]), failed_text(cell.get("failures"))])
    L += table(head, body)
    L += ["", "Jerk is scored only over reaches that happened: a planner's plan that did not reach its goal "
              "(and a path too short for a third difference) has no jerk; *jerk n* says how many were scored, "
              "*failed* counts the failures apart.", ""]
    L += ["", "Further measures (medians [95 % bootstrap interval]; path jerk: the paper's norm jerk of the planned joint path, one point "
              "per fired neuron, learned planners only, not comparable with the jerk column; physical jerk on the joint angles in rad/s³, steps and path "
              "length in A' for the learned planners, overshoot past the target along the reach):", ""]
    body = [[c["condition"], c["method"], med(c.get("path_jerk")),
             med(c["physical_jerk"]), med(c["steps"]),
             med(c["path_length"]), med(c["overshoot_cm"]), fmt(c["overshoot_cm"]["p90"]),
             fmt(c["distance_cm"]["p90"])]
            for c in e["table"]]
    L += table(["condition", "method", "path jerk per neuron (paper)", "physical jerk (rad/s³)", "steps", "path length (A')",
                "overshoot (cm)", "overshoot p90 (cm)", "distance p90 (cm)"], body)
    corrected = [c for c in e["table"] if c.get("submovements")]
    if corrected:
        L += ["", "Corrective submovements per reach (each one a minimum-jerk move planned from the map on the "
                  "hand error seen; a budget that ends without progress goes back to the best pose, counted), "
                  "and why the corrections stopped:", ""]
        L += table(["condition", "method", "submovements mean", "median", "max", "stopped (reaches)"],
                   [[c["condition"], c["method"], fmt(c["submovements"]["mean"]), fmt(c["submovements"]["median"]),
                     fmt(c["submovements"]["max"]),
                     ", ".join(f"{k} {v}" for k, v in sorted((c.get("corrections") or {}).items(),
                                                              key=lambda kv: -kv[1]))]
                    for c in corrected])
    seeded = [c for c in e["table"] if c.get("seeds")]
    if seeded:
        seeds = list(seeded[0]["seeds"]["distance_cm"]["per_seed"])
        L += ["", f"Spread between babbling seeds ({', '.join(seeds)}): the median per seed and the range "
                  "(max − min) of those medians; the table above pools the seeds.", ""]
        body = []
        for c in seeded:
            dd, jj = c["seeds"]["distance_cm"], c["seeds"]["norm_jerk"]
            body.append([c["condition"], c["method"], *(fmt(dd["per_seed"].get(x)) for x in seeds), fmt(dd["range"]),
                         *(fmt(jj["per_seed"].get(x)) for x in seeds), fmt(jj["range"])])
        L += table(["condition", "method", *(f"dist seed {x} (cm)" for x in seeds), "dist range (cm)",
                    *(f"jerk seed {x}" for x in seeds), "jerk range"], body)
    for t in e.get("tables") or []:
        L += ["", f"*{t.get('caption', '')}*", ""]
        L += table([str(c) for c in t.get("columns", [])], [[fmt(x) if isinstance(x, float) else x
                                                             for x in r] for r in t.get("rows", [])])
    f = e["figures"]
    if f.get("growth"):
        L += ["", f"![{exp} against episodes since growth]({f['growth']})", "",
              f"*{exp}: (a) median end distance (cm, 95 % bootstrap interval; dashed: mean) and (b) plans that "
              "reached, against the episodes babbled on the grown arm, per arm; dotted: the arm before growth.*"]
    L += ["", "### Figures", "", f"![{exp} box plots]({f['box']})", "",
          f"*{exp}, box plots (like the paper's Fig. 7a/b). (a) Norm jerk and (b) end-effector distance (cm) "
          f"of every test goal per condition of {variable_label(e['variable'])}; methods side by side in colour "
          f"({', '.join(e['methods'])}). Boxes: quartiles; line: median; whiskers: 1.5 IQR; dots: outliers."
          + (" Symmetric log axis where marked (the methods differ by orders of magnitude): linear from 0 to the "
             "smallest positive value's decade, so zeros sit at 0; the count of zeros is written above 0 under "
             "each box that has any." if any(f["log"].values()) else "")
          + "*", "",
          f"![{exp} against goal y]({f['vs_y']})", "",
          f"*{exp}, against the goal's y (like the paper's Fig. 7c/d): median and quartiles of (c) norm jerk and "
          f"(d) end-effector distance (cm) of the {f['vs_y_method']} in {N_BINS} equal bins of the goal's y "
          f"(chest frame, + = the robot's left, across the torso); one line per condition, slightly offset "
          f"in x so the error bars do not overlap; a bin with one goal has no bar, an empty bin breaks the line.*", ""]
    L += ["### Paper's trend vs ours", "", f"**Paper's trend:** {e.get('trend') or '(not given)'}", ""]
    rows = []
    for meth, tr in e["trends"].items():
        for metric, t in tr.items():
            rows.append([metric, meth, t["expect_text"], t.get("direction") or "–",
                         "yes" if t.get("monotonic") else ("–" if t.get("direction") is None
                                                           or t.get("monotonic") is None else "no"),
                         f"**{t['verdict']}**"])
    L += table(["metric", "method", "paper (expected)", "ours", "monotonic", "verdict"], rows)
    L += ["", "**Ours:**", ""] + [f"- {t['sentence']}" for tr in e["trends"].values() for t in tr.values()]
    return L + [""]


def report(summary: dict, meta: dict, thresholds: Sequence[float]) -> str:
    """The whole report.md from the summary (report.json's content) and the run's meta."""
    L = ["# reach: evaluation report (paper section VI)", ""]
    run = {k: v for k, v in meta.items() if k not in ("experiments", "run")}
    run.update(meta.get("run") or {})
    seeds = run.pop("seeds", None)
    cfg = run.pop("config", None)
    if run:
        L += ["## Run", ""] + [f"- {k}: {v}" for k, v in run.items()] + [""]
    if seeds:
        L += ["## Seeds and what each served", ""] + [f"- seed {s['seed']}: {s['role']}" for s in seeds] + [
            "", "The default mode's parameters (plan.goal_radius, goal_seed_waves, start_group, smooth_sigma) are "
                "the configured ones; `reach tune` re-chooses them on the validation goals by a fixed procedure "
                "(shared/evaluation/tuning.py) and records the choice.", ""]
    if isinstance(cfg, dict):
        L += ["## Configuration", "", "The whole configuration of the run as TOML (`reach --config FILE` loads it):",
              "", "```toml", toml(cfg).rstrip(), "```", ""]
    elif cfg is not None:
        L += [f"- config: {cfg}", ""]
    L += ["## Metrics and the verdict rule", "",
          "- **End-effector distance**: ||g − g̃|| between the target and the hand after the planned commands "
          "ran in the simulator; reported in cm. Success within " + "/".join(f"{t:g}" for t in thresholds)
          + " cm: fraction of test goals within that distance (a reach without a final position fails).",
          "- **Norm jerk** (the paper's (1/f) Σ_t ||a⃛_t||): the 5 joint-angle features min-max normalised to "
          "[0, 1] with the model's normalisation of the commanded joint positions, third finite difference "
          "between consecutive samples with a unit step (no division by dt³), norm over the joints, mean over "
          "the f − 3 points. The *jerk* columns take it on what the arm executed, the commands every task.dt, "
          "for every method alike; the *path jerk* column takes it on the planned joint path, one point per "
          "fired neuron (the paper's \"points along a planned trajectory\", the scale of its 0.015 lnr / "
          "0.02 par), for the learned planners only. Jerk is scored only over reaches that happened. The "
          "physical jerk in rad/s³ is in the further measures.",
          "- **Intervals**: every median in the tables has its 95 % percentile-bootstrap interval in brackets "
          "(1000 resamples of the cell's values, fixed seed). With several babbling seeds a cell pools them and "
          "a second table gives each seed's median and their range.",
          f"- **Trend rule** (fixed, not tuned): over the ordered conditions, the medians are *flat* when a "
          f"Kruskal–Wallis test gives p ≥ {ALPHA} or they spread less than {100 * FLAT_REL:.0f} % of the "
          f"largest; otherwise *decreasing* / *increasing* by the sign of last − first (reported monotonic or "
          f"not). A verdict compares that with the direction the paper reports: agrees or disagrees. Conditions "
          f"without an order (E6's test sets) get no direction: they *differ* (Kruskal–Wallis p < {ALPHA} and a "
          f"spread of at least {100 * FLAT_REL:.0f} %) or are *flat*.",
          "- Methods: " + "; ".join(f"{m}: {METHOD_NOTE[m]}" for m in METHODS) + ".", ""]
    L += ["## Summary of verdicts", ""]
    rows = [[exp, meth, metric, t["expect_text"], t.get("direction") or "–", f"**{t['verdict']}**"]
            for exp, e in summary["experiments"].items() for meth, tr in e["trends"].items()
            for metric, t in tr.items()]
    L += table(["experiment", "method", "metric", "paper", "ours", "verdict"], rows) + [""]
    for exp, e in summary["experiments"].items():
        L += experiment(exp, e, thresholds)
    return "\n".join(L)
