"""Arrival waves stored as int16 instead of int32 (issue 14: the 1e7 map's p99), measured before
building it.

    .venv/bin/python benchmarks/measure_wave_dtype.py [--size 1e7] [--plans 100] [--reps 3]

Why: on the 8.6e6-neuron synthetic map the wavefront's random reads (the wave array of the
compact map's 2.1e6 nodes, 8.4 MB as int32, beside their rows' bounds and predecessors) do not
fit the 32 MB L3; as int16 (max_waves 400 fits) the wave array takes half. The compiled kernels
take either dtype (numba compiles one per). The same plans (tests/synth_maps.py held-out tasks)
run on the compact map with a Scratch whose wave arrays are int32 (today's) and one whose are
int16, in turns, best of --reps each; the paths must be the same. Writes section wave_dtype of
docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from bench_plan import best_and_last  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=float, default=1e7, help="neurons of the synthetic map")
    ap.add_argument("--plans", type=int, default=100)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    from synth_maps import held_out_tasks, sized_map
    from reach.shared.config import PlanConf
    from reach.shared.planning.graph import PlanGraph
    from reach.shared.planning.images import GoalImage, StartImage
    from reach.shared.planning.modes.default import plan_default
    from reach.shared.planning.scratch import Scratch

    m = sized_map(int(a.size), 0)
    g = PlanGraph(m.B)
    S, G = held_out_tasks(m, a.plans, 1000)
    conf = PlanConf()
    work = [(StartImage.of(int(s)), GoalImage.seeded([int(q)])) for s, q in zip(S, G)]
    scratch = {"int32": Scratch(g.n), "int16": Scratch(g.n)}
    s16 = scratch["int16"]
    s16.wave = s16.wave.astype(np.int16)
    nodes = s16.on_nodes(g.nc)
    nodes.wave = nodes.wave.astype(np.int16)
    for s, q in work[:3]:  # compile both
        for sc in scratch.values():
            plan_default(g, s, q, conf, sc)
    t = {k: [] for k in scratch}
    same = 0
    for i, (s, q) in enumerate(work):
        got = {}
        for k in (("int32", "int16") if i % 2 == 0 else ("int16", "int32")):
            best, got[k] = best_and_last(lambda: plan_default(g, s, q, conf, scratch[k]), a.reps)
            t[k].append(1e3 * best)
        same += np.array_equal(got["int32"].neurons, got["int16"].neurons)
    a32, a16 = np.array(t["int32"]), np.array(t["int16"])
    rows = [[f"{g.n:,}", len(work), f"{np.median(a32):.2f}", f"{np.percentile(a32, 99):.1f}", f"{np.median(a16):.2f}",
             f"{np.percentile(a16, 99):.1f}", f"{np.median(a16 / a32):.3f}", f"{same} / {len(work)}"]]
    body = table(["N", "plans", "int32 median ms", "int32 p99 ms", "int16 median ms", "int16 p99 ms",
                  "int16 / int32 (median per plan)", "same paths"], rows)
    print("\n" + body)
    write_section("wave_dtype", body, dict(
        title="wave_dtype (issue 14: the wave array as int16, measured before building it)",
        note=(f"Synthetic map (tests/synth_maps.py sized_map, seed 0), {len(work)} held-out tasks, plan_default on the "
              f"compact map, best of {a.reps}, the two Scratch dtypes in turns (benchmarks/measure_wave_dtype.py).")))


if __name__ == "__main__":
    main()
