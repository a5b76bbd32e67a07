"""The stages of one plan, each timed alone, each plan once (no best-of: a planner serving a stream
of different goals), on a learned model's held-out goals with their babbled starts.

    .venv/bin/python benchmarks/plan_stages.py --model HOME --tests 300

Stages as ReachPlanner.plan runs them: the start image (k-d tree on the movers' joints), the goal
image (k-d tree ball, seeds), spreading + walk (with the wider goal when there is no path), the
decode (rows, states), smoothing + clip, the time law, the predicted hand along it; and the whole
plan. Prints median / mean / p99 per stage. Not collected by pytest; writes nothing (the figures
go to docs/measurements/planning.md with the command).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_plan import load_tests  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, required=True, help="a REACH_HOME with a CURRENT model")
    ap.add_argument("--tests", type=int, default=300, help="held-out goals (the first N of the test dataset)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.body import arm, features
    from reach.shared.planning.modes import MODES
    from reach.shared.planning.reach_planner import ReachPlanner
    from reach.shared.planning.time_law import smooth_path, time_law
    try:
        from reach.shared.planning.time_law import along_path
    except ImportError:  # the code before the time law's kernels (run with that checkout's venv to compare)
        def along_path(u, path):
            k = np.arange(len(path), dtype=np.float64)
            return np.stack([np.interp(u, k, path[:, j]) for j in range(path.shape[1])], axis=1)

    rp = ReachPlanner(store.load_model(a.model, None))
    _, G, Q = load_tests(a.model, None, a.tests)
    conf = config.load().plan
    mode = MODES["default"]
    for k in range(min(10, len(G))):  # warm-up
        rp.plan(conf, target=G[k], start_joints=Q[k])
    T: dict[str, list[float]] = {k: [] for k in ("start image", "goal image", "spreading + walk", "decode",
                                                 "smoothing + clip", "time law", "predicted hand", "whole plan")}

    def timed(key, f):
        t0 = time.perf_counter()
        r = f()
        T[key].append(time.perf_counter() - t0)
        return r

    for t, q in zip(G, Q):
        timed("whole plan", lambda: rp.plan(conf, target=t, start_joints=q))
        s = timed("start image", lambda: mode.start_image(rp, conf, q, None))
        g = timed("goal image", lambda: rp.goal_of_target(t, conf))

        def core():
            with rp.scratch.take() as sc:
                res = mode.plan(rp.graph, s, g, conf, sc, False)
                return mode.replan(rp, res, s, g, conf, sc, False)[0]
        res = timed("spreading + walk", core)

        def decode():
            rows = rp.row(res.neurons)
            return rows, np.vstack([q[None], rp.model.decoded[rows].astype(np.float64)[:, features.CMD_Q]])
        rows, qp = timed("decode", decode)
        qe = timed("smoothing + clip", lambda: np.clip(smooth_path(qp, conf.smooth_sigma), arm.LIMITS[:5, 0],
                                                       arm.LIMITS[:5, 1]))
        u, _ = timed("time law", lambda: time_law(qe, rp.dt, rp.min_duration))
        hand = rp.model.hand[rows].astype(np.float64)
        timed("predicted hand", lambda: along_path(u, np.vstack([hand[:1], hand])))
    print(f"{len(G)} plans, each once; ms per plan")
    for k, v in T.items():
        v = 1e3 * np.asarray(v)
        print(f"  {k:18s} median {np.median(v):.3f}  mean {v.mean():.3f}  p99 {np.percentile(v, 99):.3f}")


if __name__ == "__main__":
    main()
