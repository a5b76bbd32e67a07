"""What sharing the start and goal images across a ladder's tries saves (issues 13, 14): E8's two
learned planners on E8's pairs, each plan with the images computed once (ReachPlanner.plan as it
is) and with each try computing its own (the memo withheld from ReachPlanner._plan_once, what
plan() did before), in turns per pair.

    .venv/bin/python benchmarks/measure_ladder_images.py --home HOME [--pairs 60] [--set validation]

HOME is a REACH_HOME where E8 ran (as benchmarks/bench_obstacles.py). Masks are built by the
first plan of a scene (a warm-up round, not counted); then --rounds rounds, the order of the two
ways alternating per round. Prints and writes (section ladder_images of docs/benchmarks.md) the
medians and the median per-pair ratio shared / own. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_obstacles import _model_for  # noqa: E402
from results import table, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--home", type=Path, required=True, help="a REACH_HOME where E8 ran")
    ap.add_argument("--pairs", type=int, default=60, help="pairs per scene (the first N of E8's)")
    ap.add_argument("--rounds", type=int, default=2, help="measured rounds over the pairs")
    ap.add_argument("--set", choices=("test", "validation"), default="validation")
    a = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    from reach.services.common import store
    from reach.services.common.store import DatasetStore
    from reach.services.evaluator import obstacles
    from reach.services.evaluator.experiments import experiments
    from reach.shared import config
    from reach.shared.babbling import babble
    from reach.shared.body.collision import CollisionChecker
    from reach.shared.errors import ReachError
    from reach.shared.evaluation import obstacle_scenes
    from reach.shared.planning import goals
    from reach.shared.planning.reach_planner import ReachPlanner

    cfg = config.load(None)
    exp = experiments()["E8"]
    seed = cfg.babble.test_seed if a.set == "test" else cfg.babble.validation_seed
    goal_set = DatasetStore(a.home, f"test-s8-n{exp.test}-seed{seed}").load()
    q_starts = babble.start_poses(cfg, exp.starts)
    rows = []
    for method in obstacles.PLANNERS:
        mcfg = config.override(cfg, obstacles.planner_settings(exp, method))
        rp = ReachPlanner(store.load_model(a.home, _model_for(a.home, mcfg, store)), cfg.task.dt)
        conf, shared = mcfg.plan, rp._plan_once

        def own(c, memo=None, **kw):  # each try its own images: the memo withheld
            return shared(c, **kw)

        for spec in obstacle_scenes.SCENES:
            scene = spec.scene(cfg)
            pairs = obstacles.reach_pairs(cfg, spec, CollisionChecker(cfg.robot, scene), goal_set, q_starts,
                                          exp.starts, a.pairs)
            t: dict[str, list[float]] = {"shared": [], "own": []}
            for rnd in range(a.rounds + 1):  # round 0 builds the masks
                for k in pairs:
                    for way in (("shared", "own") if rnd % 2 == 0 else ("own", "shared")):
                        rp._plan_once = shared if way == "shared" else own
                        t0 = time.perf_counter()
                        try:
                            rp.plan(conf, target=goal_set.goal[k], start_joints=q_starts[goal_set.start_id[k]],
                                    scene=scene)
                        except (ReachError, goals.Unreachable):
                            pass  # refused: its time still counts
                        if rnd:
                            t[way].append(1e3 * (time.perf_counter() - t0))
            rp._plan_once = shared
            s, o = np.array(t["shared"]), np.array(t["own"])
            rows.append([method, spec.name, str(len(pairs)), f"{np.median(s):.2f}", f"{np.median(o):.2f}",
                         f"{np.median(s / o):.3f}"])
            print(rows[-1], flush=True)
    body = table(["planner", "scene", "pairs", "images shared, ms", "each try its own, ms",
                  "shared / own (median per pair)"], rows)
    print("\n" + body)
    write_section("ladder_images", body, dict(
        title="ladder_images (issues 13, 14: a ladder's tries sharing their start and goal images)",
        note=(f"ms per whole plan (ReachPlanner.plan with E8's settings, the ladder's tries included), medians over "
              f"{a.rounds} rounds of E8's first {a.pairs} pairs per scene of the {a.set} goals (seed {seed}), the two "
              "ways in turns per pair; the masks built in a round not counted.")))


if __name__ == "__main__":
    main()
