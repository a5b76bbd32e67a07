"""Does the layout of the map in memory change the spreading's speed? The wavefront kernel
(kernels.spread) on the same goal groups and start images of a learned model, each plan once, on
B.T as the model has it (every neuron), on B.T over the connected neurons alone in their order
(what PlanGraph runs on: the compact map), and on that one renumbered in reverse Cuthill-McKee
order (neighbours near each other in memory). The waves must be the same on all three.

    .venv/bin/python benchmarks/measure_locality.py --model HOME --tests 300

Not collected by pytest; writes nothing (docs/measurements/planning.md cites it).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import reverse_cuthill_mckee

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_plan import load_tests  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, required=True, help="a REACH_HOME with a CURRENT model")
    ap.add_argument("--tests", type=int, default=300)
    a = ap.parse_args()
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning import kernels as K
    from reach.shared.planning.reach_planner import ReachPlanner

    rp = ReachPlanner(store.load_model(a.model, None))
    _, G, Q = load_tests(a.model, None, a.tests)
    conf = config.load().plan
    P, n = rp.graph.P, rp.graph.n
    conn = np.sort(rp.graph.nodes)  # the connected neurons in index order (PlanGraph keeps them in locality order)
    sub = P[conn][:, conn].tocsr()
    t0 = time.perf_counter()
    order = reverse_cuthill_mckee((sub + sub.T).tocsr(), symmetric_mode=True)
    print(f"connected {conn.size:,} of {n:,} neurons; reverse Cuthill-McKee order in {time.perf_counter() - t0:.2f} s")
    layouts = {}
    for name, perm in (("every neuron", np.arange(n)), ("compact", conn), ("compact, RCM order", conn[order])):
        new_of = np.full(n, -1, np.int64)
        new_of[perm] = np.arange(perm.size)
        M = P[perm][:, perm].tocsr()
        M.sort_indices()
        layouts[name] = (M, new_of)
    work = []
    for t, q in zip(G, Q):
        s = rp.start_group(q, None, conf.start_group * conf.start_fallback)[:conf.start_group]
        g = rp.goal_of_target(t, conf)
        o = np.argsort(g.seed_waves, kind="stable")
        work.append((g.neurons[o].astype(np.int64), g.seed_waves[o].astype(np.int64), s.astype(np.int64)))

    def run(M, new_of):
        wave, queue = np.full(M.shape[0], -1, np.int32), np.zeros(M.shape[0], np.int32)
        none, times, out = np.zeros(0, bool), [], []
        for seeds, seed_w, targets in work:
            t0 = time.perf_counter()
            code, _, tail, w, _, _ = K.spread(M.indptr, M.indices, wave, queue, 0, 0, -1, new_of[seeds], seed_w, 0,
                                              none, new_of[targets], conf.max_waves, -1)
            times.append(time.perf_counter() - t0)
            out.append((int(code), int(w), int(tail)))
            K.clear(wave, queue, tail)
        return 1e3 * np.asarray(times), out

    run(*layouts["every neuron"])  # warm-up: the kernel
    for rep in range(2):
        res = {name: run(*lay) for name, lay in layouts.items()}
        same = len({tuple(r[1]) for r in res.values()}) == 1
        print(f"pass {rep + 1}: spreading median ms " + ", ".join(f"{k} {np.median(v[0]):.3f}" for k, v in res.items())
              + f"; same waves on all: {same}")


if __name__ == "__main__":
    main()
