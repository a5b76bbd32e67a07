"""Smoothing around obstacles (issue 13): the learned planners' plans executed smoothed (what they
do), unsmoothed, and smoothed unless the map sees the smoothed path leave clear territory, on the
validation goals only (babble.validation_seed 1001).

    .venv/bin/python benchmarks/measure_obstacle_smoothing.py --home HOME [--pairs 60] [--skip 0] [--label L]

HOME: a REACH_HOME where E8 ran. On E8's first ``--pairs`` validation pairs per scene each
learned planner plans once with E8's settings, and the plan is executed in the sim with the scene
four ways (planned with plan.smooth_check off, which the fourth way is):
  smoothed    its commands (the path through the neurons smoothed, plan.smooth_sigma, then timed);
  unsmoothed  the path through the neurons (the start, then each neuron's decoded commanded
              joints) timed by the same time law without smoothing;
  checked     smoothed, unless a straight step between two points of the smoothed path fails the
              entry move's check on the map (entry.move_is_clear against the plan's own inhibited
              neurons: the nearest remembered posture every 0.02 rad), then unsmoothed;
  narrowed    as checked, but a flagged path is smoothed again with sigma / 2, then sigma / 4, and
              the first the map finds clear is executed (none: unsmoothed).
Per way: collided, successes (reached, no contact, within 2 cm: E8's tune rule) and the executed
commands' norm jerk (median). Why: measure_collision_causes.py finds half of planner-arm's
collisions in the smoothed commands alone. Prints and writes section obstacle_smoothing of
docs/benchmarks.md. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import table, write_section  # noqa: E402

WAYS = ("smoothed", "unsmoothed", "checked", "narrowed")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=60)
    ap.add_argument("--skip", type=int, default=0, help="leave out each scene's first SKIP pairs (pairs SKIP+1 .. PAIRS)")
    ap.add_argument("--label", default="", help="section suffix (keeps an earlier run's section)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import e8_validation_plans
    from reach.shared.body import arm, features
    from reach.shared.body.sim import Sim
    from reach.shared.evaluation import metrics, obstacle_scenes
    from reach.shared.planning import entry
    from reach.shared.planning.time_law import smooth_path, time_law

    sim, rows, cfg = None, [], None
    total: dict[str, dict] = {}  # per planner: way -> (plans, collided, successes), jerks, flagged
    for cfg, method, rp, spec, scene, plans in e8_validation_plans(a.home, a.pairs, a.skip, ["plan.smooth_check=false"]):
        sim = sim or Sim(cfg)
        if method not in total:
            total[method] = dict(n={w: np.zeros(3, int) for w in WAYS}, jerk={w: [] for w in WAYS}, flagged=0)
        t = total[method]
        lo, hi = rp.model.norm_lo[features.CMD_Q], rp.model.norm_hi[features.CMD_Q]
        n = {w: np.zeros(3, int) for w in WAYS}
        flagged_n = 0
        for target, q0, p in plans:
            q_neurons = rp.model.decoded[rp.row(p.neurons), features.CMD_Q].astype(np.float64)
            q_raw = np.clip(np.vstack([q0[None], q_neurons]), arm.LIMITS[:5, 0], arm.LIMITS[:5, 1])
            _, raw = time_law(q_raw, rp.dt, rp.min_duration)
            q_s = np.asarray(p.planned_q, np.float64)
            flagged = any(not entry.move_is_clear(x, y, rp.posture_neurons, p.inhibited)
                          for x, y in zip(q_s[:-1], q_s[1:]))
            flagged_n += flagged
            narrowed = raw if flagged else p.commands  # the widest sigma whose path the map finds clear
            if flagged:
                q_path = np.vstack([q0[None], q_neurons])
                for sig in (cfg.plan.smooth_sigma / 2, cfg.plan.smooth_sigma / 4):
                    q_n = np.clip(smooth_path(q_path, sig), arm.LIMITS[:5, 0], arm.LIMITS[:5, 1])
                    if all(entry.move_is_clear(x, y, rp.posture_neurons, p.inhibited) for x, y in zip(q_n[:-1], q_n[1:])):
                        narrowed = time_law(q_n, rp.dt, rp.min_duration)[1]
                        break
            for w, cmd in (("smoothed", p.commands), ("unsmoothed", raw), ("checked", raw if flagged else p.commands),
                           ("narrowed", narrowed)):
                ex = sim.execute_in(scene, cmd, start=cmd[0, :5])
                hit = ex.contacts > 0
                n[w] += [1, hit, bool(p.reached) and not hit and np.linalg.norm(ex.final_hand - target) < 0.02]
                t["jerk"][w].append(metrics.norm_jerk(cmd[:, :5], lo, hi))
        for w in WAYS:
            t["n"][w] += n[w]
        t["flagged"] += flagged_n
        rows.append([method, spec.name, n["smoothed"][0], flagged_n, *[f"{n[w][1]} / {n[w][2]}" for w in WAYS], ""])
        print(rows[-1], flush=True)
        if spec is obstacle_scenes.SCENES[-1]:  # the planner's last scene: its row over all five
            tn = t["n"]
            rows.append([method, "all five", tn["smoothed"][0], t["flagged"],
                         *[f"{tn[w][1]} ({100 * tn[w][1] / tn[w][0]:.1f} %) / {tn[w][2]} "
                           f"({100 * tn[w][2] / tn[w][0]:.1f} %)" for w in WAYS],
                         " / ".join(f"{np.median(t['jerk'][w]):.3g}" for w in WAYS)])
    header = ["planner", "scene", "plans", "smoothed path flagged by the map",
              *[f"{w}: collided / successes" for w in WAYS], "norm jerk median: " + " / ".join(WAYS)]
    body = table(header, rows)
    print("\n" + body)
    which = f"first {a.pairs}" if not a.skip else f"pairs {a.skip + 1}-{a.pairs} (as many as there are)"
    write_section("obstacle_smoothing" + (f"_{a.label}" if a.label else ""), body, dict(
        title="obstacle_smoothing (issue 13: executing the plans around obstacles smoothed, unsmoothed, checked, "
              "narrowed)"
              + (f", {a.label}" if a.label else ""),
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's {which} pairs per scene, each learned "
              "planner with E8's settings, one plan per pair (plan.smooth_check off) executed in the sim with the "
              "scene four ways (benchmarks/measure_obstacle_smoothing.py); successes: reached, no contact, within "
              "2 cm.")))


if __name__ == "__main__":
    main()
