"""How much of planner-arm's remaining collisions is the map's prediction error (issue 13), on the
validation goals only (babble.validation_seed 1001): never on the test goals.

    .venv/bin/python benchmarks/measure_template_error.py --home HOME [--pairs 60] [--set KEY=VALUE ...]

HOME: a REACH_HOME where E8 ran (its planner-arm model: ae.vision = arm; with --set, settings
after planner-arm's, a model learned with them: `reach --set ... learn --local`). On E8's first
``--pairs`` validation pairs per scene, planner-arm plans with E8's settings (plan.body =
template, its clearance ladder) twice, each plan executed in the sim with the scene:
  learned  the template on the elbow, wrist and hand the planner inhibits on (E8's plan.body_source:
           the decoder's points until the forward model's body, shared/learning/forward_model.py)
  exact    the template on the elbow, wrist and hand that forward kinematics gives at each
           neuron's decoded joints, put in Model.forward_body's place (plan.body_source =
           forward): a diagnostic bound, not a planner (the planner knows no FK)
The gap between the two is what the map's prediction error costs. Also the error itself: per
connected neuron, the largest distance between a point the planner uses and the FK point (cm). Prints a
markdown table; not collected by pytest, writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True)
    ap.add_argument("--pairs", type=int, default=60)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting after planner-arm's (e.g. an autoencoder option to compare)")
    ap.add_argument("--label", default="", help="the results section's suffix (lower-case letters, digits, _)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import counts_cell, e8_goals, e8_planner, e8_scene_pairs, reach_counts
    from reach.shared.body import features, kinematics
    from reach.shared.body.sim import Sim
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import body_template
    from reach.shared.planning.reach_planner import ReachPlanner

    cfg, exp, _, val, q_starts = e8_goals(a.home, "validation")
    mcfg, learned = e8_planner(a.home, cfg, exp, "planner-arm", a.sets)
    model = learned.model
    sim = Sim(cfg)
    fk = kinematics.joint_positions(model.decoded[:, features.CMD_Q].astype(np.float64))  # shoulder, j2, elbow, wrist, palm, hand
    ew_fk, hand_fk = np.concatenate([fk[:, 2], fk[:, 3]], axis=1), fk[:, 5]
    # the diagnostic: the same planner and settings, the FK points in the forward body's place
    exact = ReachPlanner(dataclasses.replace(model, forward_body=np.stack([fk[:, 2], fk[:, 3], fk[:, 5]], axis=1)
                                             .astype(np.float32)), cfg.task.dt)
    confs = {"learned": mcfg.plan, "exact": dataclasses.replace(mcfg.plan, body_source="forward")}
    hand, ew = (np.asarray(x, np.float64) for x in learned.bodies(mcfg.plan.body_source))
    err = np.max(np.linalg.norm(np.stack([ew[:, :3] - ew_fk[:, :3], ew[:, 3:] - ew_fk[:, 3:], hand - hand_fk], 1), axis=2),
                 axis=1)
    _, _, y_dec = body_template.palm_frame(ew, hand)
    _, _, y_fk = body_template.palm_frame(ew_fk, hand_fk)
    ang = np.degrees(np.arccos(np.clip(np.abs(np.sum(y_dec * y_fk, axis=1)), 0.0, 1.0)))
    errors = (f"the planner's elbow / wrist / hand (plan.body_source {mcfg.plan.body_source}) against FK at the decoded "
              f"joints, the largest of the three per neuron: median {100 * np.median(err):.2f} cm, p90 "
              f"{100 * np.percentile(err, 90):.2f}, p99 {100 * np.percentile(err, 99):.2f}; the palm's width axis from "
              f"those points against the FK points: median {np.nanmedian(ang):.1f} deg, p90 {np.nanpercentile(ang, 90):.1f}")
    print(errors)
    rows, tot = [], {k: np.zeros(5, int) for k in ("learned", "exact")}
    for spec in obstacle_scenes.SCENES:
        scene, pairs = e8_scene_pairs(cfg, exp, spec, val, q_starts, a.pairs)
        cell = {}
        for name, rp in (("learned", learned), ("exact", exact)):
            n = reach_counts(rp, confs[name], sim, scene, pairs, val, q_starts)
            cell[name] = n
            tot[name] += n
        rows.append([spec.name] + [counts_cell(c) for c in (cell["learned"], cell["exact"])])
        print(rows[-1], flush=True)
    rows.append(["all"] + [counts_cell(c) for c in (tot["learned"], tot["exact"])])
    from results import table, write_section
    body = table(["scene", "collided / planned, reached, successes: the learned points", "the FK points (bound)"], rows)
    print("\n" + body)
    write_section("template_error" + (f"_{a.label}" if a.label else ""), body, dict(
        title=f"template_error{' ' + a.label if a.label else ''} (issue 13: what the map's prediction error costs planner-arm)",
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's first {a.pairs} pairs per scene, planner-arm with "
              f"E8's settings{' and ' + ', '.join(a.sets) if a.sets else ''} (model {model.version}), each plan executed in "
              f"the sim with the scene; successes: reached, no contact, within 2 cm (E8's tune rule). Left: the template on "
              f"the planner's points (plan.body_source {mcfg.plan.body_source}); right: on the FK points at each neuron's "
              f"decoded joints (a bound, not a planner). {errors}.")))


if __name__ == "__main__":
    main()
