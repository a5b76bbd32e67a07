"""The results prose, generated from report.json so that it cannot drift from the numbers (issue
10, defect 6): a main table (each method's median distance per experiment and condition), then per
experiment the paper's trend, each learned method's computed trends (direction,
monotone or not, the medians, the verdict) and where the planner stands against the learned
baselines; a markdown block between the markers the README includes it with.

    python -m reach.services.evaluator.prose runs/X/report.json             # print the block
    python -m reach.services.evaluator.prose runs/X/report.json --into README.md   # replace it there
    python -m reach.services.evaluator.prose A/report.json B/report.json ...      # several runs, one block

Several runs (each of its own experiments) make one block (``merge``): each experiment's table and
verdicts come from the one run that has it, and the header names each run.

Text only; every number comes from report.json (services/evaluator/report.py).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from reach.services.evaluator.markdown import fmt, med
from reach.shared.evaluation.tables import as_float

BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"
BASELINES = ("nn", "lwlr")  # the learned baselines the planner is held against
METRIC_WORDS = {"distance": "end-effector distance", "jerk": "executed norm jerk",
                "path_jerk": "per-neuron path jerk"}


def _trend_text(t: dict) -> str:
    if t.get("direction") is None:
        return f"{METRIC_WORDS.get(t['metric'], t['metric'])}: no data"
    meds = " → ".join(fmt(m) for m in t["medians"])
    unit = " cm" if t["metric"] == "distance" else ""
    d = t["direction"]
    shape = d if d in ("flat", "non-monotonic") else f"{d}, {'monotone' if t.get('monotonic') else 'not monotone'}"
    return (f"{METRIC_WORDS.get(t['metric'], t['metric'])} {shape} ({meds}{unit}; Kruskal–Wallis p = "
            f"{t['kruskal_p']:.2g}); paper: {t['expect_text']} → **{t['verdict']}**")


def _versus(e: dict, method: str = "planner") -> list[str]:
    """Per condition, ``method``'s median distance against each learned baseline's."""
    cells = {(c["condition"], c["method"]): c for c in e.get("table", [])}
    out = []
    for cond in e.get("conditions", []):
        p = cells.get((cond, method))
        if p is None:
            continue
        pm = as_float(p["distance_cm"]["median"])
        parts = []
        for b in BASELINES:
            c = cells.get((cond, b))
            if c is None:
                continue
            bm = as_float(c["distance_cm"]["median"])
            if not (math.isfinite(pm) and math.isfinite(bm)):
                continue
            if pm > bm:
                how = f"{method} loses by {fmt(pm - bm)} cm" + (f" ({pm / bm:.1f}×)" if bm > 0 else "")
            else:
                how = f"{method} wins by {fmt(bm - pm)} cm" + (f" ({bm / pm:.1f}×)" if pm > 0 else "")
            parts.append(f"{b} {med(c['distance_cm'])} cm: {how}")
        if parts:
            out.append(f"  - {cond}: {method} {med(p['distance_cm'])} cm; " + "; ".join(parts) + ".")
    return out


# the main table's columns, in this order where present; the oracle and rrtconnect use the body's
# kinematic model (upper bounds, not learned), every other method only the babbled data
TABLE_METHODS = ("planner", "weighted", "corrected", "faithful", "faithful-group", "replay", "nn", "lwlr", "oracle",
                 "rrtconnect")
NOT_LEARNED = ("oracle", "rrtconnect")
PLANNERS = ("planner", "weighted", "corrected", "faithful", "faithful-group")  # report a reached share


def main_table(report: dict) -> list[str]:
    """One markdown row per experiment and condition: each method's median distance (cm), the
    planner modes' reached share, and the learned method with the lowest median (the oracle is
    not learned, nor is rrtconnect: they are left out of that column)."""
    exps = report.get("experiments") or {}
    present = {c["method"] for e in exps.values() for c in e.get("table", [])}
    cols = [m for m in TABLE_METHODS if m in present]
    if not cols:
        return []
    L = ["| exp | condition | " + " | ".join(cols) + " | best learned |",
         "|---|---|" + "---|" * len(cols) + "---|"]
    for exp, e in exps.items():
        cells = {(c["condition"], c["method"]): c for c in e.get("table", [])}
        for cond in e.get("conditions", []):
            row, best = [], None
            for m in cols:
                c = cells.get((cond, m))
                if c is None:
                    row.append("–")
                    continue
                v = as_float(c["distance_cm"]["median"])
                text = fmt(v)
                if m in PLANNERS and c.get("reached") is not None and math.isfinite(as_float(c["reached"])):
                    text += f", {100 * as_float(c['reached']):.0f} %"
                row.append(text)
                if m not in NOT_LEARNED and math.isfinite(v) and (best is None or v < best[1]):
                    best = (m, v)
            cell = str(cond).replace("|", "\\|")  # |A'|=3: a bare pipe would split the cell
            L.append(f"| {exp} | {cell} | " + " | ".join(row) + f" | {best[0] if best else '–'} |")
    return L


RUN_KEYS = ("started", "seconds", "backend", "quick", "babble_seeds")


def merge(reports: list[dict]) -> dict:
    """One report of several runs' report.json contents (each a dict with meta.run and experiments),
    the experiments in the given order, each from the one run that has it; meta.runs lists each
    run (its RUN_KEYS and its experiments). ValueError when two runs have one experiment, or when
    the runs' seeds (their roles) or babbling seeds differ: a table must not mix them."""
    if not reports:
        raise ValueError("no report to merge")
    exps: dict[str, Any] = {}
    runs = []
    first = (reports[0].get("meta") or {}).get("run") or {}
    for r in reports:
        run = (r.get("meta") or {}).get("run") or {}
        for key in ("seeds", "babble_seeds"):
            if run.get(key) != first.get(key):
                raise ValueError(f"the reports' {key} differ: {first.get(key)} against {run.get(key)}")
        for name, e in (r.get("experiments") or {}).items():
            if name in exps:
                raise ValueError(f"experiment {name} is in two of the reports")
            exps[name] = e
        runs.append({**{k: run.get(k) for k in RUN_KEYS}, "experiments": list(r.get("experiments") or {})})
    return {"meta": {"run": {"seeds": first.get("seeds")}, "runs": runs}, "experiments": exps}


