"""Smoothing around obstacles (issue 13): the learned planners' plans executed smoothed (what they
do), unsmoothed, and smoothed unless the map sees the smoothed path leave clear territory, on the
validation goals only (babble.validation_seed 1001).

    .venv/bin/python benchmarks/measure_obstacle_smoothing.py --home HOME [--pairs 60]

HOME: a REACH_HOME where E8 ran. On E8's first ``--pairs`` validation pairs per scene each
learned planner plans once with E8's settings, and the plan is executed in the sim with the scene
three ways:
  smoothed    its commands (the path through the neurons smoothed, plan.smooth_sigma, then timed);
  unsmoothed  the path through the neurons (the start, then each neuron's decoded commanded
              joints) timed by the same time law without smoothing;
  checked     smoothed, unless a straight step between two points of the smoothed path fails the
              entry move's check on the map (entry.move_is_clear against the plan's own inhibited
              neurons: the nearest remembered posture every 0.02 rad), then unsmoothed.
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

WAYS = ("smoothed", "unsmoothed", "checked")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=60)
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import _model_for, e8_goals
    from reach.services.common import store
    from reach.services.evaluator import obstacles
    from reach.shared import config
    from reach.shared.body import arm, features
    from reach.shared.body.collision import CollisionChecker
    from reach.shared.body.sim import Sim
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import metrics, obstacle_scenes
    from reach.shared.planning import entry, goals
    from reach.shared.planning.reach_planner import ReachPlanner
    from reach.shared.planning.time_law import time_law

    cfg, exp, seed, val, q_starts = e8_goals(a.home, "validation")
    sim = Sim(cfg)
    rows = []
    for method in obstacles.PLANNERS:
        mcfg = config.override(cfg, obstacles.planner_settings(exp, method))
        model = store.load_model(a.home, _model_for(a.home, mcfg, store))
        rp = ReachPlanner(model, cfg.task.dt)
        lo, hi = model.norm_lo[features.CMD_Q], model.norm_hi[features.CMD_Q]
        total = {w: np.zeros(3, int) for w in WAYS}  # plans, collided, successes
        jerk_all = {w: [] for w in WAYS}
        flagged_all = 0
        for spec in obstacle_scenes.SCENES:
            scene = spec.scene(cfg)
            pairs = obstacles.reach_pairs(cfg, spec, CollisionChecker(cfg.robot, scene), val, q_starts, exp.starts,
                                          a.pairs)
            n = {w: np.zeros(3, int) for w in WAYS}
            flagged_n = 0
            for k in pairs:
                q0, target = q_starts[val.start_id[k]], val.goal[k]
                try:
                    p = rp.plan(mcfg.plan, target=target, start_joints=q0, scene=scene)
                except (ReachError, goals.Unreachable):
                    continue
                q_neurons = model.decoded[rp.row(p.neurons), features.CMD_Q].astype(np.float64)
                q_raw = np.clip(np.vstack([q0[None], q_neurons]), arm.LIMITS[:5, 0], arm.LIMITS[:5, 1])
                _, raw = time_law(q_raw, rp.dt, rp.min_duration)
                q_s = np.asarray(p.planned_q, np.float64)
                flagged = any(not entry.move_is_clear(x, y, rp.posture_neurons, p.inhibited)
                              for x, y in zip(q_s[:-1], q_s[1:]))
                flagged_n += flagged
                for w, cmd in (("smoothed", p.commands), ("unsmoothed", raw), ("checked", raw if flagged else p.commands)):
                    ex = sim.execute_in(scene, cmd, start=cmd[0, :5])
                    hit = ex.contacts > 0
                    n[w] += [1, hit, bool(p.reached) and not hit and np.linalg.norm(ex.final_hand - target) < 0.02]
                    jerk_all[w].append(metrics.norm_jerk(cmd[:, :5], lo, hi))
            for w in WAYS:
                total[w] += n[w]
            flagged_all += flagged_n
            rows.append([method, spec.name, n["smoothed"][0], flagged_n,
                         *[f"{n[w][1]} / {n[w][2]}" for w in WAYS], ""])
            print(rows[-1], flush=True)
        rows.append([method, "all five", total["smoothed"][0], flagged_all,
                     *[f"{total[w][1]} ({100 * total[w][1] / total[w][0]:.1f} %) / {total[w][2]} "
                       f"({100 * total[w][2] / total[w][0]:.1f} %)" for w in WAYS],
                     " / ".join(f"{np.median(jerk_all[w]):.3g}" for w in WAYS)])
    header = ["planner", "scene", "plans", "smoothed path flagged by the map",
              *[f"{w}: collided / successes" for w in WAYS], "norm jerk median: smoothed / unsmoothed / checked"]
    body = table(header, rows)
    print("\n" + body)
    write_section("obstacle_smoothing", body, dict(
        title="obstacle_smoothing (issue 13: executing the plans around obstacles smoothed, unsmoothed, checked)",
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's first {a.pairs} pairs per scene, each learned "
              "planner with E8's settings, one plan per pair executed in the sim with the scene three ways "
              "(benchmarks/measure_obstacle_smoothing.py); successes: reached, no contact, within 2 cm.")))


if __name__ == "__main__":
    main()
