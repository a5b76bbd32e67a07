"""Where the whole plan's time goes: cProfile over ReachPlanner.plan in the default mode on a
learned model's held-out goals, grouped by planning stage.

    .venv/bin/python benchmarks/profile_plan.py --model /tmp/rh/home --tests 300

Prints the wall time per plan without and with the profiler, the stages' share of the profiled
time (start image, goal image, spreading, walk, decode + time law) and the top functions by own
time. Not collected by pytest; writes nothing (the figures go to docs/measurements/planning.md by
hand, with the command).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_plan import load_tests  # noqa: E402

# stage -> the functions whose cumulative time it is (file suffix, function name)
STAGES = {
    "start image (k-d tree on joints)": ("reach_planner.py", "start_group"),
    "goal image (k-d tree ball, seeds)": ("reach_planner.py", "goal_of_target"),
    "spreading (wavefront)": ("modes/default.py", "plan_default"),  # minus the walk, below
    "walk": ("modes/default.py", "_walk"),
    "time law + smoothing": ("time_law.py", "time_law"),
}


def cumtime(st: pstats.Stats, suffix: str, name: str) -> float:
    """Cumulative seconds of the function ``name`` in a file ending with ``suffix``."""
    return sum(v[3] for (f, _, fn), v in st.stats.items() if fn == name and f.endswith(suffix))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, required=True, help="a REACH_HOME with a CURRENT model")
    ap.add_argument("--tests", type=int, default=300, help="held-out goals (the first N of the test dataset)")
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--sort", default="tottime", help="pstats order of the function list (tottime, cumulative)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning.reach_planner import ReachPlanner

    rp = ReachPlanner(store.load_model(a.model, None))
    _, G, Q = load_tests(a.model, None, a.tests)
    conf = config.load().plan
    for k in range(min(10, len(G))):  # warm-up (torch, caches, compiled kernels)
        rp.plan(conf, target=G[k], start_joints=Q[k])
    t0 = time.perf_counter()
    for k in range(len(G)):
        rp.plan(conf, target=G[k], start_joints=Q[k])
    plain = (time.perf_counter() - t0) / len(G)
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    for k in range(len(G)):
        rp.plan(conf, target=G[k], start_joints=Q[k])
    pr.disable()
    prof = (time.perf_counter() - t0) / len(G)
    st = pstats.Stats(pr)
    total = cumtime(st, "reach_planner.py", "plan")
    print(f"{len(G)} plans: {1e3 * plain:.2f} ms per plan without the profiler, {1e3 * prof:.2f} ms with it")
    parts = {k: cumtime(st, *v) for k, v in STAGES.items()}
    parts["spreading (wavefront)"] -= parts["walk"]
    parts["rest (decode, images, bookkeeping)"] = total - sum(parts.values())
    print("share of the profiled ReachPlanner.plan:")
    for k, v in parts.items():
        print(f"  {k:40s} {100 * v / total:5.1f} %  {1e3 * v / len(G):6.2f} ms per plan")
    st.sort_stats(a.sort).print_stats(a.top)


if __name__ == "__main__":
    main()