def _run_text(run: dict) -> str:
    return (f"run started {run.get('started', '?')}, {run.get('seconds', '?')} s, backend {run.get('backend', '?')}"
            f"{', quick sizes' if run.get('quick') else ''}")


def render(report: dict) -> str:
    """The markdown block (markers included) for the report.json content ``report`` (or a merge()
    of several)."""
    meta = report.get("meta") or {}
    run = meta.get("run") or {}
    if meta.get("runs"):
        source = (f"the report.json of {len(meta['runs'])} runs by `python -m reach.services.evaluator.prose` ("
                  + "; ".join(f"{', '.join(r['experiments'])}: {_run_text(r)}" for r in meta["runs"]) + ")")
    else:
        source = f"report.json by `python -m reach.services.evaluator.prose` ({_run_text(run)})"
    L = [BEGIN, "",
         f"*Generated from {source}; do not edit by hand. Medians with 95 % bootstrap "
         f"intervals; verdicts by the report's fixed trend rule.*", ""]
    for s in run.get("seeds") or []:
        L.append(f"- seed {s['seed']}: {s['role']}")
    if run.get("seeds"):
        L.append("")
    table = main_table(report)
    if table:
        L += ["Median end-effector distance (cm) on the test goals, executed in the sim; after a planner mode, "
              "the share of plans that reached their goal group:", ""] + table + [""]
    tally: dict[str, int] = {}
    for exp, e in (report.get("experiments") or {}).items():
        L.append(f"**{exp}: {e.get('title', exp)}.** Paper: {e.get('trend') or '(not given)'}")
        if not e.get("table"):
            L += ["", "No results in this run.", ""]
            continue
        L.append("")
        for meth, tr in (e.get("trends") or {}).items():
            for t in tr.values():
                tally[t["verdict"]] = tally.get(t["verdict"], 0) + 1
            L.append(f"- {meth}: " + "; ".join(_trend_text(t) for t in tr.values()) + ".")
        for method in ("planner", "corrected"):  # corrected: the planner's move and its submovements
            vs = _versus(e, method)
            if vs:
                L += [f"- {method} against the learned baselines (median distance):"] + vs
        L.append("")
    if tally:
        L.append("Verdicts over all experiments: " + ", ".join(f"{v} {k}" for k, v in sorted(tally.items())) + ".")
        L.append("")
    L.append(END)
    return "\n".join(L)


def splice(text: str, block: str) -> str:
    """``text`` with the part between BEGIN and END (markers included) replaced by ``block``;
    ValueError when the markers are missing or out of order."""
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"no {BEGIN} ... {END} block in the text")
    return text[:i] + block + text[j + len(END):]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reach.services.evaluator.prose", description=__doc__.split("\n\n")[0])
    p.add_argument("report", nargs="+", help="report.json of a run (several: one block of their experiments)")
    p.add_argument("--into", help="a markdown file whose results block to replace (else: print the block)")
    args = p.parse_args(argv)
    reports = [json.loads(Path(f).read_text()) for f in args.report]
    try:
        block = render(reports[0] if len(reports) == 1 else merge(reports))
    except ValueError as e:
        p.error(str(e))
    if args.into:
        from reach.services.common.store import atomic_write
        f = Path(args.into)
        mode = f.stat().st_mode & 0o777
        atomic_write(f, splice(f.read_text(), block).encode())  # a README is never left half written
        f.chmod(mode)  # the temporary file's 0600 would otherwise replace the file's own mode
    else:
        print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
