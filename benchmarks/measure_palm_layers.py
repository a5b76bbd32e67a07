"""The template's palm as one layer of spheres or two (issue 13): planner-arm's validation reaches
(babble.validation_seed 1001, never the test goals) on the models of several babbling seeds.

    .venv/bin/python benchmarks/measure_palm_layers.py --home HOME [--home HOME2 ...] [--pairs 100]
        [--palm 5x1 --palm 7x2 ...] [--set KEY=VALUE ...] [--label L]

Each HOME is a REACH_HOME where E8 ran (one per babbling seed: its newest planner-arm model of
E8's settings is used). On E8's first ``--pairs`` validation pairs per scene planner-arm plans with
E8's settings, ``--set`` after them, and each palm ``GxL`` (plan.palm_grid G, plan.palm_layers L;
default: 5x1, the one layer of the half thickness, and 7x2); every plan is executed in the sim with
the scene. Prints a markdown table and writes section palm_layers (palm_layers_LABEL) of
docs/benchmarks.md. Not collected by pytest.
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
    ap.add_argument("--home", type=Path, action="append", required=True, help="an E8 home (one per babbling seed)")
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--palm", action="append", default=[], metavar="GxL", help="plan.palm_grid x plan.palm_layers")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--label", default="", help="the results section's suffix (lower-case letters, digits, _)")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from bench_obstacles import e8_goals, e8_planner, e8_scene_pairs, reach_counts
    from reach.shared.body.sim import Sim
    from reach.shared.evaluation import obstacle_scenes
    from results import table, write_section

    palms = [tuple(int(x) for x in p.split("x")) for p in (a.palm or ["5x1", "7x2"])]
    rows, what = [], []
    for home in a.home:
        cfg, exp, _, val, q_starts = e8_goals(home, "validation")
        mcfg, rp = e8_planner(home, cfg, exp, "planner-arm", a.sets)
        seed = rp.model.config["babble"]["seed"]
        what.append(f"seed {seed}: {rp.model.version}")
        sim = Sim(cfg)
        for g, layers in palms:
            conf = dataclasses.replace(mcfg.plan, palm_grid=g, palm_layers=layers)
            tot, cells = np.zeros(5, int), []
            for spec in obstacle_scenes.SCENES:
                scene, pairs = e8_scene_pairs(cfg, exp, spec, val, q_starts, a.pairs)
                n = reach_counts(rp, conf, sim, scene, pairs, val, q_starts)
                tot += n
                cells.append(f"{n[3]} / {n[1]}, {n[4]}")
            rows.append([str(seed), f"{g} x {g} x {layers}", *cells, f"{tot[3]} / {tot[1]} ({100 * tot[3] / max(tot[1], 1):.1f} %)",
                         f"{tot[4]} / {tot[0]} ({100 * tot[4] / max(tot[0], 1):.1f} %)"])
            print(rows[-1], flush=True)
    body = table(["babbling seed", "palm spheres (grid x grid x layers)",
                  *[f"{s.name}: collided / planned, successes" for s in obstacle_scenes.SCENES],
                  "collided / planned", "successes / pairs"], rows)
    print("\n" + body)
    write_section("palm_layers" + (f"_{a.label}" if a.label else ""), body, dict(
        title=f"palm_layers{' ' + a.label if a.label else ''} (issue 13: the template's palm as one or two layers of spheres)",
        note=(f"Validation goals (seed {cfg.babble.validation_seed}), E8's first {a.pairs} pairs per scene, planner-arm "
              f"with E8's settings{' and ' + ', '.join(a.sets) if a.sets else ''} (the ladder "
              f"{' -> '.join(f'{c:g}' for c in (*mcfg.plan.clearance_ladder, mcfg.plan.hand_clearance))} m, the error "
              f"ladder {list(mcfg.plan.error_ladder)}, plan.body_source {mcfg.plan.body_source}) on the models "
              f"{'; '.join(what)}; each plan executed in the sim with the scene; successes: reached, no contact, within "
              f"2 cm (E8's tune rule). One layer: spheres of the palm's half thickness on its mid-plane (its corners "
              f"rounded off by 1.5 cm); two: half that radius, two layers across the thickness "
              f"(benchmarks/measure_palm_layers.py).")))


if __name__ == "__main__":
    main()
