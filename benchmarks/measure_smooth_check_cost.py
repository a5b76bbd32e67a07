"""What plan.smooth_check costs a plan around obstacles (issues 13, 14), on the validation goals only
(babble.validation_seed 1001).

    .venv/bin/python benchmarks/measure_smooth_check_cost.py --home HOME [--pairs 60] [--reps 3]

HOME: a REACH_HOME where E8 ran. On E8's first ``--pairs`` validation pairs per scene each learned
planner plans every pair with E8's settings twice in turns, plan.smooth_check on (the default) and
off, best of ``--reps`` each (a scene's first plan, which builds the masks and the posture tree,
is made before the timing). Per scene: the medians of both, their ratio per pair (median), the
time of one path check alone (entry.path_is_clear), how many plans' smoothing was narrowed
(ReachPlan.smooth_sigma below plan.smooth_sigma) and whether every plan fired the same neurons
both ways. Writes section smooth_check_cost of
docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_plan import best_and_last, best_time  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=60)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import e8_goals, e8_planner, e8_scene_pairs
    from reach.services.evaluator import obstacles
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import entry, goals

    cfg, exp, seed, val, q_starts = e8_goals(a.home, "validation")
    rows = []
    for method in obstacles.PLANNERS:
        mcfg, rp = e8_planner(a.home, cfg, exp, method)
        on = mcfg.plan
        off = dataclasses.replace(on, smooth_check=False)
        for spec in obstacle_scenes.SCENES:
            scene, pairs = e8_scene_pairs(cfg, exp, spec, val, q_starts, a.pairs)
            t = {"on": [], "off": [], "check": []}
            narrowed = same = n = 0
            for i, k in enumerate(pairs):
                target, q0 = val.goal[k], q_starts[val.start_id[k]]
                got, ms = {}, {}
                for way in (("on", "off") if i % 2 == 0 else ("off", "on")):
                    conf = on if way == "on" else off
                    try:
                        rp.plan(conf, target=target, start_joints=q0, scene=scene)  # the scene's caches
                        best, got[way] = best_and_last(
                            lambda: rp.plan(conf, target=target, start_joints=q0, scene=scene), a.reps)
                    except (ReachError, goals.Unreachable):
                        break
                    ms[way] = 1e3 * best
                if len(got) < 2:  # refused either way: neither time counts
                    continue
                p = got["off"]  # the path check alone, on the plan's smoothed path and its own mask
                best = best_time(lambda: entry.path_is_clear(p.planned_q, rp.posture_neurons, p.inhibited), a.reps)
                for key, v in (("on", ms["on"]), ("off", ms["off"]), ("check", 1e3 * best)):
                    t[key].append(v)
                n += 1
                narrowed += got["on"].smooth_sigma < got["off"].smooth_sigma
                same += np.array_equal(got["on"].neurons, got["off"].neurons)
            on_ms, off_ms, check_ms = (np.array(t[key]) for key in ("on", "off", "check"))
            rows.append([method, spec.name, n, f"{np.median(on_ms):.2f}", f"{np.median(off_ms):.2f}",
                         f"{np.median(on_ms / off_ms):.3f}", f"{np.median(check_ms):.2f}", f"{narrowed}",
                         "yes" if same == n else f"{same} / {n}"])
            print(rows[-1], flush=True)
    header = ["planner", "scene", "plans", "smooth_check on, ms", "off, ms", "on / off (median per plan)",
              "one path check, ms", "plans narrowed", "same neurons"]
    body = table(header, rows)
    print("\n" + body)
    write_section("smooth_check_cost", body, dict(
        title="smooth_check_cost (issues 13, 14: what the narrowed smoothing costs a plan around obstacles)",
        note=(f"Validation goals (seed {seed}), E8's first {a.pairs} pairs per scene, each learned planner with E8's "
              f"settings, plan.smooth_check on and off in turns, best of {a.reps} each (ReachPlanner.plan, its "
              "ladders' tries included; the scene's masks and the posture tree built before the timing); one path "
              "check: entry.path_is_clear on the plan's smoothed path (off) and its own mask, best of the same, median; "
              "a plan whose check fails smooths and checks again, and every try of a ladder checks its own plan; "
              "plans narrowed: ReachPlan.smooth_sigma below plan.smooth_sigma (benchmarks/measure_smooth_check_cost.py)."
              " Wall-clock on 2 shared cores: a scene's medians can sit closer than the per-plan ratio says.")))


if __name__ == "__main__":
    main()
