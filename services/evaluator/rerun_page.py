"""docs/measurements/reruns.md: E8 and its tunes run again, on another machine and across babbling
seeds, generated from the records under docs/results/E8/ and docs/measurements/ (every number on
the page comes from them).

Why: the stored E8 run of the decoder's body (docs/results/E8/decoder-body/report.json) and the tunes that chose its settings ran on
an earlier session's machine. The same commit run from a fresh REACH_HOME on the next machine
learned other models (three runs there, at three commits, gave one result): the verdicts per
scene depend on which models the learning happens to give, as a babbling seed does. The page
puts the runs side by side.

    python -m reach.services.evaluator.rerun_page                 # rewrite the page
    python -m reach.services.evaluator.rerun_page --per-seed RUN  # RUN/results.jsonl -> per_seed.json

tests/unit/test_reruns.py checks that the page in the repo is what this writes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Sequence

from reach.shared.evaluation import obstacle_scenes, obstacle_table

ROOT = Path(__file__).resolve().parents[2]
RESULTS, DOCS = ROOT / "docs" / "results" / "E8", ROOT / "docs" / "measurements"
SCENES = tuple(s.name for s in obstacle_scenes.SCENES)  # box, wall, pillar, shelf, gap
PLANNERS = ("planner-arm", "planner")  # the order of the page's rows
GOALS = obstacle_table.GOALS  # the goals on the pairs RRTConnect solved without contact

# (label, the run's folder under docs/results/E8, what it is)
RUNS: tuple[tuple[str, str, str], ...] = (
    ("stored", "decoder-body", "the stored E8 run of the decoder's body: an earlier session's machine, 2026-12-21 "
                               "07:56 UTC, commit 4199be5 (docs/results/E8/decoder-body/)"),
    ("here", "rerun-here", "the same settings and code (main at 5e10118; commit 4199be5 gave the same reaches) "
                           "from a fresh REACH_HOME on this machine"),
    ("seeds", "seeds", "as `here`, babbling seeds 1, 2 and 3 (`--seeds 1,2,3`; the settings were chosen on "
                       "seed 1's models; the run's report failed to write, a bug fixed since, so its folder holds "
                       "per_seed.json, made from its results.jsonl)"),
    ("smooth_check", "smooth-check", "as `here` with plan.smooth_check (the default since; shared/planning/"
                                     "clear_smoothing.py)"),
    ("smooth_check seeds", "smooth-check-seeds", "as `smooth_check`, babbling seeds 1, 2 and 3 (its seed 1 is "
                                                 "`smooth_check` learned again)"),
    ("forward seeds", "forward-seeds", "as `smooth_check seeds` with planner-arm on the body of a learned forward "
                                       "model (ae.body_model, plan.body_source = forward; shared/learning/"
                                       "forward_model.py) and the ladders tune-arm-forward-pooled.json chose with "
                                       "it (0.01 -> 0 m, [0.35]); planner unchanged"),
    ("palm seeds", "palm-seeds", "as `forward seeds` with planner-arm's palm as two layers of spheres (plan.palm_grid 7, "
                                 "plan.palm_layers 2) and what tune-arm-palm-pooled.json chose with them: the scene's "
                                 "margin alone, no clearance ladder, no error ladder; planner unchanged"),
)


def per_seed(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """{seed: obstacle_table.ratio_table rows} of an E8 run's result rows (its results.jsonl),
    one table per babbling seed."""
    from reach.shared.evaluation.obstacle_table import RATIO_COLUMNS, ratio_table
    rows = [r for r in results if r.get("experiment") == "E8"]
    seeds = sorted({int(r.get("babble_seed", 0)) for r in rows})
    return dict(columns=RATIO_COLUMNS, seeds={str(s): ratio_table([r for r in rows if int(r.get("babble_seed", 0)) == s],
                                                                  SCENES, PLANNERS) for s in seeds})


def ratio_rows(report: dict[str, Any]) -> list[list]:
    """The rows of an E8 report's table of the issue's goals (obstacle_table.RATIO_COLUMNS), its
    first such table (a report of several seeds has one per seed)."""
    from reach.shared.evaluation.obstacle_table import RATIO_COLUMNS
    return next(t["rows"] for t in report["experiments"]["E8"]["tables"] if t["columns"] == RATIO_COLUMNS)


def load_runs() -> list[tuple[str, str, dict[tuple[str, str], list]]]:
    """[(label (with the seed), what it is, {(scene, planner): ratio row})] for every stored run."""
    out = []
    for label, folder, what in RUNS:
        d = RESULTS / folder
        if (d / "per_seed.json").exists():
            ps = json.loads((d / "per_seed.json").read_text())
            for seed, rows in ps["seeds"].items():
                out.append((f"{label}, seed {seed}", what, {(r[0], r[1]): r for r in rows}))
        elif (d / "report.json").exists():
            rows = ratio_rows(json.loads((d / "report.json").read_text()))
            seed = "1"  # E8's default babbling seed (babble.seed)
            out.append((f"{label}, seed {seed}", what, {(r[0], r[1]): r for r in rows}))
    return out


def _cell(r: list) -> str:
    c, re_, d = (r[5], r[6], r[7])
    return " / ".join("-" if v is None else f"{float(v):.3g}" for v in (c, re_, d))


def met(r: list) -> bool:
    """Whether a ratio row meets the issue's goals."""
    return (r[5] is not None and float(r[5]) <= GOALS["collided"] and r[6] is not None
            and float(r[6]) >= GOALS["reached"] and r[7] is not None and float(r[7]) <= GOALS["end_cm"])


