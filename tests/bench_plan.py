"""Planner benchmark on synthetic bundle maps (tests/synth_maps.py): latency and success of the
default and the faithful planner, against the floor of one bare sparse matvec.

    .venv/bin/python tests/bench_plan.py                      # 1e5, 3e5, 1e6
    .venv/bin/python tests/bench_plan.py --sizes 1e6,1e7 --plans 200 --faithful 20

Not collected by pytest. Per size it prints: the map (N, connected, synapses, the largest summed
weight of a row = the hub's eq. 3 input at beta = 1), the floor (one ``B @ x`` over the whole
map, float32), the default planner's success and latency (median / p99 over the test plans, each
plan timed once in each of --reps passes; "best" takes each plan's fastest pass, which removes
most of the noise of a shared machine), its waves and touched neurons, and the ratio of its
latency to (waves x one sparse update over the touched part), i.e. the overhead of doing the
wavefront in Python over the bare arithmetic; then the faithful planner per scheme and K.

Test plans follow the paper's protocol: a fixed start, the goal = the connected neuron nearest
the end of a new (held-out) babbled trajectory.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synth_maps import held_out_tasks, sized_map  # noqa: E402

from shared.config import PlanConf  # noqa: E402
from shared.planning import PlanGraph, Wavefront, _submatrix, plan_default, plan_faithful  # noqa: E402


def best_time(fn, reps: int = 20) -> float:
    """Fastest of reps calls, s."""
    t = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def ms(x: float) -> str:
    return f"{1e3 * x:7.2f}"


def bench_size(n: int, plans: int, n_faithful: int, Ks: list[int], reps: int, seed: int) -> dict:
    t0 = time.perf_counter()
    m = sized_map(n, seed)
    t_map = time.perf_counter() - t0
    t0 = time.perf_counter()
    g = PlanGraph(m.B)
    t_graph = time.perf_counter() - t0
    rows = np.asarray(m.B.sum(1)).ravel()
    print(f"\n== N = {m.n:,} neurons, {m.connected.size:,} connected ({m.connected.size / m.n:.0%}), "
          f"{m.B.nnz:,} synapses ({m.B.nnz / m.n:.2f} per neuron), max summed row weight {rows.max():.0f} "
          f"(> 2 / eta_B = 20 in {(rows > 20).sum()} rows); built in {t_map:.1f} s, PlanGraph {ms(t_graph)} ms")
    x = np.random.default_rng(0).uniform(0, 1, m.n).astype(np.float32)
    floor = best_time(lambda: m.B @ x)
    print(f"floor: one B @ x over the whole map {ms(floor)} ms")
    S, G = held_out_tasks(m, plans, seed + 1000)
    conf = PlanConf()
    # --- default
    times = np.full((reps, plans), np.nan)
    res = []
    for rep in range(reps):
        for k, (s, q) in enumerate(zip(S, G)):
            r = plan_default(g, int(s), (np.array([q]), np.array([0])), conf)
            times[rep, k] = r.timing["total"]
            if rep == 0:
                res.append(r)
    reasons = Counter(r.reason for r in res)
    waves = np.array([r.waves for r in res])
    touched = np.array([r.touched for r in res])
    best = times.min(0)
    spread = np.array([r.timing["spread"] for r in res])
    walk = np.array([r.timing["walk"] for r in res])
    steps = np.array([r.steps for r in res if r.reached])
    print(f"default: reached {reasons['goal']}/{plans} {dict(reasons)}; steps median "
          f"{np.median(steps) if steps.size else 0:.0f} max {steps.max() if steps.size else 0} "
          f"(> 80: {np.mean(steps > 80) if steps.size else 0:.0%} of the reached); waves median {np.median(waves):.0f} "
          f"max {waves.max()}; touched median {np.median(touched):.0f} max {touched.max()}")
    print(f"  latency all runs: median {ms(np.median(times))} p99 {ms(np.percentile(times, 99))} ms;"
          f" best of {reps}: median {ms(np.median(best))} p99 {ms(np.percentile(best, 99))} max {ms(best.max())} ms"
          f" (spread {ms(np.median(spread))}, walk {ms(np.median(walk))})")
    # ratio to waves x one sparse update over the touched part, on a subsample
    ratios = []
    for k in range(0, plans, max(1, plans // 20)):
        wf = Wavefront(g, np.array([G[k]]), np.array([0]), conf.max_waves, g._wave)
        st = wf.run_until(int(S[k]))
        T = np.sort(np.concatenate(wf.touched)) if wf.touched else np.zeros(0, np.int64)
        wf.reset()
        if st != "reached" or T.size < 2:
            continue
        sub = _submatrix(m.B, T.astype(np.int64)).astype(np.float32)
        xs = np.ones(T.size, np.float32)
        t_upd = best_time(lambda: sub @ xs, 10)
        ratios.append(best[k] / (waves[k] * t_upd))
    if ratios:
        print(f"  ratio latency / (waves x one sparse update over the touched part): median {np.median(ratios):.1f}"
              f" (range {min(ratios):.1f}-{max(ratios):.1f})")
    out = dict(n=m.n, default_med=np.median(best), default_p99=np.percentile(best, 99), floor=floor)
    # --- faithful
    for scheme in ("explicit", "semi_implicit") if n_faithful > 0 else ():
        for K in Ks:
            c = dataclasses.replace(conf, spread_per_step=K)
            rf = [plan_faithful(g, int(s), (np.array([q]), np.array([1.0])), [q], c, scheme=scheme)
                  for s, q in zip(S[:n_faithful], G[:n_faithful])]
            rs = Counter(r.reason for r in rf)
            fm = [r.first_move_step for r in rf if r.first_move_step >= 0]
            tt = np.array([r.timing["total"] for r in rf])
            # DESIGN 7 (d): the walker passed its goal (the goal was a successor of a fired neuron)
            passed = sum(1 for r, q in zip(rf, G) if not r.reached and (m.B[r.neurons, q].toarray() > 0).any())
            print(f"faithful {scheme:13s} K={K:<3d} reached {rs['goal']}/{len(rf)} {dict(rs)}; first move step median "
                  f"{np.median(fm) if fm else -1:.0f}; passed the goal in {passed}; touched median {np.median([r.touched for r in rf]):.0f}; "
                  f"latency median {ms(np.median(tt))} p99 {ms(np.percentile(tt, 99))} ms")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1e5,3e5,1e6", help="comma-separated neuron counts")
    ap.add_argument("--plans", type=int, default=200)
    ap.add_argument("--faithful", type=int, default=30, help="plans per faithful variant")
    ap.add_argument("--K", default="1,5", help="spread_per_step values for faithful")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    for n in [int(float(s)) for s in a.sizes.split(",")]:
        bench_size(n, a.plans, a.faithful, [int(k) for k in a.K.split(",")], a.reps, a.seed)


if __name__ == "__main__":
    main()
