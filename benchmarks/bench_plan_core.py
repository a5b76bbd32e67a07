"""Issue 14's planning figures, each beside its baseline from the same run, into docs/benchmarks.md
(section plan_core).

    .venv/bin/python benchmarks/bench_plan_core.py --model /tmp/rh/home          # learned model
    .venv/bin/python benchmarks/bench_plan_core.py --sizes 1e5,1e6               # synthetic maps
    .venv/bin/python benchmarks/bench_plan_core.py --model HOME --sizes 1e5,1e6,1e7

Per map (a learned model's held-out goals with their babbled starts, or a synthetic bundle map's
held-out tasks, tests/synth_maps.py):

- core: plan_default (spreading + walk) on the start image and goal image ReachPlanner makes,
  best of --reps per plan, median and p99 over the plans;
- floor: a compiled breadth-first search over the same part of the map, from scipy.sparse.csgraph:
  ``dijkstra(B.T, indices=goal neurons, unweighted=True, min_only=True, limit=the start's wave)``,
  i.e. hop distances from the goal group backwards, stopped at the hop count the wavefront needed
  to reach the start (best of --reps, median); ratio = core / floor, per plan, median;
- whole: ReachPlanner.plan (start and goal images, spreading, walk, decode, time law) on a model;
- faithful: plan_faithful on --faithful plans (the whole plan on a model, the core on a synthetic map);
- memory: the prepared map (B, B.T) and one Scratch, in bytes of their arrays, and the process's
  resident memory after the map's plans;
- concurrency, per map: --threads threads plan the same list of goals
  at once on one planner (each plan takes its own Scratch from the pool) against one thread;
  throughput ratio, and whether every answer equals the serial one.

Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import threading
import time
from pathlib import Path

import numpy as np
from scipy.sparse import csgraph

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_plan import load_tests, machine_note  # noqa: E402
from results import table, write_section  # noqa: E402

from reach.shared.config import PlanConf  # noqa: E402
from reach.shared.planning import (GoalImage, PlanGraph, Scratch, ScratchPool, StartImage, Wavefront,  # noqa: E402
                                   plan_default, plan_faithful, plan_weighted)

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "plan_scaling.png"
COLUMNS = ("map", "N", "synapses", "plans", "touched", "waves", "core med", "core p99", "floor med", "ratio",
           "whole med", "whole p99", "weighted med", "weighted p99", "faithful med", "graph+scratch MiB", "RSS GiB")


def best(fn, reps: int) -> float:
    """Fastest of reps calls of fn(), s."""
    t = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def planner_bytes(g: PlanGraph) -> int:
    """Bytes of the prepared map (B and B.T, the compact map's own index arrays, nodes and local)
    and one Scratch (wave, queue int32; fired bool, on the whole map and on the compact one)."""
    arrays = [g.B.data, g.B.indices, g.B.indptr, g.P.data, g.P.indices, g.P.indptr, g.cB.indices, g.cB.indptr,
              g.cP.indices, g.cP.indptr, g.nodes, g.local]
    # cB.data, cP.data are B's, P's in index order; in locality order they are copies
    arrays += [c.data for c, w in ((g.cB, g.B), (g.cP, g.P)) if not np.shares_memory(c.data, w.data)]
    return sum(a.nbytes for a in arrays) + 9 * (g.n + g.nc)


def rss_bytes() -> int:
    """This process's resident memory now (Linux /proc/self/statm)."""
    import os
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def floor_search(P64, goal: GoalImage, hops: int):
    """The floor: csgraph's compiled BFS from the goal group backwards (P64: B.T as float64 CSR,
    csgraph's own dtype, so that no call converts it), limited to ``hops``; returns its (N,) hop
    distances."""
    return csgraph.dijkstra(P64, directed=True, indices=goal.neurons, unweighted=True, min_only=True,
                            limit=float(hops))


def scanned_synapses(g: PlanGraph, s: StartImage, gl: GoalImage, conf: PlanConf, scratch: Scratch,
                     indeg: np.ndarray) -> int:
    """The synapses plan_default's spreading scans for this plan (the in-degrees of the neurons it
    activates, on a wavefront run as plan_default runs it)."""
    wf = Wavefront(g, gl.neurons, gl.seed_waves, conf.max_waves, scratch, blocked=gl.inhibited)
    try:
        wf.run_until_any(s.neurons[:max(1, int(conf.start_group))])
        return int(indeg[wf.active].sum())
    finally:
        wf.reset()


def plot_scaling(rows: list[dict], path: Path) -> None:
    """Core latency against scanned synapses, per plan, log-log, one colour per map."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for r in rows:
        x, y = r["points"]
        ax.loglog(np.maximum(x, 1), 1e3 * np.asarray(y), ".", ms=3, alpha=0.6, label=f"{r['map']} (N = {r['N']:.1e})")
    ax.set_xlabel("synapses the spreading scanned (one plan)")
    ax.set_ylabel("core: spreading + walk (ms)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"figure: {path}")


MAPS = ("locality", "index", "whole")


def baselines(g: PlanGraph) -> dict[str, PlanGraph]:
    """The default graph g and the baselines of the same run, by name (MAPS): the compact map in
    index order (PlanGraph(B, locality=False), the default before the locality order) and the
    whole map (PlanGraph(B, compact=False), the planners before the compact map)."""
    return {"locality": g, "index": PlanGraph(g.B, locality=False), "whole": PlanGraph(g.B, compact=False)}


def turns(graphs: dict, k: int) -> list[str]:
    """The maps' names in the order plan k runs on them (which goes first rotates per plan)."""
    names = list(graphs)
    return names[k % len(names):] + names[:k % len(names)]


def core_rows(g: PlanGraph, work: list[tuple[StartImage, GoalImage]], conf: PlanConf, reps: int) -> dict:
    """Core vs floor over the plans ``work`` (start image, goal image), and the default map (the
    compact map in locality order) vs the baselines of the same run (baselines()): best of
    ``reps`` per plan, the maps in turns (turns()), then each plan once in order on each map (a
    planner serving a stream of different goals: the cache holds the previous plan's part of the
    map, not this one's). The floor runs last, since its (N,) arrays flush the cache."""
    scratch = Scratch(g.n)
    graphs = baselines(g)
    P64 = g.P.astype(np.float64)
    indeg = np.diff(g.P.indptr)
    t_best = {name: [] for name in graphs}
    touched, waves, results, syn = [], [], [], []
    for k, (s, gl) in enumerate(work):
        for name in turns(graphs, k):
            gr = graphs[name]
            plan_default(gr, s, gl, conf, scratch)
            t_best[name].append(best(lambda: plan_default(gr, s, gl, conf, scratch), reps))
        r = plan_default(g, s, gl, conf, scratch)
        results.append(r)
        syn.append(scanned_synapses(g, s, gl, conf, scratch, indeg))
        touched.append(r.touched)
        waves.append(r.waves)
    once = {name: np.array([best(lambda: plan_default(gr, s, gl, conf, scratch), 1) for s, gl in work])
            for name, gr in graphs.items()}
    del graphs
    t_best = {name: np.array(v) for name, v in t_best.items()}
    core = t_best["locality"]
    floor, ratio = [], []
    for (s, gl), r, c in zip(work, results, core):
        if r.reason == "goal":
            f = best(lambda: floor_search(P64, gl, r.waves - 1), reps)
            floor.append(f)
            ratio.append(c / f)
    reached = sum(r.reason == "goal" for r in results)
    print(f"  core (spreading + walk), best of {reps}: median {1e3 * np.median(core):.3f} ms, p99 "
          f"{1e3 * np.percentile(core, 99):.3f} ms; reached {reached}/{len(work)}; touched median "
          f"{np.median(touched):.0f}, waves median {np.median(waves):.0f}")
    print("  baselines, best of {}: ".format(reps) + ", ".join(
        f"{name} {1e3 * np.median(t_best[name]):.3f} ms (locality / {name} per plan: median "
        f"{np.median(core / t_best[name]):.2f})" for name in MAPS[1:]) + "; each plan once: " + ", ".join(
        f"{name} {1e3 * np.median(once[name]):.3f} ms" for name in MAPS))
    print(f"  floor (csgraph BFS from the goal group, limit = the start's wave), best of {reps}: median "
          f"{1e3 * np.median(floor):.3f} ms; ratio core / floor per plan: median {np.median(ratio):.2f} "
          f"(p90 {np.percentile(ratio, 90):.2f})")
    return {"N": g.n, "synapses": g.B.nnz, "plans": len(work), "touched": np.median(touched), "points": (syn, core),
            "waves": np.median(waves), "core med": np.median(core), "core p99": np.percentile(core, 99),
            "floor med": np.median(floor), "ratio": np.median(ratio),
            "compact": {"best": {name: np.median(v) for name, v in t_best.items()},
                        "once": {name: np.median(v) for name, v in once.items()},
                        "ratio index": np.median(core / t_best["index"]),
                        "ratio whole": np.median(core / t_best["whole"]),
                        "once ratio index": np.median(once["locality"] / once["index"])}}


def concurrency(plan_one, n_items: int, threads: int) -> tuple[float, bool]:
    """(throughput with ``threads`` threads / with one, all answers equal the serial ones).
    plan_one(k) plans item k and returns a comparable answer."""
    serial = [plan_one(k) for k in range(n_items)]  # also the warm-up
    t0 = time.perf_counter()
    again = [plan_one(k) for k in range(n_items)]
    t1 = time.perf_counter() - t0
    out: list[list] = [[] for _ in range(threads)]
    barrier = threading.Barrier(threads)

    def worker(i: int) -> None:
        barrier.wait()
        out[i] = [plan_one(k) for k in range(n_items)]  # every thread plans every item

    ts = [threading.Thread(target=worker, args=(i,)) for i in range(threads)]
    t0, c0 = time.perf_counter(), time.process_time()
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    tn, cores = time.perf_counter() - t0, (time.process_time() - c0) / (time.perf_counter() - t0)
    same = again == serial and all(o == serial for o in out)
    ratio = (threads * n_items / tn) / (n_items / t1)
    # cores: this process's CPU time / wall time while the threads ran, i.e. how many cores it got
    # (on a shared machine other jobs may hold the second core)
    print(f"  concurrency: 1 thread {n_items / t1:.0f} plans/s, {threads} threads {threads * n_items / tn:.0f} plans/s "
          f"(ratio {ratio:.2f}, the process got {cores:.2f} cores); answers identical to serial: {same}")
    return ratio, same, cores


def bench_model(home: Path, n_tests: int, n_faithful: int, reps: int, threads: int) -> tuple[dict, tuple]:
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning.reach_planner import ReachPlanner

    m = store.load_model(home, None)
    rp = ReachPlanner(m)
    name, G, Q = load_tests(home, None, n_tests)
    conf = config.load().plan
    print(f"\n== model {m.version}: N = {m.n_neurons:,}, {m.B.nnz:,} synapses; the first {len(G)} goals of {name}")
    k_start = int(conf.start_group * conf.start_fallback)
    work = [(StartImage.of(rp.start_group(q, None, k_start)), rp.goal_of_target(t, conf)) for t, q in zip(G, Q)]
    for k in range(min(10, len(G))):  # warm-up: torch, caches, the compiled kernels
        rp.plan(conf, target=G[k], start_joints=Q[k])
    row = core_rows(rp.graph, work, conf, reps)
    # the whole plan on the compact map and (the baselines) on it in index order and on the whole map,
    # in turns per goal
    graphs = baselines(rp.graph)
    t_all = {name: [] for name in graphs}
    for k, (t, q) in enumerate(zip(G, Q)):
        for name in turns(graphs, k):
            rp.graph = graphs[name]
            t_all[name].append(best(lambda: rp.plan(conf, target=t, start_joints=q), reps))
    rp.graph = graphs["locality"]
    del graphs
    whole = np.array(t_all["locality"])
    print(f"  whole ReachPlanner.plan, best of {reps}: median {1e3 * np.median(whole):.3f} ms, p99 "
          f"{1e3 * np.percentile(whole, 99):.3f} ms; baselines: " + ", ".join(
              f"{name} {1e3 * np.median(v):.3f} ms (p99 {1e3 * np.percentile(v, 99):.3f})" for name, v in t_all.items()
              if name != "locality"))
    row["whole baselines"] = {name: np.median(v) for name, v in t_all.items()}
    cw = dataclasses.replace(conf, mode="weighted")  # issue 11's spreading must meet the same budget
    tw = np.array([best(lambda: rp.plan(cw, target=t, start_joints=q), reps) for t, q in zip(G, Q)])
    print(f"  weighted, whole plan, best of {reps}: median {1e3 * np.median(tw):.3f} ms, p99 "
          f"{1e3 * np.percentile(tw, 99):.3f} ms ({np.median(tw) / np.median(whole):.2f}x default)")
    row.update({"weighted med": np.median(tw), "weighted p99": np.percentile(tw, 99)})
    cf = dataclasses.replace(conf, mode="faithful")
    tf = np.array([best(lambda: rp.plan(cf, target=t, start_joints=q), 1) for t, q in zip(G[:n_faithful], Q[:n_faithful])])
    print(f"  faithful, whole plan ({tf.size} goals, once each): median {1e3 * np.median(tf):.2f} ms")
    row.update({"map": f"model {m.version[-6:]}", "whole med": np.median(whole), "whole p99": np.percentile(whole, 99),
                "faithful med": np.median(tf), "graph+scratch MiB": planner_bytes(rp.graph), "RSS GiB": rss_bytes()})
    print(f"  memory: graph + one scratch {planner_bytes(rp.graph) / 2**20:.0f} MiB; process resident "
          f"{rss_bytes() / 2**30:.2f} GiB (model, k-d trees, torch included)")

    def one(k: int):
        p = rp.plan(conf, target=G[k], start_joints=Q[k])
        return p.neurons.tolist(), p.reason, p.commands.tobytes()

    return row, concurrency(one, min(len(G), 100), threads)


def bench_size(n: int, n_plans: int, n_faithful: int, reps: int, threads: int, seed: int) -> tuple[dict, tuple]:
    from synth_maps import held_out_tasks, sized_map
    t0 = time.perf_counter()
    m = sized_map(n, seed)
    g = PlanGraph(m.B)
    print(f"\n== synthetic {n:.0e}: N = {m.n:,}, {m.B.nnz:,} synapses; built in {time.perf_counter() - t0:.1f} s")
    S, G = held_out_tasks(m, n_plans, seed + 1000)
    conf = PlanConf()
    work = [(StartImage.of(int(s)), GoalImage.seeded([int(q)])) for s, q in zip(S, G)]
    row = core_rows(g, work, conf, reps)
    scratch = Scratch(g.n)
    tw = np.array([best(lambda: plan_weighted(g, s, q, conf, scratch), reps) for s, q in work])
    print(f"  weighted core, best of {reps}: median {1e3 * np.median(tw):.3f} ms, p99 {1e3 * np.percentile(tw, 99):.3f} ms "
          f"({np.median(tw) / row['core med']:.2f}x the wavefront's)")
    row.update({"weighted med": np.median(tw), "weighted p99": np.percentile(tw, 99)})
    tf = np.array([plan_faithful(g, StartImage.of(int(s)), GoalImage.graded([int(q)]), conf, scratch).timing["total"]
                   for s, q in zip(S[:n_faithful], G[:n_faithful])])
    if tf.size:
        print(f"  faithful core ({tf.size} plans): median {1e3 * np.median(tf):.2f} ms")
    row.update({"map": f"synth {n:.0e}", "faithful med": np.median(tf) if tf.size else np.nan,
                "graph+scratch MiB": planner_bytes(g), "RSS GiB": rss_bytes()})
    print(f"  memory: graph + one scratch {planner_bytes(g) / 2**20:.0f} MiB; process resident "
          f"{rss_bytes() / 2**30:.2f} GiB (the map's builder and the earlier maps' leftovers included)")
    pool = ScratchPool(g.n)

    def one(k: int):
        with pool.take() as s:
            r = plan_default(g, work[k][0], work[k][1], conf, s)
        return r.neurons.tolist(), r.reason, r.waves, r.touched

    return row, concurrency(one, len(work), threads)


def cell(c: str, v) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "-"
    if c == "map":
        return str(v)
    if c in ("N", "synapses", "plans", "touched", "waves"):
        return f"{int(v):,}"
    if c == "ratio":
        return f"{v:.2f}"
    if c == "graph+scratch MiB":
        return f"{v / 2**20:.0f}"
    if c == "RSS GiB":
        return f"{v / 2**30:.2f}"
    return f"{1e3 * v:.3f}" if "core" in c or "floor" in c or "whole" in c else f"{1e3 * v:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, help="a REACH_HOME with a CURRENT model and a packed test dataset")
    ap.add_argument("--tests", type=int, default=300, help="held-out goals of the model (the first N)")
    ap.add_argument("--sizes", default="", help="comma-separated neuron counts of synthetic maps, e.g. 1e5,1e6,1e7")
    ap.add_argument("--plans", type=int, default=200, help="plans per synthetic map")
    ap.add_argument("--faithful", type=int, default=20, help="faithful plans per map")
    ap.add_argument("--faithful-max", type=float, default=2e6,
                    help="no faithful plans on synthetic maps above this many neurons (9 s a plan at 8.6e6)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    note = machine_note()
    print(note)
    rows, conc = [], []
    if a.model is not None:
        r, c = bench_model(a.model, a.tests, a.faithful, a.reps, a.threads)
        rows.append(r)
        conc.append((r["map"], *c))
    for n in [int(float(s)) for s in a.sizes.split(",") if s.strip()]:
        r, c = bench_size(n, a.plans, a.faithful if n <= a.faithful_max else 0, a.reps, a.threads, a.seed)
        rows.append(r)
        conc.append((r["map"], *c))
    if not rows:
        raise SystemExit("nothing to measure: give --model and/or --sizes")
    body = table(COLUMNS, [[cell(c, r.get(c)) for c in COLUMNS] for r in rows])
    body += "\n\n" + table(("map", f"core, best of {a.reps}: locality / index order / whole map, ms",
                            "ratio locality / index (median per plan)", "ratio locality / whole",
                            "core, each plan once: locality / index / whole, ms", "ratio locality / index",
                            f"whole plan, best of {a.reps}: locality / index / whole, ms"),
                           [[r["map"], " / ".join(f"{1e3 * r['compact']['best'][k]:.3f}" for k in MAPS),
                             f"{r['compact']['ratio index']:.2f}", f"{r['compact']['ratio whole']:.2f}",
                             " / ".join(f"{1e3 * r['compact']['once'][k]:.3f}" for k in MAPS),
                             f"{r['compact']['once ratio index']:.2f}",
                             (" / ".join(f"{1e3 * r['whole baselines'][k]:.3f}" for k in MAPS)
                              if "whole baselines" in r else "-")] for r in rows])
    body += "\n\n" + table(("map", f"{a.threads} threads / 1, throughput", "cores the process got (CPU / wall)",
                            "answers identical to serial"),
                           [[mp, f"{x:.2f}", f"{c:.2f}", "yes" if same else "NO"] for mp, x, same, c in conc])
    plot_scaling(rows, FIGURE)
    print("\n" + body)
    write_section("plan_core", body, dict(title="plan_core (issue 14: core vs a compiled BFS, whole plan, faithful, "
                                                "concurrency)", note=(
        "ms, wall-clock. core = plan_default (spreading + walk), best of --reps per plan, median / p99 over the "
        "plans, on the compact map (PlanGraph.nodes: the neurons with a synapse); floor = "
        "scipy.sparse.csgraph.dijkstra(B.T, goal group, unweighted, min_only, limit = the start's wave), the "
        "compiled BFS over the same part of the map, best of --reps; ratio = core / floor per plan, median; whole = "
        "ReachPlanner.plan (start and goal images, spreading, walk, decode, time law); weighted = the same whole "
        "plan in weighted mode (plan.facility 1); faithful = explicit K=1, median (whole plan on a model, core on a "
        "synthetic map). Second table, the baselines of the same run: the same plans on the compact map in "
        "index order (PlanGraph(B, locality=False), the default before the locality order) and on the whole map "
        "(PlanGraph(B, compact=False), the planners before the compact map), measured in turns with the default "
        "(locality order: reverse Cuthill-McKee) (best of --reps per plan, and each plan once in order: a planner "
        "serving different goals, whose cache holds the previous plan's part of the map). Per plan, core latency "
        "against "
        f"the synapses the spreading scanned, log-log: [figures/plan_scaling.png](figures/plan_scaling.png). {note}.")))


if __name__ == "__main__":
    main()