def goal_table(runs: list, planner: str) -> str:
    """Markdown: a row per run, a column per scene (collided % / reached % / end distance cm, * met),
    and the scenes whose goals are met."""
    head = ["run"] + list(SCENES) + ["goals met"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, _, rows in runs:
        cells = [(_cell(rows[(s, planner)]) + (" *" if met(rows[(s, planner)]) else "")) for s in SCENES]
        n = sum(met(rows[(s, planner)]) for s in SCENES)
        lines.append("| " + " | ".join([label, *cells, str(n)]) + " |")
    return "\n".join(lines)


def _tune_summary(rec: dict[str, Any]) -> list[str]:
    """[method, the clearance ladder chosen, the error ladder chosen, its validation success %, collided %]."""
    lad, err = rec["ladder"], rec["error_ladder"]
    t = next(x for x in err["trials"] if x["error_ladder"] == err["choice"])
    return [rec["setup"]["method"], " -> ".join(f"{c:g}" for c in lad["choice"]) + " m",
            "[" + ", ".join(f"{k:g}" for k in err["choice"]) + "]", f"{100 * t['success']:.1f}",
            f"{100 * t['collided']:.1f}",
            f"{len(rec['setup']['models'])} models, one per seed" if "models" in rec["setup"] else rec["setup"]["model"]]


def tune_table() -> str:
    head = ["record", "planner", "clearance ladder", "error ladder", "validation success %", "collided %", "model"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, where in (("arm-error", "stored"), ("arm-rerun", "here"), ("arm-rerun-seed2", "here, babbling seed 2"),
                        ("arm-rerun-seed3", "here, babbling seed 3"), ("arm-pooled", "here, seeds 1-3 pooled"),
                        ("arm-forward-pooled", "here, seeds 1-3 pooled, the forward body"),
                        ("arm-palm-pooled", "here, seeds 1-3 pooled, the forward body, two palm layers"),
                        ("hand-error", "stored"), ("hand-rerun", "here"), ("hand-pooled", "here, seeds 1-3 pooled")):
        rec = json.loads((DOCS / f"tune-{name}.json").read_text())
        lines.append("| " + " | ".join([f"tune-{name}.json ({where})", *_tune_summary(rec)]) + " |")
    return "\n".join(lines)


def page(runs: list | None = None) -> str:
    runs = load_runs() if runs is None else runs
    machine = json.loads((RESULTS / "rerun-here" / "machine.json").read_text())
    what = dict.fromkeys(w for _, w, _ in runs)
    parts = [
        "# E8 run again: on another machine, across babbling seeds",
        "",
        "Generated by `python -m reach.services.evaluator.rerun_page` from the runs under docs/results/E8/ "
        "and the tune records here; tests/unit/test_reruns.py checks it.",
        "",
        "The stored E8 run and the tunes that chose its settings (plan.clearance_ladder, plan.error_ladder) ran "
        "on an earlier session's machine, whose CPU and package versions were not recorded. From a fresh "
        "REACH_HOME on this machine the same commit babbled the same episodes (the obstacle-blind methods, "
        "replay included, give the same figures to the last digit) but learned other models: the "
        "learned planners' reaches differ (RRTConnect's too, slightly: its path length over the wall). Two "
        "runs here, at the stored run's own commit 4199be5 (docs/results/E8/rerun-here/at-4199be5/) and at "
        "5e10118 (rerun-here), gave the same report tables but for plan times, and so did seed 1 of the seeds "
        "run, learned again: the learning is deterministic on one machine; across machines it is not. The "
        "likely cause, not shown: the autoencoder's float arithmetic depends on the CPU's kernels and the "
        "libraries' versions, and 12,000 updates carry a difference in the last bit into other weights.",
        "",
        "This machine: " + ", ".join(f"{k} {v}" for k, v in machine.items()) + ".",
        "",
        "Test goals (seed 3001), E8's 200 pairs per scene, on the pairs RRTConnect solved without contact; "
        f"a cell is collided % / reached % / median end distance (cm), * where the issue's goals hold "
        f"(collided <= {GOALS['collided']:g} %, reached >= {GOALS['reached']:g} %, end <= {GOALS['end_cm']:g} cm).",
        "",
        "Runs:",
        *[f"- {w}" for w in what],
        "",
        "## planner-arm (the map knows elbow, wrist and hand; the template body)",
        "",
        goal_table(runs, "planner-arm"),
        "",
        "## planner (the paper's layout: the map knows the hand)",
        "",
        goal_table(runs, "planner"),
        "",
        "## The tunes, on validation goals (seed 1001), stored and run again here",
        "",
        "`reach tune --obstacles [--arm]` from a fresh REACH_HOME on this machine at main 5e10118 (the tune's "
        "procedure as when the stored records were made on the earlier machine; the records are trimmed of "
        "their list of every reach), and planner-arm's again on the models of babbling seeds 2 and 3 "
        "(`reach --set babble.seed=N tune --obstacles --arm`, at e78d121, so with plan.smooth_check on; the same "
        "validation goals), and both pooled over the three seeds' models (`reach tune --obstacles [--arm] --seeds "
        "1,2,3`, at 73833eb: every stage's reaches of the three models pooled before its choice). E8 keeps the "
        "stored choices: the runs above use them, but for `forward seeds`, whose planner-arm runs the choice "
        "of the pooled tune with the forward body (`tune-arm-forward-pooled.json`: planner-arm's fixed settings "
        "with ae.body_model and plan.body_source = forward, at the commit that added them), and `palm seeds`, "
        "whose planner-arm runs the choice of the pooled tune with two palm layers too "
        "(`tune-arm-palm-pooled.json`; docs/measurements/forward_model.md).",
        "",
        tune_table(),
        "",
    ]
    return "\n".join(parts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-seed", type=Path, help="an E8 run folder: write its per_seed.json beside its report")
    a = ap.parse_args()
    if a.per_seed:
        rows = [json.loads(line) for line in (a.per_seed / "results.jsonl").read_text().splitlines() if line.strip()]
        (a.per_seed / "per_seed.json").write_text(json.dumps(per_seed(rows), indent=1))
        return
    (DOCS / "reruns.md").write_text(page())


if __name__ == "__main__":
    main()
