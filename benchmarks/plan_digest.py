"""A digest of many plans, to compare two checkouts' planners neuron for neuron (issue 14: plans
stay bit-identical where the algorithm does not change).

    .venv/bin/python benchmarks/plan_digest.py --model HOME [--heldout NAME] [--e8 E8HOME] [--tests 300] [--pairs 60]

Hashes (sha256) every plan's neurons, commands, reached, reason and clearance, or its refusal's
message: the first --tests held-out goals of HOME's model with their babbled starts in the default
and the weighted mode, then (with --heldout, a held-out-start dataset of HOME such as
heldout-s8-n1200-seed3001) its first --tests goals from their episodes' starts in the default mode,
where plans enter the map by the direct move, then (with --e8, a REACH_HOME where E8 ran) E8's first --pairs validation
pairs per scene around its obstacles for both learned planners with E8's settings. Run it with
each checkout's venv (the script of either: it uses only the planner's public calls) and compare
the printed digests. Writes nothing. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_obstacles import e8_goals, e8_planner, e8_scene_pairs  # noqa: E402
from bench_plan import load_tests  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, required=True, help="a REACH_HOME with a CURRENT model")
    ap.add_argument("--heldout", default=None, help="a held-out-start dataset of --model's home")
    ap.add_argument("--e8", type=Path, default=None, help="a REACH_HOME where E8 ran")
    ap.add_argument("--tests", type=int, default=300)
    ap.add_argument("--pairs", type=int, default=60)
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.shared import config
    from reach.shared.errors import ReachError
    from reach.shared.planning import goals
    from reach.shared.planning.reach_planner import ReachPlanner

    h = hashlib.sha256()

    def plan(rp, conf, **kw) -> None:
        try:
            r = rp.plan(conf, **kw)
        except (ReachError, goals.Unreachable) as e:
            h.update(str(e).encode())
            return
        h.update(np.asarray(r.neurons).tobytes())
        h.update(np.asarray(r.commands).tobytes())
        h.update(repr((r.reached, r.reason, r.clearance)).encode())

    rp = ReachPlanner(store.load_model(a.model, None))
    _, G, Q = load_tests(a.model, None, a.tests)
    conf = config.load().plan
    for mode in ("default", "weighted"):
        for k in range(len(G)):
            plan(rp, dataclasses.replace(conf, mode=mode), target=G[k], start_joints=Q[k])
    print(f"free space, {len(G)} goals x 2 modes: {h.hexdigest()[:16]}", flush=True)
    if a.heldout is not None:
        from reach.shared.body import features
        ds = store.DatasetStore(a.model, a.heldout).load()
        for k in range(min(a.tests, len(ds.goal))):
            plan(rp, conf, target=np.asarray(ds.goal[k], np.float64),
                 start_joints=ds.episode(k)[0, features.Q].astype(np.float64))
        print(f"... and {a.heldout}'s starts: {h.hexdigest()[:16]}", flush=True)
    if a.e8 is None:
        return
    from reach.services.evaluator import obstacles
    from reach.shared.evaluation import obstacle_scenes
    cfg, exp, _, gs, qs = e8_goals(a.e8, "validation")
    for method in obstacles.PLANNERS:
        mcfg, rp = e8_planner(a.e8, cfg, exp, method)
        for spec in obstacle_scenes.SCENES:
            scene, pairs = e8_scene_pairs(cfg, exp, spec, gs, qs, a.pairs)
            for k in pairs:
                plan(rp, mcfg.plan, target=gs.goal[k], start_joints=qs[gs.start_id[k]], scene=scene)
        print(f"... and E8's scenes, {method}: {h.hexdigest()[:16]}", flush=True)


if __name__ == "__main__":
    main()
