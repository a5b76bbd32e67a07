"""Weighted spreading before and after its delays became precomputed ticks: the kernel of today
(shared/planning/weighted_kernels.py) against the one it replaced (tests/weighted_reference.py)
on the same start and goal images of a learned model, in one process, in turns per plan, best of 3
per plan, several passes. Both must give the same status, touched neurons in the same order, ticks and successors.

    .venv/bin/python benchmarks/measure_weighted_kernel.py --model HOME [--tests 200] [--passes 4]

Not collected by pytest; writes nothing (docs/measurements/planning.md cites it).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from bench_plan import load_tests  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, required=True, help="a REACH_HOME with a CURRENT model")
    ap.add_argument("--tests", type=int, default=200)
    ap.add_argument("--passes", type=int, default=4)
    a = ap.parse_args()
    import weighted_reference as REF
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning import weighted_kernels as NEW
    from reach.shared.planning.reach_planner import ReachPlanner

    rp = ReachPlanner(store.load_model(a.model, None))
    _, G, Q = load_tests(a.model, None, a.tests)
    conf = config.load().plan
    g = rp.graph
    kappa, T = float(conf.facility), NEW.TICKS
    limit = int(round(conf.max_waves * (1.0 + kappa) * T))
    work, P = [], None
    for t, q in zip(G, Q):
        s = rp.start_group(q, None, conf.start_group * conf.start_fallback)
        gl = rp.goal_of_target(t, conf)
        num = g.numbering(gl.neurons)
        assert num.compact, "a goal group off the compact map: this script times the compact map only"
        P = num.P
        o = np.argsort(gl.seed_waves, kind="stable")
        work.append((num.local(gl.neurons)[o].astype(np.int64), gl.seed_waves[o].astype(np.int64) * T,
                     num.local(s[:conf.start_group])))
    inv = 1.0 / g.max_weight
    delay = g.delays(P, kappa)
    nc, none = P.shape[0], np.zeros(0, bool)
    mark, touched = np.zeros(nc, bool), np.zeros(nc, np.int32)
    via = np.full(nc, -1, np.int32)
    d_old, d_new = np.full(nc, np.inf), np.full(nc, NEW.UNREACHED, np.int32)

    def old(si, st, keep=False):
        r = REF.spread(P.indptr, P.indices, P.data, d_old, via, touched, si, st, none, mark, limit, float(T),
                       kappa * T, inv)
        t = touched[:r[2]]
        out = (tuple(r), t.tolist(), d_old[t].tolist(), via[t].tolist()) if keep else None
        REF.clear(d_old, via, touched, r[2])
        return out

    def new(si, st, keep=False):
        r = NEW.spread(P.indptr, P.indices, delay, d_new, via, touched, si, st, none, mark, limit,
                       NEW.ring_size(kappa))
        t = touched[:r[2]]
        out = (tuple(r), t.tolist(), d_new[t].astype(float).tolist(), via[t].tolist()) if keep else None
        NEW.clear(d_new, via, touched, r[2])
        return out

    same = 0
    for si, st, tg in work:
        mark[tg] = True
        same += old(si, st, True) == new(si, st, True)
        mark[tg] = False
    print(f"{len(work)} plans of model {rp.model.version}: identical in {same}/{len(work)}")

    def best(f, si, st) -> float:
        b = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            f(si, st)
            b = min(b, time.perf_counter() - t0)
        return b

    for k in range(a.passes):
        t_old, t_new = [], []
        for i, (si, st, tg) in enumerate(work):  # the two kernels in turns on each plan, which first alternates
            mark[tg] = True
            for f in ((old, new) if (i + k) % 2 == 0 else (new, old)):
                (t_old if f is old else t_new).append(best(f, si, st))
            mark[tg] = False
        t_old, t_new = np.array(t_old), np.array(t_new)
        print(f"pass {k + 1}: spreading median, best of 3: before {1e3 * np.median(t_old):.3f} ms, after "
              f"{1e3 * np.median(t_new):.3f} ms; after / before per plan: median {np.median(t_new / t_old):.2f}")


if __name__ == "__main__":
    main()
