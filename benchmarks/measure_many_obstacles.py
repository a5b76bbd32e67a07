"""What a new scene of many obstacles costs the arm map's template pass (issue 13; a request may
carry up to scene.MAX_OBSTACLES = 64), on E8's arm model.

    .venv/bin/python benchmarks/measure_many_obstacles.py --home HOME [--counts 1,4,16,64] [--reps 5]
        [--label L]

HOME is a REACH_HOME where E8 ran (as benchmarks/bench_obstacles.py). Per count, a scene of that
many obstacles (boxes, spheres and capsules in turn, 1-3 cm, placed uniformly over the box of the
map's decoded hands; seed 7), and every mask E8's plans ask of a new scene (ReachPlanner.inhibited
for each error multiple and rung, the caches emptied first), median ms of --reps, with the masks'
digest (sha1). Run it on two checkouts in turns to compare code: the same digest, the same masks.
Writes the section many_obstacles (many_obstacles_LABEL) of docs/benchmarks.md. Not collected by
pytest.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_obstacles import e8_goals, e8_planner  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--counts", default="1,4,16,64")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--label", default="")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.shared.body.scene import scene_from_obstacles

    cfg, exp, _, _, _ = e8_goals(a.home, "validation")
    mcfg, rp = e8_planner(a.home, cfg, exp, "planner-arm")
    conf = mcfg.plan
    # the tries' order as reach_planner.ladders gives it, written out: the script also runs on checkouts
    # from before that function (to compare their code)
    rungs = sorted({*map(float, conf.clearance_ladder), float(conf.hand_clearance)}, reverse=True)
    kappas = [*sorted({float(k) for k in conf.error_ladder} - {0.0}, reverse=True), 0.0]
    hands = rp.model.hand.astype(np.float64)
    lo, hi = hands.min(axis=0), hands.max(axis=0)
    rp.elbow_wrist()  # built once per model, not per scene
    rows = []
    for n in [int(c) for c in a.counts.split(",")]:
        rng = np.random.default_rng(7)
        obstacles = []
        for i in range(n):
            c = rng.uniform(lo, hi)
            size = rng.uniform(0.01, 0.03)
            obstacles.append([{"box": {"centre": c.tolist(), "half_size": [size] * 3}},
                              {"sphere": {"centre": c.tolist(), "radius": size}},
                              {"capsule": {"from": c.tolist(), "to": (c + rng.uniform(-0.05, 0.05, 3)).tolist(),
                                           "radius": size}}][i % 3])
        scene = scene_from_obstacles(obstacles)
        t, digests, inhibited = [], set(), 0
        for _ in range(a.reps):
            rp._inhibited.clear()
            rp._distances.clear()
            t0 = time.perf_counter()
            masks = [rp.inhibited(scene, c, conf.body, upto=rungs[0], kappa=k, source=conf.body_source)
                     for k in kappas for c in rungs]
            t.append(1e3 * (time.perf_counter() - t0))
            digests.add(hashlib.sha1(b"".join(np.packbits(m).tobytes() for m in masks)).hexdigest()[:12])
            inhibited = int(masks[0].sum())
        rows.append([n, inhibited, f"{np.median(t):.1f}", " ".join(sorted(digests))])
        print(rows[-1], flush=True)
    body = table(["obstacles", "inhibited at the first rung", "every mask, ms", "masks' digest"], rows)
    print("\n" + body)
    write_section("many_obstacles" + (f"_{a.label}" if a.label else ""), body, dict(
        title="many_obstacles (issue 13: a new scene of many obstacles, the arm map's template)" +
              (f", {a.label}" if a.label else ""),
        note=(f"E8's arm model (planner-arm, plan.body = template), every mask of E8's plans on a new scene (each error "
              f"multiple {kappas} and rung {rungs}), median of {a.reps} with the caches emptied; scenes of random boxes, "
              "spheres and capsules (1-3 cm, seed 7) over the box of the decoded hands. The digest is the sha1 of the "
              "masks: the same digest on two checkouts, the same masks.")))


if __name__ == "__main__":
    main()
