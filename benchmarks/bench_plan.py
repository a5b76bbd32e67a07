"""Planner benchmark: latency and success of the default and the faithful planner against the
floor of one bare sparse matvec, on synthetic bundle maps (tests/synth_maps.py) and/or on a
learned model.

    .venv/bin/python benchmarks/bench_plan.py                      # synthetic 1e5, 3e5, 1e6
    .venv/bin/python benchmarks/bench_plan.py --sizes 1e6,1e7 --plans 200 --faithful 20
    .venv/bin/python benchmarks/bench_plan.py --model /tmp/rh/home # learned CURRENT model, all test goals
    .venv/bin/python benchmarks/bench_plan.py --model HOME --tests 300 --sizes 1e5,1e6   # both

Not collected by pytest. Over Zenoh: benchmarks/bench_plan_service.py.

Synthetic, per size: the map (N, connected, synapses, the largest summed weight of a row = the
hub's eq. 3 input at beta = 1), the floor (one ``B @ x`` over the whole map, float32), the default
planner's success and latency (median / p99 over the test plans, each plan timed once in each of
--reps passes; "best" takes each plan's fastest pass, which removes most of the noise of a shared
machine), its waves and touched neurons, and the ratio of its latency to (waves x one sparse update
over the touched part), i.e. the overhead of doing the wavefront in Python over the bare
arithmetic; then the faithful planner per scheme and K. Test plans follow the paper's protocol: a
fixed start, the goal = the connected neuron nearest the end of a new (held-out) babbled trajectory.

Learned model (--model HOME, its CURRENT model unless --version): the held-out goals of a test
dataset (--dataset, default the largest packed test dataset) with their babbled start joints, as a
client asks the planner service. Latency of the whole ``ReachPlanner.plan`` in the default mode
(start encode + goal group + spreading + walk + decode), of the ``plan_default`` core alone on the
same start neuron and goal group, a per-section breakdown, the floor, the ratio as above, and the
faithful mode on fewer goals. torch runs on --threads threads (1, as in the planner service).

Both end with one table, the same columns per map.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from synth_maps import held_out_tasks, sized_map  # noqa: E402

from reach.shared.config import PlanConf  # noqa: E402
from reach.shared.planning import GoalImage, PlanGraph, Scratch, StartImage, plan_default, plan_faithful  # noqa: E402
from reach.shared.planning.sparse import submatrix  # noqa: E402
from results import table, write_section  # noqa: E402

# The summary table: one row per map (synthetic size or learned model).
COLUMNS = ("map", "N", "connected", "synapses", "floor", "core med", "core p99", "full med", "full p99",
           "waves", "touched", "ratio", "faithful med")


def best_time(fn, reps: int = 20) -> float:
    """Fastest of reps calls, s."""
    return best_and_last(fn, reps)[0]


def best_and_last(fn, reps: int):
    """(the fastest of reps calls of fn(), s; the last call's result)."""
    t, out = np.inf, None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def ms(x: float) -> str:
    return f"{1e3 * x:7.2f}"


def med_p99(x: np.ndarray) -> str:
    x = np.asarray(x, np.float64)
    return f"median {ms(np.median(x))} p99 {ms(np.percentile(x, 99))}" if x.size else "n/a"


def machine_note() -> str:
    la = os.getloadavg()
    return (f"machine: {os.cpu_count()} CPUs, load average {la[0]:.2f} / {la[1]:.2f} (1 / 5 min) at start; "
            f"figures are wall-clock on a shared machine")


def update_cost(B, T: np.ndarray) -> float:
    """Best time of one sparse update (sub @ x, float32) over the sub-map of the sorted neurons T."""
    sub = submatrix(B, T.astype(np.int64)).astype(np.float32)
    xs = np.ones(T.size, np.float32)
    return best_time(lambda: sub @ xs, 10)


def touched_of(g: PlanGraph, start: StartImage, goal: GoalImage, conf: PlanConf, scratch: Scratch) -> np.ndarray | None:
    """The neurons the default planner's wavefront activates for this plan (sorted), or None when it
    found no path; from plan_default's own recorded trace, so a start group spreads as it does there."""
    r = plan_default(g, start, goal, conf, scratch, record=True)
    T = np.sort(np.concatenate([t[1] for t in r.beta_trace])) if r.beta_trace else np.zeros(0, np.int64)
    return T if r.reason != "no_path" and T.size >= 2 else None


# --------------------------------------------------------------------------------------------
# Synthetic maps
# --------------------------------------------------------------------------------------------


def bench_size(n: int, plans: int, n_faithful: int, Ks: list[int], reps: int, seed: int) -> dict:
    t0 = time.perf_counter()
    m = sized_map(n, seed)
    t_map = time.perf_counter() - t0
    t0 = time.perf_counter()
    g = PlanGraph(m.B)
    t_graph = time.perf_counter() - t0
    scratch = Scratch(g.n)  # reused by every plan, as ReachPlanner's pool does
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
            r = plan_default(g, StartImage.of(int(s)), GoalImage.seeded([q]), conf, scratch)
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
        T = touched_of(g, StartImage.of(int(S[k])), GoalImage.seeded([G[k]]), conf, scratch)
        if T is not None:
            ratios.append(best[k] / (waves[k] * update_cost(m.B, T)))
    if ratios:
        print(f"  ratio latency / (waves x one sparse update over the touched part): median {np.median(ratios):.1f}"
              f" (range {min(ratios):.1f}-{max(ratios):.1f})")
    out = {"map": f"synth {n:.0e}", "N": m.n, "connected": m.connected.size, "synapses": m.B.nnz, "floor": floor,
           "core med": np.median(best), "core p99": np.percentile(best, 99), "waves": np.median(waves),
           "touched": np.median(touched), "ratio": np.median(ratios) if ratios else np.nan}
    # --- faithful
    for scheme in ("explicit", "semi_implicit") if n_faithful > 0 else ():
        for K in Ks:
            c = dataclasses.replace(conf, spread_per_step=K)
            rf = [plan_faithful(g, StartImage.of(int(s)), GoalImage.graded([q]), c, scratch, scheme=scheme)
                  for s, q in zip(S[:n_faithful], G[:n_faithful])]
            rs = Counter(r.reason for r in rf)
            fm = [r.first_move_step for r in rf if r.first_move_step >= 0]
            tt = np.array([r.timing["total"] for r in rf])
            # the literal walker passed its goal (the goal was a successor of a fired neuron)
            passed = sum(1 for r, q in zip(rf, G) if not r.reached and (m.B[r.neurons, q].toarray() > 0).any())
            print(f"faithful {scheme:13s} K={K:<3d} reached {rs['goal']}/{len(rf)} {dict(rs)}; first move step median "
                  f"{np.median(fm) if fm else -1:.0f}; passed the goal in {passed}; touched median {np.median([r.touched for r in rf]):.0f}; "
                  f"latency median {ms(np.median(tt))} p99 {ms(np.percentile(tt, 99))} ms")
            if scheme == "explicit" and K == Ks[0]:
                out["faithful med"] = np.median(tt)
    return out


# --------------------------------------------------------------------------------------------
# A learned model
# --------------------------------------------------------------------------------------------


def pick_test_dataset(home: Path) -> str:
    """The packed test dataset with the most episodes (the newest on a tie)."""
    from reach.services.common import store
    names = store.list_datasets(home, "test")
    if not names:
        raise SystemExit(f"no packed test dataset under {home}/data: pass --dataset")
    return max(names, key=lambda n: (store.DatasetStore(home, n).manifest()["n_episodes"], -names.index(n)))


def load_tests(home: Path, dataset: str | None, n: int) -> tuple[str, np.ndarray, np.ndarray]:
    """(dataset name, goals (n, 3), start joints (n, 5)): the first n held-out goals of a test dataset."""
    from reach.services.common import store
    from reach.shared.babbling import babble
    from reach.shared import config
    name = dataset or pick_test_dataset(home)
    st = store.DatasetStore(home, name)
    ds = st.load()
    n_starts = int(st.params().get("starts", int(ds.start_id.max()) + 1))
    poses = babble.start_poses(config.load(), n_starts)
    k = min(n, len(ds.goal))
    return name, np.asarray(ds.goal[:k], np.float64), poses[np.asarray(ds.start_id[:k], np.int64)]


def bench_model(home: Path, version: str | None, dataset: str | None, n_tests: int, n_faithful: int,
                reps: int, threads: int) -> dict:
    import torch
    torch.set_num_threads(threads)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning import goals
    from reach.shared.planning.reach_planner import ReachPlanner

    t0 = time.perf_counter()
    m = store.load_model(home, version)
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    rp = ReachPlanner(m)
    t_prep = time.perf_counter() - t0
    g = rp.graph
    scratch = Scratch(g.n)
    name, G, Q = load_tests(home, dataset, n_tests)
    conf = config.load().plan
    rows = np.asarray(m.B.sum(1)).ravel()
    nc = len(m.connected)
    print(f"\n== model {m.version} under {home}: N = {m.n_neurons:,} neurons, {nc:,} connected "
          f"({nc / m.n_neurons:.0%}), {m.B.nnz:,} synapses, max summed row weight {rows.max():.0f}; loaded in {t_load:.1f} s, "
          f"ReachPlanner (PlanGraph + k-d trees) {t_prep:.2f} s; torch threads {threads}")
    print(f"test goals: the first {len(G)} of {name}, each with its babbled start's joints")
    x = np.random.default_rng(0).uniform(0, 1, m.n_neurons).astype(np.float32)
    floor = best_time(lambda: m.B @ x)
    print(f"floor: one B @ x over the whole map {ms(floor)} ms (scipy, float32)")

    # Start neuron and goal group once per test (also the input of the core-alone timing).
    for k in range(min(5, len(G))):  # warm-up: torch's first forward, caches
        try:
            rp.plan(conf, target=G[k], start_joints=Q[k])
        except goals.Unreachable:
            pass
    # The start as ReachPlanner.plan makes it in the default mode: a start group (the nearest movers
    # in joint space) where the planner has one, else the connected neuron nearest the encoded state.
    group_start = hasattr(rp, "start_group")
    if group_start:
        k_start = int(conf.start_group * getattr(conf, "start_fallback", 1))
        start_of = lambda q: rp.start_group(q, None, k_start)  # noqa: E731
        start_label = f"start group ({k_start} nearest movers, k-d tree on joints)"
    else:
        start_of = rp.start_neuron
        start_label = "start encode (rest state, torch encoder, k-d tree)"
    t_start, t_goal, starts, groups, ok = [], [], [], [], []
    for k in range(len(G)):
        t0 = time.perf_counter()
        r0 = start_of(Q[k])
        t1 = time.perf_counter()
        try:
            grp = rp.goal_of_target(G[k], conf)
        except goals.Unreachable:
            continue
        t2 = time.perf_counter()
        t_start.append(t1 - t0)
        t_goal.append(t2 - t1)
        starts.append(StartImage.of(r0))
        groups.append(grp)
        ok.append(k)
    ok = np.array(ok, np.int64)
    n = ok.size
    print(f"unreachable (no learned hand within reach_tolerance {conf.reach_tolerance * 100:.0f} cm): {len(G) - n}; "
          f"goal group size median {np.median([gr.neurons.size for gr in groups]):.0f}")

    # Passes: the whole ReachPlanner.plan, then the core alone on the same start and goal group.
    full = np.full((reps, n), np.nan)
    core = np.full((reps, n), np.nan)
    plans, cores = [], []
    for rep in range(reps):
        for j, k in enumerate(ok):
            t0 = time.perf_counter()
            p = rp.plan(conf, target=G[k], start_joints=Q[k])
            full[rep, j] = time.perf_counter() - t0
            r = plan_default(g, starts[j], groups[j], conf, scratch)
            core[rep, j] = r.timing["total"]
            if rep == 0:
                plans.append(p)
                cores.append(r)
    reasons = Counter(r.reason for r in cores)
    waves = np.array([r.waves for r in cores])
    touched = np.array([r.touched for r in cores])
    steps = np.array([r.steps for r in cores])
    end = np.array([np.linalg.norm(m.hand[rp.row(p.neurons[-1:])][0] - G[k]) for p, k in zip(plans, ok)])
    bf, bc = full.min(0), core.min(0)
    print(f"default: reached the goal group {reasons['goal']}/{n} {dict(reasons)}; path end (decoded hand) to target "
          f"median {100 * np.median(end):.2f} cm; steps median {np.median(steps):.0f} max {steps.max()}; "
          f"waves median {np.median(waves):.0f} max {waves.max()}; touched median {np.median(touched):.0f} "
          f"max {touched.max()}")
    print(f"  whole ReachPlanner.plan   all {reps} x {n} runs: {med_p99(full)} ms; best of {reps}: {med_p99(bf)} "
          f"max {ms(bf.max())} ms")
    print(f"  plan_default core alone   all {reps} x {n} runs: {med_p99(core)} ms; best of {reps}: {med_p99(bc)} "
          f"max {ms(bc.max())} ms")
    if reasons["no_path"]:
        print(f"  ({reasons['no_path']} core plans found no path from the goal group: ReachPlanner.plan re-plans those "
              f"with the goal widened to reach_tolerance, so its time includes a second plan)")
    sec = {start_label: np.array(t_start),
           "goal group (k-d tree ball, seeds)": np.array(t_goal),
           "core setup": np.array([r.timing["setup"] for r in cores]),
           "core spreading (wavefront)": np.array([r.timing["spread"] for r in cores]),
           "core walk": np.array([r.timing["walk"] for r in cores]),
           "decode + time law": np.array([p.timing_ms["decode"] for p in plans]) / 1e3}
    print("  sections (first pass, median / p99 ms):")
    for k, v in sec.items():
        print(f"    {k:58s} {ms(np.median(v))} {ms(np.percentile(v, 99))}")
    ratios = []
    for j in range(0, n, max(1, n // 30)):
        T = touched_of(g, starts[j], groups[j], conf, scratch)
        if T is not None:
            ratios.append(bc[j] / (waves[j] * update_cost(g.B, T)))
    if ratios:
        print(f"  ratio core latency / (waves x one sparse update over the touched part): "
              f"median {np.median(ratios):.1f} (range {min(ratios):.1f}-{max(ratios):.1f}, {len(ratios)} plans)")
    out = {"map": f"model {m.version[-6:]}", "N": m.n_neurons, "connected": nc, "synapses": m.B.nnz, "floor": floor,
           "core med": np.median(bc), "core p99": np.percentile(bc, 99), "full med": np.median(bf),
           "full p99": np.percentile(bf, 99), "waves": np.median(waves), "touched": np.median(touched),
           "ratio": np.median(ratios) if ratios else np.nan}
    # Faithful mode (Alg. 2 literally, K = spread_per_step), fewer goals.
    if n_faithful > 0:
        cf = dataclasses.replace(conf, mode="faithful")
        tf, rf = [], []
        for k in ok[:n_faithful]:
            t0 = time.perf_counter()
            p = rp.plan(cf, target=G[k], start_joints=Q[k])
            tf.append(time.perf_counter() - t0)
            rf.append(p.result)
        rs = Counter(r.reason for r in rf)
        tc = np.array([r.timing["total"] for r in rf])
        print(f"faithful explicit K={cf.spread_per_step}: reached {rs['goal']}/{len(rf)} {dict(rs)}; touched median "
              f"{np.median([r.touched for r in rf]):.0f}; whole plan {med_p99(np.array(tf))} ms; core {med_p99(tc)} ms")
        out["faithful med"] = float(np.median(tf))
    return out


SUMMARY = ("ms; core = plan_default, best of --reps per plan; full = ReachPlanner.plan; ratio = core / "
           "(waves x one sparse update over the touched part); faithful = explicit K=1 median: the whole plan on a "
           "model, the core on a synthetic map")


def cell_text(c: str, v) -> str:
    """One cell of the summary table (times in ms)."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "-"
    if c == "map":
        return str(v)
    if c in ("N", "connected", "synapses"):
        return f"{int(v):,}"
    if c in ("waves", "touched"):
        return f"{v:.0f}"
    if c == "ratio":
        return f"{v:.1f}"
    return f"{1e3 * v:.2f}"


def print_table(rows: list[dict]) -> None:
    print(f"\nsummary ({SUMMARY})")
    w = [14, 10, 10, 10, 7, 8, 8, 8, 8, 6, 8, 6, 12]
    print(" ".join(f"{c:>{k}s}" for c, k in zip(COLUMNS, w)))
    for r in rows:
        print(" ".join(f"{cell_text(c, r.get(c)):>{k}s}" for c, k in zip(COLUMNS, w)))


def write_results(rows: list[dict], note: str) -> None:
    """The summary table into docs/benchmarks.md: section plan (synthetic maps), plan_model (a model)."""
    for name, part in (("plan", [r for r in rows if r["map"].startswith("synth")]),
                       ("plan_model", [r for r in rows if not r["map"].startswith("synth")])):
        if part:
            write_section(name, table(COLUMNS, [[cell_text(c, r.get(c)) for c in COLUMNS] for r in part]),
                          dict(note=f"{SUMMARY}. {note}."))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, help="a REACH_HOME: benchmark its CURRENT model on held-out goals")
    ap.add_argument("--version", help="model version under --model (default CURRENT)")
    ap.add_argument("--dataset", help="test dataset under --model (default: the largest packed test dataset)")
    ap.add_argument("--tests", type=int, default=1200, help="held-out goals for the model (the first N)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads for the model (the service uses 1)")
    ap.add_argument("--sizes", default=None,
                    help="comma-separated neuron counts of synthetic maps (default 1e5,3e5,1e6 without --model, "
                         "none with it; 1e7 takes minutes to build)")
    ap.add_argument("--plans", type=int, default=200, help="plans per synthetic size")
    ap.add_argument("--faithful", type=int, default=30, help="plans per faithful variant")
    ap.add_argument("--K", default="1,5", help="spread_per_step values for faithful (synthetic)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    sizes = a.sizes if a.sizes is not None else ("" if a.model else "1e5,3e5,1e6")
    note = machine_note()
    print(note)
    rows = []
    if a.model is not None:
        rows.append(bench_model(a.model, a.version, a.dataset, a.tests, a.faithful, a.reps, a.threads))
    for n in [int(float(s)) for s in sizes.split(",") if s.strip()]:
        rows.append(bench_size(n, a.plans, a.faithful, [int(k) for k in a.K.split(",")], a.reps, a.seed))
    print_table(rows)
    write_results(rows, note)


if __name__ == "__main__":
    main()
