"""The wavefront with and without its prefetch (kernels.AHEAD against 0), and weighted mode's
search with and without its own (weighted_kernels.AHEAD), in turns on the same plans (issue 14:
the 1e7-neuron map's median and p99; weighted spreading within the same budget).

    .venv/bin/python benchmarks/measure_prefetch.py [--sizes 1e6,1e7] [--plans 100] [--reps 3]
                                                   [--model HOME --tests 300]

Synthetic maps (tests/synth_maps.py, as bench_plan_core.py builds them, seed 0; held-out tasks of
seed 1000): the core (plan_default: spreading + walk) per plan, best of --reps, the two ways in
turns (which goes first alternates by plan). With --model, the whole ReachPlanner.plan on the
first --tests held-out goals of the home's test dataset from their starts, the same way. Plans
are compared (neurons, reason, waves, touched); prints median / p99 per way and the median of the
per-plan ratio, and writes section prefetch of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from bench_plan import best_and_last, load_tests, machine_note  # noqa: E402
from results import table, write_section  # noqa: E402


def in_turns(plan, n: int, reps: int, kernels=None) -> tuple[np.ndarray, np.ndarray, bool]:
    """(times without (n,), with (n,), s; every plan the same both ways): plan(k) -> a comparable
    answer, run with ``kernels.AHEAD`` = 0 and as configured, in turns (kernels: the module whose
    prefetch is compared, default mode's shared/planning/kernels.py by default)."""
    if kernels is None:
        from reach.shared.planning import kernels
    ahead = kernels.AHEAD
    assert ahead > 0, "kernels.AHEAD is 0: nothing to compare against"
    t = {0: [], ahead: []}
    same = True
    try:
        for k in range(n):
            outs = []
            for a in ((0, ahead) if k % 2 == 0 else (ahead, 0)):
                kernels.AHEAD = a
                best, out = best_and_last(lambda: plan(k), reps)
                t[a].append(best)
                outs.append(out)
            same &= outs[0] == outs[1]
    finally:
        kernels.AHEAD = ahead
    return np.array(t[0]), np.array(t[ahead]), same


def row(name: str, n_neurons: int, off: np.ndarray, on: np.ndarray, same: bool) -> list:
    ms = lambda x, q: f"{1e3 * np.percentile(x, q):.3f}"  # noqa: E731
    r = on / off
    print(f"  {name}: without {ms(off, 50)} / {ms(off, 99)} ms, with {ms(on, 50)} / {ms(on, 99)} ms (median / p99); "
          f"with / without per plan {np.median(r):.3f}; same plans: {same}", flush=True)
    return [name, f"{n_neurons:,}", len(off), ms(off, 50), ms(off, 99), ms(on, 50), ms(on, 99), f"{np.median(r):.3f}",
            f"{np.percentile(on, 99) / np.percentile(off, 99):.3f}", "yes" if same else "NO"]


def synthetic(n: float, n_plans: int, reps: int) -> list[list]:
    """Rows: default mode's core, weighted mode's core (plan_weighted, plan.facility 1)."""
    from synth_maps import held_out_tasks, sized_map
    from reach.shared.config import PlanConf
    from reach.shared.planning import GoalImage, PlanGraph, Scratch, StartImage, plan_default, weighted_kernels
    from reach.shared.planning.modes.weighted import plan_weighted
    m = sized_map(int(n), 0)
    g = PlanGraph(m.B)
    S, G = held_out_tasks(m, n_plans, 1000)
    conf = PlanConf()
    work = [(StartImage.of(int(s)), GoalImage.seeded([int(q)])) for s, q in zip(S, G)]
    sc = Scratch(g.n)

    def plan(k: int) -> tuple:
        r = plan_default(g, work[k][0], work[k][1], conf, sc)
        return r.neurons.tolist(), r.reason, r.waves, r.touched

    def weighted(k: int) -> tuple:
        r = plan_weighted(g, work[k][0], work[k][1], conf, sc)
        return r.neurons.tolist(), r.reason, r.waves, r.touched

    plan(0)  # compile
    weighted(0)
    return [row(f"synth {n:.0e}, core", m.n, *in_turns(plan, len(work), reps)),
            row(f"synth {n:.0e}, weighted core", m.n, *in_turns(weighted, len(work), reps, weighted_kernels))]


def model(home: Path, n_tests: int, reps: int) -> list[list]:
    """Rows: the whole plan in default mode, in weighted mode."""
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.planning import weighted_kernels
    from reach.shared.planning.reach_planner import ReachPlanner
    cfg = config.load()
    wconf = dataclasses.replace(cfg.plan, mode="weighted")
    rp = ReachPlanner(store.load_model(home, None), cfg.task.dt)
    name, G, Q = load_tests(home, None, n_tests)

    def plan(k: int) -> tuple:
        p = rp.plan(cfg.plan, target=G[k], start_joints=Q[k])
        return p.neurons.tolist(), p.reason, p.commands.tobytes()

    def weighted(k: int) -> tuple:
        p = rp.plan(wconf, target=G[k], start_joints=Q[k])
        return p.neurons.tolist(), p.reason, p.commands.tobytes()

    for k in range(min(10, len(G))):
        plan(k)
        weighted(k)
    return [row(f"model {rp.model.version} ({name}), whole plan", rp.model.n_neurons, *in_turns(plan, len(G), reps)),
            row(f"model {rp.model.version}, weighted whole plan", rp.model.n_neurons,
                *in_turns(weighted, len(G), reps, weighted_kernels))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1e6,1e7", help="synthetic map sizes (neurons), comma-separated; '' for none")
    ap.add_argument("--plans", type=int, default=100)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--model", type=Path, help="a REACH_HOME: also the whole plan on its CURRENT model")
    ap.add_argument("--tests", type=int, default=300)
    a = ap.parse_args()
    from reach.shared.planning import kernels
    note = machine_note()
    rows = [r for s in a.sizes.split(",") if s for r in synthetic(float(s), a.plans, a.reps)]
    if a.model is not None:
        rows += model(a.model.resolve(), a.tests, a.reps)
    hdr = ["plans", "neurons", "n", "without: median ms", "p99 ms", "with: median ms", "p99 ms",
           "with / without, per plan (median)", "p99 with / without", "same plans"]
    write_section("prefetch", table(hdr, rows), dict(
        title="prefetch (issue 14: the wavefront's prefetch of the frontier's rows, with and without)",
        note=(f"`benchmarks/measure_prefetch.py --sizes {a.sizes} --plans {a.plans} --reps {a.reps}"
              f"{' --model HOME --tests ' + str(a.tests) if a.model is not None else ''}`: with = kernels.AHEAD = "
              f"{kernels.AHEAD} (the row bounds {2 * kernels.AHEAD} frontier places ahead, the row and its first "
              "predecessor's wave "
              f"{kernels.AHEAD} ahead; weighted mode: weighted_kernels.AHEAD, the same along its bucket), without = 0; "
              f"best of {a.reps} per plan, the two ways in turns. Synthetic maps: the core (plan_default, "
              "plan_weighted); the model: the whole ReachPlanner.plan (default mode, weighted mode). " + note)))


if __name__ == "__main__":
    main()
