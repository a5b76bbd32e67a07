"""The entry move with obstacles (issue 13): from starts no babbled trajectory began at (E6's
held-out starts, midway between the babbled ones), around E8's scenes, on the validation goals.

For each scene, the first --pairs validation goals (babble.validation_seed) whose straight path
from a held-out start the scene stands in the way of (obstacle_scenes.straddling; starts clear of
the scene), planned by E8's two learned planners with E8's settings, three ways:
  none       plan.entry = "none": no direct move into the map (what E8's planners did with
             obstacles before)
  checked    plan.entry = "nearest", the direct move checked on the map (entry.move_is_clear:
             today's planner)
  unchecked  plan.entry = "nearest" with that check replaced by one that passes every move (the
             entry move as it is made without obstacles)
Each plan is executed in the sim with the scene. Per planner, scene and way: plans that reached
their goal group, reaches with an arm-obstacle contact, successes (reached, no contact, end
within 2 cm), plans that entered by a direct move.

    .venv/bin/python benchmarks/measure_entry_obstacles.py --home HOME --hand M --arm M [--pairs 40]

HOME: a REACH_HOME with E8's models (--hand: the paper's layout, --arm: ae.vision = arm; both
with E8's autoencoder setting) and the dataset test-s8-n1200-seed<validation_seed> (with --test:
<test_seed>). Writes section entry_obstacles (entry_obstacles_test) of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import table, write_section  # noqa: E402

WAYS = ("none", "checked", "unchecked")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True)
    ap.add_argument("--hand", required=True, help="model version of planner (ae.vision = hand)")
    ap.add_argument("--arm", required=True, help="model version of planner-arm (ae.vision = arm)")
    ap.add_argument("--pairs", type=int, default=40, help="pairs per scene (the first ones)")
    ap.add_argument("--test", action="store_true",
                    help="the test goals (babble.test_seed) instead, for the report once the choice is made; "
                         "writes section entry_obstacles_test")
    a = ap.parse_args()
    from reach.services.common import store
    from reach.services.common.store import DatasetStore
    from reach.shared import config
    from reach.shared.babbling import babble, task
    from reach.shared.body.collision import CollisionChecker
    from reach.shared.body.sim import Sim
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import entry
    from reach.shared.planning.reach_planner import ReachPlanner
    from reach.services.evaluator import obstacles
    from reach.services.evaluator.experiments import experiments

    cfg = config.load()
    seed = cfg.babble.test_seed if a.test else cfg.babble.validation_seed
    val = DatasetStore(a.home, f"test-s8-n1200-seed{seed}").load()
    starts = babble.general_starts(cfg, 8)  # 7 held-out starts, midway between the babbled ones
    degs = task.start_degs(cfg, 8)
    mid_degs = (degs[:-1] + degs[1:]) / 2
    sid = np.minimum(np.asarray(val.start_id, np.int64), len(starts) - 1)  # each goal: a held-out start
    e8 = experiments()["E8"]
    # each planner prepared once (its graph, trees and masks' cache), with E8's settings for it
    planners = {m: (ReachPlanner(store.load_model(a.home, version), cfg.task.dt), obstacles.planner_settings(e8, m))
                for m, version in (("planner", a.hand), ("planner-arm", a.arm))}
    sim = Sim(cfg)
    checked = entry.move_is_clear
    rows, counts = [], {}
    for name, spec in obstacle_scenes.by_name().items():
        scene = spec.scene(cfg)
        checker = CollisionChecker(cfg.robot, scene, margin=0.0)  # starts clear of the scene itself
        ok = obstacle_scenes.usable_starts(checker.is_valid, starts)
        idx = [int(k) for k in obstacle_scenes.straddling(cfg, spec, mid_degs, sid, val.goal, scene) if ok[sid[k]]]
        idx = idx[:a.pairs]
        for method, (rp, settings) in planners.items():
            for way in WAYS:
                conf = config.override(cfg, settings + [f"plan.entry={'none' if way == 'none' else 'nearest'}"]).plan
                entry.move_is_clear = checked if way != "unchecked" else (lambda *args, **kw: True)
                c = dict(pairs=len(idx), reached=0, collided=0, success=0, entered=0, refused=0)
                try:
                    for k in idx:
                        target, q0 = val.goal[k], starts[sid[k]]
                        try:
                            p = rp.plan(conf, target=target, start_joints=q0, scene=scene)
                        except ReachError:  # the target unreachable for the model, or inside an obstacle
                            c["refused"] += 1
                            continue
                        ex = sim.execute_in(scene, p.commands, start=p.commands[0, :5])
                        hit = bool(ex.contact_report()["contacts"])
                        d = float(np.linalg.norm(ex.final_hand - target))
                        c["reached"] += bool(p.reached)
                        c["collided"] += hit
                        c["success"] += bool(p.reached) and not hit and d < 0.02
                        c["entered"] += p.entry_rad is not None
                finally:
                    entry.move_is_clear = checked
                counts[(method, name, way)] = c
                print(f"{method} {name} {way}: {c}", flush=True)
    for method in planners:
        for name in obstacle_scenes.by_name():
            for way in WAYS:
                c = counts[(method, name, way)]
                rows.append([method, name, way, c["pairs"], c["refused"], c["reached"], c["entered"], c["collided"],
                             c["success"]])
        for way in WAYS:
            tot = {key: sum(counts[(method, n, way)][key] for n in obstacle_scenes.by_name())
                   for key in ("pairs", "refused", "reached", "entered", "collided", "success")}
            rows.append([method, "all", way, tot["pairs"], tot["refused"], tot["reached"], tot["entered"],
                         tot["collided"], tot["success"]])
    body = table(["planner", "scene", "entry", "pairs", "refused", "reached", "entered", "collided", "success"], rows)
    print("\n" + body)
    write_section("entry_obstacles_test" if a.test else "entry_obstacles", body, dict(
        title=f"entry_obstacles{' test' if a.test else ''} (issue 13: the entry move around obstacles, from held-out starts)",
        note=(f"`benchmarks/measure_entry_obstacles.py --home HOME --hand {a.hand} --arm {a.arm} --pairs {a.pairs}"
              f"{' --test' if a.test else ''}`: {'test' if a.test else 'validation'} goals (seed {seed}) from E6's "
              f"held-out starts, the first {a.pairs} "
              "pairs per scene the scene stands in the way of; E8's settings per planner. entry none: no direct "
              "move into the map; checked: the direct move checked on the map (today's planner); unchecked: "
              "every direct move let through. refused: target inside an obstacle or out of the model's reach; "
              "collided: an arm-obstacle contact in the sim; success: reached, no contact, end within 2 cm.")))


if __name__ == "__main__":
    main()
