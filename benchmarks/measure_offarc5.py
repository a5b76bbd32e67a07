"""Issue 11's goal "5 cm off the arc after curious babbling": E6's 5 cm off-arc set for a model
from curious babbling and one from the paper's protocol with the same budget, in this process.

For each strategy it runs E6 with the single condition "off-arc goals 5 cm" (the offarc5 set,
goals 5 cm off the arc radially or in height, eval.off_arc5_offsets; test seed babble.test_seed)
through the local backend on REACH_HOME's training sets (babbled there when missing: 2400
eight-start episodes, babble.seed; the curious one resumes from its curious.json), writes each
run's report to OUT/<strategy>/, then the table of the issue's measures to OUT/table.md and
OUT/table.json: per method the median and mean end distance (cm), the share within 2 cm and the
share of plans that reached their goal group, over every test goal (a goal the model has no plan
for counts as a failure: infinitely far for the median, not within 2 cm; the mean is over the
executed ones).

    REACH_HOME=/tmp/curious_home RERUN=off python benchmarks/measure_offarc5.py --out docs/results/E6/offarc5
    python benchmarks/measure_offarc5.py --out docs/results/E6/offarc5 --table-only   # from the runs' results
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import numpy as np

STRATEGIES = ("curious", "paper")
METHODS = ("planner", "corrected", "nn", "lwlr")
CONDITION = "off-arc goals 5 cm"
GOAL_MEDIAN_CM, GOAL_WITHIN, GOAL_SHARE = 1.5, 2.0, 80.0  # the goal: median <= 1.5 cm, >= 80 % within 2 cm


def run(strategy: str, out: Path, test: int, sets: list[str]) -> float:
    """E6's 5 cm condition for one strategy; its wall time in s."""
    from reach.services.common.supervise import home_dir
    from reach.services.evaluator import runner
    from reach.services.evaluator.backends import LocalBackend
    from reach.shared import config
    cfg = config.load(None, [f"babble.strategy={strategy}", *sets])
    t0 = time.monotonic()
    sizes = None if test == 1200 else {"test": test}
    runner.run(LocalBackend(cfg, home_dir(cfg)), cfg, ["E6"], out, False, conditions=[CONDITION], sizes=sizes,
               progress=lambda s, d, n: print(f"{strategy}: {s} {d}/{n}", flush=True))
    return time.monotonic() - t0


def measures(results: Path) -> dict[str, dict]:
    """Per method: goals, median_cm, mean_cm, within_2cm_pct, reached_pct (planner modes), no_plan."""
    rows = [json.loads(line) for line in open(results)]
    n = len({r["test"] for r in rows})
    out = {}
    for m in METHODS:
        d, reached = np.full(n, np.inf), np.zeros(n, bool)
        for r in rows:
            if r["method"] == m and r["distance_m"] is not None:
                d[r["test"]], reached[r["test"]] = 100 * r["distance_m"], bool(r.get("reached"))
        fin = np.isfinite(d)
        out[m] = dict(goals=n, median_cm=round(float(np.median(d)), 4), mean_cm=round(float(d[fin].mean()), 4),
                      within_2cm_pct=round(float(100 * np.mean(d <= GOAL_WITHIN)), 2), no_plan=int((~fin).sum()),
                      reached_pct=round(float(100 * reached.mean()), 2) if m in ("planner", "corrected") else None)
    return out


def table(out: Path, walls: dict[str, float]) -> str:
    res = {s: measures(out / s / "results.jsonl") for s in STRATEGIES}
    lines = ["| babbling | method | median (cm) | mean (cm) | within 2 cm | reached | no plan | goal met |",
             "|---|---|---|---|---|---|---|---|"]
    for s, ms in res.items():
        for m, v in ms.items():
            met = v["median_cm"] <= GOAL_MEDIAN_CM and v["within_2cm_pct"] >= GOAL_SHARE
            rch = "-" if v["reached_pct"] is None else f"{v['reached_pct']:.1f} %"
            lines.append(f"| {s} | {m} | {v['median_cm']:.3g} | {v['mean_cm']:.3g} | {v['within_2cm_pct']:.1f} % | "
                         f"{rch} | {v['no_plan']} | {'yes' if met else 'no'} |")
    text = "\n".join(lines) + "\n"
    (out / "table.md").write_text(text)
    (out / "table.json").write_text(json.dumps(dict(measures=res, wall_s=walls, goal=dict(
        median_cm=GOAL_MEDIAN_CM, within_cm=GOAL_WITHIN, share_pct=GOAL_SHARE)), indent=1))
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="folder for <strategy>/ reports and table.md/json")
    ap.add_argument("--test", type=int, default=1200, help="test goals (E6: 1200)")
    ap.add_argument("--table-only", action="store_true", help="only the table, from OUT/<strategy>/results.jsonl")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="configuration override")
    a = ap.parse_args()
    walls = {}
    if not a.table_only:
        for s in STRATEGIES:
            walls[s] = round(run(s, a.out / s, a.test, a.set), 1)
            print(f"{s}: {walls[s]} s", flush=True)
    print(table(a.out, walls), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
