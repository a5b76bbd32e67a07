"""What the entry move (plan.entry = nearest) costs a plan from held-out starts, its two savings
withheld in turn: the whole plan as it is (now: the candidates are the failed wavefront's reached
set, PlanResult.reachable, and entry.ranked orders only the first it needs), with entry.reachable
spreading again for them ("spread again", as before), with every candidate ranked ("whole
ranking", as before), and both ("both before"), in turns per goal.

    .venv/bin/python benchmarks/measure_entry_candidates.py --home HOME [--dataset NAME] [--goals 300]

HOME: a REACH_HOME with a CURRENT model and a held-out-start dataset (default
heldout-s8-n1200-seed3001: the test seed's; timing only, nothing is chosen on it). Each goal's start
joints are its episode's first. A round to warm up, then --rounds measured rounds, the order of the
two ways alternating. Plans are the same either way (the script checks it). Prints and writes
section entry_candidates of docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True)
    ap.add_argument("--dataset", default="heldout-s8-n1200-seed3001")
    ap.add_argument("--goals", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.body import features
    from reach.shared.errors import ReachError
    from reach.shared.planning import entry, goals
    from reach.shared.planning.modes.default import DefaultMode
    from reach.shared.planning.reach_planner import ReachPlanner

    rp = ReachPlanner(store.load_model(a.home, None))
    ds = store.DatasetStore(a.home, a.dataset).load()
    n = min(a.goals, len(ds.goal))
    G = [np.asarray(ds.goal[k], np.float64) for k in range(n)]
    Q = [ds.episode(k)[0, features.Q].astype(np.float64) for k in range(n)]
    conf = config.load().plan
    kept = DefaultMode.enter

    def spread_again(self, planner, result, start, goal, conf, scratch, record):
        return kept(self, planner, dataclasses.replace(result, reachable=None), start, goal, conf, scratch, record)

    rank_first = entry.ranked

    def rank_all(q_start, q_of, q_span, max_rad, first=None):
        return rank_first(q_start, q_of, q_span, max_rad)

    ways = {"now": (kept, rank_first), "spread again": (spread_again, rank_first),
            "whole ranking": (kept, rank_all), "both before": (spread_again, rank_all)}
    t: dict[str, list[float]] = {w: [] for w in ways}
    paths: dict[str, list] = {w: [] for w in ways}
    try:
        for rnd in range(a.rounds + 1):
            for k in range(n):
                for w in (list(ways) if rnd % 2 == 0 else list(ways)[::-1]):
                    DefaultMode.enter, entry.ranked = ways[w]
                    t0 = time.perf_counter()
                    try:
                        r = rp.plan(conf, target=G[k], start_joints=Q[k])
                        got = (r.neurons.tolist(), r.entry_rad)
                    except (ReachError, goals.Unreachable) as e:
                        got = str(e)
                    if rnd:
                        t[w].append(1e3 * (time.perf_counter() - t0))
                    else:
                        paths[w].append(got)
    finally:
        DefaultMode.enter, entry.ranked = kept, rank_first
    if any(paths[w] != paths["now"] for w in ways):
        raise SystemExit("the ways planned differently")
    entered = sum(1 for p in paths["now"] if isinstance(p, tuple) and p[1] is not None)
    v = {w: np.array(x) for w, x in t.items()}
    rows = [[w, f"{np.median(v[w]):.2f}", f"{v[w].mean():.2f}", f"{np.percentile(v[w], 99):.2f}"] for w in ways]
    for r, w in zip(rows, ways):
        r.append(f"{np.median(v['now'] / v[w]):.3f}")
    body = table(["way", "median ms", "mean ms", "p99 ms", "now / way (median per goal)"], rows)
    body += (f"\n\n{entered} of {n} plans entered the map by the direct move; the plans of every way identical.")
    print(body)
    write_section("entry_candidates", body, dict(
        title="entry_candidates (issues 11, 14: the entry move's candidates, without a second spreading or a whole sort)",
        note=(f"whole plans (ReachPlanner.plan, the configured plan section) for the first {n} goals of {a.dataset} "
              f"from their episodes' starts, {a.rounds} rounds, the ways in turns per goal.")))


if __name__ == "__main__":
    main()
